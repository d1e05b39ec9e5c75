"""The autopilot: its laws (L1 geometry, bank clipping, roll-rate limit, ToA), path tracking, and
each phase of ``Autopilot.step`` called directly."""

from __future__ import annotations

import dataclasses
import math

import pytest

from flightcheck.airframe import G_MPS2, get_airframe
from flightcheck.flight.autopilot import (
    SCHEDULE_MAX,
    SCHEDULE_MIN,
    ArrivalTimeControl,
    Autopilot,
    Sensors,
    Trim,
    bank_limit_rad,
    feed_forward_curvature_1pm,
    l1_distance_m,
    l1_lateral_accel,
    schedule_factor,
    slew,
    speed_integrator,
    toa_airspeed_mps,
)
from flightcheck.flight.tracker import PathTracker, TrackPoint, wrap_pi
from flightcheck.geometry import Arc, Line
from flightcheck.planning.timing import CALM, SteadyWind, path_time_s


def test_l1_zero_on_track_and_aligned() -> None:
    a = l1_lateral_accel(
        xtrack_m=0.0, course_error_rad=0.0, groundspeed_mps=50, l1_m=200, damping=0.75
    )
    assert a == 0.0


def test_l1_small_offset_matches_linearisation() -> None:
    # a = K V²/L1 sin(−asin(e/L1)) = −K V² e / L1²  (K = 4ζ²)
    v, l1, e, zeta = 50.0, 200.0, 2.0, 0.75
    a = l1_lateral_accel(xtrack_m=e, course_error_rad=0.0, groundspeed_mps=v, l1_m=l1, damping=zeta)
    assert a == pytest.approx(-4 * zeta**2 * v**2 * e / l1**2, rel=1e-9)


def test_l1_signs_and_saturation() -> None:
    kw = {"groundspeed_mps": 50.0, "l1_m": 200.0, "damping": 0.75}
    assert l1_lateral_accel(xtrack_m=30.0, course_error_rad=0.0, **kw) < 0  # right → turn left
    assert l1_lateral_accel(xtrack_m=-30.0, course_error_rad=0.0, **kw) > 0
    assert l1_lateral_accel(xtrack_m=0.0, course_error_rad=0.2, **kw) < 0  # pointing right
    # far off track the intercept is capped at 45° and η at 90°: the command saturates
    far = l1_lateral_accel(xtrack_m=5000.0, course_error_rad=math.pi / 2, **kw)
    assert far == pytest.approx(-4 * 0.75**2 * 50.0**2 / 200.0)


def test_l1_distance() -> None:
    assert l1_distance_m(55.0, period_s=18.0, damping=0.75) == pytest.approx(
        0.75 * 18 * 55 / math.pi
    )


def test_bank_limit_from_turn_rate() -> None:
    af = dataclasses.replace(get_airframe("c172x"), turn_rate_limit_dps_given=3.0)
    v = 55.0
    want = math.atan(math.radians(3.0) * v / G_MPS2)
    assert bank_limit_rad(af, v, limit_turn_rate=True) == pytest.approx(want)
    assert bank_limit_rad(af, v, limit_turn_rate=False) == pytest.approx(
        math.radians(af.max_bank_deg)
    )
    derived = get_airframe("c172x")  # derived limit: the two bounds coincide
    assert bank_limit_rad(derived, v, limit_turn_rate=True) == pytest.approx(
        math.radians(derived.max_bank_deg)
    )


def test_slew_is_rate_limited() -> None:
    assert slew(0.0, 1.0, 0.1) == pytest.approx(0.1)
    assert slew(0.0, -1.0, 0.1) == pytest.approx(-0.1)
    assert slew(0.5, 0.52, 0.1) == pytest.approx(0.52)


def test_toa_law() -> None:
    kw = {"min_mps": 40.0, "max_mps": 60.0}
    assert toa_airspeed_mps(remaining_m=5000, time_to_go_s=100, tailwind_mps=0, **kw) == 50.0
    assert toa_airspeed_mps(remaining_m=5000, time_to_go_s=100, tailwind_mps=5, **kw) == 45.0
    assert toa_airspeed_mps(remaining_m=9000, time_to_go_s=100, tailwind_mps=0, **kw) == 60.0
    assert toa_airspeed_mps(remaining_m=1000, time_to_go_s=100, tailwind_mps=0, **kw) == 40.0
    assert toa_airspeed_mps(remaining_m=1000, time_to_go_s=0, tailwind_mps=0, **kw) == 60.0


