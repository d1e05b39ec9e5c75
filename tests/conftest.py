"""Shared test helpers: the shipped scenario files, parametrized with their file names as ids.

Use ``@scenario_files()`` (argument ``scenario_path``) or the ``scenario_file`` fixture to run a
test once per file in ``scenarios/``; ``planned(path)`` loads and plans a file once per session;
``external_cluster`` is a real Dask scheduler and worker on 127.0.0.1 (its address).
"""

from __future__ import annotations

import functools
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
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


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


@pytest.fixture
def external_cluster(tmp_path: Path) -> Iterator[str]:
    bindir = Path(sys.executable).parent
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = []
    logs = [open(tmp_path / f"{n}.log", "w") for n in ("scheduler", "worker")]  # noqa: SIM115 - closed below
    try:
        procs.append(
            subprocess.Popen(
                [str(bindir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                 "--no-dashboard"],
                stdout=logs[0], stderr=subprocess.STDOUT,
            )
        )  # fmt: skip
        procs.append(
            subprocess.Popen(
                [str(bindir / "dask"), "worker", addr, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--host", "127.0.0.1"],
                stdout=logs[1], stderr=subprocess.STDOUT,
            )
        )  # fmt: skip
        from distributed import Client

        deadline = time.monotonic() + 300.0  # a readiness wait (a loaded machine starts slowly)
        while True:
            try:
                with Client(addr, timeout=5) as c:
                    c.wait_for_workers(1, timeout=max(1.0, deadline - time.monotonic()))
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        yield addr
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for f in logs:
            f.close()
