"""What the emulated autopilot does with the bytes it receives: parsing and the dispatch table.

:func:`receive` reads every datagram (or stream chunk) waiting on the vehicle's endpoint,
decodes it and hands each message to its handler in :data:`HANDLERS` (message type -> handler);
a type with no handler is counted ``stats["unhandled"]``. Malformed input is counted in
``stats["malformed"]`` and dropped, never fatal: a frame left incomplete at the end of a datagram
is dropped with it, so that it cannot swallow the start of the next one.

Decoding takes the fastest way that leaves pymavlink's parser exactly as ``parse_buffer`` would
(its counters, its expected length): whole valid unsigned RC_CHANNELS_OVERRIDE frames (what a
companion sends every loop) straight from their payloads (:func:`fast_rc_overrides`), other
whole frames through ``companion.link.mavlink.decode_frames``, the rest through pymavlink.

Commands that change state (arm, mode, parameters, guided targets) are taken only from a
trusted system id (SYSID_ENFORCE, SYSID_MYGCS), RC overrides only from SYSID_MYGCS; requests
that only read are served to anyone. Messages addressed to another system or component are
counted ``stats["ignored_target"]``.
"""

from __future__ import annotations

from collections.abc import Callable
from operator import attrgetter
from typing import TYPE_CHECKING, Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.link import codec
from companion.link.mavlink import decode_frames
from sitl.autopilot import ftp, mission
from sitl.autopilot.commands import handle_command, handle_set_mode
from sitl.autopilot.params import decode_param_id
from sitl.autopilot.rc import NUM_CHANNELS
from sitl.autopilot.telemetry import LAYOUT

if TYPE_CHECKING:
    from sitl.autopilot.vehicle import SimVehicle

__all__ = ["HANDLERS", "fast_rc_overrides", "parse", "receive", "reset_parser"]

_RC_OVERRIDE = codec.layout(mavlink, mavlink.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE)
_RC_OVERRIDE_ID0 = mavlink.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE  # < 256: one id byte, then 0, 0
_RC_CHANNELS = attrgetter(*(f"chan{i}_raw" for i in range(1, NUM_CHANNELS + 1)))
_MAGIC_V2 = mavlink.PROTOCOL_MARKER_V2
#: what a handler may raise on a message whose fields are out of range: counted malformed
_BAD_FIELDS = (ValueError, TypeError, AttributeError, OverflowError, KeyError)

#: handler(vehicle, message, now)
Handler = Callable[["SimVehicle", Any, float], None]


def receive(v: SimVehicle, now: float) -> None:
    """Handle every message waiting on ``v``'s endpoint.

    RC overrides take ``v._fast_frames`` (:func:`fast_rc_overrides`, replaceable on one vehicle
    to compare it with the pymavlink path); the rest :func:`parse` and :data:`HANDLERS`.
    """
    try:
        chunks = v.endpoint.recv_bytes()
    except OSError:
        v.stats["malformed"] += 1
        return
    datagram = bool(getattr(v.endpoint, "datagram", True))
    for chunk in chunks:
        chunk = bytes(chunk)
        done = v._fast_frames(chunk, now)
        msgs: list[Any] = []
        if done < len(chunk):
            try:
                msgs = parse(v.mav, chunk[done:] if done else chunk)
            except Exception:  # noqa: BLE001 - malformed input is counted, never fatal
                v.stats["malformed"] += 1
                reset_parser(v.mav)
                continue
        if datagram and reset_parser(v.mav):
            # A frame left incomplete at the end of a datagram is truncated: dropped, so
            # that it cannot swallow the start of the next datagram.
            v.stats["malformed"] += 1
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                v.stats["malformed"] += 1
                continue
            v.stats["rx_messages"] += 1
            try:
                dispatch(v, msg, now)
            except _BAD_FIELDS:
                v.stats["malformed"] += 1


