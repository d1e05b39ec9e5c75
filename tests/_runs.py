"""Flown runs shared by the test files: each scenario flown once per test session, with its log.

``flown(path)`` plans, flies, checks and logs the scenario at ``path`` (``run.run_scenario``) the
first time it is asked for, into a session temporary folder, and returns the same ``RunResult``
after that. The log is at ``result.log_path``.
"""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from pathlib import Path

from flightcheck.run import RunResult, run_scenario
from flightcheck.scenario.load import load_scenario

_DIR = Path(tempfile.mkdtemp(prefix="flightcheck-runs-"))
atexit.register(shutil.rmtree, _DIR, ignore_errors=True)


@functools.cache
def _flown(path: str) -> RunResult:
    p = Path(path)
    return run_scenario(load_scenario(p), log_path=_DIR / f"{p.stem}.mcap")


def flown(path: str | Path) -> RunResult:
    """The run of the scenario file at ``path`` (flown once per session), logged to MCAP."""
    return _flown(str(Path(path).resolve()))
