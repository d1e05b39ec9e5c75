"""The paper's planner made exact: safe circles, the full tangent graph and an exact search.

Every SAM site's safe circle (range·(1 + margin), enlarged to the minimum turn radius where
smaller) is an obstacle the path may touch but never enter. The graph's nodes are contact points
on those circles *with a direction of travel* (counter-clockwise or clockwise), so every path is
G1: straight legs are directed common tangents (start→circle, all four bitangents of each pair of
circles, circle→goal, start→goal) and arcs run along a circle between consecutive contact points
of one direction, never inside another safe circle. Edge cost is k·threat + (1 − k)·length
(eq. 50 with its sign fixed); Dijkstra (scipy.sparse.csgraph) finds the cheapest path exactly.

The paper enumerates the same legs level by level (its MNE, eq. 42, counts them) and compares
whole paths; a shortest-path search over the graph of those legs returns the cheapest of all
those paths without listing them, and also the paths that visit circles in any order.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from .errors import InfeasibleError
from .geometry import (
    Arc,
    Line,
    Segment,
    Turn,
    Vec2,
    arcs_clear,
    circumscribed_vertices,
    directed_tangents,
    points_clear,
    segments_clear,
)
from .scenario import PlannerSettings, Radar, Sam
from .threat import radar_exposure_arcs, radar_exposure_lines, sam_threat_arcs

TWO_PI = 2 * math.pi
_MIN_PIECE_M = 1e-9  # pieces shorter than this are dropped from the returned segments
_LABEL_BUDGET = 2_000_000  # the range-constrained search gives up (NoPathError) beyond this


@dataclass(frozen=True)
class Zone:
    """A SAM site's no-fly zone: its range circle and the safe circle the path must keep out of."""

    sam_id: str
    center_m: Vec2
    range_m: float
    safe_radius_m: float


def zones_for(sams: Sequence[Sam], safety_margin: float) -> tuple[Zone, ...]:
    """One zone per SAM site, safe radius = range·(1 + safety_margin)."""
    return tuple(
        Zone(
            s.id,
            (float(s.position_m[0]), float(s.position_m[1])),
            float(s.range_m),
            s.safe_radius_m(safety_margin),
        )
        for s in sams
    )


@dataclass(frozen=True)
class Path:
    """One planned path, start → goal, with its length, threat and cost (metres)."""

    segments: tuple[Segment, ...]
    waypoints_m: tuple[Vec2, ...]  # start, turning-step points on circumscribed polygons, goal
    length_m: float
    radar_threat: float
    sam_threat: float
    cost: float

    @property
    def threat(self) -> float:
        return self.radar_threat + self.sam_threat

    @property
    def start_m(self) -> Vec2:
        return self.segments[0].start_m

    @property
    def end_m(self) -> Vec2:
        return self.segments[-1].end_m


class NoPathError(InfeasibleError):
    """No path from start to goal clears the safe circles (within range); says why."""


def turning_waypoints(segments: Sequence[Segment], turn_step_rad: float) -> tuple[Vec2, ...]:
    """Start, the turning-step points of every arc on its circumscribed polygon, the goal.

    Each arc is cut into ceil(sweep/step) equal steps; the step points are the vertices of the
    polygon circumscribed about the arc (radius r/cos(θ/2)), so the polyline through them lies
    on the tangent legs and outside the circle, and turns by ≤ step at every point.
    """
    if not segments:
        return ()
    pts: list[Vec2] = [segments[0].start_m]
    for seg in segments:
        if isinstance(seg, Arc):
            pts.extend((float(x), float(y)) for x, y in circumscribed_vertices(seg, turn_step_rad))
    pts.append(segments[-1].end_m)
    return tuple(pts)


@dataclass(frozen=True)
class _Edges:
    """Edges of one query's graph (rows), with what is needed to rebuild their segments."""

    u: np.ndarray
    v: np.ndarray
    length: np.ndarray
    radar: np.ndarray
    sam: np.ndarray
    kind: np.ndarray  # 0 line, 1 arc on circle, 2 start arc (+ line)
    ref: np.ndarray  # index into the kind's own table


