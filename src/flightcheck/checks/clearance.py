"""The no-fly-zone check: how close the flown track came to each SAM site's true range.

``nfz_clearance``: the smallest horizontal distance from the flown track (the polyline through
the samples, so nothing between samples is missed) to each SAM's centre minus its true range,
> 0 to pass; pop-up sites count from the time they appear. The detail gives the share of the
safety margin used (0 % = never inside the safe circle, 100 % = reached the true range).
"""

from __future__ import annotations

import math

import numpy as np

from ..scenario.model import Sam, Scenario
from ..trace import FloatArray, Trace
from ..verdict import CheckResult
from .common import place_of, track_distance


def _sites(scenario: Scenario) -> list[tuple[Sam, float]]:
    """Every SAM with the time it exists from (0 for fixed sites, ``t_s`` for pop-ups)."""
    return [(s, 0.0) for s in scenario.sams] + [(p.sam, p.t_s) for p in scenario.popups]


def _track_from(tr: Trace, t0: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Time, east and north of the track from ``t0`` on (the position at ``t0`` interpolated)."""
    t = tr.t_s
    k0 = int(np.searchsorted(t, t0, side="left"))
    if k0 == 0 or k0 >= t.shape[0] or t[k0] == t0:
        return t[k0:], tr.east_m[k0:], tr.north_m[k0:]
    f = (t0 - t[k0 - 1]) / (t[k0] - t[k0 - 1])
    e0 = tr.east_m[k0 - 1] + f * (tr.east_m[k0] - tr.east_m[k0 - 1])
    n0 = tr.north_m[k0 - 1] + f * (tr.north_m[k0] - tr.north_m[k0 - 1])
    return (
        np.concatenate(([t0], t[k0:])),
        np.concatenate(([e0], tr.east_m[k0:])),
        np.concatenate(([n0], tr.north_m[k0:])),
    )


def check_nfz_clearance(tr: Trace, scenario: Scenario) -> CheckResult:
    sites = _sites(scenario)
    if not sites:
        return CheckResult(
            tr.vehicle_id, "nfz_clearance", True, math.inf, 0.0, "m", None, "no SAM sites"
        )
    margin = scenario.planner.safety_margin
    best: tuple[float, str, float, int, float] | None = None  # clearance, id, t, piece, used
    for sam, t0 in sites:
        t, east, north = _track_from(tr, t0)
        if t.shape[0] == 0:
            continue
        d, f = track_distance(east, north, sam.position_m)
        j = int(np.argmin(d))
        clearance = float(d[j]) - sam.range_m
        if best is None or clearance < best[0]:
            safe = sam.safe_radius_m(margin)
            used = (safe - float(d[j])) / (safe - sam.range_m) if safe > sam.range_m else math.nan
            t_at = float(t[j]) + (float(f[j]) * float(t[j + 1] - t[j]) if j + 1 < t.shape[0] else 0)
            i = min(int(np.searchsorted(tr.t_s, t_at)), tr.n_samples - 1)
            best = (clearance, sam.id, t_at, i, used)
    if best is None:
        return CheckResult(
            tr.vehicle_id, "nfz_clearance", True, math.inf, 0.0, "m", None, "no site in time"
        )
    clearance, sid, t_at, i, used = best
    if clearance < 0:
        share = f"inside the true range by {-clearance:.1f} m"
    elif math.isnan(used):
        share = "safety margin 0"
    else:
        share = f"{max(used, 0.0):.1%} of the safety margin used"
    where = place_of(tr, min(i, tr.n_samples - 1))
    detail = f"closest to {sid} at t={t_at:.1f} s near {where}; {share}"
    return CheckResult(
        tr.vehicle_id, "nfz_clearance", clearance > 0.0, clearance, 0.0, "m", t_at, detail
    )
