"""The JSBSim instance of one vehicle: model, start-up, initial condition, trim, wind.

``build_model`` loads a model with its outputs silenced and its load warnings kept (not printed);
``start_up`` sets the model up as its card says (engines running, each engine's mixture and
propeller, the card's ``[startup]`` properties, then ``settle_s`` of flight); ``trim`` sets an
``InitialCondition`` and trims it in the air mass, moving with the condition's steady wind from
t = 0 — a failed trim rebuilds the FDM and tries once more, and a turn
that will not trim falls back to a level trim (the autopilot then rolls into the turn) — never
flying the NaN state a failed trim leaves. Each failure keeps JSBSim's own diagnosis (the axis
that would not trim). ``set_wind`` sets the steady wind and JSBSim's MIL-F-8785C turbulence.
``Throttles`` writes the autopilot's throttle (0–1) to every engine, scaled as the card says.

A steady, uniform wind changes nothing of the air-relative motion, so the trim of a condition is
the same with or without it: the aircraft is trimmed in still air and then given the wind's
velocity over the ground (``_move_with_the_air``). It cannot be done through JSBSim's own
initial-condition wind: ``FGInitialCondition`` holds its wind as the airspeed vector less the
ground velocity (``GetWindNEDFpsIC``), while the dynamics take the airspeed as the ground
velocity less the wind (``FGAuxiliary``: ``vAeroUVW = vUVW − Tl2b·TotalWindNED``), and
``run_ic`` hands the former to ``FGWinds``: a wind given there is felt twice over (checked on
jsbsim 1.3.3: a 10 m/s crosswind at 50 m/s read 51 m/s and 11° of sideslip with the sign of the
initial condition's reversed), and the trim, which re-initialises from the condition at every
iteration, would trim that state.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from ..airframe import Airframe, AirframeError, EngineSetup
from ..planning.timing import SteadyWind
from ..scenario.model import Wind
from . import jsbsim_props as jp

# MIL-F-8785C turbulence: (severity index of JSBSim's milspec model, wind at 20 ft in m/s)
MILSPEC_TURBULENCE = {
    "none": (0, 0.0),
    "light": (3, 7.7),  # 15 kt, probability of exceedance 1e-2
    "moderate": (4, 15.4),  # 30 kt, 1e-3
    "severe": (6, 23.1),  # 45 kt, 1e-5
}
THROTTLE_GUESSES = (0.6, 0.9)  # where the trim's throttle search starts: first try, retry


class TrimError(RuntimeError):
    """The initial condition could not be trimmed."""


# ---------------------------------------------------------------------------------------------
# JSBSim instance


def silence_jsbsim() -> None:
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    import jsbsim

    jsbsim.FGJSBBase().debug_lvl = 0


class Model(NamedTuple):
    """A loaded JSBSim model and what it printed while loading (kept, never shown)."""

    fdm: Any
    messages: tuple[str, ...]


def build_model(model: str, model_dir: str | None, dt_s: float) -> Model:
    """A fresh FDM with ``model`` loaded (bundled, or ``<model_dir>/<model>/<model>.xml``)."""
    silence_jsbsim()
    import jsbsim

    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    if model_dir:
        fdm.set_aircraft_path(model_dir)
    with jp.captured_output() as out:
        loaded = fdm.load_model(model)
    if not loaded:
        raise TrimError(f'JSBSim could not load model "{model}"')
    fdm.disable_output()  # the model's CSV file and sockets
    fdm.set_dt(dt_s)
    return Model(fdm, out.lines)


def rerun_ic(fdm: Any) -> bool:
    """JSBSim's ``run_ic`` (each one re-opens the model's outputs, disabled or not, and from the
    second on prints an error for a model whose output file cannot be written: captured here)."""
    with jp.captured_output():
        return bool(fdm.run_ic())


def build_fdm(airframe: Airframe, dt_s: float) -> Any:
    """A fresh JSBSim FDM with the airframe's model loaded, outputs off, step ``dt_s``."""
    return build_model(airframe.model, airframe.model_path, dt_s).fdm


def engine_count(props: jp.Properties) -> int:
    """How many engines the loaded model has."""
    n = 0
    while n < jp.MAX_ENGINES and props.has(jp.engine_prop("running", n)):
        n += 1
    return n


def card_properties(airframe: Airframe) -> tuple[jp.Prop, ...]:
    """The properties the card's ``[startup]`` declares, as property records."""
    try:
        return tuple(jp.declared(path) for path, _ in airframe.startup)
    except jp.PropertyError as exc:
        raise AirframeError(f"airframe {airframe.name}: startup.properties: {exc}") from None


