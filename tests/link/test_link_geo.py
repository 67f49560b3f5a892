"""Geodetic <-> ENU against known points, an independent WGS-84 check, units of MAVLink angles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.angles import wrap_pi
from companion.link.geo import (
    GeoFrame,
    cdeg_to_enu_heading,
    enu_heading_to_cdeg,
    enu_heading_to_ned_yaw,
    enu_to_ned,
    ned_to_enu,
    ned_yaw_to_enu_heading,
)

WGS84_A = 6378137.0
WGS84_F = 1 / 298.257223563
WGS84_E2 = WGS84_F * (2 - WGS84_F)


def radii_of_curvature(lat_deg: float) -> tuple[float, float]:
    """Meridional M and prime-vertical N radii of WGS-84 at a latitude."""
    s = math.sin(math.radians(lat_deg))
    w = math.sqrt(1 - WGS84_E2 * s * s)
    return WGS84_A * (1 - WGS84_E2) / w**3, WGS84_A / w


@pytest.mark.parametrize("lat0", [0.0, 35.0, 47.397742, -33.9, 60.0])
def test_small_offsets_match_the_radii_of_curvature(lat0):
    frame = GeoFrame(lat0, 8.5, 100.0)
    m, n = radii_of_curvature(lat0)
    dlat = math.degrees(100.0 / m)
    dlon = math.degrees(100.0 / (n * math.cos(math.radians(lat0))))
    north = frame.to_enu(lat0 + dlat, 8.5, 100.0)
    east = frame.to_enu(lat0, 8.5 + dlon, 100.0)
    assert north[1] == pytest.approx(100.0, abs=2e-3) and abs(north[0]) < 1e-6
    assert east[0] == pytest.approx(100.0, abs=2e-3)
    # a parallel curves poleward of the tangent plane's east axis by d^2 tan(lat) / (2 N)
    assert east[1] == pytest.approx(100.0**2 * math.tan(math.radians(lat0)) / (2 * n), abs=1e-5)


def test_one_kilometre_north_and_east():
    frame = GeoFrame(47.0, 8.0, 400.0)
    lat, lon, alt = frame.to_geodetic(0.0, 1000.0, 0.0)
    m, n = radii_of_curvature(47.0)
    assert lat - 47.0 == pytest.approx(math.degrees(1000.0 / m), rel=1e-4)
    assert lon == pytest.approx(8.0, abs=1e-12)
    assert alt == pytest.approx(400.0 + 1000.0**2 / (2 * n), abs=0.01)
    lat, lon, _ = frame.to_geodetic(1000.0, 0.0, 0.0)
    assert lon - 8.0 == pytest.approx(math.degrees(1000.0 / (n * math.cos(math.radians(47)))),
                                      rel=1e-4)


def test_round_trip_below_a_millimetre_vectorised():
    frame = GeoFrame(-33.8688, 151.2093, 20.0)
    rng = np.random.default_rng(1)
    pts = rng.uniform([-2000, -2000, -50], [2000, 2000, 200], size=(200, 3))
    lat, lon, alt = frame.to_geodetic(pts[:, 0], pts[:, 1], pts[:, 2])
    back = frame.to_enu(lat, lon, alt)
    assert back.shape == (200, 3)
    assert np.max(np.linalg.norm(back - pts, axis=1)) < 1e-3


def test_origin_maps_to_zero_and_int_units_round_trip():
    frame = GeoFrame(47.397742, 8.545594, 488.0)
    assert np.allclose(frame.to_enu(47.397742, 8.545594, 488.0), 0.0, atol=1e-9)
    p = np.array([123.4, -56.7, 8.9])
    lat_e7, lon_e7, alt_mm = frame.position_to_int(p)
    assert np.linalg.norm(frame.position_from_int(lat_e7, lon_e7, alt_mm) - p) < 0.02


def test_origin_validated():
    with pytest.raises(ValueError):
        GeoFrame(91.0, 0.0)


@pytest.mark.parametrize(
    "heading, cdeg",
    [(0.0, 9000), (math.pi / 2, 0), (math.pi, 27000), (-math.pi / 2, 18000), (math.pi / 4, 4500)],
)
def test_heading_conversions(heading, cdeg):
    assert enu_heading_to_cdeg(heading) == cdeg
    assert wrap_pi(cdeg_to_enu_heading(cdeg) - heading) == pytest.approx(0.0, abs=1e-12)
    yaw = math.radians(cdeg / 100.0)
    assert wrap_pi(ned_yaw_to_enu_heading(yaw) - heading) == pytest.approx(0.0, abs=1e-12)
    assert wrap_pi(enu_heading_to_ned_yaw(heading) - yaw) == pytest.approx(0.0, abs=1e-12)


def test_unknown_heading_is_uint16_max():
    assert enu_heading_to_cdeg(float("nan")) == 65535


def test_headings_are_wrapped_to_the_half_open_interval():
    """The conversions use the one wrap (companion.angles): [-pi, pi), so east-to-west is -pi."""
    assert cdeg_to_enu_heading(27000) == -math.pi  # west
    assert cdeg_to_enu_heading(18000) == pytest.approx(-math.pi / 2)  # south
    assert ned_yaw_to_enu_heading(-math.pi / 2) == -math.pi
    w = ned_yaw_to_enu_heading(np.linspace(-20, 20, 1001))
    assert np.all(w >= -math.pi) and np.all(w < math.pi)


def test_ned_enu_velocity():
    v = np.array([1.0, 2.0, 3.0])
    assert np.allclose(ned_to_enu(v), [2.0, 1.0, -3.0])
    assert np.allclose(enu_to_ned(ned_to_enu(v)), v)
    batch = np.arange(12.0).reshape(4, 3)
    assert np.allclose(enu_to_ned(ned_to_enu(batch)), batch)


# --- the exact WGS-84 conversion against pymap3d (the reference; not used at run time) ---

pymap3d = pytest.importorskip("pymap3d")

ORIGINS = [(47.397742, 8.545594, 488.0), (0.0, 0.0, 0.0), (-33.8688, 151.2093, 20.0),
           (64.1, -21.9, 30.0), (89.9, 45.0, 2800.0), (-78.5, 166.6, 100.0)]


def _offsets(n: int, seed: int) -> np.ndarray:
    """ENU offsets 0-10 km horizontally and -100 m .. 10 km vertically."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.0, 10_000.0, n)
    a = rng.uniform(-math.pi, math.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a), rng.uniform(-100.0, 10_000.0, n)], axis=1)


