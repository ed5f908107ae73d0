"""The one REST boundary (app.convert): REST dicts in mm/deg/s become SI trajectory values
and limits and back, and a bad field is refused naming it as the client spelt it (robot's
errors name SI fields; the boundary writes them again in the REST names and units)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.convert import (
    from_request,
    leg_from_rest,
    leg_to_rest,
    limits_from_request,
    limits_to_rest,
    posture_note,
    rest_error,
    to_request,
)
from robot.devices import get_device
from robot.errors import InputError
from robot.plans.freeform import make_freeform
from robot.plans.trajectory import (
    CircleTrajectory,
    LineTrajectory,
    Samples,
    Trajectory,
    time_scaled,
)
from robot.validation import make_limits

WAY = np.array([[0.45, -0.5], [0.5, -0.42], [0.58, -0.45], [0.62, -0.38], [0.55, -0.33]])

REQUESTS = [
    {"kind": "circle", "center_mm": [650, 60], "radius_mm": 100, "period_s": 4},
    {"kind": "circle", "center_mm": [650, 60], "radius_mm": 100, "period_s": 4, "cycles": 2,
     "start_angle_deg": 180, "direction": "cw", "ramp_s": 0},
    {"kind": "line", "start_mm": [400, -500], "end_mm": [550, -300], "duration_s": 6},
    {"kind": "freeform", "waypoints_mm": (WAY * 1e3).tolist(), "duration_s": 5},
    {"kind": "freeform", "waypoints_mm": (WAY * 1e3).tolist(), "duration_s": 5,
     "closed": True, "cycles": 2},
    {"kind": "samples", "t_s": [0, 0.1, 0.2], "points_mm": [[400, -400], [401, -400],
                                                            [403, -399]]},
]


@pytest.mark.parametrize("req", REQUESTS, ids=lambda r: r["kind"])
def test_a_request_in_mm_becomes_si_and_round_trips(req):
    traj = from_request(req)
    assert isinstance(traj, Trajectory)
    assert traj.kind == req["kind"]
    again = from_request(to_request(traj))
    a, b = traj.sample(50), again.sample(50)
    assert isinstance(a, Samples)
    for x, y in zip((a.t_s, a.p_m, a.v_m_s, a.a_m_s2), (b.t_s, b.p_m, b.v_m_s, b.a_m_s2),
                    strict=True):
        assert_allclose(x, y, atol=1e-12)
    assert a.t_s[-1] - a.t_s[0] == pytest.approx(traj.total_duration_s)


def test_units_are_converted_once_at_the_boundary():
    c = from_request(REQUESTS[1])
    assert c.center_m == pytest.approx((0.65, 0.06)) and c.radius_m == pytest.approx(0.1)
    assert c.start_angle_rad == pytest.approx(math.pi) and c.direction == -1
    assert_allclose(c.evaluate([0.0])[0], [[0.55, 0.06]], atol=1e-15)
    assert from_request(dict(REQUESTS[0], cycles=None)).cycles == 1  # None means absent


@pytest.mark.parametrize(
    "req, field, needle",
    [
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": -5, "period_s": 4},
         "trajectory.radius_mm", "0 < radius_mm <= 2000 mm"),
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": 0, "period_s": 4},
         "trajectory.radius_mm", "0 < radius_mm"),
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": math.nan, "period_s": 4},
         "trajectory.radius_mm", "finite"),
        ({"kind": "circle", "center_mm": [650], "radius_mm": 50, "period_s": 4},
         "trajectory.center_mm", "[x, y]"),
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": 50, "period_s": 0},
         "trajectory.period_s", "0.1 <= period_s"),
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": 50, "period_s": 4,
          "cycles": 1.5}, "trajectory.cycles", "integer"),
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": 50, "period_s": 4,
          "cycles": 0}, "trajectory.cycles", "1..1000"),
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": 50, "period_s": 4,
          "ramp_s": 5}, "trajectory.ramp_s", "ramp_s <= 4"),
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": 50, "period_s": 4,
          "direction": "up"}, "trajectory.direction", "'ccw' or 'cw'"),
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": 50}, "trajectory.period_s",
         "required"),
        ({"kind": "circle", "center_mm": [650, 60], "radius_mm": 50, "period_s": 4,
          "cylces": 2}, "trajectory.cylces", "cycles"),
        ({"kind": "line", "start_mm": [400, -500], "end_mm": [400, -500], "duration_s": 6},
         "trajectory.end_mm", "from start_mm"),
        ({"kind": "line", "start_mm": [400, -500], "end_mm": [450, -500], "duration_s": -6},
         "trajectory.duration_s", "0.1 <= duration_s"),
        ({"kind": "freeform", "waypoints_mm": [[400, -500]], "duration_s": 6},
         "trajectory.waypoints_mm", "2.."),
        ({"kind": "freeform", "waypoints_mm": [[400, -500], [400, -500]], "duration_s": 6},
         "trajectory.waypoints_mm[1]", "repeats"),
        ({"kind": "freeform", "waypoints_mm": [[400, -500], [410, -500]], "duration_s": 6,
          "closed": True}, "trajectory.waypoints_mm", "3.."),
        ({"kind": "freeform", "waypoints_mm": "abc", "duration_s": 6},
         "trajectory.waypoints_mm", "pairs"),
        ({"kind": "samples", "t_s": [0, 0.1, 0.1], "points_mm": [[0, 0], [1, 0], [2, 0]]},
         "trajectory.t_s[2]", "strictly increasing"),
        ({"kind": "spiral"}, "trajectory.kind", "'circle'"),
        ({}, "trajectory.kind", "'circle'"),
    ],
)
def test_bad_requests_raise_input_error_naming_the_field_and_range(req, field, needle):
    with pytest.raises(InputError) as e:
        from_request(req)
    assert e.value.field == field
    assert needle in str(e.value)
    e.value.to_dict()


def test_a_request_that_is_not_an_object_is_refused():
    with pytest.raises(InputError) as e:
        from_request([1, 2], prefix="plan.trajectory")
    assert e.value.field == "plan.trajectory"


def test_a_time_scaled_value_is_written_with_its_times_divided_by_the_speed():
    c = CircleTrajectory((0.65, 0.06), 0.1, 4.0, cycles=2, ramp_s=1.0)
    d = to_request(time_scaled(c, 2.0))
    assert d == {**to_request(c), "period_s": 2.0, "ramp_s": 0.5}
    assert to_request(time_scaled(LineTrajectory((0.4, -0.5), (0.45, -0.5), 6.0), 3.0))["duration_s"] \
        == pytest.approx(2.0)
    s = from_request({"kind": "samples", "t_s": [1.0, 2.0, 3.0],
                      "points_mm": [[400, -400], [401, -400], [403, -399]]})
    assert to_request(time_scaled(s, 2.0))["t_s"] == [1.0, 1.5, 2.0]
    assert to_request(time_scaled(c, 1.0)) == to_request(c)


def test_a_robot_error_names_the_si_field_and_the_boundary_writes_it_in_rest_units():
    with pytest.raises(InputError) as e:
        CircleTrajectory(center_m=(0.65, 0.06), radius_m=2.5, period_s=4.0)
    assert (e.value.field, e.value.value) == ("radius_m", 2.5)
    assert str(e.value) == "radius_m = 2.5 m is out of range; allowed: 0 < radius_m <= 2 m"
    rest = rest_error(e.value)
    assert (rest.field, rest.value) == ("radius_mm", 2500.0)
    assert str(rest) == "radius_mm = 2500 mm is out of range; allowed: 0 < radius_mm <= 2000 mm"
    assert str(rest_error(e.value.prefixed("trajectory"))).startswith("trajectory.radius_mm = 2500 mm")


def test_a_drawn_curves_errors_are_written_in_mm_at_the_boundary():
    with pytest.raises(InputError) as e:
        make_freeform([[0.4, -0.4], [0.4, -0.4], [0.5, 0.1]], 2.0)
    assert e.value.field == "waypoints_m[1]" and e.value.value == [0.4, -0.4]
    rest = rest_error(e.value)
    assert rest.field == "waypoints_mm[1]" and rest.value == [400.0, -400.0]
    assert rest.allowed == "distinct from waypoints_mm[0] by at least 0.001 mm"
    with pytest.raises(InputError) as e:
        make_freeform([[0.4, -0.4], [50.0, 0.0]], 2.0)
    assert rest_error(e.value).reason == "waypoints_mm[1] lies more than 10000 mm from the hip"


def test_an_error_with_no_si_name_is_left_as_it_is():
    e = InputError("duration_s", 0.0, "0.1 <= duration_s <= 3600 s")
    assert rest_error(e) is e


def test_request_limits_tighten_the_devices_and_never_loosen_them():
    dev = get_device("orthosis-2014")
    lim = limits_from_request(dev, {"hip_max_speed_dps": 30, "max_step_mm": 5})
    assert lim.max_speed_rad_s["hip"] == math.radians(30) and lim.max_step_m == 5 * 1e-3
    assert lim == make_limits(dev, {"hip_max_speed_rad_s": math.radians(30), "max_step_m": 5e-3})
    with pytest.raises(InputError) as e:
        limits_from_request(dev, {"hip_max_speed_dps": 61})
    assert e.value.field == "limits.hip_max_speed_dps" and "60" in e.value.allowed
    with pytest.raises(InputError) as e:
        limits_from_request(dev, {"hip_speed": 10})
    assert e.value.field == "limits.hip_speed"
    with pytest.raises(InputError):
        limits_from_request(dev, {"knee_max_torque_nm": float("nan")})
    with pytest.raises(InputError) as e:
        limits_from_request(dev, {"singularity_warn_deg": 2})
    assert "would loosen the device's 5 deg" in str(e.value)


def test_a_limit_equal_to_the_devices_stays_its_assumed_figure():
    dev = get_device("llr-ro-2018")
    assert limits_from_request(dev, {"hip_max_speed_dps": 60}).assumed["hip_max_speed_rad_s"]
    assert not limits_from_request(dev, {"hip_max_speed_dps": 59}).assumed["hip_max_speed_rad_s"]


def test_limits_are_written_back_in_rest_names_and_units():
    dev = get_device("orthosis-2014")
    rest = limits_to_rest(limits_from_request(dev, {"hip_max_speed_dps": 30, "margin_deg": 2}))
    assert rest["hip_max_speed_dps"] == pytest.approx(30) and rest["margin_deg"] == pytest.approx(2)
    assert set(rest) >= {"max_step_mm", "singularity_warn_deg", "screw_max_speed_mm_s"}


# -- legs ------------------------------------------------------------------------------

LEG = {"thigh_mm": 350.0, "shank_mm": 380.0, "hip_min_deg": 0.0, "hip_max_deg": 70.0,
       "knee_min_deg": -130.0, "knee_max_deg": -10.0}


def test_a_leg_in_mm_and_deg_becomes_the_si_leg_and_writes_back():
    leg = leg_from_rest(**LEG)
    assert leg.thigh_m == 350.0 * 1e-3 and leg.knee_min_rad == math.radians(-130.0)
    assert leg.device_id == "orthosis-2014"
    back = leg_to_rest(leg)
    assert {k: back[k] for k in LEG} == pytest.approx(LEG)
    assert "end_point" not in back
    pedal = leg_to_rest(leg_from_rest(**LEG, end_point="pedal", pedal_offset_mm=70.0))
    assert pedal["end_point"] == "pedal" and pedal["pedal_offset_mm"] == pytest.approx(70.0)


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("thigh_mm", float("nan"), "thigh_mm must be finite, got NaN"),
        ("thigh_mm", float("inf"), "thigh_mm must be finite"),
        ("thigh_mm", -350.0, "thigh_mm = -350 mm is out of range; allowed: 305..395 mm "
                             "(device 'orthosis-2014' thigh range)"),
        ("shank_mm", 500.0, "325..420 mm"),
        ("hip_max_deg", 90.0, "hip_max_deg = 90 deg is out of range; allowed: 0..70 deg"),
        ("knee_min_deg", -150.0, "-130..-10 deg"),
        ("thigh_mm", "350", "thigh_mm must be a number, got '350'"),
        ("pedal_offset_mm", 70.0, "pedal_offset_mm goes with end_point 'pedal'"),
    ],
)
def test_a_bad_leg_field_is_named_in_rest_names_and_units(field, value, needle):
    with pytest.raises(InputError) as e:
        leg_from_rest(**{**LEG, field: value})
    body = e.value.to_dict()  # what a 422 answer's item shows
    assert body["field"] == field and needle in body["msg"]


def test_a_bad_legs_value_is_the_number_sent_not_its_round_trip_through_si():
    with pytest.raises(InputError) as e:
        leg_from_rest(**dict(LEG, thigh_mm=116.69999999999999))
    assert e.value.value == 116.69999999999999 and e.value.allowed.startswith("305..395 mm")


def test_a_legs_min_above_max_and_a_posture_without_hip_range_are_written_in_degrees():
    with pytest.raises(InputError) as e:
        leg_from_rest(**dict(LEG, hip_min_deg=50, hip_max_deg=40))
    assert (e.value.field, e.value.allowed) == ("hip_min_deg", "below hip_max_deg = 40 deg")
    assert str(e.value).startswith("hip_min_deg = 50 deg must be below hip_max_deg = 40 deg")
    with pytest.raises(InputError) as e:
        leg_from_rest(**dict(LEG, hip_min_deg=30), backrest_deg=100, safety_angle_deg=75)
    assert (e.value.field, e.value.value) == ("hip_min_deg", 30.0)
    assert e.value.reason == ("the sitting posture caps hip flexion at 25 deg (backrest 100 - "
                              "safety 75), at or below hip_min_deg = 30")
    with pytest.raises(InputError) as e:
        leg_from_rest(**dict(LEG, knee_max_deg=5.0))
    assert e.value.allowed == "-130..-10 deg (device 'orthosis-2014' knee range)"


def test_a_posture_note_says_the_hip_cap_in_degrees_and_only_when_it_caps():
    llr = {"thigh_mm": 400, "shank_mm": 380, "hip_min_deg": 0, "hip_max_deg": 80,
           "knee_min_deg": -120, "knee_max_deg": -10, "device": "llr-ro-2018", "posture": "sitting",
           "safety_angle_deg": 40}
    assert posture_note(leg_from_rest(**llr, backrest_deg=120)) is None  # 120 - 40 = 80: no cap
    assert posture_note(leg_from_rest(**llr, backrest_deg=119.9)) == (
        "sitting posture: backrest 119.9 deg minus safety angle 40 deg caps hip flexion at "
        "79.9 deg (entered 80)")
