"""Encounters between vehicles: closest approach of 4-D tracks, exact between their samples.

A ``Track`` is one vehicle's position against time, linear between its samples (a flown trace at
its 20 Hz samples, or a plan sampled at its joints and along its arcs), with an altitude band
``[alt_lo_m, alt_hi_m]`` (one altitude for a flown track; for a plan, the band a vehicle may be
in while it climbs to its layer). Two vehicles are *vertically close* when the gap between their
bands is below a vertical minimum, and they *lose separation* when, while vertically close,
their horizontal distance is below a horizontal minimum.

Everything here is exact for piecewise-linear tracks. For a pair, the union of their two sets of
sample times cuts time into pieces in each of which both vehicles move on straight lines at
constant velocity (a piecewise-linear track sampled at a superset of its own samples is the same
track), so their relative position is ``d(τ) = d0 + τ·Δ``, τ ∈ [0, 1]. The band gaps are linear
in τ too, so the moments at which the pair is vertically close are one interval of τ, and the
closest horizontal approach inside it is the clipped minimiser of the quadratic ``|d0 + τ·Δ|²``:
no sampling, nothing missed between samples, whatever clock each track has.

Tracks that share a clock (every vehicle of a run) are evaluated on it directly, and so are
tracks on different clocks whose union grid is small (a plan's); longer ones on different
clocks (logs of other origins) merge each candidate pair's samples on the fly, so memory stays
linear in the samples.

It is fast because it is vectorised and pruned: time is cut in bins, each vehicle's bounding
box (east, north, altitude) is taken per bin from its own samples (those inside and the two that
bracket the bin: the track there lies in their hull), and a (pair, bin) is evaluated exactly
only when the boxes allow it (the box distance is a lower bound of the distance in the bin);
on one clock a piece is also skipped when its samples alone show it cannot come closer than
what is sought (formation flight, where no box prunes). ``closest`` is a branch and bound on
those bounds; ``encounters`` and ``block_minima`` evaluate only the bins that can hold what they
look for. ``TrackSet`` bins the tracks once for several questions.

Pure numpy: the planner predicts conflicts with it and the ``separation`` check judges flights
with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .geometry import Vec2

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BLOCK = 32  # samples per time bin (typical) for the pruning bounds of closest and encounters
UNION_CELLS = 1_500_000  # tracks on different clocks share their union grid up to this size
_SLACK = 1e-9  # relative (and metres) slack of a pruning bound against rounding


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
    """Per bin of time (``t_s``: its start), the closest approach inside it, if any."""

    t_s: FloatArray  # bin start times
    horizontal_m: FloatArray  # +inf where no pair qualifies in the bin
    vertical_m: FloatArray
    pair_a: tuple[str, ...]  # "" where none
    pair_b: tuple[str, ...]


_COLS = ("east_m", "north_m", "alt_lo_m", "alt_hi_m")


@dataclass(frozen=True, eq=False)
class _Bins:
    """Time bins, and per (pair, bin) lower bounds of the horizontal distance and band gap."""

    edges: FloatArray  # nb + 1
    edge_index: IntArray | None  # on a shared clock, the samples the edges are
    horizontal_m: FloatArray  # (pairs, bins); +inf where a vehicle of the pair is absent
    vertical_m: FloatArray


@dataclass(frozen=True, eq=False)
class _Pieces:
    """Straight pieces of flight of pairs: per row, a pair and a time span in which both move
    at constant velocity, with both vehicles' columns at its two ends (``a0``… (4, rows))."""

    p: IntArray
    t0: FloatArray
    t1: FloatArray
    a0: FloatArray
    a1: FloatArray
    b0: FloatArray
    b1: FloatArray


@dataclass(frozen=True, eq=False)
class _Exact:
    """The exact answer on each piece: where in τ the pair qualifies (``ok``, window
    ``[wa, wb]``) and its closest horizontal approach inside that window."""

    ok: npt.NDArray[np.bool_]
    wa: FloatArray
    wb: FloatArray
    tau: FloatArray
    horizontal_m: FloatArray
    vertical_m: FloatArray


