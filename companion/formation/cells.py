"""The cell list behind the many-robot avoidance (docs/equations.md, eqs 13-15's cutoff).

Only pairs closer than the cutoff ``c = 2 dR_avoid`` enter eq 15's sum, so each point needs
the others within ``c``. The plane is cut into vertical strips of width ``h = c / STRIPS``
(a hair more) and into rows of height ``c / ROWS``; the points are sorted once by ``(strip,
row)``, so any run of rows of one strip is one contiguous range of the sorted order, found in
a table of where each cell starts. A point of strip ``s`` and row ``r`` has every point within
``c`` of it in strips ``s - STRIPS .. s + STRIPS``, in strip ``s + k`` within
:data:`HALF_ROWS` ``[|k|]`` rows of ``r`` (at least ``(|k| - 1) h`` away across, a strip two
over needs only ``sqrt(1 - 1/4)`` of the height). For a swarm avoiding itself each pair is
proposed once: a point takes the later points of its own strip up to ``r + ROWS`` and the
windows of the strips to its right (:func:`half_runs`); against other points it takes every
window (:func:`full_runs`). The candidates are a superset of the pairs within the cutoff
(the cutoff is widened by a tolerance covering rounding at the coordinates' magnitude); the
caller decides each pair exactly.

Rows are padded by ``ROWS`` empty rows at each end of a strip and strips by ``STRIPS`` empty
ones on each side, so windows need no clipping (a lookup below the first cell reads 0). Cell
indices are clipped at ``CELL_CLIP`` (clipping is monotone, so very distant points only share
edge cells: correct, merely slower); when the occupied box has many more cells than points
(sparse or far-flung points) the table is replaced by a binary search in the sorted keys.

Per-point, per-block and per-pair arrays are carved from buffers the thread keeps between
calls (:class:`Scratch`) and written with ``out=``: on a virtual machine a freshly mapped page
costs microseconds, which for fresh temporaries of every operation was as much as the
arithmetic.
"""

from __future__ import annotations

import math
import threading
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

#: rows per cutoff: each window overshoots the cutoff by at most one row
ROWS = 8
#: strips per cutoff: narrower strips trim the windows' corners, at a run more per point
STRIPS = 1
#: half-height in rows of the window in the strip ``k`` over (points there are at least
#: ``(k - 1) h`` away across, so within ``sqrt(c^2 - ((k - 1) h)^2)`` up or down)
HALF_ROWS = (ROWS,) + tuple(math.ceil(ROWS * math.sqrt(1.0 - ((k - 1) / STRIPS) ** 2))
                            for k in range(1, STRIPS + 1))
#: cell indices are clipped here (keys then fit in int64 whatever the coordinates)
CELL_CLIP = 2**28
#: the start table is used while it has at most this many cells per point (plus a floor)
TABLE_PER_POINT = 16
TABLE_FLOOR = 4096
_EPS = float(np.finfo(float).eps)


class Geometry(NamedTuple):
    """The cells shared by the points and the others: ``ox``/``oy`` the origin (``STRIPS``
    strips and ``ROWS`` rows below the data), ``inv_x``/``inv_y`` the reciprocal strip width
    and row height, ``rows`` rows per strip (padding included), ``cells`` the number of cell
    keys (``strip * rows + row``) and ``table`` whether they get a start table."""

    ox: float
    oy: float
    inv_x: float
    inv_y: float
    rows: int
    cells: int
    table: bool

    @classmethod
    def of(cls, lo: tuple[float, float], hi: tuple[float, float], cutoff: float,
           points: int) -> Geometry:
        """The cells for coordinates in ``[lo, hi]`` per axis and ``points`` points (both sets).

        ``reach = cutoff (1 + 1e-9) + tol``, ``tol`` covering the rounding of coordinate
        differences at the data's magnitude, bounds every pair the caller can keep; strips and
        rows are ``reach (1 + 1e-6)`` over ``STRIPS`` and ``ROWS`` (the margin covers the
        rounding of the cell indices), so such a pair is at most ``STRIPS`` strips and
        ``HALF_ROWS`` rows apart.
        """
        (x0, y0), (x1, y1) = lo, hi
        scale = max(abs(x0), abs(y0), abs(x1), abs(y1), cutoff)
        reach = (cutoff * (1.0 + 1e-9) + 64.0 * _EPS * scale) * (1.0 + 1e-6)
        inv_x = STRIPS / reach
        inv_y = ROWS / reach
        ox = x0 - STRIPS / inv_x
        oy = y0 - ROWS / inv_y
        strips = int(min((x1 - ox) * inv_x, CELL_CLIP)) + STRIPS + 1
        rows = int(min((y1 - oy) * inv_y, CELL_CLIP)) + ROWS + 1
        cells = strips * rows
        return cls(ox, oy, inv_x, inv_y, rows, cells,
                   cells <= TABLE_PER_POINT * points + TABLE_FLOOR)


