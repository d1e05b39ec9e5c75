"""No input reaches a traceback, a half-written file or the OOM killer.

- random edits of a valid scenario (targets onto starts, vehicles onto each other, points on a
  safe circle's edge, piled and concentric sites, radars on the path, tiny and huge ranges, odd
  ids…): ``plan`` either plans, and every planned flight can start, or refuses in one line;
- a plan the flight loop cannot start on is a failed run with its reason, not an exception;
- the planner's memory is bounded: a field whose graph could exceed the budget is refused in one
  line before it allocates (20 000 sites stay within a few tens of MB), the budget is settable,
  and the blockwise graph is exactly the graph made in one block.
"""

from __future__ import annotations

import dataclasses
import math
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from flightcheck.cli import main
from flightcheck.flight.vehicle import fly_vehicle, initial_condition, make_tracker
from flightcheck.geometry import Line
from flightcheck.plan import MissionPlan, VehiclePlan
from flightcheck.planning import budget, field, threat
from flightcheck.planning.budget import FieldTooLarge, graph_bytes, parse_size
from flightcheck.planning.graph import TangentGraph
from flightcheck.planning.mission import plan_mission
from flightcheck.planning.paths import zones_for
from flightcheck.scenario.airframes import vehicle_airframe
from flightcheck.scenario.load import parse_scenario
from flightcheck.scenario.model import (
    PlannerSettings,
    Radar,
    Sam,
    Scenario,
    Target,
    ThreatModel,
    Vehicle,
)
from flightcheck.trace import EndReason
from test_scenario import BASE

# --------------------------------------------------------------------------------------------
# a fuzz over random scenario edits

VEHICLES = {"u1": (0.0, 0.0), "u2": (0.0, 5000.0)}
TARGETS = {"t1": (20000.0, 0.0), "t2": (20000.0, 5000.0)}
SITES = {"s1": ((8000.0, 3000.0), 2000.0), "s2": ((14000.0, -3000.0), 1500.0)}
OFFSETS = [0.0, 1e-9, 0.5, 10.0, 49.9, 50.0, 149.9, 150.0, 151.0, 400.0, 1500.0]
ODD_IDS = ["ü", "a/b", "../x", ".t", "x" * 64, "x" * 65, "a b", "ok-1.2_3", "", " ", "\u2708"]


def _vec(p: tuple[float, float]) -> str:
    return f"[{p[0]!r}, {p[1]!r}]"


@st.composite
def edits(draw: st.DrawFn) -> list[tuple[str, str]]:
    """One to three (old text, new text) edits of ``BASE``."""
    out = []
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(
            ["target-near-start", "vehicle-near-vehicle", "on-safe-edge", "pile", "radar-on",
             "range", "heading", "popup-on", "margin", "turn-step", "id"]
        ))  # fmt: skip
        ang = draw(st.floats(0.0, math.tau))
        off = draw(st.sampled_from(OFFSETS))
        u = draw(st.sampled_from(sorted(VEHICLES)))
        start = VEHICLES[u]
        near = (start[0] + off * math.cos(ang), start[1] + off * math.sin(ang))
        if kind == "target-near-start":
            t = draw(st.sampled_from(sorted(TARGETS)))
            out.append(
                (
                    f'id = "{t}"\nposition_m = {_vec(TARGETS[t])}',
                    f'id = "{t}"\nposition_m = {_vec(near)}',
                )
            )
        elif kind == "vehicle-near-vehicle":
            other = "u2" if u == "u1" else "u1"
            out.append(
                (
                    f'id = "{other}"\nposition_m = {_vec(VEHICLES[other])}',
                    f'id = "{other}"\nposition_m = {_vec(near)}',
                )
            )
        elif kind == "on-safe-edge":  # a start or a target on site s1's safe circle, ±1 nm
            (cx, cy), rng = SITES["s1"]
            r = rng * 1.1 + draw(st.sampled_from([-1e-9, 0.0, 1e-9, 1e-3]))
            edge = (cx + r * math.cos(ang), cy + r * math.sin(ang))
            who = draw(st.sampled_from(["u1", "t1"]))
            old = VEHICLES.get(who) or TARGETS[who]
            out.append(
                (
                    f'id = "{who}"\nposition_m = {_vec(old)}',
                    f'id = "{who}"\nposition_m = {_vec(edge)}',
                )
            )
        elif kind == "pile":  # sites on one spot: equal, concentric, barely apart
            (cx, cy), rng = SITES["s2"]
            extra = ""
            for k in range(draw(st.integers(1, 4))):
                at = (cx + k * draw(st.sampled_from([0.0, 1e-9, 1.0])), cy)
                scale = draw(st.sampled_from([1.0, 0.5, 1.0 + 1e-12, 1.5]))
                extra += (
                    f'\n[[sam]]\nid = "q{k}"\nposition_m = {_vec(at)}\nrange_m = {rng * scale!r}\n'
                )
            out.append(("\n[[radar]]", extra + "\n[[radar]]"))
        elif kind == "radar-on":
            out.append(("position_m = [10000.0, 10000.0]", f"position_m = {_vec(near)}"))
        elif kind == "range":
            value = draw(st.sampled_from([1e-3, 1.0, 1e5, 1e7]))
            out.append(("range_m = 1000.0", f"range_m = {value!r}"))
        elif kind == "heading":
            out.append(("heading_deg = 90.0", f"heading_deg = {draw(st.floats(-720, 720))!r}"))
        elif kind == "popup-on":
            out.append(("position_m = [12000.0, 6000.0]", f"position_m = {_vec(near)}"))
        elif kind == "margin":
            out.append(
                ("safety_margin = 0.1", f"safety_margin = {draw(st.sampled_from([0.0, 5.0]))!r}")
            )
        elif kind == "turn-step":
            out.append(
                (
                    "turn_step_deg = 10.0",
                    f"turn_step_deg = {draw(st.sampled_from([1e-3, 0.1, 180.0]))!r}",
                )
            )
        else:
            ident = draw(st.sampled_from(sorted({*VEHICLES, *TARGETS, *SITES})))
            out.append((f'id = "{ident}"', f'id = "{draw(st.sampled_from(ODD_IDS))}"'))
    return out


