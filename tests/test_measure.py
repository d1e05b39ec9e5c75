"""``airframe measure`` and ``airframe list``: what a measurement finds, the gains it derives, the
card it drafts, the one line for a model it cannot fly — and the Aerosonde flown on its card.

The Aerosonde is measured once per session (about 2 s); the c172x's plant (step responses only)
once, to check that the gain rules give back its hand-tuned card.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import pytest

from flightcheck.airframe import (
    G_MPS2,
    AirframeError,
    get_airframe,
    parse_card,
    shipped_aircraft,
)
from flightcheck.cli import main
from flightcheck.flight import jsbsim_props as jp
from flightcheck.flight.fdm import InitialCondition, trim
from flightcheck.flight.measure.card import draft_card
from flightcheck.flight.measure.gains import measure_gains
from flightcheck.flight.measure.measure import (
    CannotFly,
    default_startup,
    identify,
    measure,
    measuring_card,
    model_facts,
    trim_point,
)
from flightcheck.flight.measure.steps import Plant
from flightcheck.run import run_scenario
from flightcheck.scenario.load import parse_scenario

REPO = Path(__file__).resolve().parents[1]
AEROSONDE_DIR = str(shipped_aircraft() / "aerosonde")


@functools.cache
def aerosonde():  # type: ignore[no-untyped-def]
    return measure("aerosonde", AEROSONDE_DIR)


def test_the_aerosonde_trims_level_and_turns_across_its_card_band() -> None:
    m = aerosonde()
    card = get_airframe("aerosonde")
    level = [p.airspeed_mps for p in m.level]
    turns = [t.airspeed_mps for t in m.turns]
    assert min(level) < card.min_speed_mps and max(level) > card.max_speed_mps
    assert min(turns) < card.min_speed_mps and max(turns) > card.max_speed_mps
    for t in m.turns:  # a steady coordinated turn: ψ̇ = g·tanφ/V (closed form)
        ideal = G_MPS2 * math.tan(t.bank_rad) / t.airspeed_mps
        assert t.turn_rate_rps == pytest.approx(ideal, rel=0.06)
        assert abs(math.degrees(t.bank_rad) - 30.0) < 3.0
    inside = [t for t in m.turns if card.min_speed_mps <= t.airspeed_mps <= card.max_speed_mps]
    assert inside and all(t.throttle <= 0.9 for t in inside)  # throttle left at the bank limit


def test_the_shipped_aerosonde_card_is_the_measured_draft() -> None:
    m = aerosonde()
    card = get_airframe("aerosonde")
    assert (card.min_speed_mps, card.cruise_mps, card.max_speed_mps) == (
        m.min_speed_mps,
        m.cruise_mps,
        m.max_speed_mps,
    )
    assert card.stall_alpha_deg == pytest.approx(math.degrees(m.stall_alpha_rad), abs=0.05)
    for key, value in m.gains.values:  # the gains, as drafted (3 significant figures)
        assert getattr(card, key) == pytest.approx(value, rel=0.01, abs=1e-3), key


def test_the_draft_card_parses_and_says_what_it_measured(tmp_path: Path) -> None:
    m = aerosonde()
    folder = tmp_path / "uav"
    folder.mkdir()
    text = draft_card(m, str(folder))
    card = parse_card(text, folder / "airframe.toml", "uav")
    assert card.model == "aerosonde"
    assert Path(card.model_dir) == Path(AEROSONDE_DIR).resolve()
    assert card.cruise_mps == m.cruise_mps and card.engines == m.engines
    assert "# The trims at 1000 m" in text and "flown" in text  # JSBSim's turn trim fails


def test_the_aerosonde_flies_a_short_plan_with_its_measured_gains() -> None:
    sc = parse_scenario(
        """
