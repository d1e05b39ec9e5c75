"""The records of an airframe measurement (``measure.measure``): what a model says of itself,
each trimmed or flown point, and the whole measurement a draft card is written from."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...airframe import EngineSetup
from .gains import Gains
from .steps import Plant


@dataclass(frozen=True)
class EngineFacts:
    kind: str  # "piston", "turbine", "turboprop", "electric" (as its properties say)
    throttle_gain: float  # fcs/throttle-pos-norm per fcs/throttle-cmd-norm (2 in the T38's FCS)
    augmented: bool  # a turbine with an afterburner (above throttle position 1)


@dataclass(frozen=True)
class ModelFacts:
    model: str
    model_dir: str | None
    mass_kg: float
    wingspan_m: float
    wing_area_m2: float
    chord_m: float
    alpha_max_rad: float  # the model's <alphalimits> (0: none)
    engines: tuple[EngineFacts, ...]
    retractable_gear: bool
    messages: tuple[str, ...]  # what JSBSim printed while loading it (warnings), kept


@dataclass(frozen=True)
class TrimPoint:
    airspeed_mps: float
    bank_rad: float
    how: str  # "trim" (JSBSim's trim) or "flown" (a turn flown under the autopilot)
    throttle: float  # the autopilot's 0–1
    alpha_rad: float
    pitch_rad: float
    aileron: float
    rudder: float
    pitch_trim: float
    thrust_n: float
    drag_n: float
    turn_rate_rps: float  # heading rate flown (2 s after a trim; the average of a flown turn)
    # fuel (kg/s) or battery energy (W) the model used there (the store's fall over the same
    # time); NaN for a model with nothing to gauge (flight.fuel)
    use_per_s: float = math.nan


@dataclass(frozen=True)
class Measurement:
    facts: ModelFacts
    startup: tuple[tuple[str, float], ...]
    settle_s: float
    engines: tuple[EngineSetup, ...]
    alt_m: float
    bank_deg: float
    level: tuple[TrimPoint, ...]
    turns: tuple[TrimPoint, ...]
    failures: tuple[tuple[float, str], ...]  # (airspeed, why the level trim failed)
    turn_failures: tuple[tuple[float, str], ...]
    stall_alpha_rad: float
    cl_max: float
    min_power_mps: float
    cruise_mps: float
    min_speed_mps: float
    max_speed_mps: float
    plant: Plant
    gains: Gains
