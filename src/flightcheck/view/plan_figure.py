"""The plan figure, like the paper's: SAM range and safe circles, radars, targets, paths.

matplotlib with the Agg backend (no display, no pyplot state), in the shared ``palette``.
Circles are true circles (``matplotlib.patches.Circle``) and arcs true arcs (``patches.Arc``),
so what the figure shows is the plan's exact geometry; turning-step waypoints are drawn as dots
on it.
"""

from __future__ import annotations

import math
import os

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Arc as ArcPatch
from matplotlib.patches import Circle, Patch
from matplotlib.ticker import FuncFormatter

from ..geometry import Arc, Line
from ..palette import (
    POPUP_RGB,
    RADAR_RGB,
    SAM_RANGE_RGB,
    SAM_SAFE_RGB,
    TARGET_RGB,
    hex_rgb,
    vehicle_rgb,
)
from ..plan import MissionPlan, VehiclePlan
from ..scenario.model import Scenario

_SAM_COLOR = hex_rgb(SAM_RANGE_RGB)
_SAFE_COLOR = hex_rgb(SAM_SAFE_RGB)
_RADAR_COLOR = hex_rgb(RADAR_RGB)
_POPUP_COLOR = hex_rgb(POPUP_RGB)


def plot_plan(scenario: Scenario, plan: MissionPlan, path_png: str | os.PathLike[str]) -> None:
    """Draw ``plan`` over the scenario's field and save it as a PNG at ``path_png``."""
    fig = Figure(figsize=(9.0, 7.5), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    _draw_field(ax, scenario)
    colors = [hex_rgb(vehicle_rgb(i)) for i in range(len(plan.vehicles))]
    handles: list[Line2D | Patch] = [
        _draw_vehicle(ax, scenario, vp, color)
        for vp, color in zip(plan.vehicles, colors, strict=True)
    ]
    handles += [
        Patch(color=_SAM_COLOR, alpha=0.25, label="SAM range"),
        Line2D([], [], color=_SAFE_COLOR, ls="--", label="safe circle"),
        Line2D([], [], color=_RADAR_COLOR, marker="^", ls=":", label="radar, reference range"),
        Line2D(
            [], [], mfc=hex_rgb(TARGET_RGB), mec="black", marker="*", ls="", ms=10, label="target"
        ),
        Line2D([], [], color="grey", marker=".", ls="", label="turning-step waypoints"),
    ]
    if scenario.popups:
        handles.append(Patch(color=_POPUP_COLOR, alpha=0.3, label="pop-up SAM"))

    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    km = FuncFormatter(lambda v, _pos: f"{v / 1000:g}")
    ax.xaxis.set_major_formatter(km)
    ax.yaxis.set_major_formatter(km)
    ax.set_xlabel("east (km)")
    ax.set_ylabel("north (km)")
    ax.grid(True, lw=0.3, alpha=0.5)
    when = (
        f"rendezvous at {plan.rendezvous_time_s:.1f} s"
        if plan.rendezvous_time_s is not None
        else "no rendezvous"
    )
    ax.set_title(f"{scenario.name}: {len(plan.vehicles)} vehicle(s), {when}")
    ax.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.85)
    fig.tight_layout()
    fig.savefig(os.fspath(path_png), format="png")


def _draw_field(ax: Axes, scenario: Scenario) -> None:
    """SAM range and safe circles, pop-up sites, radars and targets."""
    margin = scenario.planner.safety_margin
    for sam in scenario.sams:
        ax.add_patch(Circle(sam.position_m, sam.range_m, color=_SAM_COLOR, alpha=0.25, lw=0))
        ax.add_patch(
            Circle(sam.position_m, sam.safe_radius_m(margin), fill=False, ec=_SAFE_COLOR, ls="--")
        )
        ax.annotate(sam.id, sam.position_m, ha="center", va="center", fontsize=7)
    for pop in scenario.popups:
        ax.add_patch(Circle(pop.position_m, pop.range_m, color=_POPUP_COLOR, alpha=0.2, lw=0))
        ax.add_patch(
            Circle(
                pop.position_m, pop.sam.safe_radius_m(margin), fill=False, ec=_POPUP_COLOR, ls="--"
            )
        )
        ax.annotate(
            f"{pop.id}\nt={pop.t_s:g} s", pop.position_m, ha="center", va="center", fontsize=7
        )
    for radar in scenario.radars:
        ax.add_patch(
            Circle(radar.position_m, radar.range_m, fill=False, ec=_RADAR_COLOR, ls=":", lw=0.8)
        )
        ax.plot(*radar.position_m, marker="^", color=_RADAR_COLOR, ms=8, ls="")
    for target in scenario.targets:
        ax.plot(*target.position_m, marker="*", mfc=hex_rgb(TARGET_RGB), mec="black", ms=13, ls="")
        ax.annotate(target.id, target.position_m, xytext=(6, 6), textcoords="offset points")


def _draw_vehicle(ax: Axes, scenario: Scenario, vp: VehiclePlan, color: str) -> Line2D:
    """One vehicle's path, waypoints, start and initial heading; its legend entry."""
    for seg in vp.segments:
        if isinstance(seg, Line):
            ax.plot(
                [seg.start_m[0], seg.end_m[0]],
                [seg.start_m[1], seg.end_m[1]],
                color=color,
                lw=1.6,
            )
        elif isinstance(seg, Arc):
            ax.add_patch(_arc_patch(seg, color))
    wx = [w[0] for w in vp.waypoints_m]
    wy = [w[1] for w in vp.waypoints_m]
    ax.plot(wx, wy, ls="", marker=".", ms=3.5, color=color)
    ax.plot(*vp.start_m, marker="o", color=color, ms=7, ls="")
    vehicle = scenario.vehicle(vp.vehicle_id)
    if vehicle.heading_deg is not None:
        h = math.radians(vehicle.heading_deg)
        ax.annotate(
            "",
            xy=(vp.start_m[0] + 1200 * math.sin(h), vp.start_m[1] + 1200 * math.cos(h)),
            xytext=vp.start_m,
            arrowprops={"arrowstyle": "->", "color": color},
        )
    loiter = f", loiter {vp.loiter_m / 1000:.1f} km" if vp.loiter_m > 0 else ""
    return Line2D(
        [],
        [],
        color=color,
        marker="o",
        ms=5,
        label=f"{vp.vehicle_id} → {vp.target_id}: {vp.length_m / 1000:.1f} km, "
        f"{vp.speed_mps:.1f} m/s{loiter}",
    )


def _arc_patch(seg: Arc, color: str) -> ArcPatch:
    """A true arc; matplotlib's arcs run counter-clockwise from theta1 to theta2 (degrees)."""
    a0 = math.degrees(seg.start_angle_rad)
    sweep = math.degrees(seg.sweep_rad)
    if sweep >= 360.0:
        lo, hi = 0.0, 360.0
    elif seg.turn == "left":
        lo, hi = a0, a0 + sweep
    else:
        lo, hi = a0 - sweep, a0
    d = 2 * seg.radius_m
    return ArcPatch(seg.center_m, d, d, theta1=lo, theta2=hi, color=color, lw=1.6)
