"""Measure what an airframe flies on and how fast it uses it: a card's ``[endurance]`` table.

``measure_endurance(card, alts_m, speeds_mps)`` trims the card's model — its own start-up, as a
flight is trimmed (``fdm.trim``) — level at every altitude and airspeed, and in a steady turn at
the card's bank limit, and reads the use over ``measure.HOLD_S`` of the trimmed state held: the
fall of every tank's usable fuel, or of the battery's energy, over that time (what JSBSim draws,
every engine counted). A turn JSBSim will not trim is flown under the card's autopilot
(``turns.flown_turn``, its last third). The usable store is what a flight starts with, read by
the flight's own gauge (``flight.fuel.Store``) after the start-up and the trim at the cruise:
the fuel the tanks that feed an engine hold beyond their unusable fuel (until the first engine
starves), or the battery's usable energy. ``band_speeds`` and ``default_alts`` are the points a
card is measured at by default: its speed band in 6 steps, and its trim band's altitudes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...airframe import Airframe
from ...endurance import CARD_KEYS, FUEL, Endurance
from ..fdm import InitialCondition, TrimError, trim
from ..fuel import Store, open_store, tank_count
from .measure import DT_S, trim_point
from .records import TrimPoint
from .turns import flown_turn

SPEED_POINTS = 7  # the band min … max in 6 equal steps
ALT_MARGIN_M = 1000.0  # the default altitudes keep this far inside the card's trim band


class CannotMeasure(RuntimeError):
    """The endurance cannot be measured: one line naming why."""


@dataclass(frozen=True)
class EnduranceMeasurement:
    endurance: Endurance
    level: tuple[tuple[TrimPoint, ...], ...]  # per altitude, per speed
    turns: tuple[tuple[TrimPoint, ...], ...]
    store_note: str  # which tanks feed which engine (or the battery), for the card's comment


def band_speeds(card: Airframe, n: int = SPEED_POINTS) -> tuple[float, ...]:
    """The card's speed band, min to max, in ``n − 1`` equal steps (0.1 m/s)."""
    lo, hi = card.min_speed_mps, card.max_speed_mps
    return tuple(round(lo + (hi - lo) * k / (n - 1), 1) for k in range(n))


def default_alts(card: Airframe) -> tuple[float, ...]:
    """1000 m (at least the band's bottom) and the band's top less 1000 m, where they differ."""
    lo = max(card.trim_alt_min_m, ALT_MARGIN_M)
    hi = card.trim_alt_max_m - ALT_MARGIN_M
    return (lo, hi) if hi > lo else (lo,)


def _ic(alt_m: float, airspeed_mps: float) -> InitialCondition:
    return InitialCondition(0.0, 0.0, alt_m, 0.0, 0.0, airspeed_mps)


def _store_at_start(card: Airframe, alt_m: float) -> tuple[Store, str]:
    """The store a flight at the cruise starts with, and which tanks feed which engine."""
    try:
        t = trim(card, _ic(alt_m, card.cruise_mps), DT_S, 0)
    except TrimError as exc:
        raise CannotMeasure(f"{card.name}: no trim at the cruise at {alt_m:.0f} m: {exc}") from None
    store = open_store(t.props, card, len(t.throttles.engines))
    if store is None:
        raise CannotMeasure(
            f"{card.name}: the model has no fuel tank and no battery (systems/battery/"
            "energy-left-j) to gauge"
        )
    if store.kind != FUEL:
        return store, "the battery's usable energy, systems/battery/usable-energy-j"
    fed = sorted({tank for tanks in store.feeds for tank in tanks})
    feeds = "; ".join(
        f"engine {i} draws on tank{'s' if len(f) > 1 else ''} {', '.join(map(str, f))}"
        for i, f in enumerate(store.feeds)
    )
    unfed = [str(i) for i in range(tank_count(t.props)) if i not in fed]
    if unfed:
        feeds += f"; tank {', '.join(unfed)} feeds no engine (not counted)"
    if len(store.groups) > 1:
        feeds += ": the fuel until the first engine starves"
    return store, feeds


def _turn(card: Airframe, alt_m: float, v: float) -> TrimPoint:
    bank = math.radians(card.max_bank_deg)
    got = trim_point(card, alt_m, v, bank, (0.6, 0.9))
    if isinstance(got, str):
        flown = flown_turn(card, _ic(alt_m, v), DT_S, bank)
        if isinstance(flown, str):
            raise CannotMeasure(
                f"{card.name}: no steady {card.max_bank_deg:g}° turn at {v:.1f} m/s, "
                f"{alt_m:.0f} m: {got}; {flown}"
            )
        got = flown
    return got


