"""Separation at planning time: predicted conflicts between vehicles, resolved by altitude layers.

From the plan in 4-D (``trajectory.planned_track``: every vehicle's position against time in
the steady wind, loiter turns included) the mission's **conflicts** are predicted: every window
in which two vehicles come closer than ``[mission] min_separation_m`` horizontally while closer
than ``min_vertical_separation_m`` vertically (``encounters.encounters``, exact on the planned
tracks).

With ``[mission] deconflict = true`` (the default) they are resolved by **altitude layers**,
leaving every path, speed and ETA as planned (so every horizontal guarantee stands: clear of the
safe circles, the rendezvous time, turn limits, range). The rule, also in docs/mission.md:

- The planner keeps a margin over both minima for what flight adds to the plan (tracking and
  timing errors, turbulence): a pair whose paths come within ``PROTECT_FACTOR`` × the horizontal
  minimum of each other is *near*, and a near pair should fly at least ``LAYER_FACTOR`` × the
  vertical minimum apart (the layer step) while it is near.
- Layers are the vehicle's start altitude + k × step, tried in the order k = 0, +1, −1, +2, −2,
  … (the least change, up before down). A layer must lie inside the card's trim altitude band
  (above the origin's height) and, below the start altitude, at least one step above the
  ground. A vehicle's altitude command ramps from its start altitude to its layer at
  ``CLIMB_FRACTION`` of the card's ``max_climb_mps`` (``plan.AltitudeProfile``; a gentle climb
  that leaves the speed and turn loops undisturbed), and the hold is level
  ``SETTLE_TIME_CONSTANTS``/``alt_kp`` later; until then it may be anywhere between its start
  altitude and the layer, and that whole band must keep clear of the others.
- Greedy, most constrained first: the vehicles of near pairs are taken in order of their first
  near moment (then scenario order), and each gets the first layer that keeps the step from
  every near vehicle already placed; where none does, the first layer that at least avoids a
  loss of separation with each (the margin is then said in its explanation). Vehicles of no
  near pair keep their altitude.
- While near another (from a lead before each near encounter — the time to climb back a step
  at the card's climb-rate limit and settle — to its end), a vehicle holds its layer within half
  of what the step leaves above the vertical minimum (``AltitudeProfile.hold_m``, 15 m by
  default, in ``holds_s``; the autopilot's energy priority gives up no more height there), so
  that two of them a step apart keep the minimum. Elsewhere it may give up height for airspeed.
- A conflict no layer resolves — two vehicles that meet before one of them can reach another
  layer, or no layer left in the band — makes the mission infeasible (one line naming the
  pair, exit 2).

With ``deconflict = false`` every vehicle flies at its start altitude (the paper's plan) and
the conflicts are listed for the check to catch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from ..encounters import Encounter, Track, TrackSet
from ..errors import InfeasibleError
from ..plan import AltitudeProfile, VehiclePlan
from ..scenario.model import Scenario
from .trajectory import TimedPath, at_altitude, band_at, timed_path
from .vehicles import PlanningVehicle, steady_wind

PROTECT_FACTOR = 2.0  # near: within 2 × the horizontal minimum (300 m by default)
LAYER_FACTOR = 2.0  # layers 2 × the vertical minimum apart (60 m by default)
CLIMB_FRACTION = 0.5  # climbs and descents to a layer planned at half the card's maximum
SETTLE_TIME_CONSTANTS = 3.0  # the altitude hold is level 3/alt_kp after its command (5 %)
_TOL = 1e-9  # relative slack in comparing altitude gaps (layers are exact multiples)


@dataclass(frozen=True)
class Deconflicted:
    """The plans with their altitudes, the conflicts left in them, and those resolved."""

    plans: tuple[VehiclePlan, ...]
    conflicts: tuple[Encounter, ...]  # predicted losses of separation as the plans will fly
    resolved: tuple[Encounter, ...]  # those of the paper's plan that layers resolved


@dataclass(frozen=True)
class _Flyer:
    plan: VehiclePlan
    path: TimedPath  # the plan in time (the same at any altitude)
    start_alt_m: float
    climb_mps: float
    climb_max_mps: float  # the card's climb-rate limit (climbing back onto the layer)
    settle_s: float  # the altitude hold's settling after its command reaches the layer
    alt_min_m: float  # the lowest and highest layer allowed (trim band, ground)
    alt_max_m: float

    def profile(
        self,
        cruise_alt_m: float,
        hold_m: float = math.inf,
        holds_s: tuple[tuple[float, float], ...] = (),
    ) -> AltitudeProfile:
        rate = self.climb_mps if cruise_alt_m != self.start_alt_m else 0.0
        return AltitudeProfile(self.start_alt_m, cruise_alt_m, rate, hold_m, holds_s)

    def band(self, cruise_alt_m: float, t_s: float) -> tuple[float, float]:
        return band_at(t_s, self.profile(cruise_alt_m), settle_s=self.settle_s)

    def track(self, cruise_alt_m: float) -> Track:
        return at_altitude(self.path, self.profile(cruise_alt_m), settle_s=self.settle_s)


def _gap(a: tuple[float, float], b: tuple[float, float]) -> float:
    return max(0.0, b[0] - a[1], a[0] - b[1])


def _where(en: Encounter) -> str:
    e, n = en.closest.at_m
    return f"t = {en.closest.t_s:.1f} s near ({round(e) + 0}, {round(n) + 0}) m"


def predict(
    scenario: Scenario, flyers: Sequence[PlanningVehicle], plans: Sequence[VehiclePlan]
) -> Deconflicted:
    """Each plan with its altitude, and the mission's conflicts, deconflicted if asked."""
    mission = scenario.mission
    if len(plans) < 2:  # no pairs: nothing to predict
        alone = tuple(
            replace(vp, altitude=AltitudeProfile(pv.vehicle.altitude_m, pv.vehicle.altitude_m))
            for pv, vp in zip(flyers, plans, strict=True)
        )
        return Deconflicted(alone, (), ())
    h_min, v_min = mission.min_separation_m, mission.min_vertical_separation_m
    step = LAYER_FACTOR * v_min
    wind = steady_wind(scenario)
    ground = scenario.origin.alt_m
    by_id: dict[str, _Flyer] = {}
    for pv, vp in zip(flyers, plans, strict=True):
        af, start = pv.airframe, pv.vehicle.altitude_m
        by_id[vp.vehicle_id] = _Flyer(
            plan=vp,
            path=timed_path(vp, wind),
            start_alt_m=start,
            climb_mps=CLIMB_FRACTION * af.max_climb_mps,
            climb_max_mps=af.max_climb_mps,
            settle_s=SETTLE_TIME_CONSTANTS / af.alt_kp,
            alt_min_m=max(af.trim_alt_min_m - ground, min(start, step)),
            alt_max_m=af.trim_alt_max_m - ground,
        )

    starts = {vid: f.start_alt_m for vid, f in by_id.items()}
    flat = TrackSet([f.track(starts[vid]) for vid, f in by_id.items()])
    paper = flat.encounters(horizontal_m=h_min, vertical_m=v_min)
    if not mission.deconflict:
        kept = tuple(replace(f.plan, altitude=f.profile(f.start_alt_m)) for f in by_id.values())
        return Deconflicted(kept, paper, ())
    near = flat.encounters(horizontal_m=PROTECT_FACTOR * h_min)
    alts = _layers(scenario, by_id, near, h_min, v_min, step)
    layered = flat
    if alts != starts:
        layered = TrackSet([f.track(alts[vid]) for vid, f in by_id.items()])
    left = layered.encounters(horizontal_m=h_min, vertical_m=v_min)
    if left:  # the window bounds above make this impossible; never fly it if it happens
        en = left[0]
        raise InfeasibleError(
            f"{_pair(scenario, en.closest.a, en.closest.b)}: a loss of separation is left "
            f"after deconfliction at {_where(en)}"
        )
    margin = layered.encounters(horizontal_m=PROTECT_FACTOR * h_min, vertical_m=step * (1 - _TOL))
    # while near another, a vehicle holds its layer within half of what the step leaves above
    # the vertical minimum, so that two of them a step apart keep the minimum between them;
    # from a lead before (the time to climb back a step and settle) to the encounter's end
    windows: dict[str, list[tuple[float, float]]] = {vid: [] for vid in by_id}
    for en in near:
        for vid in (en.closest.a, en.closest.b):
            f = by_id[vid]
            lead = step / f.climb_max_mps + f.settle_s
            windows[vid].append((max(en.t_start_s - lead, 0.0), en.t_end_s))
    out = [
        replace(
            f.plan,
            altitude=f.profile(
                alts[vid],
                0.5 * (step - v_min) if windows[vid] else math.inf,
                _merged(windows[vid]),
            ),
            deconfliction=_explain(vid, f, alts[vid], near, paper, margin, step, h_min),
        )
        for vid, f in by_id.items()
    ]
    return Deconflicted(tuple(out), (), paper)