def test_tracker_line_projection_and_sign() -> None:
    tr = PathTracker([Line((0.0, 0.0), (1000.0, 0.0))])  # eastbound: south is right of track
    tp = tr.update(300.0, -20.0)
    assert tp.s_m == pytest.approx(300.0)
    assert tp.xtrack_m == pytest.approx(20.0)
    assert tp.course_rad == pytest.approx(math.pi / 2)
    assert tp.remaining_m == pytest.approx(700.0)


def test_tracker_arc_sign_curvature_and_loiter() -> None:
    # a left (CCW) loiter of 1.5 turns around the origin, starting due east of it
    arc = Arc((0.0, 0.0), 500.0, 0.0, 3 * math.pi, "left")
    tr = PathTracker([arc, Line(arc.end_m, (-500.0, 2000.0))])
    tp = tr.update(520.0, 0.0)  # outside a left turn is right of track
    assert tp.xtrack_m == pytest.approx(20.0)
    assert tp.curvature_1pm == pytest.approx(-1 / 500.0)  # left turn
    # walk once around: the swept angle keeps accumulating beyond 2π
    for k in range(1, 41):
        a = k * 2 * math.pi / 40
        tp = tr.update(500 * math.cos(a), 500 * math.sin(a))
    assert tr.index == 0
    assert tp.s_m == pytest.approx(2 * math.pi * 500.0, rel=1e-9)
    for k in range(1, 22):
        a = 2 * math.pi + k * math.pi / 20
        tp = tr.update(500 * math.cos(a), 500 * math.sin(a))
    assert tr.index == 1 and tp.segment == 1


def test_tracker_skips_zero_length_segments_and_keeps_plan_index() -> None:
    segs = [Line((0.0, 0.0), (0.0, 0.0)), Line((0.0, 0.0), (100.0, 0.0))]
    tr = PathTracker(segs)
    assert tr.update(10.0, 0.0).segment == 1


def test_fly_by_waypoints_switch_early() -> None:
    tr = PathTracker.for_waypoints([(0.0, 0.0), (1000.0, 0.0), (1000.0, 1000.0)])
    assert tr.turn_angle_rad() == pytest.approx(math.pi / 2)
    assert tr.update(900.0, 0.0, anticipation_m=50.0).segment == 0
    assert tr.update(960.0, 0.0, anticipation_m=50.0).segment == 1


def _autopilot(plan_speed_mps: float = 55.0, **kw: object) -> Autopilot:
    af = get_airframe("c172x")
    return Autopilot(
        airframe=af,
        tracker=PathTracker([Line((0.0, 0.0), (0.0, 10000.0))]),
        trim=Trim(pitch_rad=0.02, throttle=0.7),
        alt_cmd_m=1000.0,
        plan_speed_mps=plan_speed_mps,
        dt_s=0.025,
        **kw,
    )  # type: ignore[arg-type]


def test_bank_command_clipped_and_roll_rate_limited() -> None:
    ap = _autopilot()
    af = ap.airframe
    s = Sensors(east_m=3000.0, alt_m=1000.0, v_north_mps=55.0, airspeed_mps=55.0)
    step = math.radians(af.roll_rate_limit_dps) * ap.dt_s
    first = ap.step(s)
    assert first.bank_cmd_rad == pytest.approx(-step)  # far right of track: roll left, one step
    for _ in range(400):
        cmd = ap.step(s)
    assert cmd.bank_cmd_rad == pytest.approx(-bank_limit_rad(af, 55.0, limit_turn_rate=True))
    lower = _autopilot()
    lower.airframe = dataclasses.replace(af, turn_rate_limit_dps_given=2.0)
    for _ in range(400):
        cmd = lower.step(s)
    assert abs(cmd.bank_cmd_rad) == pytest.approx(math.atan(math.radians(2.0) * 55.0 / G_MPS2))
    free = _autopilot(limit_turn_rate=False)
    free.airframe = lower.airframe
    for _ in range(400):
        cmd = free.step(s)
    assert abs(cmd.bank_cmd_rad) == pytest.approx(math.radians(af.max_bank_deg))


def test_toa_command_tracks_eta() -> None:
    # 10 km in 200 s, 6 s behind a 52 m/s plan: the error is made up within the catch-up time
    # (60 s), not spread over the 200 s: 52 + 52·(10000/52 − 200)/60 = 45.3 m/s, not 50
    ap = _autopilot(plan_speed_mps=52.0, eta_s=10000.0 / 50.0)
    assert ap.airframe.toa_catch_up_s == 60.0
    s = Sensors(alt_m=1000.0, v_north_mps=52.0, airspeed_mps=52.0)
    for _ in range(2000):  # the command is slewed at 0.5 m/s²
        cmd = ap.step(s)
    assert cmd.airspeed_cmd_mps == pytest.approx(52.0 + 52.0 * (10000.0 / 52.0 - 200.0) / 60.0)
    spread = _autopilot(plan_speed_mps=52.0, eta_s=10000.0 / 50.0)
    spread.airframe = dataclasses.replace(spread.airframe, toa_catch_up_s=math.inf)
    for _ in range(2000):
        cmd = spread.step(s)
    assert cmd.airspeed_cmd_mps == pytest.approx(50.0, abs=1e-9)


