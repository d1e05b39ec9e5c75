"""The plan's fuel estimate against the fuel flown: every card on its bench_airframes field.

Each card's paper-fig14 field (``bench_airframes.cases``: scaled to its turn radius, the jets at
6 km) is planned (``planning.fuel``: the use along each path at its planned speed and altitude)
and flown in JSBSim, calm and in light turbulence with an 8 m/s wind from 270° (seed 1). The
fuel (or battery energy) a flight used is read from its model's store at the start and at the
end (``flight.fuel.Store``, the flight loop's own gauge, kept for the purpose), and compared with
the plan's figure for the same vehicle — the share of the reserve the flight needed is what the
estimate left out (the time-of-arrival law's speed changes, turbulence, the start, the mass that
burns off). One vehicle per card (uav1); in process, one flight after another:

    nice -n 10 .venv/bin/python benchmarks/bench_fuel.py [--cards a,b]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import Any

import bench_airframes
from flightcheck.airframe import known_airframes
from flightcheck.flight import vehicle
from flightcheck.flight.fuel import Store
from flightcheck.planning.fuel import fuel_use
from flightcheck.planning.mission import plan_mission
from flightcheck.planning.vehicles import planning_vehicles
from flightcheck.scenario.model import Wind

LIGHT = Wind(8.0, 270.0, turbulence="light", seed=1)


def flown_use(scenario: Any, plan: Any, vehicle_id: str) -> tuple[float, str]:
    """(store used, end reason) of one vehicle's flight: the gauge read at its start and end."""
    stores: list[tuple[Store, float]] = []
    real = vehicle.open_store

    def keep(*args: Any) -> Store | None:
        store = real(*args)
        if store is not None:
            stores.append((store, store.total()))
        return store

    vehicle.open_store = keep  # the gauge, kept to read at the end
    try:
        trace = vehicle.fly_vehicle(scenario, plan, vehicle_id)
    finally:
        vehicle.open_store = real
    store, start = stores[-1]
    return start - store.total(), trace.end.reason.value


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cards", default=",".join(known_airframes()))
    args = ap.parse_args()
    print("| card | field | calm: flown of planned (×) | light, 8 m/s: flown of planned (×) |")
    print("|---|---|---|---|")
    t0 = time.process_time()
    for card in args.cards.split(","):
        case = bench_airframes.cases([card], 1)[0]  # calm
        cells = []
        for wind in (Wind(), LIGHT):
            sc = dataclasses.replace(case.scenario, wind=wind)
            plan = plan_mission(sc)
            f = planning_vehicles(sc)[0]
            vp = plan.vehicles[0]
            use = fuel_use(sc, f, vp)
            assert use is not None
            e = use.endurance
            used, end = flown_use(sc, plan, vp.vehicle_id)
            cells.append(
                f"{e.shown(used):.2f} of {e.shown(use.path):.2f} {e.unit} at {vp.speed_mps:.1f}"
                f" m/s (×{used / use.path:.3f}, {end})"
            )
        field = f"×{case.scale:.1f}{' at 6 km' if case.scale >= bench_airframes.JET_SCALE else ''}"
        print(f"| {card} | {field} | {cells[0]} | {cells[1]} |", flush=True)
    print(f"\n{time.process_time() - t0:.0f} s CPU")


if __name__ == "__main__":
    main()
