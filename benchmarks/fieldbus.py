"""Field bus rows: bytes per second per vehicle with signing, and what one link carries.

The frames are the real ones: a :class:`companion.link.fieldbus.FieldBus` with the fleet signing
of configs/fleet/uav-1.yaml encodes a HEARTBEAT, a GLOBAL_POSITION_INT and a FORMATION into an
in-memory endpoint, and their lengths are measured (MAVLink 2 header, payload with trailing zeros
truncated, CRC and the 13-byte signature; checked to be signed). Each datagram also pays 28 bytes
of IPv4 + UDP headers. At the configured rates (HEARTBEAT 1 Hz, GLOBAL_POSITION_INT 10 Hz,
FORMATION 1 Hz: the leader's worst case; followers send no FORMATION) that gives bytes per second
per vehicle, and a link of ``C`` bit/s with half its capacity spare carries
``floor(C / 2 / (8 * bytes_per_s))`` vehicles.

The per-vehicle figure is used for both links, as the issue asks: on a 57.6 kbit/s serial
telemetry radio the frames would travel without IP/UDP headers but with the radio's own framing
and 8N1 start/stop bits (10 bits per byte), about the same overhead; on Wi-Fi the 802.11 MAC and
PHY overheads come on top (the half spare covers them only roughly). The two vehicle counts are
compared with the two missions the project flies: the field experiment (4 vehicles) on the radio
and the convoy protection (43) on Wi-Fi.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from benchmarks.common import Context, Row, at_least
from companion.config import load_config
from companion.formation import FormationParams
from companion.link.dialect import hybridswarm as mavlink
from companion.link.fieldbus import FieldBus
from companion.link.transport import MemoryEndpoint
from companion.nodes.common import bus_signing, geo_frame
from companion.state import VehicleState

ROOT = Path(__file__).resolve().parent.parent
IP_UDP_BYTES = 28
SIGNATURE_BYTES = 13
RATES_HZ = {"HEARTBEAT": 1.0, "GLOBAL_POSITION_INT": 10.0, "FORMATION": 1.0}
LINKS_BPS = {"57.6 kbit/s telemetry radio": 57_600, "6 Mbit/s Wi-Fi": 6_000_000}
MISSIONS = {"57.6 kbit/s telemetry radio": 4, "6 Mbit/s Wi-Fi": 43}


def frame_sizes() -> dict[str, int]:
    """Bytes of each signed frame as the field bus sends it (without IP/UDP)."""
    cfg = load_config(ROOT / "configs" / "fleet" / "uav-1.yaml")
    frames: list[bytes] = []
    endpoint = MemoryEndpoint(int(cfg.vehicle.sysid), 191, deliver=frames.append)
    wall = 1_800_000_000.0
    bus = FieldBus(endpoint, int(cfg.vehicle.sysid), compid=191,
                   signing=bus_signing(cfg, lambda: wall), geo=geo_frame(cfg),
                   mav_type=mavlink.MAV_TYPE_HELICOPTER)
    rng = np.random.default_rng(0)
    state = VehicleState(time=1.0, position=np.array([123.4, -56.7, 10.2]),
                         velocity=rng.normal(0.0, 2.0, 3), heading=0.7, valid=True)
    sizes = {}
    bus.broadcast_heartbeat(1.0)
    sizes["HEARTBEAT"] = len(frames[-1])
    bus.broadcast_position(state, 1.0)
    sizes["GLOBAL_POSITION_INT"] = len(frames[-1])
    bus.broadcast_formation(1.0, state.position[:2], 0.7, FormationParams.table1(), "rear",
                            velocity=state.velocity[:2])
    sizes["FORMATION"] = len(frames[-1])
    for name, frame in zip(sizes, frames, strict=True):
        if frame[0] != 0xFD or not frame[2] & 0x01:
            raise RuntimeError(f"{name} frame is not a signed MAVLink 2 frame")
    return sizes


def run(ctx: Context) -> list[Row]:
    """The field bus rows (see the module docstring)."""
    sizes = frame_sizes()
    per_s = sum((sizes[k] + IP_UDP_BYTES) * RATES_HZ[k] for k in RATES_HZ)
    ctx.tables["fieldbus.frames"] = [
        {"message": k, "bytes_signed": sizes[k], "signature": SIGNATURE_BYTES,
         "bytes_on_udp": sizes[k] + IP_UDP_BYTES, "rate_hz": RATES_HZ[k]} for k in RATES_HZ]
    rows = [Row("field bus: bytes per second per vehicle (signed, IPv4/UDP)", "B/s", per_s)]
    serial = sum(sizes[k] * RATES_HZ[k] for k in RATES_HZ) * 10.0
    ctx.notes.append(f"fieldbus: as raw serial (no IP/UDP, 8N1) a vehicle needs {serial:.0f} bit/s:"
                     f" {math.floor(57_600 / 2.0 / serial)} vehicles on the 57.6 kbit/s radio"
                     " with half spare")
    for link, bps in LINKS_BPS.items():
        n = math.floor(bps / 2.0 / (8.0 * per_s))
        need = MISSIONS[link]
        rows.append(Row(f"field bus: vehicles on one {link} at 10 Hz, half spare", "vehicles",
                        float(n), None, None, None, f">= {need} (mission size)",
                        at_least(n, need)))
    return rows
