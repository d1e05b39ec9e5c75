"""``flightcheck airframe measure MODEL …`` and ``flightcheck airframe list [--json]``.

``measure`` measures any JSBSim fixed-wing model with no card (``flight.measure``): MODEL is a
model bundled with jsbsim (``c182``) or a model file or folder
(``src/flightcheck/aircraft/aerosonde/aerosonde``, JSBSim's ``<dir>/<name>/<name>.xml`` layout).
It prints the speed band, the plant and the gains, and writes the commented draft card to
``--out`` (else prints it), with its ``[endurance]`` measured at ``--alts`` (default ``--alt``).
``measure --endurance CARD`` measures only the endurance of an existing card (a card name, or its
``airframe.toml``) with its own start-up, band and gains, at ``--alts`` (default: its trim
band's), and rewrites that table of the card in place (or writes the card to ``--out``). A model
it cannot fly or measure is one line naming why, exit 1. ``list`` shows every card found
(``$FLIGHTCHECK_AIRCRAFT_PATH`` first, then the cards shipped in the package), mass and span read
from its JSBSim model, its usable fuel (or battery energy) and its endurance and range at cruise.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
from pathlib import Path
from typing import Any

from ..errors import UsageError
from ._common import EXIT_CHECK_FAILED, EXIT_OK, format_table


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "airframe",
        help="measure a JSBSim model into a draft card; list the cards",
        description="Airframe cards: measure any JSBSim fixed-wing model (no card needed) into "
        "a draft card, or list the cards found.",
    )
    sub = p.add_subparsers(dest="airframe_command", required=True, metavar="ACTION")
    m = sub.add_parser(
        "measure",
        help="measure a JSBSim model: speed band, stall, step responses, gains; a draft card",
        description="Trim the model level and in steady turns across its speeds, sweep its "
        "lift, fly step responses at cruise and derive the autopilot gains; print them and "
        "write a commented draft card. Exit 1 when the model cannot be flown (one line why).",
    )
    m.add_argument("model", metavar="MODEL", help="a bundled model name, or a model file/folder")
    m.add_argument("--out", metavar="CARD.toml", help="write the draft card here")
    m.add_argument("--alt", type=float, default=1000.0, metavar="M", help="altitude (m)")
    m.add_argument("--speeds", metavar="LO:HI", help="airspeeds to scan (m/s), e.g. 20:40")
    m.add_argument("--bank", type=float, default=30.0, metavar="DEG", help="bank limit (°)")
    m.add_argument(
        "--alts",
        metavar="M[,M…]",
        help="altitudes (m) of the [endurance] table (default: --alt; with --endurance, the "
        "card's trim band: 1000 m and its top less 1000 m)",
    )
    m.add_argument(
        "--endurance",
        action="store_true",
        help="MODEL is a card (name or airframe.toml): measure only its fuel or battery use "
        "across its speed band and rewrite its [endurance] table (in place, or to --out)",
    )
    m.set_defaults(func=run_measure)
    ls = sub.add_parser("list", help="every airframe card found, with its model's mass and span")
    ls.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ls.set_defaults(func=run_list)


def model_location(spec: str) -> tuple[str, str | None]:
    """(model name, folder holding <name>/<name>.xml or None for a bundled model)."""
    path = Path(spec)
    if spec.endswith(".xml") or os.sep in spec or path.is_dir():
        xml = path if path.suffix == ".xml" else path / f"{path.name}.xml"
        if not xml.is_file():
            raise UsageError(f"{spec}: no JSBSim model {xml}")
        if xml.parent.name != xml.stem:
            raise UsageError(f"{spec}: JSBSim needs <dir>/<name>/<name>.xml, not {xml}")
        return xml.stem, str(xml.parent.parent.resolve())
    import jsbsim

    bundled = Path(jsbsim.get_default_root_dir()) / "aircraft" / spec / f"{spec}.xml"
    if not bundled.is_file():
        raise UsageError(f'unknown JSBSim model "{spec}" (not bundled with jsbsim, not a file)')
    return spec, None


def _speeds(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise UsageError(f"--speeds {text}: expected LO:HI in m/s, e.g. 20:40") from None
    if not 0.0 < lo < hi:
        raise UsageError(f"--speeds {text}: needs 0 < LO < HI")
    return lo, hi


def _alts(text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        alts = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise UsageError(f"--alts {text}: expected altitudes in m, e.g. 1000,6000") from None
    if any(a <= 0.0 for a in alts) or any(b <= a for a, b in itertools.pairwise(alts)):
        raise UsageError(f"--alts {text}: needs increasing altitudes above 0 m")
    return alts


def _write(path: str, text: str) -> None:
    tmp = f"{path}.tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


def run_measure(args: argparse.Namespace) -> int:
    speeds = _speeds(args.speeds)
    alts = _alts(args.alts)
    if not 0.0 < args.bank < 80.0:
        raise UsageError("--bank: must be within (0, 80)")
    if args.out and not os.path.isdir(os.path.dirname(os.path.abspath(args.out))):
        raise UsageError(f"{args.out}: --out: no such directory")
    if args.endurance:
        return _measure_endurance(args.model, alts, args.out)
    name, folder = model_location(args.model)
    from ..airframe import parse_card
    from ..flight.measure import endurance as me
    from ..flight.measure.card import draft_card
    from ..flight.measure.measure import CannotFly, measure

    try:
        m = measure(name, folder, alt_m=args.alt, speeds=speeds, bank_deg=args.bank)
    except CannotFly as exc:
        print(f"cannot fly: {exc}", file=sys.stderr)
        return EXIT_CHECK_FAILED
    print(summary(m))
    card_dir = os.path.dirname(os.path.abspath(args.out)) if args.out else os.getcwd()
    text = draft_card(m, card_dir)
    card = parse_card(text, Path(card_dir) / "airframe.toml", name)  # the card as drafted
    try:
        em = me.measure_endurance(card, alts or (args.alt,), me.band_speeds(card))
    except me.CannotMeasure as exc:
        print(f"endurance: not measured: {exc}", file=sys.stderr)
    else:
        text = me.replace_table(text, me.card_table(em, card.cruise_mps, f"`{_TOOL}`"))
    if args.out:
        _write(args.out, text)
        print(f"card: {args.out}")
    else:
        print()
        print(text, end="")
    return EXIT_OK


_TOOL = "flightcheck airframe measure"


def _measure_endurance(spec: str, alts: tuple[float, ...] | None, out: str | None) -> int:
    """``measure --endurance CARD``: the card's [endurance] table, measured and written."""
    from ..airframe import card_path, parse_card
    from ..flight.measure import endurance as me

    path = Path(spec)
    if spec.endswith(".toml") or path.is_file():
        if not path.is_file():
            raise UsageError(f"{spec}: no such card")
        name = path.parent.name
    else:
        name, path = spec, card_path(spec)
    text = path.read_text(encoding="utf-8")
    card = parse_card(text, path, name)
    try:
        em = me.measure_endurance(card, alts or me.default_alts(card), me.band_speeds(card))
    except me.CannotMeasure as exc:
        print(f"cannot measure: {exc}", file=sys.stderr)
        return EXIT_CHECK_FAILED
    table = me.card_table(em, card.cruise_mps, f"`{_TOOL} --endurance`")
    print("\n".join(table))
    dest = out or str(path)
    _write(dest, me.replace_table(text, table))
    print(f"card: {dest}")
    return EXIT_OK


