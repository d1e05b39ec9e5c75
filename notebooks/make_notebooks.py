"""Write the notebooks of this folder from the cells below (outputs stripped, no execution counts).

    .venv/bin/python notebooks/make_notebooks.py

Edit the cells here, not the .ipynb files. Each notebook reads its inputs from environment
variables (defaults: the small study bases in tests/data), so the tests can run them on tiny
inputs with nbclient.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

FIND_REPO = """\
import os
from pathlib import Path

import flightcheck

# The repository (flightcheck is installed in editable mode from it).
REPO = Path(flightcheck.__file__).resolve().parents[2]
"""

TURN_RATE_STUDY = [
    new_markdown_cell(
        """\
# Turn-rate study: how coarse may the turning steps be?

The planner hands the autopilot every arc twice: as the arc itself, and as *turning-step*
waypoints (each step turns the heading by at most `planner.turn_step_deg`, the paper's θmax,
with the points on the circumscribed polygon so the waypoints never enter the safe circle). A
mission autopilot in waypoint mode (`sim.follow = "waypoints"`) flies fly-by turns at those
points. With the turn-rate limiter lifted (`sim.limit_turn_rate = false`) the only bound on its
bank is the airframe's maximum bank; the vehicle's own turn-rate limit (here 4 deg/s, tighter
than the c172x's 30° bank allows) is then a *check*, not a command.

This notebook flies a small sweep over the turning step and shows where the `turn_rate` check
starts to fail. Inputs come from the environment (the tests set a tiny sweep):
`FLIGHTCHECK_NB_SCENARIO`, `FLIGHTCHECK_NB_VARY`, `FLIGHTCHECK_NB_JOBS`."""
    ),
    new_code_cell(
        FIND_REPO
        + """\
SCENARIO = os.environ.get(
    "FLIGHTCHECK_NB_SCENARIO", str(REPO / "tests" / "data" / "study-turn-step.toml")
)
VARY = os.environ.get("FLIGHTCHECK_NB_VARY", "planner.turn_step_deg=5:30:5")
JOBS = int(os.environ.get("FLIGHTCHECK_NB_JOBS", "2"))"""
    ),
    new_markdown_cell("## Fly the grid on Dask (a local cluster of `JOBS` processes)"),
    new_code_cell(
        """\
from flightcheck.batch.engine import run_tasks
from flightcheck.batch.flights import fly_tasks
from flightcheck.batch.sweep import bite_lines, build_grid, parse_vary, sweep_rows
from flightcheck.cli._common import format_table
from flightcheck.scenario.load import load_scenario

base = load_scenario(SCENARIO)
vary = parse_vary(VARY, base)
cases = build_grid(base, [vary])
outcomes = run_tasks(fly_tasks([c.scenario for c in cases]), jobs=JOBS)
rows = sweep_rows(cases, outcomes)
KEY = vary.key
cols = [KEY, "max_turn_rate_dps", "turn_rate_limit_dps", "time_over_limit_s", "max_bank_deg",
        "xtrack_max_m", "passed", "failing"]
print(format_table(cols, [[r[c] if r[c] is not None else "-" for c in cols] for r in rows]))"""
    ),
    new_markdown_cell("## Turn rate, time over the limit and bank against the turning step"),
    new_code_cell(
        """\
%matplotlib inline
import matplotlib.pyplot as plt

x = [r[KEY] for r in rows]
ok = [r["pass_turn_rate"] for r in rows]
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
for ax, metric, unit in zip(
    axes,
    ["max_turn_rate_dps", "time_over_limit_s", "max_bank_deg"],
    ["deg/s", "s", "deg"],
):
    y = [r[metric] for r in rows]
    ax.plot(x, y, color="0.6", zorder=0)
    ax.scatter(x, y, c=["tab:green" if o else "tab:red" for o in ok], zorder=1)
    ax.set_xlabel(KEY)
    ax.set_ylabel(f"{metric} [{unit}]")
axes[0].axhline(rows[0]["turn_rate_limit_dps"], ls="--", color="tab:orange", label="limit + 5 %")
axes[0].legend()
fig.suptitle("green: turn_rate passes, red: it fails")
fig.tight_layout()"""
    ),
    new_markdown_cell("## Where the constraint bites"),
    new_code_cell(
        """\
for line in bite_lines(rows, [vary]):
    print(line)

passing = [r[KEY] for r in rows if r["pass_turn_rate"]]
failing = [r[KEY] for r in rows if not r["pass_turn_rate"]]
if passing and failing and max(passing) < min(failing):
    print(f"=> turning steps up to {max(passing):g} deg keep the turn rate within the limit; "
          f"from {min(failing):g} deg the fly-by turns exceed it.")
else:
    print("=> no single threshold in this grid:", {"pass": passing, "fail": failing})"""
    ),
    new_markdown_cell(
        """\
## What it says

A fly-by turn at a turning-step waypoint has to take the whole step's heading change within
roughly one guidance length, so the commanded bank grows with the step. While the bank it
needs stays below the bank that gives the vehicle's turn-rate limit, the check passes; beyond
that, with the limiter lifted, the autopilot banks up to the airframe's maximum and the turn rate
overshoots the limit for a few seconds at every waypoint (the *time over limit* column grows with
the step). Cross-track error grows too: the coarser the polygon, the further the fly-by turns cut
inside its corners. The threshold printed above is the largest turning step this airframe and
turn-rate limit tolerate in waypoint mode; the planner's default (10°) should sit below it, or the
mission should be flown on the arcs (`sim.follow = "arcs"`)."""
    ),
    new_markdown_cell(
        """\
## Across airframes: the turn-rate limit against speed

Every card's derived turn-rate limit g·tan(φmax)/V over its speed band (a card may give its own
value instead). The slow, light airframes turn fastest; a jet at 300 m/s turns at 1–2 °/s with the
same 30° bank, in a radius of kilometres."""
    ),
    new_code_cell(
        """\
