"""A steady turn flown under the autopilot, for a model whose turn JSBSim's trim will not find.

``flown_turn`` trims the model level, then flies an arc of the bank's radius (V²/(g·tanφ)) with
the given card's gains — the measured ones — and averages the last third of ``FLOWN_TURN_S``:
the throttle, angle of attack, surfaces, heading rate and fuel or battery use of the steady
turn. A turn that does
not settle (bank within 3°, airspeed within 3 %, altitude within 15 m, throttle below full) is
a reason, not a point. (Beard & McLain's Aerosonde turns this way: the 2012 tables give its
rudder little yaw power against its weathercock stability, and JSBSim's one-axis-at-a-time trim
does not converge.)
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ...airframe import G_MPS2, Airframe
from ...frame import LocalFrame
from ...geometry import Arc
from .. import jsbsim_props as jp
from ..autopilot import Autopilot, Sensors, Trim
from ..fdm import InitialCondition, TrimError, Trimmed, trim
from ..fuel import open_store
from ..tracker import PathTracker
from .records import TrimPoint

FLOWN_TURN_S = 40.0  # the turn is flown this long, the last third averaged


def flown_turn(
    card: Airframe, ic: InitialCondition, dt_s: float, bank_rad: float
) -> TrimPoint | str:
    """Level trim, then an arc at the bank's radius flown with ``card``'s gains; the last
    third averaged. A turn that does not settle (bank, airspeed, altitude) is a reason."""
    v, alt_m = ic.airspeed_mps, ic.alt_msl_m
    try:
        t = trim(card, ic, dt_s, 0, fallback=False)
    except TrimError as exc:
        return f"level trim: {exc}"
    radius = v * v / (G_MPS2 * math.tan(bank_rad))
    arc = Arc((radius, 0.0), radius, math.pi, 4.0 * math.pi, "right")
    s = t.state
    ap = Autopilot(
        airframe=card,
        tracker=PathTracker([arc]),
        trim=Trim(s.pitch_rad, s.throttle, 0.0, s.aileron, s.rudder),
        alt_cmd_m=alt_m,
        plan_speed_mps=v,
        dt_s=3 * dt_s,
        limit_turn_rate=False,
    )
    frame = LocalFrame(0.0, 0.0, 0.0)
    sums: dict[str, float] = {"n": 0.0}
    fly = _autopilot_loop(t, ap, frame)
    store = open_store(t.props, card, len(t.throttles.engines))
    n_steps = round(FLOWN_TURN_S / (3 * dt_s))
    start = 2 * n_steps // 3
    before = math.nan
    for k in range(n_steps):
        if k == start and store is not None:
            before = store.total()
        row = fly()
        if not all(math.isfinite(x) for x in row.values()):
            return "the flown turn diverged"
        if k >= start:
            for key, x in row.items():
                sums[key] = sums.get(key, 0.0) + x
            sums["n"] += 1.0
    used = (before - store.total()) / ((n_steps - start) * 3 * dt_s) if store else math.nan
    mean = {k: x / sums["n"] for k, x in sums.items() if k != "n"}
    if abs(mean["bank"] - bank_rad) > math.radians(3.0) or abs(mean["airspeed"] - v) > 0.03 * v:
        return (
            f"flown turn did not settle: bank {math.degrees(mean['bank']):.1f}°, "
            f"airspeed {mean['airspeed']:.1f} m/s"
        )
    if abs(mean["alt"] - alt_m) > 15.0 or mean["throttle"] >= 0.999:
        alt, thr = mean["alt"], mean["throttle"]
        return f"flown turn did not hold: altitude {alt:.0f} m, throttle {thr:.2f}"
    return TrimPoint(
        airspeed_mps=mean["airspeed"],
        bank_rad=mean["bank"],
        how="flown",
        throttle=mean["throttle"],
        alpha_rad=mean["alpha"],
        pitch_rad=mean["pitch"],
        aileron=mean["aileron"],
        rudder=mean["rudder"],
        pitch_trim=s.pitch_trim,
        thrust_n=mean["thrust"],
        drag_n=mean["drag"],
        turn_rate_rps=mean["psidot"],
        use_per_s=used,
    )


def _autopilot_loop(t: Trimmed, ap: Autopilot, frame: LocalFrame) -> Callable[[], dict[str, float]]:
    p, fdm = t.props, t.fdm
    read = p.reader(
        (
            *(jp.LAT_DEG, jp.LON_DEG, jp.ALT_M, jp.BANK_RAD, jp.PITCH_RAD, jp.ROLL_RATE_RPS),
            *(jp.PITCH_RATE_RPS, jp.YAW_RATE_RPS, jp.HEADING_RATE_RPS, jp.TAS_MPS, jp.V_NORTH_MPS),
            *(jp.V_EAST_MPS, jp.V_DOWN_MPS, jp.ALPHA_RAD, jp.BETA_RAD, jp.NZ_PILOT, jp.DRAG_N),
            *(jp.PROP_X_N, jp.EXTERNAL_X_N),
        )
    )
    set_ail, set_elev, set_rud = (
        p.writer(x) for x in (jp.AILERON_CMD, jp.ELEVATOR_CMD, jp.RUDDER_CMD)
    )
    set_thr = t.throttles.writer()
    sens = Sensors()

    def step() -> dict[str, float]:
        for _ in range(3):
            fdm.run()
        (
            lat,
            lon,
            h,
            phi,
            theta,
            pr,
            qr,
            rr,
            psidot,
            va,
            vn,
            ve,
            vd,
            alpha,
            beta,
            nz,
            drag,
            tp,
            te,
        ) = read()
        east, north, _ = frame.to_enu(lat, lon, h)
        sens.t_s = fdm.get_sim_time()
        sens.east_m, sens.north_m, sens.alt_m = east, north, frame.height_m(h)
        sens.v_north_mps, sens.v_east_mps, sens.v_down_mps = vn, ve, vd
        sens.airspeed_mps, sens.bank_rad, sens.pitch_rad = va, phi, theta
        sens.roll_rate_rps, sens.pitch_rate_rps, sens.yaw_rate_rps = pr, qr, rr
        sens.beta_rad, sens.load_factor = beta, -nz
        cmd = ap.step(sens)
        set_ail(cmd.aileron)
        set_elev(cmd.elevator)
        set_rud(cmd.rudder)
        set_thr(cmd.throttle)
        return {
            "bank": phi, "airspeed": va, "alt": h, "throttle": cmd.throttle, "alpha": alpha,
            "pitch": theta, "aileron": cmd.aileron, "rudder": cmd.rudder, "thrust": tp + te,
            "drag": drag, "psidot": psidot,
        }  # fmt: skip

    return step