name = "aerosonde-short"
[origin]
lat_deg = 31.25
lon_deg = 32.30
[[sam]]
id = "sam1"
position_m = [1500.0, 300.0]
range_m = 300.0
[[vehicle]]
id = "uav1"
position_m = [0.0, 0.0]
heading_deg = 0.0
altitude_m = 1000.0
airframe = "aerosonde"
target = "t1"
[[target]]
id = "t1"
position_m = [3000.0, 500.0]
""",
        path="aerosonde-short.toml",
    )
    result = run_scenario(sc)
    trace = result.traces[0]
    assert trace.end.ok, trace.end.detail
    assert result.verdict.passed, [c for c in result.verdict.checks if not c.passed]
    trims = [e for e in trace.events if e.kind == "trim"]  # the start turn would not trim
    assert trims and "longitudinal" in trims[0].detail and "turn trim:" in trims[0].detail


ISA_RHO_1000M = 1.11164  # kg/m³, the standard atmosphere at 1000 m


def test_the_gain_rules_give_back_the_c172x_card() -> None:
    """The design constants are the c172x's: its measured plant must give its tuned gains."""
    facts = model_facts("c172x")
    startup, settle, engines = default_startup(facts)
    card = measuring_card(facts, (), 0.0, (), 30.0)
    level = [trim_point(card, 1000.0, v, 0.0) for v in (48.0, 50.0, 52.0)]
    plant = identify(card, 1000.0, 50.0, facts.mass_kg, level)  # type: ignore[arg-type]
    u = level[1].throttle  # type: ignore[union-attr]
    gains = measure_gains(plant, plant.speed_a2 * facts.mass_kg * (1 - u), facts.mass_kg * G_MPS2)
    tuned = get_airframe("c172x")
    for key, value in gains.values:
        if key in ("roll_lag_s",):  # the card's 0.5 s includes the roll-rate slew
            continue
        if key == "qbar_ref_pa":  # the hand-tuned card is not scheduled; the plant's q̄ is ½ρV²
            assert value == pytest.approx(0.5 * ISA_RHO_1000M * 50.0**2, rel=0.01)
            continue
        assert value == pytest.approx(getattr(tuned, key), rel=0.2), key
    assert startup and settle == 3.0 and engines[0].mixture == 1.0  # starter, magnetos


def test_the_gains_place_the_closed_loops_they_promise() -> None:
    """Closed forms: the roll loop's ω² = a2·kp and 2ζω = a1 + a2·kd; the pitch loop's
    ω² = a2 + a3·kp; the speed loop's ω² = a_V2·ki; the roll cap holds at 8 rad/s."""
    plant = Plant(50.0, 4.0, 5.0, 1.25, -0.17, -0.69, 0.05, 0.13, 0.013, -20.0, -2.0, 3.5,
                  -3.5, 5.2, 0.5, 22.0, 0.0, 0.03, 4.0, 1.5)  # fmt: skip
    g = measure_gains(plant, 1000.0, 10000.0).card_values()
    omega = math.sqrt(5.0 * g["roll_kp"])
    assert (4.0 + 5.0 * g["roll_kd"]) / (2 * omega) == pytest.approx(0.75)
    a1, a2 = -(-3.5 - 2.0), (-3.5 * -2.0) + 20.0
    w_theta = math.sqrt(a2 + 3.5 * g["pitch_kp"])
    assert (a1 + 3.5 * g["pitch_kd"]) / (2 * w_theta) == pytest.approx(0.75)
    assert math.sqrt(4.0 * g["speed_ki"]) == pytest.approx(0.3)
    fast = Plant(**{**plant.__dict__, "roll_a2": 100.0})
    assert math.sqrt(100.0 * measure_gains(fast, 1000.0, 1e4).card_values()["roll_kp"]) == (
        pytest.approx(8.0)
    )


@pytest.mark.parametrize(
    ("model", "why"),
    [
        ("pc7", "turboprop gives no power while the trim evaluates"),
        ("p51d", "fcs/throttle-pos-norm does not follow fcs/throttle-cmd-norm"),
    ],
)
def test_a_model_it_cannot_fly_is_one_line_naming_why(model: str, why: str) -> None:
    with pytest.raises(CannotFly) as exc:
        measure(model)
    assert why in str(exc.value) and "\n" not in str(exc.value)


