"""``companion config install SRC... DEST``: install configs with every file they reference.

A vehicle's config names other files by paths relative to itself (``formation: {file:
../formation/table1.yaml}``, the UAV's ``rule_bases:``), so a config copied alone into
``/etc/companion/`` refers to files that are not there. This command

1. validates each SRC (``file:line: field: problem`` and exit 2 when one is invalid) and learns
   which files it references from the paths its validators resolve, in included files too
   (:func:`companion.config.types.recording_references`), so no list of path fields is kept;
2. places each SRC at ``DEST/<its name>`` (or at DEST itself, for one SRC and a DEST ending in
   ``.yaml``) and each referenced file below DEST as it lies below the sources' common
   directory (``configs/formation/table1.yaml`` -> ``DEST/formation/table1.yaml``);
3. rewrites, on its own line, every reference whose relative path changes (comments, order and
   layout stay as written), and copies the files with ``--mode`` (0640) and ``--group``;
4. checks the installed configs as ``companion check`` does.

Absolute paths (the fleet key, ``/etc/companion/fleet.key``) and paths to files that do not
exist (a signing timestamp file) are left as written. A file already at its target with other
contents is not replaced without ``--force``: an installed config is edited for its vehicle.
Nothing is written unless every file can be placed. Exit 0 when installed and valid, 2 when a
source or the installed result is invalid, 1 when a file cannot be placed or written.
"""

from __future__ import annotations

import argparse
import grp
import json
import os
import re
import sys
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from companion.config.api import load
from companion.config.check import check_files, import_kind_modules
from companion.config.errors import ConfigError, ConfigErrors, display_path
from companion.config.loader import Document, Loc, format_loc, load_document
from companion.config.types import PathReference, recording_references

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_INVALID = 2

DEFAULT_FILE_MODE = 0o640
#: directories made for DEST and below it: readable by the group (the daemon), like /etc/companion
DIRECTORY_MODE = 0o750

_SUFFIXES = (".yaml", ".yml")
_PLAIN = re.compile(r"[A-Za-z0-9_.][A-Za-z0-9_./+-]*")


class InstallError(Exception):
    """A file that cannot be placed (two files for one target, a target that differs, a path
    that cannot be rewritten); the message names the files."""


@dataclass(frozen=True)
class Placement:
    """One file to install: where it comes from, where it goes, what to write there."""

    source: Path
    target: Path
    text: str
    #: one of the SRC configs (checked after installing), not a file one of them references
    is_config: bool
    #: the dotted fields whose paths were rewritten, with their new values
    rewritten: tuple[tuple[str, str], ...] = ()


def _absolute(path: str | os.PathLike[str]) -> Path:
    return Path(os.path.normpath(Path(path).absolute()))


def referenced_files(sources: Sequence[Path]) -> list[PathReference]:
    """Validate ``sources``; return every path their validators resolved.

    Raises :class:`ConfigErrors` with every problem of every invalid source.
    """
    import_kind_modules()
    errors: list[ConfigError] = []
    found: list[PathReference] = []
    for source in sources:
        with recording_references() as refs:
            try:
                load(source)
            except ConfigErrors as exc:
                errors.extend(exc.errors)
        found.extend(refs)
    if errors:
        raise ConfigErrors(errors)
    return found


def _copied(ref: PathReference) -> bool:
    """A reference is followed when written relative and naming an existing file."""
    referrer, value, resolved = ref
    written = Path(os.path.expanduser(value))
    return referrer is not None and not written.is_absolute() and resolved.is_file()


def _followed(sources: Sequence[Path], refs: Sequence[PathReference]) -> set[Path]:
    """The files installed besides ``sources``: those a source or a file installed with it
    references by a relative path."""
    installed = set(sources)
    while True:
        more = {ref[2] for ref in refs if ref[0] in installed and _copied(ref)} - installed
        if not more:
            return installed - set(sources)
        installed |= more


def _targets(sources: Sequence[Path], refs: Sequence[PathReference], dest: Path,
             dest_file: Path | None) -> dict[Path, Path]:
    """Where each file goes: the sources at the top of DEST, referenced files below it in the
    layout they have below the common directory of everything installed."""
    followed = _followed(sources, refs)
    targets = {source: dest_file or dest / source.name for source in sources}
    if followed:
        root = Path(os.path.commonpath([p.parent for p in (*sources, *followed)]))
        targets.update({path: dest / path.relative_to(root) for path in sorted(followed)})
    by_target: dict[Path, Path] = {}
    for path, target in targets.items():
        other = by_target.setdefault(target, path)
        if other != path:
            raise InstallError(f"{display_path(target)}: both {display_path(other)} and "
                               f"{display_path(path)} would be installed there")
    return targets


