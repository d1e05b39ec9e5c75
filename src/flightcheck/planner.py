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
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from .errors import InfeasibleError
from .geometry import (
    CLEARANCE_TOL_M,
    Arc,
    Line,
    Segment,
    Turn,
    Vec2,
    arc_step_count,
    arcs_clear,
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
        if isinstance(seg, Arc):  # as geometry.circumscribed_vertices, in plain floats (fast)
            n = arc_step_count(seg.sweep_rad, turn_step_rad)
            theta = seg.sweep_rad / n
            rv = seg.radius_m / math.cos(theta / 2)
            cx, cy = seg.center_m
            for i in range(n):
                a = seg.start_angle_rad + seg.sign * theta * (i + 0.5)
                pts.append((cx + rv * math.cos(a), cy + rv * math.sin(a)))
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
        self._build_base_arcs()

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
        ii_l, jj_l = np.triu_indices(m, 1)
        ii, jj = live[ii_l], live[jj_l]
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
            near = None
            if m > 16:  # prefilter: the circles nearest the middle of each pair's centres
                from scipy.spatial import cKDTree

                cl = self.centers[live]
                pair_mid = 0.5 * (cl[ii_l] + cl[jj_l])
                near = np.repeat(cKDTree(cl).query(pair_mid, k=6)[1], 4, axis=0)[sel]
            ok[sel] = self._clear_segments(t.p1_m[sel], t.p2_m[sel], near)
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

    def _arc_costs(
        self, circle: np.ndarray, sign: np.ndarray, start_angle: np.ndarray, sweep: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Length, radar exposure and SAM threat of arcs on contact circles."""
        r = self.radii[circle]
        radar = radar_exposure_arcs(
            self.centers[circle],
            r,
            start_angle,
            sweep,
            sign,
            self.radar_pos,
            self.radar_range,
            model=self.settings.threat_model,
            turn_step_rad=self.turn_step_rad,
        )
        sam = sam_threat_arcs(r, sweep, self.ranges[circle], self.safe_radii[circle])
        return r * sweep, radar, sam

    def _build_base_arcs(self) -> None:
        """Arcs between bitangent ends alone, with their costs; a query reuses every one that
        none of its start/goal contact points splits."""
        node_c = np.concatenate([self._bt_c1, self._bt_c2])
        node_s = np.concatenate([self._bt_s1, self._bt_s2])
        node_a = np.concatenate([self._bt_a1, self._bt_a2])
        u, v, sw = _consecutive_arcs(
            node_c, node_s, node_a, self._markers_circle, self._markers_angle
        )
        n = len(node_c)
        self._base_next = np.full(n, -1, int)
        self._base_next[u] = v
        self._base_len = np.zeros(n)
        self._base_radar = np.zeros(n)
        self._base_sam = np.zeros(n)
        ln, rad, sam = self._arc_costs(node_c[u], node_s[u], node_a[u], sw)
        self._base_len[u], self._base_radar[u], self._base_sam[u] = ln, rad, sam

    def _clear_segments(
        self, p: np.ndarray, q: np.ndarray, near: np.ndarray | None = None
    ) -> np.ndarray:
        """Segments that enter no contact circle. With ``near`` (per segment, a few circle
        indices into the live circles likely to block it) those are tested first, which rejects
        most blocked tangents cheaply; the survivors are then tested against all circles."""
        live = self._live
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
        (out,) = self.shortest_each(
            start_m, [goal_m], start_course_rad=start_course_rad, max_length_m=max_length_m
        )
        if isinstance(out, NoPathError):
            raise out
        return out

    def shortest_each(
        self,
        start_m: Vec2,
        goals_m: Sequence[Vec2],
        *,
        start_course_rad: float | None = None,
        max_length_m: float = math.inf,
    ) -> tuple[Path | NoPathError, ...]:
        """``shortest`` from one start to each of several goals, with one graph and one search:
        each entry is the path, or the ``NoPathError`` that ``shortest`` would raise."""
        start = (float(start_m[0]), float(start_m[1]))
        goals = [(float(x[0]), float(x[1])) for x in goals_m]
        where = self._zone_containing(start)
        if where:
            err = NoPathError(f"the start {start[0]:.1f}, {start[1]:.1f} lies {where}")
            return tuple(err for _ in goals)
        out: list[Path | NoPathError | None] = [None] * len(goals)
        ok = []
        for n, goal in enumerate(goals):
            where = self._zone_containing(goal)
            if where:
                out[n] = NoPathError(f"the goal {goal[0]:.1f}, {goal[1]:.1f} lies {where}")
            elif math.dist(start, goal) < _MIN_PIECE_M:  # already there
                out[n] = Path((Line(start, goal),), (start, goal), 0.0, 0.0, 0.0, 0.0)
            else:
                ok.append(n)
        if ok:
            q = _Query(self, start, [goals[n] for n in ok], start_course_rad)
            for n, res in zip(ok, q.solve(max_length_m), strict=True):
                out[n] = res
        return tuple(x for x in out if x is not None)


class _Query:
    """One start and its goals: adds the start and goal legs and the arcs, then searches.

    Node numbering: 0 a virtual source, 1..G the goals, then the start nodes (the start point,
    or the two Dubins start circles), then the contact points on circles."""

    def __init__(
        self, g: TangentGraph, start: Vec2, goals: Sequence[Vec2], start_course_rad: float | None
    ) -> None:
        self.g, self.start, self.goals = g, start, tuple(goals)
        self.notes: list[list[str]] = [[] for _ in goals]
        self.dubins = start_course_rad is not None and g.min_turn_radius_m > 0
        self.course = start_course_rad
        self._build()

    def _build(self) -> None:
        g = self.g
        live = g._live
        nl = len(live)
        G = len(self.goals)
        cl, rl = g.centers[live], g.radii[live]
        model = g.settings.threat_model
        s_pt = np.array(self.start)
        g_pts = np.array(self.goals, float).reshape(G, 2)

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
            for k, side in enumerate(("left", "right")):
                inside = np.hypot(*(g_pts - self.sc_center[k]).T) < R
                for n in np.nonzero(inside)[0]:
                    self.notes[n].append(f"the goal lies inside the {side} start turn circle")
        else:
            self.sc_center = s_pt[None, :]
            self.sc_sign = np.array([1.0])
            self.sc_r = np.array([0.0])
            self.sc_a0 = np.array([0.0])
        ns = len(self.sc_sign)
        first_circle_node = 1 + G + ns

        # legs leaving the start: to every live circle (both directions) and to every goal;
        # target t < nl·2 is circle t//2 with direction ±1, t ≥ 2·nl is goal t − 2·nl
        nt = 2 * nl + G
        si = np.repeat(np.arange(ns), nt)
        tgt = np.tile(np.arange(nt), ns)
        is_goal = tgt >= 2 * nl
        s2 = np.where(is_goal, 1.0, np.where(tgt % 2 == 0, 1.0, -1.0))
        ci = np.minimum(tgt // 2, max(nl - 1, 0))
        c2 = np.where(is_goal[:, None], g_pts[np.maximum(tgt - 2 * nl, 0)], cl[ci] if nl else 0.0)
        r2 = np.where(is_goal, 0.0, rl[ci] if nl else 0.0)
        ts = directed_tangents(self.sc_center[si], self.sc_r[si], self.sc_sign[si], c2, r2, s2)
        ok = ts.valid | ((self.sc_r[si] == 0) & is_goal)  # start point == goal: zero leg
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
        sel = np.nonzero(ok)[0]
        self.st_sc = si[sel]
        self.st_tgt = tgt[sel]
        self.st_s2 = s2[sel]
        self.st_a2 = ts.angle2_rad[sel]
        self.st_p1, self.st_p2 = ts.p1_m[sel], ts.p2_m[sel]
        self.st_sweep = sweep[sel]
        st_line_len = ts.length_m[sel]

        # legs into each goal from every live circle (both directions)
        gg = np.repeat(np.arange(G), 2 * nl)
        gi = np.tile(np.repeat(np.arange(nl), 2), G)
        gs1 = np.tile([1.0, -1.0], nl * G)
        tg = directed_tangents(cl[gi], rl[gi], gs1, g_pts[gg], np.zeros(1), np.ones(1))
        sel = np.nonzero(tg.valid)[0]
        gg, gi, gs1 = gg[sel], gi[sel], gs1[sel]
        gp1, gp2, gl_len_all, ga1 = tg.p1_m[sel], tg.p2_m[sel], tg.length_m[sel], tg.angle1_rad[sel]

        # one clearance test and one radar computation for all start and goal legs
        n_st = len(self.st_sc)
        clear = g._clear_segments(np.vstack([self.st_p1, gp1]), np.vstack([self.st_p2, gp2]))
        radar_all = radar_exposure_lines(
            np.vstack([self.st_p1, gp1]),
            np.vstack([self.st_p2, gp2]),
            g.radar_pos,
            g.radar_range,
            model=model,
        )
        keep_st, keep_gl = np.nonzero(clear[:n_st])[0], np.nonzero(clear[n_st:])[0]
        st_radar = radar_all[:n_st][keep_st]
        for name in ("st_sc", "st_tgt", "st_s2", "st_a2", "st_p1", "st_p2", "st_sweep"):
            setattr(self, name, getattr(self, name)[keep_st])
        st_line_len = st_line_len[keep_st]
        st_arc_len = self.sc_r[self.st_sc] * self.st_sweep
        if self.dubins:
            st_radar = st_radar + radar_exposure_arcs(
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
        self.gl_goal = gg[keep_gl]
        self.gl_c1 = live[gi[keep_gl]]
        self.gl_s1 = gs1[keep_gl]
        self.gl_a1 = ga1[keep_gl]
        self.gl_p1, self.gl_p2 = gp1[keep_gl], gp2[keep_gl]
        gl_len = gl_len_all[keep_gl]
        gl_radar = radar_all[n_st:][keep_gl]

        # circle nodes: bitangent ends, start-leg arrivals, goal-leg departures
        E = len(g._bt_len)
        st_circ = np.nonzero(self.st_tgt < 2 * nl)[0]
        n_st_circ = len(st_circ)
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
        node_c[base_st_arr:base_gl_dep] = live[self.st_tgt[st_circ] // 2]
        node_s[base_st_arr:base_gl_dep] = self.st_s2[st_circ]
        node_a[base_st_arr:base_gl_dep] = self.st_a2[st_circ]
        node_c[base_gl_dep:] = self.gl_c1
        node_s[base_gl_dep:] = self.gl_s1
        node_a[base_gl_dep:] = self.gl_a1
        self.node_c, self.node_s, self.node_a = node_c, node_s, node_a

        # arcs between consecutive nodes of one circle and direction, unless a marker between
        first = first_circle_node
        lu, lv, arc_sw = _consecutive_arcs(
            node_c[first:], node_s[first:], node_a[first:], g._markers_circle, g._markers_angle
        )
        arc_u, arc_v = lu + first, lv + first
        self.arc_u, self.arc_sw = arc_u, arc_sw
        # arcs between two bitangent nodes that no start/goal node splits: cost from the field
        nb = 2 * E
        known = (lu < nb) & (lv < nb)
        known[known] = g._base_next[lu[known]] == lv[known]
        arc_len = np.zeros(len(lu))
        arc_radar = np.zeros(len(lu))
        arc_sam = np.zeros(len(lu))
        arc_len[known] = g._base_len[lu[known]]
        arc_radar[known] = g._base_radar[lu[known]]
        arc_sam[known] = g._base_sam[lu[known]]
        new = np.nonzero(~known)[0]
        nl_, nr_, ns_ = g._arc_costs(
            node_c[arc_u[new]], node_s[arc_u[new]], node_a[arc_u[new]], arc_sw[new]
        )
        arc_len[new], arc_radar[new], arc_sam[new] = nl_, nr_, ns_

        # start legs end at a circle node or at a goal node
        st_v = 1 + self.st_tgt - 2 * nl  # goal nodes (overwritten for circle targets)
        st_v[st_circ] = base_st_arr + np.arange(n_st_circ)
        z = np.zeros
        n_bt, n_st, n_gl, n_arc = E, len(self.st_tgt), len(self.gl_c1), len(arc_u)
        self.edges = _Edges(
            u=np.concatenate(
                [
                    np.zeros(ns, int),
                    base_bt_dep + np.arange(E),
                    1 + G + self.st_sc,
                    base_gl_dep + np.arange(n_gl),
                    arc_u,
                ]
            ),
            v=np.concatenate(
                [1 + G + np.arange(ns), base_bt_arr + np.arange(E), st_v, 1 + self.gl_goal, arc_v]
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

    def _reason(self, n: int) -> str:
        why = "no path from start to goal stays clear of the safe circles"
        if self.notes[n]:
            why += " (" + "; ".join(self.notes[n]) + ")"
        return why

    def solve(self, max_length_m: float) -> list[Path | NoPathError]:
        g, e = self.g, self.edges
        cost = g.k * (e.radar + e.sam) + (1 - g.k) * e.length
        n = self.n_nodes
        mat = sp.csr_array((cost, (e.u, e.v)), shape=(n, n))
        if mat.nnz != len(cost):  # duplicate (u, v) pairs would be summed: never built
            raise AssertionError("duplicate edges in the tangent graph")
        dist, pred = dijkstra(mat, indices=0, return_predecessors=True)
        out: list[Path | NoPathError] = []
        for k in range(len(self.goals)):
            goal_node = 1 + k
            if not np.isfinite(dist[goal_node]):
                out.append(NoPathError(self._reason(k)))
                continue
            path_nodes = [goal_node]
            while path_nodes[-1] != 0:
                path_nodes.append(int(pred[path_nodes[-1]]))
            path_nodes.reverse()
            edge_ids = self._edge_ids(path_nodes)
            if float(np.sum(e.length[edge_ids])) > max_length_m:
                try:
                    edge_ids = self._range_constrained(cost, max_length_m, goal_node)
                except NoPathError as err:
                    out.append(err)
                    continue
            out.append(self._path(edge_ids, k))
        return out

    def _range_constrained(self, cost: np.ndarray, max_length_m: float, goal: int) -> list[int]:
        """Exact cheapest path with length ≤ max: label-setting search on (cost, length).

        Labels are popped in order of cost + exact cost-to-go (A*, consistent), so at one node
        they come in rising cost, and a label is dominated exactly when an earlier one there was
        no longer; labels that cannot reach the goal within range (length + shortest
        length-to-go > max) are never made. The first goal label popped is the optimum.
        """
        e = self.edges
        n = self.n_nodes
        ids = sp.csr_array((np.arange(len(cost)) + 1.0, (e.u, e.v)), shape=(n, n))
        rev_len = sp.csr_array((e.length, (e.v, e.u)), shape=(n, n))
        rev_cost = sp.csr_array((cost, (e.v, e.u)), shape=(n, n))
        h_len = dijkstra(rev_len, indices=goal)
        if not h_len[0] <= max_length_m:
            raise NoPathError(
                f"the goal is beyond the airframe's range: the shortest clear path is "
                f"{h_len[0]:.0f} m, the range {max_length_m:.0f} m"
            )
        h_cost = dijkstra(rev_cost, indices=goal)
        indptr, edge_of = ids.indptr, ids.data.astype(int) - 1
        ev, ec, el = e.v, cost, e.length
        best_len = np.full(n, np.inf)
        labels: list[tuple[int, int]] = []  # (parent label, edge into this label)
        heap: list[tuple[float, float, float, int, int]] = [(h_cost[0], 0.0, 0.0, 0, -1)]
        while heap:
            _, c, ln, node, me = heapq.heappop(heap)
            if ln >= best_len[node]:
                continue  # dominated: an earlier label here was no dearer and no longer
            best_len[node] = ln
            if node == goal:
                out: list[int] = []
                while me >= 0:
                    me, edge = labels[me]
                    out.append(edge)
                return out[::-1]  # edge ids, start to goal
            if len(labels) > _LABEL_BUDGET:
                raise NoPathError("the range-constrained path search exceeded its label budget")
            for p in range(indptr[node], indptr[node + 1]):
                k = int(edge_of[p])
                w = int(ev[k])
                c2, l2 = c + ec[k], ln + el[k]
                if l2 + h_len[w] > max_length_m or l2 >= best_len[w]:
                    continue
                labels.append((me, k))
                heapq.heappush(heap, (c2 + h_cost[w], c2, l2, w, len(labels) - 1))
        raise NoPathError(
            f"no path within the airframe's range of {max_length_m:.0f} m clears the safe circles"
        )

    def _edge_ids(self, nodes: list[int]) -> list[int]:
        """The edges along a node sequence (each (u, v) pair is one edge)."""
        e = self.edges
        if not hasattr(self, "_key_order"):
            self._keys = e.u.astype(np.int64) * self.n_nodes + e.v
            self._key_order = np.argsort(self._keys)
        want = np.asarray(nodes[:-1], np.int64) * self.n_nodes + np.asarray(nodes[1:])
        pos = np.searchsorted(self._keys[self._key_order], want)
        return [int(i) for i in self._key_order[pos]]

    def _path(self, edge_ids: list[int], goal: int) -> Path:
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
            segs.append(Line(self.start, self.goals[goal]))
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


def _consecutive_arcs(
    node_c: np.ndarray,
    node_s: np.ndarray,
    node_a: np.ndarray,
    mk_c: np.ndarray,
    mk_a: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc edges (from node, to node, sweep) between consecutive contact points of each
    (circle, direction) group; an arc with an overlap marker between its ends is left out."""
    grp_n = node_c * 2 + (node_s > 0)
    grp = np.concatenate([grp_n, mk_c * 2, mk_c * 2 + 1])
    ang = np.mod(np.concatenate([node_a, mk_a, mk_a]), TWO_PI)
    item = np.concatenate([np.arange(len(node_c)), np.full(2 * len(mk_c), -1)])
    order = np.lexsort((ang, grp))
    grp, ang, item = grp[order], ang[order], item[order]
    N = len(grp)
    if N == 0:
        e = np.zeros(0, int)
        return e, e, np.zeros(0)
    # the next item in the group, cyclically
    starts = np.r_[0, np.nonzero(np.diff(grp))[0] + 1]
    ends = np.r_[starts[1:], N]
    size = np.repeat(ends - starts, ends - starts)
    first_of = np.repeat(starts, ends - starts)
    pos = np.arange(N)
    nxt = np.where(pos + 1 < first_of + size, pos + 1, first_of)
    ccw = (grp % 2) == 1
    # CCW: item → next (up in angle); CW: next → item (down in angle)
    u = np.where(ccw, item, item[nxt])
    v = np.where(ccw, item[nxt], item)
    sweep = np.mod(ang[nxt] - ang, TWO_PI)
    keep = (u >= 0) & (v >= 0) & (size > 1)
    return u[keep], v[keep], sweep[keep]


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
