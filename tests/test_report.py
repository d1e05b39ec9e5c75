"""The HTML report: run pages, foreign-log pages, regress and sweep indexes, without a browser.

What the page holds (every verdict row, failing rows with their place and time, the figures and
their data), that it needs no network (no external resource in the file), that user strings are
escaped, and the decimation that keeps every peak. ``test_report_browser.py`` opens the same
pages in headless Chromium.
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from _foreign_logs import straight, write_tlog
from _runs import flown
from _synthetic_run import fig14_log, synthetic_run
from flightcheck.batch.engine import Outcome
from flightcheck.batch.flights import summarize
from flightcheck.batch.outcome import REGRESS_FILE
from flightcheck.batch.regress import CaseResult, collect, suite_document
from flightcheck.batch.sweep import build_grid, parse_vary, sweep_rows, write_table
from flightcheck.checks.suite import check_run
from flightcheck.cli import main
from flightcheck.log.reader import read_run
from flightcheck.report.render import PLOTLY_JS, PLOTLY_SHA256
from flightcheck.report.run_page import page_data, page_from_log, page_from_records, sha256_of
from flightcheck.report.series import extremes, shared_arrays
from flightcheck.report.write import folder_report, run_html
from flightcheck.scenario.load import load_scenario
from flightcheck.view.content import position_at

REPO = Path(__file__).resolve().parents[1]
FAIL = REPO / "scenarios" / "fail-turn-rate.toml"
DIRECT = REPO / "scenarios" / "direct-line.toml"
EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", re.IGNORECASE)
XSS = "<script>window.__pwned = 1</script>"


def _embedded(html: str) -> dict:
    m = re.search(r'<script type="application/json" id="fc-data">(.*?)</script>', html, re.S)
    assert m is not None
    return json.loads(m.group(1))


def _no_network(html: str) -> None:
    """Nothing in the page's own markup names a resource elsewhere (the inline bundle aside)."""
    markup = re.sub(r"<script>.*?</script>", "", html, flags=re.S)
    assert not EXTERNAL.search(markup), EXTERNAL.search(markup)
    assert "<link" not in markup and "@import" not in markup and "<script src" not in markup


def test_the_page_of_a_failing_run_holds_every_row_and_points_at_the_failure(
    tmp_path: Path,
) -> None:
    result = flown(FAIL)
    out = tmp_path / "fail.html"
    assert main(["report", str(result.log_path), "--out", str(out)]) == 0
    html = out.read_text(encoding="utf-8")
    _no_network(html)
    rows = re.findall(r'<tr id="(check-\d+)" class="row-(\w+)" data-check="(\w+)"', html)
    assert [(c, s) for _, s, c in rows] == [
        (c.check, c.status.replace("/", "")) for c in result.verdict.checks
    ]
    assert "turn_rate" in result.verdict.failing
    data = _embedded(html)
    (i, bad) = next((i, c) for i, c in enumerate(result.verdict.checks) if c.status == "fail")
    (mark,) = [m for m in data["marks"] if m["row"] == f"check-{i}"]
    trace = next(tr for tr in result.traces if tr.vehicle_id == bad.vehicle)
    assert mark["t"] == pytest.approx(bad.t_s)
    assert (mark["e"], mark["n"]) == pytest.approx(position_at(trace, bad.t_s))
    assert f'data-mark="{data["marks"].index(mark)}"' in html
    assert set(data["figures"]) == {"map", f"vehicle-{bad.vehicle}"}
    assert sha256_of(result.log_path) in html
    # the turn-rate row's plot is what the check judged: its peak is the row's value
    fig = data["figures"][f"vehicle-{bad.vehicle}"]
    judged = next(t for t in fig["data"] if t["name"].startswith("flight-path turn rate"))
    y = np.frombuffer(__import__("base64").b64decode(judged["y"]["bdata"]), dtype="<f4")
    assert float(np.nanmax(y)) == pytest.approx(bad.value, rel=1e-5)