def engine_setups(airframe: Airframe, n_engines: int) -> tuple[EngineSetup, ...]:
    """The card's ``[[engine]]`` tables, or the default: every engine at scale 1, mixture 1."""
    if not airframe.engines:
        return tuple(EngineSetup(mixture=1.0) for _ in range(n_engines))
    if len(airframe.engines) != n_engines:
        raise AirframeError(
            f"airframe {airframe.name}: {len(airframe.engines)} [[engine]] tables, "
            f"but model {airframe.model} has {n_engines} engines"
        )
    return airframe.engines


class Throttles:
    """Every engine's JSBSim throttle command, as the autopilot's one throttle (0–1) sets it."""

    def __init__(self, props: jp.Properties, engines: tuple[EngineSetup, ...]) -> None:
        self.props = props
        self.engines = engines
        self.commands = tuple(jp.engine_prop("throttle", i) for i in range(len(engines)))

    def writer(self) -> Callable[[float], None]:
        """A fast writer of the autopilot's throttle to every engine (the flight loop's)."""
        setters = [self.props.writer(c) for c in self.commands]
        scales = [e.throttle_scale for e in self.engines]
        if len(setters) == 1 and scales[0] == 1.0:
            return setters[0]  # one engine, unscaled: JSBSim's own setter (as fast as it gets)

        def write(u: float) -> None:
            for setter, k in zip(setters, scales, strict=True):
                setter(k * u)

        return write

    def set(self, u: float) -> None:
        self.writer()(u)

    def get(self) -> float:
        """The autopilot's throttle that engine 0's command stands for (command / scale)."""
        return self.props.get(self.commands[0]) / self.engines[0].throttle_scale


def start_up(fdm: Any, props: jp.Properties, airframe: Airframe, throttle: float) -> Throttles:
    """Start every engine and set the model up as the card says; ``throttle`` on every engine.

    Order: every engine running (``propulsion/set-running`` −1), each engine's mixture and
    propeller, the card's ``[startup]`` properties in their order, the throttle, then the
    card's ``settle_s`` of flight (an engine that needs its starter to catch, a turbine to spool)
    — the caller runs the initial condition again afterwards.
    """
    props.set(jp.SET_RUNNING, -1.0)
    engines = engine_setups(airframe, engine_count(props))
    for i, engine in enumerate(engines):
        if engine.mixture is not None:
            props.set(jp.engine_prop("mixture", i), engine.mixture)
        if engine.propeller is not None:
            props.set(jp.engine_prop("propeller", i), engine.propeller)
    for (path, value), prop in zip(airframe.startup, card_properties(airframe), strict=True):
        try:  # in JSBSim's own units, as the path names them (contents-lbs: pounds)
            props.set(prop, value * prop.to_si)
        except jp.PropertyError as exc:
            raise AirframeError(f'airframe {airframe.name}: startup."{path}": {exc}') from None
    throttles = Throttles(props, engines)
    throttles.set(throttle)
    for _ in range(round(airframe.settle_s / fdm.get_delta_t())):
        fdm.run()
    return throttles


@functools.lru_cache(maxsize=32)
def check_model(airframe: Airframe) -> None:
    """Load the card's model and set it up once: a misspelt property or a wrong number of
    ``[[engine]]`` tables is an ``AirframeError`` (exit 2) before anything flies."""
    if not airframe.startup and not airframe.engines:
        return  # nothing declared: nothing a model could lack
    model = build_model(airframe.model, airframe.model_path, 1.0 / 120.0)
    props = jp.Properties(model.fdm, card_properties(airframe))
    props.set(jp.IC_ALT_M, 1000.0)
    rerun_ic(model.fdm)
    start_up(model.fdm, props, dataclasses.replace(airframe, settle_s=0.0), 0.5)


@dataclass(frozen=True)
class InitialCondition:
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    terrain_m: float
    heading_rad: float
    airspeed_mps: float
    bank_rad: float = 0.0  # the first segment's steady bank (0 on a line): trimmed in the turn
    wind_north_mps: float = 0.0  # the steady wind (where the air goes), carried from t = 0
    wind_east_mps: float = 0.0

    def describe(self) -> str:
        return (
            f"{self.alt_msl_m - self.terrain_m:.0f} m, {self.airspeed_mps:.1f} m/s, "
            f"heading {math.degrees(self.heading_rad) % 360:.0f}°"
        )


@dataclass(frozen=True)
class TrimState:
    """The trimmed state (SI; throttle in the autopilot's 0–1) and how it was found."""

    pitch_rad: float
    throttle: float
    bank_rad: float
    alpha_rad: float
    airspeed_mps: float
    aileron: float  # the trimmed surface commands (the phase-2 integrators start there)
    rudder: float
    pitch_trim: float
    mode: str  # "full", "turn", "longitudinal"; "level (…)" when a turn was asked for


