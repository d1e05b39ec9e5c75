"""Plan records: what the planner and mission layer hand to the flight, and their JSON form.

``VehiclePlan`` is one vehicle's path (segments and turning-step waypoints) with its length,
threat, cost, speed and ETA; ``MissionPlan`` gathers them with the common arrival time.
``plan_to_dict`` / ``plan_from_dict`` are the ``flightcheck.plan/1`` JSON format, exact both ways
(the MCAP log attaches it and ``review`` reads it back).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .geometry import Arc, Line, Segment, Vec2

PLAN_FORMAT = "flightcheck.plan/1"


@dataclass(frozen=True)
class VehiclePlan:
    vehicle_id: str
    target_id: str
    segments: tuple[Segment, ...]
    waypoints_m: tuple[Vec2, ...]  # turning-step waypoints (circumscribed polygon), start..target
    threat: float  # J_threat, metres flown "as if detected" (see docs/model.md)
    cost: float  # k·threat + (1−k)·length_m
    speed_mps: float  # planned airspeed
    eta_s: float  # planned arrival time from the start of the flight
    loiter_m: float = 0.0  # path length added by loiter turns for the rendezvous

    @property
    def length_m(self) -> float:
        return math.fsum(s.length_m for s in self.segments)

    @property
    def start_m(self) -> Vec2:
        return self.segments[0].start_m

    @property
    def end_m(self) -> Vec2:
        return self.segments[-1].end_m


@dataclass(frozen=True)
class MissionPlan:
    scenario: str
    vehicles: tuple[VehiclePlan, ...]
    rendezvous_time_s: float | None  # None when the mission has no rendezvous

    def vehicle(self, vehicle_id: str) -> VehiclePlan:
        return next(v for v in self.vehicles if v.vehicle_id == vehicle_id)


def _segment_to_dict(seg: Segment) -> dict[str, Any]:
    if isinstance(seg, Line):
        return {"kind": "line", "start": list(seg.start_m), "end": list(seg.end_m)}
    return {
        "kind": "arc",
        "start": list(seg.start_m),
        "end": list(seg.end_m),
        "center": list(seg.center_m),
        "radius_m": seg.radius_m,
        "turn": seg.turn,
        "sweep_deg": math.degrees(seg.sweep_rad),
        "start_angle_rad": seg.start_angle_rad,
        "sweep_rad": seg.sweep_rad,
    }


def _vec(v: Any) -> Vec2:
    return (float(v[0]), float(v[1]))


def _segment_from_dict(d: dict[str, Any]) -> Segment:
    if d["kind"] == "line":
        return Line(
            (float(d["start"][0]), float(d["start"][1])), (float(d["end"][0]), float(d["end"][1]))
        )
    return Arc(
        center_m=_vec(d["center"]),
        radius_m=float(d["radius_m"]),
        start_angle_rad=float(d["start_angle_rad"]),
        sweep_rad=float(d["sweep_rad"]),
        turn=d["turn"],
    )


def plan_to_dict(plan: MissionPlan) -> dict[str, Any]:
    return {
        "format": PLAN_FORMAT,
        "scenario": plan.scenario,
        "rendezvous_time_s": plan.rendezvous_time_s,
        "vehicles": [
            {
                "id": v.vehicle_id,
                "target": v.target_id,
                "length_m": v.length_m,
                "threat": v.threat,
                "cost": v.cost,
                "speed_mps": v.speed_mps,
                "eta_s": v.eta_s,
                "loiter_m": v.loiter_m,
                "segments": [_segment_to_dict(s) for s in v.segments],
                "waypoints": [list(w) for w in v.waypoints_m],
            }
            for v in plan.vehicles
        ],
    }


def plan_from_dict(d: dict[str, Any]) -> MissionPlan:
    if d.get("format") != PLAN_FORMAT:
        raise ValueError(f"not a {PLAN_FORMAT} document")
    return MissionPlan(
        scenario=d["scenario"],
        rendezvous_time_s=d["rendezvous_time_s"],
        vehicles=tuple(
            VehiclePlan(
                vehicle_id=v["id"],
                target_id=v["target"],
                segments=tuple(_segment_from_dict(s) for s in v["segments"]),
                waypoints_m=tuple(_vec(w) for w in v["waypoints"]),
                threat=float(v["threat"]),
                cost=float(v["cost"]),
                speed_mps=float(v["speed_mps"]),
                eta_s=float(v["eta_s"]),
                loiter_m=float(v.get("loiter_m", 0.0)),
            )
            for v in d["vehicles"]
        ),
    )
