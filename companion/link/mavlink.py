"""The MAVLink protocol object every companion link uses: the project dialect plus accounting.

:class:`CompanionMAVLink` is pymavlink's generated ``MAVLink`` class of the ``hybridswarm``
dialect (common.xml plus FORMATION) with three additions:

* :meth:`CompanionMAVLink.feed` parses a chunk of bytes (one datagram, or a piece of a stream) into
  the valid messages it holds; everything else is counted in :class:`LinkStats` and dropped. It
  never raises.
* Signature checks classify each rejected signed frame as ``bad_signature`` or ``replay``, and the
  unsigned-message callback counts ``unsigned``. Unlike pymavlink's own check, a stream's last
  timestamp only advances on a valid signature, so a forged frame cannot shut out a genuine sender.
* When a :class:`companion.link.signing.FleetSigning` is attached, it is consulted before every
  send (monotonic, persisted timestamps).
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from companion.link.dialect import hybridswarm as mavlink

if TYPE_CHECKING:
    from companion.link.signing import FleetSigning

MAVLinkMessage = mavlink.MAVLink_message

_SIGNATURE_TAIL = struct.Struct("<IH")


@dataclass(slots=True)
class LinkStats:
    """Counters of one endpoint. Every byte received is accounted for in exactly one drop kind or
    ends in a delivered message."""

    sent: int = 0
    received: int = 0
    #: bytes outside any MAVLink frame (bad start byte, bad incompat flags)
    garbage: int = 0
    #: frames that failed the length, header or CRC checks
    malformed: int = 0
    #: datagrams that ended inside a frame
    truncated: int = 0
    #: datagrams larger than the endpoint's limit (not parsed at all)
    oversized: int = 0
    #: well-formed frames of message ids outside the dialect
    unknown: int = 0
    #: frames without a signature on a signed link (dropped)
    unsigned: int = 0
    #: frames without a signature taken anyway because the policy allows unsigned input
    unsigned_accepted: int = 0
    #: signed frames whose signature does not match the fleet key
    bad_signature: int = 0
    #: correctly signed frames whose timestamp is not newer than the stream's last one
    replay: int = 0
    #: inbound chunks dropped because a bounded in-memory queue was full
    overflow: int = 0
    send_errors: int = 0
    receive_errors: int = 0

    def dropped(self) -> int:
        return (
            self.garbage
            + self.malformed
            + self.truncated
            + self.oversized
            + self.unknown
            + self.unsigned
            + self.bad_signature
            + self.replay
            + self.overflow
        )

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


def _unsigned_policy(mav: CompanionMAVLink, msg_id: int) -> bool:
    """pymavlink's allow_unsigned_callback. pymavlink calls it for unsigned frames and also for
    signed frames that failed the check: those are never let through."""
    if mav.verdict is not None:
        return False
    if mav.signer is not None and mav.signer.allow_unsigned:
        mav.stats.unsigned_accepted += 1
        return True
    mav.verdict = "unsigned"
    return False


class CompanionMAVLink(mavlink.MAVLink):
    """``hybridswarm.MAVLink`` with drop accounting and stricter signature handling."""

    def __init__(
        self,
        file: Any,
        srcSystem: int = 0,
        srcComponent: int = 0,
        stats: LinkStats | None = None,
    ) -> None:
        super().__init__(file, srcSystem=srcSystem, srcComponent=srcComponent)
        self.robust_parsing = True
        self.stats = stats if stats is not None else LinkStats()
        self.signer: FleetSigning | None = None
        self.verdict: str | None = None

    def enable_signing(self, signer: FleetSigning) -> None:
        """Sign every outgoing frame; drop inbound frames signed wrongly or replayed, and unsigned
        ones unless ``signer.allow_unsigned``."""
        self.signer = signer
        self.signing.secret_key = signer.key
        self.signing.link_id = signer.link_id
        self.signing.sign_outgoing = True
        self.signing.allow_unsigned_callback = _unsigned_policy
        self.signing.timestamp = max(self.signing.timestamp, signer.initial_timestamp())

    def send(self, mavmsg: MAVLinkMessage, force_mavlink1: bool = False) -> None:
        if self.signer is not None:
            self.signer.before_send(self.signing)
        super().send(mavmsg, force_mavlink1=force_mavlink1)
        self.stats.sent += 1

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        key = self.signing.secret_key
        if key is None:
            return False
        digest = hashlib.sha256(key + bytes(msgbuf[:-6])).digest()[:6]
        if digest != bytes(msgbuf[-6:]):
            self.verdict = "bad_signature"
            return False
        link_id = msgbuf[-13]
        low, high = _SIGNATURE_TAIL.unpack(bytes(msgbuf[-12:-6]))
        timestamp = low + (high << 32)
        stream = (link_id, srcSystem, srcComponent)
        last = self.signing.stream_timestamps.get(stream)
        if last is not None:
            if timestamp <= last:
                self.verdict = "replay"
                return False
        elif self.signer is not None and not self.signer.acceptable_new_stream(timestamp):
            self.verdict = "replay"
            return False
        self.signing.stream_timestamps[stream] = timestamp
        self.signing.timestamp = max(self.signing.timestamp, timestamp)
        return True

    def decode(self, msgbuf: bytearray) -> MAVLinkMessage:
        self.verdict = None
        try:
            return super().decode(msgbuf)
        except mavlink.MAVError:
            if self.verdict is None:
                self.verdict = "malformed"
            raise

    def reset_parser(self) -> int:
        """Discard a partial frame; returns how many bytes were pending."""
        pending = self.buf_len()
        self.buf = bytearray()
        self.buf_index = 0
        self.expected_length = mavlink.HEADER_LEN_V1 + 2
        self.have_prefix_error = False
        return pending

    def feed(self, data: bytes | bytearray, datagram: bool = True) -> list[MAVLinkMessage]:
        """Parse ``data`` and return every complete valid message in it, in order.

        With ``datagram`` true the chunk is a whole datagram: a frame still incomplete at its end is
        counted as truncated and discarded, so it cannot swallow the start of the next datagram.
        """
        out: list[MAVLinkMessage] = []
        self.verdict = None
        try:
            msg = self.parse_char(data)
            while msg is not None:
                self._account(msg, out)
                msg = self.parse_char(b"")
        except (mavlink.MAVError, struct.error, ValueError, IndexError, TypeError):
            self.stats.malformed += 1
            self.reset_parser()
        if datagram and self.reset_parser():
            self.stats.truncated += 1
        return out

    def _account(self, msg: MAVLinkMessage, out: list[MAVLinkMessage]) -> None:
        if isinstance(msg, mavlink.MAVLink_bad_data):
            kind = self.verdict or "garbage"
            setattr(self.stats, kind, getattr(self.stats, kind) + 1)
        elif isinstance(msg, mavlink.MAVLink_unknown):
            self.stats.unknown += 1
        else:
            self.stats.received += 1
            out.append(msg)
        self.verdict = None
