"""Every shipped airframe card flies paper-fig14: pass/fail calm, light and moderate, with its
cross-track error, arrival error and real-time factor.

Each card flies both of fig14's vehicles, with the default speed reserve (``BASE``). A card
whose planning turn radius is larger than the c172x's flies the field scaled by the ratio
(``scenario.scale.scaled_field``: positions, ranges and the capture radius; the jets turn in
7–16 km at their planning speeds, the c172x in 0.8 km), so its circles and gaps fit its turns as
fig14's fit the c172x's. A card whose field is scaled ×``JET_SCALE`` or more (the A4, T38 and
f16) flies it at ``JET_ALT_M``: its routes are 450–720 km, and at fig14's 1000 m and 300 m/s an
A4 or f16 burns its fuel in about 25 minutes (both ran dry and crashed after ~1550 s there).
"calm" is still air; "light" and "moderate" add an 8 m/s steady wind from 270° (the issue's "8
m/s light turbulence") with that turbulence, ``--seeds`` seeds each. The runs go through the
batch engine like bench_verdicts; on the shared 2-core machine run it niced:

    nice -n 10 .venv/bin/python benchmarks/bench_airframes.py --jobs 2 [--seeds 2] [--cards a,b]

Columns: the checks each weather failed (✓: none; the share of seeds when some failed), the
largest cross-track error after capture over the card's leg limit, the largest |arrival − ETA|,
and the real-time factor (simulated vehicle-seconds per CPU second of the run process). A second
table says what each card's fuel allows, at plan time (``planning.fuel``, the default 20 %
reserve): the use of the field's most-using vehicle against what it has, what the rendezvous
changed for fuel, and the largest scale of the field the fuel allows (bisected on
``plan_mission``; a larger one is refused in one line naming fuel — or the path is beyond the
card's ``range_m`` first). ``--fuel-only`` prints that table alone (no flights). Every verdict
is checked for rows carrying NaN (none should).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from flightcheck.airframe import get_airframe, known_airframes
from flightcheck.batch.engine import run_tasks
from flightcheck.batch.flights import RunSummary, fly_tasks
from flightcheck.errors import InfeasibleError
from flightcheck.planning.fuel import fuel_use
from flightcheck.planning.mission import plan_mission
from flightcheck.planning.vehicles import planning_turn_radius_m, planning_vehicles
from flightcheck.scenario.load import load_scenario
from flightcheck.scenario.model import Scenario, Turbulence, Wind
from flightcheck.scenario.scale import scaled_field
from flightcheck.verdict import rows_with_nan

REPO = Path(__file__).resolve().parents[1]
# fig14 with the default speed reserve (18 % of each card's band): the c172x copy, whose field the
# scaling refers to (paper-fig14 itself keeps half the Aerosonde's band in reserve)
BASE = "paper-fig14-c172x"
REFERENCE = "c172x"  # the card fig14's field was drawn for
WIND_MPS, WIND_FROM_DEG = 8.0, 270.0
JET_SCALE = 10.0
JET_ALT_M = 6000.0
WEATHERS: dict[str, Turbulence] = {"calm": "none", "light": "light", "moderate": "moderate"}


@dataclass(frozen=True)
class Case:
    card: str
    weather: str
    seed: int
    scale: float
    scenario: Scenario


def field_scale(card: str) -> float:
    """The field's scale for ``card``: its planning turn radius over the reference's, ≥ 1."""
    ratio = planning_turn_radius_m(get_airframe(card)) / planning_turn_radius_m(
        get_airframe(REFERENCE)
    )
    return max(1.0, ratio)


def cases(cards: list[str], seeds: int) -> list[Case]:
    base = load_scenario(REPO / "scenarios" / f"{BASE}.toml")
    out = []
    for card in cards:
        k = field_scale(card)
        alt = {"altitude_m": JET_ALT_M} if k >= JET_SCALE else {}
        flown = dataclasses.replace(
            base,
            vehicles=tuple(dataclasses.replace(v, airframe=card, **alt) for v in base.vehicles),
        )
        flown = scaled_field(flown, k)
        for weather, level in WEATHERS.items():
            for seed in range(1, 2 if level == "none" else seeds + 1):
                wind = (
                    Wind()
                    if level == "none"
                    else Wind(WIND_MPS, WIND_FROM_DEG, turbulence=level, seed=seed)
                )
                sc = dataclasses.replace(flown, wind=wind, name=f"{card}-{weather}-s{seed}")
                out.append(Case(card, weather, seed, k, sc))
    return out


def fuel_row(card: str) -> str:
    """What the card's fuel allows on its field (at plan time, calm): a table row."""
    k = field_scale(card)
    flown = cases([card], 1)[0].scenario  # the calm case
    plan = plan_mission(flown)
    flyers = planning_vehicles(flown)
    uses = [u for f, vp in zip(flyers, plan.vehicles, strict=True) if (u := fuel_use(flown, f, vp))]
    worst = max(uses, key=lambda u: u.path / u.endurance.usable)
    e = worst.endurance
    notes = "; ".join(f"{v.vehicle_id} {v.fuel}" for v in plan.vehicles if v.fuel) or "-"
    limit = _largest_scale(flown, k)
    return (
        f"| {card} | ×{k:.1f}{' at 6 km' if k >= JET_SCALE else ''} | {e.shown(worst.path):.1f} "
        f"of {e.shown(e.usable):.1f} {e.unit} ({worst.path / e.usable:.0%}) | {notes} | {limit} |"
    )


