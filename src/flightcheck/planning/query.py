"""One query of a tangent graph: a start (point or Dubins start circles) and its goals. Adds
the start and goal legs and the arcs they split to the field's base graph (``field.BaseGraph``),
searches it (``search``) and turns the cheapest routes into ``paths.Path`` records.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..geometry import Arc, Line, Segment, Turn, Vec2, consecutive_arcs
from .field import BaseGraph, Field
from .legs import GoalLegs, LegCache, Legs, goal_legs, legs_to, start_terminals
from .paths import MIN_PIECE_M, NoPathError, Path, turning_waypoints, weighted_cost
from .search import cheapest_routes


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


class _Layout(NamedTuple):
    """Where each block of circle nodes begins (bitangent departures, bitangent arrivals,
    start-leg arrivals, goal-leg departures), and which start legs end on a circle."""

    bt_dep: int
    bt_arr: int
    st_arr: int
    gl_dep: int
    st_circ: np.ndarray


class _Arcs(NamedTuple):
    """The query's arc edges (rows): from and to node, length, radar exposure, SAM threat."""

    u: np.ndarray
    v: np.ndarray
    length: np.ndarray
    radar: np.ndarray
    sam: np.ndarray


class Query:
    """One start and its goals in a field: adds the start and goal legs (kept in ``cache``) and
    the arcs to the field's ``base`` graph, then searches.

    Node numbering: 0 a virtual source, 1..G the goals, then the start nodes (the start point,
    or the two Dubins start circles), then the contact points on circles."""

    def __init__(
        self,
        field: Field,
        base: BaseGraph,
        cache: LegCache,
        start: Vec2,
        goals: Sequence[Vec2],
        start_course_rad: float | None,
    ) -> None:
        self.field, self.base, self.cache = field, base, cache
        self.start, self.goals = start, tuple(goals)
        self.notes: list[list[str]] = [[] for _ in goals]
        self.dubins = start_course_rad is not None and field.min_turn_radius_m > 0
        self.course = start_course_rad
        self._build()

    def _build(self) -> None:
        # start circles (Dubins) or the start point: terminals with radius, orientation
        self.terms = start_terminals(self.field, self.start, self.course if self.dubins else None)
        if self.dubins:
            self._note_goals_in_start_circles()
        self.start_legs = self._start_legs()
        self.goal_legs = self._goal_legs()
        layout = self._nodes()
        self.edges = self._edges(layout, self._arcs(layout.bt_dep))

    def _note_goals_in_start_circles(self) -> None:
        g_pts = np.array(self.goals, float).reshape(len(self.goals), 2)
        for k, side in enumerate(("left", "right")):
            inside = np.hypot(*(g_pts - self.terms.center[k]).T) < self.field.min_turn_radius_m
            for n in np.nonzero(inside)[0]:
                self.notes[n].append(f"the goal lies inside the {side} start turn circle")

    def _start_legs(self) -> Legs:
        """Legs leaving the start to every live circle (both directions; target code t: circle
        t // 2, cached per start) and to every goal (target code 2·nl + goal index)."""
        cache = self.cache
        key = (self.start, self.course if self.dubins else None)
        to_circles = cache.get(("start", key))
        to_goals = cache.get(("start-goals", key, self.goals))
        if to_circles is None or to_goals is None:
            ((circ, to_goals),) = legs_to(self.field, [self.terms], self.goals, to_circles is None)
            if circ is not None:
                to_circles = circ
                cache.remember(("start", key), circ)
        assert to_circles is not None
        return Legs(*(np.concatenate([a, b]) for a, b in zip(to_circles, to_goals, strict=True)))

    def _goal_legs(self) -> GoalLegs:
        """Legs into each goal from every live circle (both directions), cached per goal and,
        joined in this query's order, per goal list (a mission asks for one list many times)."""
        cache = self.cache
        gl = cache.get(("goal-list", self.goals))
        if gl is not None:
            return gl
        legs_of: dict[Vec2, GoalLegs | None] = {
            x: cache.get(("goal", x)) for x in dict.fromkeys(self.goals)
        }
        missing = [x for x, legs in legs_of.items() if legs is None]
        for x, made in zip(missing, goal_legs(self.field, missing) if missing else [], strict=True):
            legs_of[x] = made
            cache.remember(("goal", x), made)
        parts = []
        for gi, goal in enumerate(self.goals):
            one = legs_of[goal]
            assert one is not None
            parts.append(one._replace(goal=np.full(len(one.circle), gi)))
        gl = GoalLegs(*(np.concatenate(cols) for cols in zip(*parts, strict=True)))
        cache.remember(("goal-list", self.goals), gl)
        return gl

    def _nodes(self) -> _Layout:
        """The circle nodes (``node_c``, ``node_s``, ``node_a``: circle, turn, polar angle):
        bitangent departures and arrivals, start-leg arrivals, goal-leg departures, in blocks."""
        bt, st, gl = self.base.bitangents, self.start_legs, self.goal_legs
        live = self.field.live_circles
        E = len(bt.length_m)
        st_circ = np.nonzero(st.target_code < 2 * len(live))[0]
        bt_dep = 1 + len(self.goals) + len(self.terms.sign)
        layout = _Layout(bt_dep, bt_dep + E, bt_dep + 2 * E, bt_dep + 2 * E + len(st_circ), st_circ)
        self.n_nodes = n_nodes = layout.gl_dep + len(gl.circle)
        node_c = np.full(n_nodes, -1, int)
        node_s = np.zeros(n_nodes)
        node_a = np.zeros(n_nodes)
        for lo, hi, circle, turn, angle in (
            (layout.bt_dep, layout.bt_arr, bt.from_circle, bt.from_turn, bt.from_angle_rad),
            (layout.bt_arr, layout.st_arr, bt.to_circle, bt.to_turn, bt.to_angle_rad),
            (
                layout.st_arr,
                layout.gl_dep,
                live[st.target_code[st_circ] // 2],
                st.arrival_turn[st_circ],
                st.arrival_angle_rad[st_circ],
            ),
            (layout.gl_dep, n_nodes, gl.circle, gl.departure_turn, gl.departure_angle_rad),
        ):
            node_c[lo:hi], node_s[lo:hi], node_a[lo:hi] = circle, turn, angle
        self.node_c, self.node_s, self.node_a = node_c, node_s, node_a
        return layout

    def _arcs(self, first: int) -> _Arcs:
        """Arcs between consecutive nodes of one circle and direction, unless a marker lies
        between; those between two bitangent nodes that no start/goal node splits take their
        cost from the base graph, the others are costed here."""
        node_c, node_s, node_a = self.node_c, self.node_s, self.node_a
        markers = self.base.overlap_markers
        lu, lv, arc_sw = consecutive_arcs(
            node_c[first:], node_s[first:], node_a[first:], markers.circle, markers.angle_rad
        )
        arc_u, arc_v = lu + first, lv + first
        self.arc_u, self.arc_sw = arc_u, arc_sw
        nb = 2 * len(self.base.bitangents.length_m)
        known = (lu < nb) & (lv < nb)
        base = self.base.base_arcs
        known[known] = base.next_node[lu[known]] == lv[known]
        arc_len = np.zeros(len(lu))
        arc_radar = np.zeros(len(lu))
        arc_sam = np.zeros(len(lu))
        arc_len[known] = base.length_m[lu[known]]
        arc_radar[known] = base.radar_exposure[lu[known]]
        arc_sam[known] = base.sam_threat[lu[known]]
        new = np.nonzero(~known)[0]
        nl_, nr_, ns_ = self.field.arc_costs(
            node_c[arc_u[new]], node_s[arc_u[new]], node_a[arc_u[new]], arc_sw[new]
        )
        arc_len[new], arc_radar[new], arc_sam[new] = nl_, nr_, ns_
        return _Arcs(arc_u, arc_v, arc_len, arc_radar, arc_sam)

    def _edges(self, layout: _Layout, arcs: _Arcs) -> _Edges:
        """Every edge of the query's graph, by kind: source → start terminals, bitangents,
        start legs (to a circle node or a goal node), goal legs, arcs."""
        bt, st, gl = self.base.bitangents, self.start_legs, self.goal_legs
        G, ns = len(self.goals), len(self.terms.sign)
        # a start leg ends at its goal's node, or, if it joins a circle, at its arrival node
        st_v = 1 + st.target_code - 2 * len(self.field.live_circles)
        st_v[layout.st_circ] = layout.st_arr + np.arange(len(layout.st_circ))
        z = np.zeros
        n_bt, n_st, n_gl, n_arc = len(bt.length_m), len(st.target_code), len(gl.circle), len(arcs.u)
        return _Edges(
            u=np.concatenate(
                [
                    np.zeros(ns, int),
                    layout.bt_dep + np.arange(n_bt),
                    1 + G + st.terminal,
                    layout.gl_dep + np.arange(n_gl),
                    arcs.u,
                ]
            ),
            v=np.concatenate(
                [1 + G + np.arange(ns), layout.bt_arr + np.arange(n_bt), st_v, 1 + gl.goal, arcs.v]
            ),
            length=np.concatenate([z(ns), bt.length_m, st.length_m, gl.length_m, arcs.length]),
            radar=np.concatenate(
                [z(ns), bt.radar_exposure, st.radar_exposure, gl.radar_exposure, arcs.radar]
            ),
            sam=np.concatenate([z(ns + n_bt + n_st + n_gl), arcs.sam]),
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
        notes = list(self.notes[n])
        f = self.field
        grown = [z.sam_id for z, r in zip(f.zones, f.radii, strict=True) if r > z.safe_radius_m]
        if grown:
            notes.append(
                f"{len(grown)} safe circle(s) enlarged to the minimum turn radius "
                f"{f.min_turn_radius_m:.0f} m: "
                + ", ".join(f'"{i}"' for i in grown[:5])
                + (", …" if len(grown) > 5 else "")
            )
        if notes:
            why += " (" + "; ".join(notes) + ")"
        return why

    def solve(self, max_length_m: float) -> list[Path | NoPathError]:
        k, e = self.field.threat_weight, self.edges
        cost = weighted_cost(k, e.radar + e.sam, e.length)
        if k == 1.0:  # length has no weight: among equally threatening paths take the shortest
            cost = cost + 1e-9 * e.length
        # an edge over a radar (infinite exposure) is no candidate unless threat has no weight
        use = np.nonzero(np.isfinite(cost))[0]
        routes = cheapest_routes(
            e.u[use],
            e.v[use],
            cost[use],
            e.length[use],
            n_nodes=self.n_nodes,
            source=0,
            targets=range(1, 1 + len(self.goals)),
            max_length=max_length_m,
        )
        found = [k for k, route in enumerate(routes) if route.edges is not None]
        made = self._paths([use[list(routes[k].edges or ())] for k in found], found)
        out: list[Path | NoPathError] = []
        for k, route in enumerate(routes):
            if route.edges is not None:
                out.append(made[k])
            elif route.reason == "unreachable":
                out.append(NoPathError(self._reason(k)))
            elif route.reason == "beyond range":
                out.append(
                    NoPathError(
                        f"the goal is beyond the airframe's range: the shortest clear path is "
                        f"{route.shortest_length:.0f} m, the range {max_length_m:.0f} m"
                    )
                )
            else:
                out.append(
                    NoPathError("the range-constrained path search exceeded its label budget")
                )
        return out

    def _paths(self, routes: list[np.ndarray], goals: list[int]) -> dict[int, Path]:
        """The ``Path`` of each route (edge ids), to goal index ``goals[n]``; what the pieces
        need is gathered for all routes at once, per kind, as Python floats."""
        f, e = self.field, self.edges
        ids = np.concatenate(routes) if routes else np.zeros(0, int)
        kinds, refs = e.kind[ids], e.ref[ids]
        r0, r1, r2, r4 = (refs[kinds == k] for k in (0, 1, 2, 4))
        bt, st, gl = self.base.bitangents, self.start_legs, self.goal_legs
        lines = iter(zip(bt.start_m[r0].tolist(), bt.end_m[r0].tolist(), strict=True))
        goal_lines = iter(zip(gl.start_m[r4].tolist(), gl.end_m[r4].tolist(), strict=True))
        au = self.arc_u[r1]
        ac = self.node_c[au]
        arc_cols = (f.centers[ac], f.radii[ac], self.node_a[au], self.arc_sw[r1], self.node_s[au])
        arcs = iter(zip(*(c.tolist() for c in arc_cols), strict=True))
        sk = st.terminal[r2]
        tm = self.terms
        start_cols = [tm.center[sk], tm.r[sk], tm.a0[sk], st.turn_sweep_rad[r2]]
        start_cols += [tm.sign[sk], st.start_m[r2], st.end_m[r2]]
        starts = iter(zip(*(c.tolist() for c in start_cols), strict=True))
        kind_l, radar_l, sam_l = kinds.tolist(), e.radar[ids].tolist(), e.sam[ids].tolist()
        out: dict[int, Path] = {}
        at = 0
        for route, goal in zip(routes, goals, strict=True):
            w = slice(at, at + len(route))
            at += len(route)
            pieces = (lines, goal_lines, arcs, starts)
            out[goal] = self._path(goal, kind_l[w], radar_l[w], sam_l[w], *pieces)
        return out

    def _path(
        self,
        goal: int,
        kinds: list[int],
        radar_l: list[float],
        sam_l: list[float],
        lines: Iterator[tuple[list[float], list[float]]],
        goal_lines: Iterator[tuple[list[float], list[float]]],
        arcs: Iterator[tuple[Any, ...]],
        starts: Iterator[tuple[Any, ...]],
    ) -> Path:
        """One path from its edges' kinds (in order), taking each piece's data from the
        iterators of its kind."""
        f = self.field
        segs: list[Segment] = []

        def add_arc(center: Vec2, r: float, a0: float, sweep: float, sign: float) -> None:
            if r * sweep < MIN_PIECE_M:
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

        def add_line(p: list[float], q: list[float]) -> None:
            if math.hypot(q[0] - p[0], q[1] - p[1]) >= MIN_PIECE_M:
                segs.append(Line((p[0], p[1]), (q[0], q[1])))

        for kind in kinds:
            if kind == 0:
                add_line(*next(lines))
            elif kind == 1:
                cc, r, a0, sweep, sign = next(arcs)
                add_arc((cc[0], cc[1]), r, a0, sweep, sign)
            elif kind == 2:
                cc, r, a0, sweep, sign, p1, p2 = next(starts)
                add_arc((cc[0], cc[1]), r, a0, sweep, sign)
                add_line(p1, p2)
            elif kind == 4:
                add_line(*next(goal_lines))
        if not segs:
            segs.append(Line(self.start, self.goals[goal]))
        length = math.fsum(s.length_m for s in segs)
        radar = math.fsum(radar_l)
        sam = math.fsum(sam_l)
        kw = f.threat_weight
        return Path(
            segments=tuple(segs),
            waypoints_m=turning_waypoints(segs, f.turn_step_rad, clear_of=f.zones),
            length_m=length,
            radar_threat=radar,
            sam_threat=sam,
            cost=float(weighted_cost(kw, np.array(radar + sam), np.array(length))),
        )
