"""Encounters between vehicles: closest approach of 4-D tracks, exact between their samples.

A ``Track`` is one vehicle's position against time, linear between its samples (a flown trace at
its 20 Hz samples, or a plan sampled at its joints and along its arcs), with an altitude band
``[alt_lo_m, alt_hi_m]`` (one altitude for a flown track; for a plan, the band a vehicle may be
in while it climbs to its layer). Two vehicles are *vertically close* when the gap between their
bands is below a vertical minimum, and they *lose separation* when, while vertically close,
their horizontal distance is below a horizontal minimum.

Everything here is exact for piecewise-linear tracks. The tracks are put on one time grid (the
union of their sample times: a piecewise-linear function sampled at a superset of its own
samples is the same function), so between two grid points both vehicles of a pair move on
straight lines at constant velocity, and their relative position is ``d(τ) = d0 + τ·Δ``,
τ ∈ [0, 1]. The vertical band gaps are linear in τ too, so the times at which the pair is
vertically close are one interval of τ, and the closest horizontal approach inside it is the
clipped minimiser of the quadratic ``|d0 + τ·Δ|²``: no sampling, nothing missed between samples.

It is fast because it is vectorised and pruned: the grid intervals are grouped in blocks, each
vehicle's bounding box (east, north, altitude) is taken per block, and a (pair, block) is
evaluated exactly only when the boxes allow it (the box distance is a lower bound of the
distance inside the block). ``closest`` is a branch and bound on those bounds; ``encounters``
and ``block_minima`` evaluate only the blocks that can hold what they look for.

Pure numpy: the planner predicts conflicts with it and the ``separation`` check judges flights
with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .geometry import Vec2

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BLOCK = 32  # grid intervals per block for the pruning bounds (closest, encounters)


@dataclass(frozen=True, eq=False)
class Track:
    """One vehicle's 4-D track: samples in time, linear in between; NaN samples are gaps."""

    name: str
    t_s: FloatArray  # strictly increasing
    east_m: FloatArray
    north_m: FloatArray
    alt_lo_m: FloatArray  # the vehicle is somewhere in [alt_lo_m, alt_hi_m]
    alt_hi_m: FloatArray

    @staticmethod
    def at_altitude(
        name: str, t_s: FloatArray, east_m: FloatArray, north_m: FloatArray, alt_m: FloatArray
    ) -> Track:
        """A track with one altitude per sample (a flown trace)."""
        return Track(name, t_s, east_m, north_m, alt_m, alt_m)


@dataclass(frozen=True)
class Approach:
    """Two vehicles at one moment: their horizontal and vertical distance, and where they were."""

    a: str
    b: str
    t_s: float
    horizontal_m: float
    vertical_m: float  # the gap between their altitude bands (0 when the bands overlap)
    a_m: Vec2
    b_m: Vec2

    @property
    def pair(self) -> str:
        return f"{self.a}–{self.b}"

    @property
    def at_m(self) -> Vec2:
        """Midway between the two vehicles."""
        return (0.5 * (self.a_m[0] + self.b_m[0]), 0.5 * (self.a_m[1] + self.b_m[1]))


@dataclass(frozen=True)
class Encounter:
    """One window of time in which a pair was inside the minima, and its closest moment."""

    t_start_s: float
    t_end_s: float
    closest: Approach

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s


@dataclass(frozen=True)
class BlockMinima:
    """Per block of the grid (``t_s``: its start), the closest approach inside it, if any."""

    t_s: FloatArray  # block start times
    horizontal_m: FloatArray  # +inf where no pair qualifies in the block
    vertical_m: FloatArray
    pair_a: tuple[str, ...]  # "" where none
    pair_b: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class _Grid:
    """Every track on one time grid, as (vehicles × times) arrays, NaN where a track is absent."""

    names: tuple[str, ...]
    t: FloatArray
    e: FloatArray
    n: FloatArray
    lo: FloatArray
    hi: FloatArray
    pa: IntArray  # the pairs (a < b), as vehicle rows
    pb: IntArray

    @property
    def n_intervals(self) -> int:
        return max(int(self.t.shape[0]) - 1, 0)