def test_a_passing_multi_vehicle_run_has_map_series_separation_and_events(tmp_path: Path) -> None:
    log, result = fig14_log()
    page = page_from_log(read_run(log))
    assert page.passed and not any(m.row_id.startswith("check-") for m in page.marks)
    vids = [tr.vehicle_id for tr in result.traces]
    assert set(page.figures) == {"map", "separation", *(f"vehicle-{v}" for v in vids)}
    assert [r.check for r in page.rows] == [c.check for c in result.verdict.checks]
    margins = [r.margin for r in page.rows if r.status == "pass" and r.margin != "–"]
    assert margins and all(m.startswith("+") for m in margins)
    kinds = {e.text.split(":")[0] for e in page.events}
    assert "end" in kinds or "arrived" in kinds
    names = {t["name"] for t in page.figures["map"]["data"]}
    assert {"SAM ranges", "safe circles", "radar rings", "targets", *vids} <= names
    html = run_html(page)
    assert len(html.encode()) < 5e6
    _no_network(html)


def test_user_strings_are_escaped_everywhere(tmp_path: Path) -> None:
    scenario, plan, traces = synthetic_run(1)
    scenario = dataclasses.replace(scenario, name=f"x{XSS}", description=f"d {XSS} & more")
    verdict = check_run(scenario, plan, traces)
    page = page_from_records(scenario, plan, traces, verdict, facts=[("log", f"/tmp/{XSS}.mcap")])
    html = run_html(page)
    assert XSS not in html
    assert "&lt;script&gt;window.__pwned = 1&lt;/script&gt;" in html
    assert html.count("<script") == 3  # the data, plotly.js and the page's script
    _embedded(html)  # the data still parse


def test_a_scenario_file_whose_description_holds_a_script_flies_into_an_escaped_page(
    tmp_path: Path,
) -> None:
    text = DIRECT.read_text(encoding="utf-8")
    text = re.sub(r'description = """.*?"""', f'description = """{XSS}"""', text, flags=re.S)
    path = tmp_path / "xss.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "xss.html"
    code = main(["fly", str(path), "-o", str(tmp_path / "xss.mcap"), "--html", str(out)])
    assert code == 0
    html = out.read_text(encoding="utf-8")
    assert XSS not in html and "&lt;script&gt;" in html
    assert sha256_of(tmp_path / "xss.mcap") in html


def test_fly_html_without_a_log_says_so(tmp_path: Path) -> None:
    out = tmp_path / "r.html"
    assert main(["fly", str(DIRECT), "--html", str(out)]) == 0
    assert "not written" in out.read_text(encoding="utf-8")


def test_foreign_logs_get_the_same_page_with_na_rows(tmp_path: Path) -> None:
    scenario = load_scenario(DIRECT)
    log = tmp_path / "uav1.tlog"
    write_tlog(log, scenario.origin, straight(0.0, 2000.0))
    out = tmp_path / "foreign.html"
    assert main(["report", str(log), "--scenario", str(DIRECT), "--out", str(out)]) == 0
    html = out.read_text(encoding="utf-8")
    statuses = re.findall(r'data-status="([^"]+)"', html)
    assert "n/a" in statuses and "foreign logs" in html and sha256_of(log) in html
    assert '"vehicle-uav1"' in html
    _no_network(html)


def _suite_folder(tmp_path: Path) -> tuple[Path, list[CaseResult]]:
    folder = tmp_path / "suite"
    folder.mkdir()
    results, logs = [], []
    for path in (FAIL, DIRECT):
        r = flown(path)
        shutil.copy(r.log_path, folder / f"{path.stem}.mcap")
        [entry] = collect([str(path)])
        results.append(CaseResult(entry, summarize(r), run_s=1.0))
        logs.append(f"{path.stem}.mcap")
    [broken] = collect([str(REPO / "tests" / "data" / "study-bank.toml")])
    results.append(CaseResult(broken, None, "error: the run raised"))
    logs.append(None)
    (folder / REGRESS_FILE).write_text(json.dumps(suite_document(results, logs)))
    return folder, results


def test_the_regress_index_links_every_run_page(tmp_path: Path) -> None:
    folder, results = _suite_folder(tmp_path)
    assert main(["report", str(folder)]) == 0
    index = (folder / "index.html").read_text(encoding="utf-8")
    _no_network(index)
    assert re.findall(r'data-status="(\w+)"', index) == [r.status for r in results]
    links = re.findall(r'<a href="([^"]+)">', index)
    assert links == ["fail-turn-rate.html", "direct-line.html"]
    for link in links:
        page = (folder / link).read_text(encoding="utf-8")
        assert '<a href="index.html">' in page  # and back
    assert "the run raised" in index
    # the same folder without its regress.json: the logs' own [expect] and verdicts
    (folder / REGRESS_FILE).unlink()
    assert main(["report", str(folder), "--out", str(tmp_path / "logs.html")]) == 0
    logs = (tmp_path / "logs.html").read_text(encoding="utf-8")
    assert re.findall(r'data-status="(\w+)"', logs) == ["ok", "ok"]
    assert re.findall(r'<a href="([^"]+)">', logs) == [
        "suite/direct-line.html",
        "suite/fail-turn-rate.html",
    ]


