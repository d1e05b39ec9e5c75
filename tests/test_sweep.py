"""Sweeps: keys and values, the grid, the two constraint studies, the table, a real Dask cluster."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from _batchkit import BANK, BANK_VARY, REPO_DIR, TURN_STEP, TURN_STEP_VARY, study
from flightcheck.batch.engine import dask_client, run_tasks
from flightcheck.batch.flights import fly_tasks
from flightcheck.batch.sweep import (
    apply_value,
    bite_lines,
    build_grid,
    parse_vary,
    sweep_rows,
    write_table,
)
from flightcheck.cli import main
from flightcheck.errors import UsageError
from flightcheck.log.reader import read_run
from flightcheck.scenario.dump import scenario_to_toml
from flightcheck.scenario.load import load_scenario, parse_scenario

# --------------------------------------------------------------------------------------------
# keys, values, grid (no flying)


@pytest.fixture(scope="module")
def client() -> Iterator[object]:
    """Two local workers for the module's sweeps."""
    with dask_client(jobs=2) as c:
        yield c


@pytest.fixture(scope="module")
def base() -> Any:
    return load_scenario(BANK)


def test_values_are_typed_by_their_field(base: Any) -> None:
    assert parse_vary("airframe.max_bank_deg=15:45:5", base).values == (
        15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0,
    )  # fmt: skip
    assert parse_vary("wind.speed_mps=0:0.3:0.1", base).values == (0.0, 0.1, 0.2, 0.3)
    assert parse_vary("wind.seed=0,5,10", base).values == (0, 5, 10)
    assert parse_vary("sim.follow=arcs,waypoints", base).values == ("arcs", "waypoints")
    assert parse_vary("sim.limit_turn_rate=true,false", base).values == (True, False)
    assert parse_vary("vehicle.uav1.altitude_m=800,1200", base).values == (800.0, 1200.0)
    assert parse_vary("mission.arrival_tolerance_s=2:4:1", base).values == (2.0, 3.0, 4.0)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("planner.turn_stepdeg=5", "no such field"),
        ("airframe.wingspan_m=3", "not a numeric airframe field"),
        ("vehicle.uav9.altitude_m=900", 'no vehicle "uav9"'),
        ("vehicle.uav1.position_m=1", "not a scalar field"),
        ("sim.follow=loops", "is not one of arcs, waypoints"),
        ("wind.seed=1.5", "is not an integer"),
        ("wind.speed_mps=fast", "is not a number"),
        ("wind.speed_mps=5:1:1", "STEP"),
        ("sim.follow=1:3:1", "needs a numeric field"),
        ("planner.turn_step_deg", "expected KEY=VALUES"),
        ("gravity=9.81", "not a scenario key"),
    ],
)
def test_a_bad_key_or_value_is_one_usage_error(base: Any, text: str, fragment: str) -> None:
    with pytest.raises(UsageError) as err:
        parse_vary(text, base)
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_sweep_bad_key_exits_2_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["sweep", str(BANK), "--vary", "airframe.max_bank=10,20", "--out", "/nonexistent"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --vary: airframe.max_bank: ")
    assert not Path("/nonexistent").exists()


def test_a_value_the_loader_refuses_is_a_usage_error_before_anything_flies(base: Any) -> None:
    for text, fragment in [
        ("airframe.max_bank_deg=30,95", "airframe.max_bank_deg=95: airframe.max_bank_deg: must be"),
        ("planner.threat_weight=1.5", "planner.threat_weight=1.5: planner.threat_weight: must be"),
        ("sim.trace_hz=7", "sim.trace_hz=7: sim.trace_hz: must be"),
    ]:
        with pytest.raises(UsageError) as err:
            build_grid(base, [parse_vary(text, base)])
        assert str(err.value).startswith(f"--vary {fragment}")


@pytest.mark.parametrize(
    "path", [*sorted(REPO_DIR.glob("scenarios/*.toml")), BANK, TURN_STEP], ids=lambda p: p.name
)
def test_every_scenario_reads_back_equal_from_its_toml(path: Path) -> None:
    s = load_scenario(path)
    back = parse_scenario(scenario_to_toml(s), str(path))
    assert back == s


def test_grid_order_keys_and_seeds(base: Any) -> None:
    varies = [parse_vary("airframe.max_bank_deg=20,30", base), parse_vary("sim.follow=arcs", base)]
    cases = build_grid(base, varies, seeds=3)
    assert [c.index for c in cases] == list(range(6))
    assert [(c.params[0][1], c.seed) for c in cases] == [
        (20.0, 0), (20.0, 1), (20.0, 2), (30.0, 0), (30.0, 1), (30.0, 2),
    ]  # fmt: skip
    assert dict(cases[4].scenario.airframe_overrides) == {"max_bank_deg": 30.0}
    assert cases[4].scenario.wind.seed == base.wind.seed + 1
    assert cases[4].scenario.sim.seed == base.sim.seed + 1
    assert cases[4].scenario.sim.follow == "arcs"
    with pytest.raises(UsageError, match="together with --seeds"):
        build_grid(base, [parse_vary("wind.seed=1,2", base)], seeds=2)
    with pytest.raises(UsageError, match="varied twice"):
        build_grid(base, [varies[0], varies[0]])


def test_apply_value_reaches_nested_records(base: Any) -> None:
    s = apply_value(base, "vehicle.*.altitude_m", 1500.0)
    assert all(v.altitude_m == 1500.0 for v in s.vehicles)
    s = apply_value(base, "popup.pop1.t_s", 5.0)
    assert s.popups[0].t_s == 5.0 and base.popups[0].t_s != 5.0  # frozen: base untouched


# --------------------------------------------------------------------------------------------
# the studies (issue 6 §5)


def _passes(rows: Any, key: str, check: str) -> dict[float, bool]:
    return {r[key]: r[f"pass_{check}"] is True for r in rows}


def _threshold(status: dict[float, bool], *, passes_below: bool) -> float:
    """The value where the check turns; asserts the status is monotone in the value."""
    values = sorted(status)
    flags = [status[v] for v in values]
    if not passes_below:
        flags = flags[::-1]
        values = values[::-1]
    assert flags[0] and not flags[-1], status
    k = flags.index(False)
    assert not any(flags[k:]), f"not monotone: {status}"
    return values[k]


@pytest.mark.slow
def test_turn_rate_fails_above_a_turning_step_and_passes_below(client: object) -> None:
    varies, _, rows = study(TURN_STEP, TURN_STEP_VARY, client)
    key = "planner.turn_step_deg"
    assert all(r["ok"] and r["end"] == "arrived" for r in rows)
    first_fail = _threshold(_passes(rows, key, "turn_rate"), passes_below=True)
    assert 5.0 < first_fail <= 30.0
    for r in rows:  # the metrics agree with the verdict
        failed = not r["pass_turn_rate"]
        assert (r["max_turn_rate_dps"] > r["turn_rate_limit_dps"]) == failed
        assert (r["time_over_limit_s"] > 0.0) == failed
    assert rows[-1]["max_turn_rate_dps"] > rows[0]["max_turn_rate_dps"]
    lines = bite_lines(list(rows), list(varies))
    assert f"turn_rate passes for {key} ≤ {first_fail - 5:g}, fails from {first_fail:g}" in lines


@pytest.mark.slow
def test_tracking_and_nfz_clearance_fail_as_the_bank_limit_falls(client: object) -> None:
    varies, _, rows = study(BANK, BANK_VARY, client)
    key = "airframe.max_bank_deg"
    assert all(r["ok"] for r in rows)
    nfz = _threshold(_passes(rows, key, "nfz_clearance"), passes_below=False)
    tracking = _threshold(_passes(rows, key, "tracking"), passes_below=False)
    assert 10.0 <= nfz < 40.0 and 10.0 <= tracking < 40.0
    for r in rows:
        assert (r["min_clearance_m"] > 0.0) == r["pass_nfz_clearance"]
    lines = bite_lines(list(rows), list(varies))
    assert any(line.startswith(f"nfz_clearance passes for {key} ≥ ") for line in lines)
    assert any(line.startswith(f"tracking passes for {key} ≥ ") for line in lines)


@pytest.mark.slow
def test_table_round_trips_through_csv_and_parquet(tmp_path: Path, client: object) -> None:
    _, _, rows = study(TURN_STEP, TURN_STEP_VARY, client)
    write_table(rows, str(tmp_path / "s.csv"), str(tmp_path / "s.parquet"))
    for table in (pq.read_table(tmp_path / "s.parquet"), pacsv.read_csv(tmp_path / "s.csv")):
        assert table.num_rows == len(rows)
        back = table.to_pylist()
        for a, b in zip(rows, back, strict=True):
            assert a["index"] == b["index"] and a["passed"] == b["passed"]
            assert math.isclose(a["planned_length_m"], b["planned_length_m"])
            assert a["planner.turn_step_deg"] == b["planner.turn_step_deg"]


@pytest.mark.slow
def test_sweep_cli_writes_table_plots_and_says_where_it_bites(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sw"
    args = ["sweep", str(TURN_STEP), "--vary", "planner.turn_step_deg=5,30", "--jobs", "2"]
    assert main([*args, "--out", str(out), "--logs"]) == 0
    printed = capsys.readouterr().out
    assert "turn_rate passes for planner.turn_step_deg ≤ 5, fails from 30" in printed
    assert {p.name for p in out.iterdir()} == {
        "sweep.csv", "sweep.parquet", "sweep_planner_turn_step_deg.png", "runs",
    }  # fmt: skip
    assert (out / "sweep_planner_turn_step_deg.png").read_bytes()[:4] == b"\x89PNG"
    # each point is a scenario file of its own, and its log reviews to the table's verdict
    rows = pq.read_table(out / "sweep.parquet").to_pylist()
    assert load_scenario(out / "runs" / "0001.toml").planner.turn_step_deg == 30.0
    for row in rows:
        log = read_run(out / "runs" / f"{row['index']:04d}.mcap")
        assert log.verdict is not None and log.verdict.passed == row["passed"]
        assert log.scenario.planner.turn_step_deg == row["planner.turn_step_deg"]


# --------------------------------------------------------------------------------------------
# a real scheduler and worker on 127.0.0.1


@pytest.mark.slow
def test_a_real_dask_cluster_gives_the_same_rows_as_the_local_one(
    external_cluster: str, client: object
) -> None:
    _, cases, local_rows = study(TURN_STEP, TURN_STEP_VARY, client)
    picked = [cases[0], cases[-1]]
    outcomes = run_tasks(fly_tasks([c.scenario for c in picked]), scheduler=external_cluster)
    remote = sweep_rows(picked, outcomes)
    assert all(r["ok"] for r in remote)
    for case, row in zip(picked, remote, strict=True):
        local = local_rows[case.index]
        assert {k: v for k, v in row.items() if k != "index"} == {
            k: v for k, v in local.items() if k != "index"
        }


def test_airframes_can_be_varied_for_every_vehicle(base: Any) -> None:
    """``vehicle.*.airframe=a,b,c``: one grid point per card, each vehicle flying it (so its
    plan turns at that card's radius); an unknown card is refused before anything flies."""
    from flightcheck.planning.vehicles import planning_vehicles

    vary = parse_vary("vehicle.*.airframe=c172x,aerosonde,c182", base)
    assert vary.values == ("c172x", "aerosonde", "c182")
    cases = build_grid(base, [vary])
    assert [c.scenario.vehicles[0].airframe for c in cases] == list(vary.values)
    radii = [planning_vehicles(c.scenario)[0].turn_radius_m for c in cases]
    assert radii[1] < radii[0] < radii[2]  # 28 m/s < 62 m/s < 68 m/s at the same 30° bank
    with pytest.raises(UsageError, match=r"airframe=no-such: vehicle\[0\]\.airframe: unknown"):
        build_grid(base, [parse_vary("vehicle.*.airframe=c172x,no-such", base)])