@pytest.mark.slow
@settings(
    max_examples=200,
    deadline=None,
    derandomize=True,  # the same examples every run: a failure is reproducible
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(changes=edits())
def test_random_scenario_edits_plan_or_are_refused_in_one_line(
    changes: list[tuple[str, str]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = BASE
    for old, new in changes:
        text = text.replace(old, new, 1)
    path = tmp_path / "x.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "plan.json"
    out.unlink(missing_ok=True)
    code = main(["plan", str(path), "-o", str(out)])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    event(f"exit {code}: " + (captured.err.split(": ")[2][:40] if code == 2 else "planned"))
    if code == 2:
        assert len(captured.err.splitlines()) == 1 and captured.err.startswith("error: ")
        assert not out.exists()
        return
    assert code == 0 and out.exists(), captured.err
    scenario = parse_scenario(text, str(path))
    plan = plan_mission(scenario)
    frame = scenario.origin.local_frame()
    for vp in plan.vehicles:  # and the flight loop can start on every planned path
        vehicle = scenario.vehicle(vp.vehicle_id)
        assert make_tracker(scenario, vp).segments
        initial_condition(scenario, vehicle, vp, frame, vehicle_airframe(scenario, vehicle))


# --------------------------------------------------------------------------------------------
# a plan the flight loop cannot start on


def test_a_plan_with_nothing_to_fly_is_a_failed_run_not_an_exception() -> None:
    sc = Scenario(
        name="zero",
        vehicles=(Vehicle("u1", (0.0, 0.0)),),
        targets=(Target("t1", (0.0, 0.0)),),
    )  # built in code: the loader refuses a target at the start
    vp = VehiclePlan("u1", "t1", (Line((0.0, 0.0), (0.0, 0.0)),), ((0.0, 0.0), (0.0, 0.0)),
                     0.0, 0.0, 50.0, 0.0)  # fmt: skip
    tr = fly_vehicle(sc, MissionPlan("zero", (vp,), None), "u1")
    assert tr.end.reason is EndReason.ERROR and tr.n_samples == 0
    assert "cannot start the flight" in tr.end.detail and "non-zero length" in tr.end.detail


# --------------------------------------------------------------------------------------------
# the planner's memory budget


def _field(n: int, *, cover: float = 0.12, seed: int = 0) -> tuple[list[Sam], float]:
    rng = np.random.default_rng(seed)
    side = math.sqrt(n * math.pi * 3000.0**2 / cover)
    xy = rng.uniform(0.0, side, (n, 2))
    r = rng.uniform(1500.0, 4000.0, n)
    return [
        Sam(f"s{i}", (float(x), float(y)), float(q))
        for i, ((x, y), q) in enumerate(zip(xy, r, strict=True))
    ], side


def test_sizes_parse() -> None:
    assert parse_size("2G") == 2 * 2**30 and parse_size("512M") == 512 * 2**20
    assert parse_size("1.5GB") == int(1.5 * 2**30) and parse_size("1000") == 1000
    assert parse_size("50%") == budget.machine_memory_bytes() // 2
    for bad in ("lots", "0", "-1G", "150%", ""):
        with pytest.raises(ValueError):
            parse_size(bad)


def test_a_huge_field_is_refused_in_one_line_before_it_allocates() -> None:
    sams, side = _field(20_000)
    sc = Scenario(
        name="huge",
        sams=tuple(sams),
        vehicles=(Vehicle("u1", (-5000.0, side / 2), heading_deg=90.0),),
        targets=(Target("t1", (side + 5000.0, side / 2)),),
    )
    tracemalloc.start()
    try:
        with pytest.raises(FieldTooLarge) as info:
            plan_mission(sc)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    msg = str(info.value)
    assert len(msg.splitlines()) == 1 and msg.startswith("huge: planner: 20000 SAM sites (")
    assert "over the memory budget of" in msg and budget.ENV in msg
    assert peak < 64 * 2**20, f"{peak / 2**20:.0f} MB traced before the refusal"


def test_the_budget_is_settable_and_refusal_is_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    sams, side = _field(300)
    lines = ['name = "field"', 'description = "300 sites"']
    lines += [
        f'[[sam]]\nid = "{s.id}"\nposition_m = {_vec(s.position_m)}\nrange_m = {s.range_m!r}'
        for s in sams
    ]
    lines += [f'[[vehicle]]\nid = "u1"\nposition_m = {_vec((-5000.0, side / 2))}']
    lines += [f'[[target]]\nid = "t1"\nposition_m = {_vec((side + 5000.0, side / 2))}']
    path = tmp_path / "field.toml"
    path.write_text("\n\n".join(lines) + "\n")
    out = tmp_path / "plan.json"
    monkeypatch.setenv(budget.ENV, "100M")  # 300 circles: a bound of about 0.4 GB
    assert main(["plan", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}: planner: 300 SAM sites (")
    assert "over the memory budget of 100 MB" in err[0] and not out.exists()
    monkeypatch.delenv(budget.ENV)
    assert main(["plan", str(path), "--memory-budget", "1G", "-o", str(out)]) == 0
    assert out.exists()
    assert main(["plan", str(path), "--memory-budget", "lots"]) == 2
    assert capsys.readouterr().err.splitlines()[-1].startswith("error: --memory-budget 'lots'")


def test_the_bound_holds_on_a_sparse_field() -> None:
    """Nearly every bitangent clear (the worst case per circle): the graph and a query take
    less than the bound says."""
    sams, side = _field(150, cover=0.0005)
    zones = zones_for(sams, 0.1)
    radars = [Radar(f"r{k}", (side * k / 4, side / 2), 15000.0) for k in range(5)]
    tracemalloc.start()
    try:
        g = TangentGraph(zones, radars, PlannerSettings(), min_turn_radius_m=679.0)
        g.shortest((-2000.0, side / 2), (side + 2000.0, side / 2), start_course_rad=1.0)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    m = len(g.field.live_circles)
    assert len(g.base.bitangents.length_m) > 0.7 * 4 * m * (m - 1)  # (both ways) mostly clear
    assert (
        peak - budget.BYTES_FIXED
        < graph_bytes(m, len(g.base.overlap_markers.circle)) - budget.BYTES_FIXED
    )
    assert g.bound_bytes == graph_bytes(m, len(g.base.overlap_markers.circle))


@pytest.mark.parametrize("model", ["exact", "paper"])
def test_the_blockwise_graph_is_the_graph_made_in_one_block(
    model: ThreatModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    sams, side = _field(120, cover=0.2, seed=3)
    sams += [
        dataclasses.replace(sams[0], id="dup"),
        dataclasses.replace(sams[1], id="in", range_m=900.0),
    ]
    zones = zones_for(sams, 0.1)
    radars = [Radar("r0", (side / 2, side / 2), 15000.0), Radar("r1", (0.0, side), 9000.0)]

    def build() -> tuple[TangentGraph, object]:
        settings = PlannerSettings(threat_model=model, turn_step_deg=3.0)
        g = TangentGraph(zones, radars, settings, min_turn_radius_m=679.0)
        return g, g.shortest((-2000.0, side / 2), (side + 2000.0, side / 2), start_course_rad=2.0)

    whole, path = build()
    monkeypatch.setattr(field, "BLOCK_PAIRS", 7)
    monkeypatch.setattr(field, "BLOCK_ELEMENTS", 50)
    monkeypatch.setattr(field, "KD_FROM", 10)  # the k-d tree route to the live circles
    monkeypatch.setattr(threat, "_BLOCK", 5)
    blocks, again = build()
    np.testing.assert_array_equal(blocks.field.live_circles, whole.field.live_circles)
    got = (*blocks.base.overlap_markers, *blocks.base.bitangents, *blocks.base.base_arcs)
    want = (*whole.base.overlap_markers, *whole.base.bitangents, *whole.base.base_arcs)
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a, b)
    assert again == path
    monkeypatch.setattr(field, "KD_PAIRS", 3)  # too many close pairs: the dense route again
    np.testing.assert_array_equal(build()[0].field.live_circles, whole.field.live_circles)
