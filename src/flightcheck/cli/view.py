"""``flightcheck view RUN.mcap [RUN2.mcap …]``: review runs in the Rerun viewer.

Each log becomes one recording (its own id, the run's layout embedded). By default the native
viewer is spawned (one viewer, one recording per run); ``--save OUT.rrd`` writes a file instead
(with several runs, one file each: ``OUT-<log stem>.rrd``); ``--serve`` serves the web viewer and
its gRPC server and prints the address; ``--screenshot OUT.png`` renders one run in a headless
viewer. Every server and viewer listens on 127.0.0.1 unless ``--bind ADDR`` says otherwise
(``view.servers``). Without a display and without any of these, one line says so, exit 2.

``--scenario SCENARIO [--plan PLAN.json] [--vehicle ID …]`` shows foreign logs (PX4 ULog, ArduPilot
DataFlash, MAVLink tlog) instead: read and checked as ``review`` does them (one recording of all
the logs together, against the scenario; its ``logs`` property says what each log held).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from ..errors import UsageError
from ._common import EXIT_BAD_INPUT, EXIT_OK


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "view",
        help="review runs in the Rerun viewer (or write .rrd files)",
        description="Open run logs (MCAP) in the Rerun viewer, one recording per run.",
    )
    p.add_argument(
        "logs",
        nargs="+",
        metavar="LOG",
        help="run logs written by fly -o, or foreign logs (.ulg, .bin, .tlog) with --scenario",
    )
    p.add_argument("--scenario", metavar="SCENARIO", help="the scenario foreign logs flew")
    p.add_argument("--plan", metavar="PLAN.json", help="the plan foreign logs flew")
    p.add_argument(
        "--vehicle", action="append", default=[], metavar="ID", help="each foreign log's vehicle"
    )
    out = p.add_mutually_exclusive_group()
    out.add_argument("--save", metavar="OUT.rrd", help="write a .rrd file instead of a viewer")
    out.add_argument(
        "--serve",
        action="store_true",
        help="serve the web viewer (and its gRPC server) on --bind, print its URL",
    )
    p.add_argument(
        "--screenshot",
        metavar="OUT.png",
        help="render the first run in a headless viewer to a PNG (needs a Vulkan driver)",
    )
    p.add_argument(
        "--port", type=int, default=9090, help="web viewer port for --serve (default 9090; 0: free)"
    )
    p.add_argument(
        "--grpc-port",
        type=int,
        default=9876,
        help="gRPC port of the recording's server (--serve) or of the viewer (default 9876; "
        "0 with --serve: free)",
    )
    p.add_argument(
        "--bind",
        metavar="ADDR",
        default="127.0.0.1",
        help="address the servers and the viewer listen on (default 127.0.0.1, this machine "
        "only; 0.0.0.0: every interface)",
    )
    p.set_defaults(func=run)


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def save_paths(save: str, logs: list[str]) -> list[Path]:
    """``OUT.rrd`` for one log; ``OUT-<log stem>.rrd`` each for several (numbered on a clash)."""
    out = Path(save)
    if len(logs) == 1:
        return [out]
    stems = [Path(p).stem for p in logs]
    if len(set(stems)) < len(stems):
        stems = [f"{i}-{s}" for i, s in enumerate(stems, start=1)]
    return [out.with_name(f"{out.stem}-{s}{out.suffix}") for s in stems]


def run(args: argparse.Namespace) -> int:
    bind = _checked_bind(args)
    if not (args.save or args.serve or args.screenshot) and not has_display():
        print(
            "error: no display ($DISPLAY and $WAYLAND_DISPLAY unset): "
            "use --save OUT.rrd to write a file or --serve for the web viewer",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT

    from ..view import recording as rerun_view

    recs = _recordings(args)
    if args.screenshot:
        return _screenshot(args, recs)
    if args.save:
        for rec, out in zip(recs, save_paths(args.save, args.logs), strict=True):
            rerun_view.save_rrd(rec, out)
            print(f"wrote {out}")
        return EXIT_OK
    if args.serve:
        return _serve(recs, bind, args.port, args.grpc_port)
    for rec in recs:
        rerun_view.spawn_viewer(rec, bind=bind, port=args.grpc_port)
    return EXIT_OK


def _checked_bind(args: argparse.Namespace) -> str:
    """The address to listen on, once the options are known to fit together (else one line)."""
    from ..view.servers import check_bind

    bind = check_bind(args.bind)
    for name, port in (("--port", args.port), ("--grpc-port", args.grpc_port)):
        if not 0 <= port <= 65535:
            raise UsageError(f"{name} {port}: must be a port number (0..65535)")
    if args.screenshot and (args.serve or len(args.logs) > 1):
        raise UsageError("--screenshot takes one run log and no --serve")
    if args.save and not args.save.endswith(".rrd"):
        raise UsageError(f"{args.save}: --save wants a .rrd file name")
    return bind


def _recordings(args: argparse.Namespace) -> list[Any]:
    """One recording per run log, or one of all the foreign logs (then ``args.logs`` keeps
    only the first, so that ``--save`` writes one file)."""
    from ..log.reader import read_run
    from ..view import recording as rerun_view

    if args.scenario:  # foreign logs: one recording of them all, checked as review does
        from .review import foreign_review, log_line

        review = foreign_review(args)
        for vid, lg in review.logs:
            print(log_line(vid, lg))
        args.logs = args.logs[:1]  # one recording: one file for --save
        return [rerun_view.recording_from_foreign(review)]
    if args.plan or args.vehicle:
        raise UsageError("--plan and --vehicle go with --scenario (foreign logs)")
    # Read every log first: a bad one is reported before anything is written or opened.
    runs = [read_run(p) for p in args.logs]
    recs = [
        rerun_view.recording_from_log(r, recording_id=rerun_view.log_recording_id(r.path))
        for r in runs
    ]
    for r in runs:
        if r.truncated:
            print(
                f"{r.path}: truncated log (the run did not finish writing); showing what is there"
            )
    return recs


def _screenshot(args: argparse.Namespace, recs: list[Any]) -> int:
    """``--screenshot``: the first recording rendered headless (and kept with ``--save``)."""
    from ..view import recording as rerun_view
    from ..view.screenshot import ScreenshotError, screenshot, vulkan_available

    if not vulkan_available():
        raise UsageError(
            "--screenshot: no Vulkan driver for the headless viewer "
            "(Debian: apt-get install mesa-vulkan-drivers)"
        )
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(args.save) if args.save else Path(tmp) / "run.rrd"
        rerun_view.save_rrd(recs[0], rrd)
        try:
            screenshot(rrd, args.screenshot)
        except ScreenshotError as exc:
            print(f"error: --screenshot: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    for out in (args.save, args.screenshot):
        if out:
            print(f"wrote {out}")
    return EXIT_OK


def _serve(recs: list[Any], bind: str, web_port: int, grpc_port: int) -> int:
    from ..view.servers import serve

    served = serve(bind, web_port, grpc_port)
    # a plain kill (SIGTERM) stops the server process too, as Ctrl-C does
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(EXIT_OK))
    try:
        for rec in recs:
            rec.connect_grpc(served.grpc_url)
            rec.flush()
        print(f"serving the Rerun web viewer at {served.url}", flush=True)
        if bind in ("0.0.0.0", "::"):
            print(f"listening on {bind}: every network interface of this machine", flush=True)
        print("press Ctrl-C to stop", flush=True)
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C is how the user stops serving
            _block(served.process.proc)
    finally:
        served.process.stop()
    return EXIT_OK


def _block(proc: Any) -> None:
    """Keep the process alive until Ctrl-C (or until the server process ends)."""
    while proc.poll() is None:
        time.sleep(1.0)
