"""A synthetic run for the Rerun view tests and benchmark: exact kinematics along a plan.

Each vehicle flies its plan at its planned speed, on the path exactly (heading = course, turn rate
= V/r on arcs, bank from the coordinated-turn relation), so the records are those a flight would
give without JSBSim. ``fig14_log()`` flies the shipped ``paper-fig14`` once per test session
(through ``run.run_scenario``) and returns its MCAP log.
"""

from __future__ import annotations

import atexit
import functools
import math
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pymap3d

from flightcheck.geometry import Arc, Line, Segment
from flightcheck.plan import MissionPlan, VehiclePlan
from flightcheck.scenario.model import Origin, Popup, Radar, Sam, Scenario, Target, Vehicle
from flightcheck.trace import End, EndReason, Event, Trace

G = 9.80665


def fly_exactly(scenario: Scenario, vp: VehiclePlan, *, rate_hz: float = 20.0) -> Trace:
    """The plan flown exactly at ``vp.speed_mps``, sampled at ``rate_hz``."""
    v = vp.speed_mps
    lengths = np.array([s.length_m for s in vp.segments])
    ends = np.cumsum(lengths)
    total = float(ends[-1])
    t = np.arange(0.0, total / v, 1.0 / rate_hz)
    s = t * v
    idx = np.minimum(np.searchsorted(ends, s, side="right"), len(vp.segments) - 1)
    local = s - (ends - lengths)[idx]
    e = np.empty_like(t)
    n = np.empty_like(t)
    course = np.empty_like(t)
    rate = np.zeros_like(t)
    for k, seg in enumerate(vp.segments):
        m = idx == k
        e[m], n[m], course[m] = _along(seg, local[m])
        if isinstance(seg, Arc):
            rate[m] = -seg.sign * v / seg.radius_m  # course rate: CW positive, left turn < 0
    bank = np.arctan(v * rate / G)
    o = scenario.origin
    alt = np.full_like(t, scenario.vehicle(vp.vehicle_id).altitude_m)
    lat, lon, _ = pymap3d.enu2geodetic(e, n, alt - o.alt_m, o.lat_deg, o.lon_deg, o.alt_m)
    sam_clear = _clearance(scenario, e, n, safe=False)
    safe_clear = _clearance(scenario, e, n, safe=True)
    events = tuple(
        Event(float(tt), "segment", f"segment {k}")
        for k, tt in enumerate((ends - lengths)[1:] / v, start=1)
    )
    return Trace(
        vehicle_id=vp.vehicle_id,
        t_s=t,
        east_m=e,
        north_m=n,
        alt_m=alt,
        lat_deg=np.asarray(lat),
        lon_deg=np.asarray(lon),
        heading_rad=course.copy(),
        course_rad=course,
        bank_rad=bank,
        yaw_rate_rps=rate.copy(),
        heading_rate_rps=rate.copy(),
        turn_rate_rps=rate,
        airspeed_mps=np.full_like(t, v),
        groundspeed_mps=np.full_like(t, v),
        beta_rad=np.zeros_like(t),
        load_factor=1.0 / np.cos(bank),
        cmd_bank_rad=bank.copy(),
        cmd_airspeed_mps=np.full_like(t, v),
        cmd_alt_m=alt.copy(),
        segment=idx.astype(np.float64),
        xtrack_m=np.zeros_like(t),
        safe_clearance_m=safe_clear,
        sam_clearance_m=sam_clear,
        events=events,
        end=End(EndReason.ARRIVED, float(t[-1]), "within capture radius"),
    )


