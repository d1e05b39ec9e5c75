"""Every JSBSim property flightcheck touches, and the one door they are read and written through.

JSBSim creates a new property silently when a misspelt name is written, so nothing here writes a
name that is not (a) declared below and (b) present in the loaded model's property tree
(``FGPropertyManager.hasNode``). Values cross this door in SI units (metres, m/s, radians); feet,
knots and JSBSim's own degrees stay on the far side. Reads and writes go through cached property
nodes (``get_double_value`` / ``set_double_value``), the cheapest path the jsbsim API offers.

Per-engine properties are declared for engines 0…``MAX_ENGINES − 1`` (``engine_prop``), per-tank
ones for tanks 0…``MAX_TANKS − 1`` (``tank_prop``); a model's battery, where it has one, is
``systems/battery/…`` (ours: the Aerosonde's, aircraft/aerosonde). A card
may declare more names (its start-up ``[setup]``): ``declared`` makes them, ``Properties`` takes
them as ``extra`` and checks them against the model like every other name. JSBSim's console
output — the load warnings and the trim's per-axis report — is captured (``captured_output``),
never printed: ``TrimFailed`` carries the trim's diagnosis in one line (``trim_diagnosis``).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import math
import os
import re
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, cast

FT_M = 0.3048  # metres per foot (exact)
KT_MPS = 1852.0 / 3600.0  # metres per second per knot (exact)
DEG_RAD = math.pi / 180.0
LBF_N = 4.4482216152605  # newtons per pound-force (exact)
SLUG_KG = LBF_N / FT_M  # kilograms per slug
FT2_M2 = FT_M * FT_M
PSF_PA = LBF_N / FT2_M2  # pascals per pound-force per square foot
LBFFT_NM = LBF_N * FT_M  # newton-metres per pound-force-foot
LB_KG = 0.45359237  # kilograms per pound (mass, exact)
GAL_M3 = 3.785411784e-3  # cubic metres per US gallon (exact)
MAX_ENGINES = 8  # per-engine properties are declared for engines 0 … MAX_ENGINES − 1
MAX_TANKS = 8  # per-tank properties are declared for tanks 0 … MAX_TANKS − 1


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


TRIM_LONGITUDINAL = 0  # JSBSim trim modes (FGTrim::TrimMode): alpha, throttle, pitch trim only
TRIM_FULL = 1  # … and roll angle, ailerons, rudder (β held at 0)
TRIM_TURN = 5  # … a steady turn at the initial bank: sideslip, ailerons, rudder


def _flush_c_stdio() -> None:
    """Flush C's stdio buffers (std::cout writes through them when stdout is not a terminal)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


class CapturedOutput:
    """What JSBSim printed inside a ``captured_output`` block (``text`` once it has closed)."""

    text: str = ""

    @property
    def lines(self) -> tuple[str, ...]:
        return tuple(line.rstrip() for line in self.text.splitlines() if line.strip())


def _collecting_logger(parts: list[str]) -> Any:
    """A JSBSim logger (jsbsim ≥ 1.3 routes its log records through one) that keeps the text."""
    import jsbsim

    class Collect(jsbsim.FGLogger):
        def set_level(self, level: Any) -> None:
            pass

        def file_location(self, filename: str, line: int) -> None:
            parts.append(f"In file {filename}: line {line}\n")

        def message(self, message: str) -> None:
            parts.append(message)

        def format(self, format: Any) -> None:
            pass

        def flush(self) -> None:
            pass

    return Collect()


@contextlib.contextmanager
def captured_output() -> Iterator[CapturedOutput]:
    """Keep everything JSBSim prints for the duration: its log records (through a collecting
    logger) and what it writes straight to std::cout or std::cerr (file descriptors 1 and 2 sent
    to a temporary file; C's buffers flushed before they are put back). Nothing of it reaches
    the terminal or a verdict table."""
    import jsbsim

    out = CapturedOutput()
    parts: list[str] = []
    previous = jsbsim.get_logger()
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    with tempfile.TemporaryFile() as tmp:
        try:
            jsbsim.set_logger(_collecting_logger(parts))
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            yield out
        finally:
            _flush_c_stdio()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            jsbsim.set_logger(previous)
            tmp.seek(0)
            out.text = "".join(parts) + tmp.read().decode("utf-8", errors="replace")


