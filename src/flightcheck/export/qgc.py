"""QGroundControl's files of a ``VehicleMission``: the ``.plan`` JSON and the ``QGC WPL 110`` text.

``plan_document`` is QGroundControl's Plan File Format (developer guide, "Plan File Format"):
``fileType "Plan"``, ``version 1``; ``mission`` version 2 with ``firmwareType`` (3 ArduPilot, 12
PX4), ``vehicleType`` 1 (fixed wing), ``cruiseSpeed`` the planned airspeed,
``plannedHomePosition`` the start (latitude, longitude, AMSL altitude),
``globalPlanAltitudeMode`` 1 (relative to home) and one ``SimpleItem`` per mission item
(``AltitudeMode`` 1 on positions, ``params`` param1..4, latitude, longitude, altitude; NaN as
null, as QGroundControl writes it); ``geoFence`` (version 2) with one exclusion circle
(version 1) per SAM site, radius its safe circle; ``rallyPoints`` (version 2) empty.

``wpl_text`` is the older plain-text mission (mavlink.io "File Formats"): the line ``QGC WPL
110``, then one tab-separated line per item — index, current, frame, command, param1..4, x, y, z,
autocontinue — with home as item 0 (frame 0, AMSL), as QGroundControl and pymavlink's
``mavwp.MAVWPLoader`` read it.
"""

from __future__ import annotations

import math
from typing import Any

from ..scenario.model import Scenario
from .mission import (
    MAV_AUTOPILOT,
    MAV_FRAME_GLOBAL,
    MAV_FRAME_MISSION,
    MAV_TYPE_FIXED_WING,
    MissionItem,
    VehicleMission,
)

PLAN_GROUND_STATION = "flightcheck"
ALTITUDE_MODE_RELATIVE = 1  # QGroundControl's AltMode: relative to home


def _json_num(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _simple_item(item: MissionItem, jump_id: int) -> dict[str, Any]:
    d: dict[str, Any] = {}
    if item.frame != MAV_FRAME_MISSION:  # a position: QGroundControl's altitude keys
        d["AMSLAltAboveTerrain"] = None
        d["Altitude"] = item.alt_m
        d["AltitudeMode"] = ALTITUDE_MODE_RELATIVE
    d.update(
        {
            "autoContinue": True,
            "command": item.command,
            "doJumpId": jump_id,
            "frame": item.frame,
            "params": [_json_num(x) for x in item.params],
            "type": "SimpleItem",
        }
    )
    return d


def plan_document(mission: VehicleMission, scenario: Scenario) -> dict[str, Any]:
    """The ``.plan`` JSON document of one vehicle's mission (keys as QGroundControl writes)."""

    frame = scenario.origin.local_frame()
    margin = scenario.planner.safety_margin
    circles = []
    for sam in scenario.sams:
        lat, lon = (float(x) for x in frame.lat_lon([sam.position_m])[0])
        circles.append(
            {
                "circle": {"center": [lat, lon], "radius": sam.safe_radius_m(margin)},
                "inclusion": False,
                "version": 1,
            }
        )
    return {
        "fileType": "Plan",
        "geoFence": {"circles": circles, "polygons": [], "version": 2},
        "groundStation": PLAN_GROUND_STATION,
        "mission": {
            "cruiseSpeed": mission.cruise_mps,
            "firmwareType": MAV_AUTOPILOT[mission.firmware],
            "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
            "hoverSpeed": 5,
            "items": [_simple_item(it, i) for i, it in enumerate(mission.items, start=1)],
            "plannedHomePosition": [
                mission.home_lat_deg,
                mission.home_lon_deg,
                mission.home_amsl_m,
            ],
            "vehicleType": MAV_TYPE_FIXED_WING,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


def _wpl_line(index: int, current: int, item: MissionItem) -> str:
    fields = [str(index), str(current), str(item.frame), str(item.command)]
    fields += [repr(float(x)) for x in item.params]  # shortest exact decimal (nan for unset)
    fields.append("1")  # autocontinue
    return "\t".join(fields)


def wpl_text(mission: VehicleMission) -> str:
    """The ``QGC WPL 110`` text of one vehicle's mission (home first, as item 0)."""
    home = MissionItem(16, MAV_FRAME_GLOBAL, 0.0, 0.0, 0.0, 0.0, mission.home_lat_deg,
                       mission.home_lon_deg, mission.home_amsl_m)  # fmt: skip
    lines = ["QGC WPL 110", _wpl_line(0, 1, home)]
    lines += [_wpl_line(i, 0, it) for i, it in enumerate(mission.items, start=1)]
    return "\n".join(lines) + "\n"
