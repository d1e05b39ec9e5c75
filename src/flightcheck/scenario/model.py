"""Scenario records: what a scenario file says, as frozen dataclasses (no I/O here).

Positions are ``[east, north]`` metres in the scenario's local frame around ``[origin]``;
headings are degrees true (CW from north). ``load`` reads TOML into these records (strictly),
``dump`` writes them back. The literal option sets (threat models, follow modes, turbulence
levels) and what an id may be (``is_safe_id``) are defined here once and checked by the loader.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Literal

from ..frame import LocalFrame
from ..geometry import Vec2

ThreatModel = Literal["paper", "exact"]
FollowMode = Literal["arcs", "waypoints"]
Turbulence = Literal["none", "light", "moderate", "severe"]
THREAT_MODELS: tuple[ThreatModel, ...] = ("paper", "exact")
FOLLOW_MODES: tuple[FollowMode, ...] = ("arcs", "waypoints")
TURBULENCE_LEVELS: tuple[Turbulence, ...] = ("none", "light", "moderate", "severe")
MIN_TRACE_HZ = 20.0
# Ids name MCAP topics, Rerun entity paths and files: letters, digits, "_", "-", "." (not first).
ID_RULE = 'letters, digits, "_", "-" and "." (not first), at most 64 characters'
_ID = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,63}")


def is_safe_id(text: str) -> bool:
    """``text`` may be an id (see ``ID_RULE``)."""
    return _ID.fullmatch(text) is not None


@dataclass(frozen=True)
class Origin:
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0  # height above the WGS-84 ellipsoid

    def local_frame(self) -> LocalFrame:
        """The scenario's local east/north/up frame around this origin."""
        return LocalFrame(self.lat_deg, self.lon_deg, self.alt_m)


@dataclass(frozen=True)
class PlannerSettings:
    threat_weight: float = 0.5  # k in J = k·J_threat + (1−k)·J_length
    safety_margin: float = 0.1  # safe radius = range_m·(1 + margin)
    turn_step_deg: float = 10.0  # the paper's θmax per turning step
    threat_model: ThreatModel = "exact"


@dataclass(frozen=True)
class Sam:
    id: str
    position_m: Vec2
    range_m: float

    def safe_radius_m(self, safety_margin: float) -> float:
        return self.range_m * (1.0 + safety_margin)


@dataclass(frozen=True)
class Radar:
    id: str
    position_m: Vec2
    range_m: float  # reference (detection) range R


@dataclass(frozen=True)
class Vehicle:
    id: str
    position_m: Vec2
    heading_deg: float | None = None  # None: free start heading
    altitude_m: float = 1000.0
    airframe: str = "c172x"
    target: str | None = None  # pre-assigned target id
    turn_rate_limit_dps: float | None = None  # overrides the airframe card's limit


@dataclass(frozen=True)
class Target:
    id: str
    position_m: Vec2


# The default speed reserve, a share of each vehicle's speed band (max − min speed): 0.18 keeps
# the c172x's 4 m/s of its 40–62 m/s band, the room issue 10 measured holding the time of arrival
# in moderate turbulence, and scales it to a 6 m/s UAV band (1.1 m/s) or a 200 m/s jet's (36 m/s)
SPEED_RESERVE_SHARE = 0.18
# The default fuel reserve, a share of each vehicle's usable fuel or battery energy: what the
# plan's fuel estimate leaves out (the time-of-arrival law's speed changes, turbulence, climbs;
# docs/airframes.md) and a fifth of it to land with, as small UAV operators keep
FUEL_RESERVE_SHARE = 0.2


@dataclass(frozen=True)
class Mission:
    rendezvous: bool = False  # the loader's default: true when there is more than one vehicle
    arrival_tolerance_s: float = 5.0
    capture_radius_m: float = 150.0
    # planning top speed = max_speed_mps − the speed reserve, the room the time-of-arrival
    # control keeps (gusts): speed_reserve_mps for every vehicle when given, else
    # speed_reserve_share (None: SPEED_RESERVE_SHARE) of each vehicle's own speed band
    speed_reserve_mps: float | None = None
    speed_reserve_share: float | None = None
    # separation between vehicles: closer than this horizontally while closer than the vertical
    # minimum is a loss of separation (the ``separation`` check; ~500 ft and ~100 ft)
    min_separation_m: float = 150.0
    min_vertical_separation_m: float = 30.0
    deconflict: bool = True  # the planner resolves predicted conflicts (altitude layers)
    # of each vehicle's usable fuel (or battery energy), the share its plan must leave unused
    # (planning.fuel; None: FUEL_RESERVE_SHARE)
    fuel_reserve_share: float | None = None

    def fuel_reserve_for(self) -> float:
        """The share of the usable fuel a plan keeps in reserve."""
        share = self.fuel_reserve_share
        return FUEL_RESERVE_SHARE if share is None else share

    def speed_reserve_for(self, min_speed_mps: float, max_speed_mps: float) -> float:
        """The speed reserve (m/s) of a vehicle whose speed band is ``min..max``."""
        if self.speed_reserve_mps is not None:
            return self.speed_reserve_mps
        share = self.speed_reserve_share
        share = SPEED_RESERVE_SHARE if share is None else share
        return share * (max_speed_mps - min_speed_mps)


@dataclass(frozen=True)
class Wind:
    speed_mps: float = 0.0
    from_deg: float = 0.0  # direction the wind blows FROM, degrees true
    turbulence: Turbulence = "none"
    seed: int = 0


@dataclass(frozen=True)
class Popup:
    """A SAM site that appears at ``t_s`` of the flight."""

    id: str
    position_m: Vec2
    range_m: float
    t_s: float

    @property
    def sam(self) -> Sam:
        return Sam(self.id, self.position_m, self.range_m)


@dataclass(frozen=True)
class SimSettings:
    dt_s: float = 1.0 / 120.0
    follow: FollowMode = "arcs"
    limit_turn_rate: bool = True
    control_hz: float = 40.0
    trace_hz: float = 20.0
    seed: int = 0


@dataclass(frozen=True)
class Expect:
    passed: bool = True  # the loader's default: true unless ``failing`` names checks
    failing: tuple[str, ...] = ()  # names from verdict.CHECK_NAMES


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str = ""
    origin: Origin = field(default_factory=Origin)
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    sams: tuple[Sam, ...] = ()
    radars: tuple[Radar, ...] = ()
    vehicles: tuple[Vehicle, ...] = ()
    targets: tuple[Target, ...] = ()
    mission: Mission = field(default_factory=Mission)
    wind: Wind = field(default_factory=Wind)
    popups: tuple[Popup, ...] = ()
    sim: SimSettings = field(default_factory=SimSettings)
    expect: Expect = field(default_factory=Expect)
    # [airframe] table: card fields overridden for every vehicle (e.g. max_bank_deg), for studies
    airframe_overrides: tuple[tuple[str, float], ...] = ()
    source_path: str = ""  # the file it was loaded from ("" when built in code)

    def vehicle(self, vehicle_id: str) -> Vehicle:
        return next(v for v in self.vehicles if v.id == vehicle_id)

    def target(self, target_id: str) -> Target:
        return next(t for t in self.targets if t.id == target_id)
