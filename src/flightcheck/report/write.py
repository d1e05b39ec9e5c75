"""Writing reports: a run log's page, foreign logs' page, a folder's index with its runs' pages.

``folder_report`` reads what the folder is (``index.folder_kind``) and writes the index and,
beside every run log it names, that run's page (linked both ways).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from ..verdict import MISSION_ID
from .render import render, write_page
from .run_page import RunPage, page_data, page_from_foreign, page_from_log

if TYPE_CHECKING:
    from ..log.foreign.review import ForeignReview


def run_html(page: RunPage, *, index_href: str | None = None) -> str:
    return render(
        "run.html.j2", page=page, data=page_data(page), index_href=index_href, mission=MISSION_ID
    )


def log_report(
    log_path: str | os.PathLike[str], out: str | os.PathLike[str], *, index_href: str | None = None
) -> RunPage:
    """The page of one run log, written to ``out``."""
    from ..log.reader import read_run

    page = page_from_log(read_run(log_path))
    write_page(out, run_html(page, index_href=index_href))
    return page


def foreign_report(review: ForeignReview, out: str | os.PathLike[str]) -> RunPage:
    page = page_from_foreign(review)
    write_page(out, run_html(page))
    return page


def folder_report(folder: str | os.PathLike[str], out: str | os.PathLike[str]) -> list[str]:
    """The index of a regress, sweep or run-log folder at ``out``, and its runs' pages; the
    paths written, the index last."""
    from .index import (
        CampaignNotSupported,
        folder_kind,
        suite_from_document,
        suite_from_logs,
        suite_html,
        sweep_html,
        sweep_rows,
        write_run_pages,
    )

    kind = folder_kind(folder)
    written: list[str] = []

    def run_page(log: str, page: str, back: str) -> None:
        log_report(log, page, index_href=back)
        written.append(page)

    title = Path(os.path.abspath(folder)).name
    if kind == "campaign":
        raise CampaignNotSupported(
            f"{folder}: a campaign folder (flightcheck.campaign/1): its report is not written yet"
        )
    if kind == "sweep":
        rows, varies, seeds = sweep_rows(folder)
        pages = {}
        index_dir = os.path.dirname(os.path.abspath(out))
        for r in rows:
            log = os.path.join(folder, "runs", f"{int(r['index']):04d}.mcap")
            if os.path.isfile(log):
                page = os.path.splitext(log)[0] + ".html"
                back = os.path.relpath(os.path.abspath(out), os.path.dirname(os.path.abspath(page)))
                run_page(log, page, back)
                pages[int(r["index"])] = Path(
                    os.path.relpath(os.path.abspath(page), index_dir)
                ).as_posix()
        html = sweep_html(rows, varies, title=f"sweep {title}", seeds=seeds, pages=pages)
    else:
        cases = suite_from_document(folder) if kind == "regress" else suite_from_logs(folder)
        cases = write_run_pages(cases, out, write_run=run_page)
        html = suite_html(cases, title=f"regress {title}")
    write_page(out, html)
    written.append(os.fspath(out))
    return written
