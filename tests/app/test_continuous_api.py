"""The verdict holds in continuous motion, over REST: the crafted cases of issue 11 are
refused by /api/validate (valid false, the right check) and never played (409), whatever
sample rate the client asks for; limits only tighten; fastest stays within the schema."""

from __future__ import annotations

import numpy as np
import pytest

from app.convert import leg_from_rest
from robot.bounds import (
    ANKLE_MAX_SAMPLES,
    MAX_CYCLES,
    MAX_GIVEN_SAMPLES,
    MAX_SAMPLE_HZ,
    MAX_TIME_S,
    MAX_WAYPOINTS,
    MIN_TIME_S,
)
from robot.plans.trajectory import FreeformTrajectory
from robot.validation import validate_motion, validate_samples

LEG = {"thigh_mm": 350, "shank_mm": 380, "hip_min_deg": 0, "hip_max_deg": 70,
       "knee_min_deg": -130, "knee_max_deg": -10}
#: a drawn curve whose knee acceleration peaks between 100 Hz samples: the samples say
#: 355.2 deg/s^2, the motion reaches 361.0 against the 360 deg/s^2 limit
BETWEEN = {"kind": "freeform", "duration_s": 2.25,
           "waypoints_mm": [[490.0, -146.6], [549.1, 23.1], [512.8, -127.8], [466.5, -166.8],
                            [551.3, -57.5]]}

CRAFTED = [
    ("2000 mm circle x9 in 0.1 s at 1 Hz",
     {"kind": "circle", "center_mm": [450, -250], "radius_mm": 2000, "period_s": 0.1, "cycles": 9},
     1, {"workspace", "joint_speed", "joint_acceleration"}),
    ("line to (-2000, -2000) mm",
     {"kind": "line", "start_mm": [450, -250], "end_mm": [-2000, -2000], "duration_s": 10}, 1,
     {"workspace"}),
    ("freeform through (5000, 5000) mm",
     {"kind": "freeform", "waypoints_mm": [[450, -250], [5000, 5000], [500, -200]],
      "duration_s": 10}, 1, {"workspace"}),
    ("100 mm line x50 in 0.1 s at 20 Hz",
     {"kind": "line", "start_mm": [450, -250], "end_mm": [550, -250], "duration_s": 0.1,
      "cycles": 50}, 20, {"joint_speed", "joint_acceleration"}),
    ("freeform peaking between 100 Hz samples", BETWEEN, 100, {"joint_acceleration"}),
]


@pytest.mark.parametrize("name,traj,hz,failing", CRAFTED, ids=[c[0] for c in CRAFTED])
def test_a_crafted_trajectory_is_refused_and_not_played(client, name, traj, hz, failing):
    r = client.post("/api/validate", json={"leg": LEG, "trajectory": traj, "sample_hz": hz})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["valid"] is False
    failed = {c["name"] for c in body["checks"] if not c["ok"] and c["severity"] == "error"}
    assert failing <= failed, (name, failed)
    assert body["checked"]["continuous"] and body["checked"]["proven"]
    p = client.post("/api/playback", json={"leg": LEG, "trajectory": traj, "sample_hz": hz})
    assert p.status_code == 409, p.text
    assert set(p.json()["detail"]["failed"]) >= failing


def test_the_between_samples_freeform_passes_its_samples_but_not_its_motion():
    leg = leg_from_rest(**LEG)
    traj = FreeformTrajectory(np.array(BETWEEN["waypoints_mm"]) * 1e-3, BETWEEN["duration_s"])
    sampled = validate_samples(leg, traj.sample(100)).check("joint_acceleration")
    continuous = validate_motion(leg, traj).check("joint_acceleration")
    assert sampled.ok and sampled.worst < 360.0
    assert not continuous.ok and continuous.worst > 360.0


@pytest.mark.parametrize("hz", [1, 7, 100, 1000])
def test_the_verdict_and_the_peaks_do_not_depend_on_the_sample_rate(client, hz):
    traj = {"kind": "circle", "center_mm": [450, -250], "radius_mm": 60, "period_s": 6.0, "cycles": 2}
    ref = client.post("/api/validate", json={"leg": LEG, "trajectory": traj, "sample_hz": 100,
                                             "include_samples": False}).json()
    got = client.post("/api/validate", json={"leg": LEG, "trajectory": traj, "sample_hz": hz,
                                             "include_samples": False}).json()
    assert got["valid"] == ref["valid"]
    for a, b in zip(got["checks"], ref["checks"], strict=True):
        assert a["ok"] == b["ok"] and a["worst"] == pytest.approx(b["worst"], rel=1e-12, abs=1e-12)
    assert got["checked"]["points"] == ref["checked"]["points"]