def _exact(pc: _Pieces, vertical_m: float, horizontal_m: float | None) -> _Exact:
    """Closest approach on each piece while the band gap is below ``vertical_m`` (and, with
    ``horizontal_m``, only inside the time the pair is closer than it)."""
    a0, a1, b0, b1 = pc.a0, pc.a1, pc.b0, pc.b1
    e0, e1 = b0[0] - a0[0], b1[0] - a1[0]
    n0, n1 = b0[1] - a0[1], b1[1] - a1[1]
    u0, u1 = b0[2] - a0[3], b1[2] - a1[3]  # b above a by this gap
    w0, w1 = a0[2] - b0[3], a1[2] - b1[3]  # a above b by this gap
    ok = np.isfinite(e0 + e1 + n0 + n1 + u0 + u1 + w0 + w1) & (pc.t1 > pc.t0)
    wa = np.zeros(pc.p.shape[0])
    wb = np.ones(pc.p.shape[0])
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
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
            moving = qa > 0
            ok &= np.where(moving, disc > 0, c < 0)
            wa = np.where(moving, np.maximum(wa, np.minimum(r1, r2)), wa)
            wb = np.where(moving, np.minimum(wb, np.maximum(r1, r2)), wb)
        ok &= wa < wb  # both conditions hold on an open set of τ: empty unless wa < wb
        tau = np.clip(np.where(qa > 0, -qb / qa, 0.0), wa, wb)
        h = np.hypot(e0 + tau * de, n0 + tau * dn)
        v = np.maximum(np.maximum(u0 + tau * (u1 - u0), w0 + tau * (w1 - w0)), 0.0)
    return _Exact(ok, wa, wb, tau, h, v)


def _shared_clock(tracks: Sequence[Track]) -> tuple[FloatArray | None, FloatArray | None]:
    """One clock for every track and the tracks' columns on it, (4, vehicles × times) with
    vehicle v's samples at [v·T, (v + 1)·T), NaN where a track is absent: the clock the tracks
    share (the usual case: every vehicle of a run is sampled alike), or else the union of their
    sample times (exact: a track resampled at a superset of its own samples is the same track)
    when that grid stays under ``UNION_CELLS``; (None, None) otherwise."""
    live = [tr for tr in tracks if tr.t_s.shape[0]]
    if not live:
        return None, None
    ref = max(live, key=lambda tr: tr.t_s.shape[0]).t_s
    found: list[int] = []
    for tr in tracks:
        n = tr.t_s.shape[0]
        k0 = int(np.searchsorted(ref, tr.t_s[0])) if n else 0
        if k0 + n > ref.shape[0] or not np.array_equal(ref[k0 : k0 + n], tr.t_s):
            break
        found.append(k0)
    offsets = found if len(found) == len(tracks) else None
    if offsets is None:
        if len(tracks) * sum(tr.t_s.shape[0] for tr in live) > UNION_CELLS:
            return None, None
        ref = np.unique(np.concatenate([tr.t_s for tr in live]))
    size = ref.shape[0]
    grid = np.full((4, len(tracks) * size), np.nan)
    for row, tr in enumerate(tracks):
        n = tr.t_s.shape[0]
        for c, name in enumerate(_COLS):
            if offsets is not None:
                start = row * size + offsets[row]
                grid[c, start : start + n] = getattr(tr, name)
            elif n:
                grid[c, row * size : (row + 1) * size] = np.interp(
                    ref, tr.t_s, getattr(tr, name), left=np.nan, right=np.nan
                )
    return ref, grid


def _ranges(lo: IntArray, hi: IntArray) -> tuple[IntArray, IntArray]:
    """Row of each element and the elements of the ranges [lo, hi), concatenated."""
    n = np.maximum(hi - lo, 0)
    row = np.repeat(np.arange(lo.shape[0]), n)
    return row, lo[row] + (np.arange(row.shape[0]) - np.repeat(np.cumsum(n) - n, n))


