"""One query of a ``planner.TangentGraph``: a start (point or Dubins start circles) and its
goals. Adds the start and goal legs and the arcs they split to the field's graph, searches it
(``graph_search``) and turns the cheapest routes into ``planner.Path`` records.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .geometry import (
    Arc,
    Line,
    Segment,
    Turn,
    Vec2,
    arcs_clear,
    consecutive_arcs,
    directed_tangents,
)
from .graph_search import cheapest_routes
from .planner import NoPathError, Path, turning_waypoints
from .threat import radar_exposure_arcs, radar_exposure_lines

if TYPE_CHECKING:
    from .planner import TangentGraph

TWO_PI = 2 * math.pi


def weighted_cost(k: float, threat: np.ndarray, length: np.ndarray) -> np.ndarray:
    """k·threat + (1 − k)·length (eq. 50, sign fixed); with k = 0 exactly the length, even where
    the threat is infinite (a radar on the path), and k = 1 exactly the threat."""
    if k == 0.0:
        return np.asarray(length, float).copy()
    if k == 1.0:
        return np.asarray(threat, float).copy()
    return k * threat + (1 - k) * length


_MIN_PIECE_M = 1e-9  # pieces shorter than this are dropped from the returned segments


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


class _Legs(NamedTuple):
    """Legs leaving the start (rows): terminal, target code, arrival direction and angle,
    end points, start-turn sweep, length (turn + leg) and radar exposure."""

    sc: np.ndarray
    tgt: np.ndarray
    s2: np.ndarray
    a2: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    sweep: np.ndarray
    length: np.ndarray
    radar: np.ndarray


class _GoalLegs(NamedTuple):
    """Legs into goals (rows): goal index, circle, direction and angle of departure, end
    points, length and radar exposure."""

    goal: np.ndarray
    c1: np.ndarray
    s1: np.ndarray
    a1: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    length: np.ndarray
    radar: np.ndarray


class Query:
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

        # legs leaving the start to every live circle (both directions; target code t: circle
        # t // 2, cached per start) and to every goal (target code 2·nl + goal index)
        key = (self.start, self.course if self.dubins else None)
        to_circles = g._cache.get(("start", key))
        goal_codes = 2 * nl + np.arange(G)
        if to_circles is None:  # circles and goals in one call, rows: circles first, as cached
            codes = np.arange(2 * nl)
            both = self._start_legs(
                np.concatenate([codes, goal_codes]),
                np.concatenate([cl[codes // 2], g_pts]),
                np.concatenate([rl[codes // 2], np.zeros(G)]),
                np.concatenate([np.where(codes % 2 == 0, 1.0, -1.0), np.ones(G)]),
            )
            order = np.argsort(both.tgt >= 2 * nl, kind="stable")
            st = _Legs(*(col[order] for col in both))
            n_circ = int(np.count_nonzero(both.tgt < 2 * nl))
            g._remember(("start", key), _Legs(*(col[:n_circ] for col in st)))
        else:
            to_goals = self._start_legs(goal_codes, g_pts, np.zeros(G), np.ones(G))
            st = _Legs(*(np.concatenate([a, b]) for a, b in zip(to_circles, to_goals, strict=True)))
        self.st_sc, self.st_tgt, self.st_s2, self.st_a2 = st.sc, st.tgt, st.s2, st.a2
        self.st_p1, self.st_p2, self.st_sweep = st.p1, st.p2, st.sweep
        st_len, st_radar = st.length, st.radar

        # legs into each goal from every live circle (both directions), cached per goal
        parts = []
        for gi, goal in enumerate(self.goals):
            legs = g._cache.get(("goal", goal))
            if legs is None:
                legs = self._goal_legs(np.array(goal, float))
                g._remember(("goal", goal), legs)
            parts.append(legs._replace(goal=np.full(len(legs.c1), gi)))
        gl = _GoalLegs(*(np.concatenate(cols) for cols in zip(*parts, strict=True)))
        self.gl_goal, self.gl_c1, self.gl_s1, self.gl_a1 = gl.goal, gl.c1, gl.s1, gl.a1
        self.gl_p1, self.gl_p2 = gl.p1, gl.p2
        gl_len, gl_radar = gl.length, gl.radar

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
        lu, lv, arc_sw = consecutive_arcs(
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
            length=np.concatenate([z(ns), g._bt_len, st_len, gl_len, arc_len]),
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

    def _start_legs(
        self, codes: np.ndarray, c2: np.ndarray, r2: np.ndarray, s2: np.ndarray
    ) -> _Legs:
        """Clear legs from every start terminal to targets (circles or goals), with the start
        turn (Dubins) before each: geometry, length and radar exposure."""
        g = self.g
        live = g._live
        cl, rl = g.centers[live], g.radii[live]
        ns, nt = len(self.sc_sign), len(codes)
        si = np.repeat(np.arange(ns), nt)
        tgt = np.tile(codes, ns)
        c2, r2, s2 = np.tile(c2, (ns, 1)), np.tile(r2, ns), np.tile(s2, ns)
        ts = directed_tangents(self.sc_center[si], self.sc_r[si], self.sc_sign[si], c2, r2, s2)
        ok = ts.valid.copy()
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
        ok[idx] = g._clear_segments(ts.p1_m[idx], ts.p2_m[idx])
        k = np.nonzero(ok)[0]
        si, sweep = si[k], sweep[k]
        model = g.settings.threat_model
        radar = radar_exposure_lines(
            ts.p1_m[k], ts.p2_m[k], g.radar_pos, g.radar_range, model=model
        )
        if self.dubins:
            radar = radar + radar_exposure_arcs(
                self.sc_center[si],
                self.sc_r[si],
                self.sc_a0[si],
                sweep,
                self.sc_sign[si],
                g.radar_pos,
                g.radar_range,
                model=model,
                turn_step_rad=g.turn_step_rad,
            )
        return _Legs(
            sc=si,
            tgt=tgt[k],
            s2=s2[k],
            a2=ts.angle2_rad[k],
            p1=ts.p1_m[k],
            p2=ts.p2_m[k],
            sweep=sweep,
            length=ts.length_m[k] + self.sc_r[si] * sweep,
            radar=radar,
        )

    def _goal_legs(self, goal: np.ndarray) -> _GoalLegs:
        """Clear legs from every live circle (both directions) into one goal."""
        g = self.g
        live = g._live
        nl = len(live)
        gi = np.repeat(np.arange(nl), 2)
        gs1 = np.tile([1.0, -1.0], nl)
        tg = directed_tangents(
            g.centers[live][gi], g.radii[live][gi], gs1, goal[None, :], np.zeros(1), np.ones(1)
        )
        ok = tg.valid.copy()
        idx = np.nonzero(ok)[0]
        ok[idx] = g._clear_segments(tg.p1_m[idx], tg.p2_m[idx])
        k = np.nonzero(ok)[0]
        return _GoalLegs(
            goal=np.zeros(len(k), int),
            c1=live[gi[k]],
            s1=gs1[k],
            a1=tg.angle1_rad[k],
            p1=tg.p1_m[k],
            p2=tg.p2_m[k],
            length=tg.length_m[k],
            radar=radar_exposure_lines(
                tg.p1_m[k],
                tg.p2_m[k],
                g.radar_pos,
                g.radar_range,
                model=g.settings.threat_model,
            ),
        )

    def _reason(self, n: int) -> str:
        why = "no path from start to goal stays clear of the safe circles"
        notes = list(self.notes[n])
        g = self.g
        grown = [z.sam_id for z, r in zip(g.zones, g.radii, strict=True) if r > z.safe_radius_m]
        if grown:
            notes.append(
                f"{len(grown)} safe circle(s) enlarged to the minimum turn radius "
                f"{g.min_turn_radius_m:.0f} m: "
                + ", ".join(f'"{i}"' for i in grown[:5])
                + (", …" if len(grown) > 5 else "")
            )
        if notes:
            why += " (" + "; ".join(notes) + ")"
        return why

    def solve(self, max_length_m: float) -> list[Path | NoPathError]:
        g, e = self.g, self.edges
        cost = weighted_cost(g.k, e.radar + e.sam, e.length)
        if g.k == 1.0:  # length has no weight: among equally threatening paths take the shortest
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
        out: list[Path | NoPathError] = []
        for k, route in enumerate(routes):
            if route.edges is not None:
                out.append(self._path([int(use[i]) for i in route.edges], k))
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
            waypoints_m=turning_waypoints(segs, g.turn_step_rad, clear_of=g.zones),
            length_m=length,
            radar_threat=radar,
            sam_threat=sam,
            cost=float(weighted_cost(kw, np.array(radar + sam), np.array(length))),
        )
