"""Parameter sweeps: ``--vary KEY=VALUES`` → a grid of varied scenarios → one table row per run.

Keys are scenario paths: ``planner.turn_step_deg``, ``wind.speed_mps``, ``sim.follow``,
``mission.arrival_tolerance_s`` (any scalar field of those tables, and of ``origin``);
``airframe.<field>`` (a numeric ``Airframe`` card field → ``Scenario.airframe_overrides``, for
every vehicle); ``vehicle.<id>.<field>`` (``vehicle.*.<field>`` for all), and likewise
``sam.<id>.range_m``, ``radar.<id>.range_m``, ``popup.<id>.t_s``. VALUES is an inclusive range
``start:stop:step`` (numeric fields) or a list ``a,b,c``, each typed by the field. ``--seeds N``
adds an innermost dimension: run ``i`` uses ``wind.seed`` and ``sim.seed`` offset by ``i``.

Varying is ``dataclasses.replace`` on the frozen records; grid order is the ``--vary`` order, the
first key outermost, seeds innermost, and a row's ``index`` is its place in that order.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import types
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from typing import Any, Literal

from ..airframe import Airframe
from ..errors import UsageError
from ..scenario.dump import reparse, scenario_to_toml
from ..scenario.load import ScenarioError
from ..scenario.model import Scenario
from ..verdict import CHECK_NAMES

Value = bool | int | float | str | None
MAX_RUNS = 100_000  # a grid larger than this is a typo, not a study

_TABLES = ("planner", "wind", "sim", "mission", "origin")
_COLLECTIONS = {
    "vehicle": "vehicles",
    "sam": "sams",
    "radar": "radars",
    "target": "targets",
    "popup": "popups",
}
SEED_KEYS = ("wind.seed", "sim.seed")
_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


@dataclass(frozen=True)
class Vary:
    """One varied key and its values, already typed by the field."""

    key: str
    values: tuple[Value, ...]


@dataclass(frozen=True)
class Case:
    """One point of the grid: its parameters (key → value, in ``--vary`` order) and seed."""

    index: int
    params: tuple[tuple[str, Value], ...]
    seed: int | None
    scenario: Scenario


# ---------------------------------------------------------------------------------------------
# Keys and their types


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def field_type(scenario: Scenario, key: str, option: str = "--vary") -> Any:
    """The declared type of the field ``key`` names; UsageError (one line, after ``option``) for
    a bad key."""
    parts = key.split(".")
    head = parts[0]
    if head == "airframe" and len(parts) == 2:
        fields = _airframe_fields()
        if parts[1] not in fields:
            what = f"not a numeric airframe field (one of: {', '.join(fields)})"
            raise _bad_key(key, what, option)
        return float
    if head in _TABLES and len(parts) == 2:
        cls = type(getattr(scenario, head))
        return _scalar_field(cls, parts[1], key, option)
    if head in _COLLECTIONS and len(parts) == 3:
        items = getattr(scenario, _COLLECTIONS[head])
        ids = [it.id for it in items]
        if parts[1] != "*" and parts[1] not in ids:
            what = f'no {head} "{parts[1]}" (ids: {", ".join(ids) or "none"})'
            raise _bad_key(key, what, option)
        if not items:
            raise _bad_key(key, f"the scenario has no {head}", option)
        if parts[2] == "id":
            raise _bad_key(key, "ids cannot be varied", option)
        return _scalar_field(type(items[0]), parts[2], key, option)
    heads = ", ".join([*(f"{t}.FIELD" for t in _TABLES), "airframe.FIELD", "vehicle.ID.FIELD"])
    raise _bad_key(key, f"not a scenario key (use {heads}, …)", option)


def expand_key(scenario: Scenario, key: str) -> tuple[str, ...]:
    """``key`` with a ``*`` id replaced by each id of its collection, in file order."""
    parts = key.split(".")
    if parts[0] not in _COLLECTIONS or len(parts) != 3 or parts[1] != "*":
        return (key,)
    items = getattr(scenario, _COLLECTIONS[parts[0]])
    return tuple(f"{parts[0]}.{it.id}.{parts[2]}" for it in items)


def current_value(scenario: Scenario, key: str) -> Value:
    """The value the field ``key`` (no ``*``) has in ``scenario``."""
    parts = key.split(".")
    if parts[0] == "airframe":
        overrides = dict(scenario.airframe_overrides)
        if parts[1] in overrides:
            return overrides[parts[1]]
        from ..scenario.airframes import vehicle_airframe

        cards = {getattr(vehicle_airframe(scenario, v), parts[1]) for v in scenario.vehicles}
        return cards.pop() if len(cards) == 1 else None  # vehicles' cards differ: no one value
    if parts[0] in _TABLES:
        return getattr(getattr(scenario, parts[0]), parts[1])
    item = next(it for it in getattr(scenario, _COLLECTIONS[parts[0]]) if it.id == parts[1])
    return getattr(item, parts[2])


def _scalar_field(cls: type, name: str, key: str, option: str) -> Any:
    hints = _hints(cls)
    if name not in hints:
        raise _bad_key(key, f"no such field (fields: {', '.join(hints)})", option)
    tp = hints[name]
    if scalar_kind(tp) is None:
        what = "not a scalar field (positions and lists cannot be varied)"
        raise _bad_key(key, what, option)
    return tp


def _airframe_fields() -> tuple[str, ...]:
    return tuple(
        name
        for name, tp in _hints(Airframe).items()
        if scalar_kind(tp) in ("float", "int", "float?", "int?")
    )


def scalar_kind(tp: Any) -> str | None:
    """'bool', 'int', 'float', 'str', 'literal' (with '?' when None is allowed), or None."""
    optional = ""
    if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) != 1:
            return None
        optional, tp = "?", args[0]
    if typing.get_origin(tp) is Literal:
        return "literal" + optional
    for kind in (bool, int, float, str):
        if tp is kind:
            return kind.__name__ + optional
    return None


def _bad_key(key: str, what: str, option: str) -> UsageError:
    return UsageError(f"{option}: {key}: {what}")


# ---------------------------------------------------------------------------------------------
# Values


def parse_vary(text: str, scenario: Scenario) -> Vary:
    """``KEY=VALUES`` → ``Vary``, each value typed by the field (UsageError: one line)."""
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key or not spec:
        raise UsageError(f"--vary {text}: expected KEY=VALUES (e.g. planner.turn_step_deg=5:30:5)")
    tp = field_type(scenario, key)
    if ":" in spec:
        values = _parse_range(key, spec, tp)
    else:
        values = tuple(parse_value(key, item.strip(), tp) for item in spec.split(","))
    if len(set(values)) != len(values):
        raise UsageError(f"--vary: {key}: a value is listed twice")
    return Vary(key, values)


def parse_value(key: str, text: str, tp: Any, option: str = "--vary") -> Value:
    """``text`` as a value of the field type ``tp`` (UsageError naming ``option`` and ``key``)."""
    kind = scalar_kind(tp) or ""
    base = kind.rstrip("?")
    if kind.endswith("?") and text.lower() == "none":
        return None
    if base == "bool":
        if text.lower() in _TRUE:
            return True
        if text.lower() in _FALSE:
            return False
        raise UsageError(f'{option}: {key}: "{text}" is not true or false')
    if base == "literal":
        options = [str(a) for a in typing.get_args(_strip(tp) if kind.endswith("?") else tp)]
        if text not in options:
            raise UsageError(f'{option}: {key}: "{text}" is not one of {", ".join(options)}')
        return text
    if base == "str":
        if not text:
            raise UsageError(f"{option}: {key}: empty value")
        return text
    number = _number(key, text, option)
    if base == "int":
        if number != number.to_integral_value():
            raise UsageError(f'{option}: {key}: "{text}" is not an integer')
        return int(number)
    return float(number)


def _strip(tp: Any) -> Any:
    return next(a for a in typing.get_args(tp) if a is not type(None))


def _number(key: str, text: str, option: str = "--vary") -> Decimal:
    try:
        d = Decimal(text)
    except InvalidOperation:
        raise UsageError(f'{option}: {key}: "{text}" is not a number') from None
    if not d.is_finite():
        raise UsageError(f'{option}: {key}: "{text}" is not a finite number')
    return d


def _parse_range(key: str, spec: str, tp: Any) -> tuple[Value, ...]:
    base = (scalar_kind(tp) or "").rstrip("?")
    if base not in ("int", "float"):
        raise UsageError(f"--vary: {key}: a range START:STOP:STEP needs a numeric field")
    parts = spec.split(":")
    if len(parts) != 3:
        raise UsageError(f'--vary: {key}: "{spec}" is not START:STOP:STEP')
    start, stop, step = (_number(key, p.strip()) for p in parts)
    if step == 0 or (stop - start) * step < 0:
        raise UsageError(f'--vary: {key}: "{spec}": STEP must be non-zero and lead to STOP')
    n = int((stop - start) / step) + 1  # inclusive: exact in decimal arithmetic
    if n > MAX_RUNS:
        raise UsageError(f'--vary: {key}: "{spec}" gives {n} values (at most {MAX_RUNS})')
    values = [start + i * step for i in range(n)]
    if base == "int":
        if any(v != v.to_integral_value() for v in values):
            raise UsageError(f'--vary: {key}: "{spec}" does not give integers')
        return tuple(int(v) for v in values)
    return tuple(float(v) for v in values)


# ---------------------------------------------------------------------------------------------
# Applying a key


def apply_value(scenario: Scenario, key: str, value: Value) -> Scenario:
    """``scenario`` with the field ``key`` set to ``value`` (a new frozen record)."""
    parts = key.split(".")
    head = parts[0]
    if head == "airframe":
        overrides = dict(scenario.airframe_overrides)
        overrides[parts[1]] = float(value)  # type: ignore[arg-type]  # validated as numeric
        return dataclasses.replace(scenario, airframe_overrides=tuple(overrides.items()))
    if head in _TABLES:
        table = dataclasses.replace(getattr(scenario, head), **{parts[1]: value})
        return dataclasses.replace(scenario, **{head: table})
    attr = _COLLECTIONS[head]
    items: dict[str, Any] = {
        attr: tuple(
            dataclasses.replace(it, **{parts[2]: value}) if parts[1] in ("*", it.id) else it
            for it in getattr(scenario, attr)
        )
    }
    return dataclasses.replace(scenario, **items)


def with_seed(scenario: Scenario, offset: int) -> Scenario:
    """``wind.seed`` and ``sim.seed`` both moved on by ``offset`` (the ``--seeds`` dimension)."""
    return dataclasses.replace(
        scenario,
        wind=dataclasses.replace(scenario.wind, seed=scenario.wind.seed + offset),
        sim=dataclasses.replace(scenario.sim, seed=scenario.sim.seed + offset),
    )


def build_grid(base: Scenario, varies: Sequence[Vary], seeds: int | None = None) -> list[Case]:
    """Every combination of the varied values (× seeds), in a fixed order."""
    keys = [v.key for v in varies]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise UsageError(f"--vary: {dup}: varied twice")
    if seeds is not None:
        if seeds < 1:
            raise UsageError(f"--seeds {seeds}: must be at least 1")
        clash = [k for k in keys if k in SEED_KEYS]
        if clash:
            raise UsageError(f"--vary: {clash[0]}: cannot be varied together with --seeds")
    n = math.prod(len(v.values) for v in varies) * (seeds or 1)
    if n > MAX_RUNS:
        raise UsageError(f"--vary: the grid has {n} runs (at most {MAX_RUNS})")
    cases = []
    seed_range: Sequence[int | None] = range(seeds) if seeds is not None else [None]
    for index, (combo, seed) in enumerate(
        itertools.product(itertools.product(*(v.values for v in varies)), seed_range)
    ):
        scenario = base
        for key, value in zip(keys, combo, strict=True):
            scenario = apply_value(scenario, key, value)
        if seed is not None:
            scenario = with_seed(scenario, seed)
        params = tuple(zip(keys, combo, strict=True))
        cases.append(Case(index, params, seed, _validated(scenario, params)))
    return cases


def validated(scenario: Scenario, where: str, option: str = "--vary") -> Scenario:
    """The varied scenario as the loader reads it back (so its values pass the loader's rules);
    a value it refuses is a UsageError: ``{option} {where}: {key}: {message}``."""
    try:
        back = reparse(scenario, scenario.source_path or "<scenario>")
    except ScenarioError as exc:
        raise UsageError(f"{option} {where}: {exc.key or 'scenario'}: {exc.message}") from None
    return dataclasses.replace(back, source_path="")


def _validated(scenario: Scenario, params: tuple[tuple[str, Value], ...]) -> Scenario:
    where = " ".join(f"{k}={format_value(v)}" for k, v in params) or "the base scenario"
    return validated(scenario, where)


def write_case_files(cases: Sequence[Case], folder: str) -> list[Case]:
    """Write each case's scenario to ``folder/<index>.toml``; the cases, now loaded from there.

    A case loaded from its own file can be flown again on its own and logged (the run log
    attaches the file it was loaded from).
    """
    os.makedirs(folder, exist_ok=True)
    out = []
    for case in cases:
        path = os.path.join(folder, f"{case.index:04d}.toml")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(scenario_to_toml(case.scenario))
        out.append(
            dataclasses.replace(case, scenario=dataclasses.replace(case.scenario, source_path=path))
        )
    return out


# ---------------------------------------------------------------------------------------------
# The table: one row per run


METRICS = (
    "planned_length_m",
    "planned_eta_s",
    "max_turn_rate_dps",
    "turn_rate_limit_dps",
    "time_over_limit_s",
    "max_bank_deg",
    "min_clearance_m",
    "arrival_error_s",
    "arrival_spread_s",
    "xtrack_rms_m",
    "xtrack_max_m",
    "flight_time_s",
)


def check_names(summaries: Sequence[Any]) -> tuple[str, ...]:
    """The checks the verdicts hold, in ``verdict.CHECK_NAMES`` order, then any others."""
    seen: list[str] = []
    for s in summaries:
        if s is not None:
            seen += [c.check for c in s.verdict.checks if c.check not in seen]
    return tuple([c for c in CHECK_NAMES if c in seen] + [c for c in seen if c not in CHECK_NAMES])


def sweep_rows(cases: Sequence[Case], outcomes: Sequence[Any]) -> list[dict[str, Any]]:
    """One flat row per case (``outcomes`` are ``batch.Outcome``s in the same order).

    Columns: ``index``, the varied keys, ``seed`` (with ``--seeds``), ``ok`` (the run completed),
    ``error``, ``passed``, ``failing``, the ``METRICS`` (null when undefined or the run failed),
    ``end`` and ``pass_<check>`` per check. No timings: the table is the same on every backend.
    """
    summaries = [o.value if o.ok else None for o in outcomes]
    checks = check_names(summaries)
    rows = []
    for case, outcome, summary in zip(cases, outcomes, summaries, strict=True):
        row: dict[str, Any] = {"index": case.index}
        row.update(dict(case.params))
        if case.seed is not None:
            row["seed"] = case.seed
        row["ok"] = summary is not None
        row["error"] = outcome.error
        row["passed"] = summary.passed if summary is not None else False
        row["failing"] = ";".join(summary.verdict.failing) if summary is not None else ""
        for m in METRICS:
            v = getattr(summary, m) if summary is not None else None
            row[m] = None if v is None or not math.isfinite(v) else float(v)
        row["end"] = summary.end if summary is not None else ""
        for c in checks:
            row[f"pass_{c}"] = summary.check_passed(c) if summary is not None else None
        rows.append(row)
    return rows


def write_table(rows: Sequence[dict[str, Any]], csv_path: str, parquet_path: str) -> None:
    """The rows as CSV and Parquet (pyarrow), with fixed column types."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    names = list(rows[0]) if rows else ["index"]
    arrays = []
    for name in names:
        values = [r.get(name) for r in rows]
        if name in METRICS:
            arrays.append(pa.array(values, type=pa.float64()))
        elif name.startswith("pass_") or name in ("ok", "passed"):
            arrays.append(pa.array(values, type=pa.bool_()))
        elif name in ("error", "failing", "end"):
            arrays.append(pa.array(values, type=pa.string()))
        else:
            arrays.append(pa.array(values))
    table = pa.Table.from_arrays(arrays, names=names)
    pq.write_table(table, parquet_path)
    pacsv.write_csv(table, csv_path)


# ---------------------------------------------------------------------------------------------
# Where a constraint starts to bite


def format_value(v: Value) -> str:
    """A parameter value as the messages and file names show it (``15``, ``true``, ``arcs``)."""
    if isinstance(v, float):
        return f"{v:g}"
    return str(v).lower() if isinstance(v, bool) else str(v)


def bite_lines(rows: Sequence[dict[str, Any]], varies: Sequence[Vary]) -> list[str]:
    """For each varied key: where each check (and "every check") turns from pass to fail.

    A value counts as passing a check when every run at that value (over the other keys and
    seeds) passed it; a run that did not complete fails every check.
    """
    checks = [name[5:] for name in (rows[0] if rows else {}) if name.startswith("pass_")]
    lines = []
    for vary in varies:
        if len(vary.values) < 2:
            continue
        always: list[str] = []
        for check in [*checks, None]:
            col = "passed" if check is None else f"pass_{check}"
            status = {v: all(r[col] is True for r in rows if r[vary.key] == v) for v in vary.values}
            label = "every check" if check is None else check
            if all(status.values()):
                if check is not None:
                    always.append(check)
                else:
                    lines.append(f"every check passes at every {vary.key} tried")
                continue
            lines.append(_describe(label, vary, status))
        if always:
            lines.append(f"{', '.join(always)}: pass at every {vary.key} tried")
    return lines


def _describe(label: str, vary: Vary, status: dict[Value, bool]) -> str:
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in vary.values)
    order = sorted(vary.values, key=lambda v: v) if numeric else list(vary.values)  # type: ignore[arg-type,return-value]  # numeric values sort
    passing = [v for v in order if status[v]]
    failing = [v for v in order if not status[v]]
    if not passing:
        return f"{label} fails at every {vary.key} tried"
    if numeric and order[: len(passing)] == passing:
        return (
            f"{label} passes for {vary.key} ≤ {format_value(passing[-1])}, "
            f"fails from {format_value(failing[0])}"
        )
    if numeric and order[len(failing) :] == passing:
        return (
            f"{label} passes for {vary.key} ≥ {format_value(passing[0])}, "
            f"fails at {format_value(failing[-1])} and below"
        )
    return (
        f"{label} passes at {vary.key} = {', '.join(map(format_value, passing))}; "
        f"fails at {', '.join(map(format_value, failing))}"
    )
