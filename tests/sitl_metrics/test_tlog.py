"""sitl.tlog: the standard tlog written, read back by pymavlink and mavlogdump, and the report's
key metrics recomputed from the telemetry alone."""

from __future__ import annotations

import struct

import numpy as np
import pymap3d
import pytest
from synth_traces import Params, make_trace

from sitl import metrics, tlog
from sitl.trace import Trace

hs = pytest.importorskip("companion.link.dialect.hybridswarm")

ORIGIN = (48.1, 11.5, 500.0)
P = Params()
KEY_METRICS = (
    "band_occupancy",
    "convergence_time_s",
    "rms_radial_error_m",
    "min_pair_distance_m",
    "p5_pair_distance_m",
)


class Geo:
    """A GeoFrame-like origin (what companion.link.geo.GeoFrame offers)."""

    def __init__(self, lat0, lon0, alt0):
        self.origin = (lat0, lon0, alt0)

    def to_enu(self, lat, lon, alt):
        e, n, u = pymap3d.geodetic2enu(lat, lon, alt, *self.origin)
        return np.stack([e, n, u], axis=-1)


def geodetic_int(p):
    lat, lon, alt = pymap3d.enu2geodetic(p[0], p[1], p[2], *ORIGIN)
    return round(lat * 1e7), round(lon * 1e7), round(alt * 1e3)


def mav(sysid, comp=1):
    return hs.MAVLink(None, srcSystem=sysid, srcComponent=comp)


def gpi_packet(m, t, p, v, heading):
    lat, lon, alt = geodetic_int(p)
    hdg = round(np.degrees(np.pi / 2 - heading) * 100) % 36000
    msg = m.global_position_int_encode(
        round(t * 1000),
        lat,
        lon,
        alt,
        round(p[2] * 1000),
        round(v[1] * 100),
        round(v[0] * 100),
        round(-v[2] * 100),
        hdg,
    )
    return msg.pack(m)


def formation_packet(m, t, f, k, seq):
    lat, lon, alt = geodetic_int([f.center[k, 0], f.center[k, 1], 0.0])
    msg = m.formation_encode(
        round(t * 1000), 1, seq % 65536, lat, lon, alt, float(f.heading[k]),
        float(f.r_star[k]), float(f.gamma[k]), f.dr_in, f.dr_out, f.dr_avoid,
        1.0, 1e-4, 0, 0.0, 0.0, 0,
    )  # fmt: skip
    return msg.pack(m)


def write_trace_tlog(path, tr: Trace, formation=True, duplicate=True):
    """What the world would log: each vehicle's GLOBAL_POSITION_INT on its vehicle link and
    again on the field bus (the same message), and the leader's FORMATION broadcasts."""
    links = {s: mav(s) for s in tr.vehicles}
    count = 0
    with tlog.TlogWriter(path) as w:
        for k, t in enumerate(tr.formation.times):
            for sysid, v in tr.vehicles.items():
                packet = gpi_packet(links[sysid], t, v.position[k], v.velocity[k], v.heading[k])
                for _ in range(2 if duplicate else 1):
                    w.write(t, packet)
                    count += 1
            if formation:
                w.write(t, formation_packet(links[1], t, tr.formation, k, k))
                count += 1
    return count


def moving_trace():
    def radius(k, t):
        r = np.where(t < 20.0, P.r_star + P.dr_out + 0.5 * (20.0 - t) + 0.05, P.r_star)
        return r + (0.8 * k - 1.0) * np.sin(t / 7.0 + k)

    return make_trace(
        n=3,
        duration=60.0,
        radius_fn=radius,
        center_fn=lambda t: np.column_stack([1.5 * t, 0.02 * t**2]),
        gamma_fn=lambda t: np.full(len(t), 0.5),
    )


def test_writer_records_are_timestamped_raw_packets(tmp_path):
    path = tmp_path / "telemetry.tlog"
    m = mav(7)
    a = m.heartbeat_encode(4, 3, 0, 0, 4).pack(m)
    b = m.heartbeat_encode(4, 3, 0, 0, 4).pack(m, force_mavlink1=True)
    with tlog.TlogWriter(path, epoch_s=1_000_000.0) as w:
        w.write(0.0, a)
        w.write(1.25, b)
        w.write(2.0, b"")  # nothing to log
        assert w.records == 2
    raw = path.read_bytes()
    assert raw[:8] == struct.pack(">Q", 1_000_000_000_000)
    assert raw[8 : 8 + len(a)] == a
    records = list(tlog.iter_records(path))
    assert records == [(1_000_000_000_000, a), (1_000_001_250_000, b)]
    with pytest.raises(ValueError):
        tlog.TlogWriter(tmp_path / "x.tlog", epoch_s=0.0).write(-1.0, a)


def test_signed_and_unsigned_frames_split_and_decode(tmp_path):
    path = tmp_path / "signed.tlog"
    m = mav(3)
    m.signing.secret_key = bytes(range(32))
    m.signing.link_id = 1
    m.signing.sign_outgoing = True
    signed = m.heartbeat_encode(10, 3, 0, 0, 4).pack(m)
    plain = mav(4).heartbeat_encode(10, 3, 0, 0, 4).pack(mav(4))
    assert signed[2] & 1
    with tlog.TlogWriter(path) as w:
        w.write(0.5, signed)
        w.write(0.75, plain)
    got = tlog.read_messages(path)
    assert [(round(t, 6), x.get_srcSystem()) for t, x in got] == [(0.5, 3), (0.75, 4)]


