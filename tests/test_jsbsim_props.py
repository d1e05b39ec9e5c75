"""The JSBSim property door: unit conversions, and refusal of names it does not know."""

from __future__ import annotations

import math

import pytest

from flightcheck.airframe import get_airframe
from flightcheck.flight import jsbsim_props as jp
from flightcheck.flight.fdm import build_fdm


@pytest.fixture(scope="module")
def fdm():  # type: ignore[no-untyped-def]
    return build_fdm(get_airframe("c172x"), 1.0 / 120.0)


def test_unit_conversions() -> None:
    assert jp.ft_to_m(1.0) == 0.3048
    assert jp.m_to_ft(0.3048) == pytest.approx(1.0)
    assert jp.kt_to_mps(1.0) == pytest.approx(1852.0 / 3600.0)
    assert jp.mps_to_kt(jp.kt_to_mps(97.0)) == pytest.approx(97.0)
    assert pytest.approx(math.pi / 180) == jp.DEG_RAD


def test_every_declared_property_exists_in_c172x(fdm) -> None:  # type: ignore[no-untyped-def]
    """Every property the flight loop needs; the optional ones (other engines, gear, a
    turbine's spools…) only where a model has them."""
    pm = fdm.get_property_manager()
    missing = [p.path for p in jp.ALL if not p.optional and not pm.hasNode(p.path)]
    assert missing == []
    indexed = [p.path for p in jp.ALL if p.optional and pm.hasNode(p.path) and "[" in p.path]
    assert indexed == [jp.tank_prop(name, 1).path for name in jp._TANK_PATHS]  # its 2nd tank


def test_fuel_and_battery_properties_in_si() -> None:
    """The tanks' contents in kg (the c172x's 2 × 130 lb), the battery's energy in J."""
    from flightcheck.flight.fdm import build_model, rerun_ic

    props = jp.Properties(build_fdm(get_airframe("c172x"), 1.0 / 120.0))
    assert props.get(jp.tank_prop("contents", 1)) == pytest.approx(130 * 0.45359237)
    assert props.get(jp.tank_prop("density", 0)) == pytest.approx(6.6 * 0.45359237 / 3.785411784e-3)
    assert not props.has(jp.BATTERY_LEFT_J) and not props.has(jp.tank_prop("contents", 2))
    with pytest.raises(jp.PropertyError, match="no declared tank property"):
        jp.tank_prop("contents", jp.MAX_TANKS)
    card = get_airframe("aerosonde")
    fdm = build_model(card.model, card.model_path, 1.0 / 120.0).fdm
    rerun_ic(fdm)
    sonde = jp.Properties(fdm)
    assert sonde.get(jp.BATTERY_USABLE_J) == pytest.approx(0.8 * 44.4 * 16 * 3600)
    assert sonde.get(jp.BATTERY_LEFT_J) == sonde.get(jp.BATTERY_USABLE_J)


def test_writes_and_reads_in_si(fdm) -> None:  # type: ignore[no-untyped-def]
    props = jp.Properties(fdm)
    props.set(jp.IC_ALT_M, 1000.0)
    assert fdm["ic/h-sl-ft"] == pytest.approx(1000.0 / 0.3048)
    assert props.get(jp.IC_ALT_M) == pytest.approx(1000.0)
    props.set(jp.IC_TAS_MPS, 50.0)
    assert fdm["ic/vt-kts"] == pytest.approx(50.0 * 3600 / 1852)
    props.set(jp.IC_HEADING_RAD, math.pi / 2)
    assert fdm["ic/psi-true-deg"] == pytest.approx(90.0)
    write = props.writer(jp.WIND_NORTH_MPS)
    write(3.048)
    assert fdm["atmosphere/wind-north-fps"] == pytest.approx(10.0)
    read = props.reader((jp.IC_ALT_M, jp.IC_TAS_MPS))
    assert read() == pytest.approx([1000.0, 50.0])


def test_refuses_undeclared_names(fdm) -> None:  # type: ignore[no-untyped-def]
    props = jp.Properties(fdm)
    pm = fdm.get_property_manager()
    with pytest.raises(jp.PropertyError, match="undeclared"):
        props.set_path("fcs/aileron-cmd-nrom", 0.1)  # misspelt
    with pytest.raises(jp.PropertyError, match="undeclared"):
        props.get_path("velocities/vt-kts-typo")
    with pytest.raises(jp.PropertyError, match="undeclared"):
        props.set(jp.Prop("fcs/bogus-cmd", 1.0, True), 0.0)
    assert not pm.hasNode("fcs/aileron-cmd-nrom")  # nothing was created by the refused write
    assert not pm.hasNode("fcs/bogus-cmd")


