"""The report's pages in a real headless Chromium, offline: no console error, no request beyond
the file, every verdict row in the DOM, every plot drawn (an SVG with its lines), a screenshot
written, a failing row's link pointing the plots at its place and time, user strings inert.

Skipped, saying why, where no Chromium is installed (``.ci/run`` installs Debian's).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from _runs import flown
from _synthetic_run import fig14_log, synthetic_run
from flightcheck.batch.flights import summarize
from flightcheck.batch.outcome import REGRESS_FILE
from flightcheck.batch.regress import CaseResult, collect, suite_document
from flightcheck.checks.suite import check_run
from flightcheck.cli import main
from flightcheck.report.browser import PageVisit, find_chromium, open_page
from flightcheck.report.render import write_page
from flightcheck.report.run_page import page_from_records
from flightcheck.report.write import run_html

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        find_chromium() is None, reason="no Chromium (Debian: apt-get install chromium)"
    ),
]

REPO = Path(__file__).resolve().parents[1]
FAIL = REPO / "scenarios" / "fail-turn-rate.toml"
DIRECT = REPO / "scenarios" / "direct-line.toml"

ROWS_JS = "document.querySelectorAll('table.verdict tbody tr').length"
# per figure: drawn by the page's script, and its SVG holds line paths with points in them
PLOTS_JS = """Array.from(document.querySelectorAll('[data-figure]')).map(n => [
  n.getAttribute('data-figure'), n.getAttribute('data-rendered'),
  Array.from(n.querySelectorAll('svg .scatterlayer path')).filter(
    p => (p.getAttribute('d') || '').length > 20).length])"""


def _visit(page: Path, tmp_path: Path, *evaluate: str) -> PageVisit:
    shot = tmp_path / f"{page.stem}.png"
    visit = open_page(page, evaluate=(ROWS_JS, PLOTS_JS, *evaluate), screenshot=shot)
    assert visit.errors == ()
    assert visit.requests and all(u.startswith(("file:", "data:")) for u in visit.requests)
    assert visit.requests[0] == page.resolve().as_uri()
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
    for name, drawn, lines in visit.values[1]:
        assert drawn == "yes" and lines > 0, name
    return visit


def test_a_failing_run_page_renders_and_its_failing_row_points_at_the_place(
    tmp_path: Path,
) -> None:
    result = flown(FAIL)
    page = tmp_path / "fail.html"
    assert main(["report", str(result.log_path), "--out", str(page)]) == 0
    focus = """(() => {
      const map = document.querySelector('[data-figure="map"]');
      const before = map.layout.xaxis.range.slice();
      document.querySelector('tr.row-fail a.focus').click();
      const row = document.querySelector('tr.focused');
      return JSON.stringify({before: before, after: map.layout.xaxis.range,
                             row: row ? row.id : null, hash: location.hash,
                             height: map.getBoundingClientRect().height});
    })()"""
    visit = _visit(page, tmp_path, focus)
    assert visit.values[0] == len(result.verdict.checks)
    assert {name for name, _, _ in visit.values[1]} == {"map", "vehicle-uav1"}
    moved = json.loads(visit.values[2])
    i = next(i for i, c in enumerate(result.verdict.checks) if c.status == "fail")
    assert moved["row"] == f"check-{i}" and moved["hash"] == f"#check-{i}"
    (b0, b1), (a0, a1) = moved["before"], moved["after"]
    assert a1 - a0 < 0.5 * (b1 - b0)  # zoomed in on the failure
    assert moved["height"] == 720  # and the map keeps its size
    assert visit.first_paint_ms is not None and visit.plots_ms is not None


def test_a_multi_vehicle_page_draws_every_vehicle_and_the_separation(tmp_path: Path) -> None:
    log, result = fig14_log()
    page = tmp_path / "fig14.html"
    assert main(["report", str(log), "--out", str(page)]) == 0
    visit = _visit(page, tmp_path)
    assert visit.values[0] == len(result.verdict.checks)
    names = {name for name, _, _ in visit.values[1]}
    assert names == {"map", "separation", *(f"vehicle-{tr.vehicle_id}" for tr in result.traces)}


def test_a_script_in_the_scenario_is_shown_as_text_and_never_runs(tmp_path: Path) -> None:
    scenario, plan, traces = synthetic_run(1)
    xss = "<script>window.__pwned = 1</script>"
    scenario = dataclasses.replace(scenario, name=f"n{xss}", description=f"d {xss}")
    page = tmp_path / "xss.html"
    write_page(page, run_html(page_from_records(scenario, plan, traces,
                                                check_run(scenario, plan, traces))))  # fmt: skip
    visit = _visit(
        page,
        tmp_path,
        "typeof window.__pwned",
        "document.querySelector('.description').textContent",
        "document.title",
        "document.scripts.length",
    )
    pwned, description, title, scripts = visit.values[2:]
    assert pwned == "undefined" and scripts == 3
    assert xss in description and xss in title


def test_the_regress_and_sweep_indexes_render(tmp_path: Path) -> None:
    folder = tmp_path / "suite"
    folder.mkdir()
    results, logs = [], []
    for path in (FAIL, DIRECT):
        r = flown(path)
        shutil.copy(r.log_path, folder / f"{path.stem}.mcap")
        [entry] = collect([str(path)])
        results.append(CaseResult(entry, summarize(r), run_s=1.0))
        logs.append(f"{path.stem}.mcap")
    (folder / REGRESS_FILE).write_text(json.dumps(suite_document(results, logs)))
    assert main(["report", str(folder)]) == 0
    index = open_page(folder / "index.html", evaluate=(ROWS_JS,))
    assert index.errors == () and index.values == (2,)
    assert all(u.startswith("file:") for u in index.requests)
    _visit(folder / "direct-line.html", tmp_path)

    from test_report import test_the_sweep_index_shows_where_checks_bite

    test_the_sweep_index_shows_where_checks_bite(tmp_path)
    _visit(tmp_path / "sweep" / "index.html", tmp_path)
