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
from typing import NamedTuple

import numpy as np

from ..geometry import (
    CLEARANCE_TOL_M,
    Line,
    Vec2,
    consecutive_arcs,
    segments_clear,
)
from ..scenario.model import PlannerSettings, Radar
from .budget import check_field
from .budget import memory_budget_bytes as memory_budget
from .field import clear_bitangents, live_circles, overlap_markers
from .legs import LegCache, prepare_legs
from .paths import MIN_PIECE_M, NoPathError, Path, Zone
from .query import Query
from .threat import radar_exposure_arcs, radar_exposure_lines, sam_threat_arcs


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


class TangentGraph:
    """The tangent graph of one field of safe circles and radars, built once, queried many times.

    ``min_turn_radius_m``: contact circles smaller than this are enlarged (concentric) to it and
    become the obstacle for their zone; a ``start_course_rad`` makes the path begin with a turn
    of this radius (Dubins-style). A field whose graph could take more than
    ``memory_budget_bytes`` (default: ``budget.memory_budget_bytes()``) is refused before it is
    built (``budget.FieldTooLarge``); ``bound_bytes`` is that bound for the graph accepted.
    """

    def __init__(
        self,
        zones: Sequence[Zone],
        radars: Sequence[Radar],
        settings: PlannerSettings,
        *,
        min_turn_radius_m: float,
        memory_budget_bytes: int | None = None,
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
        self.live_circles = live_circles(self.centers, self.radii)  # not inside another
        budget = memory_budget_bytes if memory_budget_bytes is not None else memory_budget()
        check_field(n, len(self.live_circles), 0, budget)  # before the markers are made
        self.overlap_markers = OverlapMarkers(
            *overlap_markers(self.centers, self.radii, self.live_circles)
        )
        n_markers = len(self.overlap_markers.circle)
        self.bound_bytes = check_field(n, len(self.live_circles), n_markers, budget)
        self.bitangents = self._bitangents()
        self.base_arcs = self._base_arcs()
        self.leg_cache = LegCache()  # start and goal legs of recent queries

    # --- field-level precomputation ---------------------------------------------------------
    def _bitangents(self) -> Bitangents:
        t = clear_bitangents(self.centers, self.radii, self.live_circles, self.clear_segments)
        p1, p2 = t.p1_m, t.p2_m
        radar = radar_exposure_lines(
            p1, p2, self.radar_pos, self.radar_range, model=self.settings.threat_model
        )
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

    def arc_costs(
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

    def _base_arcs(self) -> BaseArcs:
        """Arcs between bitangent ends alone, with their costs; a query reuses every one that
        none of its start/goal contact points splits."""
        bt, mk = self.bitangents, self.overlap_markers
        node_c = np.concatenate([bt.from_circle, bt.to_circle])
        node_s = np.concatenate([bt.from_turn, bt.to_turn])
        node_a = np.concatenate([bt.from_angle_rad, bt.to_angle_rad])
        u, v, sw = consecutive_arcs(node_c, node_s, node_a, mk.circle, mk.angle_rad)
        n = len(node_c)
        arcs = BaseArcs(np.full(n, -1, int), np.zeros(n), np.zeros(n), np.zeros(n))
        arcs.next_node[u] = v
        ln, rad, sam = self.arc_costs(node_c[u], node_s[u], node_a[u], sw)
        arcs.length_m[u], arcs.radar_exposure[u], arcs.sam_threat[u] = ln, rad, sam
        return arcs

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
        prepare_legs(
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
            elif math.dist(start, goal) < MIN_PIECE_M:  # already there
                out[n] = Path((Line(start, goal),), (start, goal), 0.0, 0.0, 0.0, 0.0)
            else:
                ok.append(n)
        if ok:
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