def _grid(tracks: Sequence[Track]) -> _Grid:
    names = tuple(tr.name for tr in tracks)
    usable = [tr for tr in tracks if tr.t_s.shape[0] > 0]
    cols = ("east_m", "north_m", "alt_lo_m", "alt_hi_m")
    pa, pb = np.triu_indices(len(tracks), 1)
    if not usable:
        empty = np.zeros((len(tracks), 0))
        return _Grid(names, np.zeros(0), empty, empty, empty, empty, pa, pb)
    ref = max(usable, key=lambda tr: tr.t_s.shape[0]).t_s
    offsets: list[int] = []
    for tr in tracks:  # the usual case: every track's times are a run of the longest one's
        k0 = int(np.searchsorted(ref, tr.t_s[0])) if tr.t_s.shape[0] else 0
        k1 = k0 + tr.t_s.shape[0]
        if k1 > ref.shape[0] or not np.array_equal(ref[k0:k1], tr.t_s):
            break
        offsets.append(k0)
    arrays: dict[str, FloatArray] = {}
    if len(offsets) == len(tracks):
        t = ref
        for c in cols:
            a = np.full((len(tracks), t.shape[0]), np.nan)
            for row, (tr, k0) in enumerate(zip(tracks, offsets, strict=True)):
                a[row, k0 : k0 + tr.t_s.shape[0]] = getattr(tr, c)
            arrays[c] = a
    else:  # different clocks: the union of the sample times, each track interpolated onto it
        t = np.unique(np.concatenate([tr.t_s for tr in usable]))
        for c in cols:
            a = np.full((len(tracks), t.shape[0]), np.nan)
            for row, tr in enumerate(tracks):
                if tr.t_s.shape[0]:
                    a[row] = np.interp(t, tr.t_s, getattr(tr, c), left=np.nan, right=np.nan)
            arrays[c] = a
    return _Grid(
        names,
        t,
        arrays["east_m"],
        arrays["north_m"],
        arrays["alt_lo_m"],
        arrays["alt_hi_m"],
        pa,
        pb,
    )


@dataclass(frozen=True, eq=False)
class _Bounds:
    """Lower bounds of the horizontal distance and of the vertical gap, per (pair, block)."""

    starts: IntArray  # first grid interval of each block
    size: int
    horizontal_m: FloatArray  # (pairs, blocks); +inf where a vehicle is absent
    vertical_m: FloatArray


def _bounds(g: _Grid, size: int) -> _Bounds:
    m = g.n_intervals
    starts = np.arange(0, m, size, dtype=np.intp)
    if m == 0 or g.pa.shape[0] == 0:
        shape = (g.pa.shape[0], starts.shape[0])
        return _Bounds(starts, size, np.full(shape, np.inf), np.full(shape, np.inf))

    def box(x: FloatArray, ufunc: Any) -> FloatArray:
        # a block's points are its intervals' ends: [start, next start] inclusive
        out: FloatArray = ufunc.reduceat(x[:, :m], starts, axis=1)
        nxt = np.append(starts[1:], m)
        return np.asarray(ufunc(out, x[:, nxt]), dtype=np.float64)

    with np.errstate(invalid="ignore"):
        e0, e1 = box(g.e, np.fmin), box(g.e, np.fmax)
        n0, n1 = box(g.n, np.fmin), box(g.n, np.fmax)
        lo, hi = box(g.lo, np.fmin), box(g.hi, np.fmax)
        a, b = g.pa, g.pb
        ge = np.maximum(np.maximum(e0[b] - e1[a], e0[a] - e1[b]), 0.0)
        gn = np.maximum(np.maximum(n0[b] - n1[a], n0[a] - n1[b]), 0.0)
        gv = np.maximum(np.maximum(lo[b] - hi[a], lo[a] - hi[b]), 0.0)
        h = np.hypot(ge, gn)
    return _Bounds(
        starts, size, np.where(np.isnan(h), np.inf, h), np.where(np.isnan(gv), np.inf, gv)
    )


