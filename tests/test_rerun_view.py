"""The Rerun recording of a run, read back from its .rrd headlessly (rerun-sdk's ``RrdReader``).

A synthetic run (exact kinematics along a plan with lines and arcs; uav1 cuts into SAM s1) is
built, saved and read back: entity paths, sample counts per vehicle on ``sim_time``, the north-up
transform, violations, the text log, properties and the embedded blueprint. One real flight of
``paper-fig14`` (once per session) goes through ``flightcheck view --save``.
"""

from __future__ import annotations

import math
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pytest
from rerun import __version__ as rerun_version
from rerun.chunk import RrdReader

from flightcheck.checks.suite import check_run
from flightcheck.cli import main
from flightcheck.geometry import MAX_SAGITTA_M, Arc, Line, circle_points, segment_points
from flightcheck.view import recording as rerun_view
from flightcheck.view.layout import PLOTS

sys.path.insert(0, str(Path(__file__).parent))
from _synthetic_run import fig14_log, synthetic_run  # the helper sits beside us

RERUN = Path(sys.executable).with_name("rerun")


class Rrd:
    """The chunks of an .rrd's recording, grouped by entity path."""

    def __init__(self, path: Path) -> None:
        self.path = path
        reader = RrdReader(path)
        self.recordings = reader.recordings()
        self.blueprints = reader.blueprints()
        self.chunks: dict[str, list[Any]] = defaultdict(list)
        for ch in reader.store().stream():
            self.chunks[ch.entity_path].append(ch)
        self.blueprint_views: list[str] = []
        if self.blueprints:
            for ch in reader.store(store=self.blueprints[0]).stream():
                rb = ch.to_record_batch()
                if "ViewBlueprint:class_identifier" in rb.schema.names:
                    col = rb.column("ViewBlueprint:class_identifier").to_pylist()
                    self.blueprint_views += [v[0] if isinstance(v, list) else v for v in col]

    def rows(self, entity: str, timeline: str | None = "sim_time") -> int:
        """Rows of ``entity`` on ``timeline`` (``None``: static rows)."""
        return sum(
            ch.num_rows
            for ch in self.chunks[entity]
            if (ch.is_static if timeline is None else timeline in ch.timeline_names)
        )

    def column(self, entity: str, component: str) -> list[Any]:
        """One list of instances per row of ``entity``'s ``component``."""
        out: list[Any] = []
        for ch in self.chunks[entity]:
            rb = ch.to_record_batch()
            for name in rb.schema.names:
                if name.endswith(f":{component}") or name == component:
                    out += rb.column(name).to_pylist()
        return out

    def instances(self, entity: str, component: str) -> list[Any]:
        """Every instance of ``entity``'s ``component``, rows flattened."""
        return [x for row in self.column(entity, component) for x in (row or [])]

    @property
    def timelines(self) -> set[str]:
        return {t for chunks in self.chunks.values() for ch in chunks for t in ch.timeline_names}


@pytest.fixture(scope="module")
def run() -> tuple[Any, Any, Any, Any]:
    scenario, plan, traces = synthetic_run(2)
    return scenario, plan, traces, check_run(scenario, plan, traces)


@pytest.fixture(scope="module")
def rrd(run: tuple[Any, Any, Any, Any], tmp_path_factory: pytest.TempPathFactory) -> Rrd:
    scenario, plan, traces, verdict = run
    replans = rerun_view.replans_from_events(scenario, plan, traces)
    rec = rerun_view.build_recording(scenario, plan, traces, verdict=verdict, replans=replans)
    path = tmp_path_factory.mktemp("rrd") / "synthetic.rrd"
    rerun_view.save_rrd(rec, path)
    return Rrd(path)


