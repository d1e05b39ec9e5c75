"""Every JSBSim property flightcheck touches, and the one door they are read and written through.

JSBSim creates a new property silently when a misspelt name is written, so nothing here writes a
name that is not (a) declared below and (b) present in the loaded model's property tree
(``FGPropertyManager.hasNode``). Values cross this door in SI units (metres, m/s, radians); feet,
knots and JSBSim's own degrees stay on the far side. Reads and writes go through cached property
nodes (``get_double_value`` / ``set_double_value``), the cheapest path the jsbsim API offers.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

FT_M = 0.3048  # metres per foot (exact)
KT_MPS = 1852.0 / 3600.0  # metres per second per knot (exact)
DEG_RAD = math.pi / 180.0


def ft_to_m(ft: float) -> float:
    return ft * FT_M


def m_to_ft(m: float) -> float:
    return m / FT_M


def kt_to_mps(kt: float) -> float:
    return kt * KT_MPS


def mps_to_kt(mps: float) -> float:
    return mps / KT_MPS


class PropertyError(RuntimeError):
    """A property name that flightcheck does not declare, or that the loaded model lacks."""


class TrimFailed(RuntimeError):
    """JSBSim's trim did not converge (the FDM's state is no longer usable)."""


TRIM_FULL = 1  # JSBSim trim modes (FGTrim::TrimMode)
TRIM_TURN = 5


@contextlib.contextmanager
def _muted_stdout() -> Iterator[None]:
    """Send file descriptor 1 to /dev/null for the duration (JSBSim prints with std::cout)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


@dataclass(frozen=True)
class Prop:
    """A JSBSim property: its path and the factor that turns its raw value into SI."""

    path: str
    to_si: float = 1.0  # SI = raw · to_si
    writable: bool = False


# --- initial conditions (written before run_ic; lat/lon before altitude and speed) ---
IC_LAT_DEG = Prop("ic/lat-geod-deg", 1.0, True)  # geodetic degrees (kept in degrees)
IC_LON_DEG = Prop("ic/long-gc-deg", 1.0, True)
IC_ALT_M = Prop("ic/h-sl-ft", FT_M, True)
IC_TERRAIN_M = Prop("ic/terrain-elevation-ft", FT_M, True)
IC_TAS_MPS = Prop("ic/vt-kts", KT_MPS, True)
IC_HEADING_RAD = Prop("ic/psi-true-deg", DEG_RAD, True)
IC_GAMMA_RAD = Prop("ic/gamma-deg", DEG_RAD, True)
IC_BANK_RAD = Prop("ic/phi-deg", DEG_RAD, True)
# written after a still-air trim to set the trimmed aircraft moving with a steady wind (fdm.py)
IC_PITCH_RAD = Prop("ic/theta-deg", DEG_RAD, True)
IC_V_NORTH_MPS = Prop("ic/vn-fps", FT_M, True)  # velocity over the ground, NED
IC_V_EAST_MPS = Prop("ic/ve-fps", FT_M, True)
IC_V_DOWN_MPS = Prop("ic/vd-fps", FT_M, True)
IC_ROLL_RATE_RPS = Prop("ic/p-rad_sec", 1.0, True)
IC_PITCH_RATE_RPS = Prop("ic/q-rad_sec", 1.0, True)
IC_YAW_RATE_RPS = Prop("ic/r-rad_sec", 1.0, True)
IC_WIND_SPEED_MPS = Prop("ic/vw-mag-fps", FT_M, True)  # keeps the ground velocity and attitude
IC_WIND_TO_RAD = Prop("ic/vw-dir-deg", DEG_RAD, True)  # where the air goes, CW from north

# --- simulation and trim ---
TRIM_COMPLETED = Prop("simulation/trim-completed", 1.0)
SIM_RANDOM_SEED = Prop("simulation/randomseed", 1.0, True)
ATMOS_RANDOM_SEED = Prop("atmosphere/randomseed", 1.0, True)

# --- propulsion ---
SET_RUNNING = Prop("propulsion/set-running", 1.0, True)  # -1: every engine
ENGINE_RUNNING = Prop("propulsion/engine/set-running", 1.0)

# --- controls (normalised, dimensionless) ---
AILERON_CMD = Prop("fcs/aileron-cmd-norm", 1.0, True)  # + rolls right
ELEVATOR_CMD = Prop("fcs/elevator-cmd-norm", 1.0, True)  # + pitches nose down
RUDDER_CMD = Prop("fcs/rudder-cmd-norm", 1.0, True)  # + yaws nose left, β +
THROTTLE_CMD = Prop("fcs/throttle-cmd-norm", 1.0, True)
MIXTURE_CMD = Prop("fcs/mixture-cmd-norm", 1.0, True)
PITCH_TRIM_CMD = Prop("fcs/pitch-trim-cmd-norm", 1.0, True)

# --- atmosphere ---
WIND_NORTH_MPS = Prop("atmosphere/wind-north-fps", FT_M, True)  # NED, where the air moves to
WIND_EAST_MPS = Prop("atmosphere/wind-east-fps", FT_M, True)
WIND_DOWN_MPS = Prop("atmosphere/wind-down-fps", FT_M, True)
TURB_TYPE = Prop("atmosphere/turb-type", 1.0, True)  # 0 none, 3 MIL-F-8785C / MIL-HDBK-1797
TURB_WIND20_MPS = Prop("atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps", FT_M, True)
TURB_SEVERITY = Prop("atmosphere/turbulence/milspec/severity", 1.0, True)  # 0..7

