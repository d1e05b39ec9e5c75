"""The verdict of a run: ``CheckResult`` rows, the ``Verdict`` that gathers them, their JSON.

One record per check and vehicle (``vehicle=None`` for a mission-level check); ``passed`` is
exactly ``value <= limit`` (``> limit`` for clearances), the limit being the threshold applied.
``CHECK_NAMES`` are the checks there are, in the order the checker runs them (scenario
``[expect]`` tables name them). ``verdict_to_dict`` / ``verdict_from_dict`` are the
``flightcheck.verdict/1`` JSON format, in which non-finite numbers are null (strict JSON has no
NaN or infinity).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

VERDICT_FORMAT = "flightcheck.verdict/1"
CHECK_NAMES = (
    "turn_rate",
    "bank",
    "nfz_clearance",
    "tracking",
    "arrival",
    "envelope",
    "arrival_time",
    "rendezvous",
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
