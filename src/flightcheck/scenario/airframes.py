"""The airframe a scenario's vehicle flies: the one vehicle → card rule.

The vehicle names its card (``airframe.get_airframe``); the scenario's ``[airframe]`` table
overrides numeric fields for every vehicle (``airframe.resolve_airframe``); the vehicle's own
``turn_rate_limit_dps`` replaces the card's. Planner, flight, checks, log and view all ask here.
"""

from __future__ import annotations

import dataclasses

from ..airframe import Airframe, resolve_airframe
from .model import Scenario, Vehicle


def vehicle_airframe(scenario: Scenario, vehicle: Vehicle) -> Airframe:
    """The one vehicle → airframe rule: the vehicle's card, the scenario's ``[airframe]``
    overrides, and the vehicle's own ``turn_rate_limit_dps`` over the card's."""
    card = resolve_airframe(vehicle.airframe, dict(scenario.airframe_overrides))
    if vehicle.turn_rate_limit_dps is not None:
        card = dataclasses.replace(card, turn_rate_limit_dps_given=vehicle.turn_rate_limit_dps)
    return card
