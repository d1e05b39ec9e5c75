"""An airframe's endurance: what it flies on and how fast it uses it (a card's ``[endurance]``).

``Endurance`` is the usable store a flight starts with — kg of fuel, or J of battery energy
(``kind``) — and what the aircraft uses per second (kg/s, or W) in trimmed level flight at each
measured altitude and airspeed, and in steady turns at ``turn_bank_deg`` at the same points
(``flightcheck airframe measure``: docs/airframes.md). ``use_per_s`` interpolates the table
linearly in airspeed and altitude (outside the measured points: the nearest edge) and carries a
turn at bank φ by its load factor n = 1/cos φ: a parabolic polar's drag is D₀ + n²·D_i, so the
extra use over level flight scales with n² − 1, from the turn measured at ``turn_bank_deg``.
``parse_endurance`` reads the card's table (units in its key names: ``usable_fuel_kg`` and
``fuel_flow_kgph``, or ``usable_energy_wh`` and ``battery_power_w``). Pure: no JSBSim.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

FUEL, BATTERY = "fuel", "battery"
J_PER_WH = 3600.0
S_PER_H = 3600.0
# the card's keys per kind: usable store, level table, turn table, and their factor to SI
CARD_KEYS = {
    FUEL: ("usable_fuel_kg", "fuel_flow_kgph", "turn_fuel_flow_kgph", 1.0, 1.0 / S_PER_H),
    BATTERY: ("usable_energy_wh", "battery_power_w", "turn_battery_power_w", J_PER_WH, 1.0),
}
TABLE_KEYS = ("alts_m", "speeds_mps", "turn_bank_deg")
_ALL_KEYS = {str(key) for keys in CARD_KEYS.values() for key in keys[:3]}


@dataclass(frozen=True)
class Endurance:
    """The store (kg of fuel or J) and its use (kg/s or W): rows per altitude, per airspeed."""

    kind: str  # FUEL or BATTERY
    usable: float  # kg of fuel, or J of battery energy, at the start of a flight
    alts_m: tuple[float, ...]  # above sea level, increasing
    speeds_mps: tuple[float, ...]  # true airspeed, increasing
    level: tuple[tuple[float, ...], ...]  # use per second, level flight [alt][speed]
    turn_bank_deg: float
    turn: tuple[tuple[float, ...], ...]  # use per second in the turn at turn_bank_deg

    @property
    def unit(self) -> str:
        """The unit amounts are shown in: kg of fuel, Wh of battery."""
        return "kg" if self.kind == FUEL else "Wh"

    def shown(self, amount: float) -> float:
        """``amount`` (SI: kg or J) in the unit shown."""
        return amount if self.kind == FUEL else amount / J_PER_WH

    def use_per_s(self, airspeed_mps: float, alt_m: float, bank_rad: float = 0.0) -> float:
        """Use per second at ``airspeed_mps`` and ``alt_m`` (MSL), level or in a steady turn."""
        level = _bilinear(self.alts_m, self.speeds_mps, self.level, alt_m, airspeed_mps)
        if bank_rad == 0.0:
            return level
        turn = _bilinear(self.alts_m, self.speeds_mps, self.turn, alt_m, airspeed_mps)
        n2_ref = 1.0 / math.cos(math.radians(self.turn_bank_deg)) ** 2
        n2 = 1.0 / math.cos(bank_rad) ** 2
        # a level turn needs at least the thrust of level flight: a turn measured below it
        # (the f16's FCS trims some turns on a little less throttle) counts as level
        return level + max(0.0, turn - level) * (n2 - 1.0) / (n2_ref - 1.0)

    def cruise(self, airspeed_mps: float, alt_m: float) -> tuple[float, float]:
        """(endurance s, still-air range m) on the whole usable store, level at ``airspeed_mps``."""
        t = self.usable / self.use_per_s(airspeed_mps, alt_m)
        return t, t * airspeed_mps


def _weights(xs: Sequence[float], x: float) -> tuple[int, int, float]:
    """Indices (i, j) and weight w of x between xs[i] and xs[j] (clamped to the ends)."""
    if len(xs) == 1 or x <= xs[0]:
        return 0, 0, 0.0
    if x >= xs[-1]:
        return len(xs) - 1, len(xs) - 1, 0.0
    j = bisect.bisect_right(xs, x)
    return j - 1, j, (x - xs[j - 1]) / (xs[j] - xs[j - 1])


def _bilinear(
    alts: Sequence[float],
    speeds: Sequence[float],
    rows: Sequence[Sequence[float]],
    alt: float,
    speed: float,
) -> float:
    a0, a1, wa = _weights(alts, alt)
    s0, s1, ws = _weights(speeds, speed)

    def row(a: int) -> float:
        return rows[a][s0] + ws * (rows[a][s1] - rows[a][s0])

    return row(a0) + wa * (row(a1) - row(a0))


class EnduranceError(ValueError):
    """A bad ``[endurance]`` table: the message names the key."""


def _numbers(value: Any, key: str) -> tuple[float, ...]:
    if not isinstance(value, list) or not value:
        raise EnduranceError(f"{key}: expected a non-empty array of numbers")
    out = []
    for x in value:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise EnduranceError(f"{key}: expected finite numbers, got {x!r}")
        out.append(float(x))
    return tuple(out)


def _table(
    value: Any, key: str, n_rows: int, n_cols: int, k: float
) -> tuple[tuple[float, ...], ...]:
    if not isinstance(value, list) or len(value) != n_rows:
        raise EnduranceError(f"{key}: expected {n_rows} row(s), one per altitude")
    rows = []
    for i, row in enumerate(value):
        numbers = _numbers(row, f"{key}[{i}]")
        if len(numbers) != n_cols:
            raise EnduranceError(f"{key}[{i}]: expected {n_cols} values, one per speed")
        if min(numbers) <= 0.0:
            raise EnduranceError(f"{key}[{i}]: every value must be > 0")
        rows.append(tuple(x * k for x in numbers))
    return tuple(rows)


def _increasing(xs: tuple[float, ...], key: str) -> None:
    if any(b <= a for a, b in itertools.pairwise(xs)):
        raise EnduranceError(f"{key}: must be strictly increasing")


def parse_endurance(table: dict[str, Any]) -> Endurance:
    """The card's ``[endurance]`` table (strict: ``EnduranceError`` names the bad key)."""
    kinds = [kind for kind, keys in CARD_KEYS.items() if keys[0] in table]
    if not kinds:
        raise EnduranceError("usable_fuel_kg: missing (or usable_energy_wh, for a battery)")
    if len(kinds) > 1:
        raise EnduranceError("usable_energy_wh: give usable_fuel_kg or usable_energy_wh, not both")
    kind = kinds[0]
    usable_key, level_key, turn_key, k_store, k_use = CARD_KEYS[kind]
    for key in table:
        if key in _ALL_KEYS and key not in (usable_key, level_key, turn_key):
            raise EnduranceError(f"{key}: not a key of a {kind} table ({usable_key})")
        if key not in (*TABLE_KEYS, usable_key, level_key, turn_key):
            raise EnduranceError(f"{key}: unknown key")
    for key in (*TABLE_KEYS, level_key, turn_key):
        if key not in table:
            raise EnduranceError(f"{key}: missing")
    usable = table[usable_key]
    if isinstance(usable, bool) or not isinstance(usable, int | float) or not usable > 0.0:
        raise EnduranceError(f"{usable_key}: must be a number > 0")
    if not math.isfinite(usable):
        raise EnduranceError(f"{usable_key}: must be finite")
    alts, speeds = _numbers(table["alts_m"], "alts_m"), _numbers(table["speeds_mps"], "speeds_mps")
    _increasing(alts, "alts_m")
    _increasing(speeds, "speeds_mps")
    if min(speeds) <= 0.0:
        raise EnduranceError("speeds_mps: every speed must be > 0")
    bank = table["turn_bank_deg"]
    if isinstance(bank, bool) or not isinstance(bank, int | float) or not 0.0 < bank < 90.0:
        raise EnduranceError("turn_bank_deg: must be a number within (0, 90)")
    shape = (len(alts), len(speeds))
    return Endurance(
        kind=kind,
        usable=float(usable) * k_store,
        alts_m=alts,
        speeds_mps=speeds,
        level=_table(table[level_key], level_key, *shape, k_use),
        turn_bank_deg=float(bank),
        turn=_table(table[turn_key], turn_key, *shape, k_use),
    )


def endurance_from_record(record: dict[str, Any]) -> Endurance:
    """An ``Endurance`` from its ``dataclasses.asdict`` record as JSON gave it back."""
    return Endurance(
        kind=str(record["kind"]),
        usable=float(record["usable"]),
        alts_m=tuple(float(x) for x in record["alts_m"]),
        speeds_mps=tuple(float(x) for x in record["speeds_mps"]),
        level=tuple(tuple(float(x) for x in row) for row in record["level"]),
        turn_bank_deg=float(record["turn_bank_deg"]),
        turn=tuple(tuple(float(x) for x in row) for row in record["turn"]),
    )