def _intervals(
    bounds: _Bounds, m: int, pairs: IntArray, blocks: IntArray
) -> tuple[IntArray, IntArray]:
    """The (pair, grid interval) rows of the given (pair, block)s, in (pair, interval) order."""
    lo = bounds.starts[blocks]
    n = np.minimum(lo + bounds.size, m) - lo
    rep = np.repeat(np.arange(pairs.shape[0]), n)
    k = lo[rep] + (np.arange(rep.shape[0]) - np.repeat(np.cumsum(n) - n, n))
    p = pairs[rep]
    order = np.lexsort((k, p))
    return p[order], k[order]


@dataclass(frozen=True, eq=False)
class _Exact:
    """The exact answer on each (pair, interval) row: where in τ the pair qualifies (``ok``,
    window ``[wa, wb]``) and its closest horizontal approach inside that window."""

    p: IntArray
    k: IntArray
    ok: npt.NDArray[np.bool_]
    wa: FloatArray
    wb: FloatArray
    tau: FloatArray
    horizontal_m: FloatArray
    vertical_m: FloatArray


def _exact(
    g: _Grid, p: IntArray, k: IntArray, vertical_m: float, horizontal_m: float | None
) -> _Exact:
    """Closest approach on each (pair, interval) while the band gap is below ``vertical_m``
    (and, with ``horizontal_m``, only inside the time the pair is closer than it)."""
    a, b = g.pa[p], g.pb[p]
    k1 = k + 1
    e0, e1 = g.e[b, k] - g.e[a, k], g.e[b, k1] - g.e[a, k1]
    n0, n1 = g.n[b, k] - g.n[a, k], g.n[b, k1] - g.n[a, k1]
    u0, u1 = g.lo[b, k] - g.hi[a, k], g.lo[b, k1] - g.hi[a, k1]  # b above a by this gap
    w0, w1 = g.lo[a, k] - g.hi[b, k], g.lo[a, k1] - g.hi[b, k1]  # a above b by this gap
    ok = np.isfinite(e0 + e1 + n0 + n1 + u0 + u1 + w0 + w1)
    wa = np.zeros(p.shape[0])
    wb = np.ones(p.shape[0])
    with np.errstate(invalid="ignore", divide="ignore"):
        for x0, x1 in ((u0, u1), (w0, w1)):  # gap(τ) = x0 + τ·(x1 − x0) < vertical_m
            dx = x1 - x0
            r = (vertical_m - x0) / dx
            wb = np.where(dx > 0, np.minimum(wb, r), wb)
            wa = np.where(dx < 0, np.maximum(wa, r), wa)
            ok &= ~((dx == 0) & (x0 >= vertical_m))
        de, dn = e1 - e0, n1 - n0
        qa = de * de + dn * dn
        qb = e0 * de + n0 * dn
        if horizontal_m is not None:  # |d0 + τΔ|² < h²: qa·τ² + 2·qb·τ + c < 0
            c = e0 * e0 + n0 * n0 - horizontal_m * horizontal_m
            disc = qb * qb - qa * c
            root = np.sqrt(np.maximum(disc, 0.0))
            q = -(qb + np.copysign(root, qb))
            r1 = np.where(q != 0, c / q, 0.0)
            r2 = np.where(qa > 0, q / qa, 0.0)
            lo_r, hi_r = np.minimum(r1, r2), np.maximum(r1, r2)
            moving = qa > 0
            ok &= np.where(moving, disc > 0, c < 0)
            wa = np.where(moving, np.maximum(wa, lo_r), wa)
            wb = np.where(moving, np.minimum(wb, hi_r), wb)
        ok &= wa < wb  # both conditions hold on an open set of τ: empty unless wa < wb
        tau = np.clip(np.where(qa > 0, -qb / qa, 0.0), wa, wb)
        h = np.hypot(e0 + tau * de, n0 + tau * dn)
        v = np.maximum(np.maximum(u0 + tau * (u1 - u0), w0 + tau * (w1 - w0)), 0.0)
    return _Exact(p, k, ok, wa, wb, tau, h, v)