import numpy as np

from flightcheck.airframe import get_airframe, known_airframes

fig, ax = plt.subplots(figsize=(7, 3.8))
for name in known_airframes():
    af = get_airframe(name)
    v = np.linspace(af.min_speed_mps, af.max_speed_mps, 30)
    ax.plot(v, [af.turn_rate_limit_dps(x) for x in v], label=f"{name} ({af.max_bank_deg:g}°)")
ax.set_xscale("log")
ax.set_xlabel("airspeed [m/s]")
ax.set_ylabel("turn-rate limit [deg/s]")
ax.legend(fontsize=8, ncol=2)
fig.tight_layout()
for name in known_airframes():
    af = get_airframe(name)
    lo, hi = af.turn_rate_limit_dps(af.max_speed_mps), af.turn_rate_limit_dps(af.min_speed_mps)
    print(f"{name:10s} {af.min_speed_mps:5.0f}–{af.max_speed_mps:3.0f} m/s: "
          f"{lo:5.2f}–{hi:5.2f} deg/s")"""
    ),
    new_markdown_cell(
        """\
## Across airframes: where the check bites against the turning step

The same study flown by several airframes (`--vary vehicle.*.airframe=a,b,c` with the turning
step): the vehicle's own 4 °/s limit is kept, so the airframes differ in the speed they fly it at
and in how hard their autopilots turn at a fly-by waypoint. `FLIGHTCHECK_NB_AIRFRAMES` and
`FLIGHTCHECK_NB_AIRFRAME_VARY` set the grid (the tests set a tiny one)."""
    ),
    new_code_cell(
        """\
AIRFRAMES = os.environ.get("FLIGHTCHECK_NB_AIRFRAMES", "c172x,c182,J3Cub")
STEPS = os.environ.get("FLIGHTCHECK_NB_AIRFRAME_VARY", "planner.turn_step_deg=5:30:5")
by_airframe = [parse_vary(f"vehicle.*.airframe={AIRFRAMES}", base), parse_vary(STEPS, base)]
grid = build_grid(base, by_airframe)
arows = sweep_rows(grid, run_tasks(fly_tasks([c.scenario for c in grid]), jobs=JOBS))
AKEY, SKEY = by_airframe[0].key, by_airframe[1].key
cols = [AKEY, SKEY, "max_turn_rate_dps", "max_bank_deg", "xtrack_max_m", "passed", "failing"]
print(format_table(cols, [[r[c] if r[c] is not None else "-" for c in cols] for r in arows]))

fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
for name in by_airframe[0].values:
    mine = [r for r in arows if r[AKEY] == name]
    for ax, metric in zip(axes, ["max_turn_rate_dps", "max_bank_deg"]):
        ax.plot([r[SKEY] for r in mine], [r[metric] for r in mine], marker="o", label=name)
        ax.set_xlabel(SKEY)
        ax.set_ylabel(metric)
axes[0].axhline(arows[0]["turn_rate_limit_dps"], ls="--", color="tab:orange", label="limit + 5 %")
axes[0].legend()
fig.tight_layout()
for name in by_airframe[0].values:
    mine = sorted((r for r in arows if r[AKEY] == name), key=lambda r: r[SKEY])
    fails = [r[SKEY] for r in mine if not r["pass_turn_rate"]]
    print(f"{name}: turn_rate " + (f"first fails at a {fails[0]:g}° turning step" if fails
                                   else "passes at every turning step flown"))"""
    ),
]

LOG_REVIEW = [
    new_markdown_cell(
        """\
# Log review: one run from its MCAP log alone

Opens a flightcheck run log (the scenario and the plan are attachments, the traces the
`/<vehicle>/state` messages), recomputes every check, compares with the verdict the run wrote,
plots the traces, and hands the run to Rerun as an `.rrd` file.

Inputs from the environment: `FLIGHTCHECK_NB_LOG` (an MCAP written by `flightcheck fly -o` or
`regress --out`; when unset, the notebook flies the small study base in `tests/data` and logs it),
`FLIGHTCHECK_NB_RRD` (where to save the Rerun recording)."""
    ),
    new_code_cell(
        FIND_REPO
        + """\
import tempfile

WORK = Path(tempfile.mkdtemp(prefix="flightcheck-review-"))
LOG = os.environ.get("FLIGHTCHECK_NB_LOG", "")
RRD = os.environ.get("FLIGHTCHECK_NB_RRD", str(WORK / "run.rrd"))"""
    ),
    new_code_cell(
        """\
from flightcheck.run import run_scenario
from flightcheck.scenario.load import load_scenario

if not LOG:  # no log given: fly a small scenario and log it
    LOG = str(WORK / "run.mcap")
    run_scenario(load_scenario(REPO / "tests" / "data" / "study-turn-step.toml"), log_path=LOG)
print(LOG, os.path.getsize(LOG), "bytes")"""
    ),
    new_markdown_cell("## Read the log and recompute the checks"),
    new_code_cell(
        """\
from flightcheck.checks.suite import check_run
from flightcheck.cli._common import format_table
from flightcheck.log.reader import read_run

log = read_run(LOG)
verdict = check_run(log.scenario, log.plan, log.traces, truncated=log.truncated)
print(f"scenario {log.scenario.name!r}, {len(log.traces)} vehicle(s), truncated={log.truncated}")
rows = [[c.vehicle or "mission", c.check, "pass" if c.passed else "FAIL", c.value, c.limit, c.unit]
        for c in verdict.checks]
print(format_table(["vehicle", "check", "result", "value", "limit", "unit"], rows))
if log.verdict is not None:
    same = log.verdict == verdict
    print("recomputed verdict equals the logged one:", same)
else:
    print("the log holds no verdict (the run did not finish writing)")"""
    ),
    new_markdown_cell("## The track, and the traces the checks judge"),
    new_code_cell(
        """\
%matplotlib inline
import math

import matplotlib.pyplot as plt
import numpy as np

fig, ax = plt.subplots(figsize=(6.5, 6.5))
for sam in log.scenario.sams:
    m = log.scenario.planner.safety_margin
    ax.add_patch(plt.Circle(sam.position_m, sam.range_m, color="tab:red", alpha=0.25))
    ax.add_patch(plt.Circle(sam.position_m, sam.safe_radius_m(m), fill=False, ls="--",
                            color="tab:red"))
for vp in log.plan.vehicles:
    wp = np.array(vp.waypoints_m)
    ax.plot(wp[:, 0], wp[:, 1], "k.:", lw=0.8, label=f"{vp.vehicle_id} turning steps")
for tr in log.traces:
    ax.plot(tr.east_m, tr.north_m, lw=1.5, label=f"{tr.vehicle_id} flown")
for t in log.scenario.targets:
    ax.plot(*t.position_m, "g*", ms=12)
