"""Dotted-path patches on config documents, and errors traced back to the patch that caused them.

A scenario changes the configs it uses without copying them: ``formation.r_star: 8`` sets the
``r_star`` of a daemon config's formation, ``vehicles.0.start: [3, 4]`` the start of a
scenario's first vehicle. A path is dotted; a segment of digits is an item number in a list
(``waypoints.2``). Missing mappings on the way are created (the schema then says whether the
key may exist), a list item must exist, and a ``{file: ...}`` include on the way (a daemon
config's ``formation: {file: ../formation/table1.yaml}``) is replaced by the included file's
content so that the path reaches into it (that file's own relative paths are not rebased:
formation files have none).

Every patch remembers where it was written (:class:`Origin`: file, line, label). After the
patched document is validated, :func:`attribute` turns the schema's errors back into errors at
the patch: an error at or below (or above) a patched path is the patch's
(``x.yaml:42: overrides.1.set.formation.r_star: must be > 0``); an error elsewhere is the file's
own when the unpatched file has it too, otherwise it is put on the patches closest to it
(``... drive.max_speed_mps: makes drive.behind_speed_mps of configs/fleet/ugv-2.yaml invalid:
must be <= max_speed_mps (0.5)``).
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from companion.config.errors import ConfigError, ConfigErrors, display_path
from companion.config.loader import Document, Loc, load_document, plain

__all__ = [
    "Origin",
    "Patch",
    "PathProblem",
    "apply",
    "attribute",
    "dotted",
    "parse_field",
    "parse_path",
    "plain",
    "set_path",
]

_SEGMENT = re.compile(r"^[^.\[\]\s]+$")
#: A field name's parts: a name (with pydantic's union tags such as ``tuple[float, float]``
#: kept whole) or an item number in brackets.
_FIELD_PART = re.compile(r"([^.\[\]]+(?:\[[^\]]*[^\d\]][^\]]*\])?)|\[(\d+)\]")


def parse_path(text: str) -> Loc:
    """``"vehicles.0.start"`` -> ``("vehicles", 0, "start")``; ``ValueError`` for a path with
    an empty or malformed segment."""
    if not isinstance(text, str) or not text:
        raise ValueError(f"must be a dotted path such as formation.r_star (got {text!r})")
    loc: list[str | int] = []
    for segment in text.split("."):
        if not _SEGMENT.match(segment):
            raise ValueError(f"{text!r} is not a dotted path such as formation.r_star "
                             f"(segment {segment!r})")
        loc.append(int(segment) if segment.isdigit() else segment)
    return tuple(loc)


def dotted(loc: Loc) -> str:
    """``("vehicles", 0, "start")`` -> ``"vehicles.0.start"`` (the form patches are written in)."""
    return ".".join(str(part) for part in loc)


def parse_field(field: str) -> Loc:
    """The location a :class:`ConfigError` field names (``"vehicles[0].start"``,
    ``"params.x[1]"``) as a tuple."""
    return tuple(int(index) if index else name for name, index in _FIELD_PART.findall(field))


def _readable(loc: Loc) -> Loc:
    """``loc`` without pydantic's union tags (``start.tuple[float, float].1`` -> ``start.1``)."""
    return tuple(part for part in loc if not (isinstance(part, str) and "[" in part))


@dataclass(frozen=True)
class Origin:
    """Where a patched value was written: ``file``, ``line`` (``None`` for a patch given on
    the command line or in code) and ``label``, the dotted name it was written under
    (``overrides.1.set.formation.r_star``, ``patch duration_s``, ``vehicles.2.sysid``)."""

    file: Path
    line: int | None
    label: str

    def error(self, message: str, rest: Loc = ()) -> ConfigError:
        """A :class:`ConfigError` at this origin (``rest``: the part of the path below it)."""
        label = f"{self.label}.{dotted(rest)}" if rest else self.label
        return ConfigError(self.file, self.line, label, message)


@dataclass(frozen=True)
class Patch:
    """Set ``value`` at ``loc`` of a document; ``origin`` is where the patch was written."""

    loc: Loc
    value: Any
    origin: Origin


class PathProblem(ValueError):
    """A path that leads nowhere in a document (a missing list item, a value that is not a
    section); ``depth`` is the number of segments that did lead somewhere."""

    def __init__(self, depth: int, message: str) -> None:
        self.depth = depth
        super().__init__(message)


def _is_include(node: Any) -> bool:
    return isinstance(node, dict) and set(node) == {"file"} and isinstance(node["file"], str)


def _what(value: Any) -> str:
    if isinstance(value, bool):
        return "true or false"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    return type(value).__name__


