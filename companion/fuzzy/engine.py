"""Zero-order Sugeno inference in plain numpy (paper section 3, "UAV Controllers").

The paper's four helicopter controllers are "Sugeno constant fuzzy logic" with "a weighted
average defuzzification method"; every rule is an AND of one set per input and "membership
products determine the strength of each rule". The rule bases are complete grids (one rule per
combination of input sets: 5*5*5*3 = 375 for roll/pitch, section 3.1), so the consequents are an
ndarray with one axis per input. For rule ``(i1, ..., ik)`` with constant consequent
``c[i1, ..., ik]``::

    w(i1..ik)(x) = prod_j mu_j,ij(x_j)                     (product AND)
    y(x)         = sum w * c / sum w                         (weighted average)

Inputs are clipped to their variable's range first. When the total weight is zero (possible only
with explicit sets that leave gaps) the output is ``default``.

One entry point, :meth:`SugenoFIS.evaluate`, takes ``x`` of shape ``(k,)`` (one evaluation,
returns a float) or ``(B, k)`` (a batch, returns ``(B,)``); :meth:`SugenoFIS.evaluate_one` takes
one input vector as plain floats (the controllers' loop). Three paths compute the same output:

- general: memberships of every set, then one ``einsum`` contraction of the consequent grid
  (the total weight of a full grid factorises: ``sum w = prod_j sum_i mu_j,i``);
- triangular partitions (the default sets, or explicit triangles whose feet lie on the
  neighbouring peaks, with shoulders at both ends): at most two adjacent sets of each input are
  non-zero, with memberships ``1 - t`` and ``t`` summing to one, so only the ``2**k`` rules of the
  grid cell around ``x`` fire and their weights already sum to one. The Sugeno output is then the
  multilinear interpolation of the consequent grid between the set peaks (16 rules instead of 375
  for roll/pitch):

  - one evaluation (``(k,)`` or :meth:`SugenoFIS.evaluate_one`), in plain floats: the bracketing
    peaks of each input by bisection, then ``k`` rounds of linear interpolation that halve the
    cell's ``2**k`` corner consequents to one value (numpy's per-call overhead would be most of
    the time for one vector);
  - a batch of uniform partitions, vectorised: the cell index and the ``2**k`` corner weights of
    every row at once.
"""

from __future__ import annotations

import itertools
import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Gaussian", "InputVariable", "SugenoFIS", "Triangular"]


@dataclass(frozen=True)
class Triangular:
    """Triangular set with feet ``a``, ``c`` and peak ``b``; ``a = -inf`` / ``c = +inf`` makes it
    a left / right shoulder (membership 1 beyond the peak)."""

    a: float
    b: float
    c: float
    label: str = ""

    def __post_init__(self) -> None:
        if not (self.a < self.b < self.c):
            raise ValueError(f"triangular set needs a < b < c, got {self.a}, {self.b}, {self.c}")

    @property
    def peak(self) -> float:
        return self.b

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        left = np.ones_like(x) if math.isinf(self.a) else (x - self.a) / (self.b - self.a)
        right = np.ones_like(x) if math.isinf(self.c) else (self.c - x) / (self.c - self.b)
        return np.clip(np.minimum(left, right), 0.0, 1.0)


@dataclass(frozen=True)
class Gaussian:
    """Gaussian set ``exp(-(x - mean)^2 / (2 sigma^2))``."""

    mean: float
    sigma: float
    label: str = ""

    def __post_init__(self) -> None:
        if not self.sigma > 0:
            raise ValueError(f"gaussian set needs sigma > 0, got {self.sigma}")

    @property
    def peak(self) -> float:
        return self.mean

    def __call__(self, x: np.ndarray) -> np.ndarray:
        z = (np.asarray(x, dtype=float) - self.mean) / self.sigma
        return np.exp(-0.5 * z * z)


MembershipSet = Triangular | Gaussian

_LABELS = {
    3: ("N", "Z", "P"),
    5: ("NB", "NS", "Z", "PS", "PB"),
    7: ("NB", "NM", "NS", "Z", "PS", "PM", "PB"),
}


def _uniform_sets(lo: float, hi: float, n: int) -> tuple[Triangular, ...]:
    peaks = np.linspace(lo, hi, n)
    labels = _LABELS.get(n, tuple(f"S{i}" for i in range(n)))
    sets = []
    for i, p in enumerate(peaks):
        a = -math.inf if i == 0 else float(peaks[i - 1])
        c = math.inf if i == n - 1 else float(peaks[i + 1])
        sets.append(Triangular(a, float(p), c, labels[i]))
    return tuple(sets)