# --- state (read only) ---
LAT_DEG = Prop("position/lat-geod-deg")
LON_DEG = Prop("position/long-gc-deg")
ALT_M = Prop("position/h-sl-ft", FT_M)
AGL_M = Prop("position/h-agl-ft", FT_M)
BANK_RAD = Prop("attitude/phi-rad")
PITCH_RAD = Prop("attitude/theta-rad")
HEADING_RAD = Prop("attitude/psi-rad")
ROLL_RATE_RPS = Prop("velocities/p-rad_sec")
PITCH_RATE_RPS = Prop("velocities/q-rad_sec")
YAW_RATE_RPS = Prop("velocities/r-rad_sec")
HEADING_RATE_RPS = Prop("velocities/psidot-rad_sec")
TAS_MPS = Prop("velocities/vt-fps", FT_M)
V_NORTH_MPS = Prop("velocities/v-north-fps", FT_M)
V_EAST_MPS = Prop("velocities/v-east-fps", FT_M)
V_DOWN_MPS = Prop("velocities/v-down-fps", FT_M)
ALPHA_RAD = Prop("aero/alpha-rad")
BETA_RAD = Prop("aero/beta-rad")
NZ_PILOT = Prop("accelerations/n-pilot-z-norm")  # −1 in level flight (z axis points down)
WOW = Prop("gear/wow")  # weight on wheels: ground contact

ALL: tuple[Prop, ...] = tuple(v for v in dict(globals()).values() if isinstance(v, Prop))
BY_PATH: dict[str, Prop] = {p.path: p for p in ALL}


class Properties:
    """Checked, cached access to one FDM's properties, in SI units."""

    def __init__(self, fdm: Any) -> None:
        self._fdm = fdm
        self._pm = fdm.get_property_manager()
        self._nodes: dict[str, Any] = {}

    def _node(self, prop: Prop) -> Any:
        node = self._nodes.get(prop.path)
        if node is None:
            if BY_PATH.get(prop.path) != prop:
                raise PropertyError(f"undeclared JSBSim property {prop.path!r}")
            if not self._pm.hasNode(prop.path):
                raise PropertyError(f"the model has no property {prop.path!r}")
            node = self._pm.get_node(prop.path)
            self._nodes[prop.path] = node
        return node

    def trim(self, mode: int) -> None:
        """Run JSBSim's trim (``TRIM_FULL``, ``TRIM_TURN``, ...); raises ``TrimFailed``.

        Through ``FGFDMExec.do_trim``, not the ``simulation/do_simple_trim`` property: a trim
        failure raised inside a property write is not translated and aborts the process. The
        trim's own console chatter goes to C-level stdout, which is muted for the call.
        """
        with _muted_stdout():
            try:
                self._fdm.do_trim(mode)
            except RuntimeError as exc:  # jsbsim's TrimFailureError
                raise TrimFailed(str(exc).splitlines()[0] if str(exc) else "trim failed") from None

    def run_ic(self) -> bool:
        """JSBSim's ``run_ic`` with its console chatter muted (each ``run_ic`` reopens the model's
        output file, and from the second one on prints that it cannot)."""
        with _muted_stdout():
            return bool(self._fdm.run_ic())

    def has(self, prop: Prop) -> bool:
        """Whether the loaded model has this (declared) property."""
        return prop.path in BY_PATH and bool(self._pm.hasNode(prop.path))

    def get(self, prop: Prop) -> float:
        return float(self._node(prop).get_double_value()) * prop.to_si

    def set(self, prop: Prop, value_si: float) -> None:
        if not prop.writable:
            raise PropertyError(f"JSBSim property {prop.path!r} is read-only here")
        self._node(prop).set_double_value(value_si / prop.to_si)

    def get_path(self, path: str) -> float:
        """Read by JSBSim path; refuses a path that is not declared in this module."""
        prop = BY_PATH.get(path)
        if prop is None:
            raise PropertyError(f"undeclared JSBSim property {path!r}")
        return self.get(prop)

    def set_path(self, path: str, value_si: float) -> None:
        """Write by JSBSim path; refuses a path that is not declared in this module."""
        prop = BY_PATH.get(path)
        if prop is None:
            raise PropertyError(f"undeclared JSBSim property {path!r}")
        self.set(prop, value_si)

    def reader(self, props: Iterable[Prop]) -> Callable[[], list[float]]:
        """A fast reader of several properties at once (SI), for the flight loop."""
        pairs = [(self._node(p).get_double_value, p.to_si) for p in props]

        def read() -> list[float]:
            return [get() * k for get, k in pairs]

        return read

    def raw_getter(self, prop: Prop) -> tuple[Callable[[], float], float]:
        """The property's raw reader and its ``to_si`` factor (SI = raw() · to_si), for a loop
        that applies the factor itself."""
        return self._node(prop).get_double_value, prop.to_si

    def writer(self, prop: Prop) -> Callable[[float], None]:
        """A fast writer of one property (SI), for the flight loop."""
        if not prop.writable:
            raise PropertyError(f"JSBSim property {prop.path!r} is read-only here")
        setter: Callable[[float], None] = self._node(prop).set_double_value
        k = 1.0 / prop.to_si
        if k == 1.0:
            return setter
        return lambda v: setter(v * k)
