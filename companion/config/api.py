"""Loading config files into validated models, the kind registry, and error translation.

A config document names its schema with a top-level ``kind:`` key. Modules register the kinds
they own with :func:`register_kind`; :func:`load_config` dispatches on ``kind``,
:func:`load_as` validates against a given model. Validation errors from pydantic are mapped back
to the file and line of the offending key through the marks recorded by
:func:`~companion.config.loader.load_document`.
"""

from __future__ import annotations

import difflib
import os
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from companion.config.errors import ConfigError, ConfigErrors
from companion.config.loader import Document, Loc, format_loc, load_document
from companion.config.problems import FieldProblems

__all__ = [
    "ConfigError",
    "ConfigErrors",
    "Loaded",
    "get_kind",
    "known_kinds",
    "load",
    "load_as",
    "load_config",
    "field_problems",
    "register_kind",
    "validate_document",
]

M = TypeVar("M", bound=BaseModel)

#: What a kind is validated with: a pydantic model, or a callable ``loader(path) -> object``
#: that raises :class:`ConfigError` (or ``ValueError``) for a bad file.
KindSchema = type[BaseModel] | Callable[[Path], Any]

_KINDS: dict[str, KindSchema] = {}


def register_kind(name: str, schema: KindSchema, *, replace: bool = False) -> None:
    """Register ``schema`` for documents whose top-level ``kind:`` is ``name``.

    ``schema`` is a pydantic model class (ideally deriving from
    :class:`companion.config.types.ConfigModel`; a ``kind`` field is optional) or a callable
    taking the file's :class:`~pathlib.Path` and returning the loaded object. Registering the same
    schema twice is harmless; registering a different one for a taken name raises ``ValueError``
    unless ``replace`` is true.
    """
    if not isinstance(name, str) or not name:
        raise ValueError("a kind name must be a non-empty string")
    if not (isinstance(schema, type) and issubclass(schema, BaseModel)) and not callable(schema):
        raise TypeError(f"schema for kind {name!r} must be a pydantic model or a callable")
    current = _KINDS.get(name)
    if current is not None and current is not schema and not replace:
        raise ValueError(f"kind {name!r} is already registered to {current!r}")
    _KINDS[name] = schema


def known_kinds() -> tuple[str, ...]:
    """Return the registered kind names, sorted."""
    return tuple(sorted(_KINDS))


def get_kind(name: str) -> KindSchema:
    """Return the schema registered for ``name``; ``KeyError`` if there is none."""
    return _KINDS[name]


@dataclass(frozen=True)
class Loaded:
    """A validated config together with the document it came from (for cross-file checks)."""

    config: Any
    document: Document

    def line_of(self, loc: Loc) -> int:
        """Return the line at which ``loc`` was written in the file."""
        return self.document.line_of(loc)


def load_config(path: str | os.PathLike[str]) -> Any:
    """Load the file at ``path`` with the schema its ``kind:`` names.

    Raises :class:`ConfigErrors` listing every problem (file, line, field, message).
    """
    return load(path).config


