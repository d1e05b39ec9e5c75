"""A vehicle's plan as a MAVLink mission: the items an autopilot flies, in the global frame.

``vehicle_mission`` turns one ``VehiclePlan`` into a ``VehicleMission`` (home, cruise speed and
``MissionItem`` rows, each a MAVLink ``MISSION_ITEM``: command, frame, param1..4, x/y/z); the
file formats (``qgc``) only write these rows. The mission is:

1. ``MAV_CMD_DO_CHANGE_SPEED`` (178): the planned airspeed (param1 0 = airspeed).
2. ``MAV_CMD_NAV_WAYPOINT`` (16) at the start, then at every turning-step point of the path
   (``planning.paths.turning_waypoints``: the vertices of the polygons circumscribed about the
   arcs, refined where a polygon would clip another safe circle), to the target: every leg
   between two waypoints stays out of every safe circle, so out of every SAM range.
3. The rendezvous loiter, where the plan has one: a waypoint at the loiter circle's tangent
   point on its leg, then ``MAV_CMD_NAV_LOITER_TURNS`` (18; ArduPilot) or
   ``MAV_CMD_NAV_LOITER_TIME`` (19; PX4 accepts no LOITER_TURNS in missions, so the turns' time
   at the planned speed in the steady wind) around its centre, radius signed as MAVLink wants
   (positive clockwise), leaving on the tangent towards the next waypoint (param2 1, param4 1),
   which is where the circle touches the leg again.

Altitudes are relative to home (``MAV_FRAME_GLOBAL_RELATIVE_ALT``): every item at the vehicle's
planned cruise altitude (its deconfliction layer, else the scenario's ``altitude_m``, a height
above the origin; the autopilot climbs to it at its own rate); home is the start on the ground,
at the origin's altitude (the scenario's flat terrain). Positions are the local points' latitude and
longitude (``frame.LocalFrame``). No take-off or landing: the mission starts in the air at the
start, as the simulated flight does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..geometry import Arc, Segment, Vec2
from ..plan import MissionPlan, VehiclePlan
from ..planning.paths import Zone, turning_waypoints, zones_for
from ..planning.timing import PathTimer, SteadyWind
from ..planning.vehicles import steady_wind
from ..scenario.model import Scenario

Firmware = Literal["ardupilot", "px4"]
FIRMWARES: tuple[Firmware, ...] = ("ardupilot", "px4")
MAV_AUTOPILOT = {"ardupilot": 3, "px4": 12}  # MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_PX4
MAV_TYPE_FIXED_WING = 1

MAV_FRAME_GLOBAL = 0  # altitude above mean sea level
MAV_FRAME_MISSION = 2  # not a position: DO commands
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3  # altitude above home

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_TURNS = 18
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_DO_CHANGE_SPEED = 178
NAV_COMMANDS = (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_TURNS, MAV_CMD_NAV_LOITER_TIME)

_FULL_TURN_TOL = 1e-9  # an arc of n·2π (to this relative tolerance) is a loiter


@dataclass(frozen=True)
class MissionItem:
    """One MAVLink mission item (``MISSION_ITEM``): param1..4, then x = latitude, y = longitude,
    z = altitude in ``frame`` (0 for DO commands). NaN means "unset" (QGC writes it as null)."""

    command: int
    frame: int
    param1: float
    param2: float
    param3: float
    param4: float
    lat_deg: float
    lon_deg: float
    alt_m: float

    @property
    def params(self) -> tuple[float, float, float, float, float, float, float]:
        return (
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            self.lat_deg,
            self.lon_deg,
            self.alt_m,
        )


@dataclass(frozen=True)
class VehicleMission:
    """One vehicle's mission: home (start, on the ground), the planned airspeed, the items."""

    vehicle_id: str
    firmware: Firmware
    home_lat_deg: float
    home_lon_deg: float
    home_amsl_m: float
    cruise_mps: float
    items: tuple[MissionItem, ...]
    alt_rel_m: float  # the height above home of every item (the planned cruise altitude)


