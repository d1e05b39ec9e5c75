"""The separation check: how close the vehicles of a mission came to each other.

``separation`` (mission level, ``vehicle=None``): the closest **horizontal** distance between
any two vehicles at a moment when their **vertical** distance is below
``[mission] min_vertical_separation_m``, against ``[mission] min_separation_m``; it fails when
a pair comes closer (a loss of separation). When no pair is ever that close vertically, the value
is the closest horizontal distance of any pair, for information, and the check passes.

The tracks are the polylines through each vehicle's samples in time (``encounters``): exact
between samples, the closest approach of two straight pieces of flight, not the nearest sample.
A vehicle counts from its first sample to its last (its arrival or the end of its run; after
that it is no longer in the air). The minima apply everywhere, also inside the capture radius
of a target several vehicles share: being at the target is the mission's aim, not a reason for
two aircraft to be at one point at one time (the planner gives such vehicles altitude layers).

``separation_series`` and ``losses`` are what the run log and the Rerun view show of it: the
closest pair over time, and each window in which a pair had lost separation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..encounters import Approach, BlockMinima, Encounter, Track, TrackSet, encounters
from ..scenario.model import Mission
from ..trace import FloatArray, Trace
from ..verdict import CheckResult, not_applicable

SERIES_PERIOD_S = 1.0  # the series holds the exact minimum over each second of flight


def flown_tracks(traces: Sequence[Trace]) -> tuple[Track, ...]:
    """Each trace as a 4-D track (its samples, linear in between)."""
    return tuple(
        Track.at_altitude(tr.vehicle_id, tr.t_s, tr.east_m, tr.north_m, tr.alt_m)
        for tr in traces
        if tr.n_samples > 0
    )


def _where(a: Approach) -> str:
    e, n = a.at_m
    return f"({round(e) + 0}, {round(n) + 0}) m"  # no "-0"


def describe(a: Approach) -> str:
    """One approach in words: pair, time, place, horizontal and vertical distance."""
    return (
        f"{a.pair} {a.horizontal_m:.1f} m apart at t={a.t_s:.1f} s near {_where(a)}, "
        f"{a.vertical_m:.0f} m vertically"
    )


def losses(traces: Sequence[Trace], mission: Mission) -> tuple[Encounter, ...]:
    """Every window in which two vehicles were inside both minima (a loss of separation)."""
    return encounters(
        flown_tracks(traces),
        horizontal_m=mission.min_separation_m,
        vertical_m=mission.min_vertical_separation_m,
    )


def check_separation(traces: Sequence[Trace], mission: Mission) -> CheckResult:
    h_min, v_min = mission.min_separation_m, mission.min_vertical_separation_m
    tracks = flown_tracks(traces)
    if len(tracks) < 2:
        return not_applicable(None, "separation", "not judged: fewer than two vehicles flew")
    field = TrackSet(tracks)
    near = field.closest(vertical_m=v_min)
    if near is None:
        anyway = field.closest()
        if anyway is None:  # no two vehicles were ever in the air at the same time
            return CheckResult(
                None, "separation", True, math.inf, h_min, "m", None, "never two in the air"
            )
        detail = (
            f"never within {v_min:g} m vertically; closest horizontally (information): "
            + describe(anyway)
        )
        return CheckResult(
            None, "separation", True, anyway.horizontal_m, h_min, "m", anyway.t_s, detail
        )
    passed = near.horizontal_m > h_min
    detail = f"closest within {v_min:g} m vertically: {describe(near)}"
    if not passed:
        lost = field.encounters(horizontal_m=h_min, vertical_m=v_min)
        pairs = sorted({en.closest.pair for en in lost})
        total = math.fsum(en.duration_s for en in lost)
        detail = (
            f"lost separation {len(lost)} time(s) for {total:.1f} s in all "
            f"({', '.join(pairs)}); " + detail
        )
    return CheckResult(None, "separation", passed, near.horizontal_m, h_min, "m", near.t_s, detail)


@dataclass(frozen=True)
class SeparationSeries:
    """The closest pair over time: per ``SERIES_PERIOD_S`` of flight (``t_s``: its start), the
    exact minimum over that period, among the pairs within the vertical minimum ("near") and
    among all pairs ("any"); +inf where there is none."""

    t_s: FloatArray
    near: BlockMinima
    any: BlockMinima
    min_separation_m: float
    min_vertical_separation_m: float


def separation_series(traces: Sequence[Trace], mission: Mission) -> SeparationSeries | None:
    """The series of a mission's flight (None with fewer than two vehicles)."""
    tracks = flown_tracks(traces)
    if len(tracks) < 2:
        return None
    v_min = mission.min_vertical_separation_m
    near, anyp = TrackSet(tracks).block_minima(
        period_s=SERIES_PERIOD_S, vertical_m=(v_min, math.inf)
    )
    return SeparationSeries(
        near.t_s, near, anyp, mission.min_separation_m, mission.min_vertical_separation_m
    )
