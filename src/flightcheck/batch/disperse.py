"""Dispersions: ``--disperse KEY=DIST`` → one value per run, drawn from the run's index alone.

KEY is a sweep key (``sweep.field_type``: ``wind.speed_mps``, ``vehicle.<id>.heading_deg``,
``airframe.<field>``, …); a ``*`` id stands for every id, each drawn on its own. DIST is
``normal(mu,sigma)``, ``uniform(lo,hi)`` (integers from lo to hi inclusive on an integer
field), ``choice(a,b,…)`` (typed by the field) or a plain value (every run the same); ``+DIST``
adds the draw to the file's value, ``*DIST`` multiplies it; ``[lo,hi]`` after a ``normal`` or
``uniform`` truncates the distribution of the value the field gets (drawn by its inverse CDF:
not a clip). ``wind.seed`` and ``sim.seed`` are dispersed by default (``DEFAULT_SEEDS``).

Run ``i`` of ``--seed S`` draws the value of ``KEY`` from a numpy ``SeedSequence(S, spawn_key=(i,
*KEY))``: the same whatever the worker count, the order runs finish in, and whatever else is
dispersed. Values are applied by the sweep's one key path (``sweep.apply_value``).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

from ..errors import UsageError
from ..scenario.model import Scenario
from .sweep import (
    SEED_KEYS,
    Value,
    apply_value,
    current_value,
    expand_key,
    field_type,
    format_value,
    parse_value,
    scalar_kind,
)

OPTION = "--disperse"
SEED_RANGE = (1, 2**31 - 2)  # JSBSim's random seed is an int; 0 means "use sim.seed" (vehicle)
DEFAULT_SEEDS = tuple(f"{key}=uniform({SEED_RANGE[0]},{SEED_RANGE[1]})" for key in SEED_KEYS)
MIN_MASS = 1e-9  # truncation bounds that keep less of the distribution than this are refused
_FORM = re.compile(
    r"(?P<rel>[+*]?)(?P<form>normal|uniform|choice)\((?P<args>[^()]*)\)"
    r"(?:\[(?P<lo>[^\[\],]*),(?P<hi>[^\[\],]*)\])?"
)


@dataclass(frozen=True)
class Dispersion:
    """How one field (no ``*``) is drawn: ``form`` with its numbers or choices, maybe relative to
    the file's value, maybe truncated."""

    key: str
    text: str  # DIST as given
    form: str  # "normal", "uniform", "choice" or "value"
    kind: str  # the field's kind (sweep.scalar_kind, without "?")
    numbers: tuple[float, float] = (math.nan, math.nan)  # (mu, sigma) or (lo, hi)
    choices: tuple[Value, ...] = ()  # the choices, or (the value,)
    relative: str = ""  # "", "+" or "*"
    base: float = math.nan  # the file's value, for a relative form
    bounds: tuple[float, float] | None = None  # of the value the field gets

    def describe(self) -> dict[str, Any]:
        """The JSON form (summary.json)."""
        return {
            "key": self.key,
            "dist": self.text,
            "form": self.form,
            "params": list(self.choices) if self.choices else list(self.numbers),
            "relative": self.relative or None,
            "base": self.base if self.relative else None,
            "bounds": list(self.bounds) if self.bounds is not None else None,
        }


def parse_dispersion(text: str, scenario: Scenario) -> tuple[Dispersion, ...]:
    """``KEY=DIST`` → one ``Dispersion`` per field it names (UsageError: one line)."""
    key, sep, dist = (part.strip() for part in text.partition("="))
    if not sep or not key or not dist:
        raise UsageError(f"{OPTION} {text}: expected KEY=DIST (e.g. wind.speed_mps=normal(10,2))")
    tp = field_type(scenario, key, OPTION)
    kind = (scalar_kind(tp) or "").rstrip("?")
    return tuple(_one(k, dist, tp, kind, scenario) for k in expand_key(scenario, key))


def _one(key: str, dist: str, tp: Any, kind: str, scenario: Scenario) -> Dispersion:
    m = _FORM.fullmatch(dist.replace(" ", ""))
    if m is None:
        if "(" in dist:
            raise _bad(key, f'"{dist}" is not normal(mu,sigma), uniform(lo,hi) or choice(a,b,…)')
        return Dispersion(key, dist, "value", kind, choices=(parse_value(key, dist, tp, OPTION),))
    form, rel, args = m["form"], m["rel"], m["args"].split(",")
    if rel and kind not in ("float", "int"):
        raise _bad(key, f"{rel}{form}(…) needs a numeric field")
    if kind == "int" and (rel or form == "normal"):
        raise _bad(key, "an integer field takes uniform(lo,hi) (inclusive) or choice(…)")
    if form == "choice":
        if m["lo"] is not None:
            raise _bad(key, "a choice cannot be truncated")
        choices = tuple(parse_value(key, a, float if rel else tp, OPTION) for a in args)
        d = Dispersion(key, dist, form, kind, choices=choices, relative=rel)
    else:
        if kind not in ("float", "int"):
            raise _bad(key, f"{form}(…) needs a numeric field (use choice(…))")
        if len(args) != 2:
            raise _bad(key, f"{form} takes two numbers: {form}({_ARGS[form]})")
        x, y = (_float(key, a) for a in args)
        _check_numbers(key, form, kind, x, y)
        d = Dispersion(key, dist, form, kind, numbers=(x, y), relative=rel)
    return _with_base_and_bounds(d, m["lo"], m["hi"], scenario)


_ARGS = {"normal": "mu,sigma", "uniform": "lo,hi"}


def _float(key: str, text: str) -> float:
    return float(cast(float, parse_value(key, text, float, OPTION)))


