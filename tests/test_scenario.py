"""The strict scenario loader: every bad input is one line naming the file and key path, exit 2.

Each case edits one thing in a valid file and runs ``flightcheck plan`` on it through
``cli.main``: exit code 2, exactly one ``error: <file>: <key path>: …`` line on stderr, no
traceback, nothing on stdout and no output file.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import pytest

from conftest import SCENARIOS_DIR, scenario_files
from flightcheck.cli import main
from flightcheck.errors import InfeasibleError
from flightcheck.scenario.load import ScenarioError, load_scenario, parse_scenario
from flightcheck.verdict import CHECK_NAMES

BASE = """\
name = "base"
description = "a small valid field"

[origin]
lat_deg = 31.25
lon_deg = 32.30
alt_m = 0.0

[planner]
threat_weight = 0.5
safety_margin = 0.1
turn_step_deg = 10.0
threat_model = "exact"

[[sam]]
id = "s1"
position_m = [8000.0, 3000.0]
range_m = 2000.0

[[sam]]
id = "s2"
position_m = [14000.0, -3000.0]
range_m = 1500

[[sam]]
id = "s3"
position_m = [20000.0, 9000.0]
range_m = 1000.0

[[radar]]
id = "r1"
position_m = [10000.0, 10000.0]
range_m = 3000.0

[[vehicle]]
id = "u1"
position_m = [0.0, 0.0]
heading_deg = 90.0
altitude_m = 1000.0
airframe = "c172x"
target = "t1"

[[vehicle]]
id = "u2"
position_m = [0.0, 5000.0]
airframe = "c172x"

[[target]]
id = "t1"
position_m = [20000.0, 0.0]

[[target]]
id = "t2"
position_m = [20000.0, 5000.0]

[mission]
rendezvous = true
arrival_tolerance_s = 5.0

[wind]
speed_mps = 3.0
from_deg = 270.0
turbulence = "light"
seed = 7

[[popup]]
id = "p1"
position_m = [12000.0, 6000.0]
range_m = 1200.0
t_s = 60.0

[sim]
dt_s = 0.008333333333333333
follow = "arcs"
limit_turn_rate = true
control_hz = 40.0
trace_hz = 20.0
seed = 1

[expect]
passed = true