def _approach(g: _Grid, p: int, k: int, tau: float, horizontal: float, vertical: float) -> Approach:
    a, b = int(g.pa[p]), int(g.pb[p])
    t = float(g.t[k] + tau * (g.t[k + 1] - g.t[k]))

    def at(row: int) -> Vec2:
        return (
            float(g.e[row, k] + tau * (g.e[row, k + 1] - g.e[row, k])),
            float(g.n[row, k] + tau * (g.n[row, k + 1] - g.n[row, k])),
        )

    return Approach(g.names[a], g.names[b], t, float(horizontal), float(vertical), at(a), at(b))


def closest(tracks: Sequence[Track], *, vertical_m: float = math.inf) -> Approach | None:
    """The closest horizontal approach of any pair at a moment when their vertical gap is below
    ``vertical_m`` (any moment, by default); None when no pair is ever that close vertically.

    Exact (see the module docstring); ties go to the earlier pair and time.
    """
    g = _grid(tracks)
    m = g.n_intervals
    if m == 0 or g.pa.shape[0] == 0:
        return None
    bounds = _bounds(g, BLOCK)
    cand_p, cand_b = np.nonzero((bounds.vertical_m < vertical_m) & np.isfinite(bounds.horizontal_m))
    lbs = bounds.horizontal_m[cand_p, cand_b]
    order = np.argsort(lbs, kind="stable")
    best = math.inf
    found: tuple[int, int, float, float, float] | None = None
    pos, batch = 0, 8
    while pos < order.shape[0] and lbs[order[pos]] < best:
        take = order[pos : pos + batch]
        take = take[lbs[take] < best]
        pos += batch
        batch *= 2
        p, k = _intervals(bounds, m, cand_p[take], cand_b[take])
        ex = _exact(g, p, k, vertical_m, None)
        if not ex.ok.any():
            continue
        h = np.where(ex.ok, ex.horizontal_m, np.inf)
        i = int(np.argmin(h))
        better = h[i] < best or (
            h[i] == best and found is not None and (int(p[i]), int(k[i])) < found[:2]
        )
        if better:
            best = float(h[i])
            found = (int(p[i]), int(k[i]), float(ex.tau[i]), best, float(ex.vertical_m[i]))
    if found is None:
        return None
    return _approach(g, *found)


