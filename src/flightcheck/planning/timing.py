"""Flight time along a planned path in a steady wind: the wind triangle, integrated exactly.

A vehicle holding airspeed V along a track of course ψ in a steady wind of speed w blowing
towards course ψ_w crabs into the cross component so that its ground track stays on the path.
With φ = ψ − ψ_w, the along- and cross-track wind components are w∥ = w·cos φ and w⊥ = w·sin φ,
and the ground speed is

    gs(φ) = √(V² − w⊥²) + w∥  =  √(V² − w²·sin²φ) + w·cos φ          (the wind triangle)

which needs V > w for every course to be flyable. Its reciprocal has a closed form,

    1 / gs(φ) = (√(V² − w²·sin²φ) − w·cos φ) / (V² − w²),

so the time along a straight leg of length L is L / gs(φ), and along an arc of radius R, whose
course turns through φ ∈ [φ₀, φ₁] (ds = R·dφ), it is exact with the incomplete elliptic integral
of the second kind E(φ | m), m = (w/V)² (``scipy.special.ellipeinc``, valid for any real φ):

    t_arc = R / (V² − w²) · [V·(E(φ₁|m) − E(φ₀|m)) − w·(sin φ₁ − sin φ₀)].

A full turn takes 4·R·V·E(m) / (V² − w²) (the complete integral, ``ellipe``) wherever it starts:
the loiter circles' time. In calm air all of this is length / V. Time falls strictly as V rises
(∂gs/∂V = V/√(V² − w⊥²) > 0 on every course), so the airspeed that flies a path in a given time
is found by bracketing root search (``airspeed_for_time``). This module is pure: no I/O, no
simulator; ``mission`` and ``rendezvous`` use it for ETAs, rendezvous speeds and loiter.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc

from ..geometry import Arc, Line, Segment

# Relative precision of the solved airspeed (the ETA it gives matches the target to ~1e-12).
_SPEED_RTOL = 1e-13


@dataclass(frozen=True)
class SteadyWind:
    """A steady wind as the timing needs it: speed and the course the air moves towards."""

    speed_mps: float = 0.0
    to_course_rad: float = 0.0  # CW from north: where the wind blows TO

    @staticmethod
    def blowing_from(*, speed_mps: float, from_deg: float) -> SteadyWind:
        """The wind of a ``[wind]`` table: ``from_deg`` is where it blows FROM (degrees true)."""
        return SteadyWind(speed_mps, (math.radians(from_deg) + math.pi) % math.tau)

    @property
    def calm(self) -> bool:
        return self.speed_mps == 0.0

    @property
    def east_mps(self) -> float:
        """East component of the air's velocity."""
        return self.speed_mps * math.sin(self.to_course_rad)

    @property
    def north_mps(self) -> float:
        """North component of the air's velocity."""
        return self.speed_mps * math.cos(self.to_course_rad)


CALM = SteadyWind()


class UnflyableError(ValueError):
    """The airspeed is not above the wind speed: some course cannot be flown."""


def _check(airspeed_mps: float, wind: SteadyWind) -> None:
    if not airspeed_mps > wind.speed_mps:
        raise UnflyableError(
            f"airspeed {airspeed_mps:.1f} m/s is not above the wind speed {wind.speed_mps:.1f} m/s"
        )


def groundspeed_mps(*, airspeed_mps: float, course_rad: float, wind: SteadyWind) -> float:
    """Ground speed holding ``course_rad`` at ``airspeed_mps``, crabbed into the wind."""
    _check(airspeed_mps, wind)
    phi = course_rad - wind.to_course_rad
    cross = wind.speed_mps * math.sin(phi)
    return math.sqrt(airspeed_mps**2 - cross**2) + wind.speed_mps * math.cos(phi)


def air_course_rad(*, course_rad: float, airspeed_mps: float, wind: SteadyWind) -> float:
    """Course of the air-relative velocity that holds the ground course ``course_rad`` (the crab).

    The air velocity's component across the track cancels the wind's: V·sin(χₐ − χ) = −w⊥ with
    w⊥ = w·sin(ψ_w − χ), so χₐ = χ + asin(w·sin(χ − ψ_w) / V). Without sideslip this is the
    heading of the nose.
    """
    _check(airspeed_mps, wind)
    cross = wind.speed_mps * math.sin(course_rad - wind.to_course_rad)
    return course_rad + math.asin(cross / airspeed_mps)


def air_turn_rate_rps(
    *, course_rad: float, curvature_1pm: float, airspeed_mps: float, wind: SteadyWind
) -> float:
    """Turn rate of the air-relative velocity that bends the ground track at ``curvature_1pm``
    (+ right) where it runs on ``course_rad``, at constant airspeed in the steady wind.

    The wind is steady, so the ground velocity V_g = V_a + w changes only as V_a turns:
    dV_g/dt = χ̇ₐ·(V_a turned 90°). The track's curvature is κ = (V_g × dV_g/dt) / |V_g|³
    = χ̇ₐ·(V_g·V_a) / |V_g|³, hence χ̇ₐ = κ·|V_g|³ / (V_g·V_a); in calm air κ·V. The bank of that
    coordinated turn is atan(χ̇ₐ·V / g).
    """
    chi_a = air_course_rad(course_rad=course_rad, airspeed_mps=airspeed_mps, wind=wind)
    va_e, va_n = airspeed_mps * math.sin(chi_a), airspeed_mps * math.cos(chi_a)
    vg_e, vg_n = va_e + wind.east_mps, va_n + wind.north_mps
    vg = math.hypot(vg_e, vg_n)
    return curvature_1pm * vg**3 / (vg_e * va_e + vg_n * va_n)