@dataclass(frozen=True)
class InputVariable:
    """One FIS input: a name, its range ``[lo, hi]`` (inputs are clipped to it) and its sets."""

    name: str
    lo: float
    hi: float
    sets: tuple[MembershipSet, ...]
    unit: str = ""

    def __post_init__(self) -> None:
        if not self.lo < self.hi:
            raise ValueError(f"input {self.name!r}: needs lo < hi, got [{self.lo}, {self.hi}]")
        if len(self.sets) < 2:
            raise ValueError(f"input {self.name!r}: needs at least two sets")
        object.__setattr__(self, "sets", tuple(self.sets))
        # Every set as arrays, so that all memberships of an input are one vectorized formula:
        # triangle min(1 + (x - b)/(b - a), 1 - (x - b)/(c - b)) clipped to [0, 1] (a slope of 0
        # for a shoulder), Gaussian exp(-((x - b)/sigma)^2 / 2).
        gauss = np.array([isinstance(s, Gaussian) for s in self.sets])
        peak = np.array([s.peak for s in self.sets], dtype=float)
        left = np.array([0.0 if isinstance(s, Gaussian) or math.isinf(s.a) else 1 / (s.b - s.a)
                         for s in self.sets])
        right = np.array([0.0 if isinstance(s, Gaussian) or math.isinf(s.c) else 1 / (s.c - s.b)
                          for s in self.sets])
        inv_sigma = np.array([1 / s.sigma if isinstance(s, Gaussian) else 0.0 for s in self.sets])
        object.__setattr__(self, "_vec", (gauss, peak, left, right, inv_sigma))

    @classmethod
    def uniform(cls, name: str, lo: float, hi: float, n: int, unit: str = "") -> InputVariable:
        """``n`` triangular sets with equally spaced peaks from ``lo`` to ``hi``, neighbouring feet
        on neighbouring peaks, shoulders at both ends (the default partition)."""
        if n < 2:
            raise ValueError(f"input {name!r}: needs at least two sets, got {n}")
        return cls(name, float(lo), float(hi), _uniform_sets(float(lo), float(hi), n), unit)

    @property
    def size(self) -> int:
        return len(self.sets)

    @property
    def peaks(self) -> np.ndarray:
        return np.array([s.peak for s in self.sets])

    @property
    def is_uniform_partition(self) -> bool:
        """True when the sets are exactly :meth:`uniform` ones (the fast path applies)."""
        ref = _uniform_sets(self.lo, self.hi, self.size)
        return all(
            isinstance(s, Triangular)
            and all(
                (math.isinf(u) and math.isinf(v) and u == v) or math.isclose(u, v, abs_tol=1e-12)
                for u, v in ((s.a, r.a), (s.b, r.b), (s.c, r.c))
            )
            for s, r in zip(self.sets, ref, strict=True)
        )

    @property
    def is_triangular_partition(self) -> bool:
        """True when every set is triangular, the first a left and the last a right shoulder, and
        the feet of each set lie exactly on its neighbours' peaks: at any ``x`` at most two
        neighbouring sets are non-zero and their memberships sum to one (the one-evaluation fast
        path of :class:`SugenoFIS` applies)."""
        sets = self.sets
        if not all(isinstance(s, Triangular) for s in sets):
            return False
        if not (math.isinf(sets[0].a) and math.isinf(sets[-1].c)):
            return False
        return all(left.b == right.a and left.c == right.b
                   for left, right in itertools.pairwise(sets))

    def memberships(self, x: np.ndarray) -> np.ndarray:
        """Membership of every set, shape ``x.shape + (size,)`` (``x`` is not clipped here)."""
        gauss, peak, left, right, inv_sigma = self._vec
        d = np.asarray(x, dtype=float)[..., None] - peak
        tri = np.clip(np.minimum(1.0 + d * left, 1.0 - d * right), 0.0, 1.0)
        if not gauss.any():
            return tri
        z = d * inv_sigma
        return np.where(gauss, np.exp(-0.5 * z * z), tri)


