"""The JSBSim instance of one vehicle: model, initial condition, trim, wind.

``build_fdm`` loads the card's model with its outputs and banner silenced; ``trim`` sets an
``InitialCondition`` and trims it in the air mass, moving with the condition's steady wind from
t = 0 (a failed trim rebuilds the FDM and tries once more, it is never flown with NaN state);
``set_wind`` sets the steady wind and JSBSim's MIL-F-8785C turbulence. ``flight`` flies what this
module builds.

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

import math
import os
from dataclasses import dataclass
from typing import Any

from ..airframe import Airframe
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


class TrimError(RuntimeError):
    """The initial condition could not be trimmed."""


# ---------------------------------------------------------------------------------------------
# JSBSim instance


def silence_jsbsim() -> None:
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    import jsbsim

    jsbsim.FGJSBBase().debug_lvl = 0


def build_fdm(airframe: Airframe, dt_s: float) -> Any:
    """A fresh JSBSim FDM with the airframe's model loaded, outputs off, step ``dt_s``."""
    silence_jsbsim()
    import jsbsim

    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    if airframe.model_path:
        fdm.set_aircraft_path(airframe.model_path)
    if not fdm.load_model(airframe.model):
        raise TrimError(f'JSBSim could not load model "{airframe.model}"')
    fdm.disable_output()  # the model's CSV file and sockets
    fdm.set_dt(dt_s)
    return fdm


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


def _trim_once(
    airframe: Airframe,
    ic: InitialCondition,
    dt_s: float,
    seed: int,
    throttle_guess: float = 0.6,
) -> tuple[Any, jp.Properties]:
    fdm = build_fdm(airframe, dt_s)
    props = jp.Properties(fdm)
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
    props.set(jp.IC_BANK_RAD, ic.bank_rad)
    if not props.run_ic():
        raise TrimError("run_ic failed")
    props.set(jp.SET_RUNNING, -1.0)
    props.set(jp.MIXTURE_CMD, 1.0)
    props.set(jp.THROTTLE_CMD, throttle_guess)
    try:
        props.trim(jp.TRIM_TURN if ic.bank_rad else jp.TRIM_FULL)
    except jp.TrimFailed as exc:
        raise TrimError(str(exc)) from None
    state = [
        props.get(p)
        for p in (
            jp.TAS_MPS,
            jp.PITCH_RAD,
            jp.BANK_RAD,
            jp.ALPHA_RAD,
            jp.THROTTLE_CMD,
            jp.PITCH_TRIM_CMD,
        )
    ]
    if not all(math.isfinite(v) for v in state):
        raise TrimError("trim left a non-finite state")
    if abs(state[0] - ic.airspeed_mps) > 0.05 * ic.airspeed_mps:
        raise TrimError(f"trimmed airspeed {state[0]:.1f} m/s")
    if math.degrees(state[3]) > airframe.stall_alpha_deg or not 0.0 <= state[4] <= 1.0:
        raise TrimError("trim out of the flight envelope")
    if ic.wind_north_mps or ic.wind_east_mps:
        _move_with_the_air(props, ic)
    return fdm, props


WIND_TAKEN_TOL_MPS = 0.01  # airspeed and wind after ``_move_with_the_air``: as trimmed, as given


def _move_with_the_air(props: jp.Properties, ic: InitialCondition) -> None:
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
    if not props.run_ic():
        raise TrimError("run_ic failed with the steady wind")
    taken = (props.get(jp.WIND_NORTH_MPS), props.get(jp.WIND_EAST_MPS))
    off = max(abs(taken[0] - wn), abs(taken[1] - we), abs(props.get(jp.TAS_MPS) - airspeed))
    if not off <= WIND_TAKEN_TOL_MPS:
        raise TrimError(
            f"the steady wind did not start as meant (airspeed {props.get(jp.TAS_MPS):.2f} m/s, "
            f"trimmed {airspeed:.2f}; wind {taken[0]:.2f}, {taken[1]:.2f} m/s north, east)"
        )


def trim(
    airframe: Airframe, ic: InitialCondition, dt_s: float, seed: int
) -> tuple[Any, jp.Properties]:
    """Trimmed FDM; after a failure the FDM is rebuilt from scratch and trimmed once more.

    The second try starts the trim's throttle search from near full power (a condition near the
    top of the speed range may not be found from the first guess); the failed FDM is dropped.
    """
    try:
        return _trim_once(airframe, ic, dt_s, seed)
    except TrimError:
        return _trim_once(airframe, ic, dt_s, seed, throttle_guess=0.9)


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
