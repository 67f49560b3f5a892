"""Wind: one field over the whole world, a mean wind plus von Karman gusts in space and time.

Every vehicle that feels the air samples the same :class:`WindField` at its own true position
and time (``at(x, y, t)``), so two UAVs a few metres apart feel nearly the same gust and two
a few hundred metres apart nearly independent ones.

Gusts (each ENU component ``i`` independently, standard deviation ``sigma_i``, scale length
``L_i`` from :class:`sitl.vehicle_params.WindParams`):

* **Space.** A frozen, homogeneous Gaussian field on the horizontal plane whose correlation along
  any horizontal line is the von Karman longitudinal correlation (the von Karman form of the
  turbulence model of MIL-F-8785C and MIL-HDBK-1797: the u-gust spectrum
  ``Phi(Omega) = sigma^2 (2 L / pi) / (1 + (1.339 L Omega)^2)^(5/6)``)::

      rho(r) = 2^(2/3) / Gamma(1/3) * (r / a)^(1/3) * K_(1/3)(r / a),   a = 1.339 L

  (a Matern correlation of order 1/3, whose integral scale is ``L``). Its 2-D spectral density
  is ``S(k) ~ (1 + (a k)^2)^(-4/3)``; the field is drawn once per knot (below) by filtering
  white noise with ``sqrt(S)`` on a periodic grid of :data:`GRID` x :data:`GRID` nodes spaced
  ``L / CELLS_PER_LENGTH`` (FFT, period ``GRID / CELLS_PER_LENGTH * L``) and read by bilinear
  interpolation. The grid resolves eddies down to ``2 L / CELLS_PER_LENGTH``; the smaller ones
  (some 10 % of the von Karman variance) are left out and the rest is scaled so that the
  variance averaged over the plane is ``sigma^2`` (``sigma`` is what the vehicles feel). The
  correlation this field really has (:meth:`WindField.correlation`) is the spectrum's exact
  transform on the grid: at ``r >= L / 4`` it is about 10 % above ``rho(r)``. Vertical gusts do
  not vary with height (the UAVs of a scenario fly within a few metres of one altitude) and the
  components are independent (MIL-F-8785C treats them so at low altitude; the transverse form
  of its v and w spectra is not modelled).
* **Advection.** The frozen pattern moves with the horizontal mean wind (Taylor's frozen
  turbulence): the gust at ``(x, y)`` and ``t`` is the pattern's value at ``(x, y) - U t``.
* **Evolution.** So that gusts change without a mean wind too, the pattern is a blend of
  independent frozen fields ``F_k``, one per knot ``t_k = k T + t_0``, each weighted by
  ``cos(pi (t - t_k) / (2 T))`` for ``|t - t_k| < T``. At most two fields overlap and their
  weights' squares add up to 1, so the variance stays ``sigma^2`` at every instant; at a point
  moving with the mean wind the correlation over a lag ``tau`` (averaged over the knots'
  phase, ``t_0`` being drawn from the seed) is :func:`evolution_correlation`, whose integral
  time scale ``8 T / pi^2`` is ``gust_evolution_s``.

Everything is a function of ``(x, y, t)`` and the seed alone: fields are drawn from
``numpy.random.SeedSequence(entropy, spawn_key=(k, i))`` on demand, so every process of a
parallel world (``sitl.parallel``) sees the same wind whatever the order of its queries.
Sampling costs a few microseconds (plain floats, precomputed grids).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from sitl.vehicle_params import WindParams

__all__ = [
    "CELLS_PER_LENGTH",
    "GRID",
    "VON_KARMAN_A",
    "WindField",
    "evolution_correlation",
    "node_covariance",
]

#: ``a / L`` of the von Karman correlation (MIL-HDBK-1797: the 1.339 of the spectra)
VON_KARMAN_A = 1.339
#: grid nodes per scale length L
CELLS_PER_LENGTH = 16
#: nodes per side of a component's periodic grid
GRID = 512

_HALF_PI = 0.5 * math.pi


def node_covariance(length_m: float, n: int = GRID,
                    cells_per_length: int = CELLS_PER_LENGTH) -> np.ndarray:
    """Correlation between grid nodes of one component's frozen field, ``C[i, j]`` for an offset
    of ``(i, j)`` nodes (periodic), unit at zero offset: the inverse DFT of the band-limited
    von Karman spectrum (module docstring)."""
    spacing = length_m / cells_per_length
    k = 2.0 * math.pi * np.fft.fftfreq(n, spacing)
    a = VON_KARMAN_A * length_m
    s = (1.0 + (a * a) * (k[:, None] ** 2 + k[None, :] ** 2)) ** (-4.0 / 3.0)
    c = np.fft.ifft2(s).real
    return c / c[0, 0]


def _interpolated(c: np.ndarray, di: int, dj: int) -> float:
    """``E[f(p) f(p + (di, dj) cells)]`` over ``p`` uniform in a cell, for bilinear
    interpolation of a field with node covariance ``c`` (the weights' products average to 1/9,
    1/18 and 1/36 for equal, edge- and corner-neighbour node pairs)."""
    n = c.shape[0]
    w = ((0, 0, 1.0 / 3.0), (1, 1, 1.0 / 3.0), (0, 1, 1.0 / 6.0), (1, 0, 1.0 / 6.0))
    total = 0.0
    for ax, bx, wx in w:
        for ay, by, wy in w:
            total += wx * wy * float(c[(bx - ax + di) % n, (by - ay + dj) % n])
    return total


def evolution_correlation(lag_s: float, evolution_s: float) -> float:
    """Correlation of the gust at a point moving with the mean wind over ``lag_s`` seconds,
    for the knot blend of the module docstring with integral time scale ``evolution_s``."""
    knot = math.pi ** 2 / 8.0 * evolution_s
    x = abs(lag_s) / knot
    if x >= 2.0:
        return 0.0
    return (1.0 - 0.5 * x) * math.cos(_HALF_PI * x) + math.sin(_HALF_PI * x) / math.pi


class _Grid:
    """The frozen fields of the components that share one scale length (one grid)."""

    def __init__(self, length_m: float, axes: list[int], sigmas: list[float]) -> None:
        self.axes = axes
        self.inv = CELLS_PER_LENGTH / length_m
        cov = node_covariance(length_m)
        # Spectral filter sqrt(S) on the rfft grid, scaled so that the plane-averaged variance
        # of the interpolated field is sigma^2.
        spectrum = np.fft.fft2(cov).real.clip(min=0.0)
        mean_var = _interpolated(cov, 0, 0)
        self.filter = np.sqrt(spectrum[:, : GRID // 2 + 1] / mean_var)
        self.sigmas = sigmas
        self.cov = cov
        self.mean_var = mean_var


class WindField:
    """The wind (velocity of the air, ENU m/s) over the world: :meth:`at` ``(x, y, t)``.

    ``params`` give the mean and the gusts (module docstring); ``rng`` (default
    ``numpy.random.default_rng(0)``) seeds the field: two fields from equal generators are
    equal. Without gusts the field is the mean everywhere and draws nothing.
    """

    def __init__(self, params: WindParams, rng: np.random.Generator | None = None) -> None:
        self.params = params
        rng = rng if rng is not None else np.random.default_rng(0)
        self._mean = tuple(float(v) for v in params.mean_enu_mps)
        self._ue, self._un = self._mean[0], self._mean[1]
        self._entropy = int(rng.integers(0, 2**63))
        self._knot = math.pi ** 2 / 8.0 * params.gust_evolution_s
        self._t0 = float(rng.uniform(0.0, self._knot))
        gusty = [i for i in range(3) if params.gust_std_mps[i] > 0.0]
        lengths: dict[float, list[int]] = {}
        for i in gusty:
            lengths.setdefault(float(params.gust_length_m[i]), []).append(i)
        self._grids = [_Grid(length, axes, [float(params.gust_std_mps[i]) for i in axes])
                       for length, axes in lengths.items()]
        self.gusty = bool(gusty)
        self._fields: dict[int, list[list[memoryview]]] = {}
        self._t: float | None = None
        self._k: int | None = None
        # Per grid: 1/spacing, the two knots' fields, the components, and the bilinear
        # coefficients of the cells visited since the knot began (by flat node index).
        self._plan: list[tuple[float, list[memoryview], list[memoryview], list[int],
                               dict[int, list[tuple[float, ...]]]]] = []
        self._wa = self._wb = 0.0
        self._weights: dict[float, tuple[int, float, float]] = {}
        self._plans: dict[int, list] = {}

    # ------------------------------------------------------------------ the frozen fields

    def spacing(self, axis: int) -> float:
        """Grid spacing of component ``axis`` (m)."""
        return float(self.params.gust_length_m[axis]) / CELLS_PER_LENGTH

    def correlation(self, axis: int, offset_nodes: tuple[int, int]) -> float:
        """The spectrum's correlation of component ``axis`` between two points ``offset_nodes``
        grid steps apart (E, N), averaged over where the first lies in its cell: the theory the
        sampled field obeys (module docstring)."""
        for grid in self._grids:
            if axis in grid.axes:
                return _interpolated(grid.cov, *offset_nodes) / grid.mean_var
        raise ValueError(f"component {axis} has no gusts")

    def _draw(self, grid: _Grid, k: int, axis: int) -> np.ndarray:
        seq = np.random.SeedSequence(self._entropy, spawn_key=(k % 2**63, axis))
        white = np.random.default_rng(seq).standard_normal((GRID, GRID))
        f = np.fft.irfft2(np.fft.rfft2(white) * grid.filter, s=(GRID, GRID))
        return f * grid.sigmas[grid.axes.index(axis)]

    def _knot_fields(self, k: int) -> list[list[memoryview]]:
        """Per grid, per component: knot ``k``'s field padded by one wrapped row and column,
        flat, as a memoryview of plain floats. Kept for the knots around the last query."""
        fields = self._fields.get(k)
        if fields is None:
            fields = []
            for grid in self._grids:
                per_axis = []
                for axis in grid.axes:
                    padded = np.pad(self._draw(grid, k, axis), ((0, 1), (0, 1)), mode="wrap")
                    per_axis.append(memoryview(np.ascontiguousarray(padded).reshape(-1)))
                fields.append(per_axis)
            for old in [j for j in self._fields if j < k - 2 or j > k + 2]:
                del self._fields[old]
            self._fields[k] = fields
        return fields

    def _set_time(self, t: float) -> None:
        """Point the sampler at ``t``: the two knots' fields (and their cell caches) and the
        blend weights. Vehicles step one after the other over the same instants, so the
        weights of recent instants are kept."""
        weights = self._weights.get(t)
        if weights is None:
            s = (t - self._t0) / self._knot
            k = math.floor(s)
            u = _HALF_PI * (s - k)
            weights = (k, math.cos(u), math.sin(u))
            if len(self._weights) >= 256:
                self._weights.clear()
            self._weights[t] = weights
        k, self._wa, self._wb = weights
        if k != self._k:
            plan = self._plans.get(k)
            if plan is None:
                fa, fb = self._knot_fields(k), self._knot_fields(k + 1)
                plan = [(grid.inv, fa[g], fb[g], grid.axes, {})
                        for g, grid in enumerate(self._grids)]
                for old in [j for j in self._plans if j < k - 1 or j > k + 1]:
                    del self._plans[old]
                self._plans[k] = plan
            self._plan = plan
            self._k = k
        self._t = t

    @staticmethod
    def _cell(fa: list[memoryview], fb: list[memoryview], axes: list[int],
              i: int) -> list[tuple[int, float, float, float, float, float, float, float, float]]:
        """The bilinear coefficients of the cell whose first node has flat index ``i``, for both
        knots' fields: per component ``(axis, a, a_x, a_y, a_xy, b, b_x, b_y, b_xy)`` with
        ``f(tx, ty) = a + a_x tx + a_y ty + a_xy tx ty``."""
        j = i + GRID + 1
        out = []
        for c, axis in enumerate(axes):
            a, b = fa[c], fb[c]
            a00, a01, a10, a11 = a[i], a[i + 1], a[j], a[j + 1]
            b00, b01, b10, b11 = b[i], b[i + 1], b[j], b[j + 1]
            out.append((axis, a00, a10 - a00, a01 - a00, a11 - a10 - a01 + a00,
                        b00, b10 - b00, b01 - b00, b11 - b10 - b01 + b00))
        return out

    # ------------------------------------------------------------------ sampling

    def at(self, x: float, y: float, t: float) -> tuple[float, float, float]:
        """The air's velocity (ENU m/s) at ``(x, y)`` (ENU m) and simulated time ``t`` (s)."""
        if not self.gusty:
            return self._mean
        if t != self._t:
            self._set_time(t)
        out = list(self._mean)
        xa = x - self._ue * t
        ya = y - self._un * t
        wa, wb = self._wa, self._wb
        floor = math.floor
        n = GRID
        for inv, fa, fb, axes, cells in self._plan:
            fx = xa * inv
            fy = ya * inv
            ix = floor(fx)
            iy = floor(fy)
            tx = fx - ix
            ty = fy - iy
            i = (ix % n) * (n + 1) + iy % n
            coeffs = cells.get(i)
            if coeffs is None:
                coeffs = cells[i] = self._cell(fa, fb, axes, i)
            txy = tx * ty
            for axis, a, ax, ay, axy, b, bx, by, bxy in coeffs:
                out[axis] += (wa * (a + ax * tx + ay * ty + axy * txy)
                              + wb * (b + bx * tx + by * ty + bxy * txy))
        return out[0], out[1], out[2]

    def sample(self, points: Iterable[tuple[float, float]], t: float) -> np.ndarray:
        """:meth:`at` for many ``(x, y)`` at one time, shape (n, 3)."""
        return np.array([self.at(float(x), float(y), t) for x, y in points]).reshape(-1, 3)