def test_toa_law_closed_forms() -> None:
    """v = R/T − w within the catch-up time; beyond it v_p + g·L/T_c with g = v_p + w and
    L = R/g − T the schedule error; the two meet at T = T_c; on schedule both give v_p."""
    kw = {"min_mps": 30.0, "max_mps": 70.0, "plan_mps": 50.0, "catch_up_s": 60.0}
    w, g = 3.0, 53.0  # the ground speed at the plan speed
    near = toa_airspeed_mps(remaining_m=g * 52.0, time_to_go_s=50.0, tailwind_mps=w, **kw)
    assert near == pytest.approx(g * 52.0 / 50.0 - w, rel=1e-12)  # 2 s late, 50 s to go
    far = toa_airspeed_mps(remaining_m=g * 205.0, time_to_go_s=200.0, tailwind_mps=w, **kw)
    assert far == pytest.approx(50.0 + g * 5.0 / 60.0, rel=1e-12)  # 5 s late, 200 s to go
    spread = g * 205.0 / 200.0 - w  # what the law without catch-up would ask
    assert far > spread + 0.9
    at = toa_airspeed_mps(remaining_m=g * 65.0, time_to_go_s=60.0, tailwind_mps=w, **kw)
    assert at == pytest.approx(50.0 + g * 5.0 / 60.0, rel=1e-12)  # continuous at T = T_c
    assert toa_airspeed_mps(
        remaining_m=53.0 * 300.0, time_to_go_s=300.0, tailwind_mps=w, **kw
    ) == pytest.approx(50.0, rel=1e-12)


def test_gust_share_closed_form() -> None:
    """A gust decaying over τ adds g·τ·(1 − e^(−T/τ)) to the distance flown in the time to go T."""
    from flightcheck.flight.autopilot import gust_share

    assert gust_share(10.0, 10.0) == pytest.approx(1.0 - math.exp(-1.0))
    assert gust_share(1e-3, 10.0) == pytest.approx(1.0, rel=1e-3)
    assert gust_share(1000.0, 10.0) == pytest.approx(0.01, rel=1e-9)
    assert gust_share(0.0, 10.0) == 1.0


def test_toa_uses_the_forecast_wind_for_the_legs_ahead() -> None:
    """On schedule the command stays at the plan speed although the legs ahead meet the wind
    differently from this one; with no forecast the measured wind here is taken for all of it."""
    legs = [Line((0.0, 0.0), (0.0, 5000.0)), Line((0.0, 5000.0), (5000.0, 5000.0))]
    wind = SteadyWind.blowing_from(speed_mps=10.0, from_deg=90.0)  # crosswind, then headwind
    eta = path_time_s(legs, airspeed_mps=55.0, wind=wind)
    crabbed = math.sqrt(55.0**2 - 10.0**2)  # ground speed on the first leg
    s = Sensors(alt_m=1000.0, v_north_mps=crabbed, airspeed_mps=55.0)

    def settle(forecast: SteadyWind) -> float:
        ap = _autopilot(eta_s=eta, wind=forecast)
        ap.airframe = dataclasses.replace(ap.airframe, toa_catch_up_s=math.inf)  # R/T − w alone
        ap.replace_path(PathTracker(legs), eta_s=eta, speed_mps=55.0)
        for _ in range(2000):
            cmd = ap.step(s)
        return cmd.airspeed_cmd_mps

    assert settle(wind) == pytest.approx(55.0, abs=1e-6)
    # the measured-wind law: remaining / time to go − this leg's tailwind, far too slow here
    assert settle(CALM) == pytest.approx(10000.0 / eta - (crabbed - 55.0), abs=1e-3)
    assert settle(CALM) < 51.0


def test_wrap_pi() -> None:
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_pi(-3 * math.pi / 2) == pytest.approx(math.pi / 2)


