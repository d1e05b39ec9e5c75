"""Endurance: the cards' ``[endurance]`` (parsing, the use model), the fuel a plan needs against
closed forms, the plan-time refusal, the rendezvous that slows for fuel, and the shipped cards'
figures against their models."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from flightcheck.airframe import (
    G_MPS2,
    AirframeError,
    airframe_from_record,
    get_airframe,
    known_airframes,
    parse_card,
    shipped_aircraft,
)
from flightcheck.cli import main
from flightcheck.endurance import Endurance, parse_endurance
from flightcheck.errors import InfeasibleError
from flightcheck.geometry import Arc, Line
from flightcheck.plan import plan_from_dict, plan_to_dict
from flightcheck.planning.fuel import fuel_use, path_use
from flightcheck.planning.mission import plan_mission
from flightcheck.planning.timing import CALM, SteadyWind, circle_time_s, groundspeed_mps
from flightcheck.planning.vehicles import planning_vehicles
from flightcheck.scenario.load import ScenarioError, load_scenario, parse_scenario
from flightcheck.scenario.scale import scaled_field

REPO = Path(__file__).resolve().parents[1]
TABLE = {
    "usable_fuel_kg": 100.0,
    "alts_m": [1000.0, 3000.0],
    "speeds_mps": [40.0, 60.0],
    "turn_bank_deg": 30.0,
    "fuel_flow_kgph": [[10.0, 20.0], [30.0, 60.0]],
    "turn_fuel_flow_kgph": [[14.0, 22.0], [30.0, 50.0]],
}


def endurance(**changes: object) -> Endurance:
    return parse_endurance({**TABLE, **changes})


def per_s(kgph: float) -> float:
    return kgph / 3600.0


# ---------------------------------------------------------------------------------------------
# the use model


def test_use_is_the_table_at_its_points_bilinear_between_and_clamped_outside() -> None:
    e = endurance()
    assert e.kind == "fuel" and e.usable == 100.0 and e.unit == "kg"
    assert e.use_per_s(40.0, 1000.0) == pytest.approx(per_s(10.0))
    assert e.use_per_s(60.0, 3000.0) == pytest.approx(per_s(60.0))
    # bilinear: the mean of the four corners at the centre, linear along each edge
    assert e.use_per_s(50.0, 2000.0) == pytest.approx(per_s((10 + 20 + 30 + 60) / 4))
    assert e.use_per_s(45.0, 1000.0) == pytest.approx(per_s(12.5))
    assert e.use_per_s(30.0, 500.0) == e.use_per_s(40.0, 1000.0)  # the nearest edge
    assert e.use_per_s(70.0, 9000.0) == e.use_per_s(60.0, 3000.0)


def test_a_turn_costs_by_its_load_factor_and_never_less_than_level() -> None:
    e = endurance()
    phi_ref = math.radians(30.0)
    assert e.use_per_s(40.0, 1000.0, phi_ref) == pytest.approx(per_s(14.0))
    phi = math.radians(20.0)  # extra use ∝ n² − 1 = tan²φ
    share = math.tan(phi) ** 2 / math.tan(phi_ref) ** 2
    assert e.use_per_s(40.0, 1000.0, phi) == pytest.approx(per_s(10.0 + 4.0 * share))
    # at 3000 m the turn was measured below level flight at 60 m/s: counted as level
    assert e.use_per_s(60.0, 3000.0, phi_ref) == pytest.approx(per_s(60.0))


def test_a_battery_table_is_in_watts_and_joules() -> None:
    e = parse_endurance(
        {
            "usable_energy_wh": 500.0,
            "alts_m": [1000.0],
            "speeds_mps": [20.0, 30.0],
            "turn_bank_deg": 30.0,
            "battery_power_w": [[300.0, 500.0]],
            "turn_battery_power_w": [[330.0, 520.0]],
        }
    )
    assert e.kind == "battery" and e.usable == 500.0 * 3600.0 and e.unit == "Wh"
    assert e.use_per_s(25.0, 0.0) == pytest.approx(400.0)
    assert e.cruise(25.0, 1000.0) == pytest.approx((4500.0, 4500.0 * 25.0))


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"alts_m": [3000.0, 1000.0]}, "alts_m: must be strictly increasing"),
        ({"fuel_flow_kgph": [[10.0, 20.0]]}, "fuel_flow_kgph: expected 2 row(s)"),
        ({"fuel_flow_kgph": [[10.0], [30.0]]}, "fuel_flow_kgph[0]: expected 2 values"),
        ({"turn_fuel_flow_kgph": [[0.0, 1.0], [1.0, 1.0]]}, "turn_fuel_flow_kgph[0]: every"),
        ({"usable_fuel_kg": -1.0}, "usable_fuel_kg: must be a number > 0"),
        ({"usable_energy_wh": 5.0}, "usable_energy_wh: give usable_fuel_kg or"),
        ({"battery_power_w": [[1.0, 1.0]]}, "battery_power_w: not a key of a fuel table"),
        ({"turn_bank_deg": 95.0}, "turn_bank_deg: must be a number within (0, 90)"),
        ({"speeds": [1.0]}, "speeds: unknown key"),
    ],
)
def test_a_bad_endurance_table_is_one_line_naming_the_card_and_key(
    change: dict[str, object], key: str
) -> None:
    lines = [f"{k} = {json.dumps(v)}" for k, v in {**TABLE, **change}.items()]
    text = (shipped_aircraft() / "c172x" / "airframe.toml").read_text()
    text = text.split("[endurance]")[0] + "[endurance]\n" + "\n".join(lines) + "\n"
    with pytest.raises(AirframeError) as exc:
        parse_card(text, Path("x/airframe.toml"), "x")
    assert str(exc.value).startswith(f"x/airframe.toml: endurance.{key}")
    assert "\n" not in str(exc.value)


def test_the_endurance_survives_the_run_logs_record() -> None:
    card = get_airframe("f16")
    record = json.loads(json.dumps(dataclasses.asdict(card)))
    assert airframe_from_record(record) == card


# ---------------------------------------------------------------------------------------------
# the fuel a path needs, against closed forms


def test_a_leg_uses_its_flow_for_its_time_in_the_wind() -> None:
    e = endurance()
    leg = Line((0.0, 0.0), (0.0, 30000.0))  # north
    calm = path_use([leg], airspeed_mps=50.0, alt_m=1000.0, wind=CALM, endurance=e)
    assert calm == pytest.approx(per_s(15.0) * 30000.0 / 50.0, rel=1e-12)
    head = SteadyWind.blowing_from(speed_mps=10.0, from_deg=30.0)
    gs = groundspeed_mps(airspeed_mps=50.0, course_rad=0.0, wind=head)
    windy = path_use([leg], airspeed_mps=50.0, alt_m=1000.0, wind=head, endurance=e)
    assert windy == pytest.approx(per_s(15.0) * 30000.0 / gs, rel=1e-12)


def test_an_arc_uses_the_turn_of_its_bank() -> None:
    e = endurance()
    v, r = 50.0, 600.0
    arc = Arc((0.0, 0.0), r, 0.0, 1.5 * math.pi, "right")
    bank = math.atan(v * v / (G_MPS2 * r))  # the coordinated turn of the arc, calm air
    got = path_use([arc], airspeed_mps=v, alt_m=1000.0, wind=CALM, endurance=e)
    assert got == pytest.approx(e.use_per_s(v, 1000.0, bank) * r * 1.5 * math.pi / v, rel=1e-12)
    # in a wind the bank varies round the circle; with a use that does not depend on it, a full
    # turn costs its flow for the closed-form circle time
    flat = endurance(turn_fuel_flow_kgph=TABLE["fuel_flow_kgph"])
    wind = SteadyWind.blowing_from(speed_mps=12.0, from_deg=250.0)
    loop = Arc((0.0, 0.0), r, 0.3, 2.0 * math.pi, "left")
    got = path_use([loop], airspeed_mps=v, alt_m=1000.0, wind=wind, endurance=flat)
    exact = flat.use_per_s(v, 1000.0) * circle_time_s(radius_m=r, airspeed_mps=v, wind=wind)
    assert got == pytest.approx(exact, rel=1e-9)
    # and banked use costs more in the wind than level flight round the same circle
    assert path_use([loop], airspeed_mps=v, alt_m=1000.0, wind=wind, endurance=e) > got


# ---------------------------------------------------------------------------------------------
# the plan-time check


LONG_LINE = """
name = "long-line"
[[vehicle]]
id = "uav1"
position_m = [0.0, 0.0]
heading_deg = 90.0
altitude_m = 1000.0
airframe = "{card}"
[[target]]
id = "t1"
position_m = [{east_m}, 0.0]
{mission}
"""


def long_line(east_m: float, mission: str = "", card: str = "J3Cub") -> str:
    return LONG_LINE.format(east_m=east_m, mission=mission, card=card)


@pytest.mark.parametrize(("card", "what"), [("J3Cub", "fuel"), ("aerosonde", "battery")])
def test_a_path_beyond_the_fuel_is_refused_in_one_line(
    card: str, what: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    af = get_airframe(card)
    e = af.endurance
    assert e is not None
    reach_m = 0.8 * e.cruise(af.cruise_mps, 1000.0)[1]  # 80 % of the store at cruise
    ok = parse_scenario(long_line(0.9 * reach_m, card=card), path="ok.toml")
    [vp] = plan_mission(ok).vehicles
    use = fuel_use(ok, planning_vehicles(ok)[0], vp)
    assert use is not None and use.fits and use.reserve == pytest.approx(0.2 * e.usable)
    assert use.path == pytest.approx(0.9 * 0.8 * e.usable, rel=0.01)  # a line at cruise
    path = tmp_path / "far.toml"
    path.write_text(long_line(1.1 * reach_m, card=card))
    with pytest.raises(InfeasibleError) as exc:
        plan_mission(load_scenario(path))
    line = str(exc.value)
    assert "\n" not in line and f'vehicle[0] "uav1" ({card}): not enough {what}' in line
    assert "needs" in line and f"has {e.shown(e.usable):.0f} {e.unit}" in line
    for command in ("plan", "fly"):
        assert main([command, str(path)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ") and f"not enough {what}" in err[0]
    # with no reserve the same path is planned (no InfeasibleError): what it lacks is the reserve
    free = long_line(1.1 * reach_m, "[mission]\nfuel_reserve_share = 0.0", card)
    plan_mission(parse_scenario(free, "x.toml"))


@pytest.mark.parametrize("share", ["-0.1", "1.0", '"a"'])
def test_a_bad_fuel_reserve_is_one_line(share: str) -> None:
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(long_line(5000.0, f"[mission]\nfuel_reserve_share = {share}"), "x.toml")
    assert "mission.fuel_reserve_share" in str(exc.value) and "\n" not in str(exc.value)


def f16_field(scale: float):  # type: ignore[no-untyped-def]
    """paper-fig14's field for two f16s at 6 km, scaled (as benchmarks/bench_airframes.py)."""
    base = load_scenario(REPO / "scenarios" / "paper-fig14-c172x.toml")
    jets = tuple(dataclasses.replace(v, airframe="f16", altitude_m=6000.0) for v in base.vehicles)
    return scaled_field(dataclasses.replace(base, vehicles=jets), scale)


