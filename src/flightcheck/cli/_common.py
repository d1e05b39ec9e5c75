"""What every subcommand shares: exit codes, the one-line error, plain tables, JSON files.

Imports nothing heavy: every subcommand module imports this one when the parser is built.
"""

from __future__ import annotations

import json
import math
import os
import secrets
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..verdict import Verdict

EXIT_OK = 0
EXIT_CHECK_FAILED = 1
EXIT_BAD_INPUT = 2


def add_memory_budget_option(p: Any) -> None:
    p.add_argument(
        "--memory-budget",
        metavar="SIZE",
        help="most memory one field's tangent graph may take, e.g. 2G, 512M, 50%% (default: "
        "$FLIGHTCHECK_MEMORY_BUDGET, else a quarter of this machine's memory)",
    )


def apply_memory_budget(text: str | None) -> None:
    """``--memory-budget``: checked, then set for the planner here and in every process this
    one starts (the environment is inherited)."""
    if text is None:
        return
    from ..errors import UsageError
    from ..planning.budget import ENV, parse_size

    try:
        parse_size(text)
    except ValueError as exc:
        raise UsageError(f"--memory-budget {exc}") from None
    os.environ[ENV] = text


def report_error(exc: BaseException) -> None:
    """Print ``error: <one line>`` to stderr."""
    if isinstance(exc, FileNotFoundError) and exc.filename:
        msg = f"{exc.filename}: no such file"
    else:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    print(f"error: {msg}", file=sys.stderr)


def format_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A plain, aligned text table (numbers right-aligned)."""
    cells = [[_fmt(c) for c in row] for row in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(headers)]
    numeric = [bool(rows) and all(_is_num(row[i]) for row in rows) for i in range(len(headers))]

    def line(values: Sequence[str]) -> str:
        return "  ".join(
            v.rjust(w) if num else v.ljust(w)
            for v, w, num in zip(values, widths, numeric, strict=True)
        ).rstrip()

    out = [line(list(headers)), line(["-" * w for w in widths])]
    out += [line(r) for r in cells]
    return "\n".join(out)


def _is_num(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.1f}"
    return str(v)


def write_json(path: str, doc: Any) -> None:
    """Write ``doc`` as strict JSON to ``path``, through a temporary file renamed at the end
    (created as every output is: 0666 less the umask)."""
    tmp = f"{path}.tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1, allow_nan=False)
        fh.write("\n")
    os.replace(tmp, path)


def _num(v: float, unit: str) -> object:
    if not math.isfinite(v):
        return "-"
    return round(v, 3 if unit == "deg/s" else 2)


_RESULT = {"pass": "pass", "fail": "FAIL", "n/a": "n/a"}  # CheckResult.status → table cell


def verdict_table(verdict: Verdict) -> str:
    """The checks of one verdict as a table, and a closing line with the result."""
    rows = [
        (
            c.subject,
            c.check,
            _RESULT[c.status],
            _num(c.value, c.unit),
            _num(c.limit, c.unit),
            c.unit,
            "-" if c.t_s is None else round(c.t_s, 1),
            c.detail,
        )
        for c in verdict.checks
    ]
    headers = ("vehicle", "check", "result", "value", "limit", "unit", "t s", "detail")
    n_na = sum(not c.applicable for c in verdict.checks)
    n_run = len(verdict.checks) - n_na
    n_fail = sum(c.applicable and not c.passed for c in verdict.checks)
    if verdict.passed:
        last = f"{verdict.scenario}: passed ({n_run} checks)"
    else:
        last = f"{verdict.scenario}: FAILED {n_fail} of {n_run} checks"
        if verdict.failing:
            last += f" ({', '.join(verdict.failing)})"
    if n_na:  # never counted as passed: said apart
        last += f"; {n_na} not applicable ({', '.join(verdict.not_applicable)})"
    return format_table(headers, rows) + "\n" + last


def temp_beside(dest: str, suffix: str = ".part") -> str:
    """A new empty file of a name no one else has, beside ``dest``, to be renamed onto it: with
    the mode every output gets (0666 less the umask; ``tempfile.mkstemp`` would give 0600)."""
    folder = os.path.dirname(os.path.abspath(dest))
    while True:
        tmp = os.path.join(folder, f".tmp-{secrets.token_hex(8)}{suffix}")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:  # taken: draw another name
            continue
        return tmp


def write_all(writers: list[tuple[str, Callable[[str], None]]]) -> None:
    """Write every output to a temporary file beside it, then rename them all (or none)."""
    temps: list[tuple[str, str]] = []
    try:
        for dest, write in writers:
            tmp = temp_beside(dest)
            temps.append((tmp, dest))
            write(tmp)
        for tmp, dest in temps:
            os.replace(tmp, dest)
        temps.clear()
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
