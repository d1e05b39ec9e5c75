"""Options regress and sweep share: where the runs go (``--jobs``, ``--scheduler``) and how long."""

from __future__ import annotations

import argparse

from ..batch import DEFAULT_TIMEOUT_S


def add_batch_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="local Dask worker processes, one run each at a time (default: all cores)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="run on an existing Dask cluster (tcp://HOST:PORT) instead of a local one; its "
        "workers need flightcheck installed and --out on a shared file system",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"wall-clock limit per run; a run still going is killed and failed "
        f"(default {DEFAULT_TIMEOUT_S:g} s)",
    )