def test_rrd_verifies_with_the_rerun_cli(rrd: Rrd) -> None:
    out = subprocess.run(
        [str(RERUN), "rrd", "verify", str(rrd.path)], capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr


def test_one_recording_one_timeline(rrd: Rrd) -> None:
    assert len(rrd.recordings) == 1
    assert rrd.recordings[0].application_id == "flightcheck-synthetic"
    assert rrd.timelines == {"sim_time"}  # no wall-clock log_time / log_tick


def test_static_geometry_paths(rrd: Rrd, run: tuple[Any, Any, Any, Any]) -> None:
    scenario = run[0]
    for sam in scenario.sams:
        for part in ("range", "safe", "site"):
            assert rrd.rows(f"/map/enu/sams/{sam.id}/{part}", None) == 1
            assert rrd.rows(f"/geo/sams/{sam.id}/{part}", None) == 1
    for radar in scenario.radars:
        assert rrd.rows(f"/map/enu/radars/{radar.id}/ring", None) == 1
        assert rrd.rows(f"/map/enu/radars/{radar.id}/site", None) == 1
    assert rrd.rows("/map/enu/targets", None) == 1
    for v in scenario.vehicles:
        for part in ("plan", "waypoints", "track"):
            assert rrd.rows(f"/map/enu/vehicles/{v.id}/{part}", None) == 1
        assert rrd.rows(f"/geo/vehicles/{v.id}/track", None) == 1


def test_north_is_up(rrd: Rrd) -> None:
    # The map's data stay (east, north); the view's parent mirrors y so north is drawn up.
    scale = rrd.instances("/map/enu", "scale")
    assert scale == [[1.0, -1.0, 1.0]]


def test_sample_counts_per_vehicle(rrd: Rrd, run: tuple[Any, Any, Any, Any]) -> None:
    traces = run[2]
    for tr in traces:
        n = tr.n_samples
        assert rrd.rows(f"/series/{tr.vehicle_id}/samples") == n
        assert rrd.rows(f"/map/enu/vehicles/{tr.vehicle_id}/heading") == n
        step = round(1.0 / (rerun_view.GEO_MARKER_HZ * 0.05))
        assert rrd.rows(f"/geo/vehicles/{tr.vehicle_id}/position") == math.ceil(n / step)
        scalars = rrd.column(f"/series/{tr.vehicle_id}/samples", "scalars")
        width = sum(len(p.series) for p in PLOTS)
        assert all(len(row) == width for row in scalars)
        # The first column is the ground-track turn rate in deg/s, sample for sample.
        first = np.array([row[0] for row in scalars])
        np.testing.assert_allclose(first, np.degrees(tr.turn_rate_rps))
        for key in ("turn_rate", "bank", "clearance"):
            assert rrd.rows(f"/series/{tr.vehicle_id}/limits/{key}") == 2


def test_flown_track_is_the_trace(rrd: Rrd, run: tuple[Any, Any, Any, Any]) -> None:
    for tr in run[2]:
        (strip,) = rrd.instances(f"/map/enu/vehicles/{tr.vehicle_id}/track", "strips")
        pts = np.array(strip)
        assert len(pts) == tr.n_samples
        np.testing.assert_allclose(pts[:, 0], tr.east_m, atol=0.01)  # float32 in Rerun
        np.testing.assert_allclose(pts[:, 1], tr.north_m, atol=0.01)
        (geo,) = rrd.instances(f"/geo/vehicles/{tr.vehicle_id}/track", "line_strings")
        np.testing.assert_allclose(np.array(geo), np.column_stack((tr.lat_deg, tr.lon_deg)))


def test_popup_appears_at_its_time(rrd: Rrd, run: tuple[Any, Any, Any, Any]) -> None:
    (pop,) = run[0].popups
    entity = f"/map/enu/popups/{pop.id}/range"
    assert rrd.rows(entity, None) == 0 and rrd.rows(entity) == 1
    (chunk,) = rrd.chunks[entity]
    t = chunk.to_record_batch().column("sim_time").cast(pa.int64()).to_pylist()
    assert t == [round(pop.t_s * 1e9)]


def test_replan_appears_at_its_time_from_where_the_vehicle_was(
    rrd: Rrd, run: tuple[Any, Any, Any, Any]
) -> None:
    scenario, _, traces, _ = run
    (ev,) = [e for e in traces[0].events if e.kind == "replan"]
    for entity in ("/map/enu/vehicles/uav1/replan", "/map/enu/vehicles/uav1/replans"):
        assert rrd.rows(entity, None) == 0 and rrd.rows(entity) == 1
        (chunk,) = rrd.chunks[entity]
        t = chunk.to_record_batch().column("sim_time").cast(pa.int64()).to_pylist()
        assert t == [round(ev.t_s * 1e9)]
    (strip,) = rrd.instances("/map/enu/vehicles/uav1/replan", "strips")
    i = int(np.searchsorted(traces[0].t_s, ev.t_s))
    here = (traces[0].east_m[i], traces[0].north_m[i])
    np.testing.assert_allclose(strip[0], here, atol=0.01)
    np.testing.assert_allclose(strip[-1], scenario.target("t1").position_m, atol=0.01)
    assert "/map/enu/vehicles/uav2/replan" not in rrd.chunks


def test_violations_where_they_happened(rrd: Rrd, run: tuple[Any, Any, Any, Any]) -> None:
    s1 = run[0].sams[0]
    pts = rrd.instances("/map/enu/violations/uav1/nfz", "positions")
    d = np.hypot(np.array(pts)[:, 0] - s1.position_m[0], np.array(pts)[:, 1] - s1.position_m[1])
    assert len(d) > 0 and np.all(d < s1.range_m + 0.01)
    assert "/map/enu/violations/uav2/nfz" not in rrd.chunks  # uav2 keeps clear
    labels = rrd.instances("/map/enu/violations/uav1/checks", "labels")
    assert any(lab.startswith("nfz_clearance") for lab in labels)


def test_text_log_levels(rrd: Rrd) -> None:
    levels = rrd.instances("/log/uav1", "level")
    texts = rrd.instances("/log/uav1", "text")
    rows = list(zip(levels, texts, strict=True))
    assert ("ERROR", "inside a SAM range") in [(lv, tx[:18]) for lv, tx in rows]
    assert any(lv == "ERROR" and tx.startswith("check nfz_clearance FAIL") for lv, tx in rows)
    assert any(lv == "WARN" and tx.startswith("replan") for lv, tx in rows)
    assert any(lv == "INFO" and tx.startswith("check turn_rate pass") for lv, tx in rows)
    mission = rrd.instances("/log/mission", "text")
    assert "verdict: FAILED" in mission


def test_properties(rrd: Rrd) -> None:
    assert rrd.instances("/__properties/scenario", "name") == ["synthetic"]
    assert rrd.instances("/__properties/verdict", "passed") == [False]
    assert rrd.instances("/__properties/verdict", "failing") == ["nfz_clearance"]
    assert rrd.instances("/__properties/versions", "rerun_sdk") == [rerun_version]
    assert rrd.instances("/__properties", "RecordingInfo:name") == ["synthetic"]


def test_blueprint_is_embedded(rrd: Rrd, run: tuple[Any, Any, Any, Any]) -> None:
    assert len(rrd.blueprints) == 1
    n = len(run[2])
    views = sorted(rrd.blueprint_views)
    assert views.count("TimeSeries") == len(PLOTS) * n + (n > 1)  # + the mission's separation
    assert views.count("2D") == 1 and views.count("Map") == 1 and views.count("TextLog") == 1


def test_circles_are_faithful() -> None:
    c, r = (1234.0, -567.0), 20_000.0
    pts = circle_points(c, r)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]), r)
    mid = 0.5 * (pts[1:] + pts[:-1])
    sagitta = r - np.hypot(mid[:, 0] - c[0], mid[:, 1] - c[1])
    assert sagitta.max() <= MAX_SAGITTA_M
    np.testing.assert_allclose(pts[0], pts[-1])


