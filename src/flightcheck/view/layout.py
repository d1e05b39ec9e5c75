"""Layout of a run's Rerun recording: the plots, the drawing order, the extent and the blueprint.

The blueprint puts the local map (north up) and the geographic map left, per-vehicle plots and
the text log right, all on ``sim_time``. Circles and arcs are drawn as ``geometry``'s polylines
(chords within ``geometry.MAX_SAGITTA_M`` of the true circle: well under a pixel at any
sensible zoom), in the shared ``palette``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import rerun as rr
import rerun.blueprint as rrb

from ..geometry import Vec2, path_points
from ..plan import MissionPlan
from ..scenario.model import Scenario
from ..trace import Trace

TIMELINE = "sim_time"

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Plot:
    """One time-series plot per vehicle: its key, its title and the series it shows."""

    key: str
    title: str
    series: tuple[str, ...]


# In this order the columns of ``series/<id>/samples``; limit lines are ``limits/<key>``.
PLOTS: tuple[Plot, ...] = (
    Plot(
        "turn_rate",
        "turn rate (deg/s): ground track, heading; ±limit",
        ("ground-track turn rate (deg/s)", "heading rate (deg/s)"),
    ),
    Plot("bank", "bank (deg): flown, command; ±limit", ("bank (deg)", "bank command (deg)")),
    Plot(
        "airspeed",
        "speed (m/s): true airspeed, command, groundspeed",
        ("true airspeed (m/s)", "airspeed command (m/s)", "groundspeed (m/s)"),
    ),
    Plot("altitude", "altitude (m): flown, command", ("altitude (m)", "altitude command (m)")),
    Plot("xtrack", "cross-track error (m, + right of track)", ("cross-track error (m)",)),
    Plot(
        "clearance",
        "clearance (m): to SAM range, to safe circle; 0",
        ("clearance to nearest SAM range (m)", "clearance to nearest safe circle (m)"),
    ),
)

# 2-D draw order: zones, then tracks, then the thinner plans on top (a deviation shows as the
# plan's light line leaving the middle of the track), then markers.
ORDER_ZONE, ORDER_TRACK, ORDER_PLAN, ORDER_MARK = 10.0, 20.0, 30.0, 40.0


@dataclass(frozen=True)
class Extent:
    """The east/north box that holds every zone, plan and track."""

    east_min: float
    east_max: float
    north_min: float
    north_max: float

    @property
    def size_m(self) -> float:
        return max(self.east_max - self.east_min, self.north_max - self.north_min, 1.0)


def extent_of(scenario: Scenario, plan: MissionPlan, traces: Sequence[Trace]) -> Extent:
    es: list[float] = []
    ns: list[float] = []

    def add_circle(c: Vec2, r: float) -> None:
        es.extend((c[0] - r, c[0] + r))
        ns.extend((c[1] - r, c[1] + r))

    for s in scenario.sams:
        add_circle(s.position_m, s.safe_radius_m(scenario.planner.safety_margin))
    for p in scenario.popups:
        add_circle(p.position_m, p.sam.safe_radius_m(scenario.planner.safety_margin))
    for t in scenario.targets:
        add_circle(t.position_m, 0.0)
    for v in scenario.vehicles:
        add_circle(v.position_m, 0.0)
    for vp in plan.vehicles:
        pts = path_points(vp.segments)
        if len(pts):
            es.extend((float(pts[:, 0].min()), float(pts[:, 0].max())))
            ns.extend((float(pts[:, 1].min()), float(pts[:, 1].max())))
    for tr in traces:
        if tr.n_samples:
            es.extend((float(np.nanmin(tr.east_m)), float(np.nanmax(tr.east_m))))
            ns.extend((float(np.nanmin(tr.north_m)), float(np.nanmax(tr.north_m))))
    if not es:
        return Extent(-1000.0, 1000.0, -1000.0, 1000.0)
    return Extent(min(es), max(es), min(ns), max(ns))


def map_zoom(extent: Extent, lat_deg: float, view_px: float = 420.0) -> float:
    """Web-Mercator zoom level at which ``extent`` spans about ``view_px`` points."""
    m_per_px_z0 = 40_075_016.686 * math.cos(math.radians(lat_deg)) / 256.0
    return float(np.clip(math.log2(m_per_px_z0 * view_px / (1.1 * extent.size_m)), 1.0, 18.0))


def make_blueprint(
    vehicle_ids: Sequence[str],
    extent: Extent,
    *,
    lat_deg: float = 0.0,
    t_end_s: float = 0.0,
    separation: bool = False,
) -> rrb.Blueprint:
    """The review layout: local map and geographic map left, plots and text log right (with
    ``separation``, a first tab for the mission: the separation between vehicles)."""
    pad = 0.05 * extent.size_m
    # Visual bounds are in the view's space, where y = −north (see the module docstring).
    bounds = rrb.VisualBounds2D(
        x_range=[extent.east_min - pad, extent.east_max + pad],
        y_range=[-extent.north_max - pad, -extent.north_min + pad],
    )
    local = rrb.Spatial2DView(
        name="Local map (north up, metres)", origin="map", visual_bounds=bounds
    )
    geo = rrb.MapView(name="Geographic map", origin="geo", zoom=map_zoom(extent, lat_deg))
    # Plots show the whole flight, not a window around the time cursor.
    whole_flight = rrb.TimeAxis(
        view_range=rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
            end=rrb.TimeRangeBoundary.absolute(seconds=max(t_end_s, 1.0)),
        )
    )
    tabs: list[rrb.Container | rrb.View] = [
        rrb.Grid(
            *[
                rrb.TimeSeriesView(
                    name=f"{vid}: {plot.title}",
                    origin=f"/series/{vid}",
                    contents=["$origin/samples", f"$origin/limits/{plot.key}"],
                    overrides={
                        f"/series/{vid}/samples": rrb.Visualizer(
                            "SeriesLines",
                            overrides=rr.SeriesLines.from_fields(
                                visible_series=[p is plot for p in PLOTS for _ in p.series]
                            ).as_component_batches(),
                        )
                    },
                    plot_legend=rrb.PlotLegend(visible=False),
                    axis_x=whole_flight,
                )
                for plot in PLOTS
            ],
            grid_columns=2,
            name=vid,
        )
        for vid in vehicle_ids
    ]
    if separation:
        tabs.insert(
            0,
            rrb.TimeSeriesView(
                name="mission: separation (m): closest pair within the vertical minimum, any "
                "pair; limit",
                origin="/series/mission",
                contents=["$origin/separation", "$origin/limits/separation"],
                plot_legend=rrb.PlotLegend(visible=True),
                axis_x=whole_flight,
            ),
        )
    right: list[rrb.Container | rrb.View] = []
    if tabs:
        right.append(rrb.Tabs(*tabs, name="Time series"))
    right.append(rrb.TextLogView(name="Events and checks", origin="log"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(local, geo, row_shares=[3, 2]),
            rrb.Vertical(*right, row_shares=[3, 1][: len(right)] if tabs else None),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE, play_state="paused"),
        auto_views=False,
    )