ax.set_aspect("equal")
ax.set_xlabel("east [m]")
ax.set_ylabel("north [m]")
ax.legend(fontsize=8)"""
    ),
    new_code_cell(
        """\
limits = {c.vehicle: c.limit for c in verdict.checks if c.check == "turn_rate"}
fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
for tr in log.traces:
    axes[0].plot(tr.t_s, np.degrees(tr.heading_rate_rps), lw=0.8, label=f"{tr.vehicle_id} heading")
    axes[0].plot(tr.t_s, np.degrees(tr.turn_rate_rps), lw=0.8, label=f"{tr.vehicle_id} track")
    axes[1].plot(tr.t_s, np.degrees(tr.bank_rad), lw=0.8, label=tr.vehicle_id)
    axes[2].plot(tr.t_s, tr.xtrack_m, lw=0.8, label=tr.vehicle_id)
    axes[3].plot(tr.t_s, tr.sam_clearance_m, lw=0.8, label=tr.vehicle_id)
for lim in limits.values():
    if math.isfinite(lim):
        for sign in (1, -1):
            axes[0].axhline(sign * lim, ls="--", color="tab:orange")
axes[3].axhline(0.0, ls="--", color="tab:red")
for ax, label in zip(axes, ["rate [deg/s]", "bank [deg]", "cross-track [m]", "clearance [m]"]):
    ax.set_ylabel(label)
    ax.legend(fontsize=7, loc="upper right")
axes[-1].set_xlabel("simulated time [s]")
fig.tight_layout()"""
    ),
    new_markdown_cell("## Hand it to Rerun"),
    new_code_cell(
        """\
from flightcheck.view.recording import recording_from_log, save_rrd

save_rrd(recording_from_log(log), RRD)
print(f"saved {RRD} ({os.path.getsize(RRD)} bytes): open it with `rerun {RRD}`")"""
    ),
]

CAMPAIGN_STUDY = [
    new_markdown_cell(
        """\
# Campaign study: how often does the turn-rate limit hold, against the wind?

A sweep says *where* a check starts to fail on a grid; a campaign says *how often* it holds
when the conditions are drawn at random, with a confidence interval. Here one vehicle flies a
short mission past one SAM site on the plan's turning steps (waypoint mode, turn-rate limiter
lifted, a vehicle turn-rate limit of 5 °/s), in a steady wind whose speed is drawn per run, with
light turbulence whose seed is drawn per run. The campaign is flown once per airframe, and the
`turn_rate` check's pass probability is plotted against the wind speed, binned, with
Clopper–Pearson intervals.