class Trimmed(NamedTuple):
    fdm: Any
    props: jp.Properties
    throttles: Throttles
    state: TrimState
    failures: tuple[str, ...]  # JSBSim's diagnosis of every attempt that failed before


# (mode name, JSBSim trim mode, level?): a turn, then wings level, then longitudinal only
_TURN = ("turn", jp.TRIM_TURN, False)
_LEVEL = ("full", jp.TRIM_FULL, True)
_LONGITUDINAL = ("longitudinal", jp.TRIM_LONGITUDINAL, True)


def _trim_once(
    airframe: Airframe,
    ic: InitialCondition,
    dt_s: float,
    seed: int,
    throttle_guess: float,
    how: tuple[str, int, bool],
) -> Trimmed:
    name, mode, level = how
    bank_rad = 0.0 if level else ic.bank_rad
    fdm = build_model(airframe.model, airframe.model_path, dt_s).fdm
    props = jp.Properties(fdm, card_properties(airframe))
    props.set(jp.SIM_RANDOM_SEED, float(seed))
    if props.has(jp.ATMOS_RANDOM_SEED):
        props.set(jp.ATMOS_RANDOM_SEED, float(seed))
    props.set(jp.IC_TERRAIN_M, ic.terrain_m)
    props.set(jp.IC_LAT_DEG, ic.lat_deg)  # position before altitude and speed
    props.set(jp.IC_LON_DEG, ic.lon_deg)
    props.set(jp.IC_ALT_M, ic.alt_msl_m)
    props.set(jp.IC_TAS_MPS, ic.airspeed_mps)
    props.set(jp.IC_HEADING_RAD, ic.heading_rad)
    props.set(jp.IC_GAMMA_RAD, 0.0)
    props.set(jp.IC_BANK_RAD, bank_rad)
    if not rerun_ic(fdm):
        raise TrimError("run_ic failed")
    throttles = start_up(fdm, props, airframe, throttle_guess)
    if airframe.settle_s > 0.0 and not rerun_ic(fdm):  # back to the initial condition
        raise TrimError("run_ic failed after the start-up")
    try:
        props.trim(mode)
    except jp.TrimFailed as exc:
        raise TrimError(f"{name} trim: {exc}") from None
    state = TrimState(
        pitch_rad=props.get(jp.PITCH_RAD),
        throttle=throttles.get(),
        bank_rad=props.get(jp.BANK_RAD),
        alpha_rad=props.get(jp.ALPHA_RAD),
        airspeed_mps=props.get(jp.TAS_MPS),
        aileron=props.get(jp.AILERON_CMD),
        rudder=props.get(jp.RUDDER_CMD),
        pitch_trim=props.get(jp.PITCH_TRIM_CMD),
        mode=name if not (level and ic.bank_rad) else f"level ({name})",
    )
    if not all(math.isfinite(v) for v in dataclasses.astuple(state) if isinstance(v, float)):
        raise TrimError(f"{name} trim left a non-finite state")
    if abs(state.airspeed_mps - ic.airspeed_mps) > 0.05 * ic.airspeed_mps:
        raise TrimError(f"{name} trim: trimmed airspeed {state.airspeed_mps:.1f} m/s")
    alpha_deg = math.degrees(state.alpha_rad)
    if alpha_deg > airframe.stall_alpha_deg:
        raise TrimError(f"{name} trim out of the flight envelope: alpha {alpha_deg:.1f}°")
    if not 0.0 <= state.throttle <= 1.0:  # the autopilot's range: command / the card's scale
        raise TrimError(f"{name} trim out of the flight envelope: throttle {state.throttle:.2f}")
    if ic.wind_north_mps or ic.wind_east_mps:
        _move_with_the_air(fdm, props, ic)
    return Trimmed(fdm, props, throttles, state, ())


WIND_TAKEN_TOL_MPS = 0.01  # airspeed and wind after ``_move_with_the_air``: as trimmed, as given


