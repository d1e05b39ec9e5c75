"""A run's plots as Plotly figure specs (plain dicts the page's script hands to ``Plotly.newPlot``).

- ``map_figure``: the plan view in the local frame (east, north metres, equal scales): SAM
  ranges and safe circles, radar rings, pop-up sites, planned paths with their turning points
  and loiter turns, re-planned paths, flown tracks (hover: time and place), targets, samples
  inside a true SAM range, the place of each failing check and the closest approach of the
  worst pair. Circles and paths are ``geometry``'s polylines, colours the ``palette``'s.
- ``vehicle_figure``: one vehicle's time series, the ``view.content.PLOTS`` stacked on one time
  axis (zoom one, all follow), each against the limit its check applies: the flight path's turn
  rate against its threshold (``checks.turn.turn_rate_series``), bank, speed against the card's
  band, altitude against its command, cross-track error against the limit of each sample
  (``checks.tracking.xtrack_limits_m``), clearance against 0.
- ``separation_figure``: the closest pair over time against the separation minimum.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..airframe import Airframe
from ..checks.separation import SeparationSeries, describe
from ..checks.tracking import xtrack_limits_m
from ..checks.turn import turn_rate_series
from ..encounters import Approach
from ..geometry import Arc, circle_points, path_points
from ..palette import (
    POPUP_RGB,
    RADAR_RGB,
    REPLAN_RGB,
    SAM_RANGE_RGB,
    SAM_SAFE_RGB,
    VIOLATION_RGB,
    Rgb,
    hex_rgb,
    tint,
)
from ..plan import MissionPlan
from ..planning.vehicles import steady_wind
from ..scenario.model import Scenario
from ..trace import FloatArray, Trace
from ..view.content import PLOTS, Extent, Replan
from .series import extremes, packed, polylines, stride

Figure = dict[str, Any]
TARGET_HEX = "#303030"  # the palette's target white does not show on a white page
LIMIT_HEX = hex_rgb(SAM_RANGE_RGB)
ROW_PX = 150  # height of one time-series row


@dataclass(frozen=True)
class Mark:
    """A failing check's place and time, as the map and the plots point it out."""

    row_id: str
    label: str
    vehicle: str | None
    t_s: float | None
    east_m: float | None
    north_m: float | None


def _line(x: Any, y: Any, name: str, rgb: Rgb | str, **kw: Any) -> dict[str, Any]:
    colour = rgb if isinstance(rgb, str) else hex_rgb(rgb)
    width = kw.pop("width", 1.5)
    dash = kw.pop("dash", "solid")
    return {
        "type": "scatter",
        "mode": "lines",
        "x": x,
        "y": y,
        "name": name,
        "line": {"color": colour, "width": width, "dash": dash},
        **kw,
    }


def _points(
    xy: Sequence[tuple[float, float]], name: str, rgb: Rgb | str, labels: Sequence[str], **kw: Any
) -> dict[str, Any]:
    colour = rgb if isinstance(rgb, str) else hex_rgb(rgb)
    return {
        "type": "scatter",
        "mode": kw.pop("mode", "markers+text"),
        "x": [p[0] for p in xy],
        "y": [p[1] for p in xy],
        "name": name,
        "text": list(labels),
        "textposition": "top center",
        "marker": {
            "color": colour,
            "size": kw.pop("size", 8),
            "symbol": kw.pop("symbol", "circle"),
        },
        "hovertemplate": "%{text}<br>(%{x:.0f}, %{y:.0f}) m<extra></extra>",
        **kw,
    }