class TrackSet:
    """Tracks binned once, for several questions (``closest``, ``encounters``,
    ``block_minima``: each function below is one of them on a fresh set)."""

    def __init__(self, tracks: Sequence[Track]) -> None:
        self.tracks = tuple(tracks)
        live = [tr for tr in self.tracks if tr.t_s.shape[0] >= 2]
        self.pa, self.pb = np.triu_indices(len(self.tracks), 1)
        self.t_min = min((float(tr.t_s[0]) for tr in live), default=0.0)
        self.t_max = max((float(tr.t_s[-1]) for tr in live), default=0.0)
        self.live = len(live) >= 2
        lengths = sorted(tr.t_s.shape[0] for tr in live) or [0]
        self._bins_default = max(1, round(lengths[len(lengths) // 2] / BLOCK))
        # every track's sample times end to end (a vehicle's samples in a bin are a slice)
        self._off = np.cumsum([0] + [tr.t_s.shape[0] for tr in self.tracks])
        self._t_all = np.concatenate([tr.t_s for tr in self.tracks] or [np.zeros(0)])
        self._bins: dict[tuple[float, float, int], _Bins] = {}
        self._clock, self._grid = _shared_clock(self.tracks)

    def _binned(self, edges: FloatArray) -> _Bins:
        """Bins with these edges (on a shared clock, moved to the nearest samples)."""
        edge_index = None
        if self._clock is not None:
            edge_index = np.unique(
                np.clip(np.searchsorted(self._clock, edges), 0, self._clock.shape[0] - 1)
            )
            edges = self._clock[edge_index]
        key = (float(edges[0]), float(edges[-1]), edges.shape[0])
        if key in self._bins:
            return self._bins[key]
        nb = edges.shape[0] - 1
        boxes = np.full((len(self.tracks), 8, nb), np.nan)  # e, n min/max; lo min, hi max
        for row, tr in enumerate(self.tracks):
            n = tr.t_s.shape[0]
            if n < 2:
                continue
            s = np.searchsorted(tr.t_s, edges, side="left")
            core = np.clip(s[:-1], 0, n - 1)
            before, after = np.clip(s[:-1] - 1, 0, n - 1), np.clip(s[1:], 0, n - 1)
            present = (tr.t_s[0] < edges[1:]) & (tr.t_s[-1] > edges[:-1])
            for c, (col, uf) in enumerate(
                ((tr.east_m, np.fmin), (tr.east_m, np.fmax), (tr.north_m, np.fmin),
                 (tr.north_m, np.fmax), (tr.alt_lo_m, np.fmin), (tr.alt_hi_m, np.fmax))
            ):  # fmt: skip
                x = uf(uf.reduceat(col, core), uf(col[before], col[after]))
                boxes[row, c] = np.where(present, x, np.nan)
        b = boxes
        a_, b_ = self.pa, self.pb
        with np.errstate(invalid="ignore"):
            ge = np.maximum(np.maximum(b[b_, 0] - b[a_, 1], b[a_, 0] - b[b_, 1]), 0.0)
            gn = np.maximum(np.maximum(b[b_, 2] - b[a_, 3], b[a_, 2] - b[b_, 3]), 0.0)
            gv = np.maximum(np.maximum(b[b_, 4] - b[a_, 5], b[a_, 4] - b[b_, 5]), 0.0)
            h = np.hypot(ge, gn)
        out = _Bins(
            edges, edge_index, np.where(np.isnan(h), np.inf, h), np.where(np.isnan(gv), np.inf, gv)
        )
        self._bins[key] = out
        return out

    def _default_edges(self) -> FloatArray:
        return np.linspace(self.t_min, self.t_max, self._bins_default + 1)

    def _pieces(
        self,
        bins: _Bins,
        pairs: IntArray,
        idx: IntArray,
        below_m: float | FloatArray = math.inf,
    ) -> _Pieces:
        """The straight pieces of flight of the given (pair, bin)s, in (pair, time) order; with
        ``below_m`` (one distance, or one per (pair, bin)), on one clock, only those that may
        come closer than it (a piece from d0 to d1 never comes closer than
        (|d0| + |d1| − |d1 − d0|) / 2, from its samples alone)."""
        order = np.lexsort((idx, pairs))
        pairs, idx = pairs[order], idx[order]
        a, b = self.pa[pairs], self.pb[pairs]
        if bins.edge_index is not None and self._grid is not None:  # one clock: its samples
            ei = bins.edge_index
            r, k = _ranges(ei[idx], ei[idx + 1])
            grid, t = self._grid, self._clock
            assert t is not None
            ia, ib = a[r] * t.shape[0] + k, b[r] * t.shape[0] + k  # sample k of a and of b
            below = np.broadcast_to(np.asarray(below_m, dtype=np.float64), order.shape)[order]
            if np.isfinite(below).any():
                below_m = below[r]
                e, n = grid[0], grid[1]
                de0, dn0 = e[ib] - e[ia], n[ib] - n[ia]
                de1, dn1 = e[ib + 1] - e[ia + 1], n[ib + 1] - n[ia + 1]
                with np.errstate(invalid="ignore"):
                    lb = np.hypot(de0, dn0) + np.hypot(de1, dn1) - np.hypot(de1 - de0, dn1 - dn0)
                    # (a bound met at a sample is met again here: leave rounding some slack)
                    keep = ~(0.5 * lb > below_m * (1 + _SLACK) + _SLACK)  # NaN: the exact test
                r, k, ia, ib = r[keep], k[keep], ia[keep], ib[keep]
            return _Pieces(pairs[r], t[k], t[k + 1], grid[:, ia], grid[:, ia + 1],
                           grid[:, ib], grid[:, ib + 1])  # fmt: skip
        lo, hi = bins.edges[idx], bins.edges[idx + 1]
        t_all = self._t_all
        times = [lo, hi]
        rows = [np.arange(pairs.shape[0])] * 2
        for v in (a, b):  # each vehicle's own samples inside the bin
            first = np.empty(pairs.shape[0], dtype=np.intp)
            last = np.empty(pairs.shape[0], dtype=np.intp)
            for row, tr in enumerate(self.tracks):
                m = v == row
                if m.any():
                    first[m] = np.searchsorted(tr.t_s, lo[m], side="right") + self._off[row]
                    last[m] = np.searchsorted(tr.t_s, hi[m], side="left") + self._off[row]
            r, k = _ranges(first, last)
            times.append(t_all[k])
            rows.append(r)
        t = np.concatenate(times)
        g = np.concatenate(rows)
        o = np.lexsort((t, g))
        t, g = t[o], g[o]
        keep = np.concatenate(([True], (g[1:] != g[:-1]) | (t[1:] != t[:-1])))
        t, g = t[keep], g[keep]
        cols = np.full((2, 4, t.shape[0]), np.nan)
        for side, v in enumerate((a, b)):
            vg = v[g]
            for row, tr in enumerate(self.tracks):
                m = vg == row
                if m.any() and tr.t_s.shape[0]:
                    for c, name in enumerate(_COLS):
                        cols[side, c, m] = np.interp(
                            t[m], tr.t_s, getattr(tr, name), left=np.nan, right=np.nan
                        )
        j = np.flatnonzero(g[1:] == g[:-1])  # consecutive times of one (pair, bin)
        return _Pieces(pairs[g[j]], t[j], t[j + 1], cols[0][:, j], cols[0][:, j + 1],
                       cols[1][:, j], cols[1][:, j + 1])  # fmt: skip

    def _approach(self, pc: _Pieces, ex: _Exact, i: int) -> Approach:
        tau = float(ex.tau[i])

        def at(c0: FloatArray, c1: FloatArray) -> Vec2:
            return (
                float(c0[0, i] + tau * (c1[0, i] - c0[0, i])),
                float(c0[1, i] + tau * (c1[1, i] - c0[1, i])),
            )

        p = int(pc.p[i])
        return Approach(
            self.tracks[int(self.pa[p])].name,
            self.tracks[int(self.pb[p])].name,
            float(pc.t0[i] + tau * (pc.t1[i] - pc.t0[i])),
            float(ex.horizontal_m[i]),
            float(ex.vertical_m[i]),
            at(pc.a0, pc.a1),
            at(pc.b0, pc.b1),
        )

    def closest(self, *, vertical_m: float = math.inf) -> Approach | None:
        """See ``closest``."""
        if not self.live:
            return None
        bins = self._binned(self._default_edges())
        # a distance some pair has at a bin edge bounds the answer: no bin above it can win
        bound = float(np.min(self._upper_bounds(bins.edges, vertical_m), initial=math.inf))
        reach = (
            bins.horizontal_m <= bound * (1 + _SLACK) + _SLACK
            if math.isfinite(bound)
            else np.isfinite(bins.horizontal_m)
        )
        cp, cb = np.nonzero((bins.vertical_m < vertical_m) & reach)
        lbs = bins.horizontal_m[cp, cb]
        order = np.lexsort((cb, cp, lbs))
        best = math.inf
        found: tuple[tuple[int, float], Approach] | None = None
        pos, batch = 0, 8
        while pos < order.shape[0] and lbs[order[pos]] < best:
            take = order[pos : pos + batch]
            take = take[lbs[take] < best]
            pos += batch
            batch *= 2
            pc = self._pieces(bins, cp[take], cb[take], below_m=min(best, bound))
            ex = _exact(pc, vertical_m, None)
            h = np.where(ex.ok, ex.horizontal_m, np.inf)
            if not np.isfinite(h).any():
                continue
            i = int(np.argmin(h))  # pieces are in (pair, time) order: ties to the first
            key = (int(pc.p[i]), float(pc.t0[i]))
            if h[i] < best or (h[i] == best and found is not None and key < found[0]):
                best = float(h[i])
                found = (key, self._approach(pc, ex, i))
        return None if found is None else found[1]

    def encounters(
        self, *, horizontal_m: float, vertical_m: float = math.inf
    ) -> tuple[Encounter, ...]:
        """See ``encounters``."""
        if not self.live:
            return ()
        bins = self._binned(self._default_edges())
        cp, cb = np.nonzero((bins.horizontal_m < horizontal_m) & (bins.vertical_m < vertical_m))
        if cp.shape[0] == 0:
            return ()
        pc = self._pieces(bins, cp, cb)
        ex = _exact(pc, vertical_m, horizontal_m)
        sel = np.flatnonzero(ex.ok)
        if sel.shape[0] == 0:
            return ()
        p, t0, t1 = pc.p[sel], pc.t0[sel], pc.t1[sel]
        wa, wb = ex.wa[sel], ex.wb[sel]
        # a window goes on into the next piece when it reaches their shared moment
        goes_on = (p[1:] == p[:-1]) & (t0[1:] == t1[:-1]) & (wb[:-1] == 1.0) & (wa[1:] == 0.0)
        first = np.flatnonzero(np.concatenate(([True], ~goes_on)))
        last = np.append(first[1:] - 1, sel.shape[0] - 1)
        h = ex.horizontal_m[sel]
        out = []
        for s, e in zip(first.tolist(), last.tolist(), strict=True):
            i = s + int(np.argmin(h[s : e + 1]))
            t_start = float(t0[s] + wa[s] * (t1[s] - t0[s]))
            t_end = float(t0[e] + wb[e] * (t1[e] - t0[e]))
            out.append(Encounter(t_start, t_end, self._approach(pc, ex, int(sel[i]))))
        out.sort(key=lambda en: (en.t_start_s, en.closest.a, en.closest.b))
        return tuple(out)

    def block_minima(
        self, *, period_s: float, vertical_m: Sequence[float] = (math.inf,)
    ) -> tuple[BlockMinima, ...]:
        """See ``block_minima``; one series per vertical minimum, from one set of pieces."""
        nb = max(1, math.ceil((self.t_max - self.t_min) / period_s - 1e-9))
        edges = self.t_min + period_s * np.arange(nb + 1, dtype=np.float64)
        bins = self._binned(edges) if self.live else None
        if bins is not None:  # on a shared clock the edges are samples: maybe fewer bins
            edges = bins.edges
            nb = edges.shape[0] - 1
        if bins is None or nb == 0:
            none = BlockMinima(edges[:-1], np.full(nb, np.inf), np.full(nb, np.nan),
                               ("",) * nb, ("",) * nb)  # fmt: skip
            return tuple(none for _ in vertical_m)
        wanted = np.zeros(bins.horizontal_m.shape, dtype=bool)
        reach = np.zeros(nb)  # per bin, the largest distance any of the series can still want
        for v in vertical_m:
            ub = self._upper_bounds(edges, v)
            wanted |= (bins.horizontal_m <= ub[None, :] * (1 + _SLACK) + _SLACK) & (
                bins.vertical_m < v
            )
            reach = np.maximum(reach, ub)
        cp, cb = np.nonzero(wanted)
        pc = self._pieces(bins, cp, cb, below_m=reach[cb])
        blk = np.clip(np.searchsorted(edges, pc.t0, side="right") - 1, 0, nb - 1)
        out = []
        for v in vertical_m:
            ex = _exact(pc, v, None)
            h = np.where(ex.ok, ex.horizontal_m, np.inf)
            order = np.lexsort((pc.t0, pc.p, h, blk))  # per bin: smallest, first pair and time
            head = order[np.concatenate(([True], blk[order][1:] != blk[order][:-1]))]
            head = head[np.isfinite(h[head])]
            out_h, out_v = np.full(nb, np.inf), np.full(nb, np.nan)
            out_h[blk[head]], out_v[blk[head]] = h[head], ex.vertical_m[head]
            names = [t.name for t in self.tracks]
            na, nb_ = [""] * nb, [""] * nb
            for bi, p in zip(blk[head].tolist(), pc.p[head].tolist(), strict=True):
                na[bi], nb_[bi] = names[int(self.pa[p])], names[int(self.pb[p])]
            out.append(BlockMinima(edges[:-1], out_h, out_v, tuple(na), tuple(nb_)))
        return tuple(out)

    def _upper_bounds(self, edges: FloatArray, vertical_m: float) -> FloatArray:
        """Per bin, a distance some pair (vertically close) has at one of the bin's edges."""
        if self._grid is not None and self._clock is not None:  # the edges are samples
            at = np.searchsorted(self._clock, edges)
            size = self._clock.shape[0]
            flat = np.arange(len(self.tracks))[:, None] * size + at[None, :]
            cols = np.moveaxis(self._grid[:, flat], 0, 1)  # (vehicles, 4, edges)
        else:
            cols = np.full((len(self.tracks), 4, edges.shape[0]), np.nan)
            for row, tr in enumerate(self.tracks):
                if tr.t_s.shape[0] >= 2:
                    for c, name in enumerate(_COLS):
                        cols[row, c] = np.interp(edges, tr.t_s, getattr(tr, name), np.nan, np.nan)
        a, b = self.pa, self.pb
        h = np.hypot(cols[b, 0] - cols[a, 0], cols[b, 1] - cols[a, 1])
        gap = np.maximum(np.maximum(cols[b, 2] - cols[a, 3], cols[a, 2] - cols[b, 3]), 0.0)
        with np.errstate(invalid="ignore"):
            h = np.where(np.isfinite(h) & (gap < vertical_m), h, np.inf)
        at_edges = h.min(axis=0) if h.shape[0] else np.full(edges.shape[0], np.inf)
        out: FloatArray = np.minimum(at_edges[:-1], at_edges[1:])
        return out


def closest(tracks: Sequence[Track], *, vertical_m: float = math.inf) -> Approach | None:
    """The closest horizontal approach of any pair at a moment when their vertical gap is below
    ``vertical_m`` (any moment, by default); None when no pair is ever that close vertically.

    Exact (see the module docstring); ties go to the earlier pair and time.
    """
    return TrackSet(tracks).closest(vertical_m=vertical_m)


def encounters(
    tracks: Sequence[Track], *, horizontal_m: float, vertical_m: float = math.inf
) -> tuple[Encounter, ...]:
    """Every window in which a pair is closer than ``horizontal_m`` horizontally while their
    vertical gap is below ``vertical_m``, with its closest moment; by start time, then pair."""
    return TrackSet(tracks).encounters(horizontal_m=horizontal_m, vertical_m=vertical_m)


def block_minima(
    tracks: Sequence[Track], *, period_s: float, vertical_m: float = math.inf
) -> BlockMinima:
    """Per ``period_s`` of time from the first sample (on one clock: the nearest samples), the
    closest horizontal approach of any pair (while vertically closer than ``vertical_m``)
    inside it, exact: the series a log or a plot shows of "the closest pair over time"."""
    (out,) = TrackSet(tracks).block_minima(period_s=period_s, vertical_m=(vertical_m,))
    return out


def pair_minima(tracks: Sequence[Track]) -> dict[frozenset[str], float]:
    """The closest horizontal approach of every pair that is ever in the air together (any
    altitude), by the pair's names: what a plan predicts per pair, to hold against a flight."""
    out = {}
    for i, a in enumerate(tracks):
        for b in tracks[i + 1 :]:
            near = closest([a, b])
            if near is not None:
                out[frozenset((a.name, b.name))] = near.horizontal_m
    return out