Inputs from the environment (the tests set a tiny campaign): `FLIGHTCHECK_NB_SCENARIO`,
`FLIGHTCHECK_NB_RUNS` (runs per airframe), `FLIGHTCHECK_NB_AIRFRAMES`, `FLIGHTCHECK_NB_WIND`
(the wind speed's distribution), `FLIGHTCHECK_NB_JOBS`."""
    ),
    new_code_cell(
        FIND_REPO
        + """\
import tempfile

SCENARIO = os.environ.get(
    "FLIGHTCHECK_NB_SCENARIO", str(REPO / "tests" / "data" / "campaign-tiny.toml")
)
RUNS = int(os.environ.get("FLIGHTCHECK_NB_RUNS", "60"))
AIRFRAMES = os.environ.get("FLIGHTCHECK_NB_AIRFRAMES", "aerosonde,c172x").split(",")
WIND = os.environ.get("FLIGHTCHECK_NB_WIND", "uniform(0,12)")
JOBS = int(os.environ.get("FLIGHTCHECK_NB_JOBS", "2"))
WORK = Path(tempfile.mkdtemp(prefix="flightcheck-campaign-"))"""
    ),
    new_markdown_cell(
        "## One campaign per airframe (`flightcheck campaign`'s library function, one cluster)"
    ),
    new_code_cell(
        """\
import pyarrow.parquet as pq

from flightcheck.batch.campaign import check_draws, make_spec, run_campaign
from flightcheck.batch.engine import dask_client
from flightcheck.scenario.load import load_scenario

base = load_scenario(SCENARIO)
tables, summaries = {}, {}
with dask_client(jobs=JOBS) as client:
    for airframe in AIRFRAMES:
        disperse = [f"vehicle.*.airframe={airframe}", "planner.turn_step_deg=20",
                    f"wind.speed_mps={WIND}"]
        spec = make_spec(base, disperse, ["turn_rate>=0.9"], runs=RUNS, seed=1)
        check_draws(spec)
        result = run_campaign(spec, str(WORK / airframe), client=client, plots=False)
        summaries[airframe] = result.summary
        tables[airframe] = pq.read_table(WORK / airframe / "campaign.parquet").to_pylist()
for airframe, doc in summaries.items():
    turn = next(c for c in doc["checks"] if c["check"] == "turn_rate")
    (req,) = doc["requirements"]
    print(f"{airframe}: turn_rate passes in {turn['passes']} of {turn['judged']} runs "
          f"(95 % interval {turn['ci_low']:.2f}–{turn['ci_high']:.2f}); "
          f"turn_rate>=0.9: {req['decision']}")"""
    ),
    new_markdown_cell("## The pass probability against the wind speed"),
    new_code_cell(
        """\
%matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

from flightcheck.batch.stats import clopper_pearson

speeds = [r["wind.speed_mps"] for rows in tables.values() for r in rows]
edges = np.linspace(min(speeds), max(speeds) + 1e-9, 5)
fig, ax = plt.subplots(figsize=(7, 3.8))
for k, (airframe, rows) in enumerate(tables.items()):
    x, y, lo, hi = [], [], [], []
    for a, b in zip(edges[:-1], edges[1:]):
        mine = [r["pass_turn_rate"] for r in rows if a <= r["wind.speed_mps"] < b]
        judged = [p for p in mine if p is not None]
        if not judged:
            continue
        passes = sum(judged)
        low, high = clopper_pearson(passes, len(judged), 0.95)
        x.append((a + b) / 2 + 0.1 * k)
        y.append(passes / len(judged))
        lo.append(passes / len(judged) - low)
        hi.append(high - passes / len(judged))
    ax.errorbar(x, y, yerr=[lo, hi], fmt="o-", capsize=3, label=airframe)
ax.set_ylim(-0.03, 1.03)
ax.set_xlabel("wind speed [m/s] (bins)")
ax.set_ylabel("P(turn_rate passes)")
ax.legend()
fig.tight_layout()
for airframe, rows in tables.items():
    worst = min(rows, key=lambda r: r["margin_turn_rate"] if r["margin_turn_rate"] is not None
                else -np.inf)
    print(f"{airframe}: smallest turn_rate margin {worst['margin_turn_rate']:+.2f} deg/s "
          f"at {worst['wind.speed_mps']:.1f} m/s of wind (run {worst['index']})")"""
    ),
    new_markdown_cell(
        """\
## What it says

The planner enlarges every turn by (1 + w/V)² for a steady wind w, so that a minimum-radius arc
flown downwind still needs no more than the turn capability. On the turning steps a fly-by turn
cuts the corner on a radius the guidance sets, not the arc's; in calm air that turn exceeds the
5 °/s limit, and the stronger the wind, the wider the polygon the planner lays and the gentler
the fly-by turns. The slower Aerosonde (25 m/s) gains most from a given wind (w/V is larger):
its pass probability rises with the wind sooner than the c172x's (with the defaults, 60 runs
each at 0–12 m/s: the Aerosonde passes in 44 and fails only below 2.8 m/s; the c172x passes in
17, none below 6.2 m/s, and fails up to 9.1 m/s). Each point rests on the runs
in its bin: the intervals say how little a handful of runs shows; `flightcheck campaign
--until-decided --require "turn_rate>=0.9"` flies until the answer is known at the stated
confidence (docs/batch.md)."""
    ),
]


def write(name: str, cells: list[nbformat.NotebookNode]) -> Path:
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nb.metadata["language_info"] = {"name": "python"}
    for i, cell in enumerate(nb.cells):
        cell["id"] = f"{Path(name).stem.replace('_', '-')}-{i}"  # stable ids: clean diffs
    nbformat.validate(nb)
    path = HERE / name
    nbformat.write(nb, path)
    return path


def main() -> None:
    for name, cells in (
        ("turn_rate_study.ipynb", TURN_RATE_STUDY),
        ("log_review.ipynb", LOG_REVIEW),
        ("campaign_study.ipynb", CAMPAIGN_STUDY),
    ):
        print(write(name, cells))


if __name__ == "__main__":
    main()