def measure_endurance(
    card: Airframe, alts_m: tuple[float, ...], speeds_mps: tuple[float, ...]
) -> EnduranceMeasurement:
    """The card's ``Endurance`` at ``alts_m`` × ``speeds_mps`` (see the module docstring)."""
    store, note = _store_at_start(card, alts_m[0])
    level_rows: list[tuple[TrimPoint, ...]] = []
    turn_rows: list[tuple[TrimPoint, ...]] = []
    for alt in alts_m:
        level: list[TrimPoint] = []
        for v in speeds_mps:
            got = trim_point(card, alt, v, 0.0, (0.6, 0.9))
            if isinstance(got, str):
                raise CannotMeasure(
                    f"{card.name}: no level trim at {v:.1f} m/s, {alt:.0f} m: {got}"
                )
            level.append(got)
        level_rows.append(tuple(level))
        turn_rows.append(tuple(_turn(card, alt, v) for v in speeds_mps))
    for rows in (level_rows, turn_rows):
        for row in rows:
            for p in row:
                if not p.use_per_s > 0.0:
                    raise CannotMeasure(
                        f"{card.name}: no use measured at {p.airspeed_mps:.1f} m/s "
                        f"({p.use_per_s:g} per s)"
                    )
    endurance = Endurance(
        kind=store.kind,
        usable=store.left(),
        alts_m=tuple(alts_m),
        speeds_mps=tuple(speeds_mps),
        level=tuple(tuple(p.use_per_s for p in row) for row in level_rows),
        turn_bank_deg=card.max_bank_deg,
        turn=tuple(tuple(p.use_per_s for p in row) for row in turn_rows),
    )
    return EnduranceMeasurement(endurance, tuple(level_rows), tuple(turn_rows), note)


def card_table(m: EnduranceMeasurement, cruise_mps: float, tool: str) -> list[str]:
    """The card's ``[endurance]`` table: TOML lines, each number with what it is."""
    e = m.endurance
    usable_key, level_key, turn_key, k_store, k_use = CARD_KEYS[e.kind]
    lines = [
        f"[endurance]  # measured by {tool}: level and {e.turn_bank_deg:g}° trims with the "
        "card's start-up, ISA, calm, full",
        f"{usable_key} = {e.usable / k_store:.2f}  # what a flight starts with ({m.store_note})",
        f"alts_m = [{', '.join(f'{a:.1f}' for a in e.alts_m)}]",
        f"speeds_mps = [{', '.join(f'{v:.1f}' for v in e.speeds_mps)}]",
        f"turn_bank_deg = {e.turn_bank_deg:.1f}",
    ]
    for key, rows, points in ((level_key, e.level, m.level), (turn_key, e.turn, m.turns)):
        lines.append(f"{key} = [")
        for alt, row, pts in zip(e.alts_m, rows, points, strict=True):
            how = "" if key == level_key else f", turns {'/'.join(sorted({p.how for p in pts}))}"
            values = ", ".join(f"{x / k_use:.4g}" for x in row)
            lines.append(f"  [{values}],  # {alt:.0f} m{how}")
        lines.append("]")
    for alt in e.alts_m:
        t_s, range_m = e.cruise(cruise_mps, alt)
        lines.append(
            f"# at the cruise {cruise_mps:g} m/s, {alt:.0f} m, level, still air, every usable "
            f"{e.unit}: {t_s / 60:.0f} min, {range_m / 1000:.0f} km"
        )
    return lines


def replace_table(card_text: str, table: list[str]) -> str:
    """``card_text`` with its ``[endurance]`` table (to the first blank line) replaced by
    ``table``, or the table added before the trims' comment block (else at the end)."""
    lines = card_text.rstrip("\n").split("\n")
    start = next(
        (i for i, ln in enumerate(lines) if ln.split("#")[0].strip() == "[endurance]"), None
    )
    if start is not None:
        end = next((i for i in range(start, len(lines)) if not lines[i].strip()), len(lines))
        lines[start:end] = table
        return "\n".join(lines) + "\n"
    at = next((i for i, ln in enumerate(lines) if ln.startswith("# The trims at")), len(lines))
    while at > 0 and not lines[at - 1].strip():
        at -= 1
    lines[at:at] = ["", *table]
    return "\n".join(lines) + "\n"
