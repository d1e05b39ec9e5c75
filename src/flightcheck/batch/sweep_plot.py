"""Sweep plots: one PNG per varied key, every metric of the table against it (matplotlib, Agg).

Runs that passed every check are green dots, the others red crosses; a grey line joins the mean
of each value (over the other keys and seeds). The turn-rate panel shows the limit applied, the
clearance panel the true range (0 m).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

from matplotlib.figure import Figure

from .sweep import METRICS, Vary, format_value


def plot_sweep(rows: Sequence[dict[str, Any]], varies: Sequence[Vary], out_dir: str) -> list[str]:
    """One PNG per varied key: every metric against it, runs that failed a check in red."""
    written = []
    metrics = [m for m in METRICS if any(r[m] is not None for r in rows)]
    for vary in varies:
        if len(vary.values) < 2 or not metrics:
            continue
        numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in vary.values)
        pos = {v: (float(v) if numeric else float(i)) for i, v in enumerate(vary.values)}  # type: ignore[arg-type]  # numeric
        ncol = 3
        nrow = math.ceil(len(metrics) / ncol)
        fig = Figure(figsize=(4.2 * ncol, 2.8 * nrow))  # no pyplot: no global backend state
        axes = fig.subplots(nrow, ncol, squeeze=False)
        for ax, metric in zip(axes.flat, metrics, strict=False):
            for passed, style in (
                (True, dict(c="tab:green", marker="o")),
                (False, dict(c="tab:red", marker="x")),
            ):
                pts = [
                    (pos[r[vary.key]], r[metric])
                    for r in rows
                    if r["passed"] is passed and r[metric] is not None
                ]
                if pts:
                    ax.scatter(
                        *zip(*pts, strict=True), s=22, label="pass" if passed else "fail", **style
                    )
            means = []
            for v in vary.values:
                ys = [r[metric] for r in rows if r[vary.key] == v and r[metric] is not None]
                if ys:
                    means.append((pos[v], sum(ys) / len(ys)))
            if len(means) > 1:
                ax.plot(*zip(*means, strict=True), c="0.5", lw=1, zorder=0)
            if metric == "max_turn_rate_dps":  # the limit applied, per value (it may vary)
                lim = [
                    (pos[r[vary.key]], r["turn_rate_limit_dps"])
                    for r in rows
                    if r["turn_rate_limit_dps"] is not None
                ]
                if lim:
                    lim.sort()
                    ax.plot(*zip(*lim, strict=True), c="tab:orange", ls="--", lw=1, label="limit")
            if metric == "min_clearance_m":
                ax.axhline(0.0, c="tab:orange", ls="--", lw=1, label="true range")
            ax.set_title(metric, fontsize=9)
            ax.tick_params(labelsize=8)
            if not numeric:
                ax.set_xticks(list(pos.values()), [format_value(v) for v in vary.values])
        for ax in list(axes.flat)[len(metrics) :]:
            ax.set_visible(False)
        axes.flat[0].legend(fontsize=7)
        fig.suptitle(f"sweep over {vary.key}", fontsize=11)
        fig.supxlabel(vary.key, fontsize=9)
        fig.tight_layout()
        path = os.path.join(out_dir, f"sweep_{vary.key.replace('.', '_').replace('*', 'all')}.png")
        fig.savefig(path, dpi=90)
        written.append(path)
    return written
