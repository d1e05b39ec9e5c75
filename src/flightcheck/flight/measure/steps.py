"""Step responses of a trimmed JSBSim model and the plant they identify.

From a trimmed level state, with every control held at its trim but one, ``steps`` flies:
an aileron step (roll mode), a rudder step (sideslip and yaw), an elevator step followed by the
free response (short period, then phugoid), and a throttle step (the engine's thrust lag). Each
response is fitted by linear least squares on the accelerations JSBSim reports (no numerical
differentiation): e.g. the roll mode ṗ = −a_φ1·p + a_φ2·δa + l_β·β + l_r·r, whose a_φ1 = 1/τ and
a_φ2 (roll acceleration per unit aileron command) are Beard & McLain's roll-loop plant. The
result is a ``Plant`` (SI, per unit of the normalised JSBSim commands, nose-up elevator
positive); ``measure_gains`` turns it into autopilot gains. docs/airframes.md has the
equations.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...airframe import G_MPS2
from .. import jsbsim_props as jp

# what a step test records, at every JSBSim step
_RECORD: tuple[tuple[str, jp.Prop], ...] = (
    ("p", jp.ROLL_RATE_RPS),
    ("q", jp.PITCH_RATE_RPS),
    ("r", jp.YAW_RATE_RPS),
    ("pdot", jp.PDOT_RPS2),
    ("qdot", jp.QDOT_RPS2),
    ("rdot", jp.RDOT_RPS2),
    ("alpha", jp.ALPHA_RAD),
    ("alphadot", jp.ALPHADOT_RPS),
    ("beta", jp.BETA_RAD),
    ("betadot", jp.BETADOT_RPS),
    ("phi", jp.BANK_RAD),
    ("theta", jp.PITCH_RAD),
    ("airspeed", jp.TAS_MPS),
    ("alt", jp.ALT_M),
    ("thrust", jp.PROP_X_N),
    ("external", jp.EXTERNAL_X_N),
)

ROLL_STEP = 0.1  # aileron command step (normalised)
RUDDER_STEP = 0.1
ELEVATOR_STEP = 0.15  # nose up (the c172x's elevator actuator swallows 0.05 rad of hysteresis)
THROTTLE_STEP = 0.1


def fly_held(fdm: Any, props: jp.Properties, seconds: float) -> dict[str, np.ndarray]:
    """Fly ``seconds`` with the controls as they are; every JSBSim step's values, SI."""
    read = props.reader([p for _, p in _RECORD])
    n = max(1, round(seconds / fdm.get_delta_t()))
    rows = np.empty((n, len(_RECORD)))
    run = fdm.run
    for i in range(n):
        run()
        rows[i] = read()
    out = {name: rows[:, k] for k, (name, _) in enumerate(_RECORD)}
    out["t"] = np.arange(1, n + 1) * fdm.get_delta_t()
    out["thrust"] = out["thrust"] + out.pop("external")  # a modelled motor's force counts too
    return out


def _lstsq(y: np.ndarray, *columns: np.ndarray) -> np.ndarray:
    """Least-squares coefficients of y on the columns: deviations from a trim, where every
    acceleration is zero with every input at its trim, so no constant term."""
    coef, *_ = np.linalg.lstsq(np.column_stack(columns), y, rcond=None)
    return np.asarray(coef)