def set_path(node: Any, loc: Loc, value: Any, base_dir: Path, depth: int = 0) -> Any:
    """A copy of ``node`` (a document's data: dicts, tuples or lists) with ``value`` at ``loc``.

    Mappings missing on the way are created; a ``{file: path}`` include on the way is replaced by
    the included file's data (its ``kind`` dropped), ``path`` relative to ``base_dir``. Raises
    :class:`PathProblem` for a list item that does not exist or a value that is not a section,
    ``ConfigErrors`` when an include cannot be read.
    """
    if depth == len(loc):
        return value
    head = loc[depth]
    if _is_include(node) and head != "file":
        path = Path(os.path.expanduser(node["file"]))
        path = Path(os.path.normpath(path if path.is_absolute() else base_dir / path))
        included = dict(load_document(path).data)
        included.pop("kind", None)
        node, base_dir = included, path.parent
    where = dotted(loc[:depth]) or "the document"
    if isinstance(node, list | tuple):
        if not isinstance(head, int):
            raise PathProblem(depth, f"{where} is a list: give an item number "
                                     f"(0..{len(node) - 1})")
        if not 0 <= head < len(node):
            raise PathProblem(depth, f"{where} has no item {head} (it has {len(node)})")
        items = list(node)
        items[head] = set_path(items[head], loc, value, base_dir, depth + 1)
        return type(node)(items)
    if node is None:
        node = {}
    if not isinstance(node, dict):
        raise PathProblem(depth, f"{where} is {_what(node)}, not a section")
    key: str | int = str(head)
    if isinstance(head, int) and head in node:
        key = head
    out = dict(node)
    out[key] = set_path(node.get(key), loc, value, base_dir, depth + 1)
    return out


def _under(loc: Loc, base: Loc) -> bool:
    return loc[: len(base)] == base


def apply(document: Document, patches: Sequence[Patch]
          ) -> tuple[Document, list[ConfigError]]:
    """``document`` with ``patches`` applied in order, and an error at the origin of each patch
    whose path leads nowhere (that patch is left out). The lines of what a patch replaced are
    forgotten (errors there belong to the patch)."""
    data = document.data
    errors: list[ConfigError] = []
    for patch in patches:
        try:
            data = set_path(data, patch.loc, plain(patch.value), document.base_dir)
        except PathProblem as exc:
            errors.append(patch.origin.error(str(exc)))
        except ConfigErrors as exc:
            errors.extend(exc.errors)
    lines = {loc: line for loc, line in document.lines.items()
             if not any(len(loc) > len(p.loc) and _under(loc, p.loc) for p in patches)}
    return Document(document.path, data, lines, document.problems), errors


def _related(a: Loc, b: Loc) -> bool:
    """Whether one location lies at or below the other."""
    n = min(len(a), len(b))
    return n > 0 and a[:n] == b[:n]


def _common(a: Loc, b: Loc) -> int:
    n = 0
    for x, y in zip(a, b, strict=False):
        if x != y:
            break
        n += 1
    return n


def _same_file(a: Path, b: Path) -> bool:
    return os.path.normpath(a.absolute()) == os.path.normpath(b.absolute())


def attribute(errors: Sequence[ConfigError], target: Path, patches: Sequence[Patch],
              unpatched: Callable[[], Sequence[ConfigError]], subject: str = ""
              ) -> list[ConfigError]:
    """Errors found validating the patched document ``target``, each put where it was caused.

    An error in another file stays as it is. An error at, below or above a patched location
    goes to the last patch there. The others are the file's own when the unpatched document
    is invalid too (``unpatched()`` returns its errors, or nothing when it is valid), in which
    case its errors are reported instead; otherwise they go to the patches sharing the longest
    leading part of their path (a check across fields, such as ``behind_speed_mps <=
    max_speed_mps``, fails where the patch did not write); ``subject`` (`` for vehicle 3``)
    then says which copy of the file it was.
    """
    if not patches:
        return list(errors)
    out: list[ConfigError] = []
    loose: list[tuple[ConfigError, Loc]] = []
    for error in errors:
        loc = parse_field(error.field)
        if not _same_file(error.file, target) or not loc:
            out.append(error)
            continue
        hits = [p for p in patches if _related(p.loc, loc)]
        if hits:
            patch = hits[-1]
            out.append(patch.origin.error(error.message, _readable(loc[len(patch.loc):])))
        else:
            loose.append((error, loc))
    if not loose:
        return out
    own = list(unpatched())
    if own:
        return out + own
    for error, loc in loose:
        best = max(_common(p.loc, loc) for p in patches)
        for patch in (p for p in patches if _common(p.loc, loc) == best):
            out.append(patch.origin.error(
                f"makes {error.field} of {display_path(error.file)} invalid{subject}: "
                f"{error.message}"))
    return out