def fast_rc_overrides(v: SimVehicle, data: bytes, now: float) -> int:
    """Handle the whole, valid, unsigned RC_CHANNELS_OVERRIDE frames at the start of ``data``
    (what a companion sends every loop) straight from their payloads, without message
    objects; how many bytes they took. Anything else stops it, for :func:`parse` to decode.

    The parser's counters and state end as pymavlink's ``parse_char`` would leave them
    (``total_packets_received``, ``total_bytes_received``, the expected length), as
    ``decode_frames`` does. Only on an idle parser of an unsigned link: a signed link needs
    pymavlink's checks.
    """
    mav = v.mav
    if mav.callback is not None or mav.buf_index != len(mav.buf) \
            or mav.signing.secret_key is not None:
        return 0
    layout = _RC_OVERRIDE
    n = len(data)
    i = 0
    while i + 12 <= n and data[i] == _MAGIC_V2 and data[i + 2] == 0 \
            and data[i + 7] == _RC_OVERRIDE_ID0 and data[i + 8] == 0 and data[i + 9] == 0:
        end = i + 12 + data[i + 1]
        if end > n or layout.crc(data[i + 1:end - 2]) != data[end - 2] | (data[end - 1] << 8):
            break
        values = layout.unpack(data[i + 10:end - 2])
        src_sys = data[i + 5]
        mav.total_packets_received += 1
        i = end
        v.stats["rx_messages"] += 1
        try:
            rc_override(v, src_sys, values[0], values[1], values[2:], now)
        except _BAD_FIELDS:
            v.stats["malformed"] += 1
    if i:
        mav.total_bytes_received += i
        mav.have_prefix_error = False
        mav.expected_length = mavlink.HEADER_LEN_V2 + 2
    return i


def parse(mav: Any, data: bytes) -> list[Any]:
    """``mav.parse_buffer(data)`` as a list; whole valid frames at the start of ``data`` are
    decoded by ``decode_frames`` (the same messages and parser state), the rest by pymavlink."""
    msgs: list[Any] = []
    if mav.callback is None and mav.buf_index == len(mav.buf):
        done = decode_frames(mav, mavlink, data, msgs)
        if done:
            data = data[done:]
            if not data:
                return msgs
    msgs.extend(mav.parse_buffer(data) or [])
    return msgs


def reset_parser(mav: Any) -> int:
    """Discard a partial frame; how many bytes were pending."""
    pending = mav.buf_len()
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = mavlink.HEADER_LEN_V1 + 2
    mav.have_prefix_error = False
    return pending


def dispatch(v: SimVehicle, msg: Any, now: float) -> None:
    """Hand ``msg`` to its handler (``stats["unhandled"]`` when it has none)."""
    handler = HANDLERS.get(msg.get_type())
    if handler is None:
        v.stats["unhandled"] += 1
        return
    handler(v, msg, now)


def _for_me(v: SimVehicle, msg: Any) -> bool:
    return v.targets_me(getattr(msg, "target_system", 0), getattr(msg, "target_component", 0))


def rc_override(v: SimVehicle, src_sys: int, target_system: int, target_component: int,
                chans: tuple[int, ...], now: float) -> None:
    """RC_CHANNELS_OVERRIDE: the 18 ``chanN_raw``, taken from SYSID_MYGCS only."""
    if not v.targets_me(target_system, target_component):
        return
    if src_sys != int(v.params["SYSID_MYGCS"]):
        v.stats["rc_rejected_sysid"] += 1
        v.rc.rejected_sysid += 1
        return
    v.rc.apply(chans, now)
    v.stats["rc_accepted"] += 1


def _heartbeat(v: SimVehicle, msg: Any, now: float) -> None:
    """A ground station's or companion's HEARTBEAT: nothing to do."""


def _rc_channels_override(v: SimVehicle, msg: Any, now: float) -> None:
    rc_override(v, msg.get_srcSystem(), msg.target_system, msg.target_component,
                _RC_CHANNELS(msg), now)


def _command(v: SimVehicle, msg: Any, now: float) -> None:
    """COMMAND_LONG and COMMAND_INT: :func:`sitl.autopilot.commands.handle_command`, acked."""
    if not _for_me(v, msg):
        return
    if msg.get_type() == "COMMAND_LONG":
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6,
                  msg.param7)
    else:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
    src_sys = msg.get_srcSystem()
    result = handle_command(v, int(msg.command), params, now, v.trusted(src_sys))
    if result == mavlink.MAV_RESULT_DENIED:
        v.stats["denied"] += 1
    v.send_fields(LAYOUT[mavlink.MAVLINK_MSG_ID_COMMAND_ACK], int(msg.command), result, 0, 0,
                  src_sys, msg.get_srcComponent())


def _set_mode(v: SimVehicle, msg: Any, now: float) -> None:
    """SET_MODE, acknowledged with COMMAND_ACK whose ``command`` is 11, as ArduPilot."""
    if getattr(msg, "target_system", 0) not in (0, v.sysid):
        v.stats["ignored_target"] += 1
        return
    src_sys = msg.get_srcSystem()
    result = handle_set_mode(v, msg.base_mode, msg.custom_mode, now, v.trusted(src_sys))
    v.send_fields(LAYOUT[mavlink.MAVLINK_MSG_ID_COMMAND_ACK], mavlink.MAVLINK_MSG_ID_SET_MODE,
                  result, 0, 0, src_sys, msg.get_srcComponent())


