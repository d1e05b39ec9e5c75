"""Options regress and sweep share: where the runs go (``--jobs``, ``--scheduler``, ``--bind``) and
how long."""

from __future__ import annotations

import argparse
import ipaddress
import math

from ..batch import DEFAULT_TIMEOUT_S
from ..errors import UsageError
from ..net import LOOPBACK
from ._common import add_memory_budget_option, apply_memory_budget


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
        "--bind",
        metavar="ADDR",
        help=f"address the local cluster listens on (default {LOOPBACK}, this machine only)",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"wall-clock limit per run; a run still going is killed and failed "
        f"(default {DEFAULT_TIMEOUT_S:g} s)",
    )
    add_memory_budget_option(p)


def check_batch_options(args: argparse.Namespace) -> None:
    """Refuse bad values before anything is started or written (UsageError: one line)."""
    apply_memory_budget(args.memory_budget)  # (the local workers inherit it)
    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        raise UsageError(f"--timeout {args.timeout:g}: must be a positive number of seconds")
    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: must be at least 1")
    if args.jobs is not None and args.scheduler:
        raise UsageError("--jobs and --scheduler exclude each other (the cluster has its workers)")
    if args.bind is not None and args.scheduler:
        raise UsageError("--bind and --scheduler exclude each other (--bind: a local cluster)")
    if args.bind is not None:
        try:
            ipaddress.ip_address(args.bind)
        except ValueError:
            raise UsageError(f"--bind {args.bind}: not an IP address (e.g. 127.0.0.1)") from None


def bind_of(args: argparse.Namespace) -> str:
    """Where the local cluster listens: ``--bind`` or loopback."""
    return str(args.bind) if args.bind is not None else LOOPBACK
