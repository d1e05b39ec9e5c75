"""Turn-rate and bank checks: how hard a vehicle turned against its airframe's limits.

- ``turn_rate``: the turn rate of the **flight path** — the horizontal velocity relative to the
  steady air mass, V_a = V_g − w (the flown ground velocity less the scenario's steady wind) —
  against the vehicle's limit (``[[vehicle]] turn_rate_limit_dps`` or the airframe card's),
  or, for a card limit derived as g·tanφmax/V, against g·tanφmax/|V_a| at each sample (the
  autopilot clips the bank the same way; a vehicle slowed by time-of-arrival control may turn
  faster at the same bank). The rate is the course change of V_a across a centred window divided
  by the window (the window's mean rate, exactly); the window is the airframe's roll-in time
  φmax / roll-rate limit, at least ``SMOOTH_WINDOW_S`` (``turn_rate_window_s``). Only the velocity
  vector counts: the nose's heading rate (yaw gusts, sideslip, the pitch rate in a bank) and the
  ground-track rate (which a steady wind speeds up upwind and slows downwind) are reported in the
  detail as information. docs/checks-and-log.md derives it.
- ``bank``: |bank| against the airframe's maximum bank.

Both against the limit + ``TOLERANCE``. Everything here needs only positions' derivatives — the
ground-track course and speed — and the steady wind, so a log with nothing else (PX4, ArduPilot)
is judged the same way. A logged flight says which of its samples the limits hold for
(``InFlight``: in the air, in fixed-wing flight, fast enough): only those are judged, a rate's
window never reaches beyond the stretch of flight its sample lies in, and the detail says how
much was judged; with none, the check is not applicable. Samples without a value (no attitude
logged then) are not judged either: no row shows NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..airframe import G_MPS2, Airframe
from ..planning.timing import SteadyWind
from ..scenario.model import Vehicle
from ..trace import FloatArray, Trace
from ..verdict import CheckResult, not_applicable
from .common import (
    SMOOTH_WINDOW_S,
    TOLERANCE,
    InFlight,
    place_of,
    run_bounds,
    smooth,
    time_above,
)


def air_velocity_mps(tr: Trace, wind: SteadyWind) -> tuple[FloatArray, FloatArray]:
    """(east, north) of the horizontal velocity relative to the steady air: V_g − w."""
    gs, course = tr.groundspeed_mps, tr.course_rad
    return gs * np.sin(course) - wind.east_mps, gs * np.cos(course) - wind.north_mps


def window_rate_rps(
    angle_rad: FloatArray, t: FloatArray, window_s: float, *, within: InFlight | None = None
) -> FloatArray:
    """Mean rate of an angle over a centred window of ``window_s`` at each sample.

    (θ(t + w/2) − θ(t − w/2)) / w between the samples nearest the window's ends (the unwrapped
    angle; at the ends of the trace, or of the stretch of ``within`` a sample lies in, the
    window is cut short). A steady rate comes out exactly; a rate oscillating at frequency f is
    attenuated by sinc(π·f·w).
    """
    n = angle_rad.shape[0]
    if n < 2:
        return np.zeros(n)
    theta = np.unwrap(angle_rad)
    half = 0.5 * window_s
    lo = np.searchsorted(t, t - half - 1e-9, side="left")
    hi = np.searchsorted(t, t + half + 1e-9, side="right") - 1
    lo = np.minimum(lo, np.arange(n))
    hi = np.maximum(hi, np.arange(n))
    if within is None:
        # a window holding one sample (a gap in the trace): the rate of the piece towards the next
        one = hi == lo
        hi = np.where(one & (hi < n - 1), hi + 1, hi)
        lo = np.where(one & (lo == n - 1), lo - 1, lo)
    else:
        first, last = run_bounds(within.mask)
        lo, hi = np.maximum(lo, first), np.minimum(hi, last)
        one = hi == lo
        hi = np.where(one & (hi < last), hi + 1, hi)
        lo = np.where(one & (lo == last) & (lo > first), lo - 1, lo)
    dt = t[hi] - t[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        rate: FloatArray = np.where(dt > 0.0, (theta[hi] - theta[lo]) / dt, 0.0)
    return rate


def turn_rate_window_s(af: Airframe) -> float:
    """The window the flight-path turn rate is judged over: the time the airframe needs to roll
    into its maximum bank (φmax / roll-rate limit; 2 s for the c172x), at least
    ``SMOOTH_WINDOW_S``.

    No turn the guidance commands builds up faster than that (the bank, hence the lateral
    acceleration, is slewed at the roll-rate limit), so a real violation is as long or longer
    and the window's mean keeps it; what is shorter is the gusts' doing — a vertical gust in a
    bank lifts the load factor, and with it n·g·sinφ/V, for about the short-period response.
    """
    return max(SMOOTH_WINDOW_S, af.max_bank_deg / af.roll_rate_limit_dps)


@dataclass(frozen=True, eq=False)
class TurnRateSeries:
    """What ``turn_rate`` judges at each sample: the flight path's turn rate over the window
    (absolute, rad/s) and the threshold it is held to (the limit + ``TOLERANCE``, rad/s)."""

    path_rps: FloatArray
    threshold_rps: FloatArray
    window_s: float
    how: str  # where the limit comes from


def turn_rate_series(
    tr: Trace,
    vehicle: Vehicle,
    af: Airframe,
    *,
    wind: SteadyWind,
    judged: InFlight | None = None,
) -> TurnRateSeries:
    """The flight path's turn rate and its threshold, sample by sample (the check's, and the
    report's plot of it); with ``judged``, rates over windows inside the flight only."""
    t = tr.t_s
    window = turn_rate_window_s(af)
    va_e, va_n = air_velocity_mps(tr, wind)
    path = np.abs(window_rate_rps(np.arctan2(va_e, va_n), t, window, within=judged))
    va = smooth(np.maximum(np.hypot(va_e, va_n), 1.0), t, window)
    if vehicle.turn_rate_limit_dps is not None:
        lim = np.full(t.shape, math.radians(vehicle.turn_rate_limit_dps))
        how = f"[[vehicle]] limit {vehicle.turn_rate_limit_dps:.2f} deg/s"
    elif af.turn_rate_limit_dps_given is not None:
        lim = np.full(t.shape, math.radians(af.turn_rate_limit_dps_given))
        how = f"card limit {af.turn_rate_limit_dps_given:.2f} deg/s"
    else:
        lim = G_MPS2 * math.tan(math.radians(af.max_bank_deg)) / va
        how = f"g·tan({af.max_bank_deg:g}°)/V at each sample's speed through the air"
    return TurnRateSeries(path, lim * (1.0 + TOLERANCE), window, how)


