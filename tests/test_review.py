"""``review`` equals ``fly`` on every shipped scenario; each scenario meets its ``[expect]``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from _runs import flown
from conftest import SCENARIOS_DIR, scenario_files
from flightcheck.cli import main
from flightcheck.verdict import verdict_to_dict

pytestmark = pytest.mark.slow  # flies JSBSim (each scenario once per session)

MUST_FAIL = sorted(SCENARIOS_DIR.glob("fail-*.toml"))


@scenario_files()
def test_review_equals_fly(
    scenario_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = flown(scenario_path)
    assert run.log_path is not None
    out = tmp_path / "verdict.json"
    code = main(["review", run.log_path, "--json", str(out)])
    assert json.loads(out.read_text()) == verdict_to_dict(run.verdict)
    assert code == (0 if run.verdict.passed else 1)
    printed = capsys.readouterr().out
    assert printed.splitlines()[-1].startswith(f"{run.scenario.name}: ")
    assert "differs" not in printed


@scenario_files()
def test_scenario_meets_its_expectation(scenario_path: Path) -> None:
    run = flown(scenario_path)
    expect = run.scenario.expect
    verdict = run.verdict
    failed = [f"{c.vehicle}/{c.check}: {c.detail}" for c in verdict.checks if not c.passed]
    assert verdict.passed == expect.passed, failed
    if not expect.passed and expect.failing:
        assert set(verdict.failing) == set(expect.failing), failed


def test_every_must_fail_scenario_names_what_fails() -> None:
    assert len(MUST_FAIL) >= 4
    named = set()
    for path in MUST_FAIL:
        run = flown(path)
        assert not run.scenario.expect.passed and run.scenario.expect.failing, path.name
        named |= set(run.scenario.expect.failing)
    assert {"turn_rate", "nfz_clearance", "rendezvous"} <= named


def test_fly_writes_the_log_and_verdict(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = SCENARIOS_DIR / "fail-turn-rate.toml"
    log, verdict = tmp_path / "run.mcap", tmp_path / "verdict.json"
    assert main(["fly", str(scenario), "-o", str(log), "--json", str(verdict)]) == 1
    fly_out = capsys.readouterr().out
    assert "FAIL" in fly_out and "fail-turn-rate: FAILED" in fly_out
    again = tmp_path / "again.json"
    assert main(["review", str(log), "--json", str(again)]) == 1
    assert again.read_bytes() == verdict.read_bytes()
    assert json.loads(verdict.read_text())["failing"] == ["turn_rate"]


def test_bad_input_writes_no_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The plan is made before the log is opened: bad or infeasible input writes nothing."""
    text = (SCENARIOS_DIR / "direct-line.toml").read_text()
    cases = {
        "broken.toml": text.replace("[origin]", "[origin"),  # not TOML
        "infeasible.toml": text + '\n[[sam]]\nid = "s9"\nposition_m = [20000.0, 5000.0]\n'
        "range_m = 2000.0\n",  # a SAM site on the target
        "target-at-start.toml": re.sub(  # once a traceback and a half-written log
            r"(\[\[target\]\]\nid = \"\w+\"\nposition_m = )\[[^]]*\]", r"\1[0.0, 0.0]", text
        ),
    }
    for name, body in cases.items():
        scenario = tmp_path / name
        scenario.write_text(body)
        log, verdict = tmp_path / f"{name}.mcap", tmp_path / f"{name}.json"
        assert main(["fly", str(scenario), "-o", str(log), "--json", str(verdict)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"error: {scenario}"), err
        assert not log.exists() and not verdict.exists()
