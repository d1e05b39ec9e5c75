"""Plane geometry of the planner: circles, straight legs and circular arcs in the local frame.

Positions are ``(east, north)`` metres. Inside this module angles are polar angles in radians,
counter-clockwise from east (``atan2(north, east)``); courses (headings of travel) are radians
clockwise from north, the navigation convention used at the edges of the package.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

Vec2 = tuple[float, float]
Turn = Literal["left", "right"]  # left: counter-clockwise seen from above


def polar_to_course(polar_rad: float) -> float:
    """Direction of travel as a polar angle (CCW from east) → course (CW from north), in [0, 2π)."""
    return (math.pi / 2 - polar_rad) % (2 * math.pi)


def course_to_polar(course_rad: float) -> float:
    """Course (CW from north) → polar angle (CCW from east), in [0, 2π)."""
    return (math.pi / 2 - course_rad) % (2 * math.pi)


@dataclass(frozen=True)
class Circle:
    center_m: Vec2
    radius_m: float


@dataclass(frozen=True)
class Line:
    """A straight leg from ``start_m`` to ``end_m``."""

    start_m: Vec2
    end_m: Vec2

    kind = "line"

    @property
    def length_m(self) -> float:
        return math.hypot(self.end_m[0] - self.start_m[0], self.end_m[1] - self.start_m[1])

    @property
    def course_rad(self) -> float:
        """Course of travel along the leg (CW from north)."""
        de, dn = self.end_m[0] - self.start_m[0], self.end_m[1] - self.start_m[1]
        return math.atan2(de, dn) % (2 * math.pi)

    def point_at(self, s_m: float) -> Vec2:
        """The point ``s_m`` metres along the leg (clamped to the leg)."""
        L = self.length_m
        f = 0.0 if L == 0 else min(max(s_m / L, 0.0), 1.0)
        return (
            self.start_m[0] + f * (self.end_m[0] - self.start_m[0]),
            self.start_m[1] + f * (self.end_m[1] - self.start_m[1]),
        )

    def course_at(self, s_m: float) -> float:
        return self.course_rad


@dataclass(frozen=True)
class Arc:
    """A circular arc of ``sweep_rad`` (> 0, may exceed 2π for loiter turns) around ``center_m``.

    It starts at polar angle ``start_angle_rad`` (CCW from east, seen from the centre) and turns
    ``left`` (counter-clockwise) or ``right`` (clockwise).
    """

    center_m: Vec2
    radius_m: float
    start_angle_rad: float
    sweep_rad: float
    turn: Turn

    kind = "arc"

    @property
    def sign(self) -> float:
        """+1 for a left (CCW) turn, −1 for a right (CW) turn."""
        return 1.0 if self.turn == "left" else -1.0

    @property
    def end_angle_rad(self) -> float:
        return self.start_angle_rad + self.sign * self.sweep_rad

    @property
    def length_m(self) -> float:
        return self.radius_m * self.sweep_rad

    def angle_at(self, s_m: float) -> float:
        """Polar angle of the point ``s_m`` metres along the arc (clamped)."""
        s = min(max(s_m, 0.0), self.length_m)
        return self.start_angle_rad + self.sign * s / self.radius_m

    def point_at(self, s_m: float) -> Vec2:
        a = self.angle_at(s_m)
        return (
            self.center_m[0] + self.radius_m * math.cos(a),
            self.center_m[1] + self.radius_m * math.sin(a),
        )

    def course_at(self, s_m: float) -> float:
        """Course of travel at ``s_m`` (tangent direction, CW from north)."""
        return polar_to_course(self.angle_at(s_m) + self.sign * math.pi / 2)

    @property
    def start_m(self) -> Vec2:
        return self.point_at(0.0)

    @property
    def end_m(self) -> Vec2:
        return self.point_at(self.length_m)


Segment = Line | Arc
