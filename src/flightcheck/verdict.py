"""The verdict of a run: ``CheckResult`` rows, the ``Verdict`` that gathers them, their JSON.

One record per check and vehicle (``vehicle=None`` for a mission-level check, null in the JSON,
named ``MISSION_ID`` wherever a row is shown: tables, log events, Rerun; the loader keeps the
name from vehicles); ``passed`` is exactly ``value <= limit`` (``> limit`` for clearances and
separation; a separation row that only informs passes whatever its value, see
``checks.separation``), the limit being the threshold applied.
A check the data cannot support (a foreign log without attitude has no bank to judge) is a
**not applicable** record (``applicable=False``, made by ``not_applicable``): neither passed nor
failed (``passed`` is False in the record, value and limit NaN, the detail says why), left out of
``passed`` and ``failing`` of the verdict, which lists it in ``not_applicable`` instead. A row
that is applicable always shows a number (never NaN): what cannot be judged is n/a.
``CHECK_NAMES`` are the checks there are, in the order the checker runs them (scenario
``[expect]`` tables name them). ``verdict_to_dict`` writes the ``flightcheck.verdict/2`` JSON
(docs/checks-and-log.md gives its schema: every row has a ``status``, and ``passed`` is null for
an n/a row); ``verdict_from_dict`` reads it and the ``/1`` of before (n/a rows there: ``"passed":
false`` beside ``"status": "n/a"``). Non-finite numbers are null (strict JSON has no NaN or
infinity).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

VERDICT_FORMAT = "flightcheck.verdict/2"
VERDICT_FORMATS_READ = (VERDICT_FORMAT, "flightcheck.verdict/1")  # /1: n/a rows "passed": false
CHECK_NAMES = (
    "turn_rate",
    "bank",
    "nfz_clearance",
    "tracking",
    "arrival",
    "envelope",
    "arrival_time",
    "rendezvous",
    "separation",
)
MISSION_ID = "mission"  # the name of a mission-level row (``vehicle=None``) where it is shown
ABOVE_LIMIT = ("nfz_clearance", "separation")  # checks whose value must stay above the limit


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
    applicable: bool = True  # False: the data cannot support the check (see ``not_applicable``)

    @property
    def status(self) -> str:
        """``"pass"``, ``"fail"`` or ``"n/a"`` (the JSON and the tables)."""
        if not self.applicable:
            return STATUS_NA
        return "pass" if self.passed else "fail"

    @property
    def margin(self) -> float:
        """How far the value is on the passing side of the limit (negative: past it), in the
        row's unit; NaN where either is unknown."""
        if self.check in ABOVE_LIMIT:
            return self.value - self.limit
        return self.limit - self.value

    @property
    def subject(self) -> str:
        """Who the row is about, as shown: the vehicle id, or ``MISSION_ID``."""
        return self.vehicle if self.vehicle is not None else MISSION_ID


STATUS_NA = "n/a"


def not_applicable(vehicle: str | None, check: str, reason: str) -> CheckResult:
    """The record of a check the data cannot support: not passed, not failed, ``reason`` why."""
    return CheckResult(
        vehicle, check, False, math.nan, math.nan, "", None, reason, applicable=False
    )


@dataclass(frozen=True)
class Verdict:
    scenario: str
    checks: tuple[CheckResult, ...]
    truncated: bool = False

    @property
    def passed(self) -> bool:
        """Not truncated and every applicable check passed (not-applicable ones are not counted)."""
        return not self.truncated and all(c.passed for c in self.checks if c.applicable)

    @property
    def failing(self) -> tuple[str, ...]:
        """Names of the applicable checks that failed (each once, sorted)."""
        return tuple(sorted({c.check for c in self.checks if c.applicable and not c.passed}))

    @property
    def not_applicable(self) -> tuple[str, ...]:
        """Names of the checks reported not applicable (each once, sorted)."""
        return tuple(sorted({c.check for c in self.checks if not c.applicable}))

    def for_vehicle(self, vehicle: str | None) -> tuple[CheckResult, ...]:
        """The rows of one vehicle (``None``: the mission's)."""
        return tuple(c for c in self.checks if c.vehicle == vehicle)


def rows_with_nan(v: Verdict) -> tuple[CheckResult, ...]:
    """The rows of ``v`` that carry NaN — an applicable row whose value or limit is NaN, or any
    row whose detail shows one. None should: a check with no value is not applicable."""
    return tuple(
        c
        for c in v.checks
        if (c.applicable and (math.isnan(c.value) or math.isnan(c.limit)))
        or _NAN_WORD.search(c.detail)
    )


_NAN_WORD = re.compile(r"\bnan\b", re.IGNORECASE)


def _num(x: float | None) -> float | None:
    return x if x is not None and math.isfinite(x) else None


def _check_dict(c: CheckResult) -> dict[str, Any]:
    return {
        "vehicle": c.vehicle,
        "check": c.check,
        "status": c.status,
        "passed": c.passed if c.applicable else None,
        "value": _num(c.value),
        "limit": _num(c.limit),
        "unit": c.unit,
        "t_s": _num(c.t_s),
        "detail": c.detail,
    }


def verdict_to_dict(v: Verdict) -> dict[str, Any]:
    return {
        "format": VERDICT_FORMAT,
        "scenario": v.scenario,
        "passed": v.passed,
        "truncated": v.truncated,
        "failing": list(v.failing),
        "not_applicable": list(v.not_applicable),
        "checks": [_check_dict(c) for c in v.checks],
    }


def _float(x: Any) -> float:
    return math.nan if x is None else float(x)


def _check_from_dict(c: Mapping[str, Any]) -> CheckResult:
    applicable = c.get("status") != STATUS_NA  # /1 and /2 alike
    return CheckResult(
        vehicle=c["vehicle"],
        check=str(c["check"]),
        passed=applicable and bool(c["passed"]),
        value=_float(c["value"]),
        limit=_float(c["limit"]),
        unit=str(c["unit"]),
        t_s=None if c["t_s"] is None else float(c["t_s"]),
        detail=str(c["detail"]),
        applicable=applicable,
    )


def verdict_from_dict(d: Mapping[str, Any]) -> Verdict:
    if d.get("format") not in VERDICT_FORMATS_READ:
        raise ValueError(f"not a {VERDICT_FORMAT} (or /1) document")
    return Verdict(
        scenario=str(d["scenario"]),
        truncated=bool(d.get("truncated", False)),
        checks=tuple(_check_from_dict(c) for c in d["checks"]),
    )


# Checks that pass when the value exceeds the limit (clearances, separation); every other check
# passes when the value is at most the limit.
AT_LEAST_CHECKS = ("nfz_clearance", "separation")


def margin(c: CheckResult) -> float:
    """How far the value lies on the passing side of the limit, in the check's unit (< 0: on
    the failing side); NaN for a not-applicable row or a value that is not a number."""
    if not c.applicable:
        return math.nan
    return c.value - c.limit if c.check in AT_LEAST_CHECKS else c.limit - c.value