def _largest_scale(flown: Scenario, k: float) -> str:
    """The largest field scale the plan accepts (to 0.1), and what refuses the next."""
    base = scaled_field(flown, 1.0 / k)  # the field at ×1 with the card's vehicles

    def refusal(scale: float) -> str:
        try:
            plan_mission(scaled_field(base, scale))
        except InfeasibleError as exc:
            return str(exc)
        return ""

    lo, hi = k, 1.5 * k
    while not refusal(hi):
        lo, hi = hi, 1.5 * hi
    while hi - lo > 0.05:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if not refusal(mid) else (lo, mid)
    why = refusal(hi)
    what = "fuel" if "not enough" in why else "range_m" if "range" in why else why[:60]
    return f"×{lo:.1f} (then {what})"


def _cell(runs: list[tuple[RunSummary | None, str]]) -> str:
    failed: dict[str, int] = defaultdict(int)
    for summary, error in runs:
        if summary is None:
            failed[f"error: {error[:40]}"] += 1
        elif not summary.passed:
            for name in summary.verdict.failing:
                failed[name] += 1
    if not failed:
        return "✓"
    n = len(runs)
    return ", ".join(f"{name} {c}/{n}" for name, c in sorted(failed.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2, help="seeds per turbulent weather")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cards", default=",".join(known_airframes()))
    ap.add_argument("--fuel-only", action="store_true", help="the fuel table only (no flights)")
    args = ap.parse_args()
    print("| card | field | fuel used (plan) of usable | rendezvous for fuel | field allowed |")
    print("|---|---|---|---|---|")
    for card in args.cards.split(","):
        print(fuel_row(card), flush=True)
    if args.fuel_only:
        return
    todo = cases(args.cards.split(","), args.seeds)
    print(f"{len(todo)} runs on {args.jobs} workers ...", flush=True)
    t0 = time.perf_counter()
    outcomes = run_tasks(fly_tasks([c.scenario for c in todo]), jobs=args.jobs, progress=True)
    wall = time.perf_counter() - t0
    by: dict[tuple[str, str], list[tuple[RunSummary | None, str]]] = defaultdict(list)
    stats: dict[str, dict[str, float]] = defaultdict(
        lambda: {"xtrack": 0.0, "arrival": 0.0, "sim": 0.0, "cpu": 0.0}
    )
    for c, o in zip(todo, outcomes, strict=True):
        s: RunSummary | None = o.value if o.ok else None
        by[(c.card, c.weather)].append((s, o.error))
        st = stats[c.card]
        if s is not None:
            st["xtrack"] = max(st["xtrack"], s.xtrack_max_m)
            if math.isfinite(s.arrival_error_s):
                st["arrival"] = max(st["arrival"], s.arrival_error_s)
            else:
                st["arrival"] = math.inf
            st["sim"] += s.flight_time_s * len(c.scenario.vehicles)
        st["cpu"] += o.cpu_s
    scales = {c.card: c.scale for c in todo}  # in the cards' order
    print(
        "\n| card | field | calm | light | moderate | max cross-track (leg limit) "
        "| max \\|arrival − ETA\\| | real time × |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for card, k in scales.items():
        af = get_airframe(card)
        st = stats[card]
        rtf = st["sim"] / st["cpu"] if st["cpu"] else math.nan
        print(
            f"| {card} | ×{k:.1f}{' at 6 km' if k >= JET_SCALE else ''} | "
            + " | ".join(_cell(by[(card, w)]) for w in WEATHERS)
            + f" | {st['xtrack']:.1f} m ({af.max_xtrack_leg_m:g}) | {st['arrival']:.2f} s"
            f" | {rtf:.0f} |"
        )
    cpu = sum(o.cpu_s for o in outcomes)
    nan_rows = [
        f"{c.scenario.name}: {r.subject} {r.check}: {r.detail}"
        for c, o in zip(todo, outcomes, strict=True)
        if o.ok
        for r in rows_with_nan(o.value.verdict)
    ]
    print(f"\nverdict rows carrying NaN: {len(nan_rows)}" + "".join(f"\n  {x}" for x in nan_rows))
    print(
        f"\n{len(todo)} runs in {wall / 60:.1f} min wall, {cpu / 60:.1f} min run CPU "
        f"(wall × workers / CPU = {wall * args.jobs / cpu if cpu else math.nan:.2f}: "
        "above 1 means the machine was busy)"
    )


if __name__ == "__main__":
    main()
