"""Road polyline for the convoy role: arc-length parametrisation, projection, pure pursuit.

Pure numpy, local ENU metres (docs/equations.md, "Frames and units").
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Polyline"]


class Polyline:
    """A road given by waypoints ``(M, 2)``, parametrised by arc length ``s`` in [0, length]."""

    def __init__(self, waypoints: np.ndarray) -> None:
        pts = np.asarray(waypoints, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(f"a road needs at least two (x, y) waypoints, got shape {pts.shape}")
        seg = np.diff(pts, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        keep = np.concatenate([[True], seg_len > 1e-9])
        pts = pts[keep]
        if pts.shape[0] < 2:
            raise ValueError("a road needs at least two distinct waypoints")
        self.points = pts
        self._seg = np.diff(pts, axis=0)
        self._seg_len = np.hypot(self._seg[:, 0], self._seg[:, 1])
        self._s0 = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self.length = float(self._s0[-1])

    def point_at(self, s: float) -> np.ndarray:
        """The road point at arc length ``s`` (clamped to the ends)."""
        s = min(max(float(s), 0.0), self.length)
        i = min(int(np.searchsorted(self._s0, s, side="right")) - 1, len(self._seg_len) - 1)
        t = (s - self._s0[i]) / self._seg_len[i]
        return self.points[i] + t * self._seg[i]

    def heading_at(self, s: float) -> float:
        """Direction of the road at arc length ``s``, rad CCW from east."""
        s = min(max(float(s), 0.0), self.length)
        i = min(int(np.searchsorted(self._s0, s, side="right")) - 1, len(self._seg_len) - 1)
        return math.atan2(self._seg[i, 1], self._seg[i, 0])

    def project(self, p: np.ndarray, s_min: float = 0.0, window: float = math.inf) -> float:
        """Arc length of the road point nearest ``p`` among ``s`` in [s_min, s_min + window].

        A window keeps the progress monotonic on a road that comes back near itself.
        """
        p = np.asarray(p, dtype=float)[:2]
        rel = p - self.points[:-1]
        t = np.clip(np.einsum("ij,ij->i", rel, self._seg) / self._seg_len**2, 0.0, 1.0)
        s = self._s0[:-1] + t * self._seg_len
        lo, hi = float(s_min), float(s_min) + float(window)
        s = np.clip(s, lo, min(hi, self.length))
        nearest = np.array([self.point_at(si) for si in s])
        d = np.hypot(nearest[:, 0] - p[0], nearest[:, 1] - p[1])
        return float(s[int(np.argmin(d))])
