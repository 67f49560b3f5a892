"""Geodetic (WGS-84) <-> local ENU around the field origin, and MAVLink angle/velocity units.

The project's world frame is local ENU metres around the configured field origin (x east, y north,
z up), heading radians counter-clockwise from east. MAVLink speaks lat/lon in degE7, altitude in
mm, velocities in NED and headings clockwise from north; this module converts between the two.

Conversions are exact WGS-84 (no flat-earth approximation), written out here in plain math:

* geodetic -> ECEF in closed form, ``N = a / sqrt(1 - e^2 sin^2 lat)``,
  ``(x, y, z) = ((N + h) cos lat cos lon, (N + h) cos lat sin lon, (N (1 - e^2) + h) sin lat)``;
* ECEF <-> ENU by the origin's rotation, with the origin's ECEF and rotation precomputed once;
* ECEF -> geodetic by Bowring's formula refined twice (the parametric latitude is updated from
  the geodetic one between steps), height ``h = p cos lat + z sin lat - a sqrt(1 - e^2 sin^2 lat)``
  (no division by ``cos lat``, so it holds at the poles). Below 10 km of height the error is far
  below a micrometre.

Every conversion takes scalars (a plain-``math`` fast path: a position broadcast costs a few
microseconds) or numpy arrays (vectorised, broadcast against each other). The tests check both
against pymap3d.
"""

from __future__ import annotations

import math

import numpy as np

from companion.angles import wrap_pi

ArrayLike = float | np.ndarray

#: WGS-84 semi-major axis (m) and flattening
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_B = WGS84_A * (1.0 - WGS84_F)
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
#: second eccentricity squared, ``(a^2 - b^2) / b^2``
WGS84_EP2 = (WGS84_A * WGS84_A - WGS84_B * WGS84_B) / (WGS84_B * WGS84_B)
_BOWRING_STEPS = 2
_REAL = (int, float)


def geodetic_to_ecef(lat: ArrayLike, lon: ArrayLike, alt: ArrayLike) -> tuple:
    """WGS-84 degrees, degrees, metres -> ECEF metres ``(x, y, z)``, closed form.

    Scalars give floats (plain math); arrays give arrays broadcast against each other.
    """
    if isinstance(lat, _REAL) and isinstance(lon, _REAL) and isinstance(alt, _REAL):
        la, lo = math.radians(lat), math.radians(lon)
        sl, cl = math.sin(la), math.cos(la)
        n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * sl * sl)
        r = (n + alt) * cl
        return r * math.cos(lo), r * math.sin(lo), (n * (1.0 - WGS84_E2) + alt) * sl
    la = np.radians(np.asarray(lat, dtype=float))
    lo = np.radians(np.asarray(lon, dtype=float))
    h = np.asarray(alt, dtype=float)
    sl, cl = np.sin(la), np.cos(la)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * sl * sl)
    r = (n + h) * cl
    return r * np.cos(lo), r * np.sin(lo), (n * (1.0 - WGS84_E2) + h) * sl


