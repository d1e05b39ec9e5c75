"""Airframes: the performance and autopilot figures of each aircraft type → ``Airframe`` records.

For now a small built-in table (``c172x``); the flight issue replaces it with the cards in
``aircraft/<name>/airframe.toml``. ``get_airframe`` is the one entry point either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import InputError

G_MPS2 = 9.80665


class AirframeError(InputError):
    """Unknown airframe or a card with a bad value (one line for the CLI)."""


@dataclass(frozen=True)
class Airframe:
    name: str
    cruise_mps: float
    min_speed_mps: float
    max_speed_mps: float
    max_bank_deg: float
    range_m: float
    turn_rate_limit_dps_given: float | None = None  # from the card; None → derived

    def turn_rate_limit_dps(self, speed_mps: float) -> float:
        """Turn-rate limit at ``speed_mps``: the card's value, else g·tan(φmax)/V."""
        if self.turn_rate_limit_dps_given is not None:
            return self.turn_rate_limit_dps_given
        return math.degrees(G_MPS2 * math.tan(math.radians(self.max_bank_deg)) / speed_mps)

    def min_turn_radius_m(self, speed_mps: float) -> float:
        """Smallest turn radius at ``speed_mps`` allowed by both the bank and turn-rate limits."""
        omega = math.radians(self.turn_rate_limit_dps(speed_mps))
        r_bank = speed_mps**2 / (G_MPS2 * math.tan(math.radians(self.max_bank_deg)))
        return max(speed_mps / omega, r_bank)


_BUILTIN = {
    "c172x": Airframe(
        name="c172x",
        cruise_mps=55.0,
        min_speed_mps=45.0,
        max_speed_mps=62.0,
        max_bank_deg=30.0,
        range_m=1_000_000.0,
    ),
}


def known_airframes() -> tuple[str, ...]:
    return tuple(sorted(_BUILTIN))


def get_airframe(name: str) -> Airframe:
    try:
        return _BUILTIN[name]
    except KeyError:
        raise AirframeError(
            f'unknown airframe "{name}" (known: {", ".join(known_airframes())})'
        ) from None