def geometry(pc: NDArray[np.complex128], oc: NDArray[np.complex128] | None,
             cutoff: float) -> Geometry:
    """The :class:`Geometry` of points ``pc`` and (if given) others ``oc``, as ``x + i y``."""
    x, y = pc.real, pc.imag
    lo, hi = (float(x.min()), float(y.min())), (float(x.max()), float(y.max()))
    count = pc.shape[0]
    if oc is not None:
        x, y = oc.real, oc.imag
        lo = (min(lo[0], float(x.min())), min(lo[1], float(y.min())))
        hi = (max(hi[0], float(x.max())), max(hi[1], float(y.max())))
        count += oc.shape[0]
    return Geometry.of(lo, hi, cutoff, count)


class Scratch(dict):
    """Named typed arrays (``scratch[name]``, full size: slice it) carved from one ``uint8``
    buffer. ``sizes`` maps each name to ``(count, dtype)``.

    With a ``slot`` the buffer is the calling thread's buffer of that name, kept between calls
    and grown when too small: a swarm is evaluated every tick, and on a virtual machine
    mapping fresh pages for the arrays cost as much as the arithmetic on them. A thread keeps
    one buffer per slot (the largest it needed) and the views of its last layout; without a
    slot the buffer is the call's own.
    """

    def __init__(self, sizes: dict[str, tuple[int, type]], slot: str | None = None) -> None:
        signature = tuple(sizes.items())
        kept = None if slot is None else _KEPT.__dict__.get(slot)
        if kept is not None and kept[0] == signature:
            super().__init__(kept[2])
            return
        layout = []
        total = 64
        for name, (count, dtype) in sizes.items():
            nbytes = count * _ITEMSIZE[dtype]
            layout.append((name, total, nbytes, dtype))
            total += -(-nbytes // 64) * 64
        if kept is not None and kept[1].shape[0] >= total:
            buf = kept[1]
        else:
            grown = 0 if kept is None else kept[1].shape[0] * 5 // 4
            buf = np.empty(max(total, grown), dtype=np.uint8)
        views = {name: buf[start:start + nbytes].view(dtype)
                 for name, start, nbytes, dtype in layout}
        if slot is not None:
            _KEPT.__dict__[slot] = (signature, buf, views)
        super().__init__(views)


_KEPT = threading.local()


_ITEMSIZE = {t: np.dtype(t).itemsize for t in (np.float64, np.int64, np.intp, np.complex128)}


class Cells(NamedTuple):
    """Points sorted by cell: ``order`` sorts them, ``xy`` the sorted points (``x + i y``),
    ``keys`` their sorted cell keys, ``starts`` the start table (``starts[k]`` = how many
    keys are below ``k``; None when binary search in ``keys`` replaces it)."""

    order: NDArray[np.intp]
    xy: NDArray[np.complex128]
    keys: NDArray[np.int64]
    starts: NDArray[np.int64] | None


def sort_cells(pc: NDArray[np.complex128], g: Geometry, s: Scratch, prefix: str,
               indexed: bool = True) -> Cells:
    """Sort the points ``pc`` by cell key into the scratch arrays ``prefix + 'keys'`` etc.;
    ``indexed``: build the start table too (the points will be searched, not only query)."""
    n = pc.shape[0]
    keys = s[prefix + "keys"][:n]
    order = s[prefix + "order"][:n]
    xy = s[prefix + "xy"][:n]
    strip = s["f1"][:n]
    row = s["f2"][:n]
    np.subtract(pc.real, g.ox, out=strip)
    strip *= g.inv_x
    np.subtract(pc.imag, g.oy, out=row)
    row *= g.inv_y
    if g.table:
        # Few cells: keys below 2**53, so the float arithmetic is exact.
        np.floor(strip, out=strip)
        np.floor(row, out=row)
        strip *= g.rows
        strip += row
        np.copyto(keys, strip, casting="unsafe")
    else:
        np.minimum(strip, CELL_CLIP, out=strip)
        np.minimum(row, CELL_CLIP, out=row)
        keys[:] = np.floor(strip).astype(np.int64) * g.rows + np.floor(row).astype(np.int64)
    shift = max(n - 1, 1).bit_length()
    if g.cells < 2 ** (62 - shift):
        # One sort of (key, index) packed in an int64 is several times faster than argsort.
        keys <<= shift
        keys |= iota(n)
        keys.sort()
        np.bitwise_and(keys, (1 << shift) - 1, out=order)
        keys >>= shift
    else:
        order[:] = np.argsort(keys, kind="stable")
        keys[:] = keys[order]
    pc.take(order, out=xy, mode="clip")
    starts = None
    if g.table and indexed:
        starts = s[prefix + "starts"][:g.cells + 1]
        starts[:] = 0
        np.add.at(starts[1:], keys, 1)
        np.cumsum(starts, out=starts)
    return Cells(order, xy, keys, starts)


def _starts(cells: Cells, q: NDArray[np.int64], out: NDArray[np.int64]) -> NDArray[np.int64]:
    """How many sorted keys are below each key ``q`` (the first position of its cell)."""
    if cells.starts is not None:
        return cells.starts.take(q, out=out, mode="clip")
    out[...] = np.searchsorted(cells.keys, q)
    return out


def _window_keys(g: Geometry, strips) -> NDArray[np.int64]:
    """Key offsets ``(2 len(strips), 1)``: first and one-past-last key of the window in each
    strip offset ``k`` of ``strips``."""
    edges = []
    for k in strips:
        half = HALF_ROWS[abs(k)]
        edges += [k * g.rows - half, k * g.rows + half + 1]
    return np.array(edges, dtype=np.int64)[:, None]


def _runs(c: Cells, key, edges, b0: int, b1: int, s: Scratch):
    """Window bounds of queries ``key`` (keys ``b0 .. b1``) in ``c``: ``(low, count)``,
    ``(len(edges) / 2, b)`` each, ``owner`` (the query of each run) and the looked-up
    positions ``pos``, all in ``s``."""
    b = b1 - b0
    runs = edges.shape[0] // 2
    q = s["q"][:2 * runs * b].reshape(2 * runs, b)
    np.add(key[None, :], edges, out=q)
    pos = _starts(c, q, s["pos"][:2 * runs * b].reshape(2 * runs, b))
    low = s["low"][:runs * b].reshape(runs, b)
    count = s["count"][:runs * b].reshape(runs, b)
    low[:] = pos[0::2]
    np.subtract(pos[1::2], pos[0::2], out=count)
    owner = s["owner"][:runs * b].reshape(runs, b)
    owner[:] = iota(b1)[b0:]
    return low, count, owner, pos


def half_runs(c: Cells, g: Geometry, b0: int, b1: int, s: Scratch):
    """The runs of candidates of queries ``b0 .. b1`` of a set avoiding itself, each pair once:
    ``(low, count, owner)``, run ``r`` covering sorted positions ``low[r] .. low[r] +
    count[r] - 1`` for query ``owner[r]``. A query's first run is the rest of its own strip up
    to ``ROWS`` rows above it, then one run per strip to its right."""
    edges = _window_keys(g, range(STRIPS + 1))
    low, count, owner, pos = _runs(c, c.keys[b0:b1], edges, b0, b1, s)
    low[0] = iota(b1 + 1)[b0 + 1:]
    np.subtract(pos[1], low[0], out=count[0])
    return low.ravel(), count.ravel(), owner.ravel()


def full_runs(q_cells: Cells, o_cells: Cells, g: Geometry, b0: int, b1: int, s: Scratch):
    """The runs of candidates among the others of queries ``b0 .. b1`` (see
    :func:`half_runs`): the windows of strips ``s - STRIPS .. s + STRIPS``."""
    edges = _window_keys(g, range(-STRIPS, STRIPS + 1))
    low, count, owner, _ = _runs(o_cells, q_cells.keys[b0:b1], edges, b0, b1, s)
    return low.ravel(), count.ravel(), owner.ravel()


def expand(low, count, owner) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every candidate of the runs: ``ii`` its query (``owner``), ``jj`` its sorted position
    among the others (run ``r`` covers ``low[r] .. low[r] + count[r] - 1``)."""
    ends = np.cumsum(count)
    total = int(ends[-1]) if ends.size else 0
    jj = np.repeat(low - ends + count, count)
    jj += iota(total)
    return np.repeat(owner, count), jj


_IOTA = np.arange(0)


def iota(n: int) -> NDArray[np.intp]:
    """``np.arange(n)``, read-only, from one array kept and grown as needed."""
    global _IOTA
    if _IOTA.shape[0] < n:
        grown = np.arange(max(n, 2 * _IOTA.shape[0], 4096))
        grown.flags.writeable = False
        _IOTA = grown
    return _IOTA[:n]
