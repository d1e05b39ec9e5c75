"""Index pages: a regression suite (or any folder of run logs) and a sweep, each with its runs'
pages beside their logs.

- **suite**: one row per scenario — expected, got, whether the expectation was met, the failing
  checks, the reason — linking to its run page. From ``regress.json`` (``flightcheck.regress/1``,
  which ``regress --out`` writes: it also holds the runs that left no log) or, for a folder of
  run logs alone, from each log's scenario ``[expect]`` and verdict (``batch.regress``'s rules).
- **sweep**: ``sweep.parquet`` (the table ``sweep`` writes) as where each check starts to bite
  (``batch.sweep.bite_lines``), every metric against each varied key (runs that failed a check
  in red) and the table of runs, linking to the pages of the runs ``--logs`` kept.
- **campaign**: a folder whose ``summary.json`` says ``flightcheck.campaign/1``; its page is not
  written yet (``CampaignNotSupported``: one line, exit 2).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..batch.outcome import (
    REGRESS_FILE,
    REGRESS_FORMAT,
    describe_expect,
    describe_outcome,
    expectation_met,
)
from ..batch.sweep import METRICS, Vary, bite_lines, format_value
from ..errors import InputError, UsageError
from .render import render
from .series import shared_arrays

CAMPAIGN_FILE = "summary.json"
CAMPAIGN_FORMAT = "flightcheck.campaign/1"
SWEEP_TABLE = "sweep.parquet"


class CampaignNotSupported(UsageError):
    """A campaign folder: its index page is not written yet."""


@dataclass(frozen=True)
class SuiteCase:
    scenario: str
    file: str
    expected: str
    got: str
    status: str  # "ok", "mismatch", "error"
    reason: str
    failing: tuple[str, ...]
    run_s: float | None
    log: str | None  # path of its run log, if any
    page: str | None = None  # href of its run page, relative to the index


def folder_kind(folder: str | os.PathLike[str]) -> str:
    """``"campaign"``, ``"sweep"``, ``"regress"`` or ``"logs"`` (a folder of run logs)."""
    d = Path(folder)
    summary = d / CAMPAIGN_FILE
    if summary.is_file():
        try:
            fmt = json.loads(summary.read_text(encoding="utf-8")).get("format")
        except (ValueError, AttributeError):
            fmt = None
        if fmt == CAMPAIGN_FORMAT:
            return "campaign"
    if (d / SWEEP_TABLE).is_file():
        return "sweep"
    if (d / REGRESS_FILE).is_file():
        return "regress"
    if any(d.glob("*.mcap")):
        return "logs"
    raise UsageError(
        f"{folder}: no {REGRESS_FILE}, {SWEEP_TABLE}, {CAMPAIGN_FILE} or run logs (*.mcap) here"
    )


def suite_from_document(folder: str | os.PathLike[str]) -> list[SuiteCase]:
    path = Path(folder) / REGRESS_FILE
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        if doc.get("format") != REGRESS_FORMAT:
            raise ValueError(f"not {REGRESS_FORMAT}")
        return [
            SuiteCase(
                scenario=str(c["scenario"]),
                file=str(c["file"]),
                expected=str(c["expected"]),
                got=str(c["got"]),
                status=str(c["status"]),
                reason=str(c["reason"]),
                failing=tuple(map(str, c["failing"])),
                run_s=float(c["run_s"]) if c.get("run_s") is not None else None,
                log=str(Path(folder) / c["log"]) if c.get("log") else None,
            )
            for c in doc["cases"]
        ]
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InputError(f"{path}: not a regress summary ({exc})") from None


def suite_from_logs(folder: str | os.PathLike[str]) -> list[SuiteCase]:
    """Each run log's scenario ``[expect]`` against its verdict (the regress rules)."""
    from ..log.reader import read_run

    out = []
    for path in sorted(Path(folder).glob("*.mcap")):
        log = read_run(path)
        v = log.verdict
        expect = log.scenario.expect
        met = v is not None and expectation_met(expect, v)
        out.append(
            SuiteCase(
                scenario=log.scenario.name,
                file=log.scenario.source_path,
                expected=describe_expect(expect),
                got=describe_outcome(v) if v is not None else "no verdict (truncated log)",
                status="ok" if met else ("mismatch" if v is not None else "error"),
                reason="" if met else "the log ends before its verdict" if v is None else "",
                failing=tuple(v.failing) if v is not None else (),
                run_s=None,
                log=str(path),
            )
        )
    return out


