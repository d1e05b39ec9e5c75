"""The ``flightcheck`` command: argument parsing, tables and exit codes; no logic of its own.

Each subcommand lives in its own module here and exposes ``add_parser(subparsers)``, which
registers it and sets ``func`` (``args -> int``). Exit codes everywhere: 0 ok, 1 a check failed,
2 bad input or infeasible. Bad input is one ``error: …`` line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ..errors import InputError
from ._common import EXIT_BAD_INPUT, report_error

# Subcommand modules, in the order ``--help`` lists them. Each imports only argparse and the
# standard library at module level: what a command needs it imports when it runs.
_COMMANDS = (
    "plan",
    "export",
    "fly",
    "review",
    "view",
    "report",
    "regress",
    "sweep",
    "campaign",
    "airframe",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flightcheck",
        description="Plan UAV trajectories around SAM sites, fly them in JSBSim, check every run.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"flightcheck {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except (InputError, FileNotFoundError) as exc:
        report_error(exc)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