def _position_target(v: SimVehicle, msg: Any, now: float) -> None:
    """SET_POSITION_TARGET_LOCAL_NED: the vehicle kind's guided target."""
    if _for_me(v, msg):
        v.kind_impl.position_target(v, msg, now, msg.get_srcSystem())


def _param_request_list(v: SimVehicle, msg: Any, now: float) -> None:
    if _for_me(v, msg):
        for name in v.params.names():
            v.send(v.params.param_value_message(name))


def _param_request_read(v: SimVehicle, msg: Any, now: float) -> None:
    if not _for_me(v, msg):
        return
    name = v.params.name_at(msg.param_index) if msg.param_index >= 0 else \
        decode_param_id(msg.param_id)
    if name is not None and name in v.params:
        v.send(v.params.param_value_message(name))


def _param_set(v: SimVehicle, msg: Any, now: float) -> None:
    """PARAM_SET from a trusted system (else denied), answered with the value it has."""
    if not _for_me(v, msg):
        return
    name = decode_param_id(msg.param_id)
    if name not in v.params:
        return
    if v.trusted(msg.get_srcSystem()):
        if v.params.set(name, msg.param_value):
            v.kind_impl.param_changed(v, name)
    else:
        v.stats["denied"] += 1
    v.send(v.params.param_value_message(name))


def _request_data_stream(v: SimVehicle, msg: Any, now: float) -> None:
    if _for_me(v, msg):
        v.streams.request_data_stream(int(msg.req_stream_id), int(msg.req_message_rate),
                                      bool(msg.start_stop))


def _timesync(v: SimVehicle, msg: Any, now: float) -> None:
    """A TIMESYNC request (``tc1`` 0) is answered with the time since boot, ns."""
    if msg.tc1 == 0:
        v.send_fields(LAYOUT[mavlink.MAVLINK_MSG_ID_TIMESYNC], int((now - v.boot_time) * 1e9),
                      msg.ts1, msg.get_srcSystem(), msg.get_srcComponent())


def _ftp(v: SimVehicle, msg: Any, now: float) -> None:
    """FILE_TRANSFER_PROTOCOL: the reply :mod:`sitl.autopilot.ftp` defines, sent to the
    requester (network 0), as ArduPilot's ``GCS_FTP::send_reply``."""
    if not _for_me(v, msg):
        return
    reply = ftp.reply_payload(msg.payload)
    if reply is not None:
        v.send(mavlink.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), list(reply)))


def _mission(v: SimVehicle, msg: Any, now: float) -> None:
    """The mission protocol's messages: the answers :mod:`sitl.autopilot.mission` gives."""
    if not _for_me(v, msg):
        return
    mtype = msg.get_type()
    to = (msg.get_srcSystem(), msg.get_srcComponent())
    kind = int(getattr(msg, "mission_type", mission.MISSION))
    if mtype == "MISSION_REQUEST_LIST":
        replies = mission.request_list(kind, to)
    elif mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
        replies = mission.request_item(int(msg.seq), kind, v.geodetic(v.home_position()), to,
                                       mtype == "MISSION_REQUEST_INT")
    elif mtype == "MISSION_COUNT":
        replies = mission.upload(kind, to)
    else:
        replies = mission.clear_all(kind, to)
    for reply in replies:
        v.send(reply)


#: message type -> its handler
HANDLERS: dict[str, Handler] = {
    "HEARTBEAT": _heartbeat,
    "COMMAND_LONG": _command,
    "COMMAND_INT": _command,
    "SET_MODE": _set_mode,
    "RC_CHANNELS_OVERRIDE": _rc_channels_override,
    "SET_POSITION_TARGET_LOCAL_NED": _position_target,
    "PARAM_REQUEST_LIST": _param_request_list,
    "PARAM_REQUEST_READ": _param_request_read,
    "PARAM_SET": _param_set,
    "REQUEST_DATA_STREAM": _request_data_stream,
    "TIMESYNC": _timesync,
    "FILE_TRANSFER_PROTOCOL": _ftp,
    "MISSION_REQUEST_LIST": _mission,
    "MISSION_REQUEST_INT": _mission,
    "MISSION_REQUEST": _mission,
    "MISSION_COUNT": _mission,
    "MISSION_CLEAR_ALL": _mission,
}
