"""The flight task regress and sweep send, and the flat summary of one run.

``fly_job`` plans, flies, checks (and logs) one scenario through ``run.run_scenario`` and
reduces the result to a ``RunSummary`` — a small picklable record of the metrics, never the
traces; ``fly_tasks`` makes the engine's tasks for a list of scenarios.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..run import RunResult, run_scenario
from ..scenario.model import Scenario
from ..verdict import CheckResult, Verdict
from .engine import Task, task_ref


@dataclass(frozen=True)
class FlyJob:
    """Payload of ``fly_job``: a scenario (already varied) and where to write its MCAP, if any."""

    scenario: Scenario
    log_path: str | None = None


@dataclass(frozen=True)
class RunSummary:
    """One run reduced to numbers (issue 6 §2); mission-wide values are the worst vehicle's.

    Where a check measures the quantity, the number is the check's (so a row's metrics and its
    pass/fail agree): turn rate and its limit (the flight path's, over the check's window, limit +
    tolerance), bank, clearance to the true range, cross-track error after capture.
    """

    scenario: str
    verdict: Verdict
    planned_length_m: float  # sum over vehicles of the planned path length
    planned_eta_s: float  # latest planned arrival
    max_turn_rate_dps: float  # turn_rate check value (largest ratio to its limit)
    turn_rate_limit_dps: float  # the limit applied there
    time_over_limit_s: float  # longest time a vehicle spent above its turn-rate limit
    max_bank_deg: float  # bank check value
    min_clearance_m: float  # nfz_clearance value: distance to a SAM's true range (< 0: inside)
    arrival_error_s: float  # largest |arrival − planned ETA|; NaN when a vehicle did not arrive
    arrival_spread_s: float  # latest − earliest arrival; NaN when a vehicle did not arrive
    xtrack_rms_m: float  # RMS cross-track error after capture (worst vehicle)
    xtrack_max_m: float  # tracking check value
    flight_time_s: float  # longest flight
    end: str  # each vehicle's end reason, ";"-joined in vehicle order
    log_path: str | None = None

    @property
    def passed(self) -> bool:
        return self.verdict.passed

    def check_passed(self, check: str) -> bool | None:
        """Whether every vehicle passed ``check`` (None: the verdict has no such check, or it is
        not applicable to any)."""
        results = [c.passed for c in self.verdict.checks if c.check == check and c.applicable]
        return all(results) if results else None


def fly_job(job: FlyJob) -> RunSummary:
    """Plan, fly, check (and log) one scenario; return its summary (runs in the run process)."""
    return summarize(run_scenario(job.scenario, log_path=job.log_path, processes=1))


_ABOVE = re.compile(r"above limit for ([0-9.]+) s")
_RMS = re.compile(r"RMS ([0-9.]+) m")


def _worst(values: Sequence[float], pick: Callable[..., float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return pick(finite) if finite else math.nan


def summarize(result: RunResult) -> RunSummary:
    """Reduce a ``RunResult`` to a ``RunSummary`` (see its fields)."""
    verdict = result.verdict

    def of(check: str) -> list[CheckResult]:  # the rows judged (an n/a row has no value)
        return [
            c for c in verdict.checks if c.check == check and c.vehicle is not None and c.applicable
        ]

    turn = of("turn_rate")
    worst_turn = max(turn, key=lambda c: c.value / c.limit if c.limit else math.inf, default=None)
    over = [float(m.group(1)) if (m := _ABOVE.search(c.detail)) else 0.0 for c in turn]
    rms = []
    for c in of("tracking"):
        m = _RMS.search(c.detail)
        rms.append(float(m.group(1)) if m else math.nan)
    eta = {v.vehicle_id: v.eta_s for v in result.plan.vehicles}
    arrivals = {tr.vehicle_id: tr.end.t_s for tr in result.traces if tr.end.ok}
    all_arrived = bool(result.traces) and len(arrivals) == len(result.traces)
    errors = [abs(t - eta[v]) for v, t in arrivals.items() if v in eta]
    return RunSummary(
        scenario=verdict.scenario,
        verdict=verdict,
        planned_length_m=math.fsum(v.length_m for v in result.plan.vehicles),
        planned_eta_s=max((v.eta_s for v in result.plan.vehicles), default=math.nan),
        max_turn_rate_dps=worst_turn.value if worst_turn else math.nan,
        turn_rate_limit_dps=worst_turn.limit if worst_turn else math.nan,
        time_over_limit_s=max(over, default=math.nan),
        max_bank_deg=_worst([c.value for c in of("bank")], max),
        min_clearance_m=_worst([c.value for c in of("nfz_clearance")], min),
        arrival_error_s=max(errors) if all_arrived and errors else math.nan,
        arrival_spread_s=(
            max(arrivals.values()) - min(arrivals.values()) if all_arrived else math.nan
        ),
        xtrack_rms_m=_worst(rms, max),
        xtrack_max_m=_worst([c.value for c in of("tracking")], max),
        flight_time_s=max((tr.end.t_s for tr in result.traces), default=math.nan),
        end=";".join(str(tr.end.reason) for tr in result.traces),
        log_path=result.log_path,
    )


def fly_tasks(
    scenarios: Sequence[Scenario], log_paths: Sequence[str | None] | None = None
) -> list[Task]:
    """``fly_job`` tasks for ``scenarios`` (index = position), optionally each with its log."""
    paths = list(log_paths) if log_paths is not None else [None] * len(scenarios)
    return [
        Task(i, task_ref(fly_job), FlyJob(s, p), cost=flight_cost(s))
        for i, (s, p) in enumerate(zip(scenarios, paths, strict=True))
    ]


def flight_cost(scenario: Scenario) -> float:
    """A rough run-time estimate for scheduling: vehicles × the longest start–target distance."""
    starts = [v.position_m for v in scenario.vehicles]
    goals = [t.position_m for t in scenario.targets]
    far = max((math.dist(a, b) for a in starts for b in goals), default=0.0)
    return len(starts) * far
