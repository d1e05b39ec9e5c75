"""Pass probabilities: Clopper–Pearson intervals, requirements ``CHECK>=P``, and the confidence
sequence that decides them under repeated looks.

With ``k`` passes in ``n`` runs, the two-sided Clopper–Pearson interval at confidence ``c``
inverts two binomial tests (its bounds are quantiles of Beta(k, n−k+1) and Beta(k+1, n−k)). A
requirement is **met** when the lower bound is ≥ P, **not met** when the upper bound is < P,
else **undecided**: valid when the number of runs was fixed before any was looked at.

Looking after every run (``--until-decided``) needs bounds valid at every n at once. For a
requirement on P this uses the beta-binomial mixture martingale
M_n(p) = B(a + k, b + n − k) / (B(a, b) · p^k (1 − p)^(n − k)) with the prior Beta(a, b) of mean P
and weight a + b = 1 / min(P, 1 − P). Under the true p it is a non-negative martingale of mean 1,
so by Ville's inequality it ever reaches 1/α with probability ≤ α: the p with M_n(p) < 1/α form a
confidence sequence, and deciding met (not met) the first time it lies wholly above (below) P is
wrong with probability ≤ α = 1 − c, however many looks (docs/batch.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import UsageError
from ..verdict import CHECK_NAMES

MET, NOT_MET, UNDECIDED = "met", "not met", "undecided"
EVERY_CHECK = "all"  # a requirement on the run passing every check
CLOPPER_PEARSON = "clopper-pearson"
CONFIDENCE_SEQUENCE = "beta-binomial confidence sequence"


def clopper_pearson(k: int, n: int, confidence: float) -> tuple[float, float]:
    """The two-sided exact (Clopper–Pearson) interval of a pass probability: k passes in n."""
    from scipy.special import betaincinv

    if n == 0:
        return 0.0, 1.0
    alpha = 1.0 - confidence
    low = 0.0 if k == 0 else float(betaincinv(k, n - k + 1, alpha / 2.0))
    high = 1.0 if k == n else float(betaincinv(k + 1, n - k, 1.0 - alpha / 2.0))
    return low, high


def fixed_decision(low: float, high: float, p: float) -> str:
    """Met, not met or undecided, from an interval."""
    if low >= p:
        return MET
    return NOT_MET if high < p else UNDECIDED


# ---------------------------------------------------------------------------------------------
# The confidence sequence


def mixture_prior(p: float) -> tuple[float, float]:
    """The prior Beta(a, b) of the mixture for a requirement on ``p``: mean p, a + b =
    1 / min(p, 1 − p) (one expected failure at p = 0.99; uniform at p = 0.5)."""
    weight = 1.0 / min(p, 1.0 - p)
    return weight * p, weight * (1.0 - p)


def log_mixture_ratio(k: Any, n: Any, p0: float, prior: tuple[float, float]) -> Any:
    """log M_n(p0) for ``k`` passes in ``n`` runs (numbers or numpy arrays of them)."""
    from scipy.special import betaln, xlog1py, xlogy

    a, b = prior
    return betaln(a + k, b + n - k) - betaln(a, b) - xlogy(k, p0) - xlog1py(n - k, -p0)


def sequential_status(k: Any, n: Any, p: float, confidence: float) -> Any:
    """Per (k, n): 1 when the confidence sequence lies above ``p`` (met), −1 below (not met), 0
    otherwise (numbers or numpy arrays)."""
    import numpy as np

    log_m = log_mixture_ratio(k, n, p, mixture_prior(p))
    out = np.where(log_m >= math.log(1.0 / (1.0 - confidence)), 1, 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        below = np.asarray(k) < p * np.asarray(n)  # M_n ≤ 1 at k/n: never decided there
    return np.where(below, -out, out)


def sequence_bounds(k: int, n: int, p: float, confidence: float) -> tuple[float, float]:
    """The confidence sequence at (k, n) for a requirement on ``p``: {q : M_n(q) < 1/α}."""
    from scipy.optimize import brentq

    if n == 0:
        return 0.0, 1.0
    prior, threshold = mixture_prior(p), math.log(1.0 / (1.0 - confidence))

    def excess(q: float) -> float:
        return float(log_mixture_ratio(k, n, q, prior)) - threshold

    centre = k / n
    eps = 1e-15
    low = 0.0 if k == 0 or excess(eps) < 0 else brentq(excess, eps, centre, xtol=1e-12)
    high = 1.0 if k == n or excess(1 - eps) < 0 else brentq(excess, centre, 1 - eps, xtol=1e-12)
    return float(low), float(high)


# ---------------------------------------------------------------------------------------------
# Requirements


@dataclass(frozen=True)
class Requirement:
    """``--require CHECK>=P``: the pass probability of a check (``all``: of every check), for
    every vehicle (``vehicle`` None) or one (``VEHICLE.CHECK``; ``mission.CHECK``)."""

    text: str
    check: str
    vehicle: str | None
    p: float

    @property
    def subject(self) -> str:
        return self.check if self.vehicle is None else f"{self.vehicle}.{self.check}"


def parse_requirement(text: str, vehicle_ids: tuple[str, ...]) -> Requirement:
    """``[VEHICLE.]CHECK>=P`` (P a fraction or a percentage); UsageError (one line)."""
    what, sep, value = (part.strip() for part in text.partition(">="))
    if not sep or not what or not value:
        raise UsageError(f'--require {text}: expected CHECK>=P (e.g. "turn_rate>=0.99")')
    vehicle, _, check = what.rpartition(".")
    checks = (*CHECK_NAMES, EVERY_CHECK)
    if check not in checks:
        raise UsageError(f"--require {text}: {check}: not a check (one of: {', '.join(checks)})")
    if vehicle and vehicle not in (*vehicle_ids, "mission"):
        ids = ", ".join((*vehicle_ids, "mission"))
        raise UsageError(f'--require {text}: no vehicle "{vehicle}" (ids: {ids})')
    if vehicle and check == EVERY_CHECK:
        raise UsageError(f"--require {text}: {EVERY_CHECK} is about whole runs, not one vehicle")
    p = _probability(text, value)
    return Requirement(text, check, vehicle or None, p)


def _probability(text: str, value: str) -> float:
    try:
        p = float(value[:-1]) / 100.0 if value.endswith("%") else float(value)
    except ValueError:
        raise UsageError(f"--require {text}: {value}: not a probability") from None
    if not 0.0 < p < 1.0:
        raise UsageError(
            f"--require {text}: P must be within (0, 1): no number of runs shows a probability "
            "of 1 (or 0)"
        )
    return p


@dataclass(frozen=True)
class Decision:
    """A requirement's state after ``runs`` judged runs with ``passes``: ``status`` is met, not
    met or undecided, on the bounds ``low``..``high`` of ``method``."""

    requirement: Requirement
    status: str
    runs: int
    passes: int
    method: str
    low: float
    high: float
    decided_at: int | None = None  # runs recorded when the sequence decided it


def decide_fixed(req: Requirement, passes: int, runs: int, confidence: float) -> Decision:
    """The decision of a campaign of a fixed number of runs (Clopper–Pearson)."""
    low, high = clopper_pearson(passes, runs, confidence)
    status = fixed_decision(low, high, req.p)
    return Decision(req, status, runs, passes, CLOPPER_PEARSON, low, high)


def decide_sequential(req: Requirement, passes: int, runs: int, confidence: float) -> Decision:
    """The confidence sequence's decision after ``runs`` judged runs: met or not met when it lies
    wholly on one side of P (the first such decision is the campaign's: ``campaign_tally``)."""
    low, high = sequence_bounds(passes, runs, req.p, confidence)
    side = int(sequential_status(passes, runs, req.p, confidence))
    status = {1: MET, -1: NOT_MET}.get(side, UNDECIDED)
    return Decision(req, status, runs, passes, CONFIDENCE_SEQUENCE, low, high)
