"""Plane geometry: circles, straight legs and circular arcs in the local frame, and their
polylines for every drawing (log maps, Rerun, figures).

Positions are ``(east, north)`` metres. Inside this module angles are polar angles in radians,
counter-clockwise from east (``atan2(north, east)``); courses (headings of travel) are radians
clockwise from north, the navigation convention used at the edges of the package.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

Vec2 = tuple[float, float]
Turn = Literal["left", "right"]  # left: counter-clockwise seen from above


def polar_to_course(polar_rad: float) -> float:
    """Direction of travel as a polar angle (CCW from east) → course (CW from north), in [0, 2π)."""
    return (math.pi / 2 - polar_rad) % math.tau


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
        return math.atan2(de, dn) % math.tau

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


# --- Vectorised machinery (numpy) -------------------------------------------------------------
# Arrays of points have shape (..., 2) with columns (east, north). Orientations are signed
# integers: +1 = counter-clockwise (left turn), −1 = clockwise (right turn). A point is treated as
# a circle of radius 0, so one bitangent formula covers point→circle, circle→circle, circle→point.

CLEARANCE_TOL_M = 1e-7  # a path may touch a circle; "entering" means closer than r − this


@dataclass(frozen=True)
class Tangents:
    """Directed common tangents, one per row: leave circle 1 at ``p1_m`` turning ``orient1``,
    fly straight to ``p2_m`` and join circle 2 turning ``orient2``. ``valid`` is False where the
    tangent does not exist (a point inside the circle, overlapping circles for inner tangents)."""

    p1_m: np.ndarray  # (m, 2)
    p2_m: np.ndarray  # (m, 2)
    length_m: np.ndarray  # (m,)
    angle1_rad: np.ndarray  # (m,) polar angle of p1 seen from centre 1
    angle2_rad: np.ndarray  # (m,) polar angle of p2 seen from centre 2
    valid: np.ndarray  # (m,) bool


def directed_tangents(
    c1: np.ndarray,
    r1: np.ndarray,
    s1: np.ndarray,
    c2: np.ndarray,
    r2: np.ndarray,
    s2: np.ndarray,
) -> Tangents:
    """The directed tangent leaving circle 1 with orientation ``s1`` and joining circle 2 with
    orientation ``s2`` (broadcast over rows).

    With m the unit normal on the right of the travel direction u (m = (u_n, −u_e)), the contact
    points are p = c + s·r·m on each circle; p2 − p1 ∥ u requires m·(c2 − c1) = s1·r1 − s2·r2 =: ρ,
    so m = (ρ·D̂ + h·rot₋₉₀(D̂))/d with d = |c2 − c1|, h = √(d² − ρ²) (the tangent's length).
    A point (r = 0) on the other circle has a tangent of length 0 in both directions.
    The four (s1, s2) combinations give the two outer (s1 = s2) and two inner tangents of a pair.
    """
    c1, c2 = np.asarray(c1, float), np.asarray(c2, float)
    r1, r2 = np.asarray(r1, float), np.asarray(r2, float)
    s1, s2 = np.asarray(s1, float), np.asarray(s2, float)
    dx, dy = c2[..., 0] - c1[..., 0], c2[..., 1] - c1[..., 1]
    d2 = dx * dx + dy * dy
    d = np.sqrt(d2)
    rho = s1 * r1 - s2 * r2
    h2 = d2 - rho * rho
    # a point on a circle (h = 0 up to rounding) has a tangent of length 0: keep it, so that a
    # path can start or end on a circle; between two circles h = 0 stays invalid
    on_circle = ((r1 == 0) | (r2 == 0)) & (h2 > -1e-9 * d2)
    valid = ((h2 > 0.0) | on_circle) & (d > 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.sqrt(np.where(valid, np.maximum(h2, 0.0), 0.0))
        dd = np.where(d > 0, d, 1.0)
        ux, uy = dx / dd, dy / dd
        mx = (rho * ux + h * uy) / dd
        my = (rho * uy - h * ux) / dd
    s1r1, s2r2 = s1 * r1, s2 * r2
    p1 = np.stack([c1[..., 0] + s1r1 * mx, c1[..., 1] + s1r1 * my], axis=-1)
    p2 = np.stack([c2[..., 0] + s2r2 * mx, c2[..., 1] + s2r2 * my], axis=-1)
    # contact direction seen from each centre: s·m (for r = 0 the angle is irrelevant)
    a1 = np.arctan2(s1 * my, s1 * mx)
    a2 = np.arctan2(s2 * my, s2 * mx)
    return Tangents(p1_m=p1, p2_m=p2, length_m=h, angle1_rad=a1, angle2_rad=a2, valid=valid)


def segment_point_distance(p: np.ndarray, q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Distance from points ``x`` (n, 2) to segments p→q (m, 2): an (m, n) array."""
    p, q, x = np.asarray(p, float), np.asarray(q, float), np.asarray(x, float)
    vx, vy = (q[:, 0] - p[:, 0])[:, None], (q[:, 1] - p[:, 1])[:, None]
    wx, wy = x[None, :, 0] - p[:, 0, None], x[None, :, 1] - p[:, 1, None]
    vv = vx * vx + vy * vy
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(vv > 0, (wx * vx + wy * vy) / np.where(vv > 0, vv, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    ex, ey = wx - t * vx, wy - t * vy
    return np.sqrt(ex * ex + ey * ey)


def segments_clear(
    p: np.ndarray,
    q: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    *,
    tol_m: float = CLEARANCE_TOL_M,
    chunk: int = 1 << 16,
) -> np.ndarray:
    """True for each segment p→q (m, 2) that enters none of the circles (closest approach to
    every centre ≥ r − tol). Works in chunks so that m·n never allocates more than ``chunk``."""
    p, q = np.asarray(p, float).reshape(-1, 2), np.asarray(q, float).reshape(-1, 2)
    centers, radii = np.asarray(centers, float).reshape(-1, 2), np.asarray(radii, float)
    m, n = len(p), len(centers)
    ok = np.ones(m, dtype=bool)
    if m == 0 or n == 0:
        return ok
    rows = max(1, chunk // n)
    lim = radii - tol_m
    for i in range(0, m, rows):
        dist = segment_point_distance(p[i : i + rows], q[i : i + rows], centers)
        ok[i : i + rows] = ~np.any(dist < lim[None, :], axis=1)
    return ok


def arc_point_distance(
    center: np.ndarray,
    radius: np.ndarray,
    start_angle: np.ndarray,
    sweep: np.ndarray,
    sign: np.ndarray,
    x: np.ndarray,
) -> np.ndarray:
    """Distance from points ``x`` (n, 2) to arcs (m rows): an (m, n) array.

    The closest point of the full circle lies in the direction of x from the centre; it is on
    the arc when that polar angle falls inside the swept range, otherwise an end point is closest.
    """
    center = np.asarray(center, float).reshape(-1, 2)
    radius = np.asarray(radius, float).reshape(-1)
    a0 = np.asarray(start_angle, float).reshape(-1)
    sw = np.asarray(sweep, float).reshape(-1)
    sg = np.asarray(sign, float).reshape(-1)
    x = np.asarray(x, float).reshape(-1, 2)
    wx = x[None, :, 0] - center[:, 0, None]
    wy = x[None, :, 1] - center[:, 1, None]
    dc = np.hypot(wx, wy)
    phi = np.arctan2(wy, wx)
    t = np.mod(sg[:, None] * (phi - a0[:, None]), math.tau)
    on_arc = (t <= sw[:, None]) | (sw[:, None] >= math.tau)
    r = radius[:, None]
    a1 = a0 + sg * sw
    d_start = np.hypot(wx - r * np.cos(a0)[:, None], wy - r * np.sin(a0)[:, None])
    d_end = np.hypot(wx - r * np.cos(a1)[:, None], wy - r * np.sin(a1)[:, None])
    return np.where(on_arc, np.abs(dc - r), np.minimum(d_start, d_end))


def arcs_clear(
    center: np.ndarray,
    radius: np.ndarray,
    start_angle: np.ndarray,
    sweep: np.ndarray,
    sign: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    *,
    tol_m: float = CLEARANCE_TOL_M,
) -> np.ndarray:
    """True for each arc that enters none of the circles (every arc point at ≥ r − tol)."""
    centers, radii = np.asarray(centers, float).reshape(-1, 2), np.asarray(radii, float)
    m = np.asarray(radius).reshape(-1).size
    if m == 0 or len(centers) == 0:
        return np.ones(m, dtype=bool)
    dist = arc_point_distance(center, radius, start_angle, sweep, sign, centers)
    return ~np.any(dist < (radii - tol_m)[None, :], axis=1)


def points_clear(
    x: np.ndarray, centers: np.ndarray, radii: np.ndarray, *, tol_m: float = CLEARANCE_TOL_M
) -> np.ndarray:
    """True for each point (n, 2) that lies inside none of the circles."""
    x = np.asarray(x, float).reshape(-1, 2)
    centers, radii = np.asarray(centers, float).reshape(-1, 2), np.asarray(radii, float)
    if len(centers) == 0:
        return np.ones(len(x), dtype=bool)
    d = np.hypot(x[:, None, 0] - centers[None, :, 0], x[:, None, 1] - centers[None, :, 1])
    return ~np.any(d < (radii - tol_m)[None, :], axis=1)


MAX_SAGITTA_M = 0.5  # default gap between a drawn circle or arc (polyline) and the true one


def _arc_steps(radius_m: float, sweep_rad: float, max_sagitta_m: float) -> int:
    """Chords needed so that none strays more than ``max_sagitta_m`` from the arc (≥ 8)."""
    if radius_m <= max_sagitta_m:
        return max(8, math.ceil(sweep_rad / (math.pi / 4)))
    max_step = 2.0 * math.acos(1.0 - max_sagitta_m / radius_m)
    return max(8, math.ceil(sweep_rad / max_step))


def circle_points(
    center_m: Vec2, radius_m: float, *, max_sagitta_m: float = MAX_SAGITTA_M
) -> np.ndarray:
    """A closed polyline (first point repeated last) of the circle, as ``(n, 2)`` east/north,
    no chord further than ``max_sagitta_m`` from the circle."""
    n = _arc_steps(radius_m, math.tau, max_sagitta_m)
    a = np.linspace(0.0, math.tau, n + 1)
    return np.column_stack((center_m[0] + radius_m * np.cos(a), center_m[1] + radius_m * np.sin(a)))


def segment_points(seg: Segment, *, max_sagitta_m: float = MAX_SAGITTA_M) -> np.ndarray:
    """The segment as an ``(n, 2)`` polyline from its start to its end (an arc: equal chords,
    none further than ``max_sagitta_m`` from it)."""
    if isinstance(seg, Line):
        return np.array([seg.start_m, seg.end_m], dtype=np.float64)
    n = _arc_steps(seg.radius_m, seg.sweep_rad, max_sagitta_m)
    a = seg.start_angle_rad + seg.sign * np.linspace(0.0, seg.sweep_rad, n + 1)
    return np.column_stack(
        (seg.center_m[0] + seg.radius_m * np.cos(a), seg.center_m[1] + seg.radius_m * np.sin(a))
    )


def path_points(segments: Sequence[Segment], *, max_sagitta_m: float = MAX_SAGITTA_M) -> np.ndarray:
    """All segments as one ``(n, 2)`` polyline (shared joints appear once)."""
    parts = [segment_points(s, max_sagitta_m=max_sagitta_m) for s in segments]
    if not parts:
        return np.zeros((0, 2))
    return np.vstack([parts[0], *[p[1:] for p in parts[1:]]])


def polyline_length_m(points: np.ndarray) -> float:
    """Length of the polyline through ``points`` (n, 2)."""
    p = np.asarray(points, float)
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0


def arc_step_count(sweep_rad: float, turn_step_rad: float) -> int:
    """Number of equal turning steps for an arc: ceil(sweep/step), never a step above 90°."""
    step = min(turn_step_rad, math.pi / 2)
    return max(1, math.ceil(sweep_rad / step - 1e-12))


def circumscribed_vertices(arc: Arc, turn_step_rad: float) -> np.ndarray:
    """The turning-step points of an arc on its circumscribed polygon: (n, 2).

    The arc's sweep is cut into n = ceil(sweep/step) equal steps of θ; the vertex of step i is
    where the tangents at its two ends meet, at radius r/cos(θ/2) and mid-angle. Flying the
    vertices in order never enters the circle (the paper's chords, eq. 27–32, cut in by
    r·(1 − cos(θ/2))), and the heading changes by exactly θ at each vertex.
    """
    n = arc_step_count(arc.sweep_rad, turn_step_rad)
    theta = arc.sweep_rad / n
    ang = arc.start_angle_rad + arc.sign * theta * (np.arange(n) + 0.5)
    rv = arc.radius_m / math.cos(theta / 2)
    c = np.asarray(arc.center_m)
    return c[None, :] + rv * np.stack([np.cos(ang), np.sin(ang)], axis=-1)


def consecutive_arcs(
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
    ang = np.mod(np.concatenate([node_a, mk_a, mk_a]), math.tau)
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
    sweep = np.mod(ang[nxt] - ang, math.tau)
    keep = (u >= 0) & (v >= 0) & (size > 1)
    return u[keep], v[keep], sweep[keep]