def test_turn_rate_bank_follows_the_measured_load_factor() -> None:
    # n·g·sinφ/V = ω: in a level turn (n = 1/cosφ) this is the g·tanφ/V bound; pulling more g
    # the same turn rate needs less bank; never more than 90°
    from flightcheck.flight import autopilot

    af = get_airframe("c172x")
    v = 50.0
    level = autopilot.bank_limit_rad(af, v, limit_turn_rate=True)
    at_level_n = autopilot.turn_rate_bank_rad(af, v, 1.0 / math.cos(level))
    assert math.isclose(at_level_n, level, rel_tol=1e-12)
    harder = autopilot.turn_rate_bank_rad(af, v, 1.25)
    omega = math.radians(af.turn_rate_limit_dps(v))
    assert harder < level
    assert math.isclose(1.25 * G_MPS2 * math.sin(harder) / v, omega, rel_tol=1e-12)
    assert autopilot.turn_rate_bank_rad(af, 1.0, 0.5) <= math.pi / 2


def test_speed_before_height_at_full_power() -> None:
    """Short of its airspeed with the throttle at full (a downdraft at the top speed), the
    autopilot gives up height: the climb-rate command goes to −k·(shortfall − deadband), down to
    twice the climb-rate limit; with power in hand, or on speed, it holds the altitude."""
    from flightcheck.flight import autopilot

    on_alt = Sensors(alt_m=1000.0, v_north_mps=55.0, airspeed_mps=55.0)
    ap = _autopilot()
    for _ in range(400):
        ap.step(on_alt)
    assert ap.state.climb_cmd_mps == pytest.approx(0.0, abs=1e-9)
    slow = dataclasses.replace(on_alt, airspeed_mps=52.0)  # 3 m/s short
    ap = _autopilot()
    for _ in range(1200):  # 30 s: the throttle saturates and its 2 s low-pass follows
        ap.step(slow)
    af = ap.airframe
    assert ap.state.throttle_lp >= autopilot.FULL_POWER
    want = -af.energy_kv * (3.0 - autopilot.UNDERSPEED_DEADBAND_MPS)
    assert ap.state.climb_cmd_mps == pytest.approx(want, rel=1e-6)
    very = dataclasses.replace(on_alt, airspeed_mps=45.0)  # 10 m/s short: the sink is capped
    ap = _autopilot()
    for _ in range(1200):
        ap.step(very)
    assert ap.state.climb_cmd_mps == pytest.approx(-autopilot.ENERGY_SINK_FACTOR * af.max_climb_mps)
    power = _autopilot()  # the same shortfall with power in hand: the height is held
    power.trim = Trim(pitch_rad=0.02, throttle=0.2)
    power.airframe = dataclasses.replace(af, speed_ki=0.0)
    for _ in range(1200):
        power.step(slow)
    assert power.state.throttle_lp < autopilot.FULL_POWER
    assert power.state.climb_cmd_mps == pytest.approx(0.0, abs=1e-9)


def test_speed_before_height_at_idle_and_the_throttle_integrator_reaches_idle() -> None:
    """Above its airspeed with the motor off (an updraft held at height), the autopilot climbs
    at k·(excess − deadband): the mirror of the full-power case. The speed integrator is in
    throttle units and can take the throttle to idle (the old bound of 20 m/s·s × ki stopped the
    Aerosonde's 0.22 short of it), but winds no further than idle needs."""
    from flightcheck.flight import autopilot

    fast = Sensors(alt_m=1000.0, v_north_mps=58.0, airspeed_mps=58.0)  # 3 m/s over 55
    ap = _autopilot()
    for _ in range(4000):  # 100 s: the integrator winds to −trim, the low-pass follows
        cmd = ap.step(fast)
    assert cmd.throttle == 0.0
    af = ap.airframe  # wound no further than idle needs (clamping anti-wind-up)
    assert ap.state.speed_int == pytest.approx(-(ap.trim.throttle + af.speed_kp * -3.0))
    assert ap.state.throttle_lp <= autopilot.IDLE_POWER
    af = ap.airframe
    want = min(af.energy_kv * (3.0 - autopilot.UNDERSPEED_DEADBAND_MPS), af.max_climb_mps)
    assert ap.state.climb_cmd_mps == pytest.approx(want, rel=1e-6)
    high = _autopilot()  # as high as the energy band allows: the height is held again
    high.energy_band_m = 10.0
    for _ in range(4000):
        high.step(dataclasses.replace(fast, alt_m=1010.0))
    assert high.state.climb_cmd_mps == pytest.approx(af.alt_kp * -10.0)


