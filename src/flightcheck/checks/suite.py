"""``check_run``: every check of a flown mission (scenario, plan, traces) → its ``Verdict``.

Pure numpy; ``fly``, ``review``, ``regress`` and the tests all call it. Each family of checks
lives in its own module (``turn``, ``clearance``, ``tracking``, ``arrival``); this module runs them
per vehicle, in scenario order, then the mission's, deterministically.

A truncated log (``truncated=True``) is checked on what it holds; a vehicle whose end was not
recorded (``End.detail == END_UNKNOWN``) gets no arrival, envelope or arrival-time record. The
turn rate is judged relative to the scenario's steady ``[wind]`` (``steady_wind``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..airframe import Airframe, vehicle_airframe
from ..plan import MissionPlan
from ..planning.vehicles import steady_wind
from ..scenario.model import Scenario
from ..trace import Trace
from ..verdict import CheckResult, Verdict
from .arrival import check_arrival, check_arrival_time, check_envelope, check_rendezvous_spread
from .clearance import check_nfz_clearance
from .common import end_known
from .tracking import check_tracking
from .turn import check_bank, check_turn_rate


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
    wind = steady_wind(scenario)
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
            results.append(check_turn_rate(tr, vehicle, af, wind=wind))
            results.append(check_bank(tr, af))
            results.append(check_nfz_clearance(tr, scenario))
            results.append(check_tracking(tr, plan, af, follow_arcs=follow_arcs))
        if not end_known(tr, truncated):
            continue
        if tr.n_samples >= 1:
            results.append(check_arrival(tr, scenario, plan))
        results.append(check_envelope(tr, plan))
        results.append(check_arrival_time(tr, scenario, plan))
    if scenario.mission.rendezvous and len(plan.vehicles) > 1:
        results.append(check_rendezvous_spread(traces, scenario, plan, truncated))
    return Verdict(scenario=scenario.name, checks=tuple(results), truncated=truncated)