_NOT_TRIMMABLE = re.compile(r"Sorry, (\w+) doesn't appear to be trimmable")
_AXIS_LINE = re.compile(
    r"^\s*(.+?)\s*:\s*(\S+)\s+(\w+)\s*:\s*(\S+)\s+Tolerance:.*\b(Passed|Failed)"
)


def trim_diagnosis(text: str) -> str:
    """One line from JSBSim's trim report: the axis it gave up on and the axes that failed.

    E.g. ``udot doesn't appear to be trimmable; failed: wdot (Angle of Attack 1.6),
    udot (Throttle 0.5)``. JSBSim prints "Sorry, <axis> doesn't appear to be trimmable" when an
    axis cannot be brought to zero within its control's range, then a line per axis with the
    control's last value and the state's residual; without either, the iteration limit ran out.
    """
    given_up = _NOT_TRIMMABLE.findall(text)
    failed = []
    for line in text.splitlines():
        m = _AXIS_LINE.match(line)
        if m and m.group(5) == "Failed":
            failed.append(f"{m.group(3)} ({m.group(1)} {m.group(2)})")
    parts = [f"{axis} doesn't appear to be trimmable" for axis in dict.fromkeys(given_up)]
    if failed:
        parts.append("failed: " + ", ".join(failed))
    return "; ".join(parts) if parts else "no convergence within the iteration limit"


@dataclass(frozen=True)
class Prop:
    """A JSBSim property: its path and the factor that turns its raw value into SI."""

    path: str
    to_si: float = 1.0  # SI = raw · to_si
    writable: bool = False
    optional: bool = False  # not every model has it (the flight loop never needs it)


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

IC_ALPHA_RAD = Prop("ic/alpha-rad", 1.0, True)  # for probing a model's aerodynamics
IC_BETA_RAD = Prop("ic/beta-rad", 1.0, True)
IC_P_RPS = Prop("ic/p-rad_sec", 1.0, True)
IC_Q_RPS = Prop("ic/q-rad_sec", 1.0, True)
IC_R_RPS = Prop("ic/r-rad_sec", 1.0, True)

# --- simulation and trim ---
TRIM_COMPLETED = Prop("simulation/trim-completed", 1.0)
SIM_RANDOM_SEED = Prop("simulation/randomseed", 1.0, True)
ATMOS_RANDOM_SEED = Prop("atmosphere/randomseed", 1.0, True)

# --- propulsion and start-up ---
SET_RUNNING = Prop("propulsion/set-running", 1.0, True)  # -1: every engine
ENGINE_RUNNING = Prop("propulsion/engine/set-running", 1.0)
STARTER_CMD = Prop("propulsion/starter_cmd", 1.0, True, optional=True)  # piston and turbine
MAGNETO_CMD = Prop("propulsion/magneto_cmd", 1.0, True, optional=True)  # piston: 3 = both
CUTOFF_CMD = Prop("propulsion/cutoff_cmd", 1.0, True, optional=True)  # turbine: 0 = fuel on
GEAR_CMD = Prop("gear/gear-cmd-norm", 1.0, True, optional=True)  # 0 up, 1 down
GEAR_POS = Prop("gear/gear-pos-norm", 1.0, optional=True)
GEAR_UNIT0_POS = Prop("gear/unit/pos-norm", 1.0, optional=True)  # only a retractable gear has it
FLAP_CMD = Prop("fcs/flap-cmd-norm", 1.0, True, optional=True)
FLAP_POS = Prop("fcs/flap-pos-norm", 1.0, optional=True)

# --- controls (normalised, dimensionless) ---
AILERON_CMD = Prop("fcs/aileron-cmd-norm", 1.0, True)  # + rolls right
ELEVATOR_CMD = Prop("fcs/elevator-cmd-norm", 1.0, True)  # + pitches nose down
RUDDER_CMD = Prop("fcs/rudder-cmd-norm", 1.0, True)  # + yaws nose left, β +
THROTTLE_CMD = Prop("fcs/throttle-cmd-norm", 1.0, True)
MIXTURE_CMD = Prop("fcs/mixture-cmd-norm", 1.0, True)
PITCH_TRIM_CMD = Prop("fcs/pitch-trim-cmd-norm", 1.0, True)

