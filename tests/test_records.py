"""The shared records: segment geometry and the plan JSON round trip."""

import math

from flightcheck.geometry import Arc, Line
from flightcheck.plan import MissionPlan, VehiclePlan, plan_from_dict, plan_to_dict


def test_arc_endpoints_and_course() -> None:
    arc = Arc(
        center_m=(0.0, 0.0), radius_m=100.0, start_angle_rad=0.0, sweep_rad=math.pi / 2, turn="left"
    )
    assert arc.start_m == (100.0, 0.0)
    assert math.isclose(arc.end_m[0], 0.0, abs_tol=1e-9) and math.isclose(arc.end_m[1], 100.0)
    # leaving (100, 0) counter-clockwise the vehicle flies due north: course 0
    assert math.isclose(arc.course_at(0.0), 0.0, abs_tol=1e-12) or math.isclose(
        arc.course_at(0.0), 2 * math.pi
    )
    assert math.isclose(arc.length_m, 50.0 * math.pi)


def test_line_course_is_clockwise_from_north() -> None:
    assert math.isclose(Line((0.0, 0.0), (1.0, 0.0)).course_rad, math.pi / 2)
    assert math.isclose(Line((0.0, 0.0), (0.0, -1.0)).course_rad, math.pi)


def test_plan_json_round_trip() -> None:
    segs = (
        Line((0.0, 0.0), (100.0, 0.0)),
        Arc(
            center_m=(100.0, 50.0),
            radius_m=50.0,
            start_angle_rad=-math.pi / 2,
            sweep_rad=math.pi,
            turn="left",
        ),
    )
    vp = VehiclePlan(
        "uav1",
        "t1",
        segs,
        ((0.0, 0.0), (100.0, 100.0)),
        threat=1.5,
        cost=2.0,
        speed_mps=55.0,
        eta_s=10.0,
    )
    plan = MissionPlan("s", (vp,), rendezvous_time_s=None)
    back = plan_from_dict(plan_to_dict(plan))
    assert back == plan