def test_a_gust_is_flown_through_and_the_mean_airspeed_held() -> None:
    """The speed loop holds a complementary filter of the airspeed: the speed through the
    forecast air mass carries the fast part, so a 5 m/s gust (airspeed up, ground velocity
    unchanged) enters it at k = dt·V/L_u a step — v = 60 − 5·(1 − k)^n — while a change of the
    aircraft's own speed through the air enters at once."""
    from flightcheck.flight import autopilot

    wind = SteadyWind.blowing_from(speed_mps=8.0, from_deg=180.0)  # a tailwind on a north leg
    ap = _autopilot(wind=wind)
    calm = Sensors(alt_m=1000.0, v_north_mps=63.0, airspeed_mps=55.0)
    for _ in range(10):
        ap.step(calm)
    assert ap.state.speed_est_mps == pytest.approx(55.0)
    gust = dataclasses.replace(calm, airspeed_mps=60.0)
    k = ap.dt_s * 60.0 / autopilot.GUST_LENGTH_M
    for n in range(1, 401):
        ap.step(gust)
        assert ap.state.speed_est_mps == pytest.approx(60.0 - 5.0 * (1.0 - k) ** n, rel=1e-9)
    before = ap.state.speed_est_mps
    ap.step(dataclasses.replace(gust, v_north_mps=64.0, airspeed_mps=61.0))  # 1 m/s faster
    assert ap.state.speed_est_mps - before == pytest.approx(1.0, abs=0.05)


def test_below_the_band_the_measured_airspeed_rules_the_speed_loop() -> None:
    """A tailwind gust that takes the airspeed below the card's minimum is not flown through:
    the loop holds the lower of the filtered and the measured airspeed (the stall margin)."""
    v0 = get_airframe("c172x").min_speed_mps + 1.0
    ap = _autopilot(plan_speed_mps=v0)
    af = ap.airframe
    calm = Sensors(alt_m=1000.0, v_north_mps=v0, airspeed_mps=v0)
    for _ in range(10):
        ap.step(calm)
    above = ap.step(dataclasses.replace(calm, airspeed_mps=v0 - 0.5)).throttle
    ap2 = _autopilot(plan_speed_mps=v0)
    for _ in range(10):
        ap2.step(calm)
    below = ap2.step(dataclasses.replace(calm, airspeed_mps=v0 - 2.0)).throttle
    # the gust above the floor barely moves the throttle; the one below it is answered in full
    assert below == pytest.approx(
        ap2.trim.throttle + af.speed_kp * 2.0 + ap2.state.speed_int, rel=1e-9
    )
    assert abs(above - ap.trim.throttle) < 0.1 * abs(below - ap2.trim.throttle)


def test_the_gain_schedule_is_the_reference_over_the_dynamic_pressure() -> None:
    """k = q̄_ref/q̄ within [¼, 4]; 1 when either is unknown (an unscheduled card, no sensor)."""
    assert schedule_factor(500.0, 1000.0) == pytest.approx(0.5)
    assert schedule_factor(500.0, 250.0) == pytest.approx(2.0)
    assert schedule_factor(500.0, 10.0) == SCHEDULE_MAX
    assert schedule_factor(500.0, 1e6) == SCHEDULE_MIN
    assert schedule_factor(0.0, 800.0) == 1.0
    assert schedule_factor(500.0, math.nan) == 1.0


def test_scheduled_surfaces_scale_with_the_reference_dynamic_pressure() -> None:
    """At twice the reference q̄ every surface's proportional part is halved (the same moment),
    the throttle not at all; an unscheduled card (qbar_ref_pa 0) ignores q̄."""
    s = Sensors(east_m=50.0, alt_m=990.0, v_north_mps=55.0, airspeed_mps=55.0)
    s.beta_rad, s.roll_rate_rps, s.yaw_rate_rps, s.pitch_rate_rps = 0.01, 0.02, 0.03, 0.01
    plain = _autopilot().step(s)
    s.qbar_pa = 2000.0
    assert _autopilot().step(s) == plain  # not scheduled
    ref = _autopilot()
    ref.airframe = dataclasses.replace(ref.airframe, qbar_ref_pa=2000.0)
    at_ref = ref.step(s)
    double = _autopilot()
    double.airframe = dataclasses.replace(double.airframe, qbar_ref_pa=1000.0)
    half = double.step(s)
    assert schedule_factor(1000.0, double.state.qbar_pa) == pytest.approx(0.5)
    for name in ("aileron", "rudder", "elevator"):
        assert getattr(half, name) == pytest.approx(0.5 * getattr(at_ref, name), rel=1e-3)
    assert half.throttle == at_ref.throttle


def test_the_integrators_start_at_the_trimmed_surfaces() -> None:
    """On the trimmed state (no errors) the first command is the trim's aileron and rudder: a
    flight starting in a trimmed turn has no transient while the integrators fill."""
    ap = _autopilot()
    ap.trim = Trim(pitch_rad=0.02, throttle=0.7, aileron=0.031, rudder=-0.072)
    ap.__post_init__()
    s = Sensors(alt_m=1000.0, v_north_mps=55.0, airspeed_mps=55.0, pitch_rad=0.02)
    cmd = ap.step(s)
    assert cmd.aileron == pytest.approx(0.031, abs=1e-12)
    assert cmd.rudder == pytest.approx(-0.072, abs=1e-12)


