"""The ankle profile over REST: `trajectory.ankle` on /api/validate and /api/playback."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import ORTHOSIS_LEG

CIRCLE = {"kind": "circle", "center_mm": [550, -100], "radius_mm": 50, "period_s": 8}
FLEX = {"mode": "flexion", "amplitude_deg": 20, "center_deg": 5, "cycles": 3}


def post(client, traj, **extra):
    return client.post("/api/validate", json={"leg": ORTHOSIS_LEG, "trajectory": traj,
                                              "sample_hz": 50, **extra})


def test_a_flexion_profile_adds_ankle_lines_and_ankle_samples(client):
    r = post(client, {**CIRCLE, "ankle": FLEX})
    assert r.status_code == 200, r.text
    d = r.json()
    names = [c["name"] for c in d["checks"]]
    assert names[:4] == ["workspace", "ankle_range", "ankle_speed", "ankle_acceleration"]
    assert d["valid"] is True
    s = d["samples"]
    t = np.array(s["t_s"])
    T = d["duration_s"]
    want = 5 - 20 * np.cos(2 * math.pi * 3 * t / T)
    assert np.allclose(s["ankle_deg"], want, atol=1e-9)
    speed = next(c for c in d["checks"] if c["name"] == "ankle_speed")
    assert speed["joint"] == "ankle" and speed["unit"] == "deg/s"
    assert speed["worst"] == pytest.approx(20 * 2 * math.pi * 3 / T, rel=1e-7)
    assert "ankle" in d["checked"]


def test_without_a_profile_the_answer_is_as_before(client):
    d = post(client, CIRCLE).json()
    assert not any(c["name"].startswith("ankle_") for c in d["checks"])
    assert "ankle_deg" not in d["samples"]


def test_a_flexion_past_the_ankle_maximum_fails_naming_the_ankle_the_value_and_when(client):
    d = post(client, {**CIRCLE, "ankle": {**FLEX, "center_deg": 10.5}}).json()
    assert d["valid"] is False
    c = next(c for c in d["checks"] if c["name"] == "ankle_range")
    assert c["ok"] is False and c["joint"] == "ankle"
    assert c["worst"] == pytest.approx(0.5, abs=1e-6)
    v = next(v for v in d["violations"] if v["check"] == "ankle_range")
    assert "ankle reaches 30.5 deg" in v["message"] and "maximum is 30 deg" in v["message"]
    T = d["duration_s"]
    assert min(abs(v["t_s"] - (k + 0.5) * T / 3) for k in range(3)) < 0.02


def test_a_foot_kept_level_follows_the_leg(client):
    d = post(client, {**CIRCLE, "ankle": {"mode": "foot_angle", "foot_deg": 30}}).json()
    s = d["samples"]
    foot = np.array(s["hip_deg"]) + np.array(s["knee_deg"]) + np.array(s["ankle_deg"]) + 90
    assert np.allclose(foot, 30, atol=1e-9)


@pytest.mark.parametrize("ankle, field, needle", [
    ({**FLEX, "amplitude_deg": 0}, "trajectory.ankle.amplitude_deg", "0"),
    ({**FLEX, "amplitude_deg": 95}, "trajectory.ankle.amplitude_deg", "90"),
    ({**FLEX, "cycles": 0}, "trajectory.ankle.cycles", "1"),
    ({**FLEX, "center_deg": -100}, "trajectory.ankle.center_deg", "-90"),
    ({"mode": "foot_angle", "foot_deg": 120}, "trajectory.ankle.foot_deg", "90"),
    ({"mode": "tilt"}, "trajectory.ankle", "foot_angle"),
    ({**FLEX, "speed": 2}, "trajectory.ankle.speed", ""),
])
def test_a_bad_profile_gets_a_422_naming_the_field_and_the_range(client, ankle, field, needle):
    r = post(client, {**CIRCLE, "ankle": ankle})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    hit = [d for d in detail if d["field"].startswith(field)]
    assert hit, detail
    assert needle in hit[0]["msg"] + str(hit[0].get("allowed")), hit[0]
