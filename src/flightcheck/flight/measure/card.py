"""The draft airframe card a measurement writes (``flightcheck airframe measure --out``).

``draft_card(m, card_dir)`` is the TOML text: every key the card format has
(docs/airframes.md), each measured value with the measurement or the equation behind it in a
comment, the start-up the measurement used, and at the end the trims themselves (airspeed,
throttle, alpha, how the turn was found, heading rate against g·tanφ/V) as comment lines. A
model in a folder gets ``[model] dir`` relative to ``card_dir``. The text parses as a card
(``airframe.parse_card``).
"""

from __future__ import annotations

import math
import os

from ... import __version__
from ...airframe import G_MPS2, Airframe, card_keys
from .records import Measurement, TrimPoint

_AUTOPILOT_FIXED = {  # the c172x's values, kept: not derived from the plant
    "l1_period_s": (Airframe.l1_period_s, "the c172x's L1 period (≥ 6× the roll-in: gains.py)"),
    "l1_damping": (0.75, "Park, Deyst & How's damping, as on the c172x"),
    "alt_kp": (0.25, "climb rate per metre of altitude error, as on the c172x"),
    "max_pitch_deg": (15.0, "as on the c172x"),
    "toa_min_time_s": (10.0, "as on the c172x"),
    "toa_catch_up_s": (60.0, "a schedule error made up within a minute, as on the c172x"),
    "energy_kv": (2.0, "sink rate per m/s short of the airspeed at full power, as on the c172x"),
}


def _f(x: float, digits: int = 3) -> str:
    """A TOML float with ``digits`` significant figures (no exponent for card-sized numbers)."""
    if abs(x) >= 10 ** (digits - 1):
        return f"{x:.1f}"
    text = f"{x:.{digits}g}"
    return text if any(c in text for c in ".e") else text + ".0"


def _deg(rad: float) -> float:
    return math.degrees(rad)


def _range(points: tuple[TrimPoint, ...]) -> str:
    return f"{points[0].airspeed_mps:.1f}–{points[-1].airspeed_mps:.1f} m/s"


def _header(m: Measurement) -> list[str]:
    f = m.facts
    kinds = ", ".join(
        f"{e.kind}{' (afterburner)' if e.augmented else ''}"
        + (
            f", FCS throttle gain {e.throttle_gain:.3g}"
            if abs(e.throttle_gain - 1.0) > 1e-6
            else ""
        )
        for e in f.engines
    )
    lines = [
        f"# {f.model}: a draft card by `flightcheck airframe measure` (flightcheck {__version__}),",
        f"# measured at {m.alt_m:.0f} m, ISA, calm air, full fuel. Review it before flying it:",
        "# docs/airframes.md says how every number below was found.",
        "#",
        f"# The model: {f.mass_kg:.1f} kg, span {f.wingspan_m:.2f} m, wing {f.wing_area_m2:.3g} m²,"
        f" chord {f.chord_m:.3g} m; {len(f.engines)} engine(s): {kinds}.",
    ]
    if f.messages:
        lines.append(
            f"# JSBSim printed {len(f.messages)} line(s) loading it (kept out of every table),"
            f" e.g. {f.messages[0].strip()[:70]!r}."
        )
    low = min(m.level, key=lambda p: p.throttle)
    lines += [
        f"# Level trims {_range(m.level)} (throttle {m.level[0].throttle:.2f} … "
        f"{m.level[-1].throttle:.2f}); the least throttle, {low.throttle:.2f}, at "
        f"{low.airspeed_mps:.1f} m/s: the minimum-power speed.",
    ]
    for v, why in (m.failures[:1] + m.failures[-1:]) if m.failures else ():
        lines.append(f"#   no level trim at {v:.1f} m/s: {why[:150]}")
    flown = [t for t in m.turns if t.how == "flown"]
    how = f"JSBSim's turn trim at {len(m.turns) - len(flown)}"
    if flown:
        how += f", flown under the autopilot with the gains below at {len(flown)}"
        how += " (JSBSim's turn trim fails there)"
    err = max(
        abs(t.turn_rate_rps / (G_MPS2 * math.tan(t.bank_rad) / t.airspeed_mps) - 1.0)
        for t in m.turns
    )
    lines.append(
        f"# {m.bank_deg:.0f}° turns {_range(m.turns)}: {how}; the heading rate flown is "
        f"g·tanφ/V within {100 * err:.1f} %."
    )
    for v, why in m.turn_failures[:1]:
        lines.append(f"#   no steady turn at {v:.1f} m/s: {why[:150]}")
    p = m.plant
    lines += [
        f"# Plant at {p.airspeed_mps:.1f} m/s (step responses): roll mode τ "
        f"{1 / p.roll_a1:.2f} s, {_deg(p.roll_rate_per_aileron):.0f} °/s per full aileron; "
        f"short period {p.sp_omega:.2f} rad/s, ζ {p.sp_zeta:.2f};",
        f"#   phugoid {p.phugoid_period_s:.1f} s, ζ {p.phugoid_zeta:.2f}; thrust lag "
        f"{p.engine_tau_s:.2f} s, {p.speed_a2:.3g} m/s² per unit throttle; rudder "
        f"{p.yaw_n_dr:.3g} rad/s² per unit.",
    ]
    return lines


