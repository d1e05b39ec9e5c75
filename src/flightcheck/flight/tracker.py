"""Path tracking (no JSBSim): where a vehicle is relative to its plan, segment by segment.

A ``PathTracker`` projects the position on the active plan segment (a ``Line`` or an ``Arc``, or
the legs between turning-step waypoints with fly-by switching) and gives a ``TrackPoint``: the
segment, the along-track position, the cross-track error, the track course and curvature there,
and the path left to the end of the plan.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import NamedTuple

from ..geometry import Arc, Line, Segment, Vec2


def wrap_pi(a: float) -> float:
    """Angle wrapped into [−π, π)."""
    return (a + math.pi) % math.tau - math.pi


def curvature_1pm(seg: Segment) -> float:
    """Signed curvature of a segment: + for a right (clockwise) turn, 0 for a line."""
    return -seg.sign / seg.radius_m if isinstance(seg, Arc) else 0.0


_new_tuple = tuple.__new__  # a TrackPoint built without its Python-level __new__ (40 Hz)


class TrackPoint(NamedTuple):
    """Where the vehicle is relative to the plan (a named tuple: built 40 times a second)."""

    segment: int  # index in the plan's segments (or waypoint legs)
    s_m: float  # along the active segment
    xtrack_m: float  # + right of track
    course_rad: float  # track course at the projection (CW from north)
    curvature_1pm: float  # + right turn, 0 on lines
    remaining_m: float  # path length left to the end of the plan
    segment_left_m: float = math.inf  # path length left on the active segment
    next_curvature_1pm: float = 0.0  # curvature of the next segment (0 after the last)


class PathTracker:
    """Projects positions on the active segment and advances through the plan.

    Arcs are followed incrementally (the swept angle is accumulated), so loiter arcs of more
    than one turn are tracked exactly. With ``fly_by`` the segments are the legs between
    waypoints and a leg is left ``anticipation`` metres before its end (fly-by turns).
    """

    def __init__(self, segments: Sequence[Segment], *, fly_by: bool = False) -> None:
        keep = [i for i, s in enumerate(segments) if s.length_m > 1e-6]
        segs = [segments[i] for i in keep]
        self.plan_index: tuple[int, ...] = tuple(keep)  # tracker index → index in the plan
        if not segs:
            raise ValueError("a plan needs at least one segment of non-zero length")
        self.segments: tuple[Segment, ...] = tuple(segs)
        self.fly_by = fly_by
        n = len(segs)
        self._suffix = [0.0] * (n + 1)
        for i in range(n - 1, -1, -1):
            self._suffix[i] = self._suffix[i + 1] + segs[i].length_m
        self.index = 0
        self._s = 0.0
        self._angle = math.nan  # last polar angle on an arc
        self.finished = False
        # per-segment constants of the projection (the same values the segments compute)
        self._len = [g.length_m for g in segs]
        self._curv = [curvature_1pm(g) for g in segs]
        # what a TrackPoint takes of segment i: its plan index and curvature, the path after it,
        # whether a segment follows and that one's curvature (0 after the last)
        self._tail = [
            (
                keep[i],
                self._curv[i],
                self._suffix[i + 1],
                i < n - 1,
                self._curv[i + 1] if i < n - 1 else 0.0,
            )
            for i in range(n)
        ]
        self._line: list[tuple[float, float, float, float] | None] = []
        self._course: list[float | None] = []
        for g in segs:
            if isinstance(g, Line):
                (x0, y0), (x1, y1) = g.start_m, g.end_m
                length = g.length_m
                self._line.append((x0, y0, (x1 - x0) / length, (y1 - y0) / length))
                self._course.append(g.course_rad)
            else:
                self._line.append(None)
                self._course.append(None)

    @staticmethod
    def for_waypoints(waypoints: Sequence[Vec2]) -> PathTracker:
        legs = [Line(a, b) for a, b in itertools.pairwise(waypoints)]
        return PathTracker(legs, fly_by=True)

    @property
    def total_m(self) -> float:
        return self._suffix[0]

    def _project(self, seg: Segment, e: float, n: float, fresh: bool) -> tuple[float, float]:
        """(s along, xtrack + right) of the point on ``seg``."""
        if isinstance(seg, Line):
            (x0, y0), (x1, y1) = seg.start_m, seg.end_m
            length = seg.length_m
            ux, uy = (x1 - x0) / length, (y1 - y0) / length
            dx, dy = e - x0, n - y0
            return dx * ux + dy * uy, dx * uy - dy * ux
        return self._project_arc(seg, e, n, fresh)

    def _project_i(self, i: int, e: float, n: float, fresh: bool) -> tuple[float, float]:
        """``_project`` of segment ``i`` from the cached line constants."""
        line = self._line[i]
        if line is not None:
            x0, y0, ux, uy = line
            dx, dy = e - x0, n - y0
            return dx * ux + dy * uy, dx * uy - dy * ux
        seg = self.segments[i]
        assert isinstance(seg, Arc)
        return self._project_arc(seg, e, n, fresh)

    def _project_arc(self, arc: Arc, e: float, n: float, fresh: bool) -> tuple[float, float]:
        cx, cy = arc.center_m
        ang = math.atan2(n - cy, e - cx)
        if fresh or math.isnan(self._angle):
            s = arc.sign * wrap_pi(ang - arc.start_angle_rad) * arc.radius_m
        else:
            s = self._s + arc.sign * wrap_pi(ang - self._angle) * arc.radius_m
        self._angle = ang
        d = math.hypot(e - cx, n - cy)
        # the centre is on the left of a left turn: outside the circle is right of track
        return s, (d - arc.radius_m) * arc.sign

    def update(self, east_m: float, north_m: float, *, anticipation_m: float = 0.0) -> TrackPoint:
        i = self.index
        lengths = self._len
        last = len(lengths) - 1
        s, xt = self._project_i(i, east_m, north_m, False)
        while i < last:
            lead = anticipation_m if self.fly_by else 0.0
            if s < lengths[i] - lead:
                break
            i += 1
            self.index = i
            s, xt = self._project_i(i, east_m, north_m, True)
        self._s = s
        length = lengths[i]
        if i == last and s >= length:
            self.finished = True
        sc = 0.0 if s < 0.0 else length if s > length else s
        course = self._course[i]
        if course is None:
            course = self.segments[i].course_at(sc)
        plan_i, curvature, after, has_next, next_curvature = self._tail[i]
        left = length - s
        if left < 0.0:
            left = 0.0
        return _new_tuple(
            TrackPoint,
            (
                plan_i,
                s,
                xt,
                course,
                curvature,
                left + after,
                left if has_next else math.inf,
                next_curvature,
            ),
        )

    def turn_angle_rad(self) -> float:
        """Course change at the end of the active leg (fly-by anticipation)."""
        if self.index + 1 >= len(self.segments):
            return 0.0
        a = self.segments[self.index].course_at(self.segments[self.index].length_m)
        b = self.segments[self.index + 1].course_at(0.0)
        return abs(wrap_pi(b - a))