def _move_with_the_air(fdm: Any, props: jp.Properties, ic: InitialCondition) -> None:
    """Set the still-air trimmed aircraft moving with the steady wind, its air-relative state kept.

    The trimmed attitude and body rates go to ``ic/`` with the ground velocity = trimmed velocity
    + wind; then the condition's wind is set through ``ic/vw-mag-fps`` and ``ic/vw-dir-deg``,
    which keep the ground velocity and the attitude. ``run_ic`` then hands ``FGWinds`` that wind
    and ``Propagate`` that ground velocity, so the dynamics see the trimmed airspeed (see the
    module docstring for why JSBSim's initial-condition airspeed is not the one flown). Checked:
    an airspeed or wind that did not come out as meant is a ``TrimError``.
    """
    wn, we = ic.wind_north_mps, ic.wind_east_mps
    airspeed = props.get(jp.TAS_MPS)
    state = [props.get(p) for p in (jp.V_NORTH_MPS, jp.V_EAST_MPS, jp.V_DOWN_MPS)]
    # attitude first (these keep the body-axis velocity), then the velocity over the ground
    moves = [(jp.IC_BANK_RAD, jp.BANK_RAD), (jp.IC_PITCH_RAD, jp.PITCH_RAD)]
    moves += [(jp.IC_HEADING_RAD, jp.HEADING_RAD)]
    for ic_prop, prop in moves:
        props.set(ic_prop, props.get(prop))
    props.set(jp.IC_V_NORTH_MPS, state[0] + wn)
    props.set(jp.IC_V_EAST_MPS, state[1] + we)
    props.set(jp.IC_V_DOWN_MPS, state[2])
    rates = [(jp.IC_ROLL_RATE_RPS, jp.ROLL_RATE_RPS), (jp.IC_PITCH_RATE_RPS, jp.PITCH_RATE_RPS)]
    rates += [(jp.IC_YAW_RATE_RPS, jp.YAW_RATE_RPS)]
    for ic_prop, prop in rates:
        props.set(ic_prop, props.get(prop))
    props.set(jp.IC_WIND_SPEED_MPS, math.hypot(wn, we))  # magnitude first: then the direction
    props.set(jp.IC_WIND_TO_RAD, math.atan2(we, wn))
    if not rerun_ic(fdm):
        raise TrimError("run_ic failed with the steady wind")
    taken = (props.get(jp.WIND_NORTH_MPS), props.get(jp.WIND_EAST_MPS))
    off = max(abs(taken[0] - wn), abs(taken[1] - we), abs(props.get(jp.TAS_MPS) - airspeed))
    if not off <= WIND_TAKEN_TOL_MPS:
        raise TrimError(
            f"the steady wind did not start as meant (airspeed {props.get(jp.TAS_MPS):.2f} m/s, "
            f"trimmed {airspeed:.2f}; wind {taken[0]:.2f}, {taken[1]:.2f} m/s north, east)"
        )


def trim(
    airframe: Airframe,
    ic: InitialCondition,
    dt_s: float,
    seed: int,
    *,
    fallback: bool = True,
    guesses: tuple[float, ...] = THROTTLE_GUESSES,
) -> Trimmed:
    """Trimmed FDM: at the condition asked for, else wings level, else longitudinally only.

    Each attempt builds the FDM from scratch (a failed trim leaves NaN state): the trim's
    throttle search starts at 0.6, then from near full power (a condition near the top of the
    speed range may not be found from the first guess). With ``fallback``, a turn that fails
    both is trimmed wings level (``mode`` "level (full)": the autopilot rolls into the turn),
    and a level trim whose lateral axes will not converge (JSBSim trims them one at a time) is
    trimmed longitudinally only, wings level with the lateral surfaces at neutral, for the
    autopilot's roll and sideslip loops to hold. A failure of the last attempt is a
    ``TrimError`` naming every attempt's diagnosis. (``guesses``: the throttles the attempts
    start from; a failing JSBSim trim can take seconds.)
    """
    chain: tuple[tuple[str, int, bool], ...] = (_TURN,) if ic.bank_rad else (_LEVEL,)
    if fallback:
        chain += ((_LEVEL,) if ic.bank_rad else ()) + (_LONGITUDINAL,)
    failures: list[str] = []
    for how in chain:
        for guess in guesses:
            try:
                trimmed = _trim_once(airframe, ic, dt_s, seed, guess, how)
            except TrimError as exc:
                if not failures or failures[-1] != str(exc):
                    failures.append(str(exc))
                continue
            return trimmed._replace(failures=tuple(failures))
    raise TrimError("; ".join(failures))


def wind_ned_mps(wind: Wind) -> tuple[float, float]:
    """(north, east) of the steady wind blowing from ``wind.from_deg`` (where the air goes)."""
    steady = SteadyWind.blowing_from(speed_mps=wind.speed_mps, from_deg=wind.from_deg)
    return steady.north_mps, steady.east_mps


def set_wind(props: jp.Properties, wind: Wind) -> None:
    """The steady wind from ``wind.from_deg`` (NED: where the air goes) and the turbulence."""
    north, east = wind_ned_mps(wind)
    props.set(jp.WIND_NORTH_MPS, north)
    props.set(jp.WIND_EAST_MPS, east)
    props.set(jp.WIND_DOWN_MPS, 0.0)
    if wind.turbulence != "none":
        severity, w20 = MILSPEC_TURBULENCE[wind.turbulence]
        props.set(jp.TURB_TYPE, 3.0)
        props.set(jp.TURB_WIND20_MPS, w20)
        props.set(jp.TURB_SEVERITY, float(severity))