def test_the_sweep_index_shows_where_checks_bite(tmp_path: Path) -> None:
    base = load_scenario(FAIL)
    varies = [parse_vary("planner.turn_step_deg=10,30", base)]
    cases = build_grid(base, varies)
    ok, bad = summarize(flown(DIRECT)), summarize(flown(FAIL))
    outcomes = [Outcome(0, ok), Outcome(1, bad)]
    folder = tmp_path / "sweep"
    folder.mkdir()
    rows = sweep_rows(cases, outcomes)
    write_table(rows, str(folder / "sweep.csv"), str(folder / "sweep.parquet"))
    (folder / "runs").mkdir()
    shutil.copy(flown(FAIL).log_path, folder / "runs" / "0001.mcap")
    written = folder_report(folder, folder / "index.html")
    assert written == [str(folder / "runs" / "0001.html"), str(folder / "index.html")]
    html = (folder / "index.html").read_text(encoding="utf-8")
    _no_network(html)
    assert "turn_rate passes for planner.turn_step_deg ≤ 10, fails from 30" in html
    assert '<a href="runs/0001.html">1</a>' in html
    assert "sweep-planner.turn_step_deg" in _embedded(html)["figures"]


def test_folders_that_are_no_report_are_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["report", str(tmp_path)]) == 2
    assert "no regress.json" in capsys.readouterr().err
    (tmp_path / "summary.json").write_text(json.dumps({"format": "flightcheck.campaign/1"}))
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "campaign" in err and len(err.splitlines()) == 1
    assert main(["report", str(tmp_path / "nothing.mcap")]) == 2
    assert main(["report", str(FAIL), "--out", str(tmp_path / "x.txt")]) == 2
    assert not list(tmp_path.glob("*.html"))


def test_decimation_keeps_every_peak_and_the_ends() -> None:
    rng = np.random.default_rng(7)
    cols = [rng.normal(size=50_003).cumsum(), rng.normal(size=50_003)]
    cols[1][12345] = 99.0
    cols[0][777] = np.nan
    idx = extremes(cols, buckets=400)
    assert idx[0] == 0 and idx[-1] == 50_002 and np.all(np.diff(idx) > 0)
    assert len(idx) <= 2 * 400 * len(cols) + 2 + 50_003 % 400
    for c in cols:
        assert np.nanmax(c[idx]) == np.nanmax(c) and np.nanmin(c[idx]) == np.nanmin(c)
    assert list(extremes([np.arange(10.0)], buckets=400)) == list(range(10))


def test_shared_arrays_are_stored_once_and_named() -> None:
    x = {"dtype": "f4", "bdata": "AAAA"}
    figs = {"a": {"data": [{"x": x, "y": {"dtype": "f4", "bdata": "AQAA"}}, {"x": x}]}}
    out = shared_arrays(figs)
    assert out["arrays"] == [x]
    assert [t["x"] for t in out["figures"]["a"]["data"]] == [{"ref": 0}, {"ref": 0}]
    assert out["figures"]["a"]["data"][0]["y"]["bdata"] == "AQAA"


def test_the_shipped_plotly_bundle_is_the_one_named() -> None:
    import hashlib

    assert hashlib.sha256(PLOTLY_JS.read_bytes()).hexdigest() == PLOTLY_SHA256
    assert (PLOTLY_JS.parent / "plotly-LICENSE.txt").read_text().startswith("MIT License")


def test_page_data_names_every_mark_of_the_page() -> None:
    scenario, plan, traces = synthetic_run(2)
    page = page_from_records(scenario, plan, traces, check_run(scenario, plan, traces))
    data = page_data(page)
    assert len(data["marks"]) == len(page.marks) > 0
    assert all(e.mark is not None and e.mark < len(page.marks) for e in page.events)