def test_truncated_tlog_is_reported(tmp_path):
    path = tmp_path / "cut.tlog"
    m = mav(3)
    with tlog.TlogWriter(path) as w:
        w.write(0.0, m.heartbeat_encode(10, 3, 0, 0, 4).pack(m))
    path.write_bytes(path.read_bytes()[:-3])
    with pytest.raises(tlog.TlogError):
        list(tlog.iter_records(path))


def test_mavutil_and_mavlogdump_read_the_tlog(tmp_path):
    tr = moving_trace()
    path = tmp_path / "telemetry.tlog"
    write_trace_tlog(path, tr, duplicate=False)
    n = len(tr.formation.times)
    got = tlog.read_with_mavutil(path)
    gpis = [(t, x) for t, x in got if x.get_type() == "GLOBAL_POSITION_INT"]
    assert len(gpis) == n * len(tr.vehicles)
    assert gpis[0][0] == pytest.approx(tlog.DEFAULT_EPOCH_S)
    assert gpis[-1][0] == pytest.approx(tlog.DEFAULT_EPOCH_S + tr.formation.times[-1])

    out = tlog.mavlogdump(path)
    lines = [ln for ln in out.splitlines() if "GLOBAL_POSITION_INT" in ln]
    assert len(lines) == n * len(tr.vehicles)
    assert lines[0].startswith("2024-01-01 00:00:00")
    assert "lat : " in lines[0] and "hdg : " in lines[0]
    everything = out
    assert everything.count("UNKNOWN_46000") == n  # FORMATION: not in pymavlink's dialects


def test_key_metrics_recompute_from_the_tlog(tmp_path):
    tr = moving_trace()
    path = tmp_path / "telemetry.tlog"
    write_trace_tlog(path, tr)
    back = tlog.trace_from_tlog(path, ORIGIN, roles={1: "alpha"})
    assert sorted(back.vehicles) == sorted(tr.vehicles)
    assert back.vehicles[1].kind == "unknown"
    assert len(back.vehicles[10].times) == len(tr.vehicles[10].times)  # duplicates dropped
    assert len(back.formation.times) == len(tr.formation.times)
    np.testing.assert_allclose(back.vehicles[11].position, tr.vehicles[11].position, atol=0.02)
    np.testing.assert_allclose(back.vehicles[11].velocity, tr.vehicles[11].velocity, atol=0.01)
    np.testing.assert_allclose(back.formation.center, tr.formation.center, atol=0.02)

    want = metrics.compute(tr, P)
    got = metrics.compute(back, P)
    assert want["convergence_time_s"] == pytest.approx(20.0)
    assert got["convergence_time_s"] == pytest.approx(want["convergence_time_s"], abs=1e-6)
    assert got["band_occupancy"] == pytest.approx(want["band_occupancy"], abs=1e-9)
    for key in ("rms_radial_error_m", "min_pair_distance_m", "p5_pair_distance_m"):
        assert got[key] == pytest.approx(want[key], abs=0.02), key

    with_geo = tlog.trace_from_tlog(path, Geo(*ORIGIN))
    assert metrics.compute(with_geo, P)["band_occupancy"] == got["band_occupancy"]


def test_without_formation_messages_the_leader_position_is_the_centre(tmp_path):
    """A stock-autopilot leader: only GLOBAL_POSITION_INT; the formation comes from the alpha's
    position and the configured params (R*, gamma constant, heading from hdg)."""
    tr = make_trace(
        n=3,
        duration=40.0,
        center_fn=lambda t: np.column_stack([2.0 * t, np.zeros(len(t))]),
    )
    path = tmp_path / "plain.tlog"
    write_trace_tlog(path, tr, formation=False)
    with pytest.raises(ValueError):
        tlog.trace_from_tlog(path, ORIGIN)
    back = tlog.trace_from_tlog(path, ORIGIN, params=P, formation_sysid=1)
    assert back.vehicles[1].role == "alpha"
    got = metrics.compute(back, P)
    want = metrics.compute(tr, P)
    assert got["band_occupancy"] == want["band_occupancy"] == 1.0
    assert got["rms_radial_error_m"] == pytest.approx(want["rms_radial_error_m"], abs=0.03)
    assert got["min_pair_distance_m"] == pytest.approx(want["min_pair_distance_m"], abs=0.03)


def test_heartbeat_sets_the_kind_and_component_filter(tmp_path):
    tr = make_trace(n=2, duration=5.0)
    path = tmp_path / "hb.tlog"
    write_trace_tlog(path, tr)
    with open(path, "ab") as f:
        for sysid, kind in ((1, 4), (10, 10)):
            m = mav(sysid)
            f.write(struct.pack(">Q", round(tlog.DEFAULT_EPOCH_S * 1e6) + 6_000_000))
            f.write(m.heartbeat_encode(kind, 3, 0, 0, 4).pack(m))
    back = tlog.trace_from_tlog(path, ORIGIN)
    assert back.vehicles[1].kind == "heli"
    assert back.vehicles[10].kind == "rover"
    with pytest.raises(ValueError):
        tlog.trace_from_tlog(path, ORIGIN, component=191)  # nothing from the companion id
