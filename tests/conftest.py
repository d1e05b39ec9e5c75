"""Shared test helpers: the shipped scenario files, parametrized with their file names as ids.

Use ``@scenario_files()`` (argument ``scenario_path``) or the ``scenario_file`` fixture to run a
test once per file in ``scenarios/``; ``planned(path)`` loads and plans a file once per session.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from flightcheck.plan import MissionPlan
from flightcheck.planning.mission import plan_mission
from flightcheck.scenario.load import load_scenario
from flightcheck.scenario.model import Scenario

REPO_DIR = Path(__file__).resolve().parents[1]
SCENARIOS_DIR = REPO_DIR / "scenarios"
SCENARIO_FILES: tuple[Path, ...] = tuple(sorted(SCENARIOS_DIR.glob("*.toml")))
SCENARIO_IDS: tuple[str, ...] = tuple(p.name for p in SCENARIO_FILES)


def scenario_files(argname: str = "scenario_path") -> Callable[[Any], Any]:
    """``pytest.mark.parametrize`` over every ``scenarios/*.toml`` (ids: the file names)."""
    return pytest.mark.parametrize(argname, SCENARIO_FILES, ids=SCENARIO_IDS)


@pytest.fixture(params=SCENARIO_FILES, ids=SCENARIO_IDS)
def scenario_file(request: pytest.FixtureRequest) -> Path:
    """Each shipped scenario file in turn."""
    path: Path = request.param
    return path


@functools.cache
def planned(path: Path | str) -> tuple[Scenario, MissionPlan]:
    """The scenario at ``path`` and its plan, computed once per test session."""
    scenario = load_scenario(path)
    return scenario, plan_mission(scenario)
