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

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import InfeasibleError
from .geometry import (
    CLEARANCE_TOL_M,
    Arc,
    Line,
    Segment,
    Vec2,
    arc_step_count,
    consecutive_arcs,
    directed_tangents,
    segments_clear,
)
from .scenario import PlannerSettings, Radar, Sam
from .threat import radar_exposure_arcs, radar_exposure_lines, sam_threat_arcs

_MIN_PIECE_M = 1e-9  # pieces shorter than this are dropped from the returned segments
_CACHE_SIZE = 64  # start/goal leg sets kept per graph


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


def turning_waypoints(
    segments: Sequence[Segment], turn_step_rad: float, *, clear_of: Sequence[Zone] = ()
) -> tuple[Vec2, ...]:
    """Start, the turning-step points of every arc on its circumscribed polygon, the goal.

    Each arc is cut into ceil(sweep/step) equal steps; the step points are the vertices of the
    polygon circumscribed about the arc (radius r/cos(θ/2)), so the polyline through them lies
    on the tangent legs and outside the arc's circle, and turns by ≤ step at every point. The
    polygon bulges out by up to r·(1/cos(θ/2) − 1): where an arc passes another safe circle
    closer than that, the polyline could clip it, so with ``clear_of`` the steps of the arcs
    next to any polyline piece entering one of those zones' safe circles are halved (up to 12
    times) until the polyline keeps out of them (to 1 mm).
    """
    if not segments:
        return ()
    steps = [
        arc_step_count(s.sweep_rad, turn_step_rad) if isinstance(s, Arc) else 0 for s in segments
    ]
    pts, owner = _polyline(segments, steps)
    if not clear_of or not _may_clip(segments, steps, clear_of):
        return pts
    centers = np.array([z.center_m for z in clear_of], float)
    radii = np.array([z.safe_radius_m for z in clear_of], float)
    for _ in range(12):
        p = np.array(pts)
        bad = np.nonzero(~segments_clear(p[:-1], p[1:], centers, radii, tol_m=1e-3))[0]
        if not len(bad):
            break
        for k in {owner[b] for b in bad} | {owner[b + 1] for b in bad}:
            if k >= 0:
                steps[k] *= 2
        pts, owner = _polyline(segments, steps)
    return pts


def _may_clip(segments: Sequence[Segment], steps: Sequence[int], zones: Sequence[Zone]) -> bool:
    """False when no polygon can reach another safe circle: every piece added to the path lies
    within r/cos(θ/2) of its arc's centre (the end pieces run on the legs, clear up to the
    contact points), so a zone further than that plus its radius is out of reach."""
    for seg, n in zip(segments, steps, strict=True):
        if isinstance(seg, Arc):
            reach = seg.radius_m / math.cos(seg.sweep_rad / n / 2)
            cx, cy = seg.center_m
            for z in zones:
                d = math.hypot(z.center_m[0] - cx, z.center_m[1] - cy)
                if d < reach + z.safe_radius_m and not (d == 0 and z.safe_radius_m <= seg.radius_m):
                    return True
    return False


def _polyline(
    segments: Sequence[Segment], steps: Sequence[int]
) -> tuple[tuple[Vec2, ...], list[int]]:
    """The waypoints with ``steps[i]`` equal steps on arc i, and the segment each belongs to
    (−1 for the start and the goal)."""
    pts: list[Vec2] = [segments[0].start_m]
    owner = [-1]
    for k, seg in enumerate(segments):
        if isinstance(seg, Arc):  # as geometry.circumscribed_vertices, in plain floats (fast)
            n = steps[k]
            theta = seg.sweep_rad / n
            rv = seg.radius_m / math.cos(theta / 2)
            cx, cy = seg.center_m
            for i in range(n):
                a = seg.start_angle_rad + seg.sign * theta * (i + 0.5)
                pts.append((cx + rv * math.cos(a), cy + rv * math.sin(a)))
                owner.append(k)
    pts.append(segments[-1].end_m)
    owner.append(-1)
    return tuple(pts), owner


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
        self._cache: dict[tuple[object, ...], Any] = {}  # start and goal legs of recent queries

    def _remember(self, key: tuple[object, ...], value: Any) -> None:
        """Keep the legs of the last few starts and goals (a mission asks for every vehicle ×
        target pair, each start and each goal many times)."""
        if len(self._cache) >= _CACHE_SIZE:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = value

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
        u, v, sw = consecutive_arcs(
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

    def prepare(self, queries: Sequence[tuple[Vec2, float | None, Sequence[Vec2]]]) -> None:
        """Get ready for several ``shortest_each`` calls, each (start, start course, goals):
        their start and goal legs are made in one vectorised pass and kept for those calls
        (which return exactly what they would without it; this only saves time)."""
        from .planner_legs import prepare  # imports this module: import it when first used

        prepare(
            self,
            [
                ((float(s[0]), float(s[1])), c, [(float(x[0]), float(x[1])) for x in gs])
                for s, c, gs in queries
            ],
        )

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
        if len(self.zones):  # one vectorised test first: which points lie in some circle
            pts = np.array([start, *goals], float)
            d = np.hypot(pts[:, None, 0] - self.centers[:, 0], pts[:, None, 1] - self.centers[:, 1])
            inside = np.any(d < self.radii - 1e-7, axis=1).tolist()
        else:
            inside = [False] * (1 + len(goals))
        where = self._zone_containing(start) if inside[0] else None
        if where:
            err = NoPathError(f"the start {start[0]:.1f}, {start[1]:.1f} lies {where}")
            return tuple(err for _ in goals)
        out: list[Path | NoPathError | None] = [None] * len(goals)
        ok = []
        for n, goal in enumerate(goals):
            where = self._zone_containing(goal) if inside[1 + n] else None
            if where:
                out[n] = NoPathError(f"the goal {goal[0]:.1f}, {goal[1]:.1f} lies {where}")
            elif math.dist(start, goal) < _MIN_PIECE_M:  # already there
                out[n] = Path((Line(start, goal),), (start, goal), 0.0, 0.0, 0.0, 0.0)
            else:
                ok.append(n)
        if ok:
            from .planner_query import Query  # imports this module: import it when first used

            q = Query(self, start, [goals[n] for n in ok], start_course_rad)
            for n, res in zip(ok, q.solve(max_length_m), strict=True):
                out[n] = res
        return tuple(x for x in out if x is not None)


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
    "turning_waypoints",
    "zones_for",
]
