"""Autopilot gains from a measured plant: Beard & McLain's successive loop closure.

Inner loops (Beard & McLain, *Small Unmanned Aircraft*, 2012, ch. 6): a loop's proportional gain
is the one that saturates its surface at a chosen error, k_p = δ_max / e_max, capped so the
closed loop stays within the bandwidth a 40 Hz autopilot can close; the damping gain then places
the closed loop's damping ratio ζ:

    roll   φ/δa = a₂ / (s (s + a₁))          ω² = a₂ k_p,  k_d = (2ζω − a₁) / a₂
    pitch  θ/δe = a₃ / (s² + a₁ s + a₂)      ω² = a₂ + a₃ k_p,  k_d = (2ζω − a₁) / a₃
    speed  V/u  = a_V2 / (s + a_V1)  (PI)    k_p = (2ζω − a_V1) / a_V2,  k_i = ω² / a_V2

The speed loop's bandwidth is kept below the engine's thrust lag (ω ≤ 0.5 / τ_e). The design
constants (e_max, ζ, the caps, the integrator times) are the ones that give the c172x's card —
flown and tuned by hand — from its own measured plant (docs/airframes.md compares the two). The
sideslip and yaw-damper gains, which Beard & McLain's one-state sideslip model does not cover
(the rudder acts through yaw, not side force), keep the c172x's tuned closed loop by scaling its
gains with the rudder's yaw power: k = k_c172x · n_δr,c172x / n_δr. The climb loop scales the
c172x's with 50 m/s / V (the same flight-path response at any speed). The card keeps the dynamic
pressure the plant was measured at (``qbar_ref_pa``): in flight every surface gain is multiplied
by q̄_ref/q̄ (flight/autopilot.py), so the loops keep these dynamics across the speed band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ...airframe import G_MPS2, Airframe

if TYPE_CHECKING:
    from .steps import Plant

E_ROLL_MAX_RAD = math.radians(15.0)  # full aileron at 15° of bank error
E_PITCH_MAX_RAD = math.radians(20.0)  # full elevator at 20° of pitch error
ZETA_ROLL = 0.75
ZETA_PITCH = 0.75
ZETA_SPEED = 0.65
OMEGA_ROLL_MAX = 8.0  # rad/s: the inner loops' cap at a 40 Hz control rate
OMEGA_PITCH_MAX = 10.0
OMEGA_SPEED_MAX = 0.3  # rad/s
ROLL_INTEGRATOR_S = 8.0  # k_i = k_p / this
PITCH_INTEGRATOR_S = 6.0
ROLL_RATE_SHARE = 0.2  # the roll-rate limit: this share of the steady roll rate at full aileron
# … and no faster than rolls into the bank limit while the turn at that bank turns this much
# heading: the c172x's (15 °/s into 30° takes 2 s, in which its 6 °/s at 50 m/s turns 12°). The
# roll-in is then the same share of every airframe's turn — on a field scaled to its turn radius
# the same flight — and it is the turn_rate check's window (checks/turn.py): a jet, whose 30°
# turn at 226 m/s is 1.4 °/s, rolls in over 8 s, not the 1 s its ailerons could
ROLL_IN_HEADING_DEG = 12.0
# … but the roll-in never takes longer than this share of the L1 period (3 s of the 18 s): the
# path loop must stay well slower than the roll, or it limit-cycles (an A4 at 305 m/s rolling
# at the heading rule's 4.2 °/s swung ±7 km across its track, bank ±30°, in calm air)
ROLL_IN_SHARE_OF_L1 = 1.0 / 6.0
CLIMB_SHARE = 0.7  # max climb: this share of the climb rate the cruise's spare thrust gives
# the c172x's tuned lateral-directional gains and its measured rudder yaw power (1000 m, 50 m/s)
C172X_N_DR = -0.6865  # rad/s² per unit rudder (+ rudder: nose left)
C172X_YAW = {"yaw_kbeta": 4.0, "yaw_kibeta": 2.0, "yaw_kr": 3.0}
KROLL_FACTOR = 2.0  # yaw_kroll = this × n_p / n_δr (c172x: 0.5 tuned, 0.245 measured)
C172X_CLIMB = {"climb_kp": 0.03, "climb_ki": 0.01}  # at 50 m/s
REFERENCE_SPEED_MPS = 50.0


@dataclass(frozen=True)
class Gains:
    """The derived card values (``[limits]``/``[autopilot]`` keys) and how each was found."""

    values: tuple[tuple[str, float], ...]
    notes: tuple[tuple[str, str], ...]  # key → the equation and numbers behind it

    def card_values(self) -> dict[str, float]:
        return dict(self.values)

    def note(self, key: str) -> str:
        return dict(self.notes).get(key, "")


def _roll(plant: Plant, bank_deg: float) -> tuple[dict[str, float], dict[str, str]]:
    a1, a2 = plant.roll_a1, plant.roll_a2
    kp = 1.0 / E_ROLL_MAX_RAD
    capped = a2 * kp > OMEGA_ROLL_MAX**2
    if capped:
        kp = OMEGA_ROLL_MAX**2 / a2
    omega = math.sqrt(a2 * kp)
    kd = max(0.0, (2.0 * ZETA_ROLL * omega - a1) / a2)
    how = f"a1 {a1:.3g}/s, a2 {a2:.3g} rad/s² per aileron; ω {omega:.2f} rad/s"
    how += " (capped)" if capped else f" (full aileron at {math.degrees(E_ROLL_MAX_RAD):.0f}°)"
    rate = ROLL_RATE_SHARE * math.degrees(plant.roll_rate_per_aileron)
    turn_dps = math.degrees(G_MPS2 * math.tan(math.radians(bank_deg)) / plant.airspeed_mps)
    roll_in = bank_deg * turn_dps / ROLL_IN_HEADING_DEG
    fastest_roll_in_s = ROLL_IN_SHARE_OF_L1 * Airframe.l1_period_s  # the card's L1 period
    slowest = bank_deg / fastest_roll_in_s
    values = {
        "roll_kp": kp,
        "roll_kd": kd,
        "roll_ki": kp / ROLL_INTEGRATOR_S,
        "roll_lag_s": 2.0 * ZETA_ROLL / omega,
        "roll_rate_limit_dps": max(min(rate, roll_in, 30.0), slowest),
    }
    notes = {
        "roll_kp": f"{how}",
        "roll_kd": f"(2·{ZETA_ROLL}·ω − a1)/a2",
        "roll_ki": f"roll_kp / {ROLL_INTEGRATOR_S:.0f} s",
        "roll_lag_s": "2ζ/ω, the closed loop's lag behind a ramp",
        "roll_rate_limit_dps": (
            f"the least of {ROLL_RATE_SHARE:.0%} of the steady roll rate at full aileron "
            f"({rate:.1f} of {math.degrees(plant.roll_rate_per_aileron):.0f} °/s), 30 °/s and the "
            f"rate that rolls into {bank_deg:g}° while its {turn_dps:.2f} °/s turn turns "
            f"{ROLL_IN_HEADING_DEG:g}° ({roll_in:.1f} °/s); at least {slowest:.1f} °/s (into "
            f"{bank_deg:g}° in a sixth of the L1 period)"
        ),
    }
    return values, notes


def _pitch(plant: Plant) -> tuple[dict[str, float], dict[str, str]]:
    a1 = -(plant.z_alpha + plant.m_q)
    a2 = plant.z_alpha * plant.m_q - plant.m_alpha
    a3 = plant.m_de
    kp = 1.0 / E_PITCH_MAX_RAD
    capped = a2 + a3 * kp > OMEGA_PITCH_MAX**2
    if capped:
        kp = (OMEGA_PITCH_MAX**2 - a2) / a3
    omega = math.sqrt(max(a2 + a3 * kp, 1e-6))
    kd = max(0.0, (2.0 * ZETA_PITCH * omega - a1) / a3)
    how = f"a1 {a1:.3g}/s, a2 {a2:.3g}/s², a3 {a3:.3g} rad/s² per elevator; ω {omega:.2f} rad/s"
    how += " (capped)" if capped else f" (full elevator at {math.degrees(E_PITCH_MAX_RAD):.0f}°)"
    values = {"pitch_kp": kp, "pitch_kd": kd, "pitch_ki": kp / PITCH_INTEGRATOR_S}
    notes = {
        "pitch_kp": how,
        "pitch_kd": f"(2·{ZETA_PITCH}·ω − a1)/a3",
        "pitch_ki": f"pitch_kp / {PITCH_INTEGRATOR_S:.0f} s",
    }
    return values, notes


def _speed(plant: Plant) -> tuple[dict[str, float], dict[str, str]]:
    a1, a2 = plant.speed_a1, plant.speed_a2
    omega = min(OMEGA_SPEED_MAX, 0.5 / plant.engine_tau_s)
    kp = max(0.0, (2.0 * ZETA_SPEED * omega - a1) / a2)
    ki = omega * omega / a2
    how = (
        f"a_V1 {a1:.3g}/s, a_V2 {a2:.3g} m/s² per throttle, engine lag "
        f"{plant.engine_tau_s:.2f} s; ω {omega:.2f} rad/s"
    )
    return {"speed_kp": kp, "speed_ki": ki}, {"speed_kp": how, "speed_ki": "ω²/a_V2"}


def _yaw(plant: Plant) -> tuple[dict[str, float], dict[str, str]]:
    scale = C172X_N_DR / plant.yaw_n_dr
    values = {k: v * scale for k, v in C172X_YAW.items()}
    values["yaw_kroll"] = KROLL_FACTOR * plant.yaw_n_p / plant.yaw_n_dr
    how = f"the c172x's × n_δr,c172x / n_δr = {C172X_N_DR:.3g} / {plant.yaw_n_dr:.3g}"
    notes = {k: how for k in C172X_YAW}
    notes["yaw_kroll"] = (
        f"{KROLL_FACTOR:.0f} × n_p / n_δr = {KROLL_FACTOR:.0f} × {plant.yaw_n_p:.3g} / "
        f"{plant.yaw_n_dr:.3g} (the rudder that cancels the yaw of rolling, twice: the c172x's)"
    )
    return values, notes


def measure_gains(
    plant: Plant, spare_thrust_n: float, weight_n: float, bank_deg: float = 30.0
) -> Gains:
    """Every derived gain and limit, with its note; ``spare_thrust_n`` at the cruise speed."""
    values: dict[str, float] = {}
    notes: dict[str, str] = {}
    for part in (_roll(plant, bank_deg), _pitch(plant), _speed(plant), _yaw(plant)):
        values.update(part[0])
        notes.update(part[1])
    v = plant.airspeed_mps
    values["qbar_ref_pa"] = plant.qbar_pa
    notes["qbar_ref_pa"] = (
        f"q̄ of the plant's trim at {v:.1f} m/s: the surface gains are scheduled × q̄_ref/q̄"
    )
    for key, ref in C172X_CLIMB.items():
        values[key] = ref * REFERENCE_SPEED_MPS / v
        notes[key] = f"the c172x's {ref} × 50 m/s / V"
    climb = CLIMB_SHARE * spare_thrust_n * v / weight_n
    values["max_climb_mps"] = max(1.0, min(climb, 0.1 * v))
    notes["max_climb_mps"] = (
        f"{CLIMB_SHARE:.0%} of the spare thrust's climb rate at cruise, "
        f"{spare_thrust_n:.0f} N × {v:.0f} m/s / {weight_n:.0f} N, within 1 m/s … 0.1 V"
    )
    return Gains(
        tuple((k, float(x)) for k, x in values.items()), tuple((k, n) for k, n in notes.items())
    )
