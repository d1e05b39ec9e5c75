"""Turn-rate and bank checks: how hard a vehicle turned against its airframe's limits.

- ``turn_rate``: |heading rate| against the vehicle's limit (``[[vehicle]] turn_rate_limit_dps``
  or the airframe card), and |ground-track turn rate| against the same limit carried over the
  ground (× V_air/V_ground, which is what a coordinated turn at the limit gives in a steady wind;
  equal to the limit in calm air). A card limit derived as g·tanφmax/V is evaluated **per sample at
  the sample's true airspeed** (the autopilot clips the bank the same way), not at the planned
  speed: a vehicle slowed by time-of-arrival control may turn faster at the same bank.
- ``bank``: |bank| against the airframe's maximum bank.

Both on the ``SMOOTH_WINDOW_S`` average, against the limit + ``TOLERANCE``.
"""

from __future__ import annotations

import math

import numpy as np

from ..airframe import G_MPS2, Airframe
from ..scenario.model import Vehicle
from ..trace import Trace
from ..verdict import CheckResult
from .common import SMOOTH_WINDOW_S, TOLERANCE, place_of, smooth, time_above


def check_turn_rate(tr: Trace, vehicle: Vehicle, af: Airframe) -> CheckResult:
    t = tr.t_s
    va = np.maximum(tr.airspeed_mps, 1.0)
    vg = np.maximum(tr.groundspeed_mps, 1.0)
    if vehicle.turn_rate_limit_dps is not None:
        lim = np.full(t.shape, math.radians(vehicle.turn_rate_limit_dps))
        how = f"[[vehicle]] limit {vehicle.turn_rate_limit_dps:.2f} deg/s"
    elif af.turn_rate_limit_dps_given is not None:
        lim = np.full(t.shape, math.radians(af.turn_rate_limit_dps_given))
        how = f"card limit {af.turn_rate_limit_dps_given:.2f} deg/s"
    else:
        g_tan = G_MPS2 * math.tan(math.radians(af.max_bank_deg))
        lim = g_tan / va
        how = f"g·tan({af.max_bank_deg:g}°)/V at each sample's airspeed"
    thr_h = lim * (1.0 + TOLERANCE)
    thr_g = thr_h * va / vg
    # a trace without the nose's heading (a foreign log without attitude) is judged on its track
    rh = np.nan_to_num(np.abs(smooth(tr.heading_rate_rps, t, SMOOTH_WINDOW_S)), nan=0.0)
    rg = np.abs(smooth(tr.turn_rate_rps, t, SMOOTH_WINDOW_S))
    ratio = np.maximum(rh / thr_h, rg / thr_g)
    i = int(np.argmax(ratio))
    ground = rg[i] / thr_g[i] > rh[i] / thr_h[i]
    value, limit = (rg[i], thr_g[i]) if ground else (rh[i], thr_h[i])
    above = ratio > 1.0
    passed = not bool(above.any())
    detail = (
        f"max heading rate {math.degrees(float(rh.max())):.2f} deg/s, max ground-track rate "
        f"{math.degrees(float(rg.max())):.2f} deg/s; {how} + {TOLERANCE:.0%}"
    )
    if not passed:
        j = int(np.argmax(above))
        detail = (
            f"above limit for {time_above(t, above):.1f} s, first at t={t[j]:.1f} s "
            f"{place_of(tr, j)}; worst is the {'ground-track' if ground else 'heading'} rate; "
            + detail
        )
    return CheckResult(
        tr.vehicle_id,
        "turn_rate",
        passed,
        math.degrees(float(value)),
        math.degrees(float(limit)),
        "deg/s",
        float(t[i]),
        detail,
    )


def check_bank(tr: Trace, af: Airframe) -> CheckResult:
    t = tr.t_s
    b = np.abs(smooth(tr.bank_rad, t, SMOOTH_WINDOW_S))
    limit = math.radians(af.max_bank_deg) * (1.0 + TOLERANCE)
    i = int(np.argmax(b))
    above = b > limit
    passed = not bool(above.any())
    detail = f"max bank {af.max_bank_deg:g}° + {TOLERANCE:.0%}"
    if not passed:
        j = int(np.argmax(above))
        detail = (
            f"above limit for {time_above(t, above):.1f} s, first at t={t[j]:.1f} s "
            f"{place_of(tr, j)}; " + detail
        )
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
