"""A field scaled in space: every position, range and the capture radius × a factor.

For flying one scenario with airframes whose turn radii differ by orders of magnitude (a small
UAV turns in 100 m, a jet at 270 m/s in 16 km): ``scaled_field(s, k)`` keeps the field's shape
— the safe circles, the gaps between them and the vehicles' starts relative to them — while its
size follows the turn radius. Times (pop-up ``t_s``), altitudes, separation minima and
tolerances are not scaled: they belong to the vehicles and the checks, not to the field.
"""

from __future__ import annotations

from dataclasses import replace

from .model import Scenario, Vec2


def scaled_field(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with positions, SAM/radar/pop-up ranges and the capture radius × ``factor``."""
    if not factor > 0.0:
        raise ValueError(f"scale factor must be > 0, got {factor!r}")
    k = factor

    def at(p: Vec2) -> Vec2:
        return (p[0] * k, p[1] * k)

    s = scenario
    return replace(
        s,
        name=f"{s.name}-x{k:g}" if k != 1.0 else s.name,
        sams=tuple(replace(x, position_m=at(x.position_m), range_m=x.range_m * k) for x in s.sams),
        radars=tuple(
            replace(x, position_m=at(x.position_m), range_m=x.range_m * k) for x in s.radars
        ),
        popups=tuple(
            replace(x, position_m=at(x.position_m), range_m=x.range_m * k) for x in s.popups
        ),
        vehicles=tuple(replace(x, position_m=at(x.position_m)) for x in s.vehicles),
        targets=tuple(replace(x, position_m=at(x.position_m)) for x in s.targets),
        mission=replace(s.mission, capture_radius_m=s.mission.capture_radius_m * k),
    )