def _zones(scenario: Scenario, sagitta_m: float) -> list[dict[str, Any]]:
    margin = scenario.planner.safety_margin
    out = []
    rings = (
        ("SAM ranges", SAM_RANGE_RGB, 2.0, [(s.position_m, s.range_m) for s in scenario.sams]),
        (
            "safe circles",
            SAM_SAFE_RGB,
            1.0,
            [(s.position_m, s.safe_radius_m(margin)) for s in scenario.sams],
        ),
        ("radar rings", RADAR_RGB, 1.0, [(r.position_m, r.range_m) for r in scenario.radars]),
        (
            "pop-up SAM ranges",
            POPUP_RGB,
            2.0,
            [(p.position_m, p.range_m) for p in scenario.popups],
        ),
    )
    for name, rgb, width, circles in rings:
        if not circles:
            continue
        x, y = polylines([circle_points(c, r, max_sagitta_m=sagitta_m) for c, r in circles])
        out.append(_line(x, y, name, rgb, width=width, hoverinfo="skip", legendgroup=name))
    sites = [(s.position_m, f"{s.id}: SAM, range {s.range_m:.0f} m") for s in scenario.sams]
    sites += [
        (p.position_m, f"{p.id}: pop-up SAM at t={p.t_s:.0f} s, range {p.range_m:.0f} m")
        for p in scenario.popups
    ]
    if sites:
        out.append(
            _points(
                [p for p, _ in sites],
                "SAM sites",
                SAM_RANGE_RGB,
                [t.split(":")[0] for _, t in sites],
                customdata=[t for _, t in sites],
                hovertemplate="%{customdata}<extra></extra>",
                size=6,
                legendgroup="SAM ranges",
                showlegend=False,
            )
        )
    if scenario.radars:
        out.append(
            _points(
                [r.position_m for r in scenario.radars],
                "radars",
                "#a08c00",
                [r.id for r in scenario.radars],
                size=6,
                symbol="diamond",
                legendgroup="radar rings",
                showlegend=False,
            )
        )
    if scenario.targets:
        out.append(
            _points(
                [t.position_m for t in scenario.targets],
                "targets",
                TARGET_HEX,
                [t.id for t in scenario.targets],
                symbol="x",
                size=9,
            )
        )
    return out


def _plans(
    plan: MissionPlan, colours: Mapping[str, Rgb], replans: Sequence[Replan], sagitta_m: float
) -> list[dict[str, Any]]:
    out = []
    for vp in plan.vehicles:
        vid, rgb = vp.vehicle_id, tint(colours[vp.vehicle_id])
        x, y = polylines([path_points(vp.segments, max_sagitta_m=sagitta_m)])
        label = (
            f"{vid} plan: {vp.length_m / 1000:.1f} km at {vp.speed_mps:.1f} m/s, "
            f"ETA {vp.eta_s:.0f} s"
        )
        out.append(
            _line(x, y, f"{vid} plan", rgb, width=1.0, dash="dash", legendgroup=vid,
                  showlegend=False, hovertemplate=f"{label}<extra></extra>")
        )  # fmt: skip
        if vp.waypoints_m:
            out.append(
                _points(
                    list(vp.waypoints_m),
                    f"{vid} turning points",
                    rgb,
                    [""] * len(vp.waypoints_m),
                    mode="markers",
                    size=4,
                    legendgroup=vid,
                    showlegend=False,
                    hovertemplate=f"{vid} turning point<br>(%{{x:.0f}}, %{{y:.0f}}) m"
                    "<extra></extra>",
                )
            )
        loiters = [s for s in vp.segments if isinstance(s, Arc) and s.sweep_rad >= math.tau - 1e-6]
        if loiters:
            turns = [s.sweep_rad / math.tau for s in loiters]
            out.append(
                _points(
                    [s.center_m for s in loiters],
                    f"{vid} loiter",
                    rgb,
                    [f"{vid} loiter" for _ in loiters],
                    mode="markers",
                    symbol="circle-open",
                    size=10,
                    legendgroup=vid,
                    showlegend=False,
                    customdata=[
                        f"{vid} loiter: {n:.1f} turns of {s.radius_m:.0f} m, +{vp.loiter_m:.0f} m "
                        "to meet the rendezvous"
                        for n, s in zip(turns, loiters, strict=True)
                    ],
                    hovertemplate="%{customdata}<extra></extra>",
                )
            )
    for rp in replans:
        x, y = polylines([path_points(rp.plan.segments, max_sagitta_m=sagitta_m)])
        rgb = tint(colours.get(rp.vehicle_id, REPLAN_RGB), 0.2)
        out.append(
            _line(x, y, f"{rp.vehicle_id} re-plan at t={rp.t_s:.0f} s", rgb, width=1.0,
                  dash="dot", legendgroup=rp.vehicle_id, showlegend=False,
                  hovertemplate=f"{rp.vehicle_id} re-planned at t={rp.t_s:.0f} s<extra></extra>")
        )  # fmt: skip
    return out