def _fbw_autopilot() -> Autopilot:
    ap = _autopilot(plan_speed_mps=200.0)
    ap.airframe = dataclasses.replace(
        ap.airframe, loop="fbw", fbw_roll_rate_dps=150.0, fbw_g_per_unit=8.0, bank_kp=2.0
    )
    return ap


def test_a_fly_by_wire_loop_commands_a_roll_rate_and_a_load_factor() -> None:
    """loop = "fbw": the aileron is the roll rate bank_kp·Δφ (+ the command's own slew) over the
    FCS's roll rate per unit; the elevator the load factor that holds the path in a bank,
    (1/cosφ − 1) g, over its g per unit (+ nose down: a negative elevator pulls)."""
    ap = _fbw_autopilot()
    phi = math.radians(30.0)  # banked, on the commanded height and path angle (0)
    s = Sensors(alt_m=1000.0, v_north_mps=200.0, airspeed_mps=200.0, bank_rad=phi)
    cmd = ap.step(s)
    assert cmd.elevator == pytest.approx(-(1.0 / math.cos(phi) - 1.0) / 8.0, abs=1e-3)
    ap = _fbw_autopilot()
    s = Sensors(alt_m=1000.0, v_north_mps=200.0, airspeed_mps=200.0, bank_rad=-0.01)
    cmd = ap.step(s)  # on track, level: the bank command stays 0; the error is the 0.01 rad
    assert cmd.bank_cmd_rad == pytest.approx(0.0, abs=1e-9)
    want = 2.0 * 0.01 / math.radians(150.0) + ap.state.aileron_int
    assert cmd.aileron == pytest.approx(want, rel=1e-6)
    assert cmd.elevator == pytest.approx(0.0, abs=1e-3)  # level, 1 g: nothing to ask


# ---------------------------------------------------------------------------------------------
# Each phase of Autopilot.step, called directly (the same methods step runs, in its order)


def test_the_lateral_phase_banks_at_the_turn_rate_limit() -> None:
    """Far off track the lateral phase holds the bank at which the level turn runs at the card's
    turn-rate limit, atan(ω·V/g), below the card's bank limit."""
    ap = _autopilot()
    ap.airframe = dataclasses.replace(ap.airframe, turn_rate_limit_dps_given=3.0)
    s = Sensors(east_m=3000.0, alt_m=1000.0, v_north_mps=55.0, airspeed_mps=55.0)
    for _ in range(400):
        ap.lateral_guidance(s, 55.0)
    want = math.atan(math.radians(3.0) * 55.0 / G_MPS2)
    assert want < math.radians(ap.airframe.max_bank_deg)
    assert ap.state.bank_cmd_rad == pytest.approx(-want, rel=1e-12)  # right of track: left


def test_the_lateral_phase_slews_the_bank_at_most_roll_rate_times_dt() -> None:
    """Every step moves the bank command by at most roll_rate·dt, exactly that while the
    guidance asks for more, and never beyond the bank limit."""
    ap = _autopilot()
    step = math.radians(ap.airframe.roll_rate_limit_dps) * ap.dt_s
    s = Sensors(east_m=-3000.0, alt_m=1000.0, v_north_mps=55.0, airspeed_mps=55.0)
    before, moves = ap.state.bank_cmd_rad, []
    for _ in range(200):
        ap.lateral_guidance(s, 55.0)
        moves.append(ap.state.bank_cmd_rad - before)
        before = ap.state.bank_cmd_rad
    assert max(abs(m) for m in moves) <= step * (1 + 1e-12)
    assert moves[0] == pytest.approx(step, rel=1e-12)  # left of track: roll right
    assert ap.state.bank_cmd_rad == pytest.approx(bank_limit_rad(ap.airframe, 55.0, True))


def test_the_bank_limit_judges_the_turn_rate_by_the_measured_load_factor() -> None:
    """Pulling n = 1.25 g, the bank that turns at ω is asin(ω·V/(n·g)) (n low-passed over
    0.2 s: after 10 s it is the measured one); without the turn-rate limit the card's bank."""
    ap = _autopilot()
    s = Sensors(alt_m=1000.0, v_north_mps=50.0, airspeed_mps=50.0, load_factor=1.25)
    for _ in range(400):
        phi = ap.bank_limit(s, 50.0)
    omega = math.radians(ap.airframe.turn_rate_limit_dps(50.0))
    assert phi == pytest.approx(math.asin(omega * 50.0 / (1.25 * G_MPS2)), rel=1e-9)
    assert _autopilot(limit_turn_rate=False).bank_limit(s, 50.0) == math.radians(
        ap.airframe.max_bank_deg
    )