class TangentGraph:
    """The tangent graph of one field of safe circles and radars, built once, queried many times.

    ``min_turn_radius_m``: contact circles smaller than this are enlarged (concentric) to it and
    become the obstacle for their zone; a ``start_course_rad`` makes the path begin with a turn
    of this radius (Dubins-style).
    """

    def __init__(
        self,
        zones: Sequence[Zone],
        radars: Sequence[Radar],
        settings: PlannerSettings,
        *,
        min_turn_radius_m: float,
    ) -> None:
        self.zones = tuple(zones)
        self.radars = tuple(radars)
        self.settings = settings
        self.min_turn_radius_m = float(min_turn_radius_m)
        self.k = float(settings.threat_weight)
        self.turn_step_rad = math.radians(settings.turn_step_deg)
        n = len(self.zones)
        self.centers = np.array([z.center_m for z in self.zones], float).reshape(n, 2)
        self.safe_radii = np.array([z.safe_radius_m for z in self.zones], float)
        self.ranges = np.array([z.range_m for z in self.zones], float)
        self.radii = np.maximum(self.safe_radii, self.min_turn_radius_m)  # contact circles
        self.radar_pos = np.array([r.position_m for r in self.radars], float).reshape(-1, 2)
        self.radar_range = np.array([r.range_m for r in self.radars], float)
        self._live = self._live_circles()
        self._markers_circle, self._markers_angle = self._overlap_markers()
        self._build_bitangents()

    # --- field-level precomputation ---------------------------------------------------------
    def _live_circles(self) -> np.ndarray:
        """Indices of circles not contained in another one (of equal circles, the first)."""
        c, r = self.centers, self.radii
        n = len(r)
        if n == 0:
            return np.zeros(0, int)
        d = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
        tol = 1e-9 * max(1.0, float(np.max(r)))
        inside = d + r[:, None] <= r[None, :] + tol  # inside[i, j]: circle i within circle j
        np.fill_diagonal(inside, False)
        idx = np.arange(n)
        mutual = inside & inside.T
        redundant = np.any(inside & ~(mutual & (idx[None, :] > idx[:, None])), axis=1)
        return idx[~redundant]

    def _overlap_markers(self) -> tuple[np.ndarray, np.ndarray]:
        """One marker angle per (circle i, overlapping circle j): the direction of j's centre,
        inside the part of i's boundary that lies in j. An arc between consecutive contact points
        is blocked exactly when a marker lies between them (contact points are never inside)."""
        live = self._live
        c, r = self.centers[live], self.radii[live]
        d = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
        over = (d < r[:, None] + r[None, :]) & (d > np.abs(r[:, None] - r[None, :]))
        np.fill_diagonal(over, False)
        i, j = np.nonzero(over)
        ang = np.arctan2(c[j, 1] - c[i, 1], c[j, 0] - c[i, 0])
        return live[i], ang

    def _build_bitangents(self) -> None:
        live = self._live
        m = len(live)
        ii, jj = np.triu_indices(m, 1)
        ii, jj = live[ii], live[jj]
        combos = np.array([(1, 1), (-1, -1), (1, -1), (-1, 1)], float)
        i4, j4 = np.repeat(ii, 4), np.repeat(jj, 4)
        s1 = np.tile(combos[:, 0], len(ii))
        s2 = np.tile(combos[:, 1], len(ii))
        t = directed_tangents(
            self.centers[i4], self.radii[i4], s1, self.centers[j4], self.radii[j4], s2
        )
        ok = t.valid.copy()
        if ok.any():
            sel = np.nonzero(ok)[0]
            ok[sel] = self._clear_segments(t.p1_m[sel], t.p2_m[sel])
        sel = np.nonzero(ok)[0]
        p1, p2 = t.p1_m[sel], t.p2_m[sel]
        radar = radar_exposure_lines(
            p1, p2, self.radar_pos, self.radar_range, model=self.settings.threat_model
        )
        # each line both ways: reversing the travel flips the direction on both circles
        self._bt_c1 = np.concatenate([i4[sel], j4[sel]])
        self._bt_s1 = np.concatenate([s1[sel], -s2[sel]])
        self._bt_a1 = np.concatenate([t.angle1_rad[sel], t.angle2_rad[sel]])
        self._bt_c2 = np.concatenate([j4[sel], i4[sel]])
        self._bt_s2 = np.concatenate([s2[sel], -s1[sel]])
        self._bt_a2 = np.concatenate([t.angle2_rad[sel], t.angle1_rad[sel]])
        self._bt_p1 = np.concatenate([p1, p2])
        self._bt_p2 = np.concatenate([p2, p1])
        self._bt_len = np.concatenate([t.length_m[sel], t.length_m[sel]])
        self._bt_radar = np.concatenate([radar, radar])

    def _clear_segments(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Segments that enter no contact circle. First against each segment's few nearest
        circles (which reject most blocked tangents cheaply), then the survivors against all."""
        live = self._live
        c, r = self.centers[live], self.radii[live]
        if len(c) > 16 and len(p) > 64:
            from scipy.spatial import cKDTree

            mid = 0.5 * (p + q)
            _, near = cKDTree(c).query(mid, k=8)
            pv = (q - p)[:, None, :]
            w = c[near] - p[:, None, :]
            vv = np.maximum(np.sum(pv * pv, axis=2), 1e-300)
            tt = np.clip(np.sum(w * pv, axis=2) / vv, 0.0, 1.0)
            e = w - tt[..., None] * pv
            dist = np.hypot(e[..., 0], e[..., 1])
            ok = ~np.any(dist < r[near] - 1e-7, axis=1)
            idx = np.nonzero(ok)[0]
            ok[idx] = segments_clear(p[idx], q[idx], c, r)
            return ok
        return segments_clear(p, q, c, r)

    # --- queries -----------------------------------------------------------------------------
    def _zone_containing(self, x: Vec2) -> str | None:
        if not len(self.zones):
            return None
        d = np.hypot(self.centers[:, 0] - x[0], self.centers[:, 1] - x[1])
        for i in np.argsort(d - self.radii):
            if d[i] < self.radii[i] - 1e-7:
                z = self.zones[i]
                if d[i] < z.safe_radius_m - 1e-7:
                    return f'inside the safe circle of SAM "{z.sam_id}"'
                return (
                    f'within {self.radii[i]:.0f} m of SAM "{z.sam_id}": its safe circle enlarged '
                    "to the minimum turn radius"
                )
        return None

    def shortest(
        self,
        start_m: Vec2,
        goal_m: Vec2,
        *,
        start_course_rad: float | None = None,
        max_length_m: float = math.inf,
    ) -> Path:
        """The cheapest path start → goal in the graph (exact), or ``NoPathError`` with why."""
        start = (float(start_m[0]), float(start_m[1]))
        goal = (float(goal_m[0]), float(goal_m[1]))
        for name, x in (("start", start), ("goal", goal)):
            where = self._zone_containing(x)
            if where:
                raise NoPathError(f"the {name} {x[0]:.1f}, {x[1]:.1f} lies {where}")
        q = _Query(self, start, goal, start_course_rad)
        return q.solve(max_length_m)


class _Query:
    """One start/goal query: adds the start and goal edges and the arcs, then searches."""

    def __init__(
        self, g: TangentGraph, start: Vec2, goal: Vec2, start_course_rad: float | None
    ) -> None:
        self.g, self.start, self.goal = g, start, goal
        self.notes: list[str] = []
        self.dubins = start_course_rad is not None and g.min_turn_radius_m > 0
        self.course = start_course_rad
        self._build()

    # node numbering: 0 virtual source, 1 goal, 2.. start nodes (start point or start circles)
    def _build(self) -> None:
        g = self.g
        live = g._live
        nl = len(live)
        cl, rl = g.centers[live], g.radii[live]
        model = g.settings.threat_model
        s_pt = np.array(self.start)
        g_pt = np.array(self.goal)

        # start circles (Dubins) or the start point: terminals with radius, orientation
        if self.dubins:
            assert self.course is not None
            R = g.min_turn_radius_m
            chi = self.course
            left_n = np.array([-math.cos(chi), math.sin(chi)])
            self.sc_center = np.array([s_pt + R * left_n, s_pt - R * left_n])
            self.sc_sign = np.array([1.0, -1.0])
            self.sc_r = np.array([R, R])
            self.sc_a0 = np.array(
                [math.atan2(-left_n[1], -left_n[0]), math.atan2(left_n[1], left_n[0])]
            )
        else:
            self.sc_center = s_pt[None, :]
            self.sc_sign = np.array([1.0])
            self.sc_r = np.array([0.0])
            self.sc_a0 = np.array([0.0])
        ns = len(self.sc_sign)
        first_circle_node = 2 + ns

        # legs leaving the start: to every live circle (both directions) and to the goal
        si = np.repeat(np.arange(ns), 2 * nl + 1)
        tgt = np.tile(np.concatenate([np.repeat(np.arange(nl), 2), [-1]]), ns)
        s2 = np.tile(np.concatenate([np.tile([1.0, -1.0], nl), [1.0]]), ns)
        c2 = np.vstack([cl, g_pt[None, :]])[tgt]  # target −1: the goal, the last row
        r2 = np.r_[rl, 0.0][tgt]
        ts = directed_tangents(self.sc_center[si], self.sc_r[si], self.sc_sign[si], c2, r2, s2)
        ok = ts.valid | ((self.sc_r[si] == 0) & (tgt < 0))  # start point == goal: zero leg
        sweep = np.zeros(len(si))
        if self.dubins:
            sweep = np.mod(self.sc_sign[si] * (ts.angle1_rad - self.sc_a0[si]), TWO_PI)
            sweep = np.where(sweep > TWO_PI - 1e-9, 0.0, sweep)
            idx = np.nonzero(ok)[0]
            ok[idx] = arcs_clear(
                self.sc_center[si[idx]],
                self.sc_r[si[idx]],
                self.sc_a0[si[idx]],
                sweep[idx],
                self.sc_sign[si[idx]],
                cl,
                rl,
            )
        idx = np.nonzero(ok)[0]
        ok[idx] = g._clear_segments(ts.p1_m[idx], ts.p2_m[idx]) if len(idx) else ok[idx]
        if self.dubins:
            # name the turn circles that hold the goal, for the reason if no path is found
            for k, side in enumerate(("left", "right")):
                if np.hypot(*(g_pt - self.sc_center[k])) < self.sc_r[k]:
                    self.notes.append(f"the goal lies inside the {side} start turn circle")
        sel = np.nonzero(ok)[0]
        self.st_sc = si[sel]
        self.st_tgt = tgt[sel]
        self.st_s2 = s2[sel]
        self.st_a2 = ts.angle2_rad[sel]
        self.st_p1, self.st_p2 = ts.p1_m[sel], ts.p2_m[sel]
        self.st_sweep = sweep[sel]
        st_line_len = ts.length_m[sel]
        st_arc_len = self.sc_r[self.st_sc] * self.st_sweep
        st_radar = radar_exposure_lines(
            self.st_p1, self.st_p2, g.radar_pos, g.radar_range, model=model
        ) + radar_exposure_arcs(
            self.sc_center[self.st_sc],
            self.sc_r[self.st_sc],
            self.sc_a0[self.st_sc],
            self.st_sweep,
            self.sc_sign[self.st_sc],
            g.radar_pos,
            g.radar_range,
            model=model,
            turn_step_rad=g.turn_step_rad,
        )

        # legs into the goal from every live circle (both directions)
        gi = np.repeat(np.arange(nl), 2)
        gs1 = np.tile([1.0, -1.0], nl)
        tg = directed_tangents(cl[gi], rl[gi], gs1, g_pt[None, :], np.zeros(1), np.ones(1))
        ok = tg.valid.copy()
        idx = np.nonzero(ok)[0]
        ok[idx] = g._clear_segments(tg.p1_m[idx], tg.p2_m[idx]) if len(idx) else ok[idx]
        sel = np.nonzero(ok)[0]
        self.gl_c1 = live[gi[sel]]
        self.gl_s1 = gs1[sel]
        self.gl_a1 = tg.angle1_rad[sel]
        self.gl_p1, self.gl_p2 = tg.p1_m[sel], tg.p2_m[sel]
        gl_len = tg.length_m[sel]
        gl_radar = radar_exposure_lines(
            self.gl_p1, self.gl_p2, g.radar_pos, g.radar_range, model=model
        )

        # circle nodes: bitangent ends, start-leg arrivals, goal-leg departures
        E = len(g._bt_len)
        n_st_circ = int(np.sum(self.st_tgt >= 0))
        st_circ = np.nonzero(self.st_tgt >= 0)[0]
        base_bt_dep = first_circle_node
        base_bt_arr = base_bt_dep + E
        base_st_arr = base_bt_arr + E
        base_gl_dep = base_st_arr + n_st_circ
        n_nodes = base_gl_dep + len(self.gl_c1)
        self.n_nodes = n_nodes
        node_c = np.full(n_nodes, -1, int)
        node_s = np.zeros(n_nodes)
        node_a = np.zeros(n_nodes)
        node_c[base_bt_dep:base_bt_arr] = g._bt_c1
        node_s[base_bt_dep:base_bt_arr] = g._bt_s1
        node_a[base_bt_dep:base_bt_arr] = g._bt_a1
        node_c[base_bt_arr:base_st_arr] = g._bt_c2
        node_s[base_bt_arr:base_st_arr] = g._bt_s2
        node_a[base_bt_arr:base_st_arr] = g._bt_a2
        node_c[base_st_arr:base_gl_dep] = live[self.st_tgt[st_circ]]
        node_s[base_st_arr:base_gl_dep] = self.st_s2[st_circ]
        node_a[base_st_arr:base_gl_dep] = self.st_a2[st_circ]
        node_c[base_gl_dep:] = self.gl_c1
        node_s[base_gl_dep:] = self.gl_s1
        node_a[base_gl_dep:] = self.gl_a1
        self.node_c, self.node_s, self.node_a = node_c, node_s, node_a

        # arcs between consecutive nodes of one circle and direction, unless a marker between
        arc_u, arc_v, arc_sw = self._arcs(first_circle_node)
        self.arc_u, self.arc_sw = arc_u, arc_sw
        ac = node_c[arc_u]
        ar = g.radii[ac]
        arc_len = ar * arc_sw
        arc_radar = radar_exposure_arcs(
            g.centers[ac],
            ar,
            node_a[arc_u],
            arc_sw,
            node_s[arc_u],
            g.radar_pos,
            g.radar_range,
            model=model,
            turn_step_rad=g.turn_step_rad,
        )
        arc_sam = sam_threat_arcs(ar, arc_sw, g.ranges[ac], g.safe_radii[ac])

        # start-leg target nodes
        st_v = np.where(self.st_tgt >= 0, 0, 1)
        st_v[st_circ] = base_st_arr + np.arange(n_st_circ)
        z = np.zeros
        n_bt, n_st, n_gl, n_arc = E, len(self.st_tgt), len(self.gl_c1), len(arc_u)
        self.edges = _Edges(
            u=np.concatenate(
                [
                    np.zeros(ns, int),
                    base_bt_dep + np.arange(E),
                    2 + self.st_sc,
                    base_gl_dep + np.arange(n_gl),
                    arc_u,
                ]
            ),
            v=np.concatenate(
                [2 + np.arange(ns), base_bt_arr + np.arange(E), st_v, np.ones(n_gl, int), arc_v]
            ),
            length=np.concatenate([z(ns), g._bt_len, st_line_len + st_arc_len, gl_len, arc_len]),
            radar=np.concatenate([z(ns), g._bt_radar, st_radar, gl_radar, arc_radar]),
            sam=np.concatenate([z(ns + n_bt + n_st + n_gl), arc_sam]),
            kind=np.concatenate(
                [
                    np.full(ns, 3),
                    z(n_bt, int),
                    np.full(n_st, 2),
                    np.full(n_gl, 4),
                    np.ones(n_arc, int),
                ]
            ),
            ref=np.concatenate(
                [np.arange(ns), np.arange(n_bt), np.arange(n_st), np.arange(n_gl), np.arange(n_arc)]
            ),
        )

    def _arcs(self, first: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arc edges (from node, to node, sweep) between consecutive contact points."""
        g = self.g
        nodes = np.arange(first, self.n_nodes)
        mk_c, mk_a = g._markers_circle, g._markers_angle
        # items: nodes of each (circle, direction) group, plus that circle's markers per group
        grp_n = self.node_c[nodes] * 2 + (self.node_s[nodes] > 0)
        grp_m = np.concatenate([mk_c * 2, mk_c * 2 + 1])
        grp = np.concatenate([grp_n, grp_m])
        ang = np.mod(np.concatenate([self.node_a[nodes], mk_a, mk_a]), TWO_PI)
        item = np.concatenate([nodes, np.full(2 * len(mk_c), -1)])
        order = np.lexsort((ang, grp))
        grp, ang, item = grp[order], ang[order], item[order]
        N = len(grp)
        if N == 0:
            e = np.zeros(0, int)
            return e, e, np.zeros(0)
        # next item in the group, cyclically
        starts = np.r_[0, np.nonzero(np.diff(grp))[0] + 1]
        ends = np.r_[starts[1:], N]
        size = np.repeat(ends - starts, ends - starts)
        first_of = np.repeat(starts, ends - starts)
        pos = np.arange(N)
        nxt = np.where(pos + 1 < first_of + size, pos + 1, first_of)
        ccw = (grp % 2) == 1
        # CCW: item → next; CW: next → item (travelling down in angle)
        u = np.where(ccw, item, item[nxt])
        v = np.where(ccw, item[nxt], item)
        sweep = np.mod(ang[nxt] - ang, TWO_PI)
        keep = (u >= 0) & (v >= 0) & (size > 1)
        return u[keep], v[keep], sweep[keep]

    def _reason(self) -> str:
        why = "no path from start to goal stays clear of the safe circles"
        if self.notes:
            why += " (" + "; ".join(self.notes) + ")"
        return why

    def solve(self, max_length_m: float) -> Path:
        g, e = self.g, self.edges
        cost = g.k * (e.radar + e.sam) + (1 - g.k) * e.length
        n = self.n_nodes
        mat = sp.csr_array((cost, (e.u, e.v)), shape=(n, n))
        eid = sp.csr_array((np.arange(len(cost)) + 1.0, (e.u, e.v)), shape=(n, n))
        if mat.nnz != len(cost):  # duplicate (u, v) pairs would be summed: never built
            raise AssertionError("duplicate edges in the tangent graph")
        dist, pred = dijkstra(mat, indices=0, return_predecessors=True)
        if not np.isfinite(dist[1]):
            raise NoPathError(self._reason())
        path_nodes = [1]
        while path_nodes[-1] != 0:
            path_nodes.append(int(pred[path_nodes[-1]]))
        path_nodes.reverse()
        edge_ids = [int(eid[a, b]) - 1 for a, b in itertools.pairwise(path_nodes)]
        length = float(np.sum(e.length[edge_ids]))
        if length > max_length_m:
            edge_ids = self._range_constrained(mat, eid, max_length_m)
        return self._path(edge_ids)

    def _range_constrained(
        self, mat: sp.csr_array, eid: sp.csr_array, max_length_m: float
    ) -> list[int]:
        """Exact cheapest path with length ≤ max: label-setting search on (cost, length) with
        Pareto dominance, A* on cost-to-go and pruning by the shortest length-to-go."""
        e = self.edges
        n = self.n_nodes
        lmat = sp.csr_array((e.length, (e.u, e.v)), shape=(n, n))
        h_len = dijkstra(lmat.T.tocsr(), indices=1)
        if not h_len[0] <= max_length_m:
            raise NoPathError(
                f"the goal is beyond the airframe's range: the shortest clear path is "
                f"{h_len[0]:.0f} m, the range {max_length_m:.0f} m"
            )
        h_cost = dijkstra(mat.T.tocsr(), indices=1)
        indptr, indices, data = mat.indptr, mat.indices, mat.data
        ldata = lmat.data  # same sparsity pattern and order as mat (built from the same rows)
        eids = eid.data
        labels: list[tuple[float, float, int, int]] = []  # (cost, length, node, parent label)
        front: dict[int, list[tuple[float, float]]] = {}
        heap = [(h_cost[0], 0.0, 0.0, 0, -1)]
        while heap:
            _, c, ln, node, parent = heapq.heappop(heap)
            fr = front.setdefault(node, [])
            if any(c2 <= c and l2 <= ln for c2, l2 in fr):
                continue
            fr.append((c, ln))
            labels.append((c, ln, node, parent))
            me = len(labels) - 1
            if node == 1:
                out: list[int] = []
                k = me
                while labels[k][3] >= 0:
                    par = labels[k][3]
                    out.append(self._edge_between(eid, labels[par][2], labels[k][2]))
                    k = par
                return out[::-1]
            if len(labels) > _LABEL_BUDGET:
                raise NoPathError("the range-constrained path search exceeded its label budget")
            for p in range(indptr[node], indptr[node + 1]):
                w = int(indices[p])
                c2, l2 = c + data[p], ln + ldata[p]
                if l2 + h_len[w] > max_length_m or not np.isfinite(h_cost[w]):
                    continue
                heapq.heappush(heap, (c2 + h_cost[w], c2, l2, w, me))
        del eids
        raise NoPathError(
            f"no path within the airframe's range of {max_length_m:.0f} m clears the safe circles"
        )

    @staticmethod
    def _edge_between(eid: sp.csr_array, a: int, b: int) -> int:
        return int(eid[a, b]) - 1

    def _path(self, edge_ids: list[int]) -> Path:
        g, e = self.g, self.edges
        segs: list[Segment] = []

        def add_arc(center: Vec2, r: float, a0: float, sweep: float, sign: float) -> None:
            if r * sweep < _MIN_PIECE_M:
                return
            turn: Turn = "left" if sign > 0 else "right"
            last = segs[-1] if segs else None
            if (
                isinstance(last, Arc)
                and last.center_m == center
                and last.radius_m == r
                and last.turn == turn
            ):
                segs[-1] = Arc(last.center_m, r, last.start_angle_rad, last.sweep_rad + sweep, turn)
            else:
                segs.append(Arc(center, r, a0, sweep, turn))

        def add_line(p: np.ndarray, q: np.ndarray) -> None:
            if math.hypot(q[0] - p[0], q[1] - p[1]) >= _MIN_PIECE_M:
                segs.append(Line((float(p[0]), float(p[1])), (float(q[0]), float(q[1]))))

        for i in edge_ids:
            kind, ref = int(e.kind[i]), int(e.ref[i])
            if kind == 0:
                add_line(g._bt_p1[ref], g._bt_p2[ref])
            elif kind == 1:
                u = int(self.arc_u[ref])
                c = int(self.node_c[u])
                add_arc(
                    (float(g.centers[c, 0]), float(g.centers[c, 1])),
                    float(g.radii[c]),
                    float(self.node_a[u]),
                    float(self.arc_sw[ref]),
                    float(self.node_s[u]),
                )
            elif kind == 2:
                k = int(self.st_sc[ref])
                cc = self.sc_center[k]
                add_arc(
                    (float(cc[0]), float(cc[1])),
                    float(self.sc_r[k]),
                    float(self.sc_a0[k]),
                    float(self.st_sweep[ref]),
                    float(self.sc_sign[k]),
                )
                add_line(self.st_p1[ref], self.st_p2[ref])
            elif kind == 4:
                add_line(self.gl_p1[ref], self.gl_p2[ref])
        if not segs:
            segs.append(Line(self.start, self.goal))
        length = math.fsum(s.length_m for s in segs)
        radar = float(math.fsum(e.radar[edge_ids]))
        sam = float(math.fsum(e.sam[edge_ids]))
        kw = g.k
        return Path(
            segments=tuple(segs),
            waypoints_m=turning_waypoints(segs, g.turn_step_rad),
            length_m=length,
            radar_threat=radar,
            sam_threat=sam,
            cost=kw * (radar + sam) + (1 - kw) * length,
        )


def plan_path(
    start_m: Vec2,
    goal_m: Vec2,
    *,
    zones: Sequence[Zone],
    radars: Sequence[Radar],
    settings: PlannerSettings,
    min_turn_radius_m: float,
    start_course_rad: float | None = None,
    max_length_m: float = math.inf,
) -> Path:
    """The cheapest clear path start → goal (builds a ``TangentGraph`` for this one query)."""
    graph = TangentGraph(zones, radars, settings, min_turn_radius_m=min_turn_radius_m)
    return graph.shortest(
        start_m, goal_m, start_course_rad=start_course_rad, max_length_m=max_length_m
    )


__all__ = [
    "NoPathError",
    "Path",
    "TangentGraph",
    "Zone",
    "plan_path",
    "points_clear",
    "turning_waypoints",
    "zones_for",
]