@dataclass(frozen=True)
class Plant:
    """What the step responses identify (SI; per unit of the normalised JSBSim commands)."""

    airspeed_mps: float
    # roll mode: ṗ = −roll_a1·p + roll_a2·δa (+ l_β β + l_r r)
    roll_a1: float  # 1 / roll time constant, 1/s
    roll_a2: float  # roll acceleration per unit aileron, rad/s²
    roll_rate_per_aileron: float  # steady roll rate per unit aileron, rad/s (a2 / a1)
    # directional: ṙ = n_β β + n_r r + n_p p + n_δa δa + n_δr δr; sideslip β̇ = −a_β1 β + a_β2 δr
    yaw_n_p: float
    yaw_n_dr: float  # yaw acceleration per unit rudder, rad/s² (+ rudder: nose left)
    yaw_n_da: float
    beta_a1: float
    beta_a2: float
    # short period: q̇ = m_α Δα + m_q q + m_δ δe_up;  α̇ − q = z_α Δα + z_δ δe_up
    m_alpha: float
    m_q: float
    m_de: float  # pitch acceleration per unit nose-up elevator, rad/s²
    z_alpha: float
    sp_omega: float  # short-period natural frequency, rad/s
    sp_zeta: float
    # phugoid (elevator-fixed free response of the airspeed)
    phugoid_period_s: float
    phugoid_zeta: float
    # speed: V̇ = −speed_a1 ΔV + speed_a2 Δu, thrust lagging the throttle by engine_tau_s
    speed_a1: float
    speed_a2: float  # m/s² per unit autopilot throttle
    engine_tau_s: float
    qbar_pa: float = 0.0  # the dynamic pressure of the trim it was measured at (0: not known)


def _step(
    fdm: Any,
    props: jp.Properties,
    write: Callable[[float], None],
    trim_value: float,
    delta: float,
    seconds: float,
) -> dict[str, np.ndarray]:
    write(trim_value + delta)
    try:
        return fly_held(fdm, props, seconds)
    finally:
        write(trim_value)


def _window(rec: dict[str, np.ndarray], keep: np.ndarray) -> dict[str, np.ndarray]:
    return {k: v[keep] for k, v in rec.items()}


def lateral_steps(
    fresh: Callable[[], tuple[Any, jp.Properties]], aileron0: float, rudder0: float
) -> dict[str, float]:
    """Aileron and rudder steps from fresh trimmed states: the roll-mode and yaw plant."""
    fdm, props = fresh()
    sign = 1.0 if aileron0 <= 0.5 else -1.0
    roll = _step(fdm, props, props.writer(jp.AILERON_CMD), aileron0, sign * ROLL_STEP, 2.0)
    roll = _window(roll, np.abs(roll["phi"] - roll["phi"][0]) < math.radians(30.0))
    fdm, props = fresh()
    rsign = 1.0 if rudder0 <= 0.5 else -1.0
    yaw = _step(fdm, props, props.writer(jp.RUDDER_CMD), rudder0, rsign * RUDDER_STEP, 2.0)
    yaw = _window(yaw, np.abs(yaw["beta"]) < math.radians(15.0))
    da = np.concatenate([np.full(len(roll["t"]), sign * ROLL_STEP), np.zeros(len(yaw["t"]))])
    dr = np.concatenate([np.zeros(len(roll["t"])), np.full(len(yaw["t"]), rsign * RUDDER_STEP)])
    both = {k: np.concatenate([roll[k], yaw[k]]) for k in roll}
    p, r, beta = both["p"], both["r"], both["beta"]
    lp, l_da, _lb, _lr, _ldr = _lstsq(both["pdot"], p, da, beta, r, dr)
    _n_b, _n_r, n_p, n_da, n_dr = _lstsq(both["rdot"], beta, r, p, da, dr)
    # sideslip: β̇ + r − p·sin α − g·sinφ·cosθ/V = y_β β + y_δr δr (the aerodynamic part)
    v = both["airspeed"]
    kin = r - p * np.sin(both["alpha"]) - G_MPS2 * np.sin(both["phi"]) * np.cos(both["theta"]) / v
    y_b, y_dr = _lstsq(both["betadot"] + kin, beta, dr)
    a1 = -float(lp)
    return {
        "roll_a1": a1,
        "roll_a2": float(l_da),
        "roll_rate_per_aileron": float(l_da) / a1 if a1 > 0 else math.inf,
        "yaw_n_p": float(n_p),
        "yaw_n_dr": float(n_dr),
        "yaw_n_da": float(n_da),
        "beta_a1": -float(y_b),
        "beta_a2": float(y_dr),
    }


