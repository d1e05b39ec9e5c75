"""The field-level part of the tangent graph: the field itself (``Field``: contact circles,
radars, the cost model) and what is built from it once, before any query (``BaseGraph``: the
clear bitangents, the overlap markers, the arcs between bitangent ends). ``graph.TangentGraph``
builds them; ``legs`` and ``query`` read them.

A field of n circles has n² pairs; nothing here holds an n × n array. Pairs are taken a block
of rows at a time (``BLOCK_ELEMENTS`` pair entries, ``BLOCK_PAIRS`` circle pairs), so the
temporary memory is a few tens of MB whatever the field, and what is kept is what the graph
needs. Each block computes exactly what the whole would (element by element), in the same row
order, so the results do not depend on the blocking. ``graph.TangentGraph`` checks the graph's
bound against the memory budget (``budget``) once the live circles are known, before the overlap
markers and the bitangents are made.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..geometry import CLEARANCE_TOL_M, consecutive_arcs, directed_tangents, segments_clear
from ..scenario.model import PlannerSettings, Radar, ThreatModel
from .paths import Zone
from .threat import radar_exposure_arcs, radar_exposure_lines, sam_threat_arcs

BLOCK_ELEMENTS = 1 << 21  # circle × circle entries per block (a few 16 MB temporaries)
BLOCK_PAIRS = 1 << 16  # circle pairs per bitangent block (4 tangents each)
KD_FROM = 2048  # circles from which the live ones are found with a k-d tree …
KD_PAIRS = 1 << 22  # … unless more pairs than this are close enough to contain one another


@dataclass(frozen=True, eq=False)
class Field:
    """The field a tangent graph is built on: each SAM zone's contact circle (its safe circle,
    enlarged concentrically to ``min_turn_radius_m`` where smaller), the radars, and the cost
    model (``threat_weight`` k of J = k·threat + (1 − k)·length, the threat model and turning
    step). Arrays are per zone (``centers``, ``radii`` …) or per radar; ``live_circles`` are the
    indices of the contact circles not inside another one."""

    zones: tuple[Zone, ...]
    min_turn_radius_m: float
    threat_weight: float
    threat_model: ThreatModel
    turn_step_rad: float
    centers: np.ndarray  # (n, 2)
    safe_radii: np.ndarray
    ranges: np.ndarray
    radii: np.ndarray  # the contact circles
    live_circles: np.ndarray
    radar_pos: np.ndarray  # (n_radars, 2)
    radar_range: np.ndarray

    @classmethod
    def of(
        cls,
        zones: Sequence[Zone],
        radars: Sequence[Radar],
        settings: PlannerSettings,
        min_turn_radius_m: float,
    ) -> Field:
        """The field of ``zones`` and ``radars`` for a minimum turn radius."""
        zones = tuple(zones)
        n = len(zones)
        centers = np.array([z.center_m for z in zones], float).reshape(n, 2)
        safe_radii = np.array([z.safe_radius_m for z in zones], float)
        radii = np.maximum(safe_radii, float(min_turn_radius_m))
        return cls(
            zones=zones,
            min_turn_radius_m=float(min_turn_radius_m),
            threat_weight=float(settings.threat_weight),
            threat_model=settings.threat_model,
            turn_step_rad=math.radians(settings.turn_step_deg),
            centers=centers,
            safe_radii=safe_radii,
            ranges=np.array([z.range_m for z in zones], float),
            radii=radii,
            live_circles=live_circles(centers, radii),
            radar_pos=np.array([r.position_m for r in radars], float).reshape(-1, 2),
            radar_range=np.array([r.range_m for r in radars], float),
        )

    def clear_segments(
        self, p: np.ndarray, q: np.ndarray, near: np.ndarray | None = None
    ) -> np.ndarray:
        """Segments that enter no contact circle. With ``near`` (per segment, a few circle
        indices into the live circles likely to block it) those are tested first, which rejects
        most blocked tangents cheaply; the survivors are then tested against all circles."""
        live = self.live_circles
        c, r = self.centers[live], self.radii[live]
        if near is None:
            return segments_clear(p, q, c, r)
        pv = (q - p)[:, None, :]
        w = c[near] - p[:, None, :]
        vv = np.maximum(np.sum(pv * pv, axis=2), 1e-300)
        tt = np.clip(np.sum(w * pv, axis=2) / vv, 0.0, 1.0)
        e = w - tt[..., None] * pv
        lim = np.maximum(r[near] - CLEARANCE_TOL_M, 0.0)
        ok = ~np.any(e[..., 0] ** 2 + e[..., 1] ** 2 < lim * lim, axis=1)
        idx = np.nonzero(ok)[0]
        ok[idx] = segments_clear(p[idx], q[idx], c, r)
        return ok

    def radar_exposure_lines(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Radar exposure of straight legs ``p`` → ``q`` (rows)."""
        return radar_exposure_lines(p, q, self.radar_pos, self.radar_range, model=self.threat_model)

    def radar_exposure_arcs(
        self,
        center: np.ndarray,
        radius: np.ndarray,
        start_angle: np.ndarray,
        sweep: np.ndarray,
        sign: np.ndarray,
    ) -> np.ndarray:
        """Radar exposure of arcs (rows), on any circle."""
        return radar_exposure_arcs(
            center,
            radius,
            start_angle,
            sweep,
            sign,
            self.radar_pos,
            self.radar_range,
            model=self.threat_model,
            turn_step_rad=self.turn_step_rad,
        )

    def arc_costs(
        self, circle: np.ndarray, sign: np.ndarray, start_angle: np.ndarray, sweep: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Length, radar exposure and SAM threat of arcs on contact circles."""
        r = self.radii[circle]
        radar = self.radar_exposure_arcs(self.centers[circle], r, start_angle, sweep, sign)
        sam = sam_threat_arcs(r, sweep, self.ranges[circle], self.safe_radii[circle])
        return r * sweep, radar, sam


def _row_blocks(n_rows: int, n_cols: int, elements: int = BLOCK_ELEMENTS) -> range:
    return range(0, n_rows, max(1, elements // max(1, n_cols)))


def live_circles(centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Indices of circles not contained in another one (of equal circles, the first).

    A circle can only lie in one whose centre is within r_max − r_min of its own: for a large
    field those pairs are found with a k-d tree, else (or when there are too many of them: a
    pile of circles on one spot) every pair is tested, a block of rows at a time."""
    n = len(radii)
    if n == 0:
        return np.zeros(0, int)
    tol = 1e-9 * max(1.0, float(np.max(radii)))
    if n > KD_FROM:
        from scipy.spatial import cKDTree

        reach = (float(np.max(radii)) - float(np.min(radii)) + tol) * (1 + 1e-6) + 1e-6
        tree = cKDTree(centers)
        close = (int(tree.query_ball_point(centers, reach, return_length=True).sum()) - n) // 2
        if close <= KD_PAIRS:
            pairs = tree.query_pairs(reach, output_type="ndarray")
            return _live_from_pairs(centers, radii, pairs, tol)
    return _live_dense(centers, radii, tol)


def _live_from_pairs(c: np.ndarray, r: np.ndarray, pairs: np.ndarray, tol: float) -> np.ndarray:
    """``_live_dense`` on the candidate pairs (i < j) only: the same test, the same result."""
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.hypot(c[i, 0] - c[j, 0], c[i, 1] - c[j, 1])
    i_in_j = d + r[i] <= r[j] + tol
    j_in_i = d + r[j] <= r[i] + tol
    redundant = np.zeros(len(r), bool)
    redundant[i[i_in_j & ~j_in_i]] = True  # inside a larger one (of equal ones, the first stays)
    redundant[j[j_in_i]] = True
    return np.arange(len(r))[~redundant]


def _live_dense(c: np.ndarray, r: np.ndarray, tol: float) -> np.ndarray:
    n = len(r)
    idx = np.arange(n)
    redundant = np.zeros(n, bool)
    step = _row_blocks(n, n).step
    for a in range(0, n, step):
        b = min(n, a + step)
        d = np.hypot(c[a:b, None, 0] - c[None, :, 0], c[a:b, None, 1] - c[None, :, 1])
        inside = d + r[a:b, None] <= r[None, :] + tol  # inside[i, j]: circle i within circle j
        # and j within i (the same entries of the transposed matrix: d is symmetric)
        holds = d + r[None, :] <= r[a:b, None] + tol
        rows = idx[a:b, None]
        inside &= rows != idx[None, :]
        mutual = inside & holds
        redundant[a:b] = np.any(inside & ~(mutual & (idx[None, :] > rows)), axis=1)
    return idx[~redundant]


def _overlap_block(c: np.ndarray, r: np.ndarray, a: int, b: int) -> np.ndarray:
    d = np.hypot(c[a:b, None, 0] - c[None, :, 0], c[a:b, None, 1] - c[None, :, 1])
    over = (d < r[a:b, None] + r[None, :]) & (d > np.abs(r[a:b, None] - r[None, :]))
    over[np.arange(b - a), np.arange(a, b)] = False
    return over


def overlap_markers(
    centers: np.ndarray, radii: np.ndarray, live: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(circle, angle) of one marker per (live circle i, overlapping live circle j): the
    direction of j's centre, inside the part of i's boundary that lies in j (row-major)."""
    c, r = centers[live], radii[live]
    m = len(live)
    circles, angles = [np.zeros(0, int)], [np.zeros(0)]
    step = _row_blocks(m, m).step
    for a in range(0, m, step):
        i, j = np.nonzero(_overlap_block(c, r, a, min(m, a + step)))
        i = i + a
        circles.append(live[i])
        angles.append(np.arctan2(c[j, 1] - c[i, 1], c[j, 0] - c[i, 0]))
    return np.concatenate(circles), np.concatenate(angles)


class Tangents(NamedTuple):
    """The clear directed tangents of the live circles' pairs, in pair order (each pair's four
    combinations), one way: circle and turn at each end, contact points, angles, length."""

    i4: np.ndarray
    j4: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    p1_m: np.ndarray
    p2_m: np.ndarray
    angle1_rad: np.ndarray
    angle2_rad: np.ndarray
    length_m: np.ndarray


_COMBOS = np.array([(1, 1), (-1, -1), (1, -1), (-1, 1)], float)


def _pairs(m: int, first: int, last: int) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (i < j) of rows ``first`` ≤ i < ``last``, in ``np.triu_indices(m, 1)`` order."""
    rows = np.arange(first, last)
    counts = m - 1 - rows
    ii = np.repeat(rows, counts)
    starts = np.cumsum(counts) - counts
    jj = np.arange(len(ii)) - np.repeat(starts, counts) + ii + 1
    return ii, jj


def clear_bitangents(
    centers: np.ndarray,
    radii: np.ndarray,
    live: np.ndarray,
    clear: Callable[[np.ndarray, np.ndarray, np.ndarray | None], np.ndarray],
) -> Tangents:
    """Every valid directed tangent of every pair of live circles that ``clear`` (segments →
    clear of every contact circle, with a few likely blockers per segment) lets through."""
    m = len(live)
    cl = centers[live]
    near_tree = None
    if m > 16:  # prefilter: the circles nearest the middle of each pair's centres
        from scipy.spatial import cKDTree

        near_tree = cKDTree(cl)

    def block(ii_l: np.ndarray, jj_l: np.ndarray) -> Tangents:
        ii, jj = live[ii_l], live[jj_l]
        i4, j4 = np.repeat(ii, 4), np.repeat(jj, 4)
        s1 = np.tile(_COMBOS[:, 0], len(ii))
        s2 = np.tile(_COMBOS[:, 1], len(ii))
        t = directed_tangents(centers[i4], radii[i4], s1, centers[j4], radii[j4], s2)
        ok = t.valid.copy()
        if ok.any():
            sel = np.nonzero(ok)[0]
            near = None
            if near_tree is not None:
                pair_mid = 0.5 * (cl[ii_l] + cl[jj_l])
                near = np.repeat(near_tree.query(pair_mid, k=6)[1], 4, axis=0)[sel]
            ok[sel] = clear(t.p1_m[sel], t.p2_m[sel], near)
        k = np.nonzero(ok)[0]
        return Tangents(
            i4[k], j4[k], s1[k], s2[k], t.p1_m[k], t.p2_m[k], t.angle1_rad[k],
            t.angle2_rad[k], t.length_m[k],
        )  # fmt: skip

    row_end = np.cumsum(m - 1 - np.arange(m))
    parts = [block(*_pairs(m, 0, 0))]  # (the empty block gives the columns' types)
    first = 0
    while first < m - 1:
        # as many rows as make about BLOCK_PAIRS pairs (at least one row)
        done = row_end[first - 1] if first else 0
        last = int(np.searchsorted(row_end, done + BLOCK_PAIRS, side="right"))
        last = min(m, max(first + 1, last))
        parts.append(block(*_pairs(m, first, last)))
        first = last
    return Tangents(*(np.concatenate(cols) for cols in zip(*parts, strict=True)))


class Bitangents(NamedTuple):
    """The clear directed tangents between the field's circles (rows), each pair both ways:
    leave ``from_circle`` at ``start_m`` turning ``from_turn`` (+1 left, −1 right) at polar angle
    ``from_angle_rad``, fly straight to ``end_m`` on ``to_circle``, join it turning ``to_turn``."""

    from_circle: np.ndarray
    from_turn: np.ndarray
    from_angle_rad: np.ndarray
    to_circle: np.ndarray
    to_turn: np.ndarray
    to_angle_rad: np.ndarray
    start_m: np.ndarray
    end_m: np.ndarray
    length_m: np.ndarray
    radar_exposure: np.ndarray


class OverlapMarkers(NamedTuple):
    """One marker per (circle, overlapping circle): the polar angle on ``circle`` of the other
    one's centre; an arc between consecutive contact points is blocked when a marker lies
    between them."""

    circle: np.ndarray
    angle_rad: np.ndarray


class BaseArcs(NamedTuple):
    """The arcs between bitangent ends alone, per bitangent node (both ends, departures first):
    the node the arc runs to (−1: none), and its length, radar exposure and SAM threat."""

    next_node: np.ndarray
    length_m: np.ndarray
    radar_exposure: np.ndarray
    sam_threat: np.ndarray


class BaseGraph(NamedTuple):
    """The field's graph before any query: the bitangents, the overlap markers that block arcs,
    and the arcs between bitangent ends (a query reuses every one its own nodes do not split)."""

    bitangents: Bitangents
    overlap_markers: OverlapMarkers
    base_arcs: BaseArcs


def field_overlap_markers(f: Field) -> OverlapMarkers:
    """The overlap markers of the field's live circles."""
    return OverlapMarkers(*overlap_markers(f.centers, f.radii, f.live_circles))


def field_bitangents(f: Field) -> Bitangents:
    """The clear bitangents of the field's live circles, each both ways, with radar exposure."""
    t = clear_bitangents(f.centers, f.radii, f.live_circles, f.clear_segments)
    p1, p2 = t.p1_m, t.p2_m
    radar = f.radar_exposure_lines(p1, p2)
    # each line both ways: reversing the travel flips the direction on both circles
    return Bitangents(
        from_circle=np.concatenate([t.i4, t.j4]),
        from_turn=np.concatenate([t.s1, -t.s2]),
        from_angle_rad=np.concatenate([t.angle1_rad, t.angle2_rad]),
        to_circle=np.concatenate([t.j4, t.i4]),
        to_turn=np.concatenate([t.s2, -t.s1]),
        to_angle_rad=np.concatenate([t.angle2_rad, t.angle1_rad]),
        start_m=np.concatenate([p1, p2]),
        end_m=np.concatenate([p2, p1]),
        length_m=np.concatenate([t.length_m, t.length_m]),
        radar_exposure=np.concatenate([radar, radar]),
    )


def field_base_arcs(f: Field, bt: Bitangents, mk: OverlapMarkers) -> BaseArcs:
    """Arcs between bitangent ends alone, with their costs; a query reuses every one that
    none of its start/goal contact points splits."""
    node_c = np.concatenate([bt.from_circle, bt.to_circle])
    node_s = np.concatenate([bt.from_turn, bt.to_turn])
    node_a = np.concatenate([bt.from_angle_rad, bt.to_angle_rad])
    u, v, sw = consecutive_arcs(node_c, node_s, node_a, mk.circle, mk.angle_rad)
    n = len(node_c)
    arcs = BaseArcs(np.full(n, -1, int), np.zeros(n), np.zeros(n), np.zeros(n))
    arcs.next_node[u] = v
    ln, rad, sam = f.arc_costs(node_c[u], node_s[u], node_a[u], sw)
    arcs.length_m[u], arcs.radar_exposure[u], arcs.sam_threat[u] = ln, rad, sam
    return arcs