def _tracks(traces: Sequence[Trace], colours: Mapping[str, Rgb]) -> list[dict[str, Any]]:
    out = []
    for tr in traces:
        if tr.n_samples == 0:
            continue
        vid = tr.vehicle_id
        i = stride(tr.n_samples)
        out.append(
            _line(packed(tr.east_m[i]), packed(tr.north_m[i]), vid, colours[vid], width=2.0,
                  legendgroup=vid, customdata=packed(tr.t_s[i]),
                  hovertemplate=f"{vid} t=%{{customdata:.1f}} s<br>(%{{x:.0f}}, %{{y:.0f}}) m"
                  "<extra></extra>")
        )  # fmt: skip
        inside = np.flatnonzero(tr.sam_clearance_m < 0.0)
        if inside.size:
            j = inside[stride(inside.size, 2000)]
            out.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "x": packed(tr.east_m[j]),
                    "y": packed(tr.north_m[j]),
                    "name": f"{vid} inside a SAM range",
                    "marker": {"color": hex_rgb(VIOLATION_RGB), "size": 4},
                    "legendgroup": vid,
                    "showlegend": False,
                    "hovertemplate": f"{vid} inside a SAM range<extra></extra>",
                }
            )
    return out


def map_figure(
    scenario: Scenario,
    plan: MissionPlan,
    traces: Sequence[Trace],
    *,
    colours: Mapping[str, Rgb],
    extent: Extent,
    marks: Sequence[Mark],
    closest: Approach | None,
    replans: Sequence[Replan] = (),
) -> Figure:
    """The plan view (see the module docstring), north up, equal scales."""
    sagitta_m = max(extent.size_m / 4000.0, 0.5)  # a tenth of a pixel on a 400-pixel map
    data = _zones(scenario, sagitta_m) + _plans(plan, colours, replans, sagitta_m)
    data += _tracks(traces, colours)
    if closest is not None:
        ends = [closest.a_m, closest.b_m]
        data.append(
            _points(ends, "closest approach", "#555555",
                    [closest.a, closest.b], mode="lines+markers",
                    customdata=[f"closest approach: {describe(closest)}"] * 2,
                    hovertemplate="%{customdata}<extra></extra>")
        )  # fmt: skip
    placed = [m for m in marks if m.east_m is not None and m.north_m is not None]
    if placed:
        data.append(
            _points(
                [(m.east_m, m.north_m) for m in placed],  # type: ignore[misc]  # filtered above
                "failing checks",
                VIOLATION_RGB,
                [""] * len(placed),
                mode="markers",
                size=13,
                symbol="x-thin-open",
                customdata=[m.label for m in placed],
                hovertemplate="%{customdata}<extra></extra>",
            )
        )
    pad = 0.05 * extent.size_m
    layout = {
        "height": 720,
        "margin": {"l": 60, "r": 10, "t": 10, "b": 45},
        "xaxis": {
            "title": {"text": "east (m)"},
            "range": [extent.east_min - pad, extent.east_max + pad],
            "zeroline": False,
            "constrain": "domain",  # equal scales by narrowing the plot, never cutting the field
        },
        "yaxis": {
            "title": {"text": "north (m)"},
            "range": [extent.north_min - pad, extent.north_max + pad],
            "scaleanchor": "x",
            "scaleratio": 1,
            "zeroline": False,
            "constrain": "domain",
        },
        "legend": {"orientation": "h", "y": -0.12},
        "hovermode": "closest",
        "dragmode": "zoom",
    }
    return {"data": data, "layout": layout}


# --- time series --------------------------------------------------------------------------


def _deg(x: FloatArray) -> FloatArray:
    return np.degrees(x)


Series = tuple[str, "FloatArray | float", str]  # name, column (or a constant), style


