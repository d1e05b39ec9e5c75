"""The plan in 4-D: where each vehicle is planned to be at each moment, and at what altitude.

A vehicle flies its path at its planned airspeed V in the steady wind, crabbed onto the track
(``timing``): on a straight leg at the constant ground speed gs(φ), on an arc (loiter turns
included) at the ground speed of each course it passes. ``planned_track`` samples the path at
its joints and along each arc at ``geometry.segment_points`` (chords within ``SAGITTA_M`` of the
arc) and gives each sample its exact time — ``L / gs(φ)`` on a line, and on an arc of radius R
whose relative course runs from φ₀ to φ the wind-triangle integral

    t(φ) = R / (V² − w²) · |V·(E(φ|m) − E(φ₀|m)) − w·(sin φ − sin φ₀)|,   m = (w/V)²

(R·θ/V in calm air), the same closed form ``timing.PathTimer`` sums, so the last sample is the
ETA. Between samples the track is linear in time (``encounters.Track``): off the true arc by at
most ``SAGITTA_M``.

The altitude is a band. A vehicle that changes altitude (a deconfliction layer, its
``plan.AltitudeProfile``) starts at its start altitude and follows a commanded ramp to its layer;
the altitude hold lags a ramp and then settles (a first-order loop of time constant
1/``alt_kp``), so until the command has reached the layer and the loop has settled the vehicle
is anywhere between its start altitude and its layer, and at its layer afterwards. The band is
that, conservatively: a vehicle in it meets no one it should be separated from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ellipeinc

from ..encounters import FloatArray, Track
from ..geometry import Arc, Line, segment_points
from ..plan import AltitudeProfile, VehiclePlan
from .timing import SteadyWind

SAGITTA_M = 0.5  # the planned track keeps within this of the true arcs
NARROW_S = 1.0  # the band narrows onto the layer over this time once settled


def _arc_times(arc: Arc, n: int, speed: float, wind: SteadyWind) -> FloatArray:
    """Time from the arc's start to each of its ``n + 1`` equally spaced points."""
    theta = np.linspace(0.0, arc.sweep_rad, n + 1)
    if wind.calm:
        out: FloatArray = arc.radius_m * theta / speed
        return out
    v, w = speed, wind.speed_mps
    phi0 = arc.course_at(0.0) - wind.to_course_rad
    phi = phi0 - arc.sign * theta  # a right turn's course rises, a left turn's falls
    m = (w / v) ** 2

    def f(x: FloatArray | float) -> FloatArray:
        return np.asarray(v * ellipeinc(x, m) - w * np.sin(x), dtype=np.float64)

    out = arc.radius_m * np.abs(f(phi) - f(phi0)) / (v * v - w * w)
    return out


def _line_time(line: Line, speed: float, wind: SteadyWind) -> float:
    if wind.calm:
        return line.length_m / speed
    phi = line.course_rad - wind.to_course_rad
    w = wind.speed_mps
    gs = math.sqrt(speed * speed - (w * math.sin(phi)) ** 2) + w * math.cos(phi)
    return line.length_m / gs


@dataclass(frozen=True, eq=False)
class TimedPath:
    """A plan's path sampled at its joints and along its arcs, each sample with its time."""

    vehicle_id: str
    t_s: FloatArray
    east_m: FloatArray
    north_m: FloatArray
    t0_s: float


def timed_path(vp: VehiclePlan, wind: SteadyWind, *, t0_s: float = 0.0) -> TimedPath:
    """Where the vehicle is planned to be when, from ``t0_s`` to its arrival."""
    ts: list[FloatArray] = [np.array([t0_s])]
    pts: list[np.ndarray] = [np.array([vp.start_m], dtype=np.float64)]
    t = t0_s
    for seg in vp.segments:
        if seg.length_m <= 0.0:
            continue
        p = segment_points(seg, max_sagitta_m=SAGITTA_M)
        if isinstance(seg, Line):
            dt: FloatArray = np.array([0.0, _line_time(seg, vp.speed_mps, wind)])
        else:
            dt = _arc_times(seg, p.shape[0] - 1, vp.speed_mps, wind)
        ts.append(t + dt[1:])
        pts.append(p[1:])
        t = float(t + dt[-1])
    xy = np.vstack(pts)
    return TimedPath(vp.vehicle_id, np.concatenate(ts), xy[:, 0].copy(), xy[:, 1].copy(), t0_s)


def planned_track(
    vp: VehiclePlan,
    wind: SteadyWind,
    altitude: AltitudeProfile,
    *,
    settle_s: float,
    t0_s: float = 0.0,
) -> Track:
    """The plan of one vehicle as a 4-D track from ``t0_s`` to its arrival, in the altitude
    band of ``band_at``."""
    return at_altitude(timed_path(vp, wind, t0_s=t0_s), altitude, settle_s=settle_s)


def at_altitude(path: TimedPath, altitude: AltitudeProfile, *, settle_s: float) -> Track:
    """The timed path as a 4-D track in the altitude band of ``band_at``."""
    time, east, north = path.t_s, path.east_m, path.north_m
    if altitude.cruise_m != altitude.start_m:  # joints where the band starts and stops narrowing
        wide = path.t0_s + altitude.reach_s + settle_s
        for tk in (wide, wide + NARROW_S):
            if time[0] < tk < time[-1] and tk not in time:
                k = int(np.searchsorted(time, tk))
                e, n = np.interp(tk, time, east), np.interp(tk, time, north)
                time, east, north = (
                    np.insert(time, k, tk),
                    np.insert(east, k, e),
                    np.insert(north, k, n),
                )
    lo, hi = _bands(time, altitude, settle_s, path.t0_s)
    return Track(path.vehicle_id, time, east, north, lo, hi)


def _bands(
    t_s: FloatArray, altitude: AltitudeProfile, settle_s: float, t0_s: float
) -> tuple[FloatArray, FloatArray]:
    s, c = altitude.start_m, altitude.cruise_m
    if s == c:
        return np.full(t_s.shape, c), np.full(t_s.shape, c)
    wide = t0_s + altitude.reach_s + settle_s
    f = np.clip((t_s - wide) / NARROW_S, 0.0, 1.0)  # 0: the whole band, 1: at the layer
    lo, hi = min(s, c), max(s, c)
    return lo + f * (c - lo), hi + f * (c - hi)


def band_at(
    t_s: float, altitude: AltitudeProfile, *, settle_s: float, t0_s: float = 0.0
) -> tuple[float, float]:
    """The altitude band ``(low, high)`` a vehicle may be in at ``t_s``: between its start
    altitude and its layer until the command has reached the layer and ``settle_s`` more have
    passed (then it narrows onto the layer within ``NARROW_S``), at the layer afterwards. The
    band only narrows with time, so over a window of time it is the band at its start."""
    lo, hi = _bands(np.array([t_s]), altitude, settle_s, t0_s)
    return float(lo[0]), float(hi[0])
