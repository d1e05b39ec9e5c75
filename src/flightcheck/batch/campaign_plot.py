"""Campaign plots (matplotlib, Agg), from ``campaign.parquet`` read back a batch of rows at a time
(two passes: the ranges, then the counts), so a plot never holds the runs either.

``pass_<key>.png`` per dispersed key (not the seeds): each check's pass probability against the
key, binned (equal widths; one bin per value of a key with few values), with its Clopper–Pearson
interval; a run that did not complete fails every check, an n/a one is left out (as in the
counts). ``margins.png``: each check's margin over the runs (< 0: failed).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from matplotlib.figure import Figure

from ..verdict import CHECK_NAMES
from .campaign_table import TABLE_PARQUET
from .disperse import Dispersion
from .stats import clopper_pearson
from .sweep import SEED_KEYS

MAX_BINS = 10
FEW_VALUES = 8  # a key with at most this many distinct values gets one bin per value
MARGIN_BINS = 30
_BATCH = 1024  # rows read at a time


def _batches(path: str, names: Sequence[str]) -> Iterator[dict[str, list[Any]]]:
    import pyarrow.parquet as pq

    for batch in pq.ParquetFile(path).iter_batches(batch_size=_BATCH, columns=list(names)):
        yield {name: batch.column(name).to_pylist() for name in names}


def _finite(x: Any) -> bool:
    return x is not None and math.isfinite(x)


@dataclass
class _Range:
    """What the first pass learns of a column: its finite extremes, and its values while few."""

    lo: float = math.inf
    hi: float = -math.inf
    values: set[Any] = field(default_factory=set)
    many: bool = False

    def add(self, values: Sequence[Any]) -> None:
        for v in values:
            if v is None:
                continue
            if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
                self.lo, self.hi = min(self.lo, v), max(self.hi, v)
            if not self.many:
                self.values.add(v)
                self.many = len(self.values) > FEW_VALUES


class _Bins:
    """Which bin a value falls in, and the bins' labels."""

    def __init__(self, r: _Range, kind: str, rows: int) -> None:
        self.categorical = kind not in ("float", "int") or not r.many
        if self.categorical:
            order = sorted(r.values, key=lambda v: (str(type(v)), v))
            self.index = {v: i for i, v in enumerate(order)}
            self.labels = [f"{v:g}" if isinstance(v, float) else str(v) for v in order]
            return
        self.lo, n = r.lo, min(MAX_BINS, max(2, round(math.sqrt(rows) / 2)))
        self.width = (r.hi - r.lo) / n or 1.0
        self.labels = [f"{r.lo + (i + 0.5) * self.width:.3g}" for i in range(n)]

    def of(self, v: Any) -> int | None:
        if v is None:
            return None
        if self.categorical:
            return self.index.get(v)
        return min(len(self.labels) - 1, int((float(v) - self.lo) / self.width))


def _passes(columns: Mapping[str, list[Any]], check: str) -> list[bool | None]:
    """A check's pass per run, a run that did not complete failing it."""
    col = columns["passed"] if check == "all" else columns[f"pass_{check}"]
    return [False if not ok else p for ok, p in zip(columns["ok"], col, strict=True)]


def _plot_pass_rates(
    key: str, bins: _Bins, counts: Mapping[str, tuple[list[int], list[int]]], confidence: float
) -> Figure:
    checks = list(counts)
    ncol = min(3, len(checks))
    nrow = math.ceil(len(checks) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 2.8 * nrow))  # no pyplot: no global backend state
    axes = fig.subplots(nrow, ncol, squeeze=False)
    x = list(range(len(bins.labels)))
    for ax, check in zip(axes.flat, checks, strict=False):
        k, n = counts[check]
        y, low, high = [], [], []
        for kb, nb in zip(k, n, strict=True):
            lo, hi = clopper_pearson(kb, nb, confidence)
            rate = kb / nb if nb else math.nan
            y.append(rate)
            low.append(rate - lo if nb else 0.0)
            high.append(hi - rate if nb else 0.0)
        ax.errorbar(x, y, yerr=[low, high], fmt="o-", c="tab:blue", ms=4, capsize=3, lw=1)
        ax.set_ylim(-0.03, 1.03)
        ax.set_title("every check" if check == "all" else check, fontsize=9)
        ax.set_xticks(x, bins.labels, fontsize=7, rotation=45 if len(x) > 5 else 0)
        ax.tick_params(labelsize=8)
    for ax in list(axes.flat)[len(checks) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"pass probability against {key} ({confidence:.0%} Clopper–Pearson intervals)",
        fontsize=10,
    )
    fig.supxlabel(key, fontsize=9)
    fig.tight_layout()
    return fig