def test_the_rendezvous_slows_a_jet_its_fuel_would_not_carry_and_says_so() -> None:
    sc = f16_field(28.0)  # 717 km at the planning top speed 294.7 m/s: not with the reserve
    flyers = planning_vehicles(sc)
    plan = plan_mission(sc)
    assert plan.rendezvous_time_s is not None
    notes = [v for v in plan.vehicles if v.fuel]
    assert len(notes) == 1 and "not its planning top speed" in notes[0].fuel
    slowed = notes[0]
    assert slowed.speed_mps < flyers[0].top_speed_mps - 10.0
    assert plan.rendezvous_time_s == pytest.approx(slowed.eta_s)
    for f, vp in zip(flyers, plan.vehicles, strict=True):
        use = fuel_use(sc, f, vp)
        assert use is not None and use.fits
        at_top = dataclasses.replace(vp, speed_mps=f.top_speed_mps)
        assert not fuel_use(sc, f, at_top).fits  # type: ignore[union-attr]
    doc = plan_to_dict(plan)
    assert [v.get("fuel", "") for v in doc["vehicles"]] == [v.fuel for v in plan.vehicles]
    assert plan_from_dict(json.loads(json.dumps(doc))) == plan


@pytest.mark.slow
def test_the_jet_field_its_fuel_allows_is_flown_with_every_check_passing() -> None:
    """The f16s' 717 km field at the speed the rendezvous chose for their fuel: both arrive
    (before, at 294.7 m/s, they landed with 4 % of their fuel; the issue's ran dry)."""
    from flightcheck.run import run_scenario

    result = run_scenario(f16_field(28.0))
    assert [tr.end.reason.value for tr in result.traces] == ["arrived", "arrived"]
    assert result.verdict.passed, [c for c in result.verdict.checks if not c.passed]