def summary(m: Any) -> str:
    """The measurement in a few lines (what ``measure`` prints before the card)."""
    import math

    p, g = m.plant, m.gains.card_values()
    rows = [
        ("level trims", f"{m.level[0].airspeed_mps:.1f}–{m.level[-1].airspeed_mps:.1f} m/s"),
        (
            f"{m.bank_deg:.0f}° turns",
            f"{m.turns[0].airspeed_mps:.1f}–{m.turns[-1].airspeed_mps:.1f} m/s"
            + (" (flown)" if any(t.how == "flown" for t in m.turns) else ""),
        ),
        ("minimum-power speed", f"{m.min_power_mps:.1f} m/s"),
        ("card speeds min/cruise/max", f"{m.min_speed_mps:.0f} / {m.cruise_mps:.0f} / "
         f"{m.max_speed_mps:.0f} m/s"),
        ("stall alpha", f"{math.degrees(m.stall_alpha_rad):.1f}°"),
        ("roll mode", f"τ {1 / p.roll_a1:.2f} s, {math.degrees(p.roll_rate_per_aileron):.0f} °/s"
         " per full aileron"),
        ("short period", f"{p.sp_omega:.2f} rad/s, ζ {p.sp_zeta:.2f}"),
        ("phugoid", f"{p.phugoid_period_s:.1f} s, ζ {p.phugoid_zeta:.2f}"),
        ("thrust lag", f"{p.engine_tau_s:.2f} s"),
        ("roll kp/ki/kd", f"{g['roll_kp']:.3g} / {g['roll_ki']:.3g} / {g['roll_kd']:.3g}"),
        ("pitch kp/ki/kd", f"{g['pitch_kp']:.3g} / {g['pitch_ki']:.3g} / {g['pitch_kd']:.3g}"),
        ("speed kp/ki", f"{g['speed_kp']:.3g} / {g['speed_ki']:.3g}"),
    ]  # fmt: skip
    return f"{m.facts.model} at {m.alt_m:.0f} m\n" + format_table(("measured", "value"), rows)


