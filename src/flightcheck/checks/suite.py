"""``check_run``: every check of a flown mission (scenario, plan, traces) → its ``Verdict``.

Pure numpy; ``fly``, ``review``, ``regress`` and the tests all call it. Each family of checks
lives in its own module (``turn``, ``clearance``, ``tracking``, ``arrival``, ``separation``); this
module runs them per vehicle, in scenario order, then the mission's (the rendezvous spread, the
separation between vehicles), deterministically.

A truncated log (``truncated=True``) is checked on what it holds; a vehicle whose end was not
recorded (``End.detail == END_UNKNOWN``) gets no arrival, envelope or arrival-time record. The
turn rate is judged relative to the scenario's steady ``[wind]`` (``steady_wind``).

``unsupported`` names the checks the data cannot support (vehicle id, or None for the mission's
checks → check name → why; a review of a foreign log fills it): each becomes a not-applicable
record in its place (``verdict.not_applicable``), never a pass; names the suite does not run are
ignored, so a reviewer may name checks that a later suite adds.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..airframe import Airframe
from ..plan import MissionPlan
from ..planning.vehicles import steady_wind
from ..scenario.airframes import vehicle_airframe
from ..scenario.model import Scenario
from ..trace import Trace
from ..verdict import CheckResult, Verdict, not_applicable
from .arrival import check_arrival, check_arrival_time, check_envelope, check_rendezvous_spread
from .clearance import check_nfz_clearance
from .common import end_known
from .separation import check_separation
from .tracking import check_tracking
from .turn import check_bank, check_turn_rate


def check_run(
    scenario: Scenario,
    plan: MissionPlan,
    traces: Sequence[Trace],
    *,
    truncated: bool = False,
    airframes: Mapping[str, Airframe] | None = None,
    unsupported: Mapping[str | None, Mapping[str, str]] | None = None,
) -> Verdict:
    """Every check of every vehicle, then the mission's; in scenario order, deterministic.

    ``airframes`` (vehicle id → card with overrides, as flown; a run log records them) replaces
    reading the cards again, so a review judges against the limits the run had. ``unsupported``:
    the checks to report not applicable instead of running them (see the module docstring).
    """
    by_id = {tr.vehicle_id: tr for tr in traces}
    results: list[CheckResult] = []

    def add(vehicle_id: str | None, name: str, check: Callable[..., CheckResult], *args: Any,
            **kwargs: Any) -> None:  # fmt: skip
        reason = (unsupported or {}).get(vehicle_id, {}).get(name)
        results.append(
            not_applicable(vehicle_id, name, reason) if reason else check(*args, **kwargs)
        )

    follow_arcs = scenario.sim.follow == "arcs"
    planned = {vp.vehicle_id for vp in plan.vehicles}
    wind = steady_wind(scenario)
    for vehicle in scenario.vehicles:
        if vehicle.id not in planned:  # a vehicle the plan gives no flight
            continue
        tr = by_id.get(vehicle.id)
        if tr is None:
            if not truncated:  # not flown: it ended before it started
                timeout = 1.5 * plan.vehicle(vehicle.id).eta_s + 60.0
                results.append(
                    CheckResult(vehicle.id, "envelope", False, 0.0, timeout, "s", None, "no trace")
                )
            continue
        af = (airframes or {}).get(vehicle.id) or vehicle_airframe(scenario, vehicle)
        vid = vehicle.id
        if tr.n_samples >= 1:
            add(vid, "turn_rate", check_turn_rate, tr, vehicle, af, wind=wind)
            add(vid, "bank", check_bank, tr, af)
            add(vid, "nfz_clearance", check_nfz_clearance, tr, scenario)
            add(vid, "tracking", check_tracking, tr, plan, af, follow_arcs=follow_arcs)
        if not end_known(tr, truncated):
            continue
        if tr.n_samples >= 1:
            add(vid, "arrival", check_arrival, tr, scenario, plan)
        add(vid, "envelope", check_envelope, tr, plan)
        add(vid, "arrival_time", check_arrival_time, tr, scenario, plan)
    if scenario.mission.rendezvous and len(plan.vehicles) > 1:
        add(None, "rendezvous", check_rendezvous_spread, traces, scenario, plan, truncated)
    if len(plan.vehicles) > 1:
        flown = [by_id[v.vehicle_id] for v in plan.vehicles if v.vehicle_id in by_id]
        add(None, "separation", check_separation, flown, scenario.mission)
    return Verdict(scenario=scenario.name, checks=tuple(results), truncated=truncated)
