"""What the planner needs to know about each vehicle: its airframe, turn radius, top speed.

``planning_vehicles`` checks every vehicle of a scenario can be planned at all (a speed reserve
that leaves a planning speed, a wind below its minimum airspeed) and gives one ``PlanningVehicle``
each. Each vehicle's minimum turn radius is taken at its maximum speed and downwind in the
scenario's steady wind: the time-of-arrival controller may fly up to that speed, and the plan
must be flyable there, on every course, with the turn reserve left. ``steady_wind`` is the
scenario's ``[wind]`` as the timing uses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..airframe import Airframe
from ..errors import InfeasibleError
from ..scenario.airframes import vehicle_airframe
from ..scenario.model import Scenario, Vehicle
from .timing import SteadyWind


def planning_turn_radius_m(airframe: Airframe, wind_mps: float = 0.0) -> float:
    """Minimum ground-track turn radius the planner uses: the airframe's at its maximum speed V,
    enlarged by (1 + w/V)² for a steady wind w.

    An arc is a circle over the ground; flown at airspeed V in a steady wind its air-relative
    turn rate is κ·|V_g|³ / (V_g·V_a) (``timing.air_turn_rate_rps``), largest downwind, where
    it is (V + w)² / (V·R): (1 + w/V)² times the calm-air V/R. Without the factor a tailwind
    would eat the turn reserve (10 m/s at 58 m/s: ×1.37), and a minimum-radius arc downwind would
    need the whole turn capability or more. Both the turn-rate and the bank bound scale alike.
    """
    v = airframe.max_speed_mps
    return airframe.min_turn_radius_m(v) * (1.0 + wind_mps / v) ** 2


@dataclass(frozen=True)
class PlanningVehicle:
    """What the planner needs to know about one vehicle."""

    index: int
    vehicle: Vehicle
    airframe: Airframe
    turn_radius_m: float
    top_speed_mps: float  # planning top speed: maximum speed − the mission's speed reserve
    # planning floor: minimum speed + the same reserve (at most the top speed): a vehicle that
    # must lose more time than flying this slowly loses flies loiter turns, so the time-of-arrival
    # law keeps room to slow down as well as to speed up
    floor_speed_mps: float

    @property
    def start_course_rad(self) -> float | None:
        h = self.vehicle.heading_deg
        return None if h is None else math.radians(h) % math.tau

    def label(self, scenario: Scenario) -> str:
        where = scenario.source_path or scenario.name
        return f'{where}: vehicle[{self.index}] "{self.vehicle.id}"'


def planning_vehicles(scenario: Scenario) -> tuple[PlanningVehicle, ...]:
    out = []
    wind = scenario.wind.speed_mps
    for i, v in enumerate(scenario.vehicles):
        af = vehicle_airframe(scenario, v)
        reserve = scenario.mission.speed_reserve_for(af.min_speed_mps, af.max_speed_mps)
        radius = planning_turn_radius_m(af, wind)
        top = af.max_speed_mps - reserve
        f = PlanningVehicle(i, v, af, radius, top, min(af.min_speed_mps + reserve, top))
        if not 0.0 <= reserve < af.max_speed_mps - af.min_speed_mps:
            raise InfeasibleError(
                f"{f.label(scenario)}: a speed reserve of {reserve:g} m/s leaves no "
                f"planning speed in {af.min_speed_mps:g}..{af.max_speed_mps:g} m/s"
            )
        if wind >= af.min_speed_mps:  # the controller may slow to min speed, on any course
            raise InfeasibleError(
                f"{f.label(scenario)}: the {wind:g} m/s wind is not below its minimum airspeed "
                f"{af.min_speed_mps:g} m/s: some courses cannot be flown"
            )
        out.append(f)
    return tuple(out)


def steady_wind(scenario: Scenario) -> SteadyWind:
    """The scenario's steady ``[wind]`` (turbulence aside) as the timing uses it."""
    return SteadyWind.blowing_from(
        speed_mps=scenario.wind.speed_mps, from_deg=scenario.wind.from_deg
    )