def _rows(
    tr: Trace,
    scenario: Scenario,
    plan: MissionPlan,
    af: Airframe | None,
    limits: Mapping[str, float],
) -> dict[str, list[Series]]:
    """Per plot key: its series as (name, column or constant, style); styles "main", "cmd",
    "alt", "limit" and "step" (a limit that changes at a few samples: drawn as steps)."""
    turn: list[Series]
    vehicle = next((v for v in scenario.vehicles if v.id == tr.vehicle_id), None)
    if af is not None and vehicle is not None:
        s = turn_rate_series(tr, vehicle, af, wind=steady_wind(scenario))
        turn = [
            (f"flight-path turn rate over {s.window_s:g} s (deg/s)", _deg(s.path_rps), "main"),
            ("limit + tolerance (deg/s)", _deg(s.threshold_rps), "limit"),
            ("ground-track turn rate (deg/s)", np.abs(_deg(tr.turn_rate_rps)), "alt"),
        ]
    else:
        turn = [("ground-track turn rate (deg/s)", _deg(tr.turn_rate_rps), "main")]
    rows: dict[str, list[Series]] = {
        "turn_rate": turn,
        "bank": [("bank (deg)", _deg(tr.bank_rad), "main"),
                 ("bank command (deg)", _deg(tr.cmd_bank_rad), "cmd")],
        "airspeed": [("true airspeed (m/s)", tr.airspeed_mps, "main"),
                     ("airspeed command (m/s)", tr.cmd_airspeed_mps, "cmd"),
                     ("groundspeed (m/s)", tr.groundspeed_mps, "alt")],
        "altitude": [("altitude (m)", tr.alt_m, "main"),
                     ("altitude command (m)", tr.cmd_alt_m, "cmd")],
        "xtrack": [("cross-track error (m)", tr.xtrack_m, "main")],
        "clearance": [("clearance to nearest SAM range (m)", tr.sam_clearance_m, "main"),
                      ("clearance to nearest safe circle (m)", tr.safe_clearance_m, "alt"),
                      ("SAM range edge (m)", 0.0, "limit")],
    }  # fmt: skip
    if "bank" in limits:
        b = limits["bank"]
        rows["bank"] += [("+limit (deg)", b, "limit"), ("−limit", -b, "limit")]
    if af is not None:
        rows["airspeed"] += [
            ("card's lowest speed (m/s)", af.min_speed_mps, "limit"),
            ("card's top speed (m/s)", af.max_speed_mps, "limit"),
        ]
        flown = any(vp.vehicle_id == tr.vehicle_id for vp in plan.vehicles)
        if flown and np.isfinite(tr.xtrack_m).any():
            lim = xtrack_limits_m(tr, plan, af, follow_arcs=scenario.sim.follow == "arcs")
            rows["xtrack"] += [("+limit (m)", lim, "step"), ("−limit", -lim, "step")]
    return rows


_SHORT = {
    "turn_rate": "turn °/s",
    "bank": "bank °",
    "airspeed": "speed m/s",
    "altitude": "altitude m",
    "xtrack": "x-track m",
    "clearance": "clearance m",
}
_TITLE = {"turn_rate": "flight-path turn rate (deg/s), as the check judges it; limit + tolerance"}


def _drawn(t: FloatArray, series: Sequence[Series]) -> list[tuple[str, Any, Any, str]]:
    """Each series as (name, x, y, style): sampled ones at the plot's extremes, constants as
    two points, steps at their changes only."""
    sampled = [c for _, c, style in series if style != "step" and not isinstance(c, float)]
    idx = extremes(sampled)
    shared = packed(t[idx])
    ends = [float(t[0]), float(t[-1])]
    out: list[tuple[str, Any, Any, str]] = []
    for name, col, style in series:
        if isinstance(col, float):
            out.append((name, ends, [col, col], style))
        elif style == "step":
            at = np.flatnonzero(np.r_[True, np.diff(col) != 0.0, True][:-1])
            at = np.append(at, col.shape[0] - 1)
            out.append((name, packed(t[at]), packed(col[at]), style))
        else:
            out.append((name, shared, packed(col[idx]), style))
    return out


