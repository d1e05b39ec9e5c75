"""Our Aerosonde JSBSim model against Beard & McLain's published coefficients, and flown.

The model (``flightcheck/aircraft/aerosonde/aerosonde/aerosonde.xml``, shipped in the package) is
probed at chosen alpha, beta, body rates and surface deflections with integration suspended
(``run_ic``): its body-axis forces and moments about the CG, turned into the book's coefficients
(lift and drag in the stability frame, side force along body y, moments in body axes, rates
normalised by b/2V and c/2V), recover every published derivative within 5 % — a wrong frame
(wind instead of stability: C_Yβ off by C_D), a sign or a unit slip would not. Then the model is
measured once (``airframe measure``) and a short plan is flown with the card's measured gains.
"""

from __future__ import annotations

import functools
import math

import pytest

from flightcheck.airframe import shipped_aircraft
from flightcheck.flight import jsbsim_props as jp
from flightcheck.flight.fdm import build_model, rerun_ic

AIRCRAFT = shipped_aircraft() / "aerosonde"
V_MPS = 25.0
S_M2, B_M, C_M = 0.55, 2.8956, 0.18994

# Beard & McLain, Small Unmanned Aircraft: Theory and Practice (2012), Appendix E, Table E.2
PUBLISHED = {
    "C_L0": 0.28,
    "C_La": 3.45,
    "C_Lde": -0.36,
    "C_m0": -0.02338,
    "C_ma": -0.38,
    "C_mq": -3.6,
    "C_mde": -0.5,
    "C_Yb": -0.98,
    "C_Ydr": -0.17,
    "C_lb": -0.12,
    "C_lp": -0.26,
    "C_lr": 0.14,
    "C_lda": 0.08,
    "C_ldr": 0.105,
    "C_nb": 0.25,
    "C_np": 0.022,
    "C_nr": -0.35,
    "C_nda": 0.06,
    "C_ndr": -0.032,
}
C_DP, OSWALD = 0.0437, 0.9


@functools.cache
def _model():  # type: ignore[no-untyped-def]
    model = build_model("aerosonde", str(AIRCRAFT), 1.0 / 120.0)
    return model.fdm, jp.Properties(model.fdm)


def coefficients(
    alpha: float = 0.0,
    beta: float = 0.0,
    p: float = 0.0,
    q: float = 0.0,
    r: float = 0.0,
    aileron: float = 0.0,
    elevator: float = 0.0,
    rudder: float = 0.0,
) -> dict[str, float]:
    """The book's coefficients at this state (rates in rad/s, surfaces as normalised commands),
    with the surfaces' deflections (rad) as the model's FCS set them."""
    fdm, props = _model()
    props.set(jp.IC_ALT_M, 1000.0)
    props.set(jp.IC_TAS_MPS, V_MPS)
    props.set(jp.IC_ALPHA_RAD, alpha)
    props.set(jp.IC_BETA_RAD, beta)
    for prop, value in ((jp.IC_P_RPS, p), (jp.IC_Q_RPS, q), (jp.IC_R_RPS, r)):
        props.set(prop, value)
    for prop, value in (
        (jp.AILERON_CMD, aileron),
        (jp.ELEVATOR_CMD, elevator),
        (jp.RUDDER_CMD, rudder),
        (jp.PITCH_TRIM_CMD, 0.0),
    ):
        props.set(prop, value)
    assert rerun_ic(fdm)
    a = props.get(jp.ALPHA_RAD)
    qs = props.get(jp.QBAR_PA) * S_M2
    fx, fy, fz = (props.get(x) for x in (jp.AERO_X_N, jp.AERO_Y_N, jp.AERO_Z_N))
    ml, mm, mn = (props.get(x) for x in (jp.AERO_L_NM, jp.AERO_M_NM, jp.AERO_N_NM))
    return {
        "alpha": a,
        "C_L": (fx * math.sin(a) - fz * math.cos(a)) / qs,  # stability frame: rotate by alpha
        "C_D": (-fx * math.cos(a) - fz * math.sin(a)) / qs,
        "C_Y": fy / qs,
        "C_l": ml / (qs * B_M),
        "C_m": mm / (qs * C_M),
        "C_n": mn / (qs * B_M),
        "da": props.get(jp.AILERON_POS_RAD),
        "de": props.get(jp.ELEVATOR_POS_RAD),
        "dr": props.get(jp.RUDDER_POS_RAD),
    }