def _along(seg: Segment, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(seg, Line):
        f = s / seg.length_m
        e = seg.start_m[0] + f * (seg.end_m[0] - seg.start_m[0])
        n = seg.start_m[1] + f * (seg.end_m[1] - seg.start_m[1])
        return e, n, np.full_like(s, seg.course_rad)
    a = seg.start_angle_rad + seg.sign * s / seg.radius_m
    e = seg.center_m[0] + seg.radius_m * np.cos(a)
    n = seg.center_m[1] + seg.radius_m * np.sin(a)
    course = (math.pi / 2 - (a + seg.sign * math.pi / 2)) % (2 * math.pi)
    return e, n, course


def _clearance(scenario: Scenario, e: np.ndarray, n: np.ndarray, *, safe: bool) -> np.ndarray:
    out = np.full_like(e, np.inf)
    for sam in scenario.sams:
        r = sam.safe_radius_m(scenario.planner.safety_margin) if safe else sam.range_m
        d = np.hypot(e - sam.position_m[0], n - sam.position_m[1]) - r
        out = np.minimum(out, d)
    return out


def _arc_between(
    center: tuple[float, float], r: float, a0_deg: float, sweep_deg: float, turn: str
) -> Arc:
    return Arc(
        center_m=center,
        radius_m=r,
        start_angle_rad=math.radians(a0_deg),
        sweep_rad=math.radians(sweep_deg),
        turn=turn,  # type: ignore[arg-type]  # "left"/"right" literal from the caller
    )


def _vehicle_plan(vid: str, tid: str, segments: tuple[Segment, ...], speed: float) -> VehiclePlan:
    length = math.fsum(s.length_m for s in segments)
    return VehiclePlan(
        vehicle_id=vid,
        target_id=tid,
        segments=segments,
        waypoints_m=(*(s.start_m for s in segments), segments[-1].end_m),
        threat=0.0,
        cost=length,
        speed_mps=speed,
        eta_s=length / speed,
    )


def _lanes(k: int, scale: float) -> tuple[Segment, ...]:
    """A line east, a left quarter turn, a line north; lane ``k`` is offset south-east."""
    y0 = -k * 1500.0 * scale
    x1 = 8000.0 * scale + k * 300.0
    r = 1500.0 * scale
    line1 = Line((0.0, y0), (x1, y0))
    arc = _arc_between((x1, y0 + r), r, -90.0, 90.0, "left")
    line2 = Line(arc.end_m, (arc.end_m[0], y0 + r + 12000.0 * scale))
    return (line1, arc, line2)


def synthetic_run(
    n_vehicles: int = 2, *, scale: float = 1.0, speed: float = 55.0, rate_hz: float = 20.0
) -> tuple[Scenario, MissionPlan, tuple[Trace, ...]]:
    """A scenario with SAMs, a radar, targets and a pop-up, its plan and exact traces.

    The first vehicle's track cuts through the edge of SAM ``s1`` (a violation to show).
    ``scale`` stretches the field (1.0 ≈ 7 minutes of flight; 4.0 ≈ 30 minutes).
    """
    vehicles = []
    targets = []
    plans = []
    for k in range(n_vehicles):
        segs = _lanes(k, scale)
        vid, tid = f"uav{k + 1}", f"t{k + 1}"
        vehicles.append(Vehicle(id=vid, position_m=segs[0].start_m, heading_deg=90.0))
        targets.append(Target(id=tid, position_m=segs[-1].end_m))
        plans.append(_vehicle_plan(vid, tid, segs, speed))
    scenario = Scenario(
        name="synthetic",
        description="synthetic run for the Rerun view",
        origin=Origin(lat_deg=47.0, lon_deg=8.0, alt_m=400.0),
        sams=(
            Sam("s1", (4000.0 * scale, 1200.0 * scale), 1300.0 * scale),
            Sam("s2", (4000.0 * scale, 9000.0 * scale), 2500.0 * scale),
        ),
        radars=(Radar("r1", (12000.0 * scale, 5000.0 * scale), 3000.0 * scale),),
        vehicles=tuple(vehicles),
        targets=tuple(targets),
        popups=(Popup("p1", (14000.0 * scale, 12000.0 * scale), 1500.0 * scale, 120.0),),
    )
    plan = MissionPlan(scenario="synthetic", vehicles=tuple(plans), rendezvous_time_s=None)
    traces = tuple(fly_exactly(scenario, vp, rate_hz=rate_hz) for vp in plan.vehicles)
    # A re-plan event on the first vehicle at the pop-up time.
    tr0 = traces[0]
    traces = (
        Trace(**{**_fields(tr0), "events": (*tr0.events, Event(120.0, "replan", "pop-up p1"))}),
        *traces[1:],
    )
    return scenario, plan, traces


def _fields(tr: Trace) -> dict[str, object]:
    return {f: getattr(tr, f) for f in tr.__dataclass_fields__}


REPO = Path(__file__).resolve().parents[1]


@functools.cache
def fig14_log() -> tuple[Path, Any]:
    """``scenarios/paper-fig14.toml`` flown and logged once per session: (log path, RunResult)."""
    from flightcheck.run import run_scenario
    from flightcheck.scenario.load import load_scenario

    tmp = Path(tempfile.mkdtemp(prefix="flightcheck-fig14-"))
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    log = tmp / "paper-fig14.mcap"
    result = run_scenario(load_scenario(REPO / "scenarios" / "paper-fig14.toml"), log_path=log)
    return log, result