def test_measure_cli_one_line_and_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["airframe", "measure", "pc7"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cannot fly: pc7: ")
    assert main(["airframe", "measure", "b747x"]) == 2
    assert "unknown JSBSim model" in capsys.readouterr().err
    assert main(["airframe", "measure", "c172x", "--speeds", "40:20"]) == 2
    assert "--speeds" in capsys.readouterr().err


def test_list_shows_every_card_with_its_models_mass_and_span(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    mine = tmp_path / "c172x"  # a card on the path shadows the built-in one of the same name
    mine.mkdir()
    text = (shipped_aircraft() / "c172x" / "airframe.toml").read_text()
    (mine / "airframe.toml").write_text(text.replace("cruise_mps = 50.0", "cruise_mps = 51.0"))
    monkeypatch.setenv("FLIGHTCHECK_AIRCRAFT_PATH", str(tmp_path))
    assert main(["airframe", "list", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert set(rows["c172x"]) == {
        "name",
        "model",
        "mass_kg",
        "wingspan_m",
        "cruise_mps",
        "min_speed_mps",
        "max_speed_mps",
        "max_bank_deg",
        "fuel_kg",
        "battery_wh",
        "cruise_endurance_s",
        "cruise_range_m",
        "cruise_alt_m",
        "source",
    }
    assert rows["c172x"]["source"] == str(mine / "airframe.toml")
    card = get_airframe("c172x")  # the built-in one: its endurance at cruise, from its table
    assert card.endurance is not None and rows["c172x"]["battery_wh"] is None
    assert rows["c172x"]["fuel_kg"] == pytest.approx(card.endurance.usable, abs=0.01)
    use = card.endurance.use_per_s(51.0, 1000.0)  # the shadowing card's cruise
    assert rows["c172x"]["cruise_endurance_s"] == pytest.approx(card.endurance.usable / use)
    assert rows["c172x"]["cruise_range_m"] == pytest.approx(51.0 * card.endurance.usable / use)
    assert rows["aerosonde"]["fuel_kg"] is None
    assert rows["aerosonde"]["battery_wh"] == pytest.approx(0.8 * 44.4 * 16)
    assert rows["c172x"]["cruise_mps"] == 51.0
    assert rows["aerosonde"]["mass_kg"] == pytest.approx(13.5)
    assert rows["aerosonde"]["wingspan_m"] == pytest.approx(2.8956, abs=1e-3)
    assert rows["c172x"]["wingspan_m"] == pytest.approx(36.0 * 0.3048, abs=1e-3)


def test_every_engine_gets_the_autopilots_throttle_scaled() -> None:
    """The T38 has two engines and an FCS that doubles the command: both are commanded, each at
    throttle_scale × the autopilot's throttle, and the trim's throttle is read back unscaled."""
    facts = model_facts("T38")
    startup, _settle, engines = default_startup(facts)
    assert [e.throttle_scale for e in engines] == [0.5, 0.5]
    card = measuring_card(facts, startup, 0.0, engines, 30.0)
    t = trim(card, InitialCondition(0.0, 0.0, 1000.0, 0.0, 0.0, 200.0), 1 / 120, 0)
    assert 0.0 < t.state.throttle < 1.0
    t.throttles.writer()(0.8)
    cmds = [t.props.get(jp.engine_prop("throttle", i)) for i in (0, 1)]
    assert cmds == pytest.approx([0.4, 0.4])


def test_a_misspelt_startup_property_is_refused_before_anything_flies(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = tmp_path / "bad"
    folder.mkdir()
    text = (shipped_aircraft() / "c172x" / "airframe.toml").read_text()
    text += '\n[startup.properties]\n"fcs/flap-cmd-nrom" = 0.0\n'
    (folder / "airframe.toml").write_text(text)
    monkeypatch.setenv("FLIGHTCHECK_AIRCRAFT_PATH", str(tmp_path))
    sc = parse_scenario(
        (REPO / "scenarios" / "direct-line.toml").read_text().replace('"c172x"', '"bad"'),
        path="direct-line.toml",
    )
    with pytest.raises(AirframeError, match=r"flap-cmd-nrom.*model has no property"):
        run_scenario(sc)


def test_the_roll_rate_limit_rolls_in_over_the_same_share_of_every_turn() -> None:
    """The least of 20 % of the full-aileron roll rate, 30 °/s and φmax·ω/12° — the rate that
    rolls into the bank limit while the turn at it turns 12° (the c172x's: 15 °/s at 50 m/s) —
    but at least the rate that rolls in within a sixth of the 18 s L1 period (10 °/s at 30°)."""
    base = Plant(50.0, 4.0, 5.0, 1.25, -0.17, -0.69, 0.05, 0.13, 0.013, -20.0, -2.0, 3.5,
                 -3.5, 5.2, 0.5, 22.0, 0.0, 0.03, 4.0, 1.5)  # fmt: skip
    for v, full_dps in ((200.0, 200.0), (25.0, 140.0), (50.0, 75.0)):
        plant = Plant(**{**base.__dict__, "airspeed_mps": v,
                         "roll_rate_per_aileron": math.radians(full_dps)})  # fmt: skip
        got = measure_gains(plant, 1000.0, 1e4, bank_deg=30.0).card_values()
        turn_dps = math.degrees(G_MPS2 * math.tan(math.radians(30.0)) / v)
        want = max(min(0.2 * full_dps, 30.0, 30.0 * turn_dps / 12.0), 30.0 / (18.0 / 6.0))
        assert got["roll_rate_limit_dps"] == pytest.approx(want), v


def test_measure_endurance_rewrites_only_the_cards_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``measure --endurance`` of the shipped c172x card gives back its table (the figures are
    measured: the same model, the same numbers) and leaves every other line as it was."""
    shipped = (shipped_aircraft() / "c172x" / "airframe.toml").read_text()
    mine = tmp_path / "c172x" / "airframe.toml"
    mine.parent.mkdir()
    without = shipped.split("[endurance]")[0].rstrip("\n") + "\n"  # the table removed
    mine.write_text(without)
    assert main(["airframe", "measure", "--endurance", str(mine)]) == 0
    assert "usable_fuel_kg = 117.93" in capsys.readouterr().out
    assert mine.read_text() == shipped  # added where it was, with the same figures
    assert main(["airframe", "measure", "--endurance", str(mine)]) == 0  # and replaced
    assert mine.read_text() == shipped
    assert main(["airframe", "measure", "--endurance", "c182", "--alts", "1000,2000"]) == 1
    err = capsys.readouterr().err.strip().splitlines()  # its 68 m/s does not trim at 2000 m
    assert len(err) == 1 and err[0].startswith("cannot measure: c182: no level trim at 68.0 m/s")
    assert main(["airframe", "measure", "--endurance", "c172x", "--alts", "2000,1000"]) == 2


def test_the_aerosondes_battery_power_is_its_motors_closed_form() -> None:
    """P = V_in·i, V_in = 44.4 V × throttle, i = (V_in − K_V·Ω)/R (the model's motor), and the
    energy used is its sum over the steps flown (none while trimming)."""
    card = get_airframe("aerosonde")
    t = trim(card, InitialCondition(0.0, 0.0, 1000.0, 0.0, 0.0, 25.0), 1 / 120, 0)
    assert t.props.get(jp.BATTERY_USED_J) == 0.0
    for _ in range(120):
        t.fdm.run()
    v_in = 44.4 * t.fdm["fcs/throttle-pos-norm"]
    i = (v_in - 60.0 / (2.0 * math.pi * 145.0) * t.fdm["systems/propulsion/omega-rad_sec"]) / 0.042
    # (the model's K_V is 0.06585729: i·R is 1.3 % of V_in, so its 7th digit is 1e-4 of i)
    assert t.props.get(jp.BATTERY_POWER_W) == pytest.approx(v_in * i, rel=2e-4)
    assert t.props.get(jp.BATTERY_USED_J) == pytest.approx(v_in * i * 1.0, rel=1e-3)
    assert card.endurance is not None  # the card's figure at its cruise, measured the same way
    assert card.endurance.use_per_s(25.0, 1000.0) == pytest.approx(v_in * i, rel=2e-3)


def test_a_drafted_card_gets_its_endurance_measured(tmp_path: Path) -> None:
    """The full ``measure`` drafts the card, then measures that card's [endurance] at --alts."""
    out = tmp_path / "uav" / "airframe.toml"
    out.parent.mkdir()
    assert main(["airframe", "measure", f"{AEROSONDE_DIR}/aerosonde", "--out", str(out)]) == 0
    card = parse_card(out.read_text(), out, "uav")
    assert card.endurance is not None and card.endurance.kind == "battery"
    assert card.endurance.alts_m == (1000.0,)
    assert card.endurance.speeds_mps[0] == card.min_speed_mps
    shipped = get_airframe("aerosonde").endurance  # the same model, card and altitude
    assert shipped is not None
    assert card.endurance.usable == shipped.usable
    assert card.endurance.level[0] == pytest.approx(shipped.level[0], rel=1e-3)