def test_the_feed_forward_switches_to_the_next_curvature_half_a_roll_in_early() -> None:
    """The feed-forward flies the next segment's curvature once the segment left is shorter
    than V·(½·Δφ/roll rate + lag), Δφ the change of the turn's bank atan(κ·V²/g)."""
    kappa, v, roll_rate, lag = 1 / 800.0, 50.0, math.radians(15.0), 0.5
    lead = v * (0.5 * math.atan(kappa * v * v / G_MPS2) / roll_rate + lag)
    far = TrackPoint(0, 0.0, 0.0, 0.0, 0.0, 1e4, lead + 1.0, kappa)
    near = far._replace(segment_left_m=lead - 1.0)
    assert feed_forward_curvature_1pm(far, v, roll_rate, lag) == 0.0
    assert feed_forward_curvature_1pm(near, v, roll_rate, lag) == kappa


def test_the_gain_schedule_phase_is_the_reference_over_the_low_passed_dynamic_pressure() -> None:
    """The first measurement is taken as it is; later ones are low-passed at dt/0.5 s; the
    factor is q̄_ref/q̄ within [¼, 4]."""
    ap = _autopilot()
    ap.airframe = dataclasses.replace(ap.airframe, qbar_ref_pa=1000.0)
    assert ap.gain_schedule(Sensors(qbar_pa=2000.0)) == pytest.approx(0.5, rel=1e-15)
    k = ap.gain_schedule(Sensors(qbar_pa=1000.0))
    q = 2000.0 + (1000.0 - 2000.0) * (ap.dt_s / 0.5)
    assert k == pytest.approx(1000.0 / q, rel=1e-15)
    for _ in range(2000):
        k = ap.gain_schedule(Sensors(qbar_pa=10.0))
    assert k == SCHEDULE_MAX


def test_the_roll_and_yaw_phase_holds_the_trim_in_a_coordinated_turn() -> None:
    """On the bank command, without sideslip and at the coordinated yaw rate g·sinφ/V, the
    aileron and rudder are the integrators' (the trimmed surfaces): nothing to correct."""
    ap = _autopilot()
    ap.trim = Trim(pitch_rad=0.02, throttle=0.7, bank_rad=0.3, aileron=0.02, rudder=-0.05)
    ap.__post_init__()
    s = Sensors(bank_rad=0.3, yaw_rate_rps=G_MPS2 * math.sin(0.3) / 55.0)
    aileron, rudder = ap.roll_and_yaw(s, 55.0, 0.3, 1.0)
    assert aileron == pytest.approx(0.02, abs=1e-15)
    assert rudder == pytest.approx(-0.05, abs=1e-15)
    # a bank error e: aileron = int + kp·e (the integrator moves by ki·e·dt first)
    e, af = 0.01, ap.airframe
    aileron, _ = ap.roll_and_yaw(dataclasses.replace(s, bank_rad=0.3 - e), 55.0, 0.3, 1.0)
    assert aileron == pytest.approx(0.02 + af.roll_ki * e * ap.dt_s + af.roll_kp * e, rel=1e-9)


def test_the_speed_estimate_starts_at_the_airspeed_and_never_exceeds_it_below_the_band() -> None:
    ap = _autopilot()
    v0 = ap.airframe.min_speed_mps - 2.0
    s = Sensors(v_north_mps=v0, airspeed_mps=v0)
    assert ap.speed_estimate(s, v0) == v0
    # the ground speed up by 3 m/s (the aircraft's own speed): the filter's fast part follows
    faster = dataclasses.replace(s, v_north_mps=v0 + 3.0)
    assert ap.state.speed_est_mps < ap.speed_estimate(faster, v0) + 1e-12 <= v0 + 1e-12
    assert ap.state.speed_est_mps == pytest.approx(v0 + 3.0, rel=1e-12)


def _arrival(eta_s: float, remaining_m: float = 10000.0) -> tuple[ArrivalTimeControl, TrackPoint]:
    tracker = PathTracker([Line((0.0, 0.0), (0.0, remaining_m))])
    toa = ArrivalTimeControl(tracker, plan_speed_mps=50.0, eta_s=eta_s, wind=CALM)
    return toa, tracker.update(0.0, 0.0)