def run_list(args: argparse.Namespace) -> int:
    from ..airframe import card_paths, get_airframe
    from ..flight.fdm import build_model, rerun_ic
    from ..flight.jsbsim_props import MASS_KG, WINGSPAN_M, Properties

    rows: list[dict[str, Any]] = []
    for name, path in card_paths().items():
        card = get_airframe(name)
        fdm = build_model(card.model, card.model_path, 1.0 / 120.0).fdm
        rerun_ic(fdm)  # the mass with the model's fuel and payload loaded
        props = Properties(fdm)
        rows.append(
            {
                "name": name,
                "model": card.model,
                "mass_kg": round(props.get(MASS_KG), 2),
                "wingspan_m": round(props.get(WINGSPAN_M), 3),
                "cruise_mps": card.cruise_mps,
                "min_speed_mps": card.min_speed_mps,
                "max_speed_mps": card.max_speed_mps,
                "max_bank_deg": card.max_bank_deg,
                **_endurance_row(card),
                "source": str(path),
            }
        )
    if args.json:
        import json

        print(json.dumps(rows, indent=1))
        return EXIT_OK
    headers = ["name", "model", "mass kg", "span m", "cruise", "min", "max", "bank °", "usable"]
    headers += ["at cruise", "source"]
    print(format_table(tuple(headers), [_list_cells(r) for r in rows]))
    return EXIT_OK


def _endurance_row(card: Any) -> dict[str, Any]:
    """The card's usable fuel (kg) or battery energy (Wh), and its endurance (s) and still-air
    range (m) at cruise, level, at its first measured altitude; None where not measured."""
    e = card.endurance
    row: dict[str, Any] = dict.fromkeys(
        ("fuel_kg", "battery_wh", "cruise_endurance_s", "cruise_range_m", "cruise_alt_m")
    )
    if e is None:
        return row
    row["fuel_kg" if e.kind == "fuel" else "battery_wh"] = round(e.shown(e.usable), 2)
    t_s, range_m = e.cruise(card.cruise_mps, e.alts_m[0])
    row.update(
        cruise_endurance_s=round(t_s, 1), cruise_range_m=round(range_m), cruise_alt_m=e.alts_m[0]
    )
    return row


def _list_cells(r: dict[str, Any]) -> tuple[object, ...]:
    keys = ["name", "model", "mass_kg", "wingspan_m", "cruise_mps", "min_speed_mps"]
    keys += ["max_speed_mps", "max_bank_deg"]
    usable, at_cruise = "-", "-"
    if r["fuel_kg"] is not None or r["battery_wh"] is not None:
        fuel, battery = r["fuel_kg"], r["battery_wh"]
        usable = f"{fuel:.0f} kg" if fuel is not None else f"{battery:.0f} Wh"
        at_cruise = (
            f"{r['cruise_endurance_s'] / 60:.0f} min, {r['cruise_range_m'] / 1000:.0f} km "
            f"at {r['cruise_alt_m']:.0f} m"
        )
    return (*(r[k] for k in keys), usable, at_cruise, r["source"])