def test_a_jet_field_beyond_its_fuel_at_any_speed_is_refused_naming_fuel() -> None:
    with pytest.raises(InfeasibleError) as exc:
        plan_mission(f16_field(36.0))
    line = str(exc.value)
    assert "(f16): not enough fuel" in line and "its least use of its planning speeds" in line
    assert "\n" not in line


# ---------------------------------------------------------------------------------------------
# the shipped cards


@pytest.mark.parametrize("name", known_airframes())
def test_every_shipped_card_has_its_measured_endurance(name: str) -> None:
    """Measured at the band's speeds, with what a flight starts with (flight.fuel.Store)."""
    from flightcheck.flight.fdm import InitialCondition, trim
    from flightcheck.flight.fuel import open_store

    card = get_airframe(name)
    e = card.endurance
    assert e is not None, name
    assert e.speeds_mps[0] == card.min_speed_mps and e.speeds_mps[-1] == card.max_speed_mps
    assert e.alts_m[0] == 1000.0
    for row, turn in zip(e.level, e.turn, strict=True):
        assert all(x > 0.0 for x in row + turn)
    t = trim(card, InitialCondition(0.0, 0.0, 1000.0, 0.0, 0.0, card.cruise_mps), 1 / 120, 0)
    store = open_store(t.props, card, len(t.throttles.engines))
    assert store is not None and store.kind == e.kind
    assert store.left() == pytest.approx(e.usable, rel=1e-4)


