"""MAVLink 2 signing of the field bus: fleet key, link id, monotonic persisted timestamps.

Wire rules (MAVLink 2 message signing): a signed frame carries ``link_id`` (uint8), a 48-bit
timestamp in 10 microsecond units since 2015-01-01T00:00:00Z, and the first 6 bytes of
``SHA-256(key + header + payload + crc + link_id + timestamp)``. A receiver keeps the last timestamp
per stream ``(link_id, sysid, compid)`` and accepts only newer ones.

Timestamps here only rise, across restarts too: :class:`TimestampStore` persists a *reservation*
(a value ``reserve_s`` ahead of the last timestamp used) before any frame uses a timestamp at or
past half of it, and a restarted sender starts at the reservation. So a timestamp is never used
twice and a captured frame can never become valid again. The wall clock is a parameter
(``wall_clock``), never read inside: the daemon passes ``time.time``, the lockstep world its own.
"""

from __future__ import annotations

import hashlib
import os
import stat
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

#: 2015-01-01T00:00:00Z in Unix seconds: the epoch of MAVLink signing timestamps
MAVLINK_SIGNING_EPOCH = 1420070400
#: signing timestamps count 10 microsecond ticks
TICKS_PER_SECOND = 100_000
KEY_LENGTH = 32


class SigningError(ValueError):
    """A key or timestamp file that cannot be used; the message names the file."""


def mavlink_timestamp(unix_time: float) -> int:
    """Unix seconds -> MAVLink signing timestamp (10 us ticks since 2015-01-01, never negative)."""
    return max(0, int((unix_time - MAVLINK_SIGNING_EPOCH) * TICKS_PER_SECOND))


def passphrase_key(passphrase: str) -> bytes:
    """The 32-byte key of a passphrase: SHA-256 of its UTF-8 bytes (as MAVProxy's signing setup)."""
    if not passphrase:
        raise SigningError("empty signing passphrase")
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def load_key_file(path: str | os.PathLike[str]) -> bytes:
    """Read a 32-byte fleet key: 32 raw bytes, or 64 hex digits (surrounding whitespace allowed).

    Refuses a file that group or others may read or write (any of mode bits 077), and anything
    that is not a regular file.
    """
    p = Path(path)
    try:
        st = p.stat()
    except OSError as exc:
        raise SigningError(f"{p}: cannot read signing key file: {exc.strerror}") from exc
    if not stat.S_ISREG(st.st_mode):
        raise SigningError(f"{p}: signing key file is not a regular file")
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o077:
        raise SigningError(
            f"{p}: signing key file is accessible by group or others (mode {mode:04o}); "
            f"run: chmod 600 {p}"
        )
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise SigningError(f"{p}: cannot read signing key file: {exc.strerror}") from exc
    if len(data) == KEY_LENGTH:
        return data
    try:
        text = data.decode("ascii").strip()
        key = bytes.fromhex(text)
    except (UnicodeDecodeError, ValueError):
        key = b""
    if len(key) != KEY_LENGTH:
        raise SigningError(
            f"{p}: signing key file must hold {KEY_LENGTH} raw bytes or {2 * KEY_LENGTH} hex "
            f"digits (found {len(data)} bytes)"
        )
    return key