def is_loiter(seg: Segment) -> bool:
    """A loiter arc of the rendezvous: whole turns (the planner's arcs turn less than one)."""
    return isinstance(seg, Arc) and seg.sweep_rad >= math.tau * (1.0 - _FULL_TURN_TOL)


@dataclass(frozen=True)
class _Loiter:
    arc: Arc
    time_s: float  # at the planned airspeed in the steady wind


def _route(
    vplan: VehiclePlan, step_rad: float, zones: Sequence[Zone], wind: SteadyWind
) -> list[Vec2 | _Loiter]:
    """The waypoints in order, with each loiter arc in its place (after its tangent point)."""
    out: list[Vec2 | _Loiter] = []
    run: list[Segment] = []

    def close_run() -> None:
        if run:
            pts = turning_waypoints(run, step_rad, clear_of=zones)
            out.extend(pts[1:] if out else pts)  # a run after a loiter starts on its tangent point
            run.clear()

    for seg in vplan.segments:
        if is_loiter(seg):
            assert isinstance(seg, Arc)
            close_run()
            if not out:
                out.append(seg.start_m)
            t = PathTimer.of((seg,), wind).time_s(vplan.speed_mps)
            out.append(_Loiter(seg, t))
        else:
            run.append(seg)
    close_run()
    return out


def vehicle_mission(
    scenario: Scenario, plan: MissionPlan, vehicle_id: str, firmware: Firmware
) -> VehicleMission:
    """The mission of one vehicle of ``plan`` (see the module docstring)."""
    vplan = plan.vehicle(vehicle_id)
    vehicle = scenario.vehicle(vehicle_id)
    frame = scenario.origin.local_frame()
    zones = zones_for(scenario.sams, scenario.planner.safety_margin)
    step = math.radians(scenario.planner.turn_step_deg)
    route = _route(vplan, step, zones, steady_wind(scenario))
    points = [p.arc.center_m if isinstance(p, _Loiter) else p for p in route]
    latlon = frame.lat_lon(np.array(points, dtype=np.float64))
    alt = vplan.altitude.cruise_m if vplan.altitude is not None else vehicle.altitude_m
    items = [
        MissionItem(MAV_CMD_DO_CHANGE_SPEED, MAV_FRAME_MISSION, 0.0, vplan.speed_mps, -1.0, 0.0,
                    0.0, 0.0, 0.0)
    ]  # fmt: skip
    rel = MAV_FRAME_GLOBAL_RELATIVE_ALT
    for p, (lat, lon) in zip(route, latlon.tolist(), strict=True):
        if isinstance(p, _Loiter):
            radius = p.arc.radius_m if p.arc.turn == "right" else -p.arc.radius_m  # + clockwise
            if firmware == "ardupilot":
                turns = round(p.arc.sweep_rad / math.tau)
                items.append(
                    MissionItem(MAV_CMD_NAV_LOITER_TURNS, rel, turns, 1.0, radius, 1.0, lat, lon,
                                alt)
                )  # fmt: skip
            else:
                items.append(
                    MissionItem(MAV_CMD_NAV_LOITER_TIME, rel, p.time_s, 1.0, radius, 1.0, lat, lon,
                                alt)
                )  # fmt: skip
        else:
            items.append(MissionItem(MAV_CMD_NAV_WAYPOINT, rel, 0.0, 0.0, 0.0, math.nan, lat, lon,
                                     alt))  # fmt: skip
    home_lat, home_lon = (float(x) for x in frame.lat_lon(np.array([vplan.start_m]))[0])
    return VehicleMission(
        vehicle_id=vehicle_id,
        firmware=firmware,
        home_lat_deg=home_lat,
        home_lon_deg=home_lon,
        home_amsl_m=scenario.origin.alt_m,
        cruise_mps=vplan.speed_mps,
        items=tuple(items),
        alt_rel_m=alt,
    )


def missions(
    scenario: Scenario, plan: MissionPlan, firmware: Firmware
) -> tuple[VehicleMission, ...]:
    """Every planned vehicle's mission, in plan order."""
    return tuple(vehicle_mission(scenario, plan, v.vehicle_id, firmware) for v in plan.vehicles)
