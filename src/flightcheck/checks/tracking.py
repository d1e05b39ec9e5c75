"""The tracking check: how far a vehicle strayed from its planned path once it had captured it.

``tracking``: |cross-track error| (max; RMS in the detail) against the card's leg/arc limits,
counted once the vehicle has captured the path (in waypoint mode the legs of the turning
polygon stand for arcs: the arc limit throughout): from the start and after every re-plan a
transient runs until |xtrack| first falls below half the leg limit (at most
``CAPTURE_TIMEOUT_S``, after which every sample counts). A sample with no cross-track error
(NaN: a foreign log's gap) is not counted; a trace with no counted sample is not judged
(``verdict.not_applicable``), never a pass with no value.
"""

from __future__ import annotations

import numpy as np

from ..airframe import Airframe
from ..geometry import Arc
from ..plan import MissionPlan
from ..trace import FloatArray, Trace
from ..verdict import CheckResult, not_applicable
from .common import place_of

CAPTURE_TIMEOUT_S = 60.0


def xtrack_limits_m(
    tr: Trace, plan: MissionPlan, af: Airframe, *, follow_arcs: bool = True
) -> FloatArray:
    """The cross-track limit of each sample: the leg limit on a line of the flown plan, the arc
    limit on an arc. After a re-plan the active segment belongs to a plan the log does not hold:
    arc limit."""
    leg_lim, arc_lim = af.max_xtrack_leg_m, af.max_xtrack_arc_m
    vplan = plan.vehicle(tr.vehicle_id)
    replans = sorted(ev.t_s for ev in tr.events if ev.kind == "replan")
    seg = np.nan_to_num(tr.segment, nan=-1.0).astype(np.int64)
    is_arc = np.array([isinstance(s, Arc) for s in vplan.segments] + [True])
    lim = np.full(tr.t_s.shape, arc_lim)  # waypoint mode: legs of the turning polygon, arc limit
    if follow_arcs:
        lim = np.where(is_arc[np.clip(seg, -1, len(vplan.segments))], arc_lim, leg_lim)
    if replans:
        lim = np.where(tr.t_s >= replans[0], arc_lim, lim)
    return lim


def check_tracking(
    tr: Trace, plan: MissionPlan, af: Airframe, *, follow_arcs: bool = True
) -> CheckResult:
    t = tr.t_s
    leg_lim, arc_lim = af.max_xtrack_leg_m, af.max_xtrack_arc_m
    e = np.abs(tr.xtrack_m)
    replans = sorted(ev.t_s for ev in tr.events if ev.kind == "replan")
    lim = xtrack_limits_m(tr, plan, af, follow_arcs=follow_arcs)
    counted = np.isfinite(e)  # a sample without a cross-track error (a crash's last) is none
    for t0 in [float(t[0]) if t.size else 0.0, *replans]:
        k0 = int(np.searchsorted(t, t0))
        cap = np.nonzero((e[k0:] <= 0.5 * leg_lim) | (t[k0:] >= t0 + CAPTURE_TIMEOUT_S))[0]
        k1 = k0 + int(cap[0]) if cap.size else t.shape[0]
        counted[k0:k1] = False
    if not counted.any():  # the trace ends before the path was captured: nothing to judge
        return not_applicable(
            tr.vehicle_id,
            "tracking",
            f"the trace ({tr.duration_s:.0f} s) ends before the path was captured",
        )
    ratio = np.where(counted, e / lim, 0.0)
    i = int(np.argmax(ratio))
    rms = float(np.sqrt(np.mean(tr.xtrack_m[counted] ** 2)))
    passed = bool(ratio[i] <= 1.0)
    detail = (
        f"RMS {rms:.1f} m over {float(np.sum(counted)) / max(t.shape[0], 1):.0%} of the samples "
        f"(after capture); limits {leg_lim:g} m on legs, {arc_lim:g} m on arcs; worst at "
        f"{place_of(tr, i)}"
    )
    return CheckResult(
        tr.vehicle_id, "tracking", passed, float(e[i]), float(lim[i]), "m", float(t[i]), detail
    )
