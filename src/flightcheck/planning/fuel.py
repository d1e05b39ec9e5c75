"""The fuel a plan needs: each vehicle's path at its planned airspeed and altitude against the
usable fuel (or battery energy) its card says it starts with, less the mission's reserve.

``path_use`` integrates the card's use per second (``Endurance.use_per_s``) along a path as it is
timed (``timing``): each straight leg for its wind-aware time, level; each arc — a planned turn
or a loiter circle — piece by piece (``timing.arc_time_left_s``) at the bank of the coordinated
turn that bends the ground track there (``timing.air_turn_rate_rps``: tan φ = χ̇ₐ·V/g, in calm
air V²/(g·r)). What it leaves out — the climb to a deconfliction layer, the time-of-arrival
law's speed changes, turbulence, the fall of the mass as the fuel burns (which lowers the use) —
is what ``[mission] fuel_reserve_share`` of the usable store is kept for (docs/airframes.md).

``fuel_use`` is one vehicle's ``FuelUse``; ``check_fuel`` refuses a plan whose vehicle would not
keep the reserve (``InfeasibleError``: one line naming the vehicle, what it needs and what it
has). ``rendezvous_time_for_fuel`` is the rendezvous's way out: a vehicle that would not keep
the reserve at its planning top speed flies the fastest airspeed at which it does
(``fuel_speed_mps``), and the common arrival time becomes its flight time there. A card without
``[endurance]`` is not checked.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..airframe import G_MPS2
from ..endurance import Endurance
from ..errors import InfeasibleError
from ..geometry import Arc, Line, Segment
from ..plan import VehiclePlan
from ..scenario.model import Scenario
from .timing import PathTimer, SteadyWind, air_turn_rate_rps, arc_time_left_s, groundspeed_mps
from .vehicles import PlanningVehicle, steady_wind

SPEED_SCAN_STEPS = 40  # the fastest airspeed that keeps the reserve is bracketed on this grid
MAX_BANK_RAD = math.radians(85.0)  # a use at a steeper bank is not extrapolated further
EDGE_SHARE = 1e-6  # of the usable store: what the fastest speed keeping the reserve keeps more


def _arc_use(
    arc: Arc, airspeed_mps: float, alt_m: float, wind: SteadyWind, endurance: Endurance
) -> float:
    if wind.calm:
        bank = min(math.atan(airspeed_mps**2 / (G_MPS2 * arc.radius_m)), MAX_BANK_RAD)
        return endurance.use_per_s(airspeed_mps, alt_m, bank) * arc.length_m / airspeed_mps
    left = arc_time_left_s(arc, airspeed_mps=airspeed_mps, wind=wind)
    n = left.shape[0] - 1
    total = 0.0
    for k in range(n):
        s_mid = arc.length_m * (k + 0.5) / n
        rate = air_turn_rate_rps(
            course_rad=arc.course_at(s_mid),
            curvature_1pm=1.0 / arc.radius_m,
            airspeed_mps=airspeed_mps,
            wind=wind,
        )
        bank = min(math.atan(abs(rate) * airspeed_mps / G_MPS2), MAX_BANK_RAD)
        total += endurance.use_per_s(airspeed_mps, alt_m, bank) * float(left[k] - left[k + 1])
    return total


def path_use(
    segments: Sequence[Segment],
    *,
    airspeed_mps: float,
    alt_m: float,
    wind: SteadyWind,
    endurance: Endurance,
) -> float:
    """Fuel (kg) or energy (J) to fly ``segments`` at ``airspeed_mps`` and ``alt_m`` (MSL)."""
    level = endurance.use_per_s(airspeed_mps, alt_m)
    total = 0.0
    for seg in segments:
        if seg.length_m <= 0.0:
            continue
        if isinstance(seg, Line):
            gs = groundspeed_mps(airspeed_mps=airspeed_mps, course_rad=seg.course_rad, wind=wind)
            total += level * seg.length_m / gs
        else:
            assert isinstance(seg, Arc)
            total += _arc_use(seg, airspeed_mps, alt_m, wind, endurance)
    return total


@dataclass(frozen=True)
class FuelUse:
    """What one vehicle's path needs (kg of fuel or J) against what its card says it has."""

    endurance: Endurance
    path: float  # used along the path at the planned speed and altitude
    reserve_share: float  # of the usable store, kept in reserve

    @property
    def reserve(self) -> float:
        return self.reserve_share * self.endurance.usable

    @property
    def needed(self) -> float:
        """The path's use plus the reserve."""
        return self.path + self.reserve

    @property
    def fits(self) -> bool:
        return self.needed <= self.endurance.usable

    def describe(self) -> str:
        """E.g. ``needs 1702 kg of fuel (1431 for the path + 271 in reserve, 20 %), has 1353``."""
        e = self.endurance
        what = "fuel" if e.kind == "fuel" else "battery"
        # whole units, unless they would show a shortfall as the amount it has
        d = 0 if round(e.shown(self.needed)) != round(e.shown(e.usable)) else 1
        return (
            f"needs {e.shown(self.needed):.{d}f} {e.unit} of {what} ({e.shown(self.path):.{d}f}"
            f" for the path + {e.shown(self.reserve):.{d}f} in reserve, "
            f"{self.reserve_share:.0%}), has {e.shown(e.usable):.{d}f} {e.unit}"
        )