def _damped_period(t: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """Period and damping ratio of a damped oscillation from its peaks (log decrement)."""
    x = x - np.mean(x[len(x) // 2 :])
    peaks = [i for i in range(1, len(x) - 1) if x[i] > x[i - 1] and x[i] >= x[i + 1] and x[i] > 0]
    if len(peaks) < 2:
        return math.nan, math.nan
    period = float(np.mean(np.diff(t[peaks])))
    ratios = [x[b] / x[a] for a, b in itertools.pairwise(peaks) if x[a] > 0 and x[b] > 0]
    if not ratios:
        return period, math.nan
    delta = -math.log(float(np.mean(ratios)))
    return period, delta / math.sqrt(4.0 * math.pi**2 + delta**2)


def longitudinal_steps(
    fresh: Callable[[], tuple[Any, jp.Properties]], speed_v: float
) -> dict[str, float]:
    """Elevator step (short period), its free response (phugoid)."""
    fdm, props = fresh()
    write = props.writer(jp.ELEVATOR_CMD)
    elev0 = props.get(jp.ELEVATOR_CMD)
    alpha0 = props.get(jp.ALPHA_RAD)
    step = _step(fdm, props, write, elev0, -ELEVATOR_STEP, 2.0)
    step = _window(step, np.abs(step["alpha"] - alpha0) < math.radians(5.0))
    de_up = np.full(len(step["t"]), ELEVATOR_STEP)
    d_alpha = step["alpha"] - alpha0
    m_a, m_q, m_d = _lstsq(step["qdot"], d_alpha, step["q"], de_up)
    z_a, _z_d = _lstsq(step["alphadot"] - step["q"], d_alpha, de_up)
    a1 = -(float(z_a) + float(m_q))
    a2 = float(z_a) * float(m_q) - float(m_a)
    omega = math.sqrt(a2) if a2 > 0 else math.nan
    zeta = a1 / (2.0 * omega) if omega > 0 else math.nan
    period_guess = math.pi * math.sqrt(2.0) * speed_v / G_MPS2
    free = fly_held(fdm, props, min(max(3.5 * period_guess, 60.0), 400.0))
    period, pzeta = _damped_period(free["t"], free["airspeed"])
    return {
        "m_alpha": float(m_a),
        "m_q": float(m_q),
        "m_de": float(m_d),
        "z_alpha": float(z_a),
        "sp_omega": omega,
        "sp_zeta": zeta,
        "phugoid_period_s": period,
        "phugoid_zeta": pzeta,
    }


def throttle_step(
    fresh: Callable[[], tuple[Any, jp.Properties]],
    set_throttle: Callable[[float], None],
    throttle0: float,
    mass_kg: float,
) -> dict[str, float]:
    """Throttle step: the thrust's lag and its change per unit throttle (per mass)."""
    fdm, props = fresh()
    sign = 1.0 if throttle0 + THROTTLE_STEP <= 1.0 else -1.0
    thrust0 = props.get(jp.PROP_X_N) + props.get(jp.EXTERNAL_X_N)
    set_throttle(throttle0 + sign * THROTTLE_STEP)
    rec = fly_held(fdm, props, 12.0)
    d_thrust = (rec["thrust"] - thrust0) * sign
    final = float(np.mean(d_thrust[-len(d_thrust) // 10 :]))
    if final <= 0.0:
        return {"speed_a2": 0.0, "engine_tau_s": math.inf}
    reached = np.nonzero(d_thrust >= (1.0 - math.exp(-1.0)) * final)[0]
    tau = float(rec["t"][reached[0]]) if len(reached) else math.inf
    return {"speed_a2": final / THROTTLE_STEP / mass_kg, "engine_tau_s": tau}