# --- surfaces (what the commands above move to; a model's FCS decides the scale) ---
AILERON_POS_RAD = Prop("fcs/left-aileron-pos-rad", 1.0, optional=True)
ELEVATOR_POS_RAD = Prop("fcs/elevator-pos-rad", 1.0, optional=True)
RUDDER_POS_RAD = Prop("fcs/rudder-pos-rad", 1.0, optional=True)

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
ALPHADOT_RPS = Prop("aero/alphadot-rad_sec")
BETADOT_RPS = Prop("aero/betadot-rad_sec")
NZ_PILOT = Prop("accelerations/n-pilot-z-norm")  # −1 in level flight (z axis points down)
WOW = Prop("gear/wow")  # weight on wheels: ground contact
UDOT_MPS2 = Prop("accelerations/udot-ft_sec2", FT_M)  # body-axis accelerations
WDOT_MPS2 = Prop("accelerations/wdot-ft_sec2", FT_M)
QDOT_RPS2 = Prop("accelerations/qdot-rad_sec2")
PDOT_RPS2 = Prop("accelerations/pdot-rad_sec2")
RDOT_RPS2 = Prop("accelerations/rdot-rad_sec2")

# --- the model (read only): mass, geometry, its own alpha limits ---
MASS_KG = Prop("inertia/mass-slugs", SLUG_KG)
WINGSPAN_M = Prop("metrics/bw-ft", FT_M)
WING_AREA_M2 = Prop("metrics/Sw-sqft", FT2_M2)
CHORD_M = Prop("metrics/cbarw-ft", FT_M)
ALPHA_MAX_RAD = Prop("aero/alpha-max-rad")  # 0 when the model declares no <alphalimits>
ALPHA_MIN_RAD = Prop("aero/alpha-min-rad")

# --- forces and moments (N, N·m); aero forces in body axes, lift/drag in wind axes ---
QBAR_PA = Prop("aero/qbar-psf", PSF_PA)
DRAG_N = Prop("forces/fwx-aero-lbs", LBF_N)  # wind axes: drag, + aft
LIFT_N = Prop("forces/fwz-aero-lbs", LBF_N)  # wind axes: lift, + up
AERO_X_N = Prop("forces/fbx-aero-lbs", LBF_N)  # body axes, x forward
AERO_Y_N = Prop("forces/fby-aero-lbs", LBF_N)
AERO_Z_N = Prop("forces/fbz-aero-lbs", LBF_N)
AERO_L_NM = Prop("moments/l-aero-lbsft", LBFFT_NM)  # about the CG, body axes
AERO_M_NM = Prop("moments/m-aero-lbsft", LBFFT_NM)
AERO_N_NM = Prop("moments/n-aero-lbsft", LBFFT_NM)
PROP_X_N = Prop("forces/fbx-prop-lbs", LBF_N)  # engines' thrust along body x
EXTERNAL_X_N = Prop("forces/fbx-external-lbs", LBF_N)  # external forces (a modelled motor)

# --- a battery: what a flight has left (flight/fuel.py; the tanks are per-tank properties) ---
# a model's battery (systems/battery/…, ours: the Aerosonde's); the energy used is writable so
# that a card's start-up may fly a battery that is not full
BATTERY_USABLE_J = Prop("systems/battery/usable-energy-j", optional=True)
BATTERY_USED_J = Prop("systems/battery/energy-used-j", 1.0, True, optional=True)
BATTERY_LEFT_J = Prop("systems/battery/energy-left-j", optional=True)  # ≤ 0: empty
BATTERY_POWER_W = Prop("systems/battery/power-w", optional=True)