def ecef_to_geodetic(x: ArrayLike, y: ArrayLike, z: ArrayLike) -> tuple:
    """ECEF metres -> WGS-84 ``(lat deg, lon deg, alt m)``; Bowring's method, refined twice.

    Scalars give floats (plain math); arrays give arrays broadcast against each other.
    """
    a, b, e2, ep2 = WGS84_A, WGS84_B, WGS84_E2, WGS84_EP2
    if isinstance(x, _REAL) and isinstance(y, _REAL) and isinstance(z, _REAL):
        p = math.hypot(x, y)
        beta = math.atan2(z * a, p * b)
        lat = 0.0
        for _ in range(_BOWRING_STEPS):
            sb, cb = math.sin(beta), math.cos(beta)
            lat = math.atan2(z + ep2 * b * sb * sb * sb, p - e2 * a * cb * cb * cb)
            beta = math.atan2((1.0 - WGS84_F) * math.sin(lat), math.cos(lat))
        sl, cl = math.sin(lat), math.cos(lat)
        alt = p * cl + z * sl - a * math.sqrt(1.0 - e2 * sl * sl)
        return math.degrees(lat), math.degrees(math.atan2(y, x)), alt
    x, y, z = np.broadcast_arrays(
        np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(z, dtype=float)
    )
    p = np.hypot(x, y)
    beta = np.arctan2(z * a, p * b)
    lat = beta
    for _ in range(_BOWRING_STEPS):
        sb, cb = np.sin(beta), np.cos(beta)
        lat = np.arctan2(z + ep2 * b * sb**3, p - e2 * a * cb**3)
        beta = np.arctan2((1.0 - WGS84_F) * np.sin(lat), np.cos(lat))
    sl, cl = np.sin(lat), np.cos(lat)
    alt = p * cl + z * sl - a * np.sqrt(1.0 - e2 * sl * sl)
    return np.degrees(lat), np.degrees(np.arctan2(y, x)), alt


class GeoFrame:
    """Local ENU frame tangent to WGS-84 at (lat0, lon0) degrees, origin at height alt0 metres.

    ``alt0`` and every altitude here are of the same kind as the caller's (MAVLink's
    GLOBAL_POSITION_INT.alt is MSL; used consistently the geoid offset cancels over a field).
    The origin's ECEF position and the ECEF <-> ENU rotation are computed once, here.
    """

    def __init__(self, lat0: float, lon0: float, alt0: float = 0.0) -> None:
        if not (-90.0 <= lat0 <= 90.0 and -180.0 <= lon0 <= 180.0):
            raise ValueError(f"field origin out of range: lat {lat0}, lon {lon0}")
        self.lat0 = float(lat0)
        self.lon0 = float(lon0)
        self.alt0 = float(alt0)
        self._x0, self._y0, self._z0 = geodetic_to_ecef(self.lat0, self.lon0, self.alt0)
        la, lo = math.radians(self.lat0), math.radians(self.lon0)
        sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
        # Rows: the east, north and up unit vectors in ECEF (ENU = R @ (ECEF - ECEF0)).
        self._rot = (
            (-so, co, 0.0),
            (-sl * co, -sl * so, cl),
            (cl * co, cl * so, sl),
        )

    def __repr__(self) -> str:
        return f"GeoFrame(lat0={self.lat0!r}, lon0={self.lon0!r}, alt0={self.alt0!r})"

    def to_enu(self, lat: ArrayLike, lon: ArrayLike, alt: ArrayLike) -> np.ndarray:
        """Degrees, degrees, metres -> ENU metres; shape (3,) for scalars, (N, 3) for arrays."""
        (r00, r01, _), (r10, r11, r12), (r20, r21, r22) = self._rot
        x, y, z = geodetic_to_ecef(lat, lon, alt)
        dx, dy, dz = x - self._x0, y - self._y0, z - self._z0
        e = r00 * dx + r01 * dy
        n = r10 * dx + r11 * dy + r12 * dz
        u = r20 * dx + r21 * dy + r22 * dz
        if isinstance(e, float):
            return np.array((e, n, u))
        return np.stack(np.broadcast_arrays(e, n, u), axis=-1)

    def to_geodetic(
        self, x: ArrayLike, y: ArrayLike, z: ArrayLike
    ) -> tuple[ArrayLike, ArrayLike, ArrayLike]:
        """ENU metres -> (lat deg, lon deg, alt m), scalars or arrays like the inputs."""
        (r00, r01, _), (r10, r11, r12), (r20, r21, r22) = self._rot
        if not (isinstance(x, _REAL) and isinstance(y, _REAL) and isinstance(z, _REAL)):
            x = np.asarray(x, dtype=float)
            y = np.asarray(y, dtype=float)
            z = np.asarray(z, dtype=float)
            if x.ndim == 0 and y.ndim == 0 and z.ndim == 0:
                x, y, z = float(x), float(y), float(z)
        ex = self._x0 + r00 * x + r10 * y + r20 * z
        ey = self._y0 + r01 * x + r11 * y + r21 * z
        ez = self._z0 + r12 * y + r22 * z
        lat, lon, alt = ecef_to_geodetic(ex, ey, ez)
        if isinstance(lat, float):
            return lat, lon, alt
        return np.asarray(lat), np.asarray(lon), np.asarray(alt)

    def position_from_int(self, lat_e7: int, lon_e7: int, alt_mm: int) -> np.ndarray:
        """MAVLink (degE7, degE7, mm) -> ENU (3,)."""
        return self.to_enu(lat_e7 * 1e-7, lon_e7 * 1e-7, alt_mm * 1e-3)

    def position_to_int(self, position: np.ndarray) -> tuple[int, int, int]:
        """ENU (3,) -> MAVLink (lat degE7, lon degE7, alt mm), rounded, clipped to int32."""
        x, y, z = np.asarray(position, dtype=float).ravel()[:3].tolist()
        return self.xyz_to_int(x, y, z)

    def xyz_to_int(self, x: float, y: float, z: float) -> tuple[int, int, int]:
        """:meth:`position_to_int` of ENU floats ``x, y, z``."""
        lat, lon, alt = self.to_geodetic(x, y, z)
        return (
            _int32(round(lat * 1e7)),
            _int32(round(lon * 1e7)),
            _int32(round(alt * 1e3)),
        )


