"""YAML loading that remembers where every key and every list item was written.

:func:`load_document` parses a file with PyYAML's safe loader, node by node, and returns a
:class:`Document`: the plain data (mappings as ``dict``, sequences as ``tuple`` so that they fit
frozen models) together with the 1-based line of every mapping key and sequence item, keyed by
its path from the root, e.g. ``("links", "bus", "send_to", 1)``. Problems with the file itself
(not found, unreadable, YAML syntax, empty, not a mapping at the top, duplicate keys) become
:class:`~companion.config.errors.ConfigError` values that also carry file and line.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from companion.config.errors import ConfigError, ConfigErrors

#: A path into a document: mapping keys and sequence indices from the root.
Loc = tuple[str | int, ...]

#: Files larger than this are refused (a config is a few kB; this guards against mistakes).
MAX_CONFIG_BYTES = 4 * 1024 * 1024

_MAX_DEPTH = 64
_MAX_NODES = 100_000
_MERGE_TAG = "tag:yaml.org,2002:merge"


def plain(value: Any) -> Any:
    """``value`` in the form the loader gives: lists as tuples, mappings as dicts (a document
    built in code, or a value patched into one)."""
    if isinstance(value, list | tuple):
        return tuple(plain(v) for v in value)
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    return value


def format_loc(loc: Loc) -> str:
    """Return the dotted field name of ``loc``.

    ``("convoy", "waypoints", 2)`` gives ``convoy.waypoints[2]``.
    """
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


@dataclass(frozen=True)
class Document:
    """A parsed YAML file: its data, the line of every key and item, and problems found.

    ``problems`` lists recoverable problems (duplicate keys) found while parsing; the data then
    holds the last value given, and validation still runs so that all problems are reported.
    """

    path: Path
    data: Any
    lines: Mapping[Loc, int]
    problems: tuple[ConfigError, ...] = field(default=())

    @property
    def base_dir(self) -> Path:
        """The directory that relative paths inside this document are resolved against."""
        return self.path.parent

    def line_of(self, loc: Loc) -> int:
        """Return the line of ``loc``, or of its nearest written ancestor (line 1 for the root)."""
        for end in range(len(loc), 0, -1):
            line = self.lines.get(tuple(loc[:end]))
            if line is not None:
                return line
        return self.lines.get((), 1)

    def value_at(self, loc: Loc) -> Any:
        """Return the value written at ``loc``; ``KeyError`` when it was not written."""
        value = self.data
        for part in loc:
            in_mapping = isinstance(value, dict) and part in value
            in_sequence = isinstance(value, tuple) and isinstance(part, int)
            if not (in_mapping or (in_sequence and 0 <= part < len(value))):
                raise KeyError(loc)
            value = value[part]
        return value

    def has(self, loc: Loc) -> bool:
        """Tell whether ``loc`` was written in the file."""
        return tuple(loc) in self.lines

    def error(self, loc: Loc, message: str) -> ConfigError:
        """Build a :class:`ConfigError` for ``loc`` in this document."""
        return ConfigError(self.path, self.line_of(loc), format_loc(loc), message)


class _SafeLoader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads YAML 1.2 floats without a dot, such as ``1e-4``."""


_SafeLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


