"""``companion check FILE...``: validate config files; exit 0 when all are valid, 2 otherwise.

Directories are searched recursively for ``*.yaml`` / ``*.yml``. Each file is loaded with the
schema its ``kind:`` names; the modules in :data:`KIND_MODULES` are imported first so that
their kinds are registered. Files checked together are also checked against each other: no two
vehicles may share a system id, and no two may claim the same loopback endpoint (a simulator
fleet on one machine). Every problem is printed as ``file:line: field: message``.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, TextIO

from companion.config.api import Loaded, load
from companion.config.errors import ConfigError, ConfigErrors, display_path

#: Modules that register config kinds (``register_kind``) on import. Add yours here.
KIND_MODULES: tuple[str, ...] = (
    "companion.config.formation",
    "companion.config.ugv",
    "companion.config.uav",
    "companion.config.rule_base",
)

_SUFFIXES = (".yaml", ".yml")

EXIT_OK = 0
EXIT_INVALID = 2


#: Entry-point group through which other packages of the distribution (``sitl``: scenarios and
#: vehicle models) register their kinds, so that ``companion`` never imports them by name.
KIND_ENTRY_POINTS = "hybrid_swarm.config_kinds"


def import_kind_modules(modules: Iterable[str] = KIND_MODULES) -> None:
    """Import the modules that register config kinds: ours, then the entry points'."""
    for name in modules:
        importlib.import_module(name)
    for entry in importlib.metadata.entry_points(group=KIND_ENTRY_POINTS):
        importlib.import_module(entry.value)


def expand(paths: Iterable[str | os.PathLike[str]]) -> tuple[list[Path], list[ConfigError]]:
    """Return the config files named by ``paths`` (directories searched recursively).

    A path that does not exist becomes a "file not found" error; a directory without config
    files is an error too, so that a typo in a directory name does not pass silently.
    """
    files: list[Path] = []
    errors: list[ConfigError] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            found = sorted(p for p in path.rglob("*") if p.suffix in _SUFFIXES and p.is_file())
            if not found:
                errors.append(ConfigError(path, None, "", "directory holds no *.yaml files"))
            files.extend(found)
        elif path.exists():
            files.append(path)
        else:
            errors.append(ConfigError(path, None, "", "file not found"))
    unique = list(dict.fromkeys(Path(os.path.normpath(p)) for p in files))
    return unique, errors


def _attr(obj: Any, *names: str) -> Any:
    for name in names:
        obj = getattr(obj, name, None)
        if obj is None:
            return None
    return obj


def _loopback(endpoint: str) -> bool:
    """Tell whether a ``[scheme:]host:port`` endpoint is on the loopback interface."""
    parts = endpoint.split(":")
    if len(parts) < 2:
        return False
    host = parts[-2]
    return host.startswith("127.") or host == "localhost"


def cross_check(loaded: Sequence[Loaded]) -> list[ConfigError]:
    """Check files against each other: unique system ids and loopback endpoints."""
    errors: list[ConfigError] = []
    fields = (
        (("vehicle", "sysid"), "system id {value}"),
        (("links", "vehicle", "connection"), "vehicle link {value}"),
        (("links", "bus", "bind"), "bus address {value}"),
    )
    for loc, what in fields:
        first: dict[Any, tuple[Path, int]] = {}
        for item in loaded:
            value = _attr(item.config, *loc)
            if value is None or (loc[-1] != "sysid" and not _loopback(str(value))):
                continue
            line = item.line_of(loc)
            if value in first:
                other, other_line = first[value]
                errors.append(
                    ConfigError(
                        item.document.path,
                        line,
                        ".".join(loc),
                        f"{what.format(value=value)} is also used by "
                        f"{display_path(other)}:{other_line}",
                    )
                )
            else:
                first[value] = (item.document.path, line)
    return errors


def check_files(paths: Iterable[str | os.PathLike[str]]) -> tuple[int, list[ConfigError]]:
    """Validate ``paths``; return the number of files checked and every problem found."""
    import_kind_modules()
    files, errors = expand(paths)
    loaded: list[Loaded] = []
    for path in files:
        try:
            loaded.append(load(path))
        except ConfigErrors as exc:
            errors.extend(exc.errors)
    errors.extend(cross_check(loaded))
    unique = {str(error): error for error in errors}
    return len(files), sorted(unique.values(), key=ConfigError.sort_key)


def run_check(paths: Iterable[str | os.PathLike[str]], out: TextIO | None = None) -> int:
    """Validate ``paths``, print every problem, return 0 when all are valid and 2 otherwise."""
    stream = sys.stdout if out is None else out
    count, errors = check_files(paths)
    for error in errors:
        print(error, file=stream)
    if errors:
        files = len({error.file for error in errors})
        print(
            f"{len(errors)} error{'s' * (len(errors) != 1)} in {files} "
            f"file{'s' * (files != 1)} ({count} checked)",
            file=stream,
        )
        return EXIT_INVALID
    print(f"{count} config file{'s' * (count != 1)} valid", file=stream)
    return EXIT_OK


def main(argv: list[str]) -> int:
    """``companion check FILE...``: the command-line entry point."""
    parser = argparse.ArgumentParser(
        prog="companion check",
        description="Validate config files (directories are searched for *.yaml). "
        "Exit 0 when all are valid, 2 otherwise, printing file:line: field: message.",
    )
    parser.add_argument("paths", nargs="+", metavar="FILE", help="config file or directory")
    args = parser.parse_args(argv)
    return run_check(args.paths)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
