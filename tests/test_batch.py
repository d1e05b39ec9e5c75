"""The batch engine on Dask: order, isolation of runs that fail, regress over scenarios/, JUnit."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import pytest

import _batch_faults
from _batchkit import REPO_DIR, TESTS_DIR, TURN_STEP
from flightcheck.batch.engine import Task, dask_client, run_tasks, task_ref
from flightcheck.batch.flights import RunSummary, fly_tasks, summarize
from flightcheck.batch.regress import CaseResult, Entry, collect, junit_xml, write_junit
from flightcheck.cli import main
from flightcheck.scenario.load import load_scenario
from flightcheck.verdict import CheckResult, Verdict, not_applicable, rows_with_nan


@pytest.fixture(scope="module")
def client() -> Iterator[object]:
    """Two local workers whose run processes can import tests/_batch_faults.py."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PYTHONPATH", os.pathsep.join([str(TESTS_DIR), os.environ.get("PYTHONPATH", "")]))
        with dask_client(jobs=2) as c:
            yield c


def test_results_come_back_in_task_order_whatever_finishes_first(client: object) -> None:
    tasks = [Task(i, task_ref(_batch_faults.square), float(i), cost=float(i)) for i in range(12)]
    out = run_tasks(tasks, client=client)  # type: ignore[arg-type]
    assert [o.index for o in out] == list(range(12))
    assert [o.value for o in out] == [float(i * i) for i in range(12)]
    assert all(o.ok for o in out)


@pytest.mark.slow
def test_a_run_that_hangs_crashes_raises_or_kills_its_worker_fails_alone(client: object) -> None:
    tasks = [
        Task(0, task_ref(_batch_faults.square), 3.0),
        Task(1, task_ref(_batch_faults.hang), 3600.0),  # never ends by itself: always a timeout
        Task(2, task_ref(_batch_faults.segfault), None),
        Task(3, task_ref(_batch_faults.fail), "boom"),
        Task(4, task_ref(_batch_faults.kill_worker), None),
        Task(5, task_ref(_batch_faults.square), 4.0),
    ]
    # the limit only has to be far above what the other tasks take (milliseconds) on a loaded
    # machine: it is how long the hanging one holds its worker
    out = run_tasks(tasks, client=client, timeout_s=6.0)  # type: ignore[arg-type]
    assert out[0].value == 9.0 and out[5].value == 16.0
    assert out[1].error.startswith("timeout") and "6 s" in out[1].error
    assert "SIGSEGV" in out[2].error
    assert out[3].error == "ValueError: boom"
    assert "_batch_faults.py" in out[3].detail and "raise ValueError" in out[3].detail
    assert out[4].error.startswith("worker lost")
    # the workers that hung or crashed are still there and run the next task
    again = run_tasks([Task(0, task_ref(_batch_faults.square), 5.0)], client=client)  # type: ignore[arg-type]
    assert again[0].value == 25.0


@pytest.mark.slow
def test_a_scenario_that_raises_inside_a_worker_is_reported_not_fatal(client: object) -> None:
    good = load_scenario(TURN_STEP)
    v = dataclasses.replace(good.vehicles[0], airframe="no-such-card")
    bad = dataclasses.replace(good, vehicles=(v,))  # built in code: the loader would refuse it
    out = run_tasks(fly_tasks([bad, good]), client=client)  # type: ignore[arg-type]
    assert not out[0].ok and "no-such-card" in out[0].error
    assert out[0].error.startswith("AirframeError")
    assert out[1].ok and isinstance(out[1].value, RunSummary)
    s = out[1].value
    assert s.scenario == good.name and s.end == "arrived"
    assert s.planned_length_m > 7000.0 and s.flight_time_s > 100.0


# --------------------------------------------------------------------------------------------
# regress over the shipped scenarios: each flown once per session (tests/_runs.py, shared with the
# log tests), judged by regress's own expectation and report code


SCENARIO_FILES = sorted(REPO_DIR.glob("scenarios/*.toml"))


@pytest.fixture(scope="module")
def shipped() -> list[CaseResult]:
    from _runs import flown

    results = []
    for path in SCENARIO_FILES:
        [entry] = collect([str(path)])
        results.append(CaseResult(entry, summarize(flown(path))))
    return results


@pytest.mark.slow
def test_regress_over_scenarios_meets_every_expect(shipped: list[CaseResult]) -> None:
    assert [f"{r.name}: {r.reason}" for r in shipped if not r.met] == []
    failing_on_purpose = [r.name for r in shipped if not r.expect.passed]
    assert failing_on_purpose, "scenarios/ should hold must-fail scenarios"
    for r in shipped:  # a must-fail scenario fails exactly what it names
        assert r.summary is not None
        if not r.expect.passed:
            assert set(r.summary.verdict.failing) == set(r.expect.failing)


@pytest.mark.slow
def test_no_verdict_of_a_shipped_scenario_carries_nan(shipped: list[CaseResult]) -> None:
    """What a check cannot judge is n/a with its reason, never NaN (verdict.rows_with_nan)."""
    rows = [
        f"{r.name}: {c.subject} {c.check}: {c.detail}"
        for r in shipped
        if r.summary is not None
        for c in rows_with_nan(r.summary.verdict)
    ]
    assert rows == []


