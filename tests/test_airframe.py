"""Airframe cards: strict parsing, lookup, overrides, derived limits."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path, PurePosixPath

import pytest

import flightcheck
from conftest import REPO_DIR
from flightcheck.airframe import (
    G_MPS2,
    AirframeError,
    EngineSetup,
    get_airframe,
    known_airframes,
    parse_card,
    resolve_airframe,
    search_path,
    shipped_aircraft,
)

GOOD = """
[model]
jsbsim = "c172x"
[performance]
cruise_mps = 50.0
min_speed_mps = 40.0
max_speed_mps = 60.0
range_m = 100000.0
[limits]
max_bank_deg = 30.0
"""


def card(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, text: str, name: str = "t1") -> Path:
    folder = tmp_path / name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "airframe.toml").write_text(text)
    monkeypatch.setenv("FLIGHTCHECK_AIRCRAFT_PATH", str(tmp_path))
    return folder / "airframe.toml"


def test_shipped_c172x_card() -> None:
    af = get_airframe("c172x")
    assert "c172x" in known_airframes()
    assert af.model == "c172x" and af.model_path is None
    assert 0 < af.min_speed_mps <= af.cruise_mps <= af.max_speed_mps
    assert get_airframe("c172x") is af  # cached


def test_every_shipped_card_and_model_file_is_package_data() -> None:
    """A file under ``flightcheck/aircraft/`` that no package-data glob names would be missing
    from a wheel, and only an install outside the checkout would show it."""
    globs = tomllib.loads((REPO_DIR / "pyproject.toml").read_text(encoding="utf-8"))["tool"][
        "setuptools"
    ]["package-data"]["flightcheck"]
    root = shipped_aircraft()
    files = [p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    assert len(files) >= len(known_airframes()) + 2  # the cards and the aerosonde's model
    for path in files:
        rel = PurePosixPath("aircraft", *path.relative_to(root).parts)
        assert any(rel.match(g) for g in globs), f"{rel}: not in the package data"
    assert root == Path(flightcheck.__file__).parent / "aircraft"
    assert search_path()[-1] == root  # after $FLIGHTCHECK_AIRCRAFT_PATH


def test_derived_turn_rate_and_radius() -> None:
    af = get_airframe("c172x")
    v = 55.0
    omega = G_MPS2 * math.tan(math.radians(af.max_bank_deg)) / v
    assert af.turn_rate_limit_dps(v) == pytest.approx(math.degrees(omega))
    assert af.min_turn_radius_m(v) == pytest.approx(v / omega / (1 - af.turn_reserve))
    given = resolve_airframe("c172x", {"turn_rate_limit_dps": 3.0})
    assert given.turn_rate_limit_dps(v) == 3.0
    assert given.min_turn_radius_m(v) == pytest.approx(v / math.radians(3.0) / 0.8)


def test_overrides_are_checked() -> None:
    assert resolve_airframe("c172x", {"max_bank_deg": 25.0}).max_bank_deg == 25.0
    with pytest.raises(AirframeError, match="not an airframe field"):
        resolve_airframe("c172x", {"wingspan_m": 10.0})
    with pytest.raises(AirframeError, match="max_bank_deg"):
        resolve_airframe("c172x", {"max_bank_deg": 95.0})


def test_unknown_airframe() -> None:
    with pytest.raises(AirframeError, match=r'unknown airframe "b747".*c172x'):
        get_airframe("b747")


@pytest.mark.parametrize(
    ("extra", "where"),
    [
        ("[limits2]\nx = 1\n", "limits2: unknown table"),
        ("[autopilot]\nroll_kpp = 1.0\n", "autopilot.roll_kpp: unknown key"),
        ('[autopilot]\nroll_kp = "high"\n', "autopilot.roll_kp: expected a number"),
        ("[tracking]\nmax_xtrack_leg_m = -5.0\n", "max_xtrack_leg_m: must be > 0"),
    ],
)
def test_bad_card_names_path_and_key(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, extra: str, where: str
) -> None:
    path = card(tmp_path, monkeypatch, GOOD + extra)
    with pytest.raises(AirframeError) as exc:
        get_airframe("t1")
    msg = str(exc.value)
    assert str(path) in msg and where in msg and "\n" not in msg


def test_missing_required_and_bad_speed_order(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    card(tmp_path, monkeypatch, GOOD.replace("range_m = 100000.0\n", ""), "t2")
    with pytest.raises(AirframeError, match="range_m: missing"):
        get_airframe("t2")
    card(tmp_path, monkeypatch, GOOD.replace("min_speed_mps = 40.0", "min_speed_mps = 55.0"), "t3")
    with pytest.raises(AirframeError, match="min_speed_mps <= cruise_mps"):
        get_airframe("t3")


def test_model_kept_in_the_cards_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = GOOD.replace('jsbsim = "c172x"', 'jsbsim = "mine"\ndir = "models"')
    path = card(tmp_path, monkeypatch, text, "t4")
    with pytest.raises(AirframeError, match=r"model\.dir"):
        get_airframe("t4")  # no models/ folder yet
    model = path.parent / "models" / "mine"
    model.mkdir(parents=True)
    (model / "mine.xml").write_text("<fdm_config/>")
    path.write_text(text + "\n")  # a new text: not the cached card
    af = get_airframe("t4")
    assert af.model == "mine" and af.model_path == str((path.parent / "models").resolve())


def test_startup_and_engines_are_read_in_order(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    text = GOOD + (
        '[startup]\nsettle_s = 2.0\n[startup.properties]\n"gear/gear-cmd-norm" = 0.0\n'
        '"propulsion/starter_cmd" = 1\n'
        "[[engine]]\nthrottle_scale = 0.5\nmixture = 1.0\n[[engine]]\npropeller = 0.3\n"
    )
    card(tmp_path, monkeypatch, text, "t5")
    af = get_airframe("t5")
    assert af.startup == (("gear/gear-cmd-norm", 0.0), ("propulsion/starter_cmd", 1.0))
    assert af.settle_s == 2.0
    assert af.engines == (EngineSetup(0.5, 1.0, None), EngineSetup(1.0, None, 0.3))
    with pytest.raises(AirframeError, match="not an airframe field"):
        resolve_airframe("t5", {"settle_s": 1.0})  # start-up is the card's, not a scenario's


@pytest.mark.parametrize(
    ("extra", "where"),
    [
        ("[startup]\nsettle = 1.0\n", "startup.settle: unknown key"),
        ("[startup]\nsettle_s = -1.0\n", "startup.settle_s: must be >= 0"),
        ('[startup.properties]\n"gear/gear-cmd-norm" = "up"\n', "expected a number"),
        ('[startup.properties]\n"gear cmd" = 0\n', "not a property"),
        ("[[engine]]\nthrottle_scale = 0.0\n", "engine[0].throttle_scale: must be > 0"),
        ("[[engine]]\nmixture = 1.5\n", "engine[0].mixture: must be within [0, 1]"),
        ("[[engine]]\nthrottle = 1.0\n", "engine[0].throttle: unknown key"),
        ("[engine]\nmixture = 1.0\n", "engine: expected [[engine]] tables"),
    ],
)
def test_bad_startup_or_engine_names_the_key(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, extra: str, where: str
) -> None:
    path = card(tmp_path, monkeypatch, GOOD + extra, "t6")
    with pytest.raises(AirframeError) as exc:
        get_airframe("t6")
    assert str(path) in str(exc.value) and where in str(exc.value)


def test_a_fly_by_wire_card_names_its_fcs_gains(tmp_path: Path) -> None:
    """loop is "conventional" or "fbw"; an fbw card without its FCS's roll rate and g per unit
    is refused in one line."""
    base = (shipped_aircraft() / "c172x" / "airframe.toml").read_text()
    for extra, message in (
        ('loop = "rate"', "autopilot.loop: expected one of conventional, fbw, got 'rate'"),
        ('loop = "fbw"', 'autopilot.fbw_roll_rate_dps: must be > 0 for loop = "fbw"'),
        ('loop = "fbw"\nfbw_roll_rate_dps = 150.0', "autopilot.fbw_g_per_unit: must be > 0"),
    ):
        text = base.replace("[autopilot]\n", f"[autopilot]\n{extra}\n")
        with pytest.raises(AirframeError, match=re.escape(message)):
            parse_card(text, tmp_path / "airframe.toml", "mine")
    fbw = 'loop = "fbw"\nfbw_roll_rate_dps = 150.0\nfbw_g_per_unit = 8.0\n'
    ok = base.replace("[autopilot]\n", f"[autopilot]\n{fbw}")
    card = parse_card(ok, tmp_path / "airframe.toml", "mine")
    assert (card.loop, card.fbw_roll_rate_dps, card.fbw_g_per_unit) == ("fbw", 150.0, 8.0)