class SugenoFIS:
    """A zero-order Sugeno controller over a full rule grid (paper section 3).

    ``consequents`` has shape ``(n1, ..., nk)``, one axis per input in ``inputs`` order;
    ``consequents[i1, ..., ik]`` is the constant output of the rule
    "x1 is set i1 AND ... AND xk is set ik".
    """

    def __init__(self, inputs: Sequence[InputVariable], consequents: np.ndarray,
                 name: str = "", default: float = 0.0) -> None:
        self.inputs = tuple(inputs)
        self.name = name
        self.default = float(default)
        table = np.array(consequents, dtype=float)
        shape = tuple(v.size for v in self.inputs)
        if table.shape != shape:
            raise ValueError(f"{name or 'FIS'}: consequents shape {table.shape} does not match "
                             f"the input sets {shape}")
        if not np.all(np.isfinite(table)):
            raise ValueError(f"{name or 'FIS'}: consequents must be finite")
        table.setflags(write=False)
        self.consequents = table
        k = len(self.inputs)
        self._k = k
        self._lo = np.array([v.lo for v in self.inputs])
        self._hi = np.array([v.hi for v in self.inputs])
        self.uniform = all(v.is_uniform_partition for v in self.inputs)
        letters = "abcdefghijklmnopqrstuvwxyz"
        if k > len(letters) - 1:
            raise ValueError(f"{name or 'FIS'}: at most {len(letters) - 1} inputs")
        axes = letters[1:k + 1]
        if self.uniform:
            n = np.array(shape)
            self._inv_step = (n - 1) / (self._hi - self._lo)
            # Clip just below the last peak so that the cell index needs no second clip: at the
            # upper end the corner weight is 1 - 1e-16 instead of 1.
            self._u_max = np.nextafter((n - 1).astype(float), 0.0)
            self._strides = (np.array(table.strides) // table.itemsize).astype(np.intp)
            bits = np.array(list(itertools.product((0, 1), repeat=k)), dtype=np.intp)
            self._corner_offsets = bits @ self._strides
            # Corner weight of corner c is prod_j (1 - t_j or t_j): gather from [1 - t, t].
            self._corner_pick = np.arange(k) + k * bits
            self._flat = table.ravel()
        self._cells = self._cell_tables(table) if all(
            v.is_triangular_partition for v in self.inputs) else None
        self._general_sum = ",".join(f"a{c}" for c in axes) + f",{axes}->a"
        probe = [np.ones((8, m)) for m in shape]
        self._general_path = np.einsum_path(self._general_sum, *probe, table, optimize="greedy")[0]

    def _cell_tables(self, table: np.ndarray) -> tuple[tuple, list[tuple[float, ...]]]:
        """Plain-float tables of the one-evaluation path: per input ``(lo, hi, peaks, 1 / peak
        gaps, cell stride, last cell)``, and per grid cell (the box between neighbouring peaks,
        flat index ``sum_j i_j * stride_j``) the consequents of its ``2**k`` corners, the first
        input's bit the most significant (``itertools.product`` order)."""
        k = self._k
        cells_shape = tuple(v.size - 1 for v in self.inputs)
        strides = [int(np.prod(cells_shape[j + 1:], dtype=np.intp)) for j in range(k)]
        axes = []
        for v, stride in zip(self.inputs, strides, strict=True):
            peaks = [float(s.peak) for s in v.sets]
            inv_gap = [1.0 / (b - a) for a, b in itertools.pairwise(peaks)]
            axes.append((float(v.lo), float(v.hi), peaks, inv_gap, stride, len(peaks) - 2))
        bits = list(itertools.product((0, 1), repeat=k))
        corners = [tuple(float(table[tuple(i + b for i, b in zip(cell, corner, strict=True))])
                         for corner in bits)
                   for cell in itertools.product(*(range(n) for n in cells_shape))]
        return tuple(axes), corners

    @property
    def shape(self) -> tuple[int, ...]:
        return self.consequents.shape

    @property
    def rule_count(self) -> int:
        return int(self.consequents.size)

    def peaks(self) -> list[np.ndarray]:
        """The set peaks of every input (the grid on which the consequents are defined)."""
        return [v.peaks for v in self.inputs]

    def _batch(self, x: np.ndarray) -> tuple[np.ndarray, bool]:
        x = np.asarray(x, dtype=float)
        if x.ndim == 1 and x.shape[0] == self._k:
            return x.reshape(1, self._k), True
        if x.ndim == 2 and x.shape[1] == self._k:
            return x, False
        raise ValueError(f"{self.name or 'FIS'}: expected shape ({self._k},) or "
                         f"(B, {self._k}), got {x.shape}")

    def evaluate(self, x: np.ndarray) -> float | np.ndarray:
        """Sugeno output for one input vector ``(k,)`` -> float, or a batch ``(B, k)`` -> ``(B,)``.

        Inputs are clipped to their ranges. One vector on triangular partitions takes the plain-
        float path of :meth:`evaluate_one`; a batch on uniform partitions the vectorised two-sets-
        per-input path; anything else (Gaussian sets, sets with gaps) the general path.
        """
        xb, single = self._batch(x)
        if single and self._cells is not None:
            return self.evaluate_one(xb[0].tolist())
        y = self._sparse(xb) if self.uniform else self._general(xb)
        return float(y[0]) if single else y

    def evaluate_one(self, x: Sequence[float]) -> float:
        """Sugeno output for one input vector given as ``k`` plain numbers (the controllers' loop
        path; the same value as :meth:`evaluate` of that vector). Inputs are clipped to their
        ranges; a NaN input gives ``default`` (the general path's zero-weight guard).

        On a triangular partition (module docstring) this is the multilinear interpolation of
        the consequents at the corners of the cell around ``x``, which equals the product-AND
        weighted average of the ``2**k`` rules that fire; otherwise the general path."""
        if len(x) != self._k:
            raise ValueError(f"{self.name or 'FIS'}: expected {self._k} inputs, got {len(x)}")
        if self._cells is None:
            return float(self._general(np.asarray(x, dtype=float).reshape(1, self._k))[0])
        axes, corners = self._cells
        cell = 0
        ts = []
        for xj, (lo, hi, peaks, inv_gap, stride, last) in zip(x, axes, strict=True):
            v = float(xj)
            if not lo <= v <= hi:
                if v != v:
                    return self.default
                v = lo if v < lo else hi
            # Cell i between peaks i and i + 1, and t = the membership of set i + 1 (set i has
            # 1 - t); beyond the end peaks a shoulder alone fires (t = 0 or 1 in the end cell).
            i = bisect_right(peaks, v) - 1
            if i < 0:
                i, t = 0, 0.0
            elif i > last:
                i, t = last, 1.0
            else:
                t = (v - peaks[i]) * inv_gap[i]
            cell += i * stride
            ts.append(t)
        return _interpolate(corners[cell], ts)


    def evaluate_general(self, x: np.ndarray) -> float | np.ndarray:
        """The same inference always over all rules (product AND of every set's membership,
        weighted average, zero-weight guard): the reference for the fast path."""
        xb, single = self._batch(x)
        y = self._general(xb)
        return float(y[0]) if single else y

    def _sparse(self, xb: np.ndarray) -> np.ndarray:
        bad = np.isnan(xb).any(axis=1)
        if bad.any():
            # A NaN input fires no rule: ``default``, as on the general path.
            y = np.full(xb.shape[0], float(self.default))
            if not bad.all():
                y[~bad] = self._sparse(xb[~bad])
            return y
        # Position in units of the peak spacing, clipped to the range (= clipping the inputs).
        u = np.minimum(np.maximum((xb - self._lo) * self._inv_step, 0.0), self._u_max)
        cell = u.astype(np.intp)
        t = u - cell
        w = np.concatenate((1.0 - t, t), axis=1)[:, self._corner_pick].prod(axis=2)
        corner = self._flat[(cell @ self._strides)[:, None] + self._corner_offsets]
        return np.einsum("ab,ab->a", w, corner)

    def _general(self, xb: np.ndarray) -> np.ndarray:
        xc = np.minimum(np.maximum(xb, self._lo), self._hi)
        mus = [v.memberships(xc[:, j]) for j, v in enumerate(self.inputs)]
        num = np.einsum(self._general_sum, *mus, self.consequents, optimize=self._general_path)
        den = np.prod([m.sum(axis=1) for m in mus], axis=0)
        ok = den > 1e-12
        return np.where(ok, num / np.where(ok, den, 1.0), self.default)


def _interpolate(c: tuple[float, ...], ts: list[float]) -> float:
    """Multilinear interpolation in a unit cell: ``c`` holds the values at its ``2**k`` corners
    (the first coordinate the most significant bit), ``ts`` the position in the cell. Each round
    interpolates along one coordinate: corners ``m`` and ``m + n`` differ in it, so the corners
    halve. Written out for the controllers' sizes (k = 1, 3, 4: straight-line code runs about
    twice as fast as the loop in CPython), the loop for any other k."""
    k = len(ts)
    if k == 4:
        t, u = ts[0], 1.0 - ts[0]
        c = (u * c[0] + t * c[8], u * c[1] + t * c[9], u * c[2] + t * c[10],
             u * c[3] + t * c[11], u * c[4] + t * c[12], u * c[5] + t * c[13],
             u * c[6] + t * c[14], u * c[7] + t * c[15])
        ts = ts[1:]
        k = 3
    if k == 3:
        t, u = ts[0], 1.0 - ts[0]
        c = (u * c[0] + t * c[4], u * c[1] + t * c[5], u * c[2] + t * c[6],
             u * c[3] + t * c[7])
        t, u = ts[1], 1.0 - ts[1]
        c = (u * c[0] + t * c[2], u * c[1] + t * c[3])
        t = ts[2]
        return (1.0 - t) * c[0] + t * c[1]
    if k == 1:
        t = ts[0]
        return (1.0 - t) * c[0] + t * c[1]
    vals = list(c)
    n = len(vals)
    for t in ts:
        u = 1.0 - t
        n //= 2
        for m in range(n):
            vals[m] = u * vals[m] + t * vals[m + n]
    return vals[0]
