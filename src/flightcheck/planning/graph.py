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

import numpy as np

from ..geometry import Line, Vec2
from ..scenario.model import PlannerSettings, Radar
from .budget import check_field
from .budget import memory_budget_bytes as memory_budget
from .field import (
    BaseGraph,
    Field,
    field_base_arcs,
    field_bitangents,
    field_overlap_markers,
)
from .legs import LegCache, prepare_legs
from .paths import MIN_PIECE_M, NoPathError, Path, Zone
from .query import Query


class TangentGraph:
    """The tangent graph of one field of safe circles and radars, built once, queried many times.

    ``min_turn_radius_m``: contact circles smaller than this are enlarged (concentric) to it and
    become the obstacle for their zone; a ``start_course_rad`` makes the path begin with a turn
    of this radius (Dubins-style). A field whose graph could take more than
    ``memory_budget_bytes`` (default: ``budget.memory_budget_bytes()``) is refused before it is
    built (``budget.FieldTooLarge``); ``bound_bytes`` is that bound for the graph accepted.
    What a query reads is public: the ``field``, its ``base`` graph and the ``leg_cache``.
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
        self.field = f = Field.of(zones, radars, settings, min_turn_radius_m)
        n, n_live = len(f.zones), len(f.live_circles)
        budget = memory_budget_bytes if memory_budget_bytes is not None else memory_budget()
        check_field(n, n_live, 0, budget)  # before the markers are made
        markers = field_overlap_markers(f)
        self.bound_bytes = check_field(n, n_live, len(markers.circle), budget)
        bitangents = field_bitangents(f)
        self.base = BaseGraph(bitangents, markers, field_base_arcs(f, bitangents, markers))
        self.leg_cache = LegCache()  # start and goal legs of recent queries

    def _zone_containing(self, x: Vec2) -> str | None:
        f = self.field
        if not len(f.zones):
            return None
        d = np.hypot(f.centers[:, 0] - x[0], f.centers[:, 1] - x[1])
        for i in np.argsort(d - f.radii):
            if d[i] < f.radii[i] - 1e-7:
                z = f.zones[i]
                if d[i] < z.safe_radius_m - 1e-7:
                    return f'inside the safe circle of SAM "{z.sam_id}"'
                return (
                    f'within {f.radii[i]:.0f} m of SAM "{z.sam_id}": its safe circle enlarged '
                    "to the minimum turn radius"
                )
        return None

    def query(self, start: Vec2, goals: Sequence[Vec2], start_course_rad: float | None) -> Query:
        """One query of this graph (a start, its course or None, its goals), built, unsolved."""
        return Query(self.field, self.base, self.leg_cache, start, goals, start_course_rad)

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
            self.field,
            self.leg_cache,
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
        f = self.field
        start = (float(start_m[0]), float(start_m[1]))
        goals = [(float(x[0]), float(x[1])) for x in goals_m]
        if len(f.zones):  # one vectorised test first: which points lie in some circle
            pts = np.array([start, *goals], float)
            d = np.hypot(pts[:, None, 0] - f.centers[:, 0], pts[:, None, 1] - f.centers[:, 1])
            inside = np.any(d < f.radii - 1e-7, axis=1).tolist()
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
            q = self.query(start, [goals[n] for n in ok], start_course_rad)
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