# --- per engine: engine_prop(name, i); engine 0's paths carry no index (the same nodes) ---
_ENGINE_PATHS: dict[str, tuple[str, float, bool]] = {
    "throttle": ("fcs/throttle-cmd-norm", 1.0, True),
    "throttle_pos": ("fcs/throttle-pos-norm", 1.0, False),
    "mixture": ("fcs/mixture-cmd-norm", 1.0, True),
    "propeller": ("fcs/advance-cmd-norm", 1.0, True),  # pitch or rpm lever, 1 = fine/max rpm
    "running": ("propulsion/engine/set-running", 1.0, False),
    "thrust": ("propulsion/engine/thrust-lbs", LBF_N, False),
    "power": ("propulsion/engine/power-hp", 1.0, False),  # shaft power (hp): propeller engines
    "rpm": ("propulsion/engine/engine-rpm", 1.0, False),  # piston and electric
    "map": ("propulsion/engine/map-inhg", 1.0, False),  # piston: manifold pressure
    "n1": ("propulsion/engine/n1", 1.0, False),  # turbine, turboprop
    "n2": ("propulsion/engine/n2", 1.0, False),  # turbine
    "aug_thrust": ("propulsion/engine/AugThrust", 1.0, False),  # turbine with afterburner
    "blade_angle": ("propulsion/engine/blade-angle", 1.0, False),  # propeller
    "constant_speed": ("propulsion/engine/constant-speed-mode", 1.0, False),
    "fuel_flow": ("propulsion/engine/fuel-flow-rate-pps", LB_KG, False),  # kg/s
}
# per tank: tank_prop(name, i); tank 0's paths carry no index. The contents are writable so that
# a card's start-up may fly a model with less fuel than it loads.
_TANK_PATHS: dict[str, tuple[str, float, bool]] = {
    "contents": ("propulsion/tank/contents-lbs", LB_KG, True),  # kg
    "unusable": ("propulsion/tank/unusable-volume-gal", GAL_M3, False),  # m³
    "density": ("propulsion/tank/density-lbs_per_gal", LB_KG / GAL_M3, False),  # kg/m³
    "priority": ("propulsion/tank/priority", 1.0, False),  # 0: not selected, 1 first, …
}


def _indexed(path: str, i: int) -> str:
    if i == 0:
        return path
    for group in ("propulsion/engine/", "propulsion/tank/"):
        if path.startswith(group):
            return f"{group[:-1]}[{i}]/" + path[len(group) :]
    return f"{path}[{i}]"


_ENGINE_PROPS: dict[tuple[str, int], Prop] = {
    (name, i): Prop(_indexed(path, i), k, w, optional=True)
    for name, (path, k, w) in _ENGINE_PATHS.items()
    for i in range(MAX_ENGINES)
}


_TANK_PROPS: dict[tuple[str, int], Prop] = {
    (name, i): Prop(_indexed(path, i), k, w, optional=True)
    for name, (path, k, w) in _TANK_PATHS.items()
    for i in range(MAX_TANKS)
}


def engine_prop(name: str, i: int) -> Prop:
    """Engine ``i``'s property ``name`` (``throttle``, ``mixture``, ``running``, ``thrust``, …)."""
    try:
        return BY_PATH[_ENGINE_PROPS[(name, i)].path]  # engine 0: the module's own record
    except KeyError:
        raise PropertyError(f"no declared engine property {name!r} for engine {i}") from None


def tank_prop(name: str, i: int) -> Prop:
    """Tank ``i``'s property ``name`` (``contents``, ``unusable``, ``density``, ``priority``)."""
    try:
        return BY_PATH[_TANK_PROPS[(name, i)].path]
    except KeyError:
        raise PropertyError(f"no declared tank property {name!r} for tank {i}") from None


ALL: tuple[Prop, ...] = tuple(v for v in dict(globals()).values() if isinstance(v, Prop))
ALL += tuple(p for p in _ENGINE_PROPS.values() if p.path not in {q.path for q in ALL})
ALL += tuple(p for p in _TANK_PROPS.values())
BY_PATH: dict[str, Prop] = {p.path: p for p in ALL}

_PATH_CHARS = re.compile(r"^/?[A-Za-z0-9_\-]+(\[[0-9]+\])?(/[A-Za-z0-9_\-]+(\[[0-9]+\])?)*$")