def vehicle_figure(
    tr: Trace,
    scenario: Scenario,
    plan: MissionPlan,
    *,
    colour: Rgb,
    airframe: Airframe | None,
    limits: Mapping[str, float],
) -> Figure:
    """One vehicle's stacked time series on one time axis (see the module docstring)."""
    rows = _rows(tr, scenario, plan, airframe, limits)
    styles = {
        "main": {"color": hex_rgb(colour), "width": 1.5, "dash": "solid"},
        "cmd": {"color": hex_rgb(tint(colour, 0.55)), "width": 1.0, "dash": "dash"},
        "alt": {"color": hex_rgb(tint(colour, 0.7)), "width": 1.0, "dash": "solid"},
        "limit": {"color": LIMIT_HEX, "width": 1.0, "dash": "dot"},
        "step": {"color": LIMIT_HEX, "width": 1.0, "dash": "dot"},
    }
    n_rows = len(PLOTS)
    gap = 0.035
    data: list[dict[str, Any]] = []
    layout: dict[str, Any] = {
        "height": ROW_PX * n_rows + 70,
        "margin": {"l": 70, "r": 10, "t": 20, "b": 45},
        "showlegend": False,
        "hovermode": "x unified",
        "annotations": [],
        "shapes": [],
    }
    t_end = float(tr.t_s[-1]) if tr.n_samples else 1.0
    for k, plot in enumerate(PLOTS, start=1):
        axis = "" if k == 1 else str(k)
        for name, x, y, style in _drawn(tr.t_s, rows[plot.key]):
            data.append(
                {
                    "type": "scatter",
                    "mode": "lines",
                    "x": x,
                    "y": y,
                    "name": name,
                    "xaxis": "x",
                    "yaxis": f"y{axis}",
                    "line": {**styles[style], **({"shape": "hv"} if style == "step" else {})},
                    "hovertemplate": "%{y:.4g}",
                }
            )
        top = 1.0 - (k - 1) / n_rows
        layout[f"yaxis{axis}"] = {
            "domain": [top - 1.0 / n_rows + gap, top - gap / 2],
            "title": {"text": _SHORT[plot.key], "font": {"size": 11}},
            "zeroline": False,
        }
        layout["annotations"].append(
            {
                "text": _TITLE.get(plot.key, plot.title),
                "xref": "paper",
                "yref": "paper",
                "x": 0,
                "y": top - gap / 2,
                "xanchor": "left",
                "yanchor": "bottom",
                "showarrow": False,
                "font": {"size": 11, "color": "#444"},
            }
        )
    layout["xaxis"] = {
        "anchor": f"y{n_rows}",
        "title": {"text": "t (s)"},
        "range": [0.0, t_end],
        "showspikes": True,
        "spikemode": "across",
        "spikethickness": 1,
    }
    return {"data": data, "layout": layout}


def separation_figure(series: SeparationSeries, closest: Approach | None) -> Figure:
    """The closest horizontal distance per period of flight against the separation minimum."""
    t = series.t_s
    near, anyp = series.near.horizontal_m, series.any.horizontal_m
    idx = extremes([np.where(np.isfinite(near), near, np.nan), anyp])
    data = [
        _line(packed(t[idx]), packed(near[idx]),
              f"closest pair within {series.min_vertical_separation_m:g} m vertically (m)",
              VIOLATION_RGB, hovertemplate="%{y:.0f} m"),
        _line(packed(t[idx]), packed(anyp[idx]), "closest pair at any altitude (m)", "#888888",
              width=1.0, hovertemplate="%{y:.0f} m"),
        _line([float(t[0]) if t.size else 0.0, float(t[-1]) if t.size else 1.0],
              [series.min_separation_m] * 2, "separation minimum (m)", LIMIT_HEX, width=1.0,
              dash="dot", hovertemplate="%{y:.0f} m"),
    ]  # fmt: skip
    if closest is not None:
        data.append(
            {
                "type": "scatter",
                "mode": "markers",
                "x": [closest.t_s],
                "y": [closest.horizontal_m],
                "name": "closest approach",
                "marker": {"color": "#555555", "size": 9, "symbol": "x"},
                "hovertemplate": f"{describe(closest)}<extra></extra>",
            }
        )
    layout = {
        "height": 300,
        "margin": {"l": 70, "r": 10, "t": 10, "b": 45},
        "xaxis": {"title": {"text": "t (s)"}},
        "yaxis": {"title": {"text": "separation m"}, "type": "log"},
        "legend": {"orientation": "h", "y": -0.3},
        "hovermode": "x unified",
    }
    return {"data": data, "layout": layout}
