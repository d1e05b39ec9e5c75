"""``flightcheck report RUN.mcap | LOG … --scenario S | FOLDER [--out FILE] [--screenshot PNG]``.

Writes one self-contained HTML page (``report``): of a run log (default ``RUN.html`` beside
it); of foreign logs checked against ``--scenario`` (``[--plan P] [--vehicle ID …]`` as
``review`` takes them; default beside the first log); of a regress, sweep or run-log folder (its
index, default ``FOLDER/index.html``, and each run's page beside its log). ``--screenshot``
renders the page in headless Chromium to a PNG (in a ``--window WxH`` window). Exit 0 when
written, 2 on bad input.
"""

from __future__ import annotations

import argparse
import os

from ..errors import UsageError
from ._common import EXIT_OK


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "report",
        help="write a run, regress or sweep report: one HTML page that needs no network",
        description="Write a self-contained HTML page of a run log, of foreign logs (with "
        "--scenario) or of a regress/sweep folder (its index and each run's page).",
    )
    p.add_argument(
        "inputs",
        nargs="+",
        metavar="LOG|FOLDER",
        help="a run log (.mcap), foreign logs (.ulg, .bin, .tlog) with --scenario, or a folder",
    )
    p.add_argument("--out", metavar="FILE.html", help="where the page goes (see above)")
    p.add_argument("--scenario", metavar="SCENARIO", help="the scenario foreign logs flew")
    p.add_argument("--plan", metavar="PLAN.json", help="the plan foreign logs flew")
    p.add_argument(
        "--vehicle", action="append", default=[], metavar="ID", help="each foreign log's vehicle"
    )
    p.add_argument(
        "--screenshot", metavar="OUT.png", help="render the page in headless Chromium to a PNG"
    )
    p.add_argument(
        "--window",
        default="1400x1000",
        metavar="WxH",
        help="the browser window --screenshot draws in, in pixels (default 1400x1000)",
    )
    p.set_defaults(func=run)


def _out(args: argparse.Namespace, default: str) -> str:
    out = args.out or default
    if not out.endswith((".html", ".htm")):
        raise UsageError(f"{out}: --out: the page must end in .html")
    if not os.path.isdir(os.path.dirname(os.path.abspath(out))):
        raise UsageError(f"{out}: --out: no such directory")
    return out


def run(args: argparse.Namespace) -> int:
    if args.screenshot and not args.screenshot.endswith(".png"):
        raise UsageError(f"{args.screenshot}: --screenshot: the file must end in .png")
    window = _window(args.window)
    from ..report import write

    first = args.inputs[0]
    if os.path.isdir(first):
        if len(args.inputs) > 1 or args.scenario:
            raise UsageError(f"{first}: a folder is reported alone, without --scenario")
        out = _out(args, os.path.join(first, "index.html"))
        written = write.folder_report(first, out)
        print(f"wrote {out} and {len(written) - 1} run page(s)")
    elif args.scenario:
        from .review import foreign_review, log_line

        out = _out(args, os.path.splitext(first)[0] + ".html")
        review = foreign_review(argparse.Namespace(**vars(args), logs=args.inputs))
        for vid, lg in review.logs:
            print(log_line(vid, lg))
        write.foreign_report(review, out)
        print(f"wrote {out}")
    else:
        if len(args.inputs) > 1:
            raise UsageError("one run log per page (a folder of them: report the folder)")
        if args.plan or args.vehicle:
            raise UsageError("--plan and --vehicle go with --scenario (foreign logs)")
        if not os.path.isfile(first):
            raise UsageError(f"{first}: no such file or folder")
        out = _out(args, os.path.splitext(first)[0] + ".html")
        write.log_report(first, out)
        print(f"wrote {out}")
    if args.screenshot:
        screenshot(out, args.screenshot, window)
        print(f"wrote {args.screenshot}")
    return EXIT_OK


def _window(text: str) -> tuple[int, int]:
    w, _, h = text.partition("x")
    if not (w.isdigit() and h.isdigit() and 100 <= int(w) <= 10000 and 100 <= int(h) <= 20000):
        raise UsageError(f"--window {text}: expected WIDTHxHEIGHT in pixels, e.g. 1400x1000")
    return int(w), int(h)


def screenshot(page: str, png: str, window: tuple[int, int]) -> None:
    """The page as headless Chromium draws it (one line, exit 2, when there is none)."""
    from ..report.browser import BrowserError, open_page

    try:
        visit = open_page(page, screenshot=png, width=window[0], height=window[1])
    except BrowserError as exc:
        raise UsageError(f"--screenshot: {exc}") from None
    for err in visit.errors:
        print(f"warning: {page}: {err}")
