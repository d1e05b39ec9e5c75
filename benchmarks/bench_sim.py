"""Speed of the flight loop: one c172x flying ~10 simulated minutes under the autopilot.

Prints the real-time factor of ``flight.vehicle.fly_vehicle`` (build, trim and loop; and the loop
alone: the whole minus the median time of building and trimming the same initial condition)
next to a bare ``fdm.run()`` loop of the same model and dt in the same process. Targets (issue 3
§6): ≥ 150× real time, and ≥ 0.5 of the bare loop's rate.

    python benchmarks/bench_sim.py
"""

from __future__ import annotations

import math
import time

from flightcheck.airframe import get_airframe
from flightcheck.flight.fdm import InitialCondition, trim
from flightcheck.flight.vehicle import fly_vehicle, initial_condition
from flightcheck.frame import LocalFrame
from flightcheck.geometry import Arc, Line
from flightcheck.plan import MissionPlan, VehiclePlan
from flightcheck.scenario.model import Scenario, Target, Vehicle

SPEED_MPS = 55.0
LEG_M = 16_000.0
RADIUS_M = 800.0


def racetrack() -> tuple[Scenario, MissionPlan]:
    segs = (
        Line((0.0, 0.0), (LEG_M, 0.0)),
        Arc((LEG_M, RADIUS_M), RADIUS_M, -math.pi / 2, math.pi, "left"),
        Line((LEG_M, 2 * RADIUS_M), (0.0, 2 * RADIUS_M)),
    )
    length = math.fsum(s.length_m for s in segs)
    vp = VehiclePlan(
        "u1", "t1", segs, (segs[0].start_m, segs[-1].end_m), 0.0, 0.0, SPEED_MPS, length / SPEED_MPS
    )
    sc = Scenario(
        name="bench",
        vehicles=(Vehicle("u1", (0.0, 0.0), 90.0, 1000.0, target="t1"),),
        targets=(Target("t1", segs[-1].end_m),),
    )
    return sc, MissionPlan("bench", (vp,), None)


def _initial(sc: Scenario, plan: MissionPlan) -> InitialCondition:
    af = get_airframe("c172x")
    return initial_condition(sc, sc.vehicles[0], plan.vehicles[0], LocalFrame(0.0, 0.0, 0.0), af)


def trim_wall_s(dt_s: float, repeats: int = 5) -> float:
    """Median wall time of building and trimming the benchmark's initial condition."""
    sc, plan = racetrack()
    af, ic = get_airframe("c172x"), _initial(sc, plan)
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        trim(af, ic, dt_s, 0)
        walls.append(time.perf_counter() - t0)
    return sorted(walls)[len(walls) // 2]


def bare_rate(dt_s: float, n_steps: int) -> float:
    """Steps per second of a bare trimmed ``fdm.run()`` loop."""
    sc, plan = racetrack()
    af = get_airframe("c172x")
    fdm = trim(af, _initial(sc, plan), dt_s, 0).fdm
    run = fdm.run
    t0 = time.perf_counter()
    for _ in range(n_steps):
        run()
    return n_steps / (time.perf_counter() - t0)


def main() -> None:
    sc, plan = racetrack()
    dt = sc.sim.dt_s
    fly_vehicle(sc, plan, "u1")  # warm up imports and caches
    t0 = time.perf_counter()
    trace = fly_vehicle(sc, plan, "u1")
    wall = time.perf_counter() - t0
    sim_s = trace.duration_s
    loop_wall = wall - trim_wall_s(dt)
    bare = bare_rate(dt, round(sim_s / dt))
    flown_rate = sim_s / dt / loop_wall
    print(
        f"flew {sim_s:.0f} simulated s ({trace.end.reason.value}), dt = {dt:.5f} s, "
        f"control {sc.sim.control_hz:.0f} Hz, trace {sc.sim.trace_hz:.0f} Hz"
    )
    print(f"fly_vehicle (build+trim+loop): {wall:6.2f} s wall  {sim_s / wall:7.1f}× real time")
    print(
        f"flight loop alone:             {loop_wall:6.2f} s wall  {sim_s / loop_wall:7.1f}× real "
        f"time  ({flown_rate:,.0f} steps/s)"
    )
    print(f"bare fdm.run() loop:           {bare * dt:7.1f}× real time  ({bare:,.0f} steps/s)")
    print(f"flight loop / bare loop:       {flown_rate / bare:.2f}   (targets: ≥ 150×, ≥ 0.50)")


if __name__ == "__main__":
    main()
