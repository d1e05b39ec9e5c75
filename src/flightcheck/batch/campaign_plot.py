"""Campaign plots (matplotlib, Agg), read back from ``campaign.parquet``.

``pass_<key>.png`` per dispersed key (not the seeds): each check's pass probability against the
key, binned (equal widths; one bin per value of a key with few values), with its Clopper–Pearson
interval; a run that did not complete fails every check, an n/a one is left out (as in the
counts). ``margins.png``: each check's margin over the runs (< 0: failed).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

from matplotlib.figure import Figure

from ..verdict import CHECK_NAMES
from .campaign_table import TABLE_PARQUET
from .disperse import Dispersion
from .stats import clopper_pearson
from .sweep import SEED_KEYS

MAX_BINS = 10
FEW_VALUES = 8  # a key with at most this many distinct values gets one bin per value


def _bins(values: Sequence[Any], kind: str) -> tuple[list[Any], list[str]]:
    """The bin of each value (None stays None) and the bins' labels, in order."""
    distinct = sorted({v for v in values if v is not None}, key=lambda v: (str(type(v)), v))
    if kind not in ("float", "int") or len(distinct) <= FEW_VALUES:
        index = {v: i for i, v in enumerate(distinct)}
        return [index.get(v) for v in values], [
            f"{v:g}" if isinstance(v, float) else str(v) for v in distinct
        ]
    lo, hi = float(distinct[0]), float(distinct[-1])
    n = min(MAX_BINS, max(2, round(math.sqrt(len(values)) / 2)))
    width = (hi - lo) / n
    which = [None if v is None else min(n - 1, int((float(v) - lo) / width)) for v in values]
    labels = [f"{lo + (i + 0.5) * width:.3g}" for i in range(n)]
    return which, labels


def _rates(
    which: Sequence[Any], passes: Sequence[bool | None], n_bins: int, confidence: float
) -> list[tuple[float, float, float, int]]:
    """Per bin: pass rate, interval low and high, runs judged (NaN rate with none)."""
    k, n = [0] * n_bins, [0] * n_bins
    for b, p in zip(which, passes, strict=True):
        if b is None or p is None:
            continue
        n[b] += 1
        k[b] += bool(p)
    out = []
    for kb, nb in zip(k, n, strict=True):
        low, high = clopper_pearson(kb, nb, confidence)
        out.append((kb / nb if nb else math.nan, low, high, nb))
    return out


def _passes(columns: Mapping[str, list[Any]], check: str) -> list[bool | None]:
    """A check's pass per run, a run that did not complete failing it."""
    col = columns["passed"] if check == "all" else columns[f"pass_{check}"]
    return [False if not ok else p for ok, p in zip(columns["ok"], col, strict=True)]


def _checks(columns: Mapping[str, list[Any]]) -> list[str]:
    return ["all"] + [c for c in CHECK_NAMES if any(p is not None for p in columns[f"pass_{c}"])]


def plot_pass_rates(
    columns: Mapping[str, list[Any]], d: Dispersion, out_dir: str, confidence: float
) -> str | None:
    """``pass_<key>.png``: every check's pass probability against ``d.key``."""
    which, labels = _bins(columns[d.key], d.kind)
    if len(labels) < 2:
        return None
    checks = _checks(columns)
    ncol = min(3, len(checks))
    nrow = math.ceil(len(checks) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 2.8 * nrow))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    x = list(range(len(labels)))
    for ax, check in zip(axes.flat, checks, strict=False):
        rates = _rates(which, _passes(columns, check), len(labels), confidence)
        y = [r[0] for r in rates]
        err = [
            [r[0] - r[1] if r[3] else 0.0 for r in rates],
            [r[2] - r[0] if r[3] else 0.0 for r in rates],
        ]
        ax.errorbar(x, y, yerr=err, fmt="o-", c="tab:blue", ms=4, capsize=3, lw=1)
        ax.set_ylim(-0.03, 1.03)
        ax.set_title("every check" if check == "all" else check, fontsize=9)
        ax.set_xticks(x, labels, fontsize=7, rotation=45 if len(labels) > 5 else 0)
        ax.tick_params(labelsize=8)
    for ax in list(axes.flat)[len(checks) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"pass probability against {d.key} ({confidence:.0%} Clopper–Pearson intervals)",
        fontsize=10,
    )
    fig.supxlabel(d.key, fontsize=9)
    fig.tight_layout()
    path = os.path.join(out_dir, f"pass_{d.key.replace('.', '_')}.png")
    fig.savefig(path, dpi=90)
    return path


def plot_margins(
    columns: Mapping[str, list[Any]], out_dir: str, units: Mapping[str, str]
) -> str | None:
    """``margins.png``: a histogram of each check's margin (the dashed line: the limit)."""
    checks = [c for c in CHECK_NAMES if any(_finite(m) for m in columns[f"margin_{c}"])]
    if not checks:
        return None
    ncol = min(3, len(checks))
    nrow = math.ceil(len(checks) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 2.6 * nrow))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for ax, check in zip(axes.flat, checks, strict=False):
        margins = [m for m in columns[f"margin_{check}"] if _finite(m)]
        ax.hist(margins, bins=30, color="tab:blue", alpha=0.8)
        ax.axvline(0.0, c="tab:red", ls="--", lw=1)
        unit = units.get(check, "")
        ax.set_title(f"{check}: margin{f' [{unit}]' if unit else ''}", fontsize=9)
        ax.tick_params(labelsize=8)
    for ax in list(axes.flat)[len(checks) :]:
        ax.set_visible(False)
    fig.suptitle("margin to each check's limit over the runs (< 0: failed)", fontsize=10)
    fig.tight_layout()
    path = os.path.join(out_dir, "margins.png")
    fig.savefig(path, dpi=90)
    return path


def _finite(x: Any) -> bool:
    return x is not None and math.isfinite(x)


def plot_campaign(
    out_dir: str,
    dispersions: Sequence[Dispersion],
    confidence: float,
    units: Mapping[str, str] | None = None,
) -> list[str]:
    """Every campaign plot from the table in ``out_dir``; the files written."""
    import pyarrow.parquet as pq

    keys = [d for d in dispersions if d.key not in SEED_KEYS]
    names = ["ok", "passed"] + [d.key for d in keys]
    names += [f"{what}_{c}" for c in CHECK_NAMES for what in ("pass", "margin")]
    table = pq.read_table(os.path.join(out_dir, TABLE_PARQUET), columns=names)
    columns = {name: table.column(name).to_pylist() for name in names}
    written = [plot_pass_rates(columns, d, out_dir, confidence) for d in keys]
    written.append(plot_margins(columns, out_dir, units or {}))
    return [p for p in written if p is not None]