def write_run_pages(
    cases: Sequence[SuiteCase],
    index_path: str | os.PathLike[str],
    *,
    write_run: Callable[[str, str, str], None],
) -> list[SuiteCase]:
    """Each case's run page beside its log (``write_run(log, page, href back to the index)``),
    the cases with the pages' hrefs relative to the index."""
    index_dir = os.path.dirname(os.path.abspath(index_path))
    out = []
    for c in cases:
        if c.log is None or not os.path.isfile(c.log):
            out.append(c)
            continue
        page = os.path.splitext(c.log)[0] + ".html"
        back = os.path.relpath(os.path.abspath(index_path), os.path.dirname(os.path.abspath(page)))
        write_run(c.log, page, back)
        out.append(_with_page(c, os.path.relpath(os.path.abspath(page), index_dir)))
    return out


def _with_page(c: SuiteCase, href: str) -> SuiteCase:
    from dataclasses import replace

    return replace(c, page=Path(href).as_posix())


def suite_html(cases: Sequence[SuiteCase], *, title: str) -> str:
    met = sum(c.status == "ok" for c in cases)
    return render(
        "suite.html.j2",
        title=title,
        cases=cases,
        met=met,
        passed=met == len(cases),
    )


# --- sweep ------------------------------------------------------------------------------------


def sweep_rows(folder: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], list[Vary], bool]:
    """The sweep's table rows (as ``batch.sweep.sweep_rows`` made them), its varied keys with
    their values in grid order, and whether it has a seed column."""
    import pyarrow.parquet as pq

    path = Path(folder) / SWEEP_TABLE
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises its own kinds for a file that is not Parquet
        raise InputError(f"{path}: not a sweep table ({str(exc).splitlines()[0]})") from None
    names = table.column_names
    if not names or names[0] != "index" or "ok" not in names:
        raise InputError(f"{path}: not a sweep table (no index and ok columns)")
    end = next(i for i, n in enumerate(names) if n in ("seed", "ok"))
    rows = table.to_pylist()
    varies = [Vary(key, tuple(dict.fromkeys(r[key] for r in rows))) for key in names[1:end]]
    return rows, varies, "seed" in names


def sweep_figures(rows: Sequence[dict[str, Any]], varies: Sequence[Vary]) -> dict[str, Any]:
    """Per varied key, every metric against it: passed runs green dots, the others red crosses."""
    figures: dict[str, Any] = {}
    metrics = [m for m in METRICS if any(r[m] is not None for r in rows)]
    cols = 3
    for vary in varies:
        if len(vary.values) < 2 or not metrics:
            continue
        numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in vary.values)
        n_rows = math.ceil(len(metrics) / cols)
        data: list[dict[str, Any]] = []
        layout: dict[str, Any] = {
            "height": 230 * n_rows + 60,
            "showlegend": False,
            "margin": {"l": 60, "r": 10, "t": 30, "b": 40},
            "grid": {"rows": n_rows, "columns": cols, "pattern": "independent"},
            "annotations": [],
            "hovermode": "closest",
        }
        for k, metric in enumerate(metrics, start=1):
            axis = "" if k == 1 else str(k)
            for passed, colour, symbol in ((True, "#1a7f37", "circle"), (False, "#c62828", "x")):
                pts = [r for r in rows if r["passed"] is passed and r[metric] is not None]
                data.append(
                    {
                        "type": "scatter",
                        "mode": "markers",
                        "x": [r[vary.key] if numeric else format_value(r[vary.key]) for r in pts],
                        "y": [r[metric] for r in pts],
                        "text": [f"run {r['index']}" for r in pts],
                        "name": "pass" if passed else "fail",
                        "xaxis": f"x{axis}",
                        "yaxis": f"y{axis}",
                        "marker": {"color": colour, "symbol": symbol, "size": 7},
                        "hovertemplate": "%{text}: %{y:.4g}<extra>" + metric + "</extra>",
                    }
                )
            layout[f"xaxis{axis}"] = {"title": {"text": vary.key, "font": {"size": 10}}}
            layout[f"yaxis{axis}"] = {"title": {"text": metric, "font": {"size": 10}}}
        figures[f"sweep-{vary.key}"] = {"data": data, "layout": layout}
    return figures


def sweep_html(
    rows: Sequence[dict[str, Any]],
    varies: Sequence[Vary],
    *,
    title: str,
    seeds: bool,
    pages: dict[int, str],
) -> str:
    keys = [v.key for v in varies] + (["seed"] if seeds else [])
    figures = sweep_figures(rows, varies)
    table = [
        {
            "index": r["index"],
            "params": [format_value(r[k]) for k in keys],
            "result": "pass" if r["passed"] else ("fail" if r["ok"] else "error"),
            "why": r["failing"] if r["ok"] else r["error"],
            "page": pages.get(int(r["index"])),
        }
        for r in rows
    ]
    return render(
        "sweep.html.j2",
        data={**shared_arrays(figures), "marks": []},
        title=title,
        keys=keys,
        varies=varies,
        bites=bite_lines(rows, varies),
        figures=list(figures),
        table=table,
        n_fail=sum(not r["passed"] for r in rows),
        n_error=sum(not r["ok"] for r in rows),
    )
