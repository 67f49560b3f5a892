"""Regenerate ``hybridswarm.py`` from ``hybridswarm.xml`` with pymavlink's mavgen.

``hybridswarm.xml`` includes ``common.xml``; the include is resolved against the message
definitions shipped with the installed pymavlink (``pymavlink/dialects/v20``), so the committed
module matches what that pymavlink's mavgen produces. Run ``python -m companion.link.dialect`` after
editing the XML or upgrading pymavlink, and commit the result.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import tempfile
from pathlib import Path

import pymavlink
from pymavlink.generator import mavgen, mavparse

DIALECT_DIR = Path(__file__).resolve().parent
DIALECT_NAME = "hybridswarm"
DIALECT_XML = DIALECT_DIR / f"{DIALECT_NAME}.xml"
DIALECT_PY = DIALECT_DIR / f"{DIALECT_NAME}.py"
PYMAVLINK_DEFINITIONS = Path(pymavlink.__file__).resolve().parent / "dialects" / "v20"
INCLUDED_DEFINITIONS = ("common.xml", "standard.xml", "minimal.xml")


class DialectGenerationError(RuntimeError):
    """mavgen rejected the dialect; the message carries mavgen's output."""


def regenerate(output_dir: Path | str | None = None) -> Path:
    """Generate the dialect module into ``output_dir`` (default: beside the XML).

    Returns the path of the generated ``hybridswarm.py``. Raises :class:`DialectGenerationError`
    when validation or generation fails.
    """
    target_dir = Path(output_dir) if output_dir is not None else DIALECT_DIR
    target_dir.mkdir(parents=True, exist_ok=True)
    target = target_dir / f"{DIALECT_NAME}.py"
    with tempfile.TemporaryDirectory(prefix="hybridswarm-mavgen-") as tmp:
        work = Path(tmp)
        shutil.copyfile(DIALECT_XML, work / DIALECT_XML.name)
        for name in INCLUDED_DEFINITIONS:
            shutil.copyfile(PYMAVLINK_DEFINITIONS / name, work / name)
        opts = mavgen.Opts(
            str(work / f"{DIALECT_NAME}.py"),
            wire_protocol=mavparse.PROTOCOL_2_0,
            language="Python3",
            validate=True,
        )
        log = io.StringIO()
        try:
            with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
                ok = mavgen.mavgen(opts, [str(work / DIALECT_XML.name)])
        except SystemExit as exc:
            raise DialectGenerationError(f"mavgen exited ({exc.code}):\n{log.getvalue()}") from exc
        if not ok:
            raise DialectGenerationError(f"mavgen failed:\n{log.getvalue()}")
        shutil.copyfile(work / f"{DIALECT_NAME}.py", target)
    return target
