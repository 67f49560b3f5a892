"""Building blocks of the config schemas: the base model, constrained types and field problems.

Models derive from :class:`ConfigModel`: frozen, unknown keys forbidden, strict types (``"abc"``
is never turned into a number, ``2.0`` is not an integer, ``"yes"`` is not a boolean), no NaN or
infinity. Lists in YAML arrive as tuples (see :mod:`companion.config.loader`), so sequence
fields are ``tuple[...]``.

Cross-field checks raise :class:`~companion.config.problems.FieldProblems` (re-exported here
with ``problems_from``), which names the offending fields relative to the model being
validated, so that the error points at the right key and line.
"""

from __future__ import annotations

import ipaddress
import os
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationInfo

from companion.config.api import ConfigErrors, load_as
from companion.config.errors import display_path
from companion.config.problems import FieldProblems, problems_from

__all__ = [
    "PARAMS",
    "Channel",
    "ComponentId",
    "ConfigModel",
    "ConfigPath",
    "ConnectionString",
    "ExistingFile",
    "FieldProblems",
    "HostPort",
    "NonNegativeFloat",
    "PathReference",
    "Port",
    "PositiveFloat",
    "PulseUs",
    "RateHz",
    "SysId",
    "include",
    "param",
    "problems_from",
    "recording_references",
    "resolve_path",
]


class ConfigModel(BaseModel):
    """Base of every config model: frozen, strict, unknown keys refused, finite numbers only."""

    model_config = ConfigDict(
        extra="forbid",
        frozen=True,
        strict=True,
        allow_inf_nan=False,
        validate_default=False,
    )


#: The pydantic config of a parameter dataclass, the plain object a simulation or control core
#: takes which validates itself when built in code too: ``@pydantic.dataclasses.dataclass(
#: frozen=True, config=PARAMS)``. The rules are :class:`ConfigModel`'s (unknown keys refused,
#: finite numbers only), but strictness is per field (:func:`param`, ``Strict()`` on tuple
#: items): a strict dataclass takes no mapping for a nested dataclass, so a file's section could
#: not be validated. Fields named after a Python keyword carry an alias (``class_``: ``class``).
PARAMS = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)


def param(
    default: Any,
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    alias: str | None = None,
) -> Any:
    """A strictly typed field of a parameter dataclass (:data:`PARAMS`) with its bounds.

    Strict as in :class:`ConfigModel`: a number field takes an int or a float (stored as a
    float), never a bool or a string; an int field takes no float.
    """
    return Field(default, strict=True, ge=ge, gt=gt, le=le, lt=lt, alias=alias)


def _context(info: ValidationInfo) -> dict[str, Any]:
    return info.context if isinstance(info.context, dict) else {}


#: A path as a config names it: (the file naming it, the value as written, the resolved path).
PathReference = tuple[Path | None, str, Path]

_REFERENCES: ContextVar[list[PathReference] | None] = ContextVar("path_references", default=None)


@contextmanager
def recording_references() -> Iterator[list[PathReference]]:
    """Collect every path the validators resolve while the block runs, included files' too.

    ``companion config install`` learns this way which files a config references, whatever
    field names them, without a list of path fields to keep in step with the schemas.
    """
    found: list[PathReference] = []
    token = _REFERENCES.set(found)
    try:
        yield found
    finally:
        _REFERENCES.reset(token)


def resolve_path(value: str, info: ValidationInfo) -> Path:
    """Resolve ``value`` against the directory of the file being validated (or the cwd)."""
    path = Path(os.path.expanduser(value))
    if not path.is_absolute():
        base = _context(info).get("base_dir")
        path = (Path(base) if base is not None else Path.cwd()) / path
    path = Path(os.path.normpath(path))
    found = _REFERENCES.get()
    if found is not None:
        found.append((_context(info).get("file"), value, path))
    return path


def _path_string(value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"must be a file path (got {value!r})")
    return value


def _any_path(value: Any, info: ValidationInfo) -> Any:
    if isinstance(value, Path):
        return value
    return resolve_path(_path_string(value), info)


def _existing_file(value: Any, info: ValidationInfo) -> Any:
    path = value if isinstance(value, Path) else resolve_path(_path_string(value), info)
    if not path.exists():
        raise ValueError(f"file not found: {display_path(path)}")
    if not path.is_file():
        raise ValueError(f"not a regular file: {display_path(path)}")
    return path


#: A path, resolved relative to the config file that names it; it need not exist.
ConfigPath = Annotated[Path, BeforeValidator(_any_path)]
#: A path to a file that must exist, resolved relative to the config file that names it.
ExistingFile = Annotated[Path, BeforeValidator(_existing_file)]

PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
#: A MAVLink system id.
SysId = Annotated[int, Field(ge=1, le=255)]
#: A MAVLink component id.
ComponentId = Annotated[int, Field(ge=1, le=255)]
#: A TCP/UDP port.
Port = Annotated[int, Field(ge=1, le=65535)]
#: A 1-based RC channel as in RC_CHANNELS_OVERRIDE (18 channels).
Channel = Annotated[int, Field(ge=1, le=18)]
#: A servo pulse width in microseconds.
PulseUs = Annotated[int, Field(ge=800, le=2200)]
#: A rate in hertz.
RateHz = Annotated[float, Field(gt=0, le=1000)]

_HOSTNAME = re.compile(
    r"^(?=.{1,253}$)[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
    r"(\.[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*$"
)


def _host_problem(host: str) -> str | None:
    if re.fullmatch(r"[0-9.]+", host):
        try:
            ipaddress.IPv4Address(host)
        except ValueError:
            return f"{host!r} is not a valid IPv4 address"
        return None
    if _HOSTNAME.match(host) is None:
        return f"{host!r} is not a valid host name or IPv4 address"
    return None


def _port_problem(port: str) -> str | None:
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        return f"port must be an integer 1..65535 (got {port!r})"
    return None


def _host_port(value: Any) -> Any:
    if not isinstance(value, str):
        raise ValueError(f"must be a 'host:port' string (got {value!r})")
    host, sep, port = value.rpartition(":")
    if not sep or not host:
        raise ValueError(f"must be 'host:port', e.g. '127.0.0.1:14600' (got {value!r})")
    problem = _host_problem(host) or _port_problem(port)
    if problem:
        raise ValueError(f"{problem} in {value!r}")
    return value


#: ``"host:port"``: an IPv4 address (broadcast addresses included) or host name, and a port.
HostPort = Annotated[str, BeforeValidator(_host_port)]

_NETWORK_SCHEMES = ("udpin", "udpout", "udpbcast", "udp", "tcpin", "tcp")
_SERIAL = re.compile(r"^(?P<device>/[^,\s]+|COM[0-9]+)(,(?P<baud>[0-9]+))?$")
_CONNECTION_FORMS = (
    "udpin:HOST:PORT, udpout:HOST:PORT, udp:HOST:PORT, udpbcast:HOST:PORT, tcp:HOST:PORT, "
    "tcpin:HOST:PORT or a serial device with optional baud rate such as /dev/ttyAMA0,921600"
)


def _connection(value: Any) -> Any:
    if not isinstance(value, str):
        raise ValueError(f"must be a pymavlink connection string (got {value!r})")
    scheme, sep, rest = value.partition(":")
    if sep and scheme in _NETWORK_SCHEMES:
        host, sep2, port = rest.rpartition(":")
        problem = (
            (None if sep2 and host else f"expected {scheme}:HOST:PORT")
            or _host_problem(host)
            or _port_problem(port)
        )
        if problem:
            raise ValueError(f"bad connection string {value!r}: {problem}")
        return value
    match = _SERIAL.match(value)
    if match is None:
        raise ValueError(f"bad connection string {value!r}: expected {_CONNECTION_FORMS}")
    baud = match.group("baud")
    if baud is not None and not 50 <= int(baud) <= 20_000_000:
        raise ValueError(f"bad connection string {value!r}: baud rate {baud} is out of range")
    return value


#: A pymavlink connection string (network form or serial device with ``,baud``).
ConnectionString = Annotated[str, BeforeValidator(_connection)]


def include(model: type[BaseModel]) -> Any:
    """Return a field type that takes ``model`` inline or from ``{file: relative/path.yaml}``.

    The referenced file is loaded with :func:`companion.config.load_as` relative to the file
    that references it; its own errors are reported under its own name, and the reference is
    reported as invalid in the referencing file.
    """
    return Annotated[model, BeforeValidator(_include_loader(model))]


def _include_loader(model: type[BaseModel]) -> Callable[[Any, ValidationInfo], Any]:
    def load(value: Any, info: ValidationInfo) -> Any:
        if not isinstance(value, dict) or "file" not in value:
            return value
        others = sorted(str(key) for key in value if key != "file")
        if others:
            raise FieldProblems(((others[0],), "give either 'file:' or inline values, not both"))
        ref = value["file"]
        if not isinstance(ref, str) or not ref.strip():
            raise FieldProblems((("file",), f"must be a file path (got {ref!r})"))
        path = resolve_path(ref, info)
        context = _context(info)
        stack = tuple(context.get("stack", ()))
        if path in stack:
            raise FieldProblems((("file",), f"include cycle: {display_path(path)} includes itself"))
        if not path.is_file():
            raise FieldProblems((("file",), f"file not found: {display_path(path)}"))
        try:
            return load_as(path, model, _stack=stack)
        except ConfigErrors as exc:
            context.setdefault("include_errors", []).extend(exc.errors)
            count = len(exc.errors)
            raise FieldProblems(
                (
                    ("file",),
                    f"{path.name} is invalid ({count} error{'s' * (count != 1)}, "
                    "reported under its own name)",
                )
            ) from None

    return load
