"""Arrival checks: whether and when each vehicle reached its target, and how the run ended.

- ``arrival``: closest approach of the track to the target within the capture radius.
- ``envelope``: the run ended ``arrived`` (not crashed, stalled, diverged, trim failure, error,
  timeout) with every column of the flown state (``STATE_COLUMNS``) finite.
- ``arrival_time`` (every mission): the vehicle's arrival against its planned ETA, limit the
  mission's ``arrival_tolerance_s`` (every vehicle flies to its ETA, rendezvous or not).
- ``rendezvous`` (rendezvous missions of more than one vehicle, ``vehicle=None``): the spread of
  the arrival times against the same tolerance.

A vehicle that did not arrive fails ``arrival`` and ``envelope``; its arrival time, and a
rendezvous it is missing from, are not judged (``verdict.not_applicable``: no row with no value).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..plan import MissionPlan
from ..scenario.model import Scenario
from ..trace import EndReason, Trace
from ..verdict import CheckResult, not_applicable
from .common import end_known, interp_time, track_distance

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


def check_arrival(tr: Trace, scenario: Scenario, plan: MissionPlan) -> CheckResult:
    vplan = plan.vehicle(tr.vehicle_id)
    try:
        target = scenario.target(vplan.target_id).position_m
    except StopIteration:
        target = vplan.end_m
    radius = scenario.mission.capture_radius_m
    d, f = track_distance(tr.east_m, tr.north_m, target)
    j = int(np.argmin(d))
    t_at = interp_time(tr, min(j, max(tr.n_samples - 2, 0)), float(f[j]))
    passed = bool(d[j] <= radius)
    if tr.end.reason is EndReason.ARRIVED:
        detail = (
            f"arrived at {vplan.target_id} at t={tr.end.t_s:.1f} s "
            f"(ETA {vplan.eta_s:.1f} s, {tr.end.t_s - vplan.eta_s:+.1f} s)"
        )
    else:
        detail = f"closest to {vplan.target_id} at t={t_at:.1f} s; run ended {tr.end.reason}"
    return CheckResult(tr.vehicle_id, "arrival", passed, float(d[j]), radius, "m", t_at, detail)


def envelope_timeout_s(plan: MissionPlan, vehicle_id: str) -> float:
    """The envelope's limit: how long a flight may last (the simulator stops it then too)."""
    return 1.5 * plan.vehicle(vehicle_id).eta_s + 60.0


def check_envelope(tr: Trace, plan: MissionPlan) -> CheckResult:
    timeout = envelope_timeout_s(plan, tr.vehicle_id)
    bad = [c for c in STATE_COLUMNS if not np.all(np.isfinite(getattr(tr, c)))]
    passed = tr.end.reason is EndReason.ARRIVED and not bad
    detail = str(tr.end.reason) + (f": {tr.end.detail}" if tr.end.detail else "")
    if bad:
        detail += f"; non-finite values in {', '.join(bad)}"
    return CheckResult(
        tr.vehicle_id, "envelope", passed, tr.end.t_s, timeout, "s", tr.end.t_s, detail
    )


def check_arrival_time(tr: Trace, scenario: Scenario, plan: MissionPlan) -> CheckResult:
    eta = plan.vehicle(tr.vehicle_id).eta_s
    tol = scenario.mission.arrival_tolerance_s
    if tr.end.reason is not EndReason.ARRIVED:  # the envelope row fails, saying how it ended
        return not_applicable(tr.vehicle_id, "arrival_time", "did not arrive: no arrival time")
    dt = tr.end.t_s - eta
    return CheckResult(
        tr.vehicle_id,
        "arrival_time",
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
    known = [tr for tr in traces if end_known(tr, truncated)]
    arrived = {tr.vehicle_id: tr.end.t_s for tr in known if tr.end.reason is EndReason.ARRIVED}
    missing = [v.id for v in scenario.vehicles if v.id not in arrived and v.id in by_plan]
    if missing:  # each one's envelope row fails (or the log is truncated), saying why
        return not_applicable(
            None, "rendezvous", f"not arrived: {', '.join(missing)}: no spread of arrivals"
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
