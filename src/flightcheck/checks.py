"""The checks: a flown mission (scenario, plan, traces) → a ``Verdict`` of ``CheckResult`` records.

Pure numpy; ``fly``, ``review``, ``regress`` and the tests all call ``check_run``. Per vehicle:

- ``turn_rate``: |heading rate| against the vehicle's limit (``[[vehicle]] turn_rate_limit_dps``
  or the airframe card), and |ground-track turn rate| against the same limit carried over the
  ground (× V_air/V_ground, which is what a coordinated turn at the limit gives in a steady wind;
  equal to the limit in calm air). A card limit derived as g·tanφmax/V is evaluated **per sample at
  the sample's true airspeed** (the autopilot clips the bank the same way), not at the planned
  speed: a vehicle slowed by time-of-arrival control may turn faster at the same bank.
- ``bank``: |bank| against the airframe's maximum bank.
- ``nfz_clearance``: the smallest horizontal distance from the flown track (the polyline through
  the samples, so nothing between samples is missed) to each SAM's centre minus its true range,
  > 0 to pass; pop-up sites count from the time they appear. The detail gives the share of the
  safety margin used (0 % = never inside the safe circle, 100 % = reached the true range).
- ``tracking``: |cross-track error| (max; RMS in the detail) against the card's leg/arc limits,
  counted once the vehicle has captured the path (in waypoint mode the legs of the turning
  polygon stand for arcs: the arc limit throughout): from the start and after every re-plan a
  transient runs until |xtrack| first falls below half the leg limit (at most
  ``CAPTURE_TIMEOUT_S``, after which every sample counts).
- ``arrival``: closest approach of the track to the target within the capture radius.
- ``envelope``: the run ended ``arrived`` (not crashed, stalled, diverged, trim failure, error,
  timeout) with every column of the flown state (``STATE_COLUMNS``) finite.
- ``rendezvous`` (rendezvous missions): the vehicle's arrival against its planned ETA, limit the
  mission's ``arrival_tolerance_s``; and for the mission (``vehicle=None``) the spread of arrival
  times against the same tolerance.

Rates and bank are judged on a centred ``SMOOTH_WINDOW_S`` moving average: the limits concern
sustained turns, and gust jitter of the nose is not a turn (a steady turn is unchanged by it).
Limits carry a ``TOLERANCE`` (the README's "limit + 5 %"); ``CheckResult.limit`` is the threshold
applied, so ``passed`` is exactly ``value <= limit`` (``> limit`` for clearances).

A truncated log (``truncated=True``) is checked on what it holds; a vehicle whose end was not
recorded (``End.detail == END_UNKNOWN``) gets no arrival, envelope or rendezvous record.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .airframe import Airframe, get_airframe
from .plan import MissionPlan
from .scenario import Sam, Scenario, Vehicle
from .trace import EndReason, FloatArray, Trace

VERDICT_FORMAT = "flightcheck.verdict/1"
CHECK_NAMES = (
    "turn_rate",
    "bank",
    "nfz_clearance",
    "tracking",
    "arrival",
    "envelope",
    "rendezvous",
)
SMOOTH_WINDOW_S = 1.0
TOLERANCE = 0.05  # turn rate and bank may exceed the limit by 5 % (README: "limit + 5 %")
CAPTURE_TIMEOUT_S = 60.0
DEFAULT_XTRACK_LEG_M = 25.0  # used when the airframe card gives no cross-track limits
DEFAULT_XTRACK_ARC_M = 50.0
END_UNKNOWN = "unknown: log truncated before the end"  # End.detail of a vehicle cut off
# The flown state; a non-finite value here is a divergence. (Commands, segment, cross-track and
# clearances are derived: a clearance is +inf with no SAM site, a command NaN before the first.)
STATE_COLUMNS = (
    "t_s",
    "east_m",
    "north_m",
    "alt_m",
    "lat_deg",
    "lon_deg",
    "heading_rad",
    "course_rad",
    "bank_rad",
    "yaw_rate_rps",
    "heading_rate_rps",
    "turn_rate_rps",
    "airspeed_mps",
    "groundspeed_mps",
    "beta_rad",
    "load_factor",
)


@dataclass(frozen=True)
class CheckResult:
    vehicle: str | None  # None for a mission-level check
    check: str
    passed: bool
    value: float
    limit: float
    unit: str
    t_s: float | None  # time of the worst point (None when not a point in time)
    detail: str


@dataclass(frozen=True)
class Verdict:
    scenario: str
    checks: tuple[CheckResult, ...]
    truncated: bool = False

    @property
    def passed(self) -> bool:
        return not self.truncated and all(c.passed for c in self.checks)

    @property
    def failing(self) -> tuple[str, ...]:
        """Names of the checks that failed (each once, sorted)."""
        return tuple(sorted({c.check for c in self.checks if not c.passed}))

    def for_vehicle(self, vehicle: str | None) -> tuple[CheckResult, ...]:
        return tuple(c for c in self.checks if c.vehicle == vehicle)


# ---------------------------------------------------------------------------------------------
# helpers


def vehicle_airframe(scenario: Scenario, vehicle: Vehicle) -> Airframe:
    """The vehicle's airframe card with the scenario's overrides (mission's rule when present)."""
    try:
        from .mission import vehicle_airframe as mission_vehicle_airframe
    except ImportError:  # mission layer not present: the card plus overrides, the same rule
        af = get_airframe(vehicle.airframe)
        names = {f.name for f in dataclasses.fields(af)}
        over: dict[str, Any] = {k: v for k, v in scenario.airframe_overrides if k in names}
        return dataclasses.replace(af, **over) if over else af
    return mission_vehicle_airframe(scenario, vehicle)


def _smooth(x: FloatArray, t: FloatArray, window_s: float) -> FloatArray:
    """Centred moving average over about ``window_s`` (odd sample count; edges use what exists)."""
    n = x.shape[0]
    if n < 3:
        return x
    dt = float(np.median(np.diff(t)))
    k = round(window_s / dt) if dt > 0 else 1
    k = max(1, min(k, n)) | 1
    if k == 1:
        return x
    c = np.concatenate(([0.0], np.cumsum(x)))
    h = k // 2
    idx = np.arange(n)
    lo = np.clip(idx - h, 0, n)
    hi = np.clip(idx + h + 1, 0, n)
    out: FloatArray = (c[hi] - c[lo]) / (hi - lo)
    return out


def _track_distance(
    east: FloatArray, north: FloatArray, point: tuple[float, float]
) -> tuple[FloatArray, FloatArray]:
    """Distance from ``point`` to each piece of the track polyline, and the fraction along it.

    Returns arrays of length n−1 (one per piece between consecutive samples); for a single
    sample, the distance to it.
    """
    px, py = point
    if east.shape[0] < 2:
        return np.hypot(east - px, north - py), np.zeros(east.shape[0])
    ax, ay = east[:-1], north[:-1]
    dx, dy = np.diff(east), np.diff(north)
    ll = dx * dx + dy * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(ll > 0, ((px - ax) * dx + (py - ay) * dy) / ll, 0.0)
    f = np.clip(f, 0.0, 1.0)
    d = np.hypot(ax + f * dx - px, ay + f * dy - py)
    return d, f


def _where(tr: Trace, i: int) -> str:
    return f"({round(float(tr.east_m[i])) + 0}, {round(float(tr.north_m[i])) + 0}) m"  # no "-0"


def _interp_time(tr: Trace, piece: int, frac: float) -> float:
    if tr.n_samples < 2:
        return float(tr.t_s[0])
    return float(tr.t_s[piece] + frac * (tr.t_s[piece + 1] - tr.t_s[piece]))


def _time_above(t: FloatArray, mask: npt.NDArray[np.bool_]) -> float:
    if t.shape[0] < 2:
        return 0.0
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    return float(np.sum(dt[mask]))


def _end_known(tr: Trace, truncated: bool) -> bool:
    return not (truncated and tr.end.detail == END_UNKNOWN)


# ---------------------------------------------------------------------------------------------
# the checks of one vehicle


def check_turn_rate(tr: Trace, vehicle: Vehicle, af: Airframe) -> CheckResult:
    t = tr.t_s
    va = np.maximum(tr.airspeed_mps, 1.0)
    vg = np.maximum(tr.groundspeed_mps, 1.0)
    if vehicle.turn_rate_limit_dps is not None:
        lim = np.full(t.shape, math.radians(vehicle.turn_rate_limit_dps))
        how = f"[[vehicle]] limit {vehicle.turn_rate_limit_dps:.2f} deg/s"
    elif af.turn_rate_limit_dps_given is not None:
        lim = np.full(t.shape, math.radians(af.turn_rate_limit_dps_given))
        how = f"card limit {af.turn_rate_limit_dps_given:.2f} deg/s"
    else:
        g_tan = 9.80665 * math.tan(math.radians(af.max_bank_deg))
        lim = g_tan / va
        how = f"g·tan({af.max_bank_deg:g}°)/V at each sample's airspeed"
    thr_h = lim * (1.0 + TOLERANCE)
    thr_g = thr_h * va / vg
    rh = np.abs(_smooth(tr.heading_rate_rps, t, SMOOTH_WINDOW_S))
    rg = np.abs(_smooth(tr.turn_rate_rps, t, SMOOTH_WINDOW_S))
    ratio = np.maximum(rh / thr_h, rg / thr_g)
    i = int(np.argmax(ratio))
    ground = rg[i] / thr_g[i] > rh[i] / thr_h[i]
    value, limit = (rg[i], thr_g[i]) if ground else (rh[i], thr_h[i])
    above = ratio > 1.0
    passed = not bool(above.any())
    detail = (
        f"max heading rate {math.degrees(float(rh.max())):.2f} deg/s, max ground-track rate "
        f"{math.degrees(float(rg.max())):.2f} deg/s; {how} + {TOLERANCE:.0%}"
    )
    if not passed:
        j = int(np.argmax(above))
        detail = (
            f"above limit for {_time_above(t, above):.1f} s, first at t={t[j]:.1f} s "
            f"{_where(tr, j)}; worst is the {'ground-track' if ground else 'heading'} rate; "
            + detail
        )
    return CheckResult(
        tr.vehicle_id,
        "turn_rate",
        passed,
        math.degrees(float(value)),
        math.degrees(float(limit)),
        "deg/s",
        float(t[i]),
        detail,
    )


def check_bank(tr: Trace, af: Airframe) -> CheckResult:
    t = tr.t_s
    b = np.abs(_smooth(tr.bank_rad, t, SMOOTH_WINDOW_S))
    limit = math.radians(af.max_bank_deg) * (1.0 + TOLERANCE)
    i = int(np.argmax(b))
    above = b > limit
    passed = not bool(above.any())
    detail = f"max bank {af.max_bank_deg:g}° + {TOLERANCE:.0%}"
    if not passed:
        j = int(np.argmax(above))
        detail = (
            f"above limit for {_time_above(t, above):.1f} s, first at t={t[j]:.1f} s "
            f"{_where(tr, j)}; " + detail
        )
    return CheckResult(
        tr.vehicle_id,
        "bank",
        passed,
        math.degrees(float(b[i])),
        math.degrees(limit),
        "deg",
        float(t[i]),
        detail,
    )


def _sites(scenario: Scenario) -> list[tuple[Sam, float]]:
    """Every SAM with the time it exists from (0 for fixed sites, ``t_s`` for pop-ups)."""
    return [(s, 0.0) for s in scenario.sams] + [(p.sam, p.t_s) for p in scenario.popups]


def _track_from(tr: Trace, t0: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Time, east and north of the track from ``t0`` on (the position at ``t0`` interpolated)."""
    t = tr.t_s
    k0 = int(np.searchsorted(t, t0, side="left"))
    if k0 == 0 or k0 >= t.shape[0] or t[k0] == t0:
        return t[k0:], tr.east_m[k0:], tr.north_m[k0:]
    f = (t0 - t[k0 - 1]) / (t[k0] - t[k0 - 1])
    e0 = tr.east_m[k0 - 1] + f * (tr.east_m[k0] - tr.east_m[k0 - 1])
    n0 = tr.north_m[k0 - 1] + f * (tr.north_m[k0] - tr.north_m[k0 - 1])
    return (
        np.concatenate(([t0], t[k0:])),
        np.concatenate(([e0], tr.east_m[k0:])),
        np.concatenate(([n0], tr.north_m[k0:])),
    )


def check_nfz_clearance(tr: Trace, scenario: Scenario) -> CheckResult:
    sites = _sites(scenario)
    if not sites:
        return CheckResult(
            tr.vehicle_id, "nfz_clearance", True, math.inf, 0.0, "m", None, "no SAM sites"
        )
    margin = scenario.planner.safety_margin
    best: tuple[float, str, float, int, float] | None = None  # clearance, id, t, piece, used
    for sam, t0 in sites:
        t, east, north = _track_from(tr, t0)
        if t.shape[0] == 0:
            continue
        d, f = _track_distance(east, north, sam.position_m)
        j = int(np.argmin(d))
        clearance = float(d[j]) - sam.range_m
        if best is None or clearance < best[0]:
            safe = sam.safe_radius_m(margin)
            used = (safe - float(d[j])) / (safe - sam.range_m) if safe > sam.range_m else math.nan
            t_at = float(t[j]) + (float(f[j]) * float(t[j + 1] - t[j]) if j + 1 < t.shape[0] else 0)
            i = min(int(np.searchsorted(tr.t_s, t_at)), tr.n_samples - 1)
            best = (clearance, sam.id, t_at, i, used)
    if best is None:
        return CheckResult(
            tr.vehicle_id, "nfz_clearance", True, math.inf, 0.0, "m", None, "no site in time"
        )
    clearance, sid, t_at, i, used = best
    if clearance < 0:
        share = f"inside the true range by {-clearance:.1f} m"
    elif math.isnan(used):
        share = "safety margin 0"
    else:
        share = f"{max(used, 0.0):.1%} of the safety margin used"
    where = _where(tr, min(i, tr.n_samples - 1))
    detail = f"closest to {sid} at t={t_at:.1f} s near {where}; {share}"
    return CheckResult(
        tr.vehicle_id, "nfz_clearance", clearance > 0.0, clearance, 0.0, "m", t_at, detail
    )


def _xtrack_limits(af: Airframe) -> tuple[float, float]:
    leg = float(getattr(af, "max_xtrack_leg_m", DEFAULT_XTRACK_LEG_M))
    arc = float(getattr(af, "max_xtrack_arc_m", DEFAULT_XTRACK_ARC_M))
    return leg, arc


def check_tracking(
    tr: Trace, plan: MissionPlan, af: Airframe, *, follow_arcs: bool = True
) -> CheckResult:
    t = tr.t_s
    leg_lim, arc_lim = _xtrack_limits(af)
    e = np.abs(tr.xtrack_m)
    vplan = plan.vehicle(tr.vehicle_id)
    replans = sorted(ev.t_s for ev in tr.events if ev.kind == "replan")
    # The limit of each sample: the leg limit on a line of the flown plan, the arc limit on an
    # arc. After a re-plan the active segment belongs to a plan the log does not hold: arc limit.
    seg = np.nan_to_num(tr.segment, nan=-1.0).astype(np.int64)
    is_arc = np.array([type(s).__name__ == "Arc" for s in vplan.segments] + [True])
    lim = np.full(t.shape, arc_lim)  # waypoint mode: legs of the turning polygon, arc limit
    if follow_arcs:
        lim = np.where(is_arc[np.clip(seg, -1, len(vplan.segments))], arc_lim, leg_lim)
    if replans:
        lim = np.where(t >= replans[0], arc_lim, lim)
    counted = np.ones(t.shape, dtype=bool)
    for t0 in [float(t[0]) if t.size else 0.0, *replans]:
        k0 = int(np.searchsorted(t, t0))
        cap = np.nonzero((e[k0:] <= 0.5 * leg_lim) | (t[k0:] >= t0 + CAPTURE_TIMEOUT_S))[0]
        k1 = k0 + int(cap[0]) if cap.size else t.shape[0]
        counted[k0:k1] = False
    if not counted.any():  # the trace ends before the path was captured: nothing to judge
        return CheckResult(
            tr.vehicle_id,
            "tracking",
            True,
            math.nan,
            leg_lim,
            "m",
            None,
            f"not judged: the trace ({tr.duration_s:.0f} s) ends before the path was captured",
        )
    ratio = np.where(counted, e / lim, 0.0)
    i = int(np.argmax(ratio))
    rms = float(np.sqrt(np.mean(tr.xtrack_m[counted] ** 2)))
    passed = bool(ratio[i] <= 1.0)
    detail = (
        f"RMS {rms:.1f} m over {float(np.sum(counted)) / max(t.shape[0], 1):.0%} of the samples "
        f"(after capture); limits {leg_lim:g} m on legs, {arc_lim:g} m on arcs; worst at "
        f"{_where(tr, i)}"
    )
    return CheckResult(
        tr.vehicle_id, "tracking", passed, float(e[i]), float(lim[i]), "m", float(t[i]), detail
    )


def check_arrival(tr: Trace, scenario: Scenario, plan: MissionPlan) -> CheckResult:
    vplan = plan.vehicle(tr.vehicle_id)
    try:
        target = scenario.target(vplan.target_id).position_m
    except StopIteration:
        target = vplan.end_m
    radius = scenario.mission.capture_radius_m
    d, f = _track_distance(tr.east_m, tr.north_m, target)
    j = int(np.argmin(d))
    t_at = _interp_time(tr, min(j, max(tr.n_samples - 2, 0)), float(f[j]))
    passed = bool(d[j] <= radius)
    if tr.end.reason is EndReason.ARRIVED:
        detail = (
            f"arrived at {vplan.target_id} at t={tr.end.t_s:.1f} s "
            f"(ETA {vplan.eta_s:.1f} s, {tr.end.t_s - vplan.eta_s:+.1f} s)"
        )
    else:
        detail = f"closest to {vplan.target_id} at t={t_at:.1f} s; run ended {tr.end.reason}"
    return CheckResult(tr.vehicle_id, "arrival", passed, float(d[j]), radius, "m", t_at, detail)


def check_envelope(tr: Trace, plan: MissionPlan) -> CheckResult:
    eta = plan.vehicle(tr.vehicle_id).eta_s
    timeout = 1.5 * eta + 60.0
    bad = [c for c in STATE_COLUMNS if not np.all(np.isfinite(getattr(tr, c)))]
    passed = tr.end.reason is EndReason.ARRIVED and not bad
    detail = str(tr.end.reason) + (f": {tr.end.detail}" if tr.end.detail else "")
    if bad:
        detail += f"; non-finite values in {', '.join(bad)}"
    return CheckResult(
        tr.vehicle_id, "envelope", passed, tr.end.t_s, timeout, "s", tr.end.t_s, detail
    )


def check_eta(tr: Trace, scenario: Scenario, plan: MissionPlan) -> CheckResult:
    eta = plan.vehicle(tr.vehicle_id).eta_s
    tol = scenario.mission.arrival_tolerance_s
    if tr.end.reason is not EndReason.ARRIVED:
        return CheckResult(
            tr.vehicle_id, "rendezvous", False, math.nan, tol, "s", None, "did not arrive"
        )
    dt = tr.end.t_s - eta
    return CheckResult(
        tr.vehicle_id,
        "rendezvous",
        abs(dt) <= tol,
        abs(dt),
        tol,
        "s",
        tr.end.t_s,
        f"arrived at t={tr.end.t_s:.1f} s, planned ETA {eta:.1f} s ({dt:+.1f} s)",
    )


def check_rendezvous_spread(
    traces: Sequence[Trace], scenario: Scenario, plan: MissionPlan, truncated: bool
) -> CheckResult:
    tol = scenario.mission.arrival_tolerance_s
    by_plan = {vp.vehicle_id for vp in plan.vehicles}
    known = [tr for tr in traces if _end_known(tr, truncated)]
    arrived = {tr.vehicle_id: tr.end.t_s for tr in known if tr.end.reason is EndReason.ARRIVED}
    missing = [v.id for v in scenario.vehicles if v.id not in arrived and v.id in by_plan]
    if missing:
        return CheckResult(
            None,
            "rendezvous",
            False,
            math.nan,
            tol,
            "s",
            None,
            f"not arrived: {', '.join(missing)}",
        )
    order = sorted(arrived, key=lambda k: arrived[k])
    first, last = order[0], order[-1]
    spread = arrived[last] - arrived[first]
    return CheckResult(
        None,
        "rendezvous",
        spread <= tol,
        spread,
        tol,
        "s",
        arrived[last],
        f"arrivals from {first} at t={arrived[first]:.1f} s to {last} at t={arrived[last]:.1f} s",
    )


# ---------------------------------------------------------------------------------------------
# the run


def check_run(
    scenario: Scenario,
    plan: MissionPlan,
    traces: Sequence[Trace],
    *,
    truncated: bool = False,
    airframes: Mapping[str, Airframe] | None = None,
) -> Verdict:
    """Every check of every vehicle, then the mission's; in scenario order, deterministic.

    ``airframes`` (vehicle id → card with overrides, as flown; a run log records them) replaces
    reading the cards again, so a review judges against the limits the run had.
    """
    by_id = {tr.vehicle_id: tr for tr in traces}
    results: list[CheckResult] = []
    follow_arcs = scenario.sim.follow == "arcs"
    planned = {vp.vehicle_id for vp in plan.vehicles}
    for vehicle in scenario.vehicles:
        if vehicle.id not in planned:  # a vehicle the plan gives no flight
            continue
        tr = by_id.get(vehicle.id)
        if tr is None:
            if not truncated:
                results.append(
                    CheckResult(vehicle.id, "envelope", False, math.nan, math.nan, "s", None,
                                "no trace")
                )  # fmt: skip
            continue
        af = (airframes or {}).get(vehicle.id) or vehicle_airframe(scenario, vehicle)
        if tr.n_samples >= 1:
            results.append(check_turn_rate(tr, vehicle, af))
            results.append(check_bank(tr, af))
            results.append(check_nfz_clearance(tr, scenario))
            results.append(check_tracking(tr, plan, af, follow_arcs=follow_arcs))
        if not _end_known(tr, truncated):
            continue
        if tr.n_samples >= 1:
            results.append(check_arrival(tr, scenario, plan))
        results.append(check_envelope(tr, plan))
        if scenario.mission.rendezvous:
            results.append(check_eta(tr, scenario, plan))
    if scenario.mission.rendezvous and len(plan.vehicles) > 1:
        results.append(check_rendezvous_spread(traces, scenario, plan, truncated))
    return Verdict(scenario=scenario.name, checks=tuple(results), truncated=truncated)


# ---------------------------------------------------------------------------------------------
# JSON (non-finite numbers are null: strict JSON has no NaN or infinity)


def _num(x: float | None) -> float | None:
    return x if x is not None and math.isfinite(x) else None


def verdict_to_dict(v: Verdict) -> dict[str, Any]:
    return {
        "format": VERDICT_FORMAT,
        "scenario": v.scenario,
        "passed": v.passed,
        "truncated": v.truncated,
        "failing": list(v.failing),
        "checks": [
            {
                "vehicle": c.vehicle,
                "check": c.check,
                "passed": c.passed,
                "value": _num(c.value),
                "limit": _num(c.limit),
                "unit": c.unit,
                "t_s": _num(c.t_s),
                "detail": c.detail,
            }
            for c in v.checks
        ],
    }


def _float(x: Any) -> float:
    return math.nan if x is None else float(x)


def verdict_from_dict(d: Mapping[str, Any]) -> Verdict:
    if d.get("format") != VERDICT_FORMAT:
        raise ValueError(f"not a {VERDICT_FORMAT} document")
    return Verdict(
        scenario=str(d["scenario"]),
        truncated=bool(d.get("truncated", False)),
        checks=tuple(
            CheckResult(
                vehicle=c["vehicle"],
                check=str(c["check"]),
                passed=bool(c["passed"]),
                value=_float(c["value"]),
                limit=_float(c["limit"]),
                unit=str(c["unit"]),
                t_s=None if c["t_s"] is None else float(c["t_s"]),
                detail=str(c["detail"]),
            )
            for c in d["checks"]
        ),
    )
