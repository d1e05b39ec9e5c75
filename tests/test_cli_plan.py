"""``flightcheck plan``: the table, the ``flightcheck.plan/1`` JSON (issue 2 §4) and the figure."""

from __future__ import annotations

import itertools
import json
import math
import os
import stat
from pathlib import Path
from typing import Any

import pytest

from conftest import SCENARIOS_DIR, scenario_files
from flightcheck.cli import main
from flightcheck.plan import plan_from_dict
from flightcheck.planning.timing import path_time_s
from flightcheck.planning.vehicles import steady_wind
from flightcheck.scenario.load import load_scenario

VEHICLE_KEYS = {
    "id",
    "target",
    "length_m",
    "threat",
    "cost",
    "speed_mps",
    "eta_s",
    "loiter_m",
    "altitude",
    "deconfliction",
    "segments",
    "waypoints",
}
HEADER = ("vehicle", "target", "length km", "threat", "cost", "speed m/s", "ETA s", "loiter")


def segment_length(seg: dict[str, Any]) -> float:
    """A segment's length from its JSON geometry alone (independent of the records)."""
    if seg["kind"] == "line":
        return math.dist(seg["start"], seg["end"])
    assert seg["kind"] == "arc"
    return float(seg["radius_m"]) * math.radians(seg["sweep_deg"])


