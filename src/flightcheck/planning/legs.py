"""Start and goal legs of tangent-graph queries in a ``field.Field``: the clear directed
tangents from a start (its point, or its two Dubins start turn circles) to every circle and
goal, and from every circle into a goal, with their lengths and radar exposure. Vectorised over
several starts or goals at once (``prepare_legs``: a mission's vehicles), each start's and
goal's legs in the row order of one made alone, so the result does not depend on the batching.
``LegCache`` keeps the legs of a graph's recent starts and goals.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ..geometry import Vec2, arcs_clear, directed_tangents
from .field import Field


class LegCache:
    """The legs of a graph's last ``capacity`` starts and goals (a mission asks for every
    vehicle × target pair, each start and each goal many times); the oldest entry goes first."""

    def __init__(self, capacity: int = 64) -> None:
        self.capacity = capacity
        self._items: dict[tuple[object, ...], Any] = {}

    def get(self, key: tuple[object, ...]) -> Any:
        return self._items.get(key)

    def __contains__(self, key: tuple[object, ...]) -> bool:
        return key in self._items

    def remember(self, key: tuple[object, ...], value: Any) -> None:
        if len(self._items) >= self.capacity:
            self._items.pop(next(iter(self._items)))
        self._items[key] = value


class Legs(NamedTuple):
    """Legs leaving the start (rows): the start terminal they leave, the target they join (code
    t < 2·live circles: circle t // 2; else a goal), their arrival turn (+1 left, −1 right) and
    polar angle on a circle, straight-piece end points, start-turn sweep, length (turn + leg)
    and radar exposure."""

    terminal: np.ndarray
    target_code: np.ndarray
    arrival_turn: np.ndarray
    arrival_angle_rad: np.ndarray
    start_m: np.ndarray
    end_m: np.ndarray
    turn_sweep_rad: np.ndarray
    length_m: np.ndarray
    radar_exposure: np.ndarray


class GoalLegs(NamedTuple):
    """Legs into goals (rows): goal index, the circle they leave, its departure turn (+1 left,
    −1 right) and polar angle, end points, length and radar exposure."""

    goal: np.ndarray
    circle: np.ndarray
    departure_turn: np.ndarray
    departure_angle_rad: np.ndarray
    start_m: np.ndarray
    end_m: np.ndarray
    length_m: np.ndarray
    radar_exposure: np.ndarray


class Terminals(NamedTuple):
    """Where legs leave a start: the two Dubins start circles (left, right) or the point."""

    center: np.ndarray  # (ns, 2)
    sign: np.ndarray
    r: np.ndarray
    a0: np.ndarray  # polar angle of the start point seen from each circle's centre
    dubins: bool


def start_terminals(f: Field, start: Vec2, course_rad: float | None) -> Terminals:
    """The start's terminals: with a course (and a turn radius), its two start turn circles."""
    s_pt = np.array(start)
    if course_rad is None or f.min_turn_radius_m <= 0:
        return Terminals(s_pt[None, :], np.array([1.0]), np.array([0.0]), np.array([0.0]), False)
    R = f.min_turn_radius_m
    left_n = np.array([-math.cos(course_rad), math.sin(course_rad)])
    return Terminals(
        center=np.array([s_pt + R * left_n, s_pt - R * left_n]),
        sign=np.array([1.0, -1.0]),
        r=np.array([R, R]),
        a0=np.array([math.atan2(-left_n[1], -left_n[0]), math.atan2(left_n[1], left_n[0])]),
        dubins=True,
    )


def start_legs(
    f: Field,
    starts: Sequence[Terminals],
    codes: np.ndarray,
    c2: np.ndarray,
    r2: np.ndarray,
    s2: np.ndarray,
) -> list[Legs]:
    """Clear legs from every terminal of each start (all Dubins, or all points) to the targets
    (circles or goals), with the start turn before each: geometry, length, radar exposure.
    One vectorised pass; rows start-major, so each start's legs are as if made alone."""
    live = f.live_circles
    cl, rl = f.centers[live], f.radii[live]
    dubins = starts[0].dubins
    center = np.concatenate([t.center for t in starts])
    sign = np.concatenate([t.sign for t in starts])
    r = np.concatenate([t.r for t in starts])
    a0 = np.concatenate([t.a0 for t in starts])
    n_of = np.array([len(t.sign) for t in starts])
    first_of = np.cumsum(n_of) - n_of
    T, nt = len(sign), len(codes)
    si = np.repeat(np.arange(T), nt)
    tgt = np.tile(codes, T)
    c2, r2, s2 = np.tile(c2, (T, 1)), np.tile(r2, T), np.tile(s2, T)
    ts = directed_tangents(center[si], r[si], sign[si], c2, r2, s2)
    ok = ts.valid.copy()
    sweep = np.zeros(len(si))
    if dubins:
        sweep = np.mod(sign[si] * (ts.angle1_rad - a0[si]), math.tau)
        sweep = np.where(sweep > math.tau - 1e-9, 0.0, sweep)
        idx = np.nonzero(ok)[0]
        j = si[idx]
        ok[idx] = arcs_clear(center[j], r[j], a0[j], sweep[idx], sign[j], cl, rl)
    idx = np.nonzero(ok)[0]
    ok[idx] = f.clear_segments(ts.p1_m[idx], ts.p2_m[idx])
    k = np.nonzero(ok)[0]
    si, sweep = si[k], sweep[k]
    radar = f.radar_exposure_lines(ts.p1_m[k], ts.p2_m[k])
    if dubins:
        radar = radar + f.radar_exposure_arcs(center[si], r[si], a0[si], sweep, sign[si])
    length = ts.length_m[k] + r[si] * sweep
    owner = np.repeat(np.arange(len(starts)), n_of)[si]
    cut = np.searchsorted(owner, np.arange(len(starts) + 1))
    out = []
    for b in range(len(starts)):
        w = slice(cut[b], cut[b + 1])
        out.append(
            Legs(
                terminal=si[w] - first_of[b],
                target_code=tgt[k[w]],
                arrival_turn=s2[k[w]],
                arrival_angle_rad=ts.angle2_rad[k[w]],
                start_m=ts.p1_m[k[w]],
                end_m=ts.p2_m[k[w]],
                turn_sweep_rad=sweep[w],
                length_m=length[w],
                radar_exposure=radar[w],
            )
        )
    return out


def goal_legs(f: Field, goals: Sequence[Vec2]) -> list[GoalLegs]:
    """Clear legs from every live circle (both directions) into each goal (one vectorised
    pass over all goals; rows goal-major, so each goal's legs are as if made alone)."""
    live = f.live_circles
    nl, ng = len(live), len(goals)
    gi = np.tile(np.repeat(np.arange(nl), 2), ng)
    gs1 = np.tile([1.0, -1.0], nl * ng)
    row_goal = np.repeat(np.arange(ng), 2 * nl)
    gp = np.array(goals, float).reshape(ng, 2)[row_goal]
    z = np.zeros(len(gi))
    tg = directed_tangents(f.centers[live][gi], f.radii[live][gi], gs1, gp, z, z + 1.0)
    ok = tg.valid.copy()
    idx = np.nonzero(ok)[0]
    ok[idx] = f.clear_segments(tg.p1_m[idx], tg.p2_m[idx])
    k = np.nonzero(ok)[0]
    radar = f.radar_exposure_lines(tg.p1_m[k], tg.p2_m[k])
    cut = np.searchsorted(row_goal[k], np.arange(ng + 1))
    out = []
    for n in range(ng):
        w = slice(cut[n], cut[n + 1])
        r = k[w]
        out.append(
            GoalLegs(
                goal=np.zeros(len(r), int),
                circle=live[gi[r]],
                departure_turn=gs1[r],
                departure_angle_rad=tg.angle1_rad[r],
                start_m=tg.p1_m[r],
                end_m=tg.p2_m[r],
                length_m=tg.length_m[r],
                radar_exposure=radar[w],
            )
        )
    return out


def prepare_legs(
    f: Field, cache: LegCache, queries: Sequence[tuple[Vec2, float | None, Sequence[Vec2]]]
) -> None:
    """Make the start legs (to circles and to the goals) and goal legs of several coming
    queries (start, course, goals) in one vectorised pass each and keep them in the field's
    ``cache``, where each query finds them: the same legs as made one query at a time."""
    todo: dict[tuple[tuple[Vec2, float | None], tuple[Vec2, ...]], Terminals] = {}
    for start, course, goals in queries:
        terms = start_terminals(f, start, course)
        todo.setdefault(((start, course if terms.dubins else None), tuple(goals)), terms)
    all_goals = list(dict.fromkeys(x for _, gs in todo for x in gs))
    if 2 * len(todo) + len(all_goals) > cache.capacity // 2:  # would not stay in the cache
        return
    missing = [x for x in all_goals if ("goal", x) not in cache]
    for x, legs in zip(missing, goal_legs(f, missing) if missing else [], strict=True):
        cache.remember(("goal", x), legs)
    for dubins in (False, True):
        by_goals: dict[tuple[Vec2, ...], list[tuple[Vec2, float | None]]] = {}
        for (key, goals), t in todo.items():
            if t.dubins == dubins:
                by_goals.setdefault(goals, []).append(key)
        for goals, group in by_goals.items():
            both = [key for key in group if ("start", key) not in cache]
            only = [key for key in group if ("start", key) in cache]
            for keys, with_circles in ((both, True), (only, False)):
                if keys:
                    made = legs_to(f, [todo[key, goals] for key in keys], goals, with_circles)
                    for key, (circ, to_goals) in zip(keys, made, strict=True):
                        if with_circles:
                            cache.remember(("start", key), circ)
                        cache.remember(("start-goals", key, goals), to_goals)


def legs_to(
    f: Field, starts: Sequence[Terminals], goals: Sequence[Vec2], with_circles: bool
) -> list[tuple[Legs | None, Legs]]:
    """Start legs of each start to the goals and, ``with_circles``, to every live circle (both
    directions, target code t: circle t // 2; goal n: 2·nl + n), made in one call; each
    start's legs to circles then to goals, in the row order of separate calls."""
    live = f.live_circles
    nl, G = len(live), len(goals)
    gp = np.array(goals, float).reshape(G, 2)
    goal_codes = 2 * nl + np.arange(G)
    if not with_circles:
        made = start_legs(f, starts, goal_codes, gp, np.zeros(G), np.ones(G))
        return [(None, legs) for legs in made]
    codes = np.arange(2 * nl)
    made = start_legs(
        f,
        starts,
        np.concatenate([codes, goal_codes]),
        np.concatenate([f.centers[live][codes // 2], gp]),
        np.concatenate([f.radii[live][codes // 2], np.zeros(G)]),
        np.concatenate([np.where(codes % 2 == 0, 1.0, -1.0), np.ones(G)]),
    )
    out: list[tuple[Legs | None, Legs]] = []
    for both in made:
        to_goal = both.target_code >= 2 * nl
        order = np.argsort(to_goal, kind="stable")
        n_circ = len(to_goal) - int(np.count_nonzero(to_goal))
        out.append(
            (
                Legs(*(col[order[:n_circ]] for col in both)),
                Legs(*(col[order[n_circ:]] for col in both)),
            )
        )
    return out