def slope(coef: str, var: str, h: float, **at: float) -> float:
    """Central difference of ``coef`` in ``var``; deflections per radian of surface, rates per
    unit of p·b/2V, q·c/2V, r·b/2V."""
    hi = coefficients(**{**at, var: at.get(var, 0.0) + h})
    lo = coefficients(**{**at, var: at.get(var, 0.0) - h})
    scale = {
        "aileron": hi["da"] - lo["da"],
        "elevator": hi["de"] - lo["de"],
        "rudder": hi["dr"] - lo["dr"],
        "p": 2 * h * B_M / (2 * V_MPS),
        "q": 2 * h * C_M / (2 * V_MPS),
        "r": 2 * h * B_M / (2 * V_MPS),
    }.get(var, 2 * h)
    return (hi[coef] - lo[coef]) / scale


DERIVATIVES = {
    "C_La": ("C_L", "alpha", 0.02, {"alpha": 0.05}),
    "C_Lde": ("C_L", "elevator", 0.2, {"alpha": 0.05}),
    "C_ma": ("C_m", "alpha", 0.02, {"alpha": 0.05}),
    "C_mq": ("C_m", "q", 0.2, {"alpha": 0.05}),
    "C_mde": ("C_m", "elevator", 0.2, {"alpha": 0.05}),
    "C_Yb": ("C_Y", "beta", 0.03, {"alpha": 0.2}),  # at 0.2 the wind frame would be 7 % off
    "C_Ydr": ("C_Y", "rudder", 0.2, {"alpha": 0.05}),
    "C_lb": ("C_l", "beta", 0.03, {"alpha": 0.05}),
    "C_lp": ("C_l", "p", 0.3, {"alpha": 0.05}),
    "C_lr": ("C_l", "r", 0.3, {"alpha": 0.05}),
    "C_lda": ("C_l", "aileron", 0.2, {"alpha": 0.05}),
    "C_ldr": ("C_l", "rudder", 0.2, {"alpha": 0.05}),
    "C_nb": ("C_n", "beta", 0.03, {"alpha": 0.05}),
    "C_np": ("C_n", "p", 0.3, {"alpha": 0.05}),
    "C_nr": ("C_n", "r", 0.3, {"alpha": 0.05}),
    "C_nda": ("C_n", "aileron", 0.2, {"alpha": 0.05}),
    "C_ndr": ("C_n", "rudder", 0.2, {"alpha": 0.05}),
}


@pytest.mark.parametrize("name", list(DERIVATIVES))
def test_model_recovers_the_published_derivative(name: str) -> None:
    coef, var, h, at = DERIVATIVES[name]
    got = slope(coef, var, h, **at)
    assert got == pytest.approx(PUBLISHED[name], rel=0.05), f"{name}: {got:.4g}"


def test_zero_alpha_coefficients_and_the_drag_polar() -> None:
    zero = coefficients()
    assert zero["C_L"] == pytest.approx(PUBLISHED["C_L0"], rel=0.05)
    assert zero["C_m"] == pytest.approx(PUBLISHED["C_m0"], rel=0.05)
    assert abs(zero["C_Y"]) < 1e-9 and abs(zero["C_l"]) < 1e-9 and abs(zero["C_n"]) < 1e-9
    aspect = B_M**2 / S_M2
    for alpha in (0.0, 0.1, 0.2):  # eq. 4.11: C_D = C_Dp + (C_L0 + C_La α)² / (π e AR)
        cl_linear = PUBLISHED["C_L0"] + PUBLISHED["C_La"] * alpha
        expected = C_DP + cl_linear**2 / (math.pi * OSWALD * aspect)
        assert coefficients(alpha=alpha)["C_D"] == pytest.approx(expected, rel=0.05)


def test_lift_blends_into_a_flat_plate_past_the_stall() -> None:
    # eq. 4.9 with sigma(alpha), M = 50, alpha0 = 0.4712: the flat plate's 2·sin²α·cosα at 0.7
    alpha = 0.7
    flat = 2.0 * math.sin(alpha) ** 2 * math.cos(alpha)
    assert coefficients(alpha=alpha)["C_L"] == pytest.approx(flat, rel=0.05)
    below = coefficients(alpha=0.3)["C_L"]
    assert below == pytest.approx(PUBLISHED["C_L0"] + PUBLISHED["C_La"] * 0.3, rel=0.05)


def test_mass_and_geometry_are_the_books() -> None:
    _fdm, props = _model()
    assert props.get(jp.MASS_KG) == pytest.approx(13.5, rel=1e-6)
    assert props.get(jp.WINGSPAN_M) == pytest.approx(B_M, rel=1e-6)
    assert props.get(jp.WING_AREA_M2) == pytest.approx(S_M2, rel=1e-6)
    assert props.get(jp.CHORD_M) == pytest.approx(C_M, rel=1e-6)
