"""What the planner needs to know about each vehicle: its airframe, turn radius, top speed.

``planning_vehicles`` checks every vehicle of a scenario can be planned at all (a speed reserve
that leaves a planning speed, a wind below its minimum airspeed) and gives one ``PlanningVehicle``
each. Each vehicle's minimum turn radius is taken at its maximum speed: the time-of-arrival
controller may fly up to that speed, so the plan must be flyable there. ``steady_wind`` is the
scenario's ``[wind]`` as the timing uses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..airframe import Airframe, vehicle_airframe
from ..errors import InfeasibleError
from ..scenario.model import Scenario, Vehicle
from .timing import SteadyWind


def planning_turn_radius_m(airframe: Airframe) -> float:
    """Minimum turn radius the planner uses: the airframe's at its maximum speed."""
    return airframe.min_turn_radius_m(airframe.max_speed_mps)


@dataclass(frozen=True)
class PlanningVehicle:
    """What the planner needs to know about one vehicle."""

    index: int
    vehicle: Vehicle
    airframe: Airframe
    turn_radius_m: float
    top_speed_mps: float  # planning top speed: maximum speed − the mission's speed reserve

    @property
    def start_course_rad(self) -> float | None:
        h = self.vehicle.heading_deg
        return None if h is None else math.radians(h) % math.tau

    def label(self, scenario: Scenario) -> str:
        where = scenario.source_path or scenario.name
        return f'{where}: vehicle[{self.index}] "{self.vehicle.id}"'


def planning_vehicles(scenario: Scenario) -> tuple[PlanningVehicle, ...]:
    out = []
    reserve = scenario.mission.speed_reserve_mps
    wind = scenario.wind.speed_mps
    for i, v in enumerate(scenario.vehicles):
        af = vehicle_airframe(scenario, v)
        f = PlanningVehicle(i, v, af, planning_turn_radius_m(af), af.max_speed_mps - reserve)
        if not 0.0 <= reserve < af.max_speed_mps - af.min_speed_mps:
            raise InfeasibleError(
                f"{f.label(scenario)}: mission.speed_reserve_mps = {reserve:g} m/s leaves no "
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
