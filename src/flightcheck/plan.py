"""Plan records: what the planner and mission layer hand to the flight, and their JSON form.

``VehiclePlan`` is one vehicle's path (segments and turning-step waypoints) with its length,
threat, cost, speed, ETA and the altitude it flies at (with what deconfliction changed and why);
``MissionPlan`` gathers them with the common arrival time and the predicted losses of
separation between vehicles (``encounters.Encounter``). ``plan_to_dict`` / ``plan_from_dict``
are the ``flightcheck.plan/1`` JSON format, exact both ways (the MCAP log attaches it and
``review`` reads it back); keys added since the format began are optional, so older plans load
(no altitude: the scenario's; no ``separation``: not predicted; no ``fuel``: the rendezvous
changed nothing for a vehicle's fuel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .encounters import Approach, Encounter
from .geometry import Arc, Line, Segment, Vec2

PLAN_FORMAT = "flightcheck.plan/1"


@dataclass(frozen=True)
class AltitudeProfile:
    """The altitude a vehicle flies against time: from ``start_m`` (where it starts) it climbs or
    descends at ``rate_mps`` to ``cruise_m`` (its layer), then holds it. While it passes near
    another vehicle (``holds_s``: time windows, each from a lead before the encounter to its end)
    it keeps within ``hold_m`` of the command: the room its layer leaves it (half of what the
    layers' spacing leaves above the vertical minimum); outside them, and with no windows, it may
    give up height for airspeed (the autopilot's energy priority)."""

    start_m: float
    cruise_m: float
    rate_mps: float = 0.0  # > 0 whenever cruise_m differs from start_m
    hold_m: float = math.inf
    holds_s: tuple[tuple[float, float], ...] = ()  # sorted, disjoint (start, end) windows

    def hold_at_m(self, t_s: float) -> float:
        """The room around the command at ``t_s``: ``hold_m`` inside a window, else +inf."""
        inside = any(a <= t_s < b for a, b in self.holds_s)
        return self.hold_m if inside else math.inf

    @property
    def reach_s(self) -> float:
        """Time from the start at which the command reaches the cruise altitude."""
        change = abs(self.cruise_m - self.start_m)
        return change / self.rate_mps if change else 0.0

    def command_m(self, t_s: float) -> float:
        """The altitude commanded ``t_s`` after the start (a ramp, then the cruise altitude)."""
        if t_s >= self.reach_s:
            return self.cruise_m
        return self.start_m + math.copysign(
            self.rate_mps * max(t_s, 0.0), self.cruise_m - self.start_m
        )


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
    # the altitude flown against time; None in a plan that predates it: the scenario's altitude
    altitude: AltitudeProfile | None = None
    deconfliction: str = ""  # what deconfliction changed for this vehicle and why ("": nothing)
    # what the rendezvous changed for this vehicle's fuel and why ("": nothing; planning.fuel)
    fuel: str = ""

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
    # predicted losses of separation of this plan as it will be flown (None: not predicted)
    conflicts: tuple[Encounter, ...] | None = None
    resolved: tuple[Encounter, ...] = ()  # those of the paper's plan that deconfliction resolved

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


def _encounter_to_dict(en: Encounter) -> dict[str, Any]:
    a = en.closest
    return {
        "a": a.a,
        "b": a.b,
        "t_start_s": en.t_start_s,
        "t_end_s": en.t_end_s,
        "t_s": a.t_s,
        "horizontal_m": a.horizontal_m,
        "vertical_m": a.vertical_m,
        "at_m": list(a.at_m),  # for the reader: midway between the two
        "a_m": list(a.a_m),
        "b_m": list(a.b_m),
    }


def _encounter_from_dict(d: dict[str, Any]) -> Encounter:
    near = Approach(
        a=str(d["a"]),
        b=str(d["b"]),
        t_s=float(d["t_s"]),
        horizontal_m=float(d["horizontal_m"]),
        vertical_m=float(d["vertical_m"]),
        a_m=_vec(d["a_m"]),
        b_m=_vec(d["b_m"]),
    )
    return Encounter(float(d["t_start_s"]), float(d["t_end_s"]), near)


def _altitude_from_dict(d: dict[str, Any] | None) -> AltitudeProfile | None:
    if d is None:
        return None
    hold = d.get("hold_m")  # absent (a plan that predates it) or null: +inf
    return AltitudeProfile(
        float(d["start_m"]),
        float(d["cruise_m"]),
        float(d["rate_mps"]),
        math.inf if hold is None else float(hold),
        tuple((float(a), float(b)) for a, b in d.get("holds_s", ())),
    )


def plan_to_dict(plan: MissionPlan) -> dict[str, Any]:
    out: dict[str, Any] = {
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
                "altitude": None
                if v.altitude is None
                else {
                    "start_m": v.altitude.start_m,
                    "cruise_m": v.altitude.cruise_m,
                    "rate_mps": v.altitude.rate_mps,
                    "hold_m": v.altitude.hold_m if math.isfinite(v.altitude.hold_m) else None,
                    "holds_s": [list(w) for w in v.altitude.holds_s],
                },
                "deconfliction": v.deconfliction,
                **({"fuel": v.fuel} if v.fuel else {}),  # optional: a plan of before has none
                "segments": [_segment_to_dict(s) for s in v.segments],
                "waypoints": [list(w) for w in v.waypoints_m],
            }
            for v in plan.vehicles
        ],
    }
    if plan.conflicts is not None:
        out["separation"] = {
            "conflicts": [_encounter_to_dict(en) for en in plan.conflicts],
            "resolved": [_encounter_to_dict(en) for en in plan.resolved],
        }
    return out


def plan_from_dict(d: dict[str, Any]) -> MissionPlan:
    if d.get("format") != PLAN_FORMAT:
        raise ValueError(f"not a {PLAN_FORMAT} document")
    sep = d.get("separation")
    return MissionPlan(
        scenario=d["scenario"],
        rendezvous_time_s=d["rendezvous_time_s"],
        conflicts=None if sep is None else tuple(map(_encounter_from_dict, sep["conflicts"])),
        resolved=() if sep is None else tuple(map(_encounter_from_dict, sep["resolved"])),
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
                altitude=_altitude_from_dict(v.get("altitude")),
                deconfliction=str(v.get("deconfliction", "")),
                fuel=str(v.get("fuel", "")),
            )
            for v in d["vehicles"]
        ),
    )