def test_the_arrival_unit_holds_the_plan_speed_on_schedule_and_slews_towards_the_law() -> None:
    """On schedule (10 km in 200 s at 50 m/s, no wind) the command stays at the plan speed;
    10 s late it moves towards v_p + v_p·L/T_c by at most 0.5 m/s² × dt."""
    af, dt = get_airframe("c172x"), 0.025
    s = Sensors(v_north_mps=50.0, airspeed_mps=50.0)
    toa, tp = _arrival(200.0)
    assert toa.airspeed_cmd_mps(af, s, tp, 50.0, 50.0, 50.0, dt) == pytest.approx(50.0)
    late, tp = _arrival(190.0)
    cmd = late.airspeed_cmd_mps(af, s, tp, 50.0, 50.0, 50.0, dt)
    assert cmd == pytest.approx(50.0 + 0.5 * dt, rel=1e-15)
    want = min(50.0 + 50.0 * (10000.0 / 50.0 - 190.0) / af.toa_catch_up_s, af.max_speed_mps)
    for _ in range(2000):
        cmd = late.airspeed_cmd_mps(af, s, tp, 50.0, 50.0, cmd, dt)
    assert cmd == pytest.approx(want, rel=1e-9)


def test_the_arrival_unit_holds_near_the_end_and_flies_the_plan_speed_without_an_eta() -> None:
    af, s = get_airframe("c172x"), Sensors(t_s=100.0, v_north_mps=50.0, airspeed_mps=50.0)
    near, tp = _arrival(100.0 + 0.5 * af.toa_min_time_s)
    assert near.airspeed_cmd_mps(af, s, tp, 50.0, 50.0, 47.3, 0.025) == 47.3
    free, tp = _arrival(math.inf)
    assert free.airspeed_cmd_mps(af, s, tp, 50.0, 50.0, 47.3, 0.025) == 50.0


def test_the_pitch_phase_climbs_at_the_altitude_gain_up_to_the_climb_limit() -> None:
    """10 m low: climb rate command = alt_kp·10 m; 100 m low: the card's climb-rate limit."""
    ap = _autopilot()
    af = ap.airframe
    s = Sensors(alt_m=990.0, v_north_mps=55.0, airspeed_mps=55.0)
    assert ap.climb_rate_command(s, 55.0, 55.0) == pytest.approx(af.alt_kp * 10.0, rel=1e-15)
    low = dataclasses.replace(s, alt_m=900.0)
    assert ap.climb_rate_command(low, 55.0, 55.0) == af.max_climb_mps
    assert -1.0 <= ap.pitch(low, 55.0, 55.0, 1.0) < 0.0  # + is nose down: it pulls


def test_the_throttle_integrator_is_clamped_to_what_the_throttle_has_left() -> None:
    """The integral term stops where proportional + integral reaches full (or idle): the
    throttle saturates at 1 with the integrator at exactly 1 − p, nothing to unwind."""
    assert speed_integrator(0.0, 0.6, 0.05) == pytest.approx(0.05)
    assert speed_integrator(0.35, 0.6, 0.2) == pytest.approx(0.4)  # 1 − p
    assert speed_integrator(-0.5, 0.6, -0.2) == pytest.approx(-0.6)  # −p: idle
    assert speed_integrator(0.1, 1.3, 0.1) == 0.0  # p alone beyond full: nothing to add
    ap = _autopilot()
    ap.state.airspeed_cmd_mps = 57.0  # 2 m/s short
    for _ in range(4000):
        throttle = ap.throttle(55.0)
    p = ap.trim.throttle + ap.airframe.speed_kp * 2.0
    assert throttle == 1.0
    assert ap.state.speed_int == pytest.approx(1.0 - p, rel=1e-12)


def test_the_fly_by_wire_phase_commands_a_roll_rate_and_a_load_factor() -> None:
    """fbw_aileron: (bank_kp·Δφ + the command's slew) over the FCS's roll rate per unit;
    fbw_elevator: −(cosγ/cosφ − 1)/(g per unit) on the commanded path angle (level here)."""
    ap = _fbw_autopilot()
    af = ap.airframe
    want = ap.state.aileron_int + (af.bank_kp * 0.01 + 0.2) / math.radians(af.fbw_roll_rate_dps)
    assert ap.fbw_aileron(0.01, 0.2) == pytest.approx(want, rel=1e-15)
    s = Sensors(v_north_mps=200.0, airspeed_mps=200.0, bank_rad=math.radians(40.0))
    elevator = ap.fbw_elevator(s, 200.0, 0.0, 1.0)
    assert elevator == pytest.approx(-(1.0 / math.cos(math.radians(40.0)) - 1.0) / 8.0)