def declared(path: str) -> Prop:
    """A writable property a card declares (its start-up), for ``Properties(extra=…)``.

    A name this module declares comes back as declared here (one name, one record); anything
    else must look like a JSBSim path. Whether the model has it is checked on first use.
    """
    known = BY_PATH.get(path)
    if known is not None:
        if not known.writable:
            raise PropertyError(f"JSBSim property {path!r} is read-only here")
        return known
    if not _PATH_CHARS.match(path):
        raise PropertyError(f"{path!r} is not a JSBSim property path")
    return Prop(path, 1.0, True, optional=True)


class Properties:
    """Checked, cached access to one FDM's properties, in SI units.

    ``extra`` are the properties a card declares (``declared``): accepted like this module's
    own, and checked against the model the same way.
    """

    def __init__(self, fdm: Any, extra: Iterable[Prop] = ()) -> None:
        self._fdm = fdm
        self._pm = fdm.get_property_manager()
        self._nodes: dict[str, Any] = {}
        self._extra: dict[str, Prop] = {p.path: p for p in extra}

    def _known(self, path: str) -> Prop | None:
        return BY_PATH.get(path) or self._extra.get(path)

    def _node(self, prop: Prop) -> Any:
        node = self._nodes.get(prop.path)
        if node is None:
            if self._known(prop.path) != prop:
                raise PropertyError(f"undeclared JSBSim property {prop.path!r}")
            if not self._pm.hasNode(prop.path):
                raise PropertyError(f"the model has no property {prop.path!r}")
            node = self._pm.get_node(prop.path)
            self._nodes[prop.path] = node
        return node

    def trim(self, mode: int) -> None:
        """Run JSBSim's trim (``TRIM_FULL``, ``TRIM_TURN``, ...); raises ``TrimFailed``.

        Through ``FGFDMExec.do_trim``, not the ``simulation/do_simple_trim`` property: a trim
        failure raised inside a property write is not translated and aborts the process.
        JSBSim's trim report is printed only at debug level 1, so the level is raised for the
        call and the console output captured: a failure carries JSBSim's own diagnosis
        (``trim_diagnosis``), not just "Trim Failed".
        """
        import jsbsim

        base = jsbsim.FGJSBBase()
        level = cast("int", base.debug_lvl)  # jsbsim's stub types the getter as None
        with captured_output() as out:
            base.debug_lvl = 1
            try:
                self._fdm.do_trim(mode)
                failed = False
            except RuntimeError:  # jsbsim's TrimFailureError ("Trim Failed")
                failed = True
            finally:
                base.debug_lvl = level
        if failed:
            raise TrimFailed(trim_diagnosis(out.text))

    def has(self, prop: Prop) -> bool:
        """Whether the loaded model has this (declared) property."""
        return self._known(prop.path) is not None and bool(self._pm.hasNode(prop.path))

    def get(self, prop: Prop) -> float:
        return float(self._node(prop).get_double_value()) * prop.to_si

    def set(self, prop: Prop, value_si: float) -> None:
        if not prop.writable:
            raise PropertyError(f"JSBSim property {prop.path!r} is read-only here")
        self._node(prop).set_double_value(value_si / prop.to_si)

    def get_path(self, path: str) -> float:
        """Read by JSBSim path; refuses a path that is not declared (here or by the card)."""
        prop = self._known(path)
        if prop is None:
            raise PropertyError(f"undeclared JSBSim property {path!r}")
        return self.get(prop)

    def set_path(self, path: str, value_si: float) -> None:
        """Write by JSBSim path; refuses a path that is not declared (here or by the card)."""
        prop = self._known(path)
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

    def raw_reader(self, props: Sequence[Prop]) -> Callable[[], Iterator[float]]:
        """A reader of several properties' raw values at once (SI = raw · ``to_si``, applied by
        the caller), for the flight loop: the nodes' own reader mapped over them, no Python
        frame per property."""
        nodes = [self._node(p) for p in props]
        return functools.partial(map, type(nodes[0]).get_double_value, nodes)

    def writer(self, prop: Prop) -> Callable[[float], None]:
        """A fast writer of one property (SI), for the flight loop."""
        if not prop.writable:
            raise PropertyError(f"JSBSim property {prop.path!r} is read-only here")
        setter: Callable[[float], None] = self._node(prop).set_double_value
        k = 1.0 / prop.to_si
        if k == 1.0:
            return setter
        return lambda v: setter(v * k)
