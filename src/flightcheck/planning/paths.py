"""Path records of the planner: no-fly zones, a planned ``Path`` and its turning-step waypoints.

A SAM site's ``Zone`` is its range circle and the safe circle (range·(1 + margin)) a path may
touch but never enter. A ``Path`` is the planner's answer for one start and goal: its segments
(straight legs and arcs), length, threat and cost ``J = k·J_threat + (1 − k)·J_length``
(``weighted_cost``, eq. 50 with its sign fixed). ``turning_waypoints`` cuts the arcs into the
paper's turning steps on the circumscribed polygon, so that waypoint flying never cuts into a
circle. ``NoPathError`` says why there is no path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InfeasibleError
from ..geometry import Arc, Segment, Vec2, arc_step_count, segments_clear
from ..scenario.model import Sam

MIN_PIECE_M = 1e-9  # pieces shorter than this are dropped from a path's segments


def weighted_cost(k: float, threat: np.ndarray, length: np.ndarray) -> np.ndarray:
    """k·threat + (1 − k)·length (eq. 50, sign fixed); with k = 0 exactly the length, even where
    the threat is infinite (a radar on the path), and k = 1 exactly the threat."""
    if k == 0.0:
        return np.asarray(length, float).copy()
    if k == 1.0:
        return np.asarray(threat, float).copy()
    return k * threat + (1 - k) * length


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
