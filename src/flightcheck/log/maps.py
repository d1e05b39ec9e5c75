"""The run log's static maps: zones and plans as Foxglove ``GeoJSON`` and 3-D ``SceneUpdate``.

Logged once at t = 0 by the writer: SAM ranges (filled), safe circles, pop-up sites, radar
rings and targets on ``/scenario/zones`` (+ ``/scene``), each vehicle's plan and turning-step
waypoints on ``/<vehicle>/plan`` (+ ``/scene``). Circles and arcs are the shared polylines of
``geometry`` (no chord further than ``MAP_SAGITTA_M`` off), colours the shared ``palette``,
latitude and longitude the one ``frame.LocalFrame``.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from foxglove import messages as fm

from ..frame import LocalFrame
from ..geometry import Vec2, circle_points, path_points
from ..palette import POPUP_RGB, RADAR_RGB, SAM_RANGE_RGB, SAM_SAFE_RGB, Rgb, hex_rgb, unit_rgb
from ..plan import VehiclePlan
from ..scenario.model import Scenario

MAP_SAGITTA_M = 2.0  # circles and arcs on the log's maps: no chord further than this off


def _ring(center_m: Vec2, radius_m: float) -> np.ndarray:
    return circle_points(center_m, radius_m, max_sagitta_m=MAP_SAGITTA_M)


def _feature(geom_type: str, coords: Any, **props: Any) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": geom_type, "coordinates": coords},
        "properties": props,
    }


def zones_geojson(scenario: Scenario, frame: LocalFrame) -> str:
    """Every SAM range, safe circle, pop-up site, radar ring and target as a FeatureCollection."""
    ll = frame.lon_lat_list
    feats = []
    margin = scenario.planner.safety_margin
    for s in scenario.sams:
        feats.append(
            _feature("Polygon", [ll(_ring(s.position_m, s.range_m))],
                     name=s.id, kind="sam", range_m=s.range_m, color=hex_rgb(SAM_RANGE_RGB))
        )  # fmt: skip
        feats.append(
            _feature("LineString", ll(_ring(s.position_m, s.safe_radius_m(margin))),
                     name=f"{s.id} safe", kind="safe", color=hex_rgb(SAM_SAFE_RGB))
        )  # fmt: skip
    for p in scenario.popups:
        feats.append(
            _feature("Polygon", [ll(_ring(p.position_m, p.range_m))],
                     name=p.id, kind="popup", appears_s=p.t_s, color=hex_rgb(POPUP_RGB))
        )  # fmt: skip
    for r in scenario.radars:
        feats.append(
            _feature("LineString", ll(_ring(r.position_m, r.range_m)),
                     name=r.id, kind="radar", color=hex_rgb(RADAR_RGB))
        )  # fmt: skip
    for t in scenario.targets:
        feats.append(_feature("Point", ll([t.position_m])[0], name=t.id, kind="target"))
    return json.dumps({"type": "FeatureCollection", "features": feats})


def _color(rgb: Rgb, a: float = 1.0) -> fm.Color:
    r, g, b = unit_rgb(rgb)
    return fm.Color(r=r, g=g, b=b, a=a)


def _line(pts: np.ndarray, z: float, color: fm.Color, thickness: float = 3.0) -> fm.LinePrimitive:
    return fm.LinePrimitive(
        type=fm.LinePrimitiveLineType.LineStrip,
        thickness=thickness,
        scale_invariant=True,
        points=[fm.Point3(x=float(x), y=float(y), z=z) for x, y in pts],
        color=color,
    )


def zones_scene(scenario: Scenario, ts: fm.Timestamp) -> fm.SceneUpdate:
    """SAM and pop-up ranges as translucent cylinders, safe circles and radar rings as lines."""
    ents = []
    margin = scenario.planner.safety_margin
    h = max((v.altitude_m for v in scenario.vehicles), default=1000.0) * 1.5
    sites = [(s.id, s.position_m, s.range_m, SAM_RANGE_RGB) for s in scenario.sams]
    sites += [(p.id, p.position_m, p.range_m, POPUP_RGB) for p in scenario.popups]
    for sid, pos, rng, col in sites:
        pose = fm.Pose(
            position=fm.Vector3(x=pos[0], y=pos[1], z=h / 2), orientation=fm.Quaternion(w=1.0)
        )
        cyl = fm.CylinderPrimitive(
            pose=pose,
            size=fm.Vector3(x=2 * rng, y=2 * rng, z=h),
            bottom_scale=1.0,
            top_scale=1.0,
            color=_color(col, 0.25),
        )
        ents.append(fm.SceneEntity(timestamp=ts, frame_id="local", id=sid, cylinders=[cyl]))
    for s in scenario.sams:
        ring = _ring(s.position_m, s.safe_radius_m(margin))
        ents.append(
            fm.SceneEntity(timestamp=ts, frame_id="local", id=f"{s.id}/safe",
                           lines=[_line(ring, 0.0, _color(SAM_SAFE_RGB))])
        )  # fmt: skip
    for r in scenario.radars:
        ring = _ring(r.position_m, r.range_m)
        ents.append(
            fm.SceneEntity(timestamp=ts, frame_id="local", id=r.id,
                           lines=[_line(ring, 0.0, _color(RADAR_RGB))])
        )  # fmt: skip
    return fm.SceneUpdate(entities=ents)


def plan_geojson(vp: VehiclePlan, frame: LocalFrame) -> str:
    """One vehicle's planned path and turning-step waypoints as a FeatureCollection."""
    ll = frame.lon_lat_list
    pts = path_points(vp.segments, max_sagitta_m=MAP_SAGITTA_M)
    gj = {
        "type": "FeatureCollection",
        "features": [
            _feature("LineString", ll(pts), name=vp.vehicle_id, kind="plan",
                     eta_s=vp.eta_s, length_m=vp.length_m),
            _feature("MultiPoint", ll(vp.waypoints_m), name=f"{vp.vehicle_id} waypoints",
                     kind="waypoints"),
        ],
    }  # fmt: skip
    return json.dumps(gj)


def plan_scene(vp: VehiclePlan, alt_m: float, rgb: Rgb, ts: fm.Timestamp) -> fm.SceneUpdate:
    """One vehicle's planned path at its altitude in the 3-D panel, in its colour."""
    pts = path_points(vp.segments, max_sagitta_m=MAP_SAGITTA_M)
    ent = fm.SceneEntity(
        timestamp=ts,
        frame_id="local",
        id=f"{vp.vehicle_id}/plan",
        lines=[_line(pts, alt_m, _color(rgb))],
    )
    return fm.SceneUpdate(entities=[ent])
