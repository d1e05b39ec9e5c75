"""Layout of a run's Rerun recording: the plots, the drawing order, the extent and the blueprint.

The blueprint puts the local map (north up) and the geographic map left, per-vehicle plots and
the text log right, all on ``sim_time``. Circles and arcs are drawn as ``geometry``'s polylines
(chords within ``geometry.MAX_SAGITTA_M`` of the true circle: well under a pixel at any
sensible zoom), in the shared ``palette``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import rerun as rr
import rerun.blueprint as rrb

from .content import PLOTS, Extent

TIMELINE = "sim_time"

FloatArray = npt.NDArray[np.float64]


# 2-D draw order: zones, then tracks, then the thinner plans on top (a deviation shows as the
# plan's light line leaving the middle of the track), then markers.
ORDER_ZONE, ORDER_TRACK, ORDER_PLAN, ORDER_MARK = 10.0, 20.0, 30.0, 40.0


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