def circle_time_s(*, radius_m: float, airspeed_mps: float, wind: SteadyWind) -> float:
    """Time of one full turn of ground-track radius ``radius_m``: 4·R·V·E(m) / (V² − w²)."""
    _check(airspeed_mps, wind)
    v, w = airspeed_mps, wind.speed_mps
    return float(4.0 * radius_m * v * ellipe((w / v) ** 2) / (v * v - w * w))


@dataclass(frozen=True)
class PathTimer:
    """One path's flight time as a function of airspeed in one steady wind (vectorised).

    ``line_length_m``/``line_phi_rad``: the straight legs and their course relative to the wind;
    ``arc_radius_m``/``arc_phi_lo_rad``/``arc_phi_hi_rad``: the arcs and the interval of relative
    course each sweeps (lo < hi; a left turn sweeps it downwards, which takes the same time).
    """

    wind: SteadyWind
    line_length_m: np.ndarray[Any, np.dtype[np.float64]]
    line_phi_rad: np.ndarray[Any, np.dtype[np.float64]]
    arc_radius_m: np.ndarray[Any, np.dtype[np.float64]]
    arc_phi_lo_rad: np.ndarray[Any, np.dtype[np.float64]]
    arc_phi_hi_rad: np.ndarray[Any, np.dtype[np.float64]]

    @staticmethod
    def of(segments: Sequence[Segment], wind: SteadyWind) -> PathTimer:
        lines = [s for s in segments if isinstance(s, Line) and s.length_m > 0.0]
        arcs = [s for s in segments if isinstance(s, Arc) and s.length_m > 0.0]
        # a right (clockwise) turn's course rises with s, a left turn's falls
        starts = np.array([a.course_at(0.0) - wind.to_course_rad for a in arcs], dtype=float)
        signed = np.array([-a.sign * a.sweep_rad for a in arcs], dtype=float)
        return PathTimer(
            wind=wind,
            line_length_m=np.array([s.length_m for s in lines], dtype=float),
            line_phi_rad=np.array([s.course_rad - wind.to_course_rad for s in lines], dtype=float),
            arc_radius_m=np.array([a.radius_m for a in arcs], dtype=float),
            arc_phi_lo_rad=np.minimum(starts, starts + signed),
            arc_phi_hi_rad=np.maximum(starts, starts + signed),
        )

    def time_s(self, airspeed_mps: float) -> float:
        """Time to fly the path at ``airspeed_mps``; ``UnflyableError`` if not above the wind."""
        _check(airspeed_mps, self.wind)
        v, w = airspeed_mps, self.wind.speed_mps
        if w == 0.0:
            arcs = self.arc_radius_m * (self.arc_phi_hi_rad - self.arc_phi_lo_rad)
            return math.fsum((*self.line_length_m, *arcs)) / v
        cross = w * np.sin(self.line_phi_rad)
        gs = np.sqrt(v * v - cross * cross) + w * np.cos(self.line_phi_rad)
        lo, hi = self.arc_phi_lo_rad, self.arc_phi_hi_rad
        m = (w / v) ** 2
        inner = v * (ellipeinc(hi, m) - ellipeinc(lo, m)) - w * (np.sin(hi) - np.sin(lo))
        arcs = self.arc_radius_m * inner / (v * v - w * w)
        return math.fsum((*(self.line_length_m / gs), *arcs))


ARC_PROFILE_STEP_RAD = 0.05  # the arc time profile's spacing (about 3° of turn)


def arc_time_left_s(arc: Arc, *, airspeed_mps: float, wind: SteadyWind) -> np.ndarray[Any, Any]:
    """Time from each of ``n + 1`` evenly spaced points along ``arc`` (every
    ``ARC_PROFILE_STEP_RAD`` of turn or closer, the start first) to its end, at constant airspeed
    in the wind: the same closed form as ``PathTimer`` (exact at every point), for a time-of-
    arrival law that must know what is left of an arc whose ground speed changes along it."""
    _check(airspeed_mps, wind)
    n = max(2, math.ceil(arc.sweep_rad / ARC_PROFILE_STEP_RAD))
    turned = np.linspace(0.0, arc.sweep_rad, n + 1)
    v, w = airspeed_mps, wind.speed_mps
    if w == 0.0:
        out: np.ndarray[Any, Any] = arc.radius_m * (arc.sweep_rad - turned) / v
        return out
    # a right turn's course rises with the angle turned, a left turn's falls (as PathTimer)
    start = arc.course_at(0.0) - wind.to_course_rad
    phi = start - arc.sign * turned
    m = (w / v) ** 2
    f = arc.radius_m * (v * ellipeinc(phi, m) - w * np.sin(phi)) / (v * v - w * w)
    out = np.abs(f[-1] - f)
    return out


def path_time_s(segments: Sequence[Segment], *, airspeed_mps: float, wind: SteadyWind) -> float:
    """Time to fly ``segments`` at ``airspeed_mps`` in ``wind`` (see the module docstring)."""
    return PathTimer.of(segments, wind).time_s(airspeed_mps)


def airspeed_for_time(
    time_s: float,
    timer: PathTimer,
    *,
    min_mps: float,
    max_mps: float,
) -> float:
    """The airspeed in [min, max] that flies the path in ``time_s``, clipped to the range.

    Time is strictly decreasing in airspeed, so the root is unique when time(max) < time_s <
    time(min); ``brentq`` finds it (deterministic). Outside that bracket the nearer bound is
    returned: the caller decides whether that is late (max) or needs loiter (min).
    """
    if time_s <= timer.time_s(max_mps):
        return max_mps
    if time_s >= timer.time_s(min_mps):
        return min_mps
    root = brentq(
        lambda v: timer.time_s(v) - time_s, min_mps, max_mps, xtol=1e-12, rtol=_SPEED_RTOL
    )
    return float(root)