@pytest.mark.parametrize("origin", ORIGINS)
def test_to_geodetic_agrees_with_pymap3d_below_a_millimetre(origin):
    frame = GeoFrame(*origin)
    pts = _offsets(300, 2)
    lat, lon, alt = frame.to_geodetic(pts[:, 0], pts[:, 1], pts[:, 2])
    rlat, rlon, ralt = pymap3d.enu2geodetic(pts[:, 0], pts[:, 1], pts[:, 2], *origin)
    # compare as positions: map both back to ECEF with pymap3d, so the check is in metres
    mine = np.stack(pymap3d.geodetic2ecef(lat, lon, alt), axis=1)
    ref = np.stack(pymap3d.geodetic2ecef(rlat, rlon, ralt), axis=1)
    assert np.max(np.linalg.norm(mine - ref, axis=1)) < 1e-3
    assert np.max(np.abs(alt - ralt)) < 1e-3


@pytest.mark.parametrize("origin", ORIGINS)
def test_to_enu_agrees_with_pymap3d_below_a_millimetre(origin):
    frame = GeoFrame(*origin)
    pts = _offsets(300, 3)
    lat, lon, alt = pymap3d.enu2geodetic(pts[:, 0], pts[:, 1], pts[:, 2], *origin)
    mine = frame.to_enu(lat, lon, alt)
    ref = np.stack(pymap3d.geodetic2enu(lat, lon, alt, *origin), axis=1)
    assert mine.shape == (300, 3)
    assert np.max(np.linalg.norm(mine - ref, axis=1)) < 1e-3


@pytest.mark.parametrize("origin", ORIGINS)
def test_scalar_fast_path_matches_the_vectorised_path_and_round_trips(origin):
    frame = GeoFrame(*origin)
    pts = _offsets(50, 4)
    vlat, vlon, valt = frame.to_geodetic(pts[:, 0], pts[:, 1], pts[:, 2])
    for k, (x, y, z) in enumerate(pts.tolist()):
        lat, lon, alt = frame.to_geodetic(x, y, z)
        assert all(isinstance(v, float) for v in (lat, lon, alt))
        assert lat == pytest.approx(vlat[k], abs=1e-11)
        assert lon == pytest.approx(vlon[k], abs=1e-11)
        assert alt == pytest.approx(valt[k], abs=1e-6)
        back = frame.to_enu(lat, lon, alt)
        assert back.shape == (3,)
        assert np.linalg.norm(back - pts[k]) < 1e-3
        ref = pymap3d.geodetic2enu(lat, lon, alt, *origin)
        assert np.linalg.norm(back - np.array(ref, dtype=float)) < 1e-3


def test_numpy_scalars_and_zero_dim_arrays_take_the_scalar_shapes():
    frame = GeoFrame(47.0, 8.0, 400.0)
    lat, lon, alt = frame.to_geodetic(np.float64(10.0), np.array(20.0), np.int64(3))
    assert all(isinstance(v, float) for v in (lat, lon, alt))
    assert frame.to_enu(np.float64(lat), np.array(lon), alt).shape == (3,)
    assert np.allclose(frame.to_enu(lat, lon, alt), [10.0, 20.0, 3.0], atol=1e-6)


def test_arrays_broadcast_against_scalars():
    frame = GeoFrame(47.0, 8.0, 400.0)
    lat = np.array([47.0, 47.001, 47.002])
    enu = frame.to_enu(lat, 8.0, 400.0)
    ref = np.stack(pymap3d.geodetic2enu(lat, 8.0, 400.0, 47.0, 8.0, 400.0), axis=1)
    assert enu.shape == (3, 3) and np.max(np.abs(enu - ref)) < 1e-6
    lat2, lon2, alt2 = frame.to_geodetic(np.array([0.0, 100.0]), 0.0, 0.0)
    assert lat2.shape == lon2.shape == alt2.shape == (2,)