@pytest.mark.slow
def test_regress_junit_has_the_schema_required_fields(
    shipped: list[CaseResult], tmp_path: Path
) -> None:
    write_junit(shipped, str(tmp_path / "r.xml"), time_s=1.0)
    root = ET.parse(tmp_path / "r.xml").getroot()
    _assert_junit_valid(root)
    classnames = {c.get("classname") for c in root.iter("testcase")}
    assert classnames == {r.name for r in shipped}
    n_checks = sum(len(r.summary.verdict.checks) for r in shipped if r.summary is not None)
    assert int(root.get("tests", "0")) == len(shipped) + n_checks
    assert root.get("failures") == "0" and root.get("errors") == "0"


def _assert_junit_valid(root: ET.Element) -> None:
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert suites
    for suite in suites:
        for attr in ("name", "tests", "failures", "errors"):
            assert suite.get(attr) is not None, attr
        cases = suite.findall("testcase")
        assert int(suite.get("tests", "-1")) == len(cases)
        assert int(suite.get("failures", "-1")) == sum(len(c.findall("failure")) for c in cases)
        assert int(suite.get("errors", "-1")) == sum(len(c.findall("error")) for c in cases)
        assert int(suite.get("skipped", "-1")) == sum(len(c.findall("skipped")) for c in cases)
        for case in cases:
            assert case.get("name") and case.get("classname")
            for bad in case.findall("failure") + case.findall("error"):
                assert bad.get("message")


def test_junit_reports_load_errors_and_mismatches(tmp_path: Path) -> None:
    broken = tmp_path / "broken.toml"
    broken.write_text('name = "broken"\n[[vehicle]]\nid = "uav1"\n')
    [entry] = collect([str(broken)])
    assert entry.scenario is None and "broken.toml" in entry.load_error
    results = [CaseResult(entry, None, entry.load_error)]
    root = junit_xml(results).getroot()
    _assert_junit_valid(root)
    [case] = root.iter("testcase")
    assert case.get("classname") == "broken" and case.find("error") is not None
    assert root.find("testsuite").get("errors") == "1"  # type: ignore[union-attr]


def test_junit_and_sweep_columns_count_a_check_not_applicable_as_neither(tmp_path: Path) -> None:
    """An n/a row (nothing to judge) is a skipped JUnit case, not a failure, and a sweep's
    ``pass_<check>`` column leaves it out (None when the check was n/a for every vehicle)."""
    scenario = load_scenario(TURN_STEP)
    ok = CheckResult("uav1", "turn_rate", True, 3.0, 6.0, "deg/s", 1.0, "fine")
    na = not_applicable("uav1", "tracking", "the trace ends before the path was captured")
    nan = math.nan
    summary = RunSummary(scenario.name, Verdict(scenario.name, (ok, na)), *([nan] * 12), end="-")
    root = junit_xml([CaseResult(Entry(str(TURN_STEP), scenario), summary)]).getroot()
    _assert_junit_valid(root)
    suite = root.find("testsuite")
    assert suite is not None and suite.get("failures") == "0" and suite.get("skipped") == "1"
    (skip,) = root.iter("skipped")
    assert "not applicable" in skip.get("message", "")
    assert summary.check_passed("turn_rate") is True and summary.check_passed("tracking") is None


def test_regress_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["regress", str(tmp_path)]) == 2  # a folder with no scenarios
    assert main(["regress", str(tmp_path / "nope.toml")]) == 2
    out = tmp_path / "out"
    assert main(["regress", str(TURN_STEP), "--timeout", "-1", "--out", str(out)]) == 2
    assert main(["regress", str(TURN_STEP), "--jobs", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("error: ") for line in err)
    assert not out.exists()  # nothing written


@pytest.mark.slow
def test_regress_reports_a_broken_file_and_goes_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "a-broken.toml").write_text("name = \n")
    (tmp_path / "b-good.toml").write_text(TURN_STEP.read_text())
    junit, logs = tmp_path / "r.xml", tmp_path / "logs"
    args = ["regress", str(tmp_path), "--jobs", "1", "--junit", str(junit), "--out", str(logs)]
    assert main(args) == 1
    out = capsys.readouterr().out
    assert "a-broken" in out and "error" in out and "study-turn-step" in out
    root = ET.parse(junit).getroot()
    statuses = {
        c.get("classname"): [e.tag for e in c]
        for c in root.iter("testcase")
        if c.get("name") == "expectation"
    }
    assert statuses["a-broken"] == ["error"]
    assert sorted(p.name for p in logs.iterdir()) == ["b-good.mcap", "regress.json"]
    assert "system-out" in statuses["study-turn-step"] or "failure" in statuses["study-turn-step"]
    doc = json.loads((logs / "regress.json").read_text())
    assert doc["format"] == "flightcheck.regress/1"
    broken, good = doc["cases"]
    assert (broken["status"], broken["log"], broken["got"]) == ("error", None, "error")
    assert good["log"] == "b-good.mcap" and good["scenario"] == "study-turn-step"


def test_entry_names_fall_back_to_the_file_stem() -> None:
    assert Entry("x/some-file.toml", None, "bad").name == "some-file"