def _check_numbers(key: str, form: str, kind: str, x: float, y: float) -> None:
    if form == "normal" and not y > 0.0:
        raise _bad(key, "normal(mu,sigma) needs sigma > 0 (a fixed value: KEY=VALUE)")
    if form == "uniform" and not x < y:
        raise _bad(key, "uniform(lo,hi) needs lo < hi")
    if kind == "int" and not (x.is_integer() and y.is_integer()):
        raise _bad(key, "uniform(lo,hi) on an integer field needs integer lo and hi")


def _with_base_and_bounds(
    d: Dispersion, lo: str | None, hi: str | None, scenario: Scenario
) -> Dispersion:
    """``d`` with the file's value (a relative form) and its bounds, checked."""
    base = math.nan
    if d.relative:
        value = current_value(scenario, d.key)
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise _bad(d.key, f"{d.relative}{d.form}: the file has no one number here to perturb")
        base = float(value)
        if d.relative == "*" and base == 0.0:
            raise _bad(d.key, "*DIST: the file's value is 0, and so would every draw be")
    bounds = None
    if lo is not None and hi is not None:
        if d.kind == "int":
            raise _bad(d.key, "an integer field is not truncated (narrow uniform(lo,hi))")
        bounds = (_float(d.key, lo), _float(d.key, hi))
        if not bounds[0] < bounds[1]:
            raise _bad(d.key, f"[{lo},{hi}]: needs lo < hi")
    d = dataclasses.replace(d, base=base, bounds=bounds)
    if bounds is not None and _kept_mass(d) < MIN_MASS:
        raise _bad(d.key, f"{d.text}: the bounds keep (almost) none of the distribution")
    return d


def _bad(key: str, what: str) -> UsageError:
    return UsageError(f"{OPTION}: {key}: {what}")


def default_seeds(dispersions: Sequence[Dispersion], scenario: Scenario) -> list[Dispersion]:
    """The seed dispersions every run gets, unless the user disperses that seed himself."""
    mine = {d.key for d in dispersions}
    out: list[Dispersion] = []
    for text in DEFAULT_SEEDS:
        if text.partition("=")[0] not in mine:
            out += parse_dispersion(text, scenario)
    return out


# ---------------------------------------------------------------------------------------------
# Drawing


def _draw_bounds(d: Dispersion) -> tuple[float, float]:
    """The bounds of the raw draw that give the field values within ``d.bounds``."""
    assert d.bounds is not None
    lo, hi = d.bounds
    if d.relative == "+":
        return lo - d.base, hi - d.base
    if d.relative == "*":
        return (lo / d.base, hi / d.base) if d.base > 0 else (hi / d.base, lo / d.base)
    return lo, hi


def _kept_mass(d: Dispersion) -> float:
    from scipy.special import ndtr

    lo, hi = _draw_bounds(d)
    a, b = d.numbers
    if d.form == "uniform":
        return max(0.0, min(b, hi) - max(a, lo)) / (b - a)
    return float(ndtr((hi - a) / b) - ndtr((lo - a) / b))


def _rng(seed: int, index: int, key: str) -> Any:
    import numpy as np

    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, *key.encode())))


def draw(d: Dispersion, seed: int, index: int) -> Value:
    """The value run ``index`` of campaign ``seed`` gives the field ``d.key``."""
    if d.form == "value":
        return d.choices[0]
    rng = _rng(seed, index, d.key)
    if d.form == "choice":
        x = d.choices[int(rng.integers(len(d.choices)))]
        if not d.relative:
            return float(cast(float, x)) if d.kind == "float" else x
    elif d.kind == "int":
        lo, hi = (int(v) for v in d.numbers)
        return int(rng.integers(lo, hi, endpoint=True))
    else:
        x = _continuous(d, float(rng.random()))
    step = float(cast(float, x))
    if d.relative == "+":
        return d.base + step
    if d.relative == "*":
        return d.base * step
    return step


def _continuous(d: Dispersion, u: float) -> float:
    """A ``normal`` or ``uniform`` draw from the uniform ``u`` in [0, 1), by the inverse CDF of
    the distribution (truncated to ``d.bounds``)."""
    from scipy.special import ndtr, ndtri

    a, b = d.numbers
    if d.form == "uniform":
        if d.bounds is not None:
            lo, hi = _draw_bounds(d)
            a, b = max(a, lo), min(b, hi)
        return a + (b - a) * u
    lo, hi = _draw_bounds(d) if d.bounds is not None else (-math.inf, math.inf)
    za, zb = (lo - a) / b, (hi - a) / b
    sign = 1.0
    if za > 0.0:  # the upper tail: mirror it, where ndtr keeps its precision
        za, zb, sign = -zb, -za, -1.0
    pa, pb = float(ndtr(za)), float(ndtr(zb))
    p = max(pa + u * (pb - pa), _TINY)  # u = 0 would be -inf
    return a + sign * b * float(ndtri(p))


_TINY = 1e-300


def draw_run(
    dispersions: Sequence[Dispersion], seed: int, index: int
) -> tuple[tuple[str, Value], ...]:
    """Every dispersed field's value in run ``index``, in the order of ``dispersions``."""
    return tuple((d.key, draw(d, seed, index)) for d in dispersions)


def apply_draws(base: Scenario, params: Sequence[tuple[str, Value]]) -> Scenario:
    """``base`` with the drawn values (not validated: see ``campaign``)."""
    scenario = base
    for key, value in params:
        scenario = apply_value(scenario, key, value)
    return scenario


def describe_draws(params: Sequence[tuple[str, Value]]) -> str:
    """``key=value`` pairs as the messages and fail files show them."""
    return " ".join(f"{k}={format_value(v)}" for k, v in params)
