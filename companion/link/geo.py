"""Geodetic (WGS-84) <-> local ENU around the field origin, and MAVLink angle/velocity units.

The project's world frame is local ENU metres around the configured field origin (x east, y north,
z up), heading radians counter-clockwise from east. MAVLink speaks lat/lon in degE7, altitude in
mm, velocities in NED and headings clockwise from north; this module converts between the two.
Conversions are exact WGS-84 (pymap3d), and accept scalars or numpy arrays.
"""

from __future__ import annotations

import math

import numpy as np
import pymap3d

ArrayLike = float | np.ndarray


def wrap_pi(angle: ArrayLike) -> ArrayLike:
    """Wrap to (-pi, pi]."""
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


class GeoFrame:
    """Local ENU frame tangent to WGS-84 at (lat0, lon0) degrees, origin at height alt0 metres.

    ``alt0`` and every altitude here are of the same kind as the caller's (MAVLink's
    GLOBAL_POSITION_INT.alt is MSL; used consistently the geoid offset cancels over a field).
    """

    def __init__(self, lat0: float, lon0: float, alt0: float = 0.0) -> None:
        if not (-90.0 <= lat0 <= 90.0 and -180.0 <= lon0 <= 180.0):
            raise ValueError(f"field origin out of range: lat {lat0}, lon {lon0}")
        self.lat0 = float(lat0)
        self.lon0 = float(lon0)
        self.alt0 = float(alt0)

    def __repr__(self) -> str:
        return f"GeoFrame(lat0={self.lat0!r}, lon0={self.lon0!r}, alt0={self.alt0!r})"

    def to_enu(self, lat: ArrayLike, lon: ArrayLike, alt: ArrayLike) -> np.ndarray:
        """Degrees, degrees, metres -> ENU metres; shape (3,) for scalars, (N, 3) for arrays."""
        e, n, u = pymap3d.geodetic2enu(
            np.asarray(lat, dtype=float),
            np.asarray(lon, dtype=float),
            np.asarray(alt, dtype=float),
            self.lat0,
            self.lon0,
            self.alt0,
        )
        return np.stack([np.asarray(e), np.asarray(n), np.asarray(u)], axis=-1).astype(float)

    def to_geodetic(
        self, x: ArrayLike, y: ArrayLike, z: ArrayLike
    ) -> tuple[ArrayLike, ArrayLike, ArrayLike]:
        """ENU metres -> (lat deg, lon deg, alt m), scalars or arrays like the inputs."""
        lat, lon, alt = pymap3d.enu2geodetic(
            np.asarray(x, dtype=float),
            np.asarray(y, dtype=float),
            np.asarray(z, dtype=float),
            self.lat0,
            self.lon0,
            self.alt0,
        )
        if np.ndim(lat) == 0:
            return float(lat), float(lon), float(alt)
        return np.asarray(lat), np.asarray(lon), np.asarray(alt)

    def position_from_int(self, lat_e7: int, lon_e7: int, alt_mm: int) -> np.ndarray:
        """MAVLink (degE7, degE7, mm) -> ENU (3,)."""
        return self.to_enu(lat_e7 * 1e-7, lon_e7 * 1e-7, alt_mm * 1e-3)

    def position_to_int(self, position: np.ndarray) -> tuple[int, int, int]:
        """ENU (3,) -> MAVLink (lat degE7, lon degE7, alt mm), rounded, clipped to int32."""
        p = np.asarray(position, dtype=float)
        lat, lon, alt = self.to_geodetic(p[0], p[1], p[2])
        return (
            _int32(round(float(lat) * 1e7)),
            _int32(round(float(lon) * 1e7)),
            _int32(round(float(alt) * 1e3)),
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
    """Compass centi-degrees clockwise from north -> ENU heading rad CCW from east, (-pi, pi]."""
    return float(wrap_pi(math.radians(90.0 - float(cdeg) / 100.0)))


def ned_yaw_to_enu_heading(yaw: ArrayLike) -> ArrayLike:
    """MAVLink yaw (rad, clockwise from north, NED) -> ENU heading (rad CCW from east)."""
    return wrap_pi(np.pi / 2.0 - np.asarray(yaw, dtype=float))


def enu_heading_to_ned_yaw(heading: ArrayLike) -> ArrayLike:
    """ENU heading (rad CCW from east) -> MAVLink yaw (rad, clockwise from north)."""
    return wrap_pi(np.pi / 2.0 - np.asarray(heading, dtype=float))


def ned_to_enu(v: np.ndarray) -> np.ndarray:
    """(north, east, down) -> (east, north, up); works on (..., 3)."""
    a = np.asarray(v, dtype=float)
    return np.stack([a[..., 1], a[..., 0], -a[..., 2]], axis=-1)


def enu_to_ned(v: np.ndarray) -> np.ndarray:
    """(east, north, up) -> (north, east, down); works on (..., 3)."""
    a = np.asarray(v, dtype=float)
    return np.stack([a[..., 1], a[..., 0], -a[..., 2]], axis=-1)