def plan_alt_msl_m(scenario: Scenario, vp: VehiclePlan) -> float:
    """The altitude above sea level the vehicle's plan cruises at (its layer, else the
    scenario's altitude): what the card's table is looked up at."""
    height = vp.altitude.cruise_m if vp.altitude else scenario.vehicle(vp.vehicle_id).altitude_m
    return scenario.origin.alt_m + height


def fuel_use(scenario: Scenario, flyer: PlanningVehicle, vp: VehiclePlan) -> FuelUse | None:
    """The vehicle's use along its plan, or None when its card has no ``[endurance]``."""
    endurance = flyer.airframe.endurance
    if endurance is None:
        return None
    used = path_use(
        vp.segments,
        airspeed_mps=vp.speed_mps,
        alt_m=plan_alt_msl_m(scenario, vp),
        wind=steady_wind(scenario),
        endurance=endurance,
    )
    return FuelUse(endurance, used, scenario.mission.fuel_reserve_for())


def _refusal(
    scenario: Scenario, flyer: PlanningVehicle, vp: VehiclePlan, use: FuelUse, why: str = ""
) -> str:
    alt = plan_alt_msl_m(scenario, vp) - scenario.origin.alt_m
    return (
        f"{flyer.label(scenario)} ({flyer.airframe.name}): not enough "
        f"{'fuel' if use.endurance.kind == 'fuel' else 'battery'} for its "
        f"{vp.length_m / 1000:.0f} km path at {vp.speed_mps:.1f} m/s"
        f"{f' ({why})' if why else ''} and {alt:.0f} m: {use.describe()}"
    )


def check_fuel(
    scenario: Scenario, flyers: Sequence[PlanningVehicle], plans: Sequence[VehiclePlan]
) -> None:
    """Refuse a plan any vehicle of which would not keep its reserve (one line, exit 2)."""
    by_id = {f.vehicle.id: f for f in flyers}
    for vp in plans:
        flyer = by_id[vp.vehicle_id]
        use = fuel_use(scenario, flyer, vp)
        if use is not None and not use.fits:
            raise InfeasibleError(_refusal(scenario, flyer, vp, use))


