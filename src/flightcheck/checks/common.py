"""What the checks share: the smoothing of rates, distances to the track polyline, time and place
of a sample in the detail text, whether a vehicle's end is known, and ``InFlight``: the samples
of a logged flight that the turn-rate and bank limits hold for.

Rates and bank are judged on a centred ``SMOOTH_WINDOW_S`` moving average: the limits concern
sustained turns, and gust jitter of the nose is not a turn (a steady turn is unchanged by it).
Limits carry a ``TOLERANCE`` (the README's "limit + 5 %").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..trace import END_UNKNOWN, FloatArray, Trace

SMOOTH_WINDOW_S = 1.0
TOLERANCE = 0.05  # turn rate and bank may exceed the limit by 5 % (README: "limit + 5 %")


@dataclass(frozen=True, eq=False)
class InFlight:
    """The samples of a trace that a fixed-wing turn-rate or bank limit holds for, and what they
    are (the detail says it): a logged flight's time in the air, in fixed-wing flight, fast
    enough through the air for its course to mean something. A simulated flight has none: all
    of it is judged.
    """

    mask: npt.NDArray[np.bool_]  # one per trace sample
    what: str  # e.g. "in the air (vehicle_land_detected.landed) above 12.5 m/s through the air"


def run_bounds(mask: npt.NDArray[np.bool_]) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """For each sample, the first and last index of the run of True samples it lies in (itself
    where it is False): a rate over a window never reaches out of the flight it belongs to."""
    idx = np.arange(mask.shape[0])
    if not mask.any():
        return idx, idx
    starts = np.flatnonzero(mask & ~np.concatenate(([False], mask[:-1])))
    ends = np.flatnonzero(mask & ~np.concatenate((mask[1:], [False])))
    run = np.maximum(np.cumsum(mask & ~np.concatenate(([False], mask[:-1]))) - 1, 0)
    return np.where(mask, starts[run], idx), np.where(mask, ends[run], idx)


def smooth(x: FloatArray, t: FloatArray, window_s: float) -> FloatArray:
    """Centred moving average over about ``window_s`` (odd sample count; edges use what exists)."""
    n = x.shape[0]
    if n < 3:
        return x
    dt = float(np.median(np.diff(t)))
    k = round(window_s / dt) if dt > 0 else 1
    k = max(1, min(k, n)) | 1
    if k == 1:
        return x
    c = np.concatenate(([0.0], np.cumsum(x)))
    h = k // 2
    idx = np.arange(n)
    lo = np.clip(idx - h, 0, n)
    hi = np.clip(idx + h + 1, 0, n)
    out: FloatArray = (c[hi] - c[lo]) / (hi - lo)
    return out


def track_distance(
    east: FloatArray, north: FloatArray, point: tuple[float, float]
) -> tuple[FloatArray, FloatArray]:
    """Distance from ``point`` to each piece of the track polyline, and the fraction along it.

    Returns arrays of length n−1 (one per piece between consecutive samples); for a single
    sample, the distance to it.
    """
    px, py = point
    if east.shape[0] < 2:
        return np.hypot(east - px, north - py), np.zeros(east.shape[0])
    ax, ay = east[:-1], north[:-1]
    dx, dy = np.diff(east), np.diff(north)
    ll = dx * dx + dy * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(ll > 0, ((px - ax) * dx + (py - ay) * dy) / ll, 0.0)
    f = np.clip(f, 0.0, 1.0)
    d = np.hypot(ax + f * dx - px, ay + f * dy - py)
    return d, f


def place_of(tr: Trace, i: int) -> str:
    return f"({round(float(tr.east_m[i])) + 0}, {round(float(tr.north_m[i])) + 0}) m"  # no "-0"


def interp_time(tr: Trace, piece: int, frac: float) -> float:
    if tr.n_samples < 2:
        return float(tr.t_s[0])
    return float(tr.t_s[piece] + frac * (tr.t_s[piece + 1] - tr.t_s[piece]))


def time_above(t: FloatArray, mask: npt.NDArray[np.bool_]) -> float:
    if t.shape[0] < 2:
        return 0.0
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    return float(np.sum(dt[mask]))


def end_known(tr: Trace, truncated: bool) -> bool:
    return not (truncated and tr.end.detail == END_UNKNOWN)
