"""A scenario's outcome in a suite: its verdict against its ``[expect]``, in words; and where the
suite's outcome is kept (``regress.json``, ``flightcheck.regress/1``).

No flight here: the regress runner and the report's index both read it.
"""

from __future__ import annotations

from ..scenario.model import Expect
from ..verdict import Verdict

REGRESS_FORMAT = "flightcheck.regress/1"
REGRESS_FILE = "regress.json"  # the suite's outcome, beside the logs (``regress --out``)


def expectation_met(expect: Expect, verdict: Verdict) -> bool:
    if expect.passed:
        return verdict.passed
    if verdict.passed:
        return False
    return not expect.failing or set(verdict.failing) == set(expect.failing)


def describe_expect(expect: Expect) -> str:
    if expect.passed:
        return "pass"
    return f"fail ({', '.join(expect.failing)})" if expect.failing else "fail"


def describe_outcome(v: Verdict) -> str:
    if v.passed:
        return "pass"
    if not v.failing:
        return "fail (truncated)" if v.truncated else "fail"
    return f"fail ({', '.join(v.failing)})"
