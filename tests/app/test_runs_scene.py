"""The 3D view during a run (issue 13): the leg shows the measured pose, the planned
pose is a grey ghost beside it, and the ghost goes when the run ends."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from tests.app.test_viewer import serve_in_thread

pytestmark = pytest.mark.xdist_group("runs-scene")


def test_the_3d_view_follows_the_measured_pose_with_the_planned_one_as_a_ghost(tmp_path):
    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path))
    with serve_in_thread(app) as base:
        scene = app.state.scene
        r = httpx.post(base + "/api/runs", json={"demo": "seed001-subject-1"}, timeout=60)
        assert r.status_code == 201, r.text
        sid = r.json()["session_id"]
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (scene.ghost_pose() is None
                                               or httpx.get(base + "/api/runs/current").json()["t_s"] < 1.0):
            time.sleep(0.05)
        ghost, pose = scene.ghost_pose(), scene.current_pose()
        assert ghost is not None and pose is not None
        assert "ghost" in scene.rig("right").nodes  # drawn in the scene, not only kept
        r = httpx.post(base + "/api/runs/current/stop", timeout=10)
        assert r.status_code == 200
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and httpx.get(base + "/api/runs/current").json()["state"] \
                not in ("stopped", "completed", "faulted"):
            time.sleep(0.05)
        assert scene.ghost_pose() is None and "ghost" not in scene.rig("right").nodes
        tr = httpx.get(base + f"/api/sessions/{sid}/trace", timeout=10).json()
        # the leg rests at the last measured pose of the stored trace
        last = np.radians([tr["hip_measured_deg"][-1], tr["knee_measured_deg"][-1]])
        assert np.allclose(scene.current_pose()[:2], last, atol=2e-4)
        # the ghost was the planned pose, the leg the measured one: they differ by the
        # tracking error (< 0.3 deg), not by whole degrees
        assert np.allclose(ghost, pose[:2], atol=np.radians(0.5))