def test_fastest_at_2_hz_stays_within_the_schema_and_passes_in_continuous_time(client):
    traj = {"kind": "line", "start_mm": [450, -250], "end_mm": [470, -240], "duration_s": 5.0}
    r = client.post("/api/plans/fastest", json={"leg": LEG, "trajectory": traj, "sample_hz": 2})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["feasible"] and body["value_s"] >= MIN_TIME_S
    for hz in (1, 100, 1000):
        v = client.post("/api/validate", json={"leg": LEG, "trajectory": body["trajectory"],
                                               "sample_hz": hz, "include_samples": False}).json()
        assert v["valid"], v["checks"]
    # a slow circle speeds up to a period that passes; 1 % faster fails
    circle = {"kind": "circle", "center_mm": [450, -250], "radius_mm": 60, "period_s": 20.0}
    body = client.post("/api/plans/fastest", json={"leg": LEG, "trajectory": circle}).json()
    assert body["feasible"] and body["value_s"] >= MIN_TIME_S
    faster = dict(body["trajectory"], period_s=body["value_s"] * 0.99,
                  ramp_s=body["trajectory"]["ramp_s"] * 0.99)
    v = client.post("/api/validate", json={"leg": LEG, "trajectory": faster,
                                           "include_samples": False}).json()
    assert not v["valid"]


def test_an_ankle_ellipse_beyond_the_rom_at_1_hz_is_refused_and_not_played(client):
    body = {"trajectory": {"kind": "ellipse", "center_deg": [0, 0], "radii_deg": [60, 30],
                           "period_s": 1.0}, "sample_hz": 1}
    r = client.post("/api/ankle/validate", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["valid"] is False
    rom = next(c for c in out["checks"] if c["name"] == "rom")
    assert not rom["ok"] and rom["worst"] == pytest.approx(20.0, abs=0.05)  # theta 60 vs 40 deg
    assert client.post("/api/ankle/playback", json=body).status_code == 409


@pytest.mark.parametrize("field,value,device_value", [
    ("max_step_mm", 100, "10 mm"),
    ("singularity_warn_deg", 1, "5 deg"),
    ("hip_max_speed_dps", 61, "60 deg/s"),
    ("knee_max_accel_dps2", 400, "360 deg/s^2"),
    ("ankle_max_torque_nm", 6, "5 N m"),
    ("screw_max_speed_mm_s", 250, "200 mm/s"),
])
def test_a_limit_that_would_loosen_is_a_422_naming_the_device_value(client, field, value, device_value):
    traj = {"kind": "circle", "center_mm": [450, -250], "radius_mm": 40, "period_s": 8.0}
    r = client.post("/api/validate", json={"leg": LEG, "trajectory": traj, "limits": {field: value}})
    assert r.status_code == 422, r.text
    d = r.json()["detail"][0]
    assert d["field"] == f"limits.{field}"
    assert device_value.split()[0] in d["allowed"] and "loosen" in d["msg"]
    ok = client.post("/api/validate", json={"leg": LEG, "trajectory": traj,
                                            "limits": {"margin_deg": 2, "max_step_mm": 5,
                                                       "singularity_warn_deg": 8}})
    assert ok.status_code == 200


def test_the_schema_bounds_are_the_robot_bounds():
    from app import schemas
    from robot.ankle import exercises as ankle_exercises
    from robot.plans import freeform, trajectory

    f = schemas.CircleIn.model_fields["period_s"].metadata
    assert any(getattr(m, "ge", None) == MIN_TIME_S for m in f)
    assert any(getattr(m, "le", None) == MAX_TIME_S for m in f)
    assert trajectory.MAX_CYCLES == MAX_CYCLES and freeform.MAX_WAYPOINTS == MAX_WAYPOINTS
    assert freeform.MAX_DURATION_S == MAX_TIME_S and ankle_exercises.MAX_SAMPLES == ANKLE_MAX_SAMPLES
    hz = schemas.ValidateRequest.model_fields["sample_hz"].metadata
    assert any(getattr(m, "le", None) == MAX_SAMPLE_HZ for m in hz)
    assert schemas.SamplesIn.model_fields["t_s"].metadata[-1].max_length == MAX_GIVEN_SAMPLES


def test_returned_samples_are_decimated_never_unbounded(client):
    traj = {"kind": "circle", "center_mm": [450, -250], "radius_mm": 40, "period_s": 3600.0,
            "cycles": 2}
    r = client.post("/api/validate", json={"leg": LEG, "trajectory": traj, "sample_hz": 1000})
    assert r.status_code == 200
    body = r.json()
    assert body["n_samples"] == 100_001 and len(body["samples"]["t_s"]) == 100_001
    assert body["checked"]["points"] < 20_000  # one lap and the ramps, not 10 800 s x 1000


def test_a_motion_needing_more_check_points_than_the_bound_is_a_422_saying_the_bound(client):
    w = [[450 + 60 * np.cos(a), -250 + 60 * np.sin(a)] for a in np.linspace(0, 6.2, 4000)]
    traj = {"kind": "freeform", "waypoints_mm": w, "duration_s": 0.1, "closed": True,
            "cycles": 1000, "ramp_s": 100}  # 1e-5 s pieces, ramped over 100 s each way
    r = client.post("/api/validate", json={"leg": LEG, "trajectory": traj, "include_samples": False})
    assert r.status_code == 422, r.text
    assert "4000000" in r.json()["detail"][0]["allowed"]