def test_refuses_names_the_model_lacks(fdm, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    ghost = jp.Prop("fcs/ghost-cmd-norm", 1.0, True)
    monkeypatch.setitem(jp.BY_PATH, ghost.path, ghost)  # declared, but not in the model
    props = jp.Properties(fdm)
    with pytest.raises(jp.PropertyError, match="model has no property"):
        props.set(ghost, 1.0)
    assert not fdm.get_property_manager().hasNode(ghost.path)


def test_refuses_writing_read_only(fdm) -> None:  # type: ignore[no-untyped-def]
    props = jp.Properties(fdm)
    with pytest.raises(jp.PropertyError, match="read-only"):
        props.set(jp.ALT_M, 0.0)
    with pytest.raises(jp.PropertyError, match="read-only"):
        props.writer(jp.TAS_MPS)


# A failed turn trim's report, as JSBSim 1.3 prints it at debug level 1 (pa28, 50 m/s, 30°)
TRIM_REPORT = """
  Sorry, rdot doesn't appear to be trimmable

  Trim failed
  Angle of Attack     : 0.56   wdot : -1.17e+01 Tolerance: 1e-03  Failed
  Throttle            : 1      udot : -8.14e-02 Tolerance: 1e-03  Failed
  Pitch Trim          : -0.23  qdot : -1.10e+00 Tolerance: 1e-04  Failed
  Sideslip            : 17     vdot : 1.60e+01  Tolerance: 1e-03  Failed
  Ailerons            : 0.7    pdot : -5.02e-01 Tolerance: 1e-04  Failed
  Rudder              : 1      rdot : -5.39e-05 Tolerance: 1e-04  Passed
  Trim Results:
"""


def test_trim_diagnosis_names_the_axis_and_the_failed_ones() -> None:
    text = jp.trim_diagnosis(TRIM_REPORT)
    assert text.startswith("rdot doesn't appear to be trimmable; failed: wdot (Angle of Attack")
    assert "udot (Throttle 1)" in text and "rdot (Rudder" not in text  # rdot passed
    assert "\n" not in text
    assert jp.trim_diagnosis("") == "no convergence within the iteration limit"


def test_a_failed_trim_carries_jsbsims_diagnosis_and_prints_nothing(
    capfd: pytest.CaptureFixture[str],
) -> None:
    fdm = build_fdm(get_airframe("c172x"), 1.0 / 120.0)
    props = jp.Properties(fdm)
    props.set(jp.IC_ALT_M, 1000.0)
    props.set(jp.IC_TAS_MPS, 12.0)  # far below the stall
    fdm.run_ic()
    props.set(jp.SET_RUNNING, -1.0)
    with pytest.raises(jp.TrimFailed) as exc:
        props.trim(jp.TRIM_FULL)
    assert "failed:" in str(exc.value) or "trimmable" in str(exc.value)
    assert capfd.readouterr() == ("", "")  # JSBSim's report went to the diagnosis, not the terminal


def test_captured_output_keeps_what_c_code_prints(capfd: pytest.CaptureFixture[str]) -> None:
    import ctypes

    with jp.captured_output() as out:
        ctypes.CDLL(None).printf(b"from C\n")
    assert out.lines == ("from C",)
    assert capfd.readouterr().out == ""


def test_a_card_may_declare_properties_checked_against_the_model(fdm) -> None:  # type: ignore[no-untyped-def]
    flaps = jp.declared("fcs/flap-cmd-norm")
    assert flaps is jp.FLAP_CMD  # a name this module owns: its own record
    mine = jp.declared("ap/elevator_cmd")  # the c172x's own autopilot input
    props = jp.Properties(fdm, (mine,))
    props.set_path("ap/elevator_cmd", 0.0)
    assert props.get(mine) == 0.0
    with pytest.raises(jp.PropertyError, match="undeclared"):
        jp.Properties(fdm).set(mine, 0.0)  # not declared by this card
    ghost = jp.declared("ap/elevator_cmdd")
    with pytest.raises(jp.PropertyError, match="model has no property"):
        jp.Properties(fdm, (ghost,)).set(ghost, 0.0)
    assert not fdm.get_property_manager().hasNode("ap/elevator_cmdd")
    with pytest.raises(jp.PropertyError, match="not a JSBSim property path"):
        jp.declared("fcs/flap cmd")
    with pytest.raises(jp.PropertyError, match="read-only"):
        jp.declared("velocities/vt-fps")


def test_engine_properties_are_declared_per_engine() -> None:
    assert jp.engine_prop("throttle", 0) is jp.THROTTLE_CMD
    assert jp.engine_prop("throttle", 1).path == "fcs/throttle-cmd-norm[1]"
    assert jp.engine_prop("running", 2).path == "propulsion/engine[2]/set-running"
    assert jp.engine_prop("thrust", 0).to_si == pytest.approx(4.4482216152605)
    with pytest.raises(jp.PropertyError):
        jp.engine_prop("throttle", jp.MAX_ENGINES)