def fuel_speed_mps(
    segments: Sequence[Segment],
    flyer: PlanningVehicle,
    *,
    alt_m: float,
    wind: SteadyWind,
    reserve_share: float,
) -> float | None:
    """The fastest airspeed in the planning speeds at which the path keeps the reserve (None
    when none does). The use along a path falls and then rises with airspeed (least at the best-
    range speed), so the grid is scanned from the top down and the edge refined (``brentq``)."""
    endurance = flyer.airframe.endurance
    assert endurance is not None
    # the edge, less a millionth of the store: the speed the timing solves back from the
    # rendezvous time differs from this one in its last digits
    allowed = (1.0 - reserve_share - EDGE_SHARE) * endurance.usable

    def spare(v: float) -> float:
        use = path_use(segments, airspeed_mps=v, alt_m=alt_m, wind=wind, endurance=endurance)
        return allowed - use

    lo, top = flyer.floor_speed_mps, flyer.top_speed_mps
    grid = np.linspace(top, lo, SPEED_SCAN_STEPS + 1)
    prev = top
    for v in (float(x) for x in grid):
        if spare(v) >= 0.0:
            if v == top:
                return top
            return float(brentq(spare, v, prev, xtol=1e-9, rtol=1e-12))
        prev = v
    return None


def rendezvous_time_for_fuel(
    scenario: Scenario,
    flyers: Sequence[PlanningVehicle],
    paths: Sequence[Sequence[Segment]],
    rendezvous_s: float,
) -> tuple[float, dict[str, str]]:
    """The common arrival time every vehicle's fuel allows — ``rendezvous_s`` unless a vehicle
    would not keep its reserve at its planning top speed — and, per vehicle that set it, why.

    Such a vehicle flies the fastest airspeed at which it does (``fuel_speed_mps``); the
    rendezvous becomes the latest of their flight times there. One that keeps it at no planning
    speed is refused (``InfeasibleError``, its use at its planning floor).
    """
    wind = steady_wind(scenario)
    share = scenario.mission.fuel_reserve_for()
    later = rendezvous_s
    slowed: dict[str, tuple[float, float]] = {}
    for f, segments in zip(flyers, paths, strict=True):
        if f.airframe.endurance is None:
            continue
        alt = scenario.origin.alt_m + f.vehicle.altitude_m
        timer = PathTimer.of(segments, wind)
        vp = _trial_plan(f, segments, f.top_speed_mps, timer.time_s(f.top_speed_mps))
        use = fuel_use(scenario, f, vp)
        if use is None or use.fits:
            continue
        v = fuel_speed_mps(segments, f, alt_m=alt, wind=wind, reserve_share=share)
        if v is None:
            best = _least_use_plan(scenario, f, segments, timer)
            least = fuel_use(scenario, f, best)
            assert least is not None
            raise InfeasibleError(
                _refusal(scenario, f, best, least, "its least use of its planning speeds")
            )
        slowed[f.vehicle.id] = (v, timer.time_s(v))
        later = max(later, timer.time_s(v))
    notes = {
        vid: (
            f"flies {v:.1f} m/s, not its planning top speed, to keep its fuel reserve "
            f"({share:.0%}): the rendezvous is at {later:.1f} s, not {rendezvous_s:.1f} s"
        )
        for vid, (v, t) in slowed.items()
        if t == later
    }
    return later, notes


def _least_use_plan(
    scenario: Scenario, flyer: PlanningVehicle, segments: Sequence[Segment], timer: PathTimer
) -> VehiclePlan:
    """The plan of ``segments`` at the planning speed (on the scan's grid) that uses least."""
    endurance = flyer.airframe.endurance
    assert endurance is not None
    alt, wind = scenario.origin.alt_m + flyer.vehicle.altitude_m, steady_wind(scenario)
    grid = np.linspace(flyer.top_speed_mps, flyer.floor_speed_mps, SPEED_SCAN_STEPS + 1)
    best = min(
        (float(v) for v in grid),
        key=lambda v: path_use(segments, airspeed_mps=v, alt_m=alt, wind=wind, endurance=endurance),
    )
    return _trial_plan(flyer, segments, best, timer.time_s(best))


def _trial_plan(
    flyer: PlanningVehicle, segments: Sequence[Segment], speed_mps: float, eta_s: float
) -> VehiclePlan:
    """A bare plan of ``segments`` at ``speed_mps`` (only what ``fuel_use`` reads)."""
    return VehiclePlan(
        vehicle_id=flyer.vehicle.id,
        target_id="",
        segments=tuple(segments),
        waypoints_m=(),
        threat=0.0,
        cost=0.0,
        speed_mps=speed_mps,
        eta_s=eta_s,
    )