class TimestampStore:
    """A file holding one decimal integer: the signing timestamp reserved so far.

    Writes are atomic (temporary file in the same directory, fsync, rename, fsync of the
    directory), so a power cut leaves either the old or the new reservation.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)

    def load(self) -> int:
        """The persisted reservation, 0 when the file does not exist yet."""
        try:
            text = self.path.read_text(encoding="ascii").strip()
        except FileNotFoundError:
            return 0
        except (OSError, UnicodeDecodeError) as exc:
            raise SigningError(f"{self.path}: cannot read signing timestamp file: {exc}") from exc
        try:
            value = int(text)
        except ValueError as exc:
            raise SigningError(
                f"{self.path}: signing timestamp file does not hold an integer: {text[:32]!r}"
            ) from exc
        if value < 0:
            raise SigningError(f"{self.path}: negative signing timestamp {value}")
        return value

    def save(self, value: int) -> None:
        directory = self.path.parent
        directory.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        try:
            os.write(fd, f"{int(value)}\n".encode("ascii"))
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, self.path)
        dir_fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)


class FleetSigning:
    """Signing policy of one vehicle on the field bus (one per MAVLink object that sends).

    ``key``: the 32-byte fleet key (:func:`load_key_file` or :func:`passphrase_key`).
    ``link_id``: this vehicle's signing link id (0..255; by convention its system id).
    ``wall_clock``: Unix seconds (``time.time`` in a daemon).
    ``store``: where reservations persist; ``None`` keeps them in memory (tests, lockstep).
    ``reserve_s``: how far ahead of the last used timestamp a reservation reaches.
    ``new_stream_window_s``: a stream not seen before is accepted only if its timestamp is at
    most this far behind our wall clock (MAVLink's rule, 60 s) and, since a receiver keeps the
    streams it has seen in memory only, no older than this object's creation (the receiver's
    start) less ``start_skew_s`` (the clock difference tolerated between two vehicles): frames
    recorded before a receiver restarted are replays to it, whatever the 60 s window allows.
    A sender whose clock lags by more than ``start_skew_s`` is heard once its timestamps pass
    the receiver's start (docs/protocol.md).
    ``allow_unsigned``: take unsigned frames too (counted as ``unsigned_accepted``); wrongly
    signed and replayed frames are dropped regardless.
    """

    def __init__(
        self,
        key: bytes,
        link_id: int,
        wall_clock: Callable[[], float],
        store: TimestampStore | None = None,
        reserve_s: float = 30.0,
        new_stream_window_s: float = 60.0,
        allow_unsigned: bool = False,
        start_skew_s: float = 2.0,
    ) -> None:
        if len(key) != KEY_LENGTH:
            raise SigningError(f"signing key must be {KEY_LENGTH} bytes, got {len(key)}")
        if not 0 <= link_id <= 255:
            raise SigningError(f"signing link id must be 0..255, got {link_id}")
        if reserve_s <= 0 or new_stream_window_s <= 0 or start_skew_s < 0:
            raise SigningError("reserve_s and new_stream_window_s must be positive, "
                               "start_skew_s not negative")
        self.key = bytes(key)
        self.link_id = int(link_id)
        self.wall_clock = wall_clock
        self.store = store
        self.reserve = int(reserve_s * TICKS_PER_SECOND)
        self.new_stream_window = int(new_stream_window_s * TICKS_PER_SECOND)
        self.allow_unsigned = bool(allow_unsigned)
        self.reserved = store.load() if store is not None else 0
        self.reservations_written = 0
        self.start_skew = int(start_skew_s * TICKS_PER_SECOND)
        self.started = self.wall_timestamp()

    def wall_timestamp(self) -> int:
        return mavlink_timestamp(self.wall_clock())

    def initial_timestamp(self) -> int:
        """Where a (re)started sender begins: past everything a previous run may have used."""
        return max(self.wall_timestamp(), self.reserved)

    def before_send(self, signing: Any) -> None:
        """Called with a pymavlink ``MAVLinkSigning`` before each frame is packed: follow the wall
        clock, and persist a new reservation (write-ahead) when the next timestamp nears it."""
        ts = max(signing.timestamp, self.wall_timestamp())
        signing.timestamp = ts
        if ts >= self.reserved - self.reserve // 2:
            self.reserved = ts + self.reserve
            if self.store is not None:
                self.store.save(self.reserved)
            self.reservations_written += 1

    def acceptable_new_stream(self, timestamp: int) -> bool:
        """Whether a stream first seen with ``timestamp`` is taken (not a replay): within the
        new-stream window of our wall clock and not from before our start (less the skew)."""
        return (timestamp + self.new_stream_window >= self.wall_timestamp()
                and timestamp + self.start_skew >= self.started)


def make_signing(
    link_id: int,
    wall_clock: Callable[[], float],
    key_file: str | os.PathLike[str] | None = None,
    passphrase: str | None = None,
    timestamp_file: str | os.PathLike[str] | None = None,
    allow_unsigned: bool = False,
) -> FleetSigning:
    """A :class:`FleetSigning` from the config's terms (``links.bus.signing``): exactly one of
    ``key_file`` and ``passphrase``; ``timestamp_file`` ``None`` keeps timestamps in memory."""
    if (key_file is None) == (passphrase is None):
        raise SigningError("give exactly one of key_file and passphrase")
    key = load_key_file(key_file) if key_file is not None else passphrase_key(str(passphrase))
    store = TimestampStore(timestamp_file) if timestamp_file is not None else None
    return FleetSigning(key, link_id, wall_clock, store=store, allow_unsigned=allow_unsigned)


def default_timestamp_file(sysid: int, env: Mapping[str, str] | None = None) -> Path:
    """``$STATE_DIRECTORY/signing-<sysid>.ts`` (systemd's StateDirectory=, the first if several),
    else ``/var/lib/companion/signing-<sysid>.ts``."""
    env = os.environ if env is None else env
    state = env.get("STATE_DIRECTORY", "").split(":")[0] or "/var/lib/companion"
    return Path(state) / f"signing-{int(sysid)}.ts"