def _plot_margins(
    hists: Mapping[str, tuple[list[int], float, float]], units: Mapping[str, str]
) -> Figure:
    checks = list(hists)
    ncol = min(3, len(checks))
    nrow = math.ceil(len(checks) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 2.6 * nrow))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for ax, check in zip(axes.flat, checks, strict=False):
        counts, lo, width = hists[check]
        edges = [lo + i * width for i in range(len(counts) + 1)]
        ax.stairs(counts, edges, fill=True, color="tab:blue", alpha=0.8)
        span = edges[-1] - lo
        note = ""
        if lo - span <= 0.0 <= edges[-1] + span:  # the limit, where it does not hide the runs
            ax.axvline(0.0, c="tab:red", ls="--", lw=1)
        else:
            note = ", every run > 0" if lo > 0 else ", every run < 0"
        unit = units.get(check, "")
        ax.set_title(f"{check}: margin{f' [{unit}]' if unit else ''}{note}", fontsize=9)
        ax.tick_params(labelsize=8)
    for ax in list(axes.flat)[len(checks) :]:
        ax.set_visible(False)
    fig.suptitle("margin to each check's limit over the runs (< 0: failed)", fontsize=10)
    fig.tight_layout()
    return fig


_Counts = dict[str, dict[str, tuple[list[int], list[int]]]]  # key → check → (passes, judged)
_Hists = dict[str, tuple[list[int], float, float]]  # check → (counts, low edge, bin width)


def _count(
    path: str,
    names: Sequence[str],
    ranges: Mapping[str, _Range],
    bins: Mapping[str, _Bins],
    checks: Sequence[str],
) -> tuple[_Counts, _Hists]:
    """The second pass: per key, bin and check the runs judged and passed; the margins'
    histograms over the ranges of the first pass."""
    counts: _Counts = {
        k: {c: ([0] * len(b.labels), [0] * len(b.labels)) for c in checks} for k, b in bins.items()
    }
    hists: _Hists = {}
    for c in CHECK_NAMES:
        r = ranges[f"margin_{c}"]
        if r.lo <= r.hi:
            hists[c] = ([0] * MARGIN_BINS, r.lo, (r.hi - r.lo) / MARGIN_BINS or 1.0)
    for cols in _batches(path, names):
        for key, b in bins.items():
            which = [b.of(v) for v in cols[key]]
            for check in checks:
                k, n = counts[key][check]
                for i, p in zip(which, _passes(cols, check), strict=True):
                    if i is not None and p is not None:
                        n[i] += 1
                        k[i] += bool(p)
        for check, (h, lo, width) in hists.items():
            for m in filter(_finite, cols[f"margin_{check}"]):
                h[min(MARGIN_BINS - 1, int((m - lo) / width))] += 1
    return counts, hists


def _ranges(path: str, names: Sequence[str]) -> dict[str, _Range]:
    """The first pass: every column's range and (while few) values."""
    ranges = {name: _Range() for name in names}
    for cols in _batches(path, names):
        for name, values in cols.items():
            ranges[name].add(values)
    return ranges


def plot_campaign(
    out_dir: str,
    dispersions: Sequence[Dispersion],
    confidence: float,
    units: Mapping[str, str] | None = None,
) -> list[str]:
    """Every campaign plot from the table in ``out_dir``; the files written."""
    import pyarrow.parquet as pq

    path = os.path.join(out_dir, TABLE_PARQUET)
    keys = [d for d in dispersions if d.key not in SEED_KEYS]
    names = ["ok", "passed"] + [d.key for d in keys]
    names += [f"{what}_{c}" for c in CHECK_NAMES for what in ("pass", "margin")]
    ranges = _ranges(path, names)
    rows = pq.ParquetFile(path).metadata.num_rows
    checks = ["all"] + [c for c in CHECK_NAMES if ranges[f"pass_{c}"].values]
    bins = {d.key: _Bins(ranges[d.key], d.kind, rows) for d in keys}
    bins = {k: b for k, b in bins.items() if len(b.labels) >= 2}
    counts, hists = _count(path, names, ranges, bins, checks)
    written = []
    for key, b in bins.items():
        out = os.path.join(out_dir, f"pass_{key.replace('.', '_')}.png")
        _plot_pass_rates(key, b, counts[key], confidence).savefig(out, dpi=90)
        written.append(out)
    if hists:
        out = os.path.join(out_dir, "margins.png")
        _plot_margins(hists, units or {}).savefig(out, dpi=90)
        written.append(out)
    return written