def _model(m: Measurement, card_dir: str) -> list[str]:
    lines = ["", "[model]", f'jsbsim = "{m.facts.model}"']
    if m.facts.model_dir:
        rel = os.path.relpath(m.facts.model_dir, card_dir)
        lines.append(f'dir = "{rel}"  # the folder holding {m.facts.model}/{m.facts.model}.xml')
    lines += [
        "",
        "# Start-up before the trim: written in this order, then settle_s of flight.",
        "[startup]",
    ]
    lines.append(
        f"settle_s = {_f(m.settle_s)}"
        + ("  # the starter to catch, the gear to travel" if m.settle_s else "")
    )
    lines.append("[startup.properties]")
    for path, value in m.startup:
        lines.append(f'"{path}" = {_f(value)}')
    for i, e in enumerate(m.engines):
        lines += ["", f"[[engine]]  # engine {i}: {m.facts.engines[i].kind}"]
        note = ""
        if e.throttle_scale != 1.0:
            note = "  # the FCS multiplies the command: full autopilot throttle = full dry power"
        lines.append(f"throttle_scale = {_f(e.throttle_scale)}{note}")
        if e.mixture is not None:
            lines.append(f"mixture = {_f(e.mixture)}  # full rich")
        if e.propeller is not None:
            lines.append(f"propeller = {_f(e.propeller)}")
    return lines


def _performance(m: Measurement) -> list[str]:
    top = min(m.turns, key=lambda t: abs(t.airspeed_mps - m.max_speed_mps))
    scale = m.cruise_mps / 50.0
    return [
        "",
        "[performance]",
        f"cruise_mps = {_f(m.cruise_mps)}  # 45 % of the way up the band",
        f"min_speed_mps = {_f(m.min_speed_mps)}  # ≥ 1.2 × the minimum-power speed "
        f"{m.min_power_mps:.1f}, 1.15 × the slowest turn, 1.25 × the slowest level trim",
        f"max_speed_mps = {_f(m.max_speed_mps)}  # the fastest {m.bank_deg:.0f}° turn with 10 % "
        f"throttle left ({top.throttle:.2f} at {top.airspeed_mps:.1f} m/s)",
        "range_m = 1_000_000.0  # a path-length limit; what the fuel allows is [endurance]'s"
        " (the planner checks it)",
        f"trim_alt_min_m = {_f(max(0.0, m.alt_m - 1000.0))}  # measured at {m.alt_m:.0f} m only",
        f"trim_alt_max_m = {_f(m.alt_m + 2000.0)}",
        f"stall_alpha_deg = {_deg(m.stall_alpha_rad):.1f}  # "
        + (
            "the model's alphalimits"
            if m.facts.alpha_max_rad and abs(m.facts.alpha_max_rad - m.stall_alpha_rad) < 1e-9
            else f"the lift sweep's CL max {m.cl_max:.2f}"
        ),
        "",
        "[limits]",
        f"max_bank_deg = {_f(m.bank_deg)}  # the bank the turns were measured at",
        f"roll_rate_limit_dps = {m.gains.card_values()['roll_rate_limit_dps']:.1f}  # "
        + m.gains.note("roll_rate_limit_dps"),
        "turn_reserve = 0.2",
        "",
        "[tracking]  # the c172x's limits scaled with the cruise speed / 50 m/s",
        f"max_xtrack_leg_m = {max(10.0, 25.0 * scale):.1f}",
        f"max_xtrack_arc_m = {max(20.0, 50.0 * scale):.1f}",
    ]


_FBW_KEYS = ("fbw_roll_rate_dps", "fbw_g_per_unit", "bank_kp", "gamma_kp", "gamma_ki")


def _autopilot(m: Measurement) -> list[str]:
    values = m.gains.card_values()
    lines = ["", f"[autopilot]  # derived from the plant at {m.plant.airspeed_mps:.1f} m/s"]
    for key in card_keys("autopilot"):
        if key in _FBW_KEYS:  # a fly-by-wire card's, measured through its FCS (docs/airframes.md)
            continue
        if key == "loop":
            lines.append(
                'loop = "conventional"  # "fbw" for a model whose FCS takes roll-rate and g '
                "commands (then fbw_roll_rate_dps, fbw_g_per_unit: docs/airframes.md)"
            )
        elif key in _AUTOPILOT_FIXED:
            value, note = _AUTOPILOT_FIXED[key]
            lines.append(f"{key} = {_f(value)}  # {note}")
        else:
            lines.append(f"{key} = {_f(values[key])}  # {m.gains.note(key)}")
    return lines


def _table(m: Measurement) -> list[str]:
    turns = {round(t.airspeed_mps, 1): t for t in m.turns}
    lines = [
        "",
        f"# The trims at {m.alt_m:.0f} m: airspeed | level: throttle, alpha |"
        f" {m.bank_deg:.0f}° turn: throttle, alpha, how, heading rate vs g·tanφ/V",
    ]
    for p in m.level:
        row = f"# {p.airspeed_mps:6.1f} | {p.throttle:5.3f} {_deg(p.alpha_rad):5.1f}° |"
        t = turns.get(round(p.airspeed_mps, 1))
        if t is not None:
            ideal = _deg(G_MPS2 * math.tan(t.bank_rad) / t.airspeed_mps)
            row += (
                f" {t.throttle:5.3f} {_deg(t.alpha_rad):5.1f}° {t.how:5s}"
                f" {_deg(t.turn_rate_rps):6.2f} vs {ideal:6.2f} °/s"
            )
        else:
            row += " no steady turn"
        lines.append(row)
    return lines


def draft_card(m: Measurement, card_dir: str) -> str:
    """The draft card's TOML text (a model in a folder: ``dir`` relative to ``card_dir``)."""
    lines = _header(m) + _model(m, card_dir) + _performance(m) + _autopilot(m) + _table(m)
    return "\n".join(lines) + "\n"