# ---------------------------------------------------------------------------------------------
# a flight that runs out


def dry_card(tmp_path: Path, base: str, name: str, properties: str) -> None:
    """A copy of card ``base`` named ``name`` whose start-up leaves less in the tanks (or the
    battery) than its [endurance] says: the planner passes it, the flight runs out."""
    folder = tmp_path / name
    folder.mkdir()
    text = (shipped_aircraft() / base / "airframe.toml").read_text()
    if "[startup.properties]" in text:
        text = text.replace("[startup.properties]\n", f"[startup.properties]\n{properties}\n")
    else:
        text += f"\n[startup.properties]\n{properties}\n"
    if (shipped_aircraft() / base / base).is_dir():  # the model kept beside the card
        text = text.replace('dir = "."', f'dir = "{shipped_aircraft() / base}"')
    (folder / "airframe.toml").write_text(text)


@pytest.mark.parametrize(
    ("base", "properties", "store", "why"),
    [
        (  # 1 lb of fuel left: 0.454 kg
            "c172x",
            '"propulsion/tank/contents-lbs" = 1.0\n"propulsion/tank[1]/contents-lbs" = 0.0',
            0.45359237,
            "engine 0 starved (its tanks 0, 1 hold no usable fuel)",
        ),
        (  # 20 kJ of the battery's usable energy left
            "aerosonde",
            '"systems/battery/energy-used-j" = 2025952.0',
            20000.0,
            "the battery's usable energy is spent",
        ),
    ],
)
def test_a_flight_that_runs_out_ends_fuel_exhausted_when_its_store_is_spent(
    base: str,
    properties: str,
    store: float,
    why: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from flightcheck.run import run_scenario
    from flightcheck.trace import EndReason
    from flightcheck.verdict import rows_with_nan

    dry_card(tmp_path, base, "dry", properties)
    monkeypatch.setenv("FLIGHTCHECK_AIRCRAFT_PATH", str(tmp_path))
    sc = parse_scenario(long_line(20000.0, card="dry"), path="dry.toml")
    result = run_scenario(sc, processes=1)
    [tr] = result.traces
    card = get_airframe(base)
    assert card.endurance is not None
    expected_s = store / card.endurance.use_per_s(card.cruise_mps, 1000.0)  # level at cruise
    assert tr.end.reason is EndReason.FUEL_EXHAUSTED
    assert tr.end.t_s == pytest.approx(expected_s, rel=0.1)
    assert tr.end.detail == f"fuel exhausted at t={tr.end.t_s:.1f} s: {why}"
    assert [e.detail for e in tr.events if e.kind == "fuel_exhausted"] == [why]
    env = next(c for c in result.verdict.checks if c.check == "envelope")
    assert not env.passed and env.detail.startswith("fuel_exhausted: fuel exhausted at t=")
    assert rows_with_nan(result.verdict) == ()


def test_engines_on_separate_tanks_run_out_with_the_first_that_starves() -> None:
    """The T38's engines draw on a tank each: its fuel is what lasts until the first starves."""
    from flightcheck.flight import jsbsim_props as jp
    from flightcheck.flight.fdm import InitialCondition, trim
    from flightcheck.flight.fuel import open_store

    card = get_airframe("T38")
    t = trim(card, InitialCondition(0.0, 0.0, 1000.0, 0.0, 0.0, card.cruise_mps), 1 / 120, 0)
    store = open_store(t.props, card, len(t.throttles.engines))
    assert store is not None and store.feeds == ((0,), (1,))
    tanks = store.tank_fuel_kg()
    assert store.left() == pytest.approx(2 * min(tanks))
    assert store.total() == pytest.approx(sum(tanks))
    assert store.empty() is None
    t.props.set(jp.tank_prop("contents", 0), 0.0)
    assert store.empty() == "engine 0 starved (its tanks 0 hold no usable fuel)"
    assert store.left() == 0.0 and store.total() == pytest.approx(tanks[1])