def check_turn_rate(
    tr: Trace,
    vehicle: Vehicle,
    af: Airframe,
    *,
    wind: SteadyWind,
    judged: InFlight | None = None,
) -> CheckResult:
    t = tr.t_s
    series = turn_rate_series(tr, vehicle, af, wind=wind, judged=judged)
    path, thr, window, how = series.path_rps, series.threshold_rps, series.window_s, series.how
    ratio = path / thr
    counted = _counted(ratio, judged)
    if not counted.any():
        return not_applicable(tr.vehicle_id, "turn_rate", _nothing_judged(judged, "course"))
    i = int(np.argmax(np.where(counted, ratio, -np.inf)))
    above = (ratio > 1.0) & counted
    passed = not bool(above.any())
    ground = np.abs(window_rate_rps(tr.course_rad, t, window, within=judged))
    if judged is None:
        heading = np.abs(smooth(tr.heading_rate_rps, t, window))
    else:  # the nose's rate too over windows inside the flight (standing, the heading is noise)
        heading = np.abs(window_rate_rps(tr.heading_rad, t, window, within=judged))
    wind_text = (
        "calm air"
        if wind.calm
        else f"steady wind {wind.speed_mps:g} m/s from "
        f"{math.degrees(wind.to_course_rad + math.pi) % 360.0:.0f}°"
    )
    nose = (  # a foreign log without attitude has no heading: its flight path is judged alike
        f"max heading rate {math.degrees(_max(heading[counted])):.2f} deg/s "
        f"({_max((heading / thr)[counted]):.2f} of the limit)"
        if np.isfinite(heading[counted]).any()
        else "no heading logged"
    )
    detail = (
        f"max flight-path turn rate {math.degrees(_max(path[counted])):.2f} deg/s over "
        f"{window:g} s ({wind_text}); "
        f"for information: max ground-track rate {math.degrees(_max(ground[counted])):.2f} "
        f"deg/s, {nose}; {how} + {TOLERANCE:.0%}"
    ) + _judged_text(tr, judged)
    if not passed:
        detail = _when_above(tr, above) + detail
    return CheckResult(
        tr.vehicle_id,
        "turn_rate",
        passed,
        math.degrees(float(path[i])),
        math.degrees(float(thr[i])),
        "deg/s",
        float(t[i]),
        detail,
    )


def _counted(value: FloatArray, judged: InFlight | None) -> npt.NDArray[np.bool_]:
    """The samples judged: those with a value, in the flight ``judged`` names (all of a
    simulated flight)."""
    finite = np.isfinite(value)
    return finite if judged is None else finite & judged.mask


def _nothing_judged(judged: InFlight | None, quantity: str) -> str:
    if judged is not None and not judged.mask.any():
        return f"no flight to judge: the log never shows the vehicle {judged.what}"
    return f"no {quantity} logged in the flight judged"


def _judged_text(tr: Trace, judged: InFlight | None) -> str:
    if judged is None:
        return ""
    return (
        f"; judged {time_above(tr.t_s, judged.mask):.0f} s of {tr.duration_s:.0f} s: {judged.what}"
    )


def _when_above(tr: Trace, above: np.ndarray) -> str:
    """How long the samples ``above`` the limit last, and where they begin (the detail's start)."""
    j = int(np.argmax(above))
    return (
        f"above limit for {time_above(tr.t_s, above):.1f} s, first at t={tr.t_s[j]:.1f} s "
        f"{place_of(tr, j)}; "
    )


def _max(x: FloatArray) -> float:
    """The largest finite value (0 when there is none)."""
    finite = x[np.isfinite(x)]
    return float(np.max(finite)) if finite.size else 0.0


def check_bank(tr: Trace, af: Airframe, *, judged: InFlight | None = None) -> CheckResult:
    t = tr.t_s
    b = np.abs(smooth(tr.bank_rad, t, SMOOTH_WINDOW_S))
    limit = math.radians(af.max_bank_deg) * (1.0 + TOLERANCE)
    counted = _counted(b, judged)
    if not counted.any():
        return not_applicable(tr.vehicle_id, "bank", _nothing_judged(judged, "bank"))
    i = int(np.argmax(np.where(counted, b, -np.inf)))
    above = (b > limit) & counted
    passed = not bool(above.any())
    detail = f"max bank {af.max_bank_deg:g}° + {TOLERANCE:.0%}" + _judged_text(tr, judged)
    if not passed:
        detail = _when_above(tr, above) + detail
    return CheckResult(
        tr.vehicle_id,
        "bank",
        passed,
        math.degrees(float(b[i])),
        math.degrees(limit),
        "deg",
        float(t[i]),
        detail,
    )