def _strings(data: Any, loc: Loc = ()) -> Iterator[tuple[Loc, str]]:
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _strings(value, (*loc, key))
    elif isinstance(data, tuple | list):
        for index, value in enumerate(data):
            yield from _strings(value, (*loc, index))
    elif isinstance(data, str):
        yield loc, data


def _value_at(data: Any, loc: Loc) -> Any:
    for part in loc:
        data = data[part]
    return data


def _quoted(new: str, quote: str) -> str:
    """``new`` written as the old value was: plain, single- or double-quoted."""
    if quote == '"':
        return json.dumps(new)
    if quote == "'" or not _PLAIN.fullmatch(new):
        return "'" + new.replace("'", "''") + "'"
    return new


def rewrite(text: str, document: Document, old: str, new: str) -> tuple[str, list[str]]:
    """Replace the path ``old`` by ``new`` wherever a value of ``document`` is exactly ``old``,
    on the line that value is written; return the text and the dotted fields rewritten.

    Raises :class:`InstallError` naming the line when the value is not found written there
    plainly or in quotes.
    """
    pattern = re.compile(r"(?<![^\s{\[,:])(['\"]?)" + re.escape(old) + r"\1(?![^\s}\],#])")
    lines = text.splitlines(keepends=True)
    fields: list[str] = []
    to_change: set[int] = set()
    for loc, value in _strings(document.data):
        if value != old:
            continue
        start = document.line_of(loc) - 1
        index = next((i for i in range(start, len(lines)) if pattern.search(lines[i])), None)
        if index is None:
            raise InstallError(f"{display_path(document.path)}:{start + 1}: {format_loc(loc)}: "
                               f"cannot rewrite the path {old!r}: write it plainly or quoted "
                               "on the key's line")
        to_change.add(index)
        fields.append(format_loc(loc))
    for index in to_change:
        lines[index] = pattern.sub(lambda m: _quoted(new, m.group(1)), lines[index])
    result = "".join(lines)
    data = yaml.safe_load(result)
    for loc, value in _strings(document.data):
        if value == old and _value_at(data, loc) != new:
            raise InstallError(f"{display_path(document.path)}:{document.line_of(loc)}: "
                               f"{format_loc(loc)}: cannot rewrite the path {old!r}")
    return result, fields


def plan(sources: Sequence[str | os.PathLike[str]], dest: str | os.PathLike[str]
         ) -> list[Placement]:
    """What installing ``sources`` into ``dest`` writes, computed without writing anything.

    ``dest`` is a directory, or the target file itself for one source and a ``dest`` ending in
    ``.yaml``/``.yml`` that is not a directory. Raises :class:`ConfigErrors` for an invalid
    source and :class:`InstallError` for files that cannot be placed.
    """
    paths = list(dict.fromkeys(_absolute(s) for s in sources))
    where = _absolute(dest)
    dest_file = None
    if len(paths) == 1 and where.suffix in _SUFFIXES and not where.is_dir():
        dest_file, where = where, where.parent
    refs = referenced_files(paths)
    targets = _targets(paths, refs, where, dest_file)
    placements = []
    for path, target in targets.items():
        text = path.read_text(encoding="utf-8")
        document = load_document(path)
        changes: list[tuple[str, str]] = []
        seen: set[str] = set()
        for referrer, value, resolved in refs:
            if referrer != path or value in seen or not _copied((referrer, value, resolved)):
                continue
            seen.add(value)
            new = Path(os.path.relpath(targets[resolved], target.parent)).as_posix()
            if os.path.normpath(value) == os.path.normpath(new):
                continue
            text, fields = rewrite(text, document, value, new)
            changes.extend((field, new) for field in fields)
        placements.append(Placement(path, target, text, path in paths, tuple(changes)))
    return placements


def _conflicts(placements: Sequence[Placement], force: bool) -> list[str]:
    problems = []
    for p in placements:
        if p.target.is_dir():
            problems.append(f"{display_path(p.target)}: is a directory")
        elif (not force and p.target.exists()
              and p.target.read_bytes() != p.text.encode("utf-8")):
            problems.append(f"{display_path(p.target)}: exists and differs from what "
                            f"{display_path(p.source)} installs; left as it is (--force "
                            "replaces it)")
    return problems


