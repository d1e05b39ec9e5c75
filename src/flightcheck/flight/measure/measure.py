"""Measure any JSBSim fixed-wing model, with no card: what it can fly and the gains it needs.

``measure(model)`` loads the model (bundled, or ``<dir>/<model>/<model>.xml``), reads what the
model says of itself (``model_facts``: mass, wing, engines, gear, its alpha limits), sets it up
(``default_startup``: engines running, mixture rich, gear up, flaps up, starter and magnetos
for piston engines, afterburners left out of the autopilot's throttle), then scans airspeeds at
one altitude: a level trim and a steady turn at the bank limit at each (JSBSim's turn trim; a
turn it will not trim is flown under the autopilot with the measured gains and kept when it
settles). From the trims: the speed band, the minimum-power speed, throttle margins; from a
lift sweep: the stall angle; from step responses at the cruise speed (``measure_steps``): the
plant and the gains (``measure_gains``). A model it cannot fly raises ``CannotFly`` with one
line naming why (the trim axis that failed, an engine that will not run, a throttle the trim
cannot move). ``measure_card`` writes the draft card.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from ...airframe import G_MPS2, Airframe, EngineSetup
from .. import jsbsim_props as jp
from ..fdm import (
    InitialCondition,
    TrimError,
    Trimmed,
    build_model,
    card_properties,
    engine_count,
    rerun_ic,
    start_up,
    trim,
)
from ..fuel import open_store
from .gains import measure_gains
from .records import EngineFacts, Measurement, ModelFacts, TrimPoint
from .steps import Plant, lateral_steps, longitudinal_steps, throttle_step
from .turns import flown_turn

DT_S = 1.0 / 120.0
RHO_SL = 1.225  # kg/m³, ISA sea level
SPEED_STEP = 0.04  # the scan's step, a fraction of the reference speed
THROTTLE_RESERVE = 0.1  # the card's top speed keeps this much throttle in a bank-limit turn


class CannotFly(RuntimeError):
    """The model cannot be flown: one line naming why."""


# ---------------------------------------------------------------------------------------------
# The model and its start-up


def _engine_kind(props: jp.Properties, i: int) -> str:
    if props.has(jp.engine_prop("n2", i)):
        return "turbine"
    if props.has(jp.engine_prop("n1", i)):
        return "turboprop"
    if props.has(jp.engine_prop("map", i)):
        return "piston"
    return "electric"


def model_facts(model: str, model_dir: str | None = None) -> ModelFacts:
    """What the model says of itself (one load; no flight)."""
    try:
        loaded = build_model(model, model_dir, DT_S)
    except TrimError as exc:
        raise CannotFly(f"{model}: {exc}") from None
    props = jp.Properties(loaded.fdm)
    props.set(jp.IC_ALT_M, 1000.0)
    rerun_ic(loaded.fdm)
    engines = []
    for i in range(engine_count(props)):
        cmd, pos = jp.engine_prop("throttle", i), jp.engine_prop("throttle_pos", i)
        props.set(cmd, 0.25)
        rerun_ic(loaded.fdm)
        gain = props.get(pos) / 0.25
        props.set(cmd, 0.0)
        engines.append(
            EngineFacts(_engine_kind(props, i), gain, props.has(jp.engine_prop("aug_thrust", i)))
        )
    rerun_ic(loaded.fdm)
    return ModelFacts(
        model=model,
        model_dir=model_dir,
        mass_kg=props.get(jp.MASS_KG),
        wingspan_m=props.get(jp.WINGSPAN_M),
        wing_area_m2=props.get(jp.WING_AREA_M2),
        chord_m=props.get(jp.CHORD_M),
        alpha_max_rad=props.get(jp.ALPHA_MAX_RAD),
        engines=tuple(engines),
        retractable_gear=props.has(jp.GEAR_UNIT0_POS),
        messages=loaded.messages,
    )


def default_startup(
    facts: ModelFacts,
) -> tuple[tuple[tuple[str, float], ...], float, tuple[EngineSetup, ...]]:
    """(properties, settle time, engines): how a model is set up when no card says otherwise.

    Gear up (a retractable gear takes seconds: the settle time covers it), flaps up; piston
    engines get the starter and both magnetos, which some models need beyond set-running (the
    p51d), mixture full rich; a throttle the FCS scales (the T38 and f16 double it) is
    scaled back so the autopilot's full throttle is the engine's full dry power.
    """
    startup: list[tuple[str, float]] = [(jp.FLAP_CMD.path, 0.0)]
    settle = 0.0
    if facts.retractable_gear:
        startup.append((jp.GEAR_CMD.path, 0.0))
        settle = 15.0
    if any(e.kind == "piston" for e in facts.engines):
        startup += [(jp.STARTER_CMD.path, 1.0), (jp.MAGNETO_CMD.path, 3.0)]
        settle = max(settle, 3.0)
    engines = tuple(
        EngineSetup(
            throttle_scale=min(1.0, 1.0 / e.throttle_gain) if e.throttle_gain > 0 else 1.0,
            mixture=1.0 if e.kind == "piston" else None,
        )
        for e in facts.engines
    )
    return tuple(startup), settle, engines


def measuring_card(
    facts: ModelFacts,
    startup: tuple[tuple[str, float], ...],
    settle_s: float,
    engines: tuple[EngineSetup, ...],
    bank_deg: float,
    **fields: Any,
) -> Airframe:
    """A card for measuring: the start-up, no stall or speed limits of its own."""
    values: dict[str, Any] = {
        "name": facts.model,
        "cruise_mps": 1.0,
        "min_speed_mps": 1.0,
        "max_speed_mps": 1.0,
        "max_bank_deg": bank_deg,
        "range_m": 1.0,
        "model": facts.model,
        "model_dir": facts.model_dir or "",
        "startup": startup,
        "settle_s": settle_s,
        "engines": engines,
        "stall_alpha_deg": 89.0,
    }
    values.update(fields)
    return Airframe(**values)


def _with_gains(card: Airframe, gains: dict[str, float], **more: float) -> Airframe:
    """The card with the derived gains (numeric fields only)."""
    values: dict[str, Any] = {**gains, **more}
    return dataclasses.replace(card, **values)


def _ic(alt_m: float, airspeed_mps: float, bank_rad: float) -> InitialCondition:
    return InitialCondition(0.0, 0.0, alt_m, 0.0, 0.0, airspeed_mps, bank_rad)


# ---------------------------------------------------------------------------------------------
# Trims


HOLD_S = 2.0  # a trimmed state is flown this long, the controls held: its heading rate, its use


def _point(t: Trimmed, how: str, card: Airframe) -> TrimPoint:
    p, s = t.props, t.state
    thrust = p.get(jp.PROP_X_N) + p.get(jp.EXTERNAL_X_N)
    drag = p.get(jp.DRAG_N)
    store = open_store(p, card, len(t.throttles.engines))
    before = store.total() if store is not None else math.nan
    for _ in range(round(HOLD_S / DT_S)):  # the heading rate it flies, what it uses
        t.fdm.run()
    used = (before - store.total()) / HOLD_S if store is not None else math.nan
    return TrimPoint(
        airspeed_mps=s.airspeed_mps,
        bank_rad=s.bank_rad,
        how=how,
        throttle=s.throttle,
        alpha_rad=s.alpha_rad,
        pitch_rad=s.pitch_rad,
        aileron=s.aileron,
        rudder=s.rudder,
        pitch_trim=s.pitch_trim,
        thrust_n=thrust,
        drag_n=drag,
        turn_rate_rps=p.get(jp.HEADING_RATE_RPS),
        use_per_s=used,
    )


def trim_point(
    card: Airframe, alt_m: float, v: float, bank_rad: float, guesses: tuple[float, ...] = (0.6,)
) -> TrimPoint | str:
    try:
        trimmed = trim(card, _ic(alt_m, v, bank_rad), DT_S, 0, fallback=False, guesses=guesses)
    except TrimError as exc:
        return str(exc)
    point = _point(trimmed, "trim", card)
    if not all(math.isfinite(x) for x in dataclasses.astuple(point) if isinstance(x, float)):
        return "the trimmed state diverges within 2 s"
    return point


def stall_angle(card: Airframe, alt_m: float, v: float) -> tuple[float, float]:
    """(alpha at the largest lift coefficient, that CL) from a lift sweep of the model."""
    model = build_model(card.model, card.model_path, DT_S)
    props = jp.Properties(model.fdm)
    props.set(jp.IC_ALT_M, alt_m)
    props.set(jp.IC_TAS_MPS, v)
    best = (math.nan, -math.inf)
    area = props.get(jp.WING_AREA_M2)
    for tenth in range(0, 451, 5):  # 0 … 45° in 0.5° steps, up to the first peak
        alpha = math.radians(tenth / 10.0)
        props.set(jp.IC_ALPHA_RAD, alpha)
        rerun_ic(model.fdm)
        cl = props.get(jp.LIFT_N) / (props.get(jp.QBAR_PA) * area)
        if cl > best[1]:
            best = (alpha, cl)
        elif cl < best[1] - 0.02:
            break
    return best


# ---------------------------------------------------------------------------------------------
# The measurement


def _v_ref(facts: ModelFacts, alt_m: float) -> float:
    """The speed of a lift coefficient of 0.5: where the scan starts."""
    rho = RHO_SL * math.exp(-alt_m / 9000.0)  # near enough for a starting point
    return math.sqrt(2.0 * facts.mass_kg * G_MPS2 / (rho * facts.wing_area_m2 * 0.5))


def preflight(card: Airframe, facts: ModelFacts, alt_m: float, v: float) -> str | None:
    """Why JSBSim's trim cannot work on this model, found before any trim (None: no reason):
    an engine that does not run after the start-up, a throttle command the model's own systems
    do not pass to the engine, a turboprop that gives no power while the trim evaluates."""
    model = build_model(card.model, card.model_path, DT_S)
    props = jp.Properties(model.fdm, card_properties(card))
    props.set(jp.IC_ALT_M, alt_m)
    props.set(jp.IC_TAS_MPS, v)
    rerun_ic(model.fdm)
    throttles = start_up(model.fdm, props, card, 0.2)
    rerun_ic(model.fdm)
    for i, engine in enumerate(facts.engines):
        if engine.kind != "electric" and props.get(jp.engine_prop("running", i)) < 0.5:
            how = "set-running" + (
                ", starter, magnetos" if facts.engines[i].kind == "piston" else ""
            )
            return f"engine {i} ({facts.engines[i].kind}) does not run after the start-up ({how})"
    pos = jp.engine_prop("throttle_pos", 0)
    low = props.get(pos)
    throttles.set(1.0)
    rerun_ic(model.fdm)
    if abs(props.get(pos) - low) < 0.05:
        return (
            "fcs/throttle-pos-norm does not follow fcs/throttle-cmd-norm (the model's own "
            "systems drive the engine's throttle), so JSBSim's trim cannot move it: udot"
        )
    power = jp.engine_prop("power", 0)
    if facts.engines[0].kind == "turboprop" and props.has(power) and abs(props.get(power)) < 1.0:
        return (
            "the turboprop gives no power while the trim evaluates (integration suspended: "
            "JSBSim 1.3's turboprop trim phase), so udot cannot be trimmed with the throttle"
        )
    return None


def _scan_level(
    card: Airframe, facts: ModelFacts, alt_m: float, speeds: tuple[float, float] | None
) -> tuple[list[TrimPoint], list[tuple[float, str]]]:
    """Level trims: across ``speeds`` (25 points), else outwards from the speed of CL 0.5 in
    steps of 4 %, down and up, each way until two trims in a row fail."""
    level: list[TrimPoint] = []
    failures: list[tuple[float, str]] = []

    def one(v: float) -> bool:
        # near the top of the power range the trim is found from full power; a failing JSBSim
        # trim takes seconds (the engine is marched to a steady state at every iteration)
        top = bool(level) and level[-1].throttle > 0.7 and v > level[-1].airspeed_mps
        point = trim_point(card, alt_m, v, 0.0, (0.9,) if top else (0.6,))
        if isinstance(point, str):
            failures.append((v, point))
            return False
        level.append(point)
        return True

    if speeds is not None:
        lo, hi = speeds
        for k in range(25):
            one(round(lo + (hi - lo) * k / 24, 1))
    else:
        v_ref = _v_ref(facts, alt_m)
        for direction in (-1, 1):
            misses, k = 0.0, 0 if direction < 0 else 1
            while misses < 2 and abs(k) <= 40:
                v = round(v_ref * (1.0 + SPEED_STEP) ** (direction * abs(k)), 1)
                near_top = direction > 0 and bool(level) and level[-1].throttle > 0.8
                ok = one(v)
                misses = 0.0 if ok else misses + (2.0 if near_top else 1.0 if level else 0.5)
                k += 1
    level.sort(key=lambda p: p.airspeed_mps)
    failures.sort()
    return level, failures


def _band(
    level: list[TrimPoint], turns: list[TrimPoint], v_mp: float
) -> tuple[float, float, float] | str:
    """(min, cruise, max) for the card, or why there is no band.

    max: the fastest bank-limit turn with ``THROTTLE_RESERVE`` of throttle left; min: above the
    minimum-power speed (×1.2), the slowest turn (×1.15) and the slowest level trim (×1.25);
    cruise 45 % of the way up, so the time-of-arrival law can speed up and slow down.
    """
    usable = [t for t in turns if t.throttle <= 1.0 - THROTTLE_RESERVE]
    if not usable:
        return f"every turn needs more than {1.0 - THROTTLE_RESERVE:.0%} throttle"
    v_max = math.floor(max(t.airspeed_mps for t in usable))
    lo = level[0].airspeed_mps
    v_min = math.ceil(max(1.2 * v_mp, 1.15 * min(t.airspeed_mps for t in turns), 1.25 * lo))
    if v_min >= v_max:
        return (
            f"no usable speed band: min {v_min} m/s (the power curve and the stall), max "
            f"{v_max} m/s ({1.0 - THROTTLE_RESERVE:.0%} throttle in a turn at the bank limit)"
        )
    return float(v_min), float(round(v_min + 0.45 * (v_max - v_min))), float(v_max)


def measure(
    model: str,
    model_dir: str | None = None,
    *,
    alt_m: float = 1000.0,
    speeds: tuple[float, float] | None = None,
    bank_deg: float = 30.0,
) -> Measurement:
    """Measure ``model`` at ``alt_m`` (see the module docstring); ``CannotFly`` if it cannot."""
    facts = model_facts(model, model_dir)
    if not facts.engines:
        raise CannotFly(f"{model}: the model has no engine")
    startup, settle, engines = default_startup(facts)
    card = measuring_card(facts, startup, settle, engines, bank_deg)
    bank = math.radians(bank_deg)
    why = preflight(card, facts, alt_m, _v_ref(facts, alt_m))
    if why is not None:
        raise CannotFly(f"{model}: {why}")
    level, failures = _scan_level(card, facts, alt_m, speeds)
    if not level:
        v, why = failures[len(failures) // 2]
        raise CannotFly(f"{model}: no level trim at any speed ({v:.0f} m/s: {why})")
    alpha_stall, cl_max = stall_angle(card, alt_m, level[len(level) // 2].airspeed_mps)
    if facts.alpha_max_rad > 0.0:
        alpha_stall = min(alpha_stall, facts.alpha_max_rad)
    level = [p for p in level if p.alpha_rad < alpha_stall and 0.0 <= p.throttle <= 1.0]
    if not level:
        raise CannotFly(f"{model}: every level trim is beyond the stall or the throttle range")
    v_mp = min(level, key=lambda p: p.throttle).airspeed_mps  # least power (a jet: thrust)
    trimmed: dict[float, TrimPoint | str] = {
        p.airspeed_mps: trim_point(card, alt_m, p.airspeed_mps, bank, (min(0.9, p.throttle),))
        for p in level
    }
    # the plant at the cruise of the band the trimmed turns give (or the level band's)
    found = [t for t in trimmed.values() if isinstance(t, TrimPoint)]
    first = _band(level, found or level, v_mp)
    v_c = first[1] if not isinstance(first, str) else level[len(level) // 2].airspeed_mps
    v_c = min(level, key=lambda p: abs(p.airspeed_mps - v_c)).airspeed_mps
    plant = identify(card, alt_m, v_c, facts.mass_kg, level)
    u_c = min(level, key=lambda p: abs(p.airspeed_mps - v_c)).throttle
    spare = plant.speed_a2 * facts.mass_kg * (1.0 - u_c)
    gains = measure_gains(plant, spare, facts.mass_kg * G_MPS2, bank_deg)
    flying = _with_gains(card, gains.card_values(), max_bank_deg=min(bank_deg + 5.0, 85.0))
    turns, turn_failures = _steady_turns(trimmed, flying, alt_m, bank, alpha_stall)
    if not turns:
        raise CannotFly(
            f"{model}: no steady {bank_deg:.0f}° turn at any speed: {turn_failures[0][1]}"
        )
    band = _band(level, turns, v_mp)
    if isinstance(band, str):
        raise CannotFly(f"{model}: {band}")
    return Measurement(
        facts=facts,
        startup=startup,
        settle_s=settle,
        engines=engines,
        alt_m=alt_m,
        bank_deg=bank_deg,
        level=tuple(level),
        turns=tuple(turns),
        failures=tuple(failures),
        turn_failures=tuple(turn_failures),
        stall_alpha_rad=alpha_stall,
        cl_max=cl_max,
        min_power_mps=v_mp,
        min_speed_mps=band[0],
        cruise_mps=band[1],
        max_speed_mps=band[2],
        plant=plant,
        gains=gains,
    )


def _steady_turns(
    trimmed: dict[float, TrimPoint | str],
    flying: Airframe,
    alt_m: float,
    bank_rad: float,
    alpha_stall: float,
) -> tuple[list[TrimPoint], list[tuple[float, str]]]:
    """The steady turns at each speed: the trimmed one, else one flown with the measured gains
    (``flying``); those below the stall and within the throttle, and why the others failed."""
    turns: list[TrimPoint] = []
    turn_failures: list[tuple[float, str]] = []
    for v, got in trimmed.items():
        if isinstance(got, str):
            flown = flown_turn(flying, _ic(alt_m, v, 0.0), DT_S, bank_rad)
            if isinstance(flown, str):
                turn_failures.append((v, f"{got}; {flown}"))
                continue
            got = flown
        if got.alpha_rad < alpha_stall and got.throttle <= 1.0:
            turns.append(got)
    return turns, turn_failures


def _drag_slope(level: list[TrimPoint], v: float) -> float:
    """dD/dV of the level trims at ``v`` (N per m/s), from its neighbours."""
    pts = sorted(level, key=lambda p: abs(p.airspeed_mps - v))[:3]
    pts.sort(key=lambda p: p.airspeed_mps)
    if len(pts) < 2:
        return 2.0 * pts[0].drag_n / max(pts[0].airspeed_mps, 1.0)
    return (pts[-1].drag_n - pts[0].drag_n) / (pts[-1].airspeed_mps - pts[0].airspeed_mps)


def identify(
    card: Airframe, alt_m: float, v: float, mass_kg: float, level: list[TrimPoint]
) -> Plant:
    """The step responses at ``v`` (each from a fresh level trim) and the plant they give; the
    speed loop's damping a_V1 = (dD/dV)/m from the level trims around ``v``."""
    last: list[Trimmed] = []

    def fresh() -> tuple[Any, jp.Properties]:
        last.append(trim(card, _ic(alt_m, v, 0.0), DT_S, 0, fallback=False))
        return last[-1].fdm, last[-1].props

    fresh()
    base, qbar_pa = last[-1].state, last[-1].props.get(jp.QBAR_PA)
    lat = lateral_steps(fresh, base.aileron, base.rudder)
    lon = longitudinal_steps(fresh, v)
    thr = throttle_step(fresh, lambda u: last[-1].throttles.set(u), base.throttle, mass_kg)
    return Plant(
        airspeed_mps=v,
        speed_a1=_drag_slope(level, v) / mass_kg,
        qbar_pa=qbar_pa,
        **lat,
        **lon,
        **thr,
    )