def load(path: str | os.PathLike[str]) -> Loaded:
    """Like :func:`load_config`, but also return the parsed :class:`Document`."""
    document = load_document(path)
    kind = document.data.get("kind")
    known = ", ".join(known_kinds()) or "none registered"
    if "kind" not in document.data:
        raise ConfigErrors(
            [*document.problems, document.error(("kind",), f"missing; known kinds: {known}")]
        )
    if not isinstance(kind, str) or kind not in _KINDS:
        hint = ""
        if isinstance(kind, str):
            close = difflib.get_close_matches(kind, known_kinds(), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigErrors(
            [
                *document.problems,
                document.error(("kind",), f"unknown kind {kind!r}{hint}; known kinds: {known}"),
            ]
        )
    schema = _KINDS[kind]
    if isinstance(schema, type) and issubclass(schema, BaseModel):
        return Loaded(validate_document(document, schema), document)
    if document.problems:
        raise ConfigErrors(document.problems)
    return Loaded(_call_loader(schema, document.path), document)


def _call_loader(loader: Callable[[Path], Any], path: Path) -> Any:
    try:
        return loader(path)
    except ConfigErrors:
        raise
    except ConfigError as exc:
        raise ConfigErrors([exc]) from None
    except (ValueError, TypeError, KeyError) as exc:
        raise ConfigErrors([ConfigError(path, None, "", str(exc) or type(exc).__name__)]) from None


def load_as(path: str | os.PathLike[str], model: type[M], *, _stack: tuple[Path, ...] = ()) -> M:
    """Load the file at ``path`` and validate it as ``model`` (no dispatch on ``kind:``).

    A model with a ``kind`` field still checks the file's ``kind:`` against it; for one without,
    the key is ignored. Raises :class:`ConfigErrors` listing every problem.
    """
    document = load_document(path)
    return validate_document(document, model, _stack=_stack)


def validate_document(document: Document, model: type[M], *, _stack: tuple[Path, ...] = ()) -> M:
    """Validate a parsed document as ``model``; raise :class:`ConfigErrors` with every problem."""
    data = dict(document.data)
    if "kind" not in model.model_fields:
        data.pop("kind", None)
    here = Path(os.path.normpath(document.path.absolute()))
    context: dict[str, Any] = {
        "base_dir": here.parent,
        "file": here,
        "stack": (*_stack, here),
        "include_errors": [],
    }
    errors: list[ConfigError] = list(document.problems)
    result: M | None = None
    try:
        result = model.model_validate(data, context=context)
    except ValidationError as exc:
        errors.extend(translate(document, model, exc))
    errors.extend(context["include_errors"])
    if errors:
        raise ConfigErrors(errors)
    assert result is not None
    return result


def field_problems(exc: ValidationError, schema: Any) -> FieldProblems:
    """A ``ValidationError`` from validating a value as ``schema`` inside a validator, as
    :class:`FieldProblems` in :func:`translate`'s words, each at its place in the value.

    For a field whose forms pydantic could only tell apart as a union (a count or a list of
    sets): the validator picks the form and validates it itself, and the problems keep their
    places (a union's errors would name each member it tried).
    """
    problems: list[tuple[Loc, str]] = []
    for err in exc.errors(include_url=False):
        loc: Loc = tuple(err["loc"])
        inner = (err.get("ctx") or {}).get("error")
        if isinstance(inner, FieldProblems):
            problems.extend(((*loc, *sub), message) for sub, message in inner.problems)
        else:
            problems.append((loc, _message(err, schema, loc, inner)))
    return FieldProblems(*problems)


def translate(
    document: Document, model: type[BaseModel], exc: ValidationError
) -> list[ConfigError]:
    """Turn a pydantic ``ValidationError`` into :class:`ConfigError` values with lines."""
    out: list[ConfigError] = []
    for err in exc.errors(include_url=False):
        loc: Loc = tuple(err["loc"])
        ctx = err.get("ctx") or {}
        inner = ctx.get("error")
        if isinstance(inner, FieldProblems):
            for sub, message in inner.problems:
                full = (*loc, *sub)
                at = full if document.has(full) or inner.near is None else (*loc, *inner.near)
                out.append(
                    ConfigError(document.path, document.line_of(at), format_loc(full), message)
                )
            continue
        if err["type"] in ("too_short", "too_long") and _length_ok(document, loc, err):
            continue
        out.append(document.error(loc, _message(err, model, loc, inner)))
    return out


def _length_ok(document: Document, loc: Loc, err: dict[str, Any]) -> bool:
    """Tell whether the list written at ``loc`` has an acceptable length after all.

    pydantic counts only the items that validated, so a list with bad items can be reported as
    too short; the bad items are reported on their own.
    """
    try:
        written = document.value_at(loc)
    except KeyError:
        return False
    if not isinstance(written, tuple):
        return False
    ctx = err.get("ctx") or {}
    low = ctx.get("min_length", 0)
    high = ctx.get("max_length")
    return len(written) >= low and (high is None or len(written) <= high)


def _num(value: Any) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


def _got(value: Any) -> str:
    if isinstance(value, tuple | list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    if value is None:
        return "nothing (null)"
    if isinstance(value, str):
        return repr(value)
    return _num(value)


_TYPE_WORDS = {
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "string_type": "a string",
    "bool_type": "true or false",
    "tuple_type": "a list",
    "list_type": "a list",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
    "dataclass_type": "a mapping",
    "dataclass_exact_type": "a mapping",
    "path_type": "a file path",
}

_BOUNDS = {
    "greater_than": ("gt", ">"),
    "greater_than_equal": ("ge", ">="),
    "less_than": ("lt", "<"),
    "less_than_equal": ("le", "<="),
}


def _message(err: dict[str, Any], model: Any, loc: Loc, inner: Any) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    value = err.get("input")
    if kind == "missing":
        return "missing item" if loc and isinstance(loc[-1], int) else "required field is missing"
    if kind in ("extra_forbidden", "unexpected_keyword_argument"):
        return _unknown_key(model, loc)
    if kind in _TYPE_WORDS:
        return f"must be {_TYPE_WORDS[kind]} (got {_got(value)})"
    if kind in _BOUNDS:
        key, symbol = _BOUNDS[kind]
        return f"must be {symbol} {_num(ctx.get(key))} (got {_got(value)})"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected')} (got {_got(value)})"
    if kind == "finite_number":
        return f"must be a finite number (got {_got(value)})"
    if kind in ("too_short", "too_long"):
        bound = "at least" if kind == "too_short" else "at most"
        limit = ctx.get("min_length" if kind == "too_short" else "max_length")
        return (
            f"must have {bound} {limit} item{'s' * (limit != 1)} (got {ctx.get('actual_length')})"
        )
    if kind in ("value_error", "assertion_error") and inner is not None:
        return str(inner)
    return str(err.get("msg", kind))


def _unknown_key(model: Any, loc: Loc) -> str:
    key = loc[-1] if loc else "?"
    owner = _model_at(model, loc[:-1])
    if owner is None:
        return f"unknown key {key!r}"
    allowed = [name for name in _fields(owner) or {} if name != "kind" or len(loc) == 1]
    close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown key {key!r}{hint}; allowed: {', '.join(allowed)}"


def _fields(schema: Any) -> dict[str, Any] | None:
    """The fields of a model or a pydantic dataclass, by the key a file writes them under (the
    alias where there is one), with their annotations; ``None`` for any other type."""
    if isinstance(schema, type) and issubclass(schema, BaseModel):
        infos = schema.model_fields
    elif isinstance(schema, type) and hasattr(schema, "__pydantic_fields__"):
        infos = schema.__pydantic_fields__
    else:
        return None
    return {info.alias or name: info.annotation for name, info in infos.items()}


def _unwrap(annotation: Any) -> Any:
    while True:
        origin = typing.get_origin(annotation)
        if origin is typing.Annotated:
            annotation = typing.get_args(annotation)[0]
        elif origin in (typing.Union, types.UnionType):
            members = [a for a in typing.get_args(annotation) if a is not type(None)]
            if len(members) != 1:
                return annotation
            annotation = members[0]
        else:
            return annotation


def _model_at(model: Any, loc: Loc) -> type | None:
    """The model or pydantic dataclass written at ``loc`` of a ``model`` document, if any."""
    current = model
    for part in loc:
        current = _unwrap(current)
        origin = typing.get_origin(current)
        fields = _fields(current)
        if fields is not None:
            if str(part) not in fields:
                return None
            current = fields[str(part)]
        elif origin in (tuple, list) and isinstance(part, int):
            args = typing.get_args(current)
            if origin is list or (len(args) == 2 and args[1] is Ellipsis):
                current = args[0]
            elif part < len(args):
                current = args[part]
            else:
                return None
        elif origin is dict:
            current = typing.get_args(current)[1]
        else:
            return None
    current = _unwrap(current)
    return current if _fields(current) is not None else None
