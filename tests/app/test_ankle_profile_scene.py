"""The 3D view plays the ankle profile: the foot segment turns with the ankle angle."""

from __future__ import annotations

import math
import time

import httpx
import numpy as np
import pytest

from tests.app.test_viewer import serve_in_thread
from tests.conftest import ORTHOSIS_LEG

pytestmark = pytest.mark.xdist_group("ankle-profile-scene")

CIRCLE = {"kind": "circle", "center_mm": [550, -100], "radius_mm": 50, "period_s": 4}


def foot_angle_deg(wxyz) -> float:
    """The foot node's heel-to-toe axis (its x) against the floor, in the sagittal plane
    (world x forward, z up), from the node's quaternion by its own formula."""
    w, x, y, z = wxyz
    r00 = 1 - 2 * (y * y + z * z)
    r20 = 2 * (x * z - w * y)
    return math.degrees(math.atan2(r20, r00))


def _wait(pred, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.05)
    return False


def test_the_foot_keeps_its_angle_to_the_floor_and_flexes_with_the_profile(tmp_path):
    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path))
    with serve_in_thread(app) as base:
        scene = app.state.scene
        body = {"leg": ORTHOSIS_LEG,
                "trajectory": {**CIRCLE, "ankle": {"mode": "foot_angle", "foot_deg": 20}}}
        r = httpx.post(base + "/api/playback", json=body, timeout=60)
        assert r.status_code == 200, r.text
        foot = scene.rig("right").nodes["foot"].handle
        seen = []
        t_end = time.monotonic() + 2.0
        while time.monotonic() < t_end:
            pose, ang = scene.read_shown(lambda s: (s.current_pose(), foot_angle_deg(foot.wxyz)))
            if pose is not None:
                seen.append((pose, ang))
            time.sleep(0.1)
        assert len(seen) >= 10
        knees = [p[1] for p, _ in seen]
        assert max(knees) - min(knees) > math.radians(1)  # the leg moved meanwhile
        for (h, k, a), ang in seen:
            assert math.degrees(h + k + a) + 90 == pytest.approx(20, abs=1e-6)
            assert ang == pytest.approx(20, abs=1e-4)
        httpx.post(base + "/api/playback/stop", timeout=10)
        assert _wait(lambda: httpx.get(base + "/api/playback").json()["state"] in ("idle", "stopped"))

        flex = {"mode": "flexion", "amplitude_deg": 15, "center_deg": 0, "cycles": 2}
        r = httpx.post(base + "/api/playback", json={"leg": ORTHOSIS_LEG,
                                                     "trajectory": {**CIRCLE, "ankle": flex}},
                       timeout=60)
        assert r.status_code == 200, r.text
        T = r.json()["duration_s"]
        assert _wait(lambda: httpx.get(base + "/api/playback").json()["t_s"] > 1.0)
        assert httpx.post(base + "/api/playback/pause", timeout=10).status_code == 200
        assert _wait(lambda: httpx.get(base + "/api/playback").json()["state"] == "paused")
        time.sleep(0.5)
        st = httpx.get(base + "/api/playback").json()
        t = st["t_s"]
        # the pose and the foot's handle of one update (a new playback draws a new rig;
        # the frame at rest may still be arriving on a loaded machine)
        (h, k, a), shown = scene.read_shown(
            lambda s: (s.current_pose(), foot_angle_deg(s.rig("right").nodes["foot"].handle.wxyz)))
        want = -15 * math.cos(2 * math.pi * 2 * t / T)
        assert math.degrees(a) == pytest.approx(want, abs=1e-6)
        # viser skips a pose update within np.allclose of the node's current value
        # (|dq_i| <= 1e-8 + 1e-5 |q_i| per component), so the node may hold the
        # previous frame's quaternion; for a rotation about one axis that is at most
        # 2 (1e-5 + 1e-8) rad of angle
        assert shown == pytest.approx(math.degrees(h + k + a) + 90,
                                      abs=math.degrees(2 * (1e-5 + 1e-8)) + 1e-6)
        # the leg shown is the trajectory's at that time too
        from app.convert import from_request, leg_from_rest
        from robot.motion import TrajectoryMotion

        leg = leg_from_rest(**ORTHOSIS_LEG)
        q = TrajectoryMotion(leg, from_request(CIRCLE)).joint_state(np.array([t])).q[0]
        assert (h, k) == pytest.approx((q[0], q[1]), abs=1e-9)
        httpx.post(base + "/api/playback/stop", timeout=10)