def test_segments_start_and_end_where_the_plan_does() -> None:
    arc = Arc(center_m=(0.0, 0.0), radius_m=900.0, start_angle_rad=0.3, sweep_rad=7.0, turn="right")
    for seg in (arc, Line((0.0, 0.0), (10.0, 5.0))):
        pts = segment_points(seg)
        np.testing.assert_allclose(pts[0], seg.start_m, atol=1e-9)
        np.testing.assert_allclose(pts[-1], seg.end_m, atol=1e-9)


def test_view_without_display_says_so(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "whatever.mcap"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--save" in err[0] and "--serve" in err[0]


def test_view_rejects_a_file_that_is_not_a_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap at all")
    assert main(["view", str(bad), "--save", str(tmp_path / "x.rrd")]) == 2
    assert capsys.readouterr().err.startswith("error: ")
    assert not (tmp_path / "x.rrd").exists()


@pytest.mark.slow
def test_view_save_of_a_real_flight(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log, result = fig14_log()
    out = tmp_path / "fig14.rrd"
    assert main(["view", str(log), "--save", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    got = Rrd(out)
    assert len(got.blueprints) == 1
    for tr in result.traces:
        assert got.rows(f"/series/{tr.vehicle_id}/samples") == tr.n_samples
    passed = got.instances("/__properties/verdict", "passed")
    assert passed == [result.verdict.passed]
    # The size bound, on the real flight: the .rrd at most twice the MCAP.
    assert out.stat().st_size <= 2 * log.stat().st_size


@pytest.mark.slow
def test_view_of_a_log_cut_in_half(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from flightcheck.log.reader import read_run

    log, _ = fig14_log()
    cut = tmp_path / "cut.mcap"
    data = log.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    out = tmp_path / "cut.rrd"
    assert main(["view", str(cut), "--save", str(out)]) == 0
    assert "truncated" in capsys.readouterr().out
    got, back = Rrd(out), read_run(cut)
    for tr in back.traces:
        assert got.rows(f"/series/{tr.vehicle_id}/samples") == tr.n_samples
    assert got.instances("/__properties/verdict", "truncated") == [True]
    assert got.instances("/__properties/verdict", "source")[0].startswith("recomputed")
    assert got.instances("/__properties/run", "log_truncated") == ["yes"]


@pytest.mark.slow
def test_view_save_of_two_runs_writes_two_recordings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log, _ = fig14_log()
    other = tmp_path / "again" / log.name
    other.parent.mkdir()
    other.write_bytes(log.read_bytes())
    assert main(["view", str(log), str(other), "--save", str(tmp_path / "runs.rrd")]) == 0
    outs = [tmp_path / f"runs-{i}-{log.stem}.rrd" for i in (1, 2)]
    assert capsys.readouterr().out.split() == ["wrote", str(outs[0]), "wrote", str(outs[1])]
    ids = [Rrd(p).recordings[0].recording_id for p in outs]
    assert ids[0] != ids[1]  # one recording per run, even of the same content


@pytest.mark.slow
def test_fly_rrd_writes_the_recording_of_a_failing_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "popup.rrd"
    scenario = Path(__file__).resolve().parents[1] / "scenarios" / "fail-popup.toml"
    assert main(["fly", str(scenario), "--rrd", str(out)]) == 1  # its nfz_clearance fails
    assert f"rerun: {out}" in capsys.readouterr().out
    got = Rrd(out)
    assert len(got.blueprints) == 1 and got.rows("/series/uav1/samples") > 0
    assert got.instances("/__properties/verdict", "failing") == ["nfz_clearance"]
    assert got.rows("/map/enu/popups/pop1/range") == 1  # the site, from its time on
    assert got.rows("/map/enu/violations/uav1/nfz", None) == 1
    rows = zip(got.instances("/log/uav1", "level"), got.instances("/log/uav1", "text"), strict=True)
    assert ("ERROR", "replan_failed") in [(lv, tx.split(":")[0]) for lv, tx in rows]


def test_fly_rrd_wants_an_rrd_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fly", "scenarios/paper-fig14.toml", "--rrd", "out.png"]) == 2
    assert capsys.readouterr().err.startswith("error: out.png: --rrd:")