class _Builder:
    """Turns a composed YAML node tree into plain data, recording lines and duplicate keys."""

    def __init__(self, path: Path, loader: _SafeLoader) -> None:
        self.path = path
        self.loader = loader
        self.lines: dict[Loc, int] = {}
        self.problems: list[ConfigError] = []
        self.nodes = 0
        self.merged: dict[int, int] = {}

    def build(self, node: yaml.Node, loc: Loc, depth: int = 0) -> Any:
        self.nodes += 1
        if self.nodes > _MAX_NODES:
            raise ConfigErrors(
                [ConfigError(self.path, _line(node), format_loc(loc), "too many values (aliases?)")]
            )
        if depth > _MAX_DEPTH:
            raise ConfigErrors(
                [ConfigError(self.path, _line(node), format_loc(loc), "nested too deeply")]
            )
        if isinstance(node, yaml.MappingNode):
            return self._mapping(node, loc, depth)
        if isinstance(node, yaml.SequenceNode):
            items = []
            for index, item in enumerate(node.value):
                self.lines[(*loc, index)] = _line(item)
                items.append(self.build(item, (*loc, index), depth + 1))
            return tuple(items)
        return self.loader.construct_object(node, deep=True)

    def _mapping(self, node: yaml.MappingNode, loc: Loc, depth: int) -> dict[Any, Any]:
        merged = self.merged.get(id(node))
        if merged is None:
            explicit = sum(1 for key, _ in node.value if key.tag != _MERGE_TAG)
            self.loader.flatten_mapping(node)
            merged = self.merged[id(node)] = len(node.value) - explicit
        result: dict[Any, Any] = {}
        first_line: dict[Any, int] = {}
        for index, (key_node, value_node) in enumerate(node.value):
            if not isinstance(key_node, yaml.ScalarNode):
                self.problems.append(
                    ConfigError(
                        self.path, _line(key_node), format_loc(loc), "a key must be a plain scalar"
                    )
                )
                continue
            key = self.loader.construct_object(key_node)
            if not isinstance(key, str | int) or isinstance(key, bool):
                key = str(key_node.value)
            key_loc = (*loc, key)
            if index < merged:
                first_line.pop(key, None)
            elif key in first_line:
                self.problems.append(
                    ConfigError(
                        self.path,
                        _line(key_node),
                        format_loc(key_loc),
                        f"duplicate key {key!r} (first given at line {first_line[key]})",
                    )
                )
            if index >= merged:
                first_line.setdefault(key, _line(key_node))
            self.lines[key_loc] = _line(key_node)
            result[key] = self.build(value_node, key_loc, depth + 1)
        return result


def _line(node: yaml.Node) -> int:
    return node.start_mark.line + 1


def _kind_of(value: Any) -> str:
    if isinstance(value, tuple):
        return "a list"
    if value is None:
        return "null"
    return f"a {type(value).__name__} ({value!r})"


def load_document(path: str | os.PathLike[str]) -> Document:
    """Parse the YAML file at ``path`` into a :class:`Document` whose top level is a mapping.

    Raises :class:`ConfigErrors` when the file is missing or unreadable, is not valid YAML (the
    error gives the line), is empty, or holds something other than a mapping at the top.
    Duplicate keys do not raise here; they are listed in ``Document.problems``.
    """
    p = Path(path)
    try:
        if p.is_dir():
            raise ConfigErrors([ConfigError(p, None, "", "is a directory, not a config file")])
        if p.stat().st_size > MAX_CONFIG_BYTES:
            raise ConfigErrors(
                [ConfigError(p, None, "", f"file is larger than {MAX_CONFIG_BYTES} bytes")]
            )
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigErrors([ConfigError(p, None, "", "file not found")]) from None
    except UnicodeDecodeError as exc:
        raise ConfigErrors([ConfigError(p, None, "", f"not UTF-8 text ({exc.reason})")]) from None
    except OSError as exc:
        raise ConfigErrors([ConfigError(p, None, "", f"cannot read: {exc.strerror}")]) from None
    return parse_document(text, p)


def parse_document(text: str, path: str | os.PathLike[str]) -> Document:
    """Parse ``text``, the YAML of the config file ``path``, as :func:`load_document` does.

    ``path`` names the document in errors and is the directory its relative paths are resolved
    against; it need not exist (a document written in code or received as text).
    """
    p = Path(path)
    loader = _SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise ConfigErrors([ConfigError(p, 1, "", "file is empty")])
        builder = _Builder(p, loader)
        builder.lines[()] = _line(node)
        data = builder.build(node, ())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        what = " ".join(part for part in (exc.context, exc.problem) if part)
        raise ConfigErrors(
            [ConfigError(p, line, "", f"YAML syntax error: {what or 'invalid YAML'}")]
        ) from None
    except yaml.YAMLError as exc:
        raise ConfigErrors([ConfigError(p, None, "", f"YAML error: {exc}")]) from None
    finally:
        loader.dispose()

    if not isinstance(data, dict):
        raise ConfigErrors(
            [
                ConfigError(
                    p, _line(node), "", f"the top level must be a mapping, not {_kind_of(data)}"
                )
            ]
        )
    return Document(path=p, data=data, lines=builder.lines, problems=tuple(builder.problems))


def parse_value(text: str) -> Any:
    """One YAML value as a config file would give it (``8``, ``[3, 4]``, ``{a: 1}``, ``1e-4``).

    Lists are lists here (a value to patch into a document, not a document); ``ValueError``
    names the YAML problem of text that is not YAML.
    """
    try:
        return yaml.load(text, Loader=_SafeLoader)
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise ValueError(f"{problem}: {text!r}") from None