@scenario_files()
def test_plan_writes_table_json_and_png(
    scenario_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_json, out_png = tmp_path / "plan.json", tmp_path / "plan.png"
    code = main(["plan", str(scenario_path), "-o", str(out_json), "--png", str(out_png)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert captured.err == ""
    scenario = load_scenario(scenario_path)
    lines = captured.out.splitlines()
    assert all(h in lines[0] for h in HEADER)
    for v in scenario.vehicles:
        assert any(line.split()[:1] == [v.id] for line in lines[2:])
    assert "rendezvous:" in captured.out

    doc = json.loads(out_json.read_text(encoding="utf-8"))
    assert set(doc) == {"format", "scenario", "rendezvous_time_s", "vehicles", "separation"}
    assert doc["format"] == "flightcheck.plan/1"
    assert doc["scenario"] == scenario.name
    assert [v["id"] for v in doc["vehicles"]] == [v.id for v in scenario.vehicles]
    k = scenario.planner.threat_weight
    target_ids = {t.id for t in scenario.targets}
    for v, vehicle in zip(doc["vehicles"], scenario.vehicles, strict=True):
        assert set(v) == VEHICLE_KEYS
        assert v["target"] in target_ids
        if vehicle.target is not None:
            assert v["target"] == vehicle.target
        segs = v["segments"]
        assert math.isclose(v["length_m"], math.fsum(segment_length(s) for s in segs), rel_tol=1e-9)
        assert math.isclose(v["cost"], k * v["threat"] + (1 - k) * v["length_m"], rel_tol=1e-9)
        assert v["threat"] >= 0 and v["loiter_m"] >= 0 and v["speed_mps"] > 0
        assert math.dist(segs[0]["start"], vehicle.position_m) < 1e-6
        assert math.dist(segs[-1]["end"], scenario.target(v["target"]).position_m) < 1e-6
        for a, b in itertools.pairwise(segs):
            assert math.dist(a["end"], b["start"]) < 1e-6
        for s in segs:
            assert set(s) >= {"kind", "start", "end"}
            if s["kind"] == "arc":
                assert s["turn"] in ("left", "right") and s["sweep_deg"] > 0
                assert {"center", "radius_m"} <= set(s)
        assert v["waypoints"][0] == segs[0]["start"] and v["waypoints"][-1] == segs[-1]["end"]
        assert all(len(w) == 2 for w in v["waypoints"])
    if scenario.mission.rendezvous:
        T = doc["rendezvous_time_s"]
        assert all(math.isclose(v["eta_s"], T) for v in doc["vehicles"])
        assert f"T = {T:.1f} s" in captured.out
    else:
        assert doc["rendezvous_time_s"] is None
    back = plan_from_dict(doc)
    for vp in back.vehicles:  # the ETA is the path flown at the planned airspeed in the wind
        flown = path_time_s(vp.segments, airspeed_mps=vp.speed_mps, wind=steady_wind(scenario))
        assert math.isclose(vp.eta_s, flown, rel_tol=1e-9)
    assert [round(v.length_m, 6) for v in back.vehicles] == [
        round(v["length_m"], 6) for v in doc["vehicles"]
    ]

    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out_png.stat().st_size > 20_000  # a real figure, not an empty canvas
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json", "plan.png"]


def test_plan_without_outputs_prints_only(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plan", str(SCENARIOS_DIR / "direct-line.toml")]) == 0
    out = capsys.readouterr().out
    assert "uav1" in out and "wrote" not in out


def test_unserved_targets_are_reported(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "few.toml"
    path.write_text(
        'name = "few"\n[[vehicle]]\nid = "u1"\nposition_m = [0.0, 0.0]\n'
        '[[target]]\nid = "t1"\nposition_m = [9000.0, 0.0]\n'
        '[[target]]\nid = "t2"\nposition_m = [30000.0, 0.0]\n',
        encoding="utf-8",
    )
    assert main(["plan", str(path)]) == 0
    out = capsys.readouterr().out
    assert "unserved targets (fewer vehicles than targets): t2" in out


def test_infeasible_is_one_line_exit_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ring = "".join(
        f'[[sam]]\nid = "s{i}"\nposition_m = [{10000 + 3000 * math.cos(a):.3f}, '
        f"{3000 * math.sin(a):.3f}]\nrange_m = 1200.0\n"
        for i, a in enumerate(2 * math.pi * j / 8 for j in range(8))
    )
    path = tmp_path / "ring.toml"
    path.write_text(
        'name = "ring"\n[[vehicle]]\nid = "u1"\nposition_m = [0.0, 0.0]\n'
        '[[target]]\nid = "t1"\nposition_m = [10000.0, 0.0]\n' + ring,
        encoding="utf-8",
    )
    out_json, out_png = tmp_path / "plan.json", tmp_path / "plan.png"
    code = main(["plan", str(path), "-o", str(out_json), "--png", str(out_png)])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err
    assert lines[0].startswith(f'error: {path}: vehicle[0] "u1": no path to any target')
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ring.toml"]


def test_output_into_missing_directory_is_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "no" / "plan.json"
    assert main(["plan", str(SCENARIOS_DIR / "direct-line.toml"), "-o", str(target)]) == 2
    assert capsys.readouterr().err.startswith(f"error: {target}: no such directory")
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_outputs_honour_the_umask(umask: int, tmp_path: Path) -> None:
    """plan -o/--png, export and fly -o/--json write files as any program does: 0666 less the
    umask (no 0600 left over from a temporary file)."""
    scenario = str(SCENARIOS_DIR / "direct-line.toml")
    old = os.umask(umask)
    try:
        assert main(["plan", scenario, "-o", str(tmp_path / "p.json"),
                     "--png", str(tmp_path / "p.png")]) == 0  # fmt: skip
        assert main(["export", scenario, "--out", str(tmp_path / "m")]) == 0
        assert main(["export", str(tmp_path / "p.json"), "--scenario", scenario,
                     "--out", str(tmp_path / "m2"), "--firmware", "px4"]) == 0  # fmt: skip
        if umask == 0o027:  # one flight: fly -o .npz (a temporary file renamed) and --json
            assert main(["fly", scenario, "-o", str(tmp_path / "r.npz"),
                         "--json", str(tmp_path / "r.json")]) == 0  # fmt: skip
    finally:
        os.umask(old)
    written = [tmp_path / "p.json", tmp_path / "p.png", *sorted((tmp_path / "m").iterdir()),
               *sorted((tmp_path / "m2").iterdir()), *sorted(tmp_path.glob("r.*"))]  # fmt: skip
    assert len(written) == (8 if umask == 0o027 else 6)
    for path in written:
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask, path
    assert not list(tmp_path.glob(".tmp-*")) and not list((tmp_path / "m").glob(".tmp-*"))