def _merged(windows: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """Time windows, sorted and with the overlapping ones joined."""
    out: list[tuple[float, float]] = []
    for a, b in sorted(windows):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return tuple(out)


def _layers(
    scenario: Scenario,
    by_id: dict[str, _Flyer],
    near: Sequence[Encounter],
    h_min: float,
    v_min: float,
    step: float,
) -> dict[str, float]:
    """The altitude of every vehicle: greedy layers over the near pairs (module docstring)."""
    alts = {vid: f.start_alt_m for vid, f in by_id.items()}
    mine: dict[str, list[tuple[str, Encounter]]] = {}
    for en in near:
        mine.setdefault(en.closest.a, []).append((en.closest.b, en))
        mine.setdefault(en.closest.b, []).append((en.closest.a, en))
    index = {vid: i for i, vid in enumerate(by_id)}
    order = sorted(mine, key=lambda v: (min(en.t_start_s for _, en in mine[v]), index[v]))
    placed: set[str] = set()
    for vid in order:
        f = by_id[vid]
        others = [(u, en) for u, en in mine[vid] if u in placed]

        def gaps(
            alt: float, f: _Flyer = f, others: list[tuple[str, Encounter]] = others
        ) -> list[float]:
            return [
                _gap(f.band(alt, en.t_start_s), by_id[u].band(alts[u], en.t_start_s))
                for u, en in others
            ]

        # a near pair that also comes inside the horizontal minimum must at least not lose
        # separation: its floor is the vertical minimum; the others' floor is 0
        floors = [v_min if en.closest.horizontal_m < h_min else 0.0 for _, en in others]
        candidates = _candidates(f, step, len(by_id))
        best = next((a for a in candidates if all(g >= step * (1 - _TOL) for g in gaps(a))), None)
        if best is None:
            best = next(
                (a for a in candidates
                 if all(g >= fl * (1 - _TOL) for g, fl in zip(gaps(a), floors, strict=True))),
                None,
            )  # fmt: skip
        if best is None:
            stay = gaps(f.start_alt_m)
            blocking = [
                ue for ue, g, fl in zip(others, stay, floors, strict=True) if g < fl * (1 - _TOL)
            ]
            raise _infeasible(scenario, vid, f, blocking, candidates, step, PROTECT_FACTOR * h_min)
        alts[vid] = best
        placed.add(vid)
    return alts


def _candidates(f: _Flyer, step: float, n_vehicles: int) -> list[float]:
    """Start altitude + k·step for k = 0, +1, −1, +2, −2, … inside the allowed band (the greedy
    never needs more layers than vehicles)."""
    out = [f.start_alt_m]
    for k in range(1, n_vehicles + 1):
        for alt in (f.start_alt_m + k * step, f.start_alt_m - k * step):
            if f.alt_min_m - _TOL <= alt <= f.alt_max_m + _TOL:
                out.append(alt)
    return out


def _infeasible(
    scenario: Scenario,
    vid: str,
    f: _Flyer,
    blocking: Sequence[tuple[str, Encounter]],
    candidates: Sequence[float],
    step: float,
    near_m: float,
) -> InfeasibleError:
    """The one line for a conflict no layer resolves, naming the pair that meets first."""
    u, en = min(blocking, key=lambda ue: ue[1].t_start_s)
    a, b = sorted((u, vid), key=_index(scenario).__getitem__)
    if len(candidates) > 1:
        level = step / f.climb_mps + f.settle_s
        why = (
            f"the nearest layer ({step:g} m away, at {f.climb_mps:g} m/s) is held from "
            f"t = {level:.0f} s, and they are within {near_m:g} m of each other from "
            f"t = {en.t_start_s:.1f} s"
        )
    else:
        why = (
            f"no layer {step:g} m up or down is inside the altitudes {vid} may fly "
            f"({f.alt_min_m:g}..{f.alt_max_m:g} m: its card's trim band, the ground)"
        )
    return InfeasibleError(
        f"{_pair(scenario, a, b)}: predicted loss of separation at {_where(en)} "
        f"({en.closest.horizontal_m:.0f} m apart) cannot be resolved: {why}"
    )


def _index(scenario: Scenario) -> dict[str, int]:
    return {v.id: i for i, v in enumerate(scenario.vehicles)}


def _pair(scenario: Scenario, a: str, b: str) -> str:
    """``x.toml: vehicle[0] "a" and vehicle[1] "b"``: the start of an error line about a pair."""
    i = _index(scenario)
    where = scenario.source_path or scenario.name
    return f'{where}: vehicle[{i[a]}] "{a}" and vehicle[{i[b]}] "{b}"'


def _explain(
    vid: str,
    f: _Flyer,
    alt: float,
    near: Sequence[Encounter],
    paper: Sequence[Encounter],
    margin: Sequence[Encounter],
    step: float,
    h_min: float,
) -> str:
    """What deconfliction did to this vehicle and why, in one sentence ("" for nothing)."""
    lost = {frozenset((en.closest.a, en.closest.b)) for en in paper}
    words = []
    if alt != f.start_alt_m:
        k = round((alt - f.start_alt_m) / step)
        mine = [en for en in near if vid in (en.closest.a, en.closest.b)]
        en = min(mine, key=lambda e: (e.closest.horizontal_m, e.t_start_s))
        other = en.closest.b if en.closest.a == vid else en.closest.a
        kind = (
            "a loss of separation in the paper's plan"
            if frozenset((vid, other)) in lost
            else f"inside the {PROTECT_FACTOR * h_min:g} m the planner keeps"
        )
        there = f.start_alt_m
        level = f.profile(alt).reach_s + f.settle_s
        words.append(
            f"layer {k:+d}: flies at {alt:g} m ({'climbs' if alt > there else 'descends'} from "
            f"{there:g} m at {f.climb_mps:g} m/s, level by t = {level:.0f} s) because its path "
            f"comes within {en.closest.horizontal_m:.1f} m of {other}'s at {_where(en)} ({kind})"
        )
    for en in margin:
        if vid in (en.closest.a, en.closest.b):
            other = en.closest.b if en.closest.a == vid else en.closest.a
            words.append(
                f"within {en.closest.horizontal_m:.0f} m of {other} and "
                f"{en.closest.vertical_m:.0f} m vertically at {_where(en)}: no layer keeps "
                f"{step:g} m from it in time (no loss of separation is predicted)"
            )
            break
    return "; ".join(words)