def encounters(
    tracks: Sequence[Track], *, horizontal_m: float, vertical_m: float = math.inf
) -> tuple[Encounter, ...]:
    """Every window in which a pair is closer than ``horizontal_m`` horizontally while their
    vertical gap is below ``vertical_m``, with its closest moment; by start time, then pair."""
    g = _grid(tracks)
    m = g.n_intervals
    if m == 0 or g.pa.shape[0] == 0:
        return ()
    bounds = _bounds(g, BLOCK)
    cp, cb = np.nonzero((bounds.horizontal_m < horizontal_m) & (bounds.vertical_m < vertical_m))
    if cp.shape[0] == 0:
        return ()
    p, k = _intervals(bounds, m, cp, cb)
    ex = _exact(g, p, k, vertical_m, horizontal_m)
    sel = np.flatnonzero(ex.ok)
    if sel.shape[0] == 0:
        return ()
    p, k, wa, wb = ex.p[sel], ex.k[sel], ex.wa[sel], ex.wb[sel]
    # a window goes on into the next interval when it reaches the shared grid point
    goes_on = (p[1:] == p[:-1]) & (k[1:] == k[:-1] + 1) & (wb[:-1] == 1.0) & (wa[1:] == 0.0)
    first = np.concatenate(([True], ~goes_on))
    group = np.cumsum(first) - 1
    last = np.concatenate((np.flatnonzero(first)[1:] - 1, [sel.shape[0] - 1]))
    h = ex.horizontal_m[sel]
    best = np.lexsort((np.arange(h.shape[0]), h, group))
    best = best[np.concatenate(([True], group[best][1:] != group[best][:-1]))]
    out = []
    for gi, s in enumerate(np.flatnonzero(first)):
        i = int(best[gi])
        e = int(last[gi])
        t_start = float(g.t[k[s]] + wa[s] * (g.t[k[s] + 1] - g.t[k[s]]))
        t_end = float(g.t[k[e]] + wb[e] * (g.t[k[e] + 1] - g.t[k[e]]))
        j = sel[i]
        near = _approach(
            g, int(p[i]), int(k[i]), float(ex.tau[j]), float(h[i]), float(ex.vertical_m[j])
        )
        out.append(Encounter(t_start, t_end, near))
    out.sort(key=lambda en: (en.t_start_s, en.closest.a, en.closest.b))
    return tuple(out)


def block_minima(
    tracks: Sequence[Track], *, block: int, vertical_m: float = math.inf
) -> BlockMinima:
    """Per block of ``block`` grid intervals, the closest horizontal approach of any pair
    (while vertically closer than ``vertical_m``) inside it, exact: the series a log or a plot
    shows of "the closest pair over time"."""
    g = _grid(tracks)
    m = g.n_intervals
    bounds = _bounds(g, block)
    nb = bounds.starts.shape[0]
    out_h = np.full(nb, np.inf)
    out_v = np.full(nb, np.nan)
    names_a = [""] * nb
    names_b = [""] * nb
    if m == 0 or g.pa.shape[0] == 0:
        return BlockMinima(g.t[bounds.starts], out_h, out_v, tuple(names_a), tuple(names_b))
    # an upper bound per block: the best pair at the block's first and last points
    ends = np.append(bounds.starts[1:], m)
    ub = np.full(nb, np.inf)
    for pts in (bounds.starts, ends):
        a, b = g.pa[:, None], g.pb[:, None]
        h = np.hypot(g.e[b, pts] - g.e[a, pts], g.n[b, pts] - g.n[a, pts])
        gap = np.maximum(np.maximum(g.lo[b, pts] - g.hi[a, pts], g.lo[a, pts] - g.hi[b, pts]), 0.0)
        with np.errstate(invalid="ignore"):
            h = np.where(np.isfinite(h) & (gap < vertical_m), h, np.inf)
        ub = np.minimum(ub, h.min(axis=0))
    cp, cb = np.nonzero((bounds.horizontal_m <= ub[None, :]) & (bounds.vertical_m < vertical_m))
    if cp.shape[0]:
        p, k = _intervals(bounds, m, cp, cb)
        ex = _exact(g, p, k, vertical_m, None)
        h = np.where(ex.ok, ex.horizontal_m, np.inf)
        blk = k // block
        order = np.lexsort((k, p, h, blk))  # per block: smallest, then first pair and time
        head = order[np.concatenate(([True], blk[order][1:] != blk[order][:-1]))]
        for i in head.tolist():
            if not math.isfinite(h[i]):
                continue
            bi = int(blk[i])
            out_h[bi] = h[i]
            out_v[bi] = ex.vertical_m[i]
            names_a[bi] = g.names[int(g.pa[p[i]])]
            names_b[bi] = g.names[int(g.pb[p[i]])]
    return BlockMinima(g.t[bounds.starts], out_h, out_v, tuple(names_a), tuple(names_b))
