"""Shared by the batch, sweep and notebook tests: paths, and sweeps flown once per session."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from flightcheck.batch.engine import run_tasks
from flightcheck.batch.flights import fly_tasks
from flightcheck.batch.sweep import Case, Vary, build_grid, parse_vary, sweep_rows
from flightcheck.scenario.load import load_scenario

TESTS_DIR = Path(__file__).resolve().parent
REPO_DIR = TESTS_DIR.parent
DATA_DIR = TESTS_DIR / "data"
TURN_STEP = DATA_DIR / "study-turn-step.toml"
BANK = DATA_DIR / "study-bank.toml"

# The two studies of issue 6 §5, small enough for the test budget (6 and 7 runs).
TURN_STEP_VARY = "planner.turn_step_deg=5:30:5"
BANK_VARY = "airframe.max_bank_deg=10:40:5"


_STUDIES: dict[tuple[Path, str], tuple[tuple[Vary, ...], tuple[Case, ...], tuple[Any, ...]]] = {}


def study(
    path: Path, vary: str, client: Any
) -> tuple[tuple[Vary, ...], tuple[Case, ...], tuple[Any, ...]]:
    """(varies, cases, rows) of a one-key sweep, flown once per session on ``client``."""
    if (path, vary) not in _STUDIES:
        base = load_scenario(path)
        varies = (parse_vary(vary, base),)
        cases = tuple(build_grid(base, varies))
        outcomes = run_tasks(fly_tasks([c.scenario for c in cases]), client=client)
        _STUDIES[path, vary] = (varies, cases, tuple(sweep_rows(cases, outcomes)))
    return _STUDIES[path, vary]