def _int32(value: int) -> int:
    return max(-(2**31), min(2**31 - 1, int(value)))


def enu_heading_to_cdeg(heading: float) -> int:
    """ENU heading (rad CCW from east) -> compass centi-degrees clockwise from north, 0..35999."""
    if not math.isfinite(heading):
        return 65535
    compass = (90.0 - math.degrees(heading)) % 360.0
    return int(round(compass * 100.0)) % 36000


def cdeg_to_enu_heading(cdeg: int | float) -> float:
    """Compass centi-degrees clockwise from north -> ENU heading rad CCW from east, [-pi, pi)."""
    return float(wrap_pi(math.radians(90.0 - float(cdeg) / 100.0)))


def ned_yaw_to_enu_heading(yaw: ArrayLike) -> ArrayLike:
    """MAVLink yaw (rad, clockwise from north, NED) -> ENU heading (rad CCW from east)."""
    if isinstance(yaw, _REAL):
        return wrap_pi(math.pi / 2.0 - yaw)
    return wrap_pi(np.pi / 2.0 - np.asarray(yaw, dtype=float))


def enu_heading_to_ned_yaw(heading: ArrayLike) -> ArrayLike:
    """ENU heading (rad CCW from east) -> MAVLink yaw (rad, clockwise from north)."""
    if isinstance(heading, _REAL):
        return wrap_pi(math.pi / 2.0 - heading)
    return wrap_pi(np.pi / 2.0 - np.asarray(heading, dtype=float))


def _swap_xy_negate_z(v: np.ndarray) -> np.ndarray:
    """``(a, b, c) -> (b, a, -c)`` on (..., 3); one vector (the usual case) without np.stack."""
    a = np.asarray(v, dtype=float)
    if a.shape == (3,):
        x, y, z = a.tolist()
        return np.array((y, x, -z))
    return np.stack([a[..., 1], a[..., 0], -a[..., 2]], axis=-1)


def ned_to_enu(v: np.ndarray) -> np.ndarray:
    """(north, east, down) -> (east, north, up); works on (..., 3)."""
    return _swap_xy_negate_z(v)


def enu_to_ned(v: np.ndarray) -> np.ndarray:
    """(east, north, up) -> (north, east, down); works on (..., 3)."""
    return _swap_xy_negate_z(v)
