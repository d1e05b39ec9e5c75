"""The JSBSim instance of one vehicle: model, initial condition, trim, wind.

``build_fdm`` loads the card's model with
its outputs and banner silenced; ``trim`` sets an ``InitialCondition`` and trims (a failed trim
rebuilds the FDM and tries once more, it is never flown with NaN state); ``set_wind`` sets the
steady wind and JSBSim's MIL-F-8785C turbulence. ``flight`` flies what this module builds.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

from ..airframe import Airframe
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
    if not fdm.run_ic():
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
    return fdm, props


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


def set_wind(props: jp.Properties, wind: Wind, *, fraction: float, turbulence: bool) -> None:
    """``fraction`` of the steady wind from ``wind.from_deg`` (NED: where the air goes)."""
    to = math.radians(wind.from_deg) + math.pi
    props.set(jp.WIND_NORTH_MPS, fraction * wind.speed_mps * math.cos(to))
    props.set(jp.WIND_EAST_MPS, fraction * wind.speed_mps * math.sin(to))
    props.set(jp.WIND_DOWN_MPS, 0.0)
    if turbulence and wind.turbulence != "none":
        severity, w20 = MILSPEC_TURBULENCE[wind.turbulence]
        props.set(jp.TURB_TYPE, 3.0)
        props.set(jp.TURB_WIND20_MPS, w20)
        props.set(jp.TURB_SEVERITY, float(severity))
