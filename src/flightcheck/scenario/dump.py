"""``Scenario`` → TOML text in the loader's format, so that ``parse_scenario`` reads it back equal.

The sweep uses it to turn every grid point into a real scenario file: the loader validates the
varied values exactly as it validates a hand-written file, the file can be flown again on its own
(``flightcheck fly``), and a run log can attach it. Every field is written explicitly (defaults
included); ``None`` fields are left out, which the loader reads as ``None``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from .load import ScenarioError, parse_scenario
from .model import Scenario

# Scenario attribute → TOML table name; a tuple attribute is an array of tables [[name]].
_TABLES = (
    ("origin", "origin"),
    ("planner", "planner"),
    ("sams", "sam"),
    ("radars", "radar"),
    ("vehicles", "vehicle"),
    ("targets", "target"),
    ("mission", "mission"),
    ("wind", "wind"),
    ("popups", "popup"),
    ("sim", "sim"),
    ("expect", "expect"),
)


def _value(v: Any, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"{where}: {v} has no TOML form the loader accepts")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string (ASCII, \\-escapes) is a TOML basic string
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_value(x, where) for x in v) + "]"
    raise TypeError(f"{where}: cannot write {type(v).__name__} to TOML")


def _table(record: Any, where: str) -> list[str]:
    return [
        f"{f.name} = {_value(getattr(record, f.name), f'{where}.{f.name}')}"
        for f in dataclasses.fields(record)
        if getattr(record, f.name) is not None
    ]


def scenario_to_toml(scenario: Scenario) -> str:
    """The TOML text of ``scenario`` (``source_path`` is not part of it)."""
    lines = [f"name = {_value(scenario.name, 'name')}"]
    lines.append(f"description = {_value(scenario.description, 'description')}")
    for attr, name in _TABLES:
        value = getattr(scenario, attr)
        if isinstance(value, tuple):
            for item in value:
                lines += ["", f"[[{name}]]", *_table(item, name)]
        else:
            lines += ["", f"[{name}]", *_table(value, name)]
    if scenario.airframe_overrides:
        lines += ["", "[airframe]"]
        lines += [f"{k} = {_value(v, f'airframe.{k}')}" for k, v in scenario.airframe_overrides]
    return "\n".join(lines) + "\n"


def reparse(scenario: Scenario, path: str) -> Scenario:
    """``scenario`` written out and read back by the loader (validating it), as from ``path``.

    Raises ``ScenarioError`` when a value is not one the loader accepts.
    """
    text = scenario_to_toml(scenario)
    back = parse_scenario(text, path)
    if dataclasses.replace(back, source_path="") != dataclasses.replace(scenario, source_path=""):
        raise ScenarioError(path, "", "does not read back as written (a scenario.dump bug)")
    return back