def _make_dirs(directory: Path, gid: int | None) -> None:
    missing = []
    while not directory.exists():
        missing.append(directory)
        directory = directory.parent
    for path in reversed(missing):
        path.mkdir(mode=DIRECTORY_MODE)
        os.chmod(path, DIRECTORY_MODE)
        if gid is not None:
            os.chown(path, -1, gid)


def _write(target: Path, data: bytes, mode: int, gid: int | None) -> None:
    """Replace ``target`` in one rename, with its mode and group set before it appears."""
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.")
    try:
        with os.fdopen(fd, "wb") as out:
            out.write(data)
        os.chmod(tmp, mode)
        if gid is not None:
            os.chown(tmp, -1, gid)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def install(placements: Sequence[Placement], *, force: bool = False,
            mode: int = DEFAULT_FILE_MODE, gid: int | None = None) -> list[tuple[Placement, bool]]:
    """Write ``placements``; return each with whether its contents changed.

    Raises :class:`InstallError` before writing anything when a target differs (without
    ``force``) or is a directory, and ``OSError`` when writing fails.
    """
    problems = _conflicts(placements, force)
    if problems:
        raise InstallError("\n".join(problems))
    done = []
    for p in placements:
        data = p.text.encode("utf-8")
        changed = not p.target.exists() or p.target.read_bytes() != data
        _make_dirs(p.target.parent, gid)
        _write(p.target, data, mode, gid)
        done.append((p, changed))
    return done


def _mode(text: str) -> int:
    try:
        value = int(text, 8)
    except ValueError:
        value = -1
    if not 0 <= value <= 0o777:
        raise argparse.ArgumentTypeError(f"expected an octal mode such as 0640, got {text!r}")
    return value


def _group(name: str) -> int:
    try:
        return grp.getgrnam(name).gr_gid
    except KeyError:
        raise argparse.ArgumentTypeError(f"no group {name!r}") from None


def build_parser() -> argparse.ArgumentParser:
    """The ``companion config`` command line."""
    parser = argparse.ArgumentParser(prog="companion config",
                                     description="Install configs on a vehicle.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub = commands.add_parser(
        "install",
        help="copy configs and every file they reference (config install SRC... DEST)",
        description="Copy each SRC config to DEST with every file it references (included "
        "formation files, rule bases), rewriting relative paths so that "
        "`companion check DEST/...` passes. DEST is a directory, or the target file for one "
        "SRC. Exit 0 installed and valid, 2 a config is invalid, 1 a file cannot be placed.",
    )
    sub.add_argument("sources", nargs="+", metavar="SRC", help="a config file to install")
    sub.add_argument("dest", metavar="DEST",
                     help="the directory to install into (or, for one SRC, the target file)")
    sub.add_argument("--mode", type=_mode, default=DEFAULT_FILE_MODE,
                     help="permission bits of the installed files (default 0640)")
    sub.add_argument("--group", type=_group, default=None, metavar="GROUP",
                     help="group of the installed files and of the directories made "
                          "(e.g. companion, so the daemon can read them)")
    sub.add_argument("--force", action="store_true",
                     help="replace installed files that differ (edits made on the vehicle)")
    return parser


def main(argv: list[str]) -> int:
    """``companion config install``: the command-line entry point."""
    args = build_parser().parse_args(argv)
    try:
        placements = plan(args.sources, args.dest)
        done = install(placements, force=args.force, mode=args.mode, gid=args.group)
    except ConfigErrors as exc:
        print(exc, file=sys.stderr)
        return EXIT_INVALID
    except InstallError as exc:
        print(exc, file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:
        where = f"{display_path(exc.filename)}: " if exc.filename else ""
        print(f"companion config install: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_FAILED
    for p, changed in done:
        note = "; ".join(f"{field} -> {value}" for field, value in p.rewritten)
        print(f"{'installed' if changed else 'unchanged'} {display_path(p.target)} "
              f"(from {display_path(p.source)}{'; ' + note if note else ''})")
    count, errors = check_files([p.target for p, _ in done if p.is_config])
    for error in errors:
        print(error, file=sys.stderr)
    if errors:
        return EXIT_INVALID
    print(f"{count} installed config file{'s' * (count != 1)} valid")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
