"""The pedal as the tracked end point (issue 17 item 1): a leg may track the pedal,
``pedal_offset_mm`` beyond the ankle along the crus (seed 000 section 4.1).

The oracle here is hand-written trigonometry: the pedal is the ankle plus the offset along
the unit vector knee -> ankle, computed from the joint angles without the project's
kinematics; the workspace membership is a joint-space grid searched by brute force.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.convert import leg_from_rest
from robot.leg import forward_kinematics, inverse_kinematics
from robot.workspace import Workspace

SEED000 = dict(thigh_mm=385.0, shank_mm=385.0, hip_min_deg=0.0, hip_max_deg=70.0,
               knee_min_deg=-130.0, knee_max_deg=-10.0)


def _pedal_by_hand(l1, shank, offset, h, k):
    """Knee, ankle, then the pedal beyond the ankle along knee -> ankle (metres)."""
    knee = np.stack([l1 * np.cos(h), l1 * np.sin(h)], -1)
    ankle = knee + shank * np.stack([np.cos(h + k), np.sin(h + k)], -1)
    u = (ankle - knee) / np.linalg.norm(ankle - knee, axis=-1, keepdims=True)
    return ankle + offset * u, ankle


def test_seed000s_crus_of_455_mm_enters_on_orthosis_2014_as_shank_385_plus_pedal_70():
    leg = leg_from_rest(**SEED000, end_point="pedal", pedal_offset_mm=70.0, device="orthosis-2014")
    assert leg.end_point == "pedal"
    assert leg.crus_m == pytest.approx(0.455, abs=1e-12)
    assert leg.shank_m == pytest.approx(0.385, abs=1e-12)
    with pytest.raises(Exception) as e:   # a 455 mm shank is beyond Table 1's crus range
        leg_from_rest(**{**SEED000, "shank_mm": 455.0}, device="orthosis-2014")
    assert e.value.field == "shank_mm"


def test_the_default_pedal_offset_is_the_middle_of_the_devices_ankle_height_range():
    leg = leg_from_rest(**SEED000, end_point="pedal")
    assert leg.pedal_offset_m == pytest.approx(0.075)   # Table 1: 60..90 mm
    assert leg_from_rest(**SEED000).end_point == "ankle"
    assert leg_from_rest(**SEED000).pedal_offset_m == 0.0


def test_forward_kinematics_of_the_pedal_is_the_ankle_plus_the_offset_along_the_crus():
    rng = np.random.default_rng(3)
    h = rng.uniform(0.0, math.radians(70.0), 200)
    k = rng.uniform(math.radians(-130.0), math.radians(-10.0), 200)
    for off in (60.0, 70.0, 90.0):
        pedal = leg_from_rest(**SEED000, end_point="pedal", pedal_offset_mm=off)
        ankle = leg_from_rest(**SEED000)
        want_p, want_a = _pedal_by_hand(0.385, 0.385, off * 1e-3, h, k)
        np.testing.assert_allclose(forward_kinematics(pedal, h, k), want_p, atol=1e-12)
        np.testing.assert_allclose(forward_kinematics(ankle, h, k), want_a, atol=1e-12)
        assert np.all(np.abs(np.linalg.norm(want_p - want_a, axis=-1) - off * 1e-3) < 1e-12)


def test_inverse_kinematics_of_pedal_points_gives_the_joint_angles_that_put_the_pedal_there():
    leg = leg_from_rest(**SEED000, end_point="pedal", pedal_offset_mm=70.0)
    rng = np.random.default_rng(5)
    h = rng.uniform(0.0, math.radians(70.0), 300)
    k = rng.uniform(math.radians(-130.0), math.radians(-10.0), 300)
    p, _ = _pedal_by_hand(0.385, 0.385, 0.070, h, k)
    hi, ki, ok = inverse_kinematics(leg, p)
    assert ok.all()
    np.testing.assert_allclose(hi, h, atol=1e-9)
    np.testing.assert_allclose(ki, k, atol=1e-9)
    # the ankle leg reads the same points with other knee angles (or cannot reach them)
    _, ka, oka = inverse_kinematics(leg_from_rest(**SEED000), p)
    assert (~oka).any() and np.nanmin(np.abs(ka - k)) > 1e-3


def test_the_pedal_workspace_holds_exactly_the_points_a_brute_force_joint_grid_reaches():
    leg = leg_from_rest(**SEED000, end_point="pedal", pedal_offset_mm=70.0)
    ws = Workspace(leg)
    # brute force: a fine joint grid's pedal points (hand trigonometry) and their cells
    n = 401
    h = np.linspace(0.0, math.radians(70.0), n)
    k = np.linspace(math.radians(-130.0), math.radians(-10.0), n)
    H, K = np.meshgrid(h, k)
    grid, _ = _pedal_by_hand(0.385, 0.385, 0.070, H.ravel(), K.ravel())
    # every grid point is inside (the limits included)
    assert ws.contains(grid).all()
    # points pushed 2 mm out of the reach of the longest crus are outside
    outer, _ = _pedal_by_hand(0.385, 0.385, 0.070, h, np.full(n, math.radians(-10.0)))
    out = outer * (1.0 + 0.002 / np.linalg.norm(outer, axis=-1))[:, None]
    assert not ws.contains(out).any()
    # the exact area (joint-space integral l1 l2 |sin k|) with l2 = the crus 455 mm
    want = 0.385 * 0.455 * math.radians(70.0) * (math.cos(math.radians(-10)) - math.cos(math.radians(-130)))
    assert ws.area_m2 == pytest.approx(want, rel=1e-12)
    # and a Monte Carlo estimate of it from the brute-force oracle agrees to its noise
    rng = np.random.default_rng(11)
    pts = rng.uniform([-0.2, -0.9], [0.9, 0.6], (60_000, 2))
    x, y = pts[:, 0], pts[:, 1]
    c = (x * x + y * y - 0.385**2 - 0.455**2) / (2 * 0.385 * 0.455)
    kk = -np.arccos(np.clip(c, -1, 1))
    hh = np.arctan2(y, x) - np.arctan2(0.455 * np.sin(kk), 0.385 + 0.455 * np.cos(kk))
    inside = ((np.abs(c) <= 1) & (hh >= 0) & (hh <= math.radians(70))
              & (kk >= math.radians(-130)) & (kk <= math.radians(-10)))
    box = 1.1 * 1.5
    p = inside.mean()
    assert abs(p * box - ws.area_m2) < 4 * box * math.sqrt(p * (1 - p) / pts.shape[0])
    np.testing.assert_array_equal(ws.contains(pts), inside)


def _leg_json(**over):
    return {**SEED000, **over}


def test_the_rest_workspace_of_a_pedal_leg_is_bigger_than_the_ankles_and_the_ankles_is_unchanged(client):
    a = client.post("/api/workspace", json={"leg": _leg_json()})
    p = client.post("/api/workspace", json={"leg": _leg_json(end_point="pedal", pedal_offset_mm=70)})
    e = client.post("/api/workspace", json={"leg": _leg_json(end_point="ankle")})
    assert a.status_code == p.status_code == e.status_code == 200, p.text
    assert e.json() == a.json()
    want = 0.385 * 0.455 * math.radians(70.0) * (math.cos(math.radians(-10)) - math.cos(math.radians(-130)))
    assert p.json()["area_mm2"] == pytest.approx(want * 1e6, rel=1e-9)
    s1 = {arc["name"]: arc for arc in p.json()["arcs"]}["S1"]
    assert s1["radius_mm"] == pytest.approx(math.hypot(385 + 455 * math.cos(math.radians(-10)),
                                                        455 * math.sin(math.radians(-10))), abs=1e-6)


def test_rest_validate_of_a_pedal_leg_reports_the_joint_angles_of_the_pedal(client):
    leg = _leg_json(end_point="pedal", pedal_offset_mm=70)
    traj = {"kind": "circle", "center_mm": [650, 60], "radius_mm": 100, "period_s": 8}
    r = client.post("/api/validate", json={"leg": leg, "trajectory": traj, "sample_hz": 10})
    assert r.status_code == 200, r.text
    s = r.json()["samples"]
    h, k = np.radians(s["hip_deg"]), np.radians(s["knee_deg"])
    p, _ = _pedal_by_hand(0.385, 0.385, 0.070, h, k)
    np.testing.assert_allclose(p * 1e3, np.asarray(s["points_mm"]), atol=1e-6)


@pytest.mark.parametrize("over, field, needle", [
    ({"end_point": "pedal", "pedal_offset_mm": 59.9}, "leg.pedal_offset_mm", "60..90"),
    ({"end_point": "pedal", "pedal_offset_mm": 90.1}, "leg.pedal_offset_mm", "60..90"),
    ({"pedal_offset_mm": 70}, "leg.pedal_offset_mm", "end_point 'pedal'"),
    ({"end_point": "ankle", "pedal_offset_mm": 70}, "leg.pedal_offset_mm", "end_point 'pedal'"),
    ({"end_point": "foot"}, "leg.end_point", "pedal"),
    ({"end_point": "pedal", "pedal_offset_mm": -5}, "leg.pedal_offset_mm", "0"),
])
def test_a_bad_pedal_offset_or_end_point_gets_a_422_naming_the_field_and_range(client, over, field, needle):
    r = client.post("/api/workspace", json={"leg": _leg_json(**over)})
    assert r.status_code == 422, r.text
    hit = [d for d in r.json()["detail"] if d["field"] == field]
    assert hit, r.json()
    assert needle in hit[0]["msg"] + str(hit[0]["allowed"]), hit[0]


def test_the_limits_of_the_ankle_height_range_are_accepted(client):
    for off in (60, 90):
        r = client.post("/api/workspace", json={"leg": _leg_json(end_point="pedal", pedal_offset_mm=off)})
        assert r.status_code == 200, r.text


def test_a_device_without_an_ankle_height_refuses_the_pedal_naming_end_point(client):
    leg = {"thigh_mm": 450, "shank_mm": 380, "hip_min_deg": 0, "hip_max_deg": 60,
           "knee_min_deg": -110, "knee_max_deg": -10, "end_point": "pedal"}
    r = client.post("/api/workspace", json={"leg": leg, "device": "llr-ro-2018"})
    assert r.status_code == 422, r.text
    assert any(d["field"] == "leg.end_point" for d in r.json()["detail"]), r.json()


def test_in_the_3d_rig_the_pedal_target_is_the_foot_plate_at_the_pedal_offset_below_the_ankle():
    from scipy.spatial.transform import Rotation

    from app.viewer.leg import LegRig
    from robot.devices import get_device

    dev = get_device("orthosis-2014")
    for off in (60.0, 90.0):
        leg = leg_from_rest(**SEED000, end_point="pedal", pedal_offset_mm=off)
        rig = LegRig(leg, dev, "/right")
        assert rig.ankle_height_m == pytest.approx(off * 1e-3)
        for h, k in ((0.2, -0.4), (1.1, -2.0)):
            pose = rig.compute_pose(h, k)
            w = pose["foot"]["wxyz"]
            rot = Rotation.from_quat([w[1], w[2], w[3], w[0]])
            plate = np.asarray(pose["foot"]["position"]) + rot.apply([0.0, 0.0, -rig.ankle_height_m])
            want, _ = _pedal_by_hand(0.385, 0.385, off * 1e-3, np.array(h), np.array(k))
            np.testing.assert_allclose(plate[[0, 2]], want, atol=1e-9)
            np.testing.assert_allclose(np.asarray(pose["target"]["position"])[[0, 2]], want, atol=1e-9)