[airframe]
max_bank_deg = 25.0
"""


def edit(old: str, new: str) -> str:
    assert BASE.count(old) >= 1, old
    return BASE.replace(old, new, 1)


def drop_block(header: str, ident: str, text: str = BASE) -> str:
    """``text`` without the ``[[header]]`` block whose id is ``ident``."""
    block = f'[[{header}]]\nid = "{ident}"\n'
    start = text.index(block)
    end = text.find("\n\n", start)
    return text[:start] + text[end + 2 :]


# (case id, file text, key path, message) — the message is matched as the start of the text
CASES = [
    ("not-toml", "name = \n", "", "not TOML"),
    ("not-toml-garbage", BASE + "[[[\n", "", "not TOML"),
    ("unknown-top-key", 'colour = "red"\n' + BASE, "colour", "unknown key"),
    ("misspelt-table", BASE + "[plannr]\nthreat_weight = 0.2\n", "plannr", "unknown key"),
    ("misspelt-array", BASE + '[[sams]]\nid = "x"\n', "sams", 'unknown key (did you mean "sam"?)'),
    (
        "unknown-nested",
        edit("threat_weight = 0.5", "treat_weight = 0.5"),
        "planner.treat_weight",
        'unknown key (did you mean "threat_weight"?)',
    ),
    (
        "unknown-in-sam",
        edit("range_m = 1500\n", "range_m = 1500\nradius_m = 3.0\n"),
        "sam[1].radius_m",
        "unknown key",
    ),
    (
        "unknown-in-vehicle",
        edit("heading_deg = 90.0", "heading = 90.0"),
        "vehicle[0].heading",
        "unknown key",
    ),
    ("missing-name", edit('name = "base"\n', ""), "name", "missing"),
    ("empty-name", edit('name = "base"', 'name = " "'), "name", "must not be empty"),
    ("name-not-string", edit('name = "base"', "name = 3"), "name", "must be a string"),
    ("missing-range", edit("range_m = 1500\n", ""), "sam[1].range_m", "missing"),
    (
        "missing-position",
        edit("position_m = [0.0, 5000.0]\n", ""),
        "vehicle[1].position_m",
        "missing",
    ),
    ("missing-id", edit('id = "t2"\n', ""), "target[1].id", "missing"),
    (
        "wrong-type-number",
        edit("threat_weight = 0.5", 'threat_weight = "high"'),
        "planner.threat_weight",
        "must be a number",
    ),
    (
        "bool-is-not-number",
        edit("range_m = 1500", "range_m = true"),
        "sam[1].range_m",
        "must be a number",
    ),
    (
        "position-one-number",
        edit("[8000.0, 3000.0]", "[8000.0]"),
        "sam[0].position_m",
        "must be [east, north]",
    ),
    (
        "position-three-numbers",
        edit("[20000.0, 0.0]", "[20000.0, 0.0, 1.0]"),
        "target[0].position_m",
        "must be [east, north]",
    ),
    (
        "position-not-array",
        edit("[20000.0, 0.0]", '"east"'),
        "target[0].position_m",
        "must be [east, north]",
    ),
    (
        "position-string-item",
        edit("[0.0, 5000.0]", '[0.0, "x"]'),
        "vehicle[1].position_m[1]",
        "must be a number",
    ),
    (
        "position-nan",
        edit("[8000.0, 3000.0]", "[nan, 3000.0]"),
        "sam[0].position_m[0]",
        "must be finite",
    ),
    ("range-inf", edit("range_m = 3000.0", "range_m = inf"), "radar[0].range_m", "must be finite"),
    (
        "heading-inf",
        edit("heading_deg = 90.0", "heading_deg = -inf"),
        "vehicle[0].heading_deg",
        "must be finite",
    ),
    (
        "heading-string",
        edit("heading_deg = 90.0", 'heading_deg = "east"'),
        "vehicle[0].heading_deg",
        "must be a number",
    ),
    (
        "sam-not-array",
        drop_block("sam", "s2", drop_block("sam", "s3")).replace("[[sam]]", "[sam]"),
        "sam",
        "must be an array of tables",
    ),
    (
        "sam-scalar",
        "sam = 3\n" + BASE.replace("[[sam]]", "[[radar]]"),
        "sam",
        "must be an array of tables",
    ),
    (
        "planner-not-table",
        "planner = 3\n" + BASE[: BASE.index("[planner]")] + BASE[BASE.index("[[sam]]") :],
        "planner",
        "must be a table",
    ),
    ("range-zero", edit("range_m = 1000.0", "range_m = 0"), "sam[2].range_m", "must be > 0"),
    (
        "range-negative",
        edit("range_m = 3000.0", "range_m = -3000.0"),
        "radar[0].range_m",
        "must be > 0",
    ),
    (
        "popup-range-zero",
        edit("range_m = 1200.0", "range_m = 0.0"),
        "popup[0].range_m",
        "must be > 0",
    ),
    (
        "duplicate-sam",
        edit('id = "s2"', 'id = "s1"'),
        "sam[1].id",
        'duplicate id "s1" (also sam[0])',
    ),
    (
        "duplicate-sam-popup",
        edit('id = "p1"', 'id = "s3"'),
        "popup[0].id",
        'duplicate id "s3" (also sam[2])',
    ),
    ("duplicate-vehicle", edit('id = "u2"', 'id = "u1"'), "vehicle[1].id", 'duplicate id "u1"'),
    ("duplicate-target", edit('id = "t2"', 'id = "t1"'), "target[1].id", 'duplicate id "t1"'),
    # ids name MCAP topics, Rerun entity paths and files: a safe set of characters only
    ("id-path", edit('id = "u2"', 'id = "ü ✈ /../x"'), "vehicle[1].id", "'ü ✈ /../x' is not an id"),
    ("id-slash", edit('id = "s1"', 'id = "a/b"'), "sam[0].id", "'a/b' is not an id"),
    ("id-leading-dot", edit('id = "t2"', 'id = ".t2"'), "target[1].id", "'.t2' is not an id"),
    ("id-space", edit('id = "r1"', 'id = "r 1"'), "radar[0].id", "'r 1' is not an id"),
    ("id-too-long", edit('id = "p1"', f'id = "{"p" * 65}"'), "popup[0].id", "'ppppp"),
    ("id-reference", edit('target = "t1"', 'target = "../t1"'), "vehicle[0].target", "'../t1'"),
    (
        "airframe-path",
        edit('airframe = "c172x"', 'airframe = "../c172x"'),
        "vehicle[0].airframe",
        "'../c172x' is not an id",
    ),
    # degenerate geometry: nothing to fly, or two aircraft in one place
    (
        "target-at-start",
        edit("[20000.0, 0.0]", "[0.0, 0.0]"),
        "target[0].position_m",
        '0 m from the start of vehicle "u1" (vehicle[0]), within the capture radius 150 m',
    ),
    (
        "target-next-to-start",
        edit("[20000.0, 5000.0]", "[100.0, 5050.0]"),
        "target[1].position_m",
        '112 m from the start of vehicle "u2" (vehicle[1])',
    ),
    (
        "coincident-vehicles",
        edit("position_m = [0.0, 5000.0]", "position_m = [0.0, 0.0]"),
        "vehicle[1].position_m",
        '0 m from the start of vehicle "u1" (vehicle[0]): two vehicles cannot start within 50 m',
    ),
    (
        "dangling-target",
        edit('airframe = "c172x"\n\n[[target]]', 'airframe = "c172x"\ntarget = "t9"\n\n[[target]]'),
        "vehicle[1].target",
        'no target "t9"',
    ),
    (
        "no-vehicle",
        drop_block("vehicle", "u1", drop_block("vehicle", "u2")),
        "vehicle",
        "at least one [[vehicle]]",
    ),
    (
        "no-target",
        drop_block("target", "t1", drop_block("target", "t2")).replace('target = "t1"\n', ""),
        "target",
        "at least one [[target]]",
    ),
    (
        "unknown-airframe",
        edit('airframe = "c172x"', 'airframe = "b747"'),
        "vehicle[0].airframe",
        "unknown airframe",
    ),
    (
        "start-inside-safe-circle",
        edit("[0.0, 5000.0]", "[8000.0, 5100.0]"),
        "vehicle[1].position_m",
        'inside the safe circle of sam "s1"',
    ),
    # 2100 m from s1: outside its range (2000 m) but inside its safe circle (2200 m)
    (
        "target-inside-safe-margin",
        edit("[20000.0, 5000.0]", "[8000.0, 5100.0]"),
        "target[1].position_m",
        'inside the safe circle of sam "s1"',
    ),
    (
        "threat-weight-high",
        edit("threat_weight = 0.5", "threat_weight = 1.5"),
        "planner.threat_weight",
        "must be within 0..1",
    ),
    (
        "threat-weight-negative",
        edit("threat_weight = 0.5", "threat_weight = -0.1"),
        "planner.threat_weight",
        "must be within 0..1",
    ),
    (
        "safety-margin-negative",
        edit("safety_margin = 0.1", "safety_margin = -0.1"),
        "planner.safety_margin",
        "must be >= 0",
    ),
    (
        "turn-step-zero",
        edit("turn_step_deg = 10.0", "turn_step_deg = 0"),
        "planner.turn_step_deg",
        "must be within [0.1, 180]",
    ),
    (
        "turn-step-large",
        edit("turn_step_deg = 10.0", "turn_step_deg = 181"),
        "planner.turn_step_deg",
        "must be within [0.1, 180]",
    ),
    (
        "threat-model",
        edit('threat_model = "exact"', 'threat_model = "fast"'),
        "planner.threat_model",
        "must be one of paper, exact",
    ),
    (
        "origin-lat",
        edit("lat_deg = 31.25", "lat_deg = 91.0"),
        "origin.lat_deg",
        "must be within -90..90",
    ),
    (
        "altitude-zero",
        edit("altitude_m = 1000.0", "altitude_m = 0.0"),
        "vehicle[0].altitude_m",
        "must be > 0",
    ),
    (
        "rendezvous-int",
        edit("rendezvous = true", "rendezvous = 1"),
        "mission.rendezvous",
        "must be true or false",
    ),
    (
        "tolerance-zero",
        edit("arrival_tolerance_s = 5.0", "arrival_tolerance_s = 0"),
        "mission.arrival_tolerance_s",
        "must be > 0",
    ),
    (
        "wind-negative",
        edit("speed_mps = 3.0", "speed_mps = -3.0"),
        "wind.speed_mps",
        "must be >= 0",
    ),
    (
        "wind-from-nan",
        edit("from_deg = 270.0", "from_deg = nan"),
        "wind.from_deg",
        "must be finite",
    ),
    (
        "turbulence",
        edit('turbulence = "light"', 'turbulence = "gale"'),
        "wind.turbulence",
        "must be one of none, light, moderate, severe",
    ),
    ("wind-seed-float", edit("seed = 7", "seed = 7.0"), "wind.seed", "must be an integer"),
    ("wind-seed-negative", edit("seed = 7", "seed = -7"), "wind.seed", "must be >= 0"),
    ("popup-time-negative", edit("t_s = 60.0", "t_s = -1.0"), "popup[0].t_s", "must be >= 0"),
    ("popup-time-missing", edit("t_s = 60.0\n", ""), "popup[0].t_s", "missing"),
    ("popup-unknown-key", edit("t_s = 60.0", "time_s = 60.0"), "popup[0].time_s", "unknown key"),
    (
        "sim-dt-large",
        edit("dt_s = 0.008333333333333333", "dt_s = 0.2"),
        "sim.dt_s",
        "must be within (0, 0.1]",
    ),
    (
        "sim-dt-zero",
        edit("dt_s = 0.008333333333333333", "dt_s = 0.0"),
        "sim.dt_s",
        "must be within (0, 0.1]",
    ),
    (
        "sim-follow",
        edit('follow = "arcs"', 'follow = "dubins"'),
        "sim.follow",
        "must be one of arcs, waypoints",
    ),
    (
        "sim-limit-string",
        edit("limit_turn_rate = true", 'limit_turn_rate = "yes"'),
        "sim.limit_turn_rate",
        "must be true or false",
    ),
    ("sim-trace-slow", edit("trace_hz = 20.0", "trace_hz = 10.0"), "sim.trace_hz", "must be >= 20"),
    (
        "sim-trace-incompatible",
        edit("trace_hz = 20.0", "trace_hz = 50.0"),
        "sim.trace_hz",
        "must divide the simulation rate",
    ),
    (
        "sim-control-incompatible",
        edit("control_hz = 40.0", "control_hz = 7.0"),
        "sim.control_hz",
        "must divide the simulation rate",
    ),
    ("sim-seed-bool", edit("seed = 1", "seed = true"), "sim.seed", "must be an integer"),
    (
        "expect-passed-string",
        edit("passed = true", 'passed = "yes"'),
        "expect.passed",
        "must be true or false",
    ),
    (
        "expect-unknown-check",
        edit("passed = true", 'passed = false\nfailing = ["speed"]'),
        "expect.failing[0]",
        "must be one of " + ", ".join(CHECK_NAMES),
    ),
    (
        "expect-inconsistent",
        edit("passed = true", 'passed = true\nfailing = ["bank"]'),
        "expect.failing",
        "must be empty when expect.passed = true",
    ),
    (
        "expect-twice",
        edit("passed = true", 'failing = ["bank", "bank"]'),
        "expect.failing[1]",
        '"bank" is listed twice',
    ),
    (
        "airframe-unknown-field",
        edit("max_bank_deg = 25.0", "max_bank = 25.0"),
        "airframe.max_bank",
        "unknown key",
    ),
    (
        "airframe-text-field",
        edit("max_bank_deg = 25.0", 'model = "c310"'),
        "airframe.model",
        "unknown key",
    ),
    (
        "airframe-value-type",
        edit("max_bank_deg = 25.0", 'max_bank_deg = "steep"'),
        "airframe.max_bank_deg",
        "must be a number",
    ),
    (
        "airframe-bank-range",
        edit("max_bank_deg = 25.0", "max_bank_deg = 95.0"),
        "airframe.max_bank_deg",
        "must be within (0, 90)",
    ),
]


@pytest.mark.parametrize(
    ("text", "key", "message"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, key: str, message: str
) -> None:
    path = tmp_path / "x.toml"
    path.write_text(text, encoding="utf-8")
    out_json = tmp_path / "plan.json"
    code = main(["plan", str(path), "-o", str(out_json), "--png", str(tmp_path / "plan.png")])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""
    assert "Traceback" not in captured.err
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    prefix = f"error: {path}: {key}: " if key else f"error: {path}: "
    assert lines[0].startswith(prefix + message), lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.toml"]


def test_missing_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "nope.toml"
    assert main(["plan", str(path)]) == 2
    assert capsys.readouterr().err == f"error: {path}: no such file\n"


def test_base_is_valid_and_every_table_is_read() -> None:
    s = parse_scenario(BASE, "base.toml")
    assert s.name == "base" and s.source_path == "base.toml"
    assert [v.id for v in s.vehicles] == ["u1", "u2"]
    assert s.sams[1].range_m == 1500.0 and isinstance(s.sams[1].range_m, float)  # int accepted
    assert s.vehicles[0].heading_deg == 90.0 and s.vehicles[1].heading_deg is None
    assert s.vehicles[0].target == "t1" and s.vehicles[1].target is None
    assert s.wind.turbulence == "light" and s.wind.seed == 7
    assert s.popups[0].t_s == 60.0 and s.popups[0].sam.range_m == 1200.0
    assert s.sim.seed == 1 and s.sim.follow == "arcs"
    assert s.expect.passed and s.expect.failing == ()
    assert dict(s.airframe_overrides) == {"max_bank_deg": 25.0}


def test_rendezvous_defaults_to_more_than_one_vehicle() -> None:
    two = parse_scenario(edit("rendezvous = true\n", ""))
    assert two.mission.rendezvous is True
    one = parse_scenario(drop_block("vehicle", "u2").replace("rendezvous = true\n", ""))
    assert one.mission.rendezvous is False
    assert (
        parse_scenario(edit("rendezvous = true", "rendezvous = false")).mission.rendezvous is False
    )


def test_expect_failing_implies_not_passed() -> None:
    s = parse_scenario(edit("passed = true", 'failing = ["turn_rate", "arrival"]'))
    assert s.expect.passed is False and s.expect.failing == ("turn_rate", "arrival")


def test_scenario_error_carries_path_and_key() -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(edit("range_m = 1000.0", "range_m = 0"), "x.toml")
    assert (info.value.path, info.value.key) == ("x.toml", "sam[2].range_m")
    assert str(info.value) == "x.toml: sam[2].range_m: must be > 0"


@scenario_files()
def test_every_shipped_scenario_loads(scenario_path: Path) -> None:
    s = load_scenario(scenario_path)
    assert s.name == scenario_path.stem
    assert s.description
    assert s.vehicles and s.targets


# file → (vehicles, targets, SAM sites, radars): the paper's figures and the edge cases (issue 2 §5)
OWN = {
    "paper-fig13.toml": (1, 1, 6, 5),
    "paper-fig14.toml": (2, 2, 7, 4),
    "paper-fig15.toml": (6, 6, 8, 4),
    "paper-fig13-c172x.toml": (1, 1, 6, 5),
    "paper-fig14-c172x.toml": (2, 2, 7, 4),
    "paper-fig15-c172x.toml": (6, 6, 8, 4),
    "direct-line.toml": (1, 1, 2, 1),
    "wall.toml": (1, 1, 5, 1),
    "heading-away.toml": (1, 1, 2, 1),
    "loiter-rendezvous.toml": (2, 2, 2, 1),
}


@pytest.mark.parametrize("name", sorted(OWN))
def test_the_issue_scenarios_have_their_shape(name: str) -> None:
    s = load_scenario(SCENARIOS_DIR / name)
    counts = (len(s.vehicles), len(s.targets), len(s.sams), len(s.radars))
    assert counts == OWN[name]
    # the paper's figures fly the UAV (issue 12), their -c172x copies and the edge cases the c172x
    uav = name.startswith("paper-") and "c172x" not in name
    airframe = "aerosonde" if uav else "c172x"
    assert all(v.airframe == airframe and v.altitude_m == 1000.0 for v in s.vehicles)
    assert (s.origin.lat_deg, s.origin.lon_deg) == (31.25, 32.30)
    margin = s.planner.safety_margin
    assert all(sam.safe_radius_m(margin) >= 1500.0 for sam in s.sams)  # easy for a c172x
    if name.startswith("paper-fig14"):  # two of its safe circles overlap
        pairs = [
            (a, b)
            for i, a in enumerate(s.sams)
            for b in s.sams[i + 1 :]
            if math.dist(a.position_m, b.position_m) < a.range_m + b.range_m
        ]
        assert len(pairs) == 1
    if name == "heading-away.toml":  # the start heading points away from the target
        v, t = s.vehicles[0], s.targets[0]
        bearing = math.degrees(
            math.atan2(t.position_m[0] - v.position_m[0], t.position_m[1] - v.position_m[1])
        )
        assert v.heading_deg is not None
        assert abs((v.heading_deg - bearing + 180.0) % 360.0 - 180.0) > 150.0


# --- a field scaled in space (scenario/scale.py) -----------------------------------------------


@pytest.mark.parametrize("factor", [0.25, 1.0, 3.0, 21.5])
def test_a_scaled_field_keeps_its_shape(factor: float) -> None:
    """Every position, range and the capture radius × k: each point's distance to each SAM
    site over the site's range is unchanged (the field's shape), and nothing else moves."""
    from flightcheck.planning.mission import plan_mission
    from flightcheck.scenario.scale import scaled_field

    base = load_scenario(SCENARIOS_DIR / "paper-fig14.toml")
    big = scaled_field(base, factor)
    assert big.mission.capture_radius_m == pytest.approx(base.mission.capture_radius_m * factor)
    points = [
        (a.position_m, b.position_m) for a, b in zip(base.vehicles, big.vehicles, strict=True)
    ]
    points += [(a.position_m, b.position_m) for a, b in zip(base.targets, big.targets, strict=True)]
    for (p, q), (s, t) in itertools.product(points, zip(base.sams, big.sams, strict=True)):
        ratio = math.dist(p, s.position_m) / s.range_m
        assert math.dist(q, t.position_m) / t.range_m == pytest.approx(ratio, rel=1e-12)
    for a, b in zip(base.radars, big.radars, strict=True):
        assert b.range_m == pytest.approx(a.range_m * factor)
    for a, b in zip(base.vehicles, big.vehicles, strict=True):
        assert (b.altitude_m, b.heading_deg, b.airframe) == (
            a.altitude_m,
            a.heading_deg,
            a.airframe,
        )
    assert (big.wind, big.sim, big.planner) == (base.wind, base.sim, base.planner)
    assert big.mission.min_separation_m == base.mission.min_separation_m
    if factor >= 1.0:  # (a smaller field may no longer fit the vehicles' turns)
        if factor > 10.0:  # 551 km: beyond the Aerosonde's battery, and the planner says so
            with pytest.raises(InfeasibleError, match="not enough battery"):
                plan_mission(big)
            big = dataclasses.replace(
                big, vehicles=tuple(dataclasses.replace(v, airframe="c172x") for v in big.vehicles)
            )
        assert plan_mission(big).vehicles  # still a plannable field


def test_a_field_cannot_be_scaled_by_nothing() -> None:
    from flightcheck.scenario.scale import scaled_field

    base = load_scenario(SCENARIOS_DIR / "paper-fig14.toml")
    for bad in (0.0, -2.0, math.nan):
        with pytest.raises(ValueError, match="scale factor must be > 0"):
            scaled_field(base, bad)
