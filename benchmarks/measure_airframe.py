"""Measure an airframe card's figures on its JSBSim model: trimmed speed range and turns.

For each airspeed at the trim altitude it trims straight-and-level flight (full trim) and a
steady level turn at the card's bank limit (JSBSim's turn trim, ``ic/phi``), and prints the
throttle, angle of attack and the turn rate. A speed is flyable when both trims converge with
the throttle inside [0, 1] and alpha below the stall; ``min``/``max`` speeds on the card should
sit inside that band with throttle margin left for the autopilot.

    python benchmarks/measure_airframe.py [c172x] [--alt 1000]
"""

from __future__ import annotations

import argparse
import math

from flightcheck.airframe import G_MPS2, get_airframe
from flightcheck.flight import jsbsim_props as jp
from flightcheck.flight.fdm import build_fdm


def trim_at(name: str, speed_mps: float, alt_m: float, bank_deg: float) -> dict[str, float] | None:
    af = get_airframe(name)
    fdm = build_fdm(af, 1.0 / 120.0)
    p = jp.Properties(fdm)
    p.set(jp.IC_LAT_DEG, 0.0)
    p.set(jp.IC_LON_DEG, 0.0)
    p.set(jp.IC_ALT_M, alt_m)
    p.set(jp.IC_TAS_MPS, speed_mps)
    p.set(jp.IC_HEADING_RAD, 0.0)
    p.set(jp.IC_BANK_RAD, math.radians(bank_deg))
    fdm.run_ic()
    p.set(jp.SET_RUNNING, -1.0)
    p.set(jp.MIXTURE_CMD, 1.0)
    p.set(jp.THROTTLE_CMD, 0.6)
    try:
        p.trim(jp.TRIM_TURN if bank_deg else jp.TRIM_FULL)
    except jp.TrimFailed:
        return None
    out = {
        "throttle": p.get(jp.THROTTLE_CMD),
        "alpha_deg": math.degrees(p.get(jp.ALPHA_RAD)),
        "bank_deg": math.degrees(p.get(jp.BANK_RAD)),
        "airspeed_mps": p.get(jp.TAS_MPS),
    }
    for _ in range(240):  # 2 s of the trimmed state: the measured turn rate
        fdm.run()
    out["psidot_dps"] = math.degrees(p.get(jp.HEADING_RATE_RPS))
    out["alt_drift_m"] = p.get(jp.ALT_M) - alt_m
    if not all(math.isfinite(v) for v in out.values()):
        return None
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("name", nargs="?", default="c172x")
    ap.add_argument("--alt", type=float, default=1000.0)
    args = ap.parse_args()
    af = get_airframe(args.name)
    print(f"{args.name} at {args.alt:.0f} m, bank limit {af.max_bank_deg:.0f}°")
    print(" V m/s | level: thr  alpha | turn: thr  alpha  bank  ψ̇ °/s  g·tanφ/V °/s")
    for v in range(20, 82, 2):
        lvl = trim_at(args.name, float(v), args.alt, 0.0)
        turn = trim_at(args.name, float(v), args.alt, af.max_bank_deg)
        row = f"{v:6.0f} |"
        row += f" {lvl['throttle']:5.2f} {lvl['alpha_deg']:6.1f} |" if lvl else "   trim failed |"
        if turn:
            ideal = math.degrees(G_MPS2 * math.tan(math.radians(turn["bank_deg"])) / v)
            row += (
                f" {turn['throttle']:5.2f} {turn['alpha_deg']:6.1f} {turn['bank_deg']:5.1f}"
                f" {turn['psidot_dps']:7.2f} {ideal:8.2f}"
            )
        else:
            row += "  trim failed"
        print(row)


if __name__ == "__main__":
    main()
