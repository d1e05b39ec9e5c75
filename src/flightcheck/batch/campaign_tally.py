"""A campaign's counts, kept as the runs are recorded (in run order): per check, per vehicle ×
check and for every check at once, and the requirements' decisions.

Per check, a run is *judged* when the check has an applicable row for some vehicle, and passes
when every applicable row passes; a check whose rows are all not applicable counts as *n/a*
(neither pass nor fail); a check absent from a run's verdict is not counted. A run that did not
complete (crash, time limit, lost worker) has no verdict and counts as judged and failed for
every check: the campaign cannot show it held. Only counts are kept, never the runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from ..verdict import CHECK_NAMES, STATUS_NA, CheckResult, Verdict
from .stats import (
    EVERY_CHECK,
    UNDECIDED,
    Decision,
    Requirement,
    clopper_pearson,
    decide_fixed,
    decide_sequential,
)


@dataclass
class Count:
    """Runs that had the check (``runs``), of which n/a and passed (mutable, one per key)."""

    runs: int = 0
    not_applicable: int = 0
    passes: int = 0

    def add(self, rows: Sequence[CheckResult]) -> None:
        self.runs += 1
        judged = [c for c in rows if c.status != STATUS_NA]
        if not judged:
            self.not_applicable += 1
        elif all(c.status == "pass" for c in judged):
            self.passes += 1


@dataclass(frozen=True)
class Rate:
    """One line of the table: runs, judged, n/a, passes, the pass rate and its interval."""

    check: str
    vehicle: str | None  # None: every vehicle
    runs: int
    judged: int
    not_applicable: int
    passes: int
    low: float
    high: float

    @property
    def rate(self) -> float | None:
        return self.passes / self.judged if self.judged else None

    def as_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"check": self.check}
        if self.vehicle is not None:
            d["vehicle"] = self.vehicle
        d |= {
            "runs": self.runs,
            "judged": self.judged,
            "not_applicable": self.not_applicable,
            "passes": self.passes,
            "fails": self.judged - self.passes,
            "pass_rate": self.rate,
            "ci_low": self.low,
            "ci_high": self.high,
        }
        return d


def _check_order(name: str) -> tuple[int, str]:
    order = (EVERY_CHECK, *CHECK_NAMES)
    return (order.index(name), "") if name in order else (len(order), name)


class Tallies:
    """The counts of the runs recorded so far, and with ``sequential`` each requirement's first
    decision by the confidence sequence."""

    def __init__(
        self, requirements: Sequence[Requirement], confidence: float, sequential: bool
    ) -> None:
        self.requirements = tuple(requirements)
        self.confidence, self.sequential = confidence, sequential
        self.runs = 0
        self.errors = 0  # runs without a verdict
        self.failed = 0  # runs that failed a check or did not complete
        self.by_check: dict[str, Count] = {EVERY_CHECK: Count()}
        self.by_vehicle: dict[tuple[str, str], Count] = {}
        self.decided: dict[int, Decision] = {}  # requirement index → its first decision
        self.units: dict[str, str] = {}  # each check's unit, as its rows give it

    def add(self, verdict: Verdict | None) -> None:
        """Count one run (``None``: it did not complete), then look at the requirements."""
        self.runs += 1
        if verdict is None:
            self.errors += 1
            self.failed += 1
        else:
            self.failed += not verdict.passed
            self.by_check[EVERY_CHECK].runs += 1
            self.by_check[EVERY_CHECK].passes += verdict.passed
            for name, rows in _group(verdict.checks, lambda c: c.check):
                self.by_check.setdefault(name, Count()).add(rows)
                if not self.units.get(name):
                    self.units[name] = next((c.unit for c in rows if c.unit), "")
            for (subject, name), rows in _group(verdict.checks, lambda c: (c.subject, c.check)):
                self.by_vehicle.setdefault((subject, name), Count()).add(rows)
        if self.sequential:
            for i, req in enumerate(self.requirements):
                if i not in self.decided:
                    runs, passes = self._judged(req)
                    d = decide_sequential(req, passes, runs, self.confidence)
                    if d.status != UNDECIDED:  # when: after this many runs recorded
                        self.decided[i] = dataclasses.replace(d, decided_at=self.runs)

    @property
    def all_decided(self) -> bool:
        return len(self.decided) == len(self.requirements)

    def _count(self, check: str, vehicle: str | None) -> Count:
        if vehicle is None:
            return self.by_check.get(check, Count())
        return self.by_vehicle.get((vehicle, check), Count())

    def _judged(self, req: Requirement) -> tuple[int, int]:
        c = self._count(req.check, req.vehicle)
        return c.runs - c.not_applicable + self.errors, c.passes

    def rate(self, check: str, vehicle: str | None = None) -> Rate:
        c = self._count(check, vehicle)
        judged = c.runs - c.not_applicable + self.errors
        low, high = clopper_pearson(c.passes, judged, self.confidence)
        runs = c.runs + self.errors
        return Rate(check, vehicle, runs, judged, c.not_applicable, c.passes, low, high)

    def check_rates(self) -> list[Rate]:
        """Every check seen, and every check at once first."""
        return [self.rate(name) for name in sorted(self.by_check, key=_check_order)]

    def vehicle_rates(self) -> list[Rate]:
        keys = sorted(self.by_vehicle, key=lambda k: (k[0], _check_order(k[1])))
        return [self.rate(check, vehicle) for vehicle, check in keys]

    def decisions(self) -> list[Decision]:
        """Each requirement's decision now: the sequence's first (``sequential``; undecided
        ones as they stand), else the fixed-n Clopper–Pearson decision."""
        out = []
        for i, req in enumerate(self.requirements):
            runs, passes = self._judged(req)
            if not self.sequential:
                out.append(decide_fixed(req, passes, runs, self.confidence))
            else:
                out.append(
                    self.decided.get(i) or decide_sequential(req, passes, runs, self.confidence)
                )
        return out


def _group(rows: Iterable[CheckResult], key: Any) -> list[tuple[Any, list[CheckResult]]]:
    groups: dict[Any, list[CheckResult]] = {}
    for c in rows:
        groups.setdefault(key(c), []).append(c)
    return list(groups.items())


def decision_dict(d: Decision) -> dict[str, Any]:
    """A decision in summary.json."""
    req = d.requirement
    return {
        "require": req.text,
        "check": req.check,
        "vehicle": req.vehicle,
        "p": req.p,
        "decision": d.status,
        "method": d.method,
        "runs": d.runs,
        "passes": d.passes,
        "low": d.low,
        "high": d.high,
        "decided_at_run": d.decided_at,
    }
