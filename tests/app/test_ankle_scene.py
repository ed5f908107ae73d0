"""The ankle trainer's 3D scene (app.viewer.ankle): node placement against an independent
inverse kinematics, the unreachable-pose behaviour, the trace, and the viser lifecycle.

The geometry is checked against robot.ankle's ``inverse_kinematics`` (joint values)
and ``rotation_matrix`` (eq. 1) rebuilt here by hand, not against ``mechanism_points``
(which the scene uses).  Two real viser servers are started (a module fixture and the
lifecycle test), each on a free loopback port and always stopped.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import httpx
import numpy as np
import pytest

from app.viewer.ankle import (
    BAD,
    FOOT,
    FOOT_HALF_U,
    FOOT_HALF_V,
    FOOT_LIFT,
    PLATFORM,
    TOE_LOCAL,
    AnkleRig,
    AnkleScene,
    camera_preset,
)
from robot.ankle import (
    TABLE2_LAMBDAS,
    inverse_kinematics,
    make_design,
    mid_r,
    reachable_r,
    rotation_matrix,
)
from tests.conftest import free_port

A1_M = 0.07
TOL = 1e-9
DEG = math.radians
#: (psi, theta) in degrees: the corners of the task workspace and a few inside
POSES_DEG = [(0.0, 0.0), (20.0, 40.0), (-20.0, -40.0), (20.0, -40.0), (-20.0, 40.0), (7.0, -13.0)]


@pytest.fixture(scope="module")
def design():
    return make_design(TABLE2_LAMBDAS)


@pytest.fixture(scope="module")
def r_mid(design):
    return mid_r(design)


# -- an independent computation ------------------------------------------------------------


def expected(design, r, psi, theta, a1_m=A1_M):
    """O', R (columns u, v, w), B, P, A of limbs 1..4, metres: eq. 1-7 by hand from the
    joint values of ``inverse_kinematics``."""
    R = rotation_matrix(psi, theta)
    u, v = R[:, 0], R[:, 1]
    x, z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    w0 = np.array([0.0, -math.sin(psi), math.cos(psi)])
    O = r * w0
    j = inverse_kinematics(design, r, psi, theta)
    B = np.array([[design.b1, 0, 0], [0, design.b2, 0], [-design.b1, 0, 0], [0, -design.b2, 0]], float)
    A = np.array([O + design.a1 * u, O + design.a2 * v, O - design.a1 * u, O - design.a2 * v])
    P = np.array([
        B[0] + design.l11 * (math.cos(j.alpha1_rad) * x + math.sin(j.alpha1_rad) * w0),
        B[1] + j.q2 * z,
        B[2] + design.l11 * (math.cos(j.alpha3_rad) * x + math.sin(j.alpha3_rad) * w0),
        B[3] + j.q4 * z,
    ])
    # the joints close their links: a check of this helper itself
    for k, length in ((0, design.l21), (2, design.l21), (1, design.l22), (3, design.l22)):
        assert np.linalg.norm(A[k] - P[k]) == pytest.approx(length, abs=1e-9)
    return {"O": O * a1_m, "R": R, "B": B * a1_m, "P": P * a1_m, "A": A * a1_m}


def quat_matrix(q) -> np.ndarray:
    w, x, y, z = (float(c) for c in q)
    assert math.isclose(w * w + x * x + y * y + z * z, 1.0, abs_tol=1e-12)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def ends(position, wxyz, height):
    """The two end centres of a viser cylinder (its axis is its local z)."""
    axis = quat_matrix(wxyz)[:, 2]
    c = np.asarray(position, dtype=float)
    return c - 0.5 * height * axis, c + 0.5 * height * axis


def assert_segment(tf, p, q):
    a, b = ends(tf["position"], tf["wxyz"], tf["height"])
    np.testing.assert_allclose(a, p, atol=TOL, rtol=0)
    np.testing.assert_allclose(b, q, atol=TOL, rtol=0)


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


# -- pure geometry ---------------------------------------------------------------------------


@pytest.mark.parametrize(("psi_deg", "theta_deg"), POSES_DEG)
def test_node_transforms_follow_the_inverse_kinematics(design, r_mid, psi_deg, theta_deg):
    psi, theta = DEG(psi_deg), DEG(theta_deg)
    rig = AnkleRig(design, r_mid, A1_M)
    pose = rig.compute_pose(psi, theta)
    e = expected(design, r_mid, psi, theta)
    O, R, B, P, A = e["O"], e["R"], e["B"], e["P"], e["A"]
    np.testing.assert_allclose(pose["platform"]["position"], O, atol=TOL, rtol=0)
    np.testing.assert_allclose(quat_matrix(pose["platform"]["wxyz"]), R, atol=TOL, rtol=0)
    np.testing.assert_allclose(pose["bracket"]["position"], 0.0, atol=TOL)
    np.testing.assert_allclose(quat_matrix(pose["bracket"]["wxyz"]), rx(psi), atol=TOL, rtol=0)
    assert_segment(pose["passive"], np.zeros(3), O)                 # the P joint, O to O'
    for k, i in enumerate((1, 2, 3, 4)):
        np.testing.assert_allclose(pose[f"limb{i}/joint_p"]["position"], P[k], atol=TOL, rtol=0)
        if i in (1, 3):
            assert_segment(pose[f"limb{i}/proximal"], B[k], P[k])
            assert_segment(pose[f"limb{i}/distal"], P[k], A[k])
            assert pose[f"limb{i}/distal"]["height"] == pytest.approx(design.l21 * A1_M, abs=TOL)
        else:
            np.testing.assert_allclose(pose[f"limb{i}/slider"]["position"], P[k], atol=TOL, rtol=0)
            assert_segment(pose[f"limb{i}/stroke"], B[k], P[k])
            assert_segment(pose[f"limb{i}/rod"], P[k], A[k])
    # the platform's A_i ride on its frame: O' + R a_i is A_i
    local_a = [(design.a1, 0, 0), (0, design.a2, 0), (-design.a1, 0, 0), (0, -design.a2, 0)]
    for k, a in enumerate(local_a):
        np.testing.assert_allclose(O + R @ (np.array(a) * A1_M), A[k], atol=TOL, rtol=0)


def test_scale_is_a1_m(design, r_mid):
    psi, theta = DEG(-12.0), DEG(31.0)
    small = AnkleRig(design, r_mid, 0.05).compute_pose(psi, theta)
    big = AnkleRig(design, r_mid, 0.10).compute_pose(psi, theta)
    for name in ("platform", "passive", "limb1/distal", "limb4/slider"):
        np.testing.assert_allclose(np.asarray(big[name]["position"]),
                                   2.0 * np.asarray(small[name]["position"]), atol=TOL, rtol=0)
    assert big["limb1/distal"]["height"] == pytest.approx(2 * small["limb1/distal"]["height"], abs=TOL)
    assert small["passive"]["height"] == pytest.approx(r_mid * 0.05, abs=TOL)


def test_unreachable_pose_has_no_transforms(design, r_mid):
    lo, hi = reachable_r(design, DEG(40.0), 0.0)
    assert not lo < r_mid < hi  # psi = 40 deg is out of reach at the middle lift
    rig = AnkleRig(design, r_mid, A1_M)
    assert rig.compute_pose(DEG(40.0), 0.0) is None
    assert rig.compute_pose(DEG(20.0), 0.0) is not None


def test_trace_is_the_toe_with_gaps_where_the_path_does_not_assemble(design, r_mid):
    psi = np.radians([0.0, 10.0, 20.0, 40.0, 15.0, -5.0, -20.0])
    theta = np.radians([0.0, 20.0, 40.0, 0.0, -10.0, -30.0, -40.0])
    ok = [lo < r_mid < hi for lo, hi in (reachable_r(design, p, t) for p, t in zip(psi, theta, strict=True))]
    assert ok == [True, True, True, False, True, True, True]
    rig = AnkleRig(design, r_mid, A1_M)
    segs = rig.trace_segments(psi, theta)
    assert segs.shape == (4, 2, 3)  # 6 pairs, the two touching sample 3 are left out

    def toe(i):
        if not ok[i]:
            return None
        e = expected(design, r_mid, psi[i], theta[i])
        return e["O"] + e["R"] @ (np.array(TOE_LOCAL) * A1_M)

    want = [(toe(i), toe(i + 1)) for i in range(len(psi) - 1) if ok[i] and ok[i + 1]]
    np.testing.assert_allclose(segs, np.array(want), atol=1e-6)  # float32
    assert TOE_LOCAL == (FOOT_HALF_U, 0.0, FOOT_LIFT)
    assert rig.trace_segments([], []).shape == (0, 2, 3)


def test_camera_preset_frames_the_whole_machine(design, r_mid):
    cam = camera_preset(design, r_mid, A1_M)
    pos, look = np.array(cam["position"]), np.array(cam["look_at"])
    fwd = (look - pos) / np.linalg.norm(look - pos)
    right = np.cross(fwd, cam["up"])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    half = math.radians(cam["fov_deg"]) / 2
    rig = AnkleRig(design, r_mid, A1_M)
    pts = [np.array(p) * A1_M for p in rig.B]
    for sx in (-1, 1):
        for sy in (-1, 1):
            pts.append(np.array([sx * rig.base_half[0], sy * rig.base_half[1], rig.base_top]) * A1_M)
    for k in (1, 3):  # the rails' tops
        pts.append((rig.B[k] + [0.0, 0.0, rig.rail_hi]) * A1_M)
    for psi_deg, theta_deg in POSES_DEG:
        e = expected(design, r_mid, DEG(psi_deg), DEG(theta_deg))
        pts += list(e["P"]) + list(e["A"])
        for su in (-1, 1):
            for sv in (-1, 1):
                corner = np.array([su * FOOT_HALF_U, sv * FOOT_HALF_V, FOOT_LIFT]) * A1_M
                pts.append(e["O"] + e["R"] @ corner)
    for p in pts:  # inside a square viewport of the vertical field of view
        d = p - pos
        depth = d @ fwd
        assert depth > 0
        assert abs(math.atan2(d @ right, depth)) < half
        assert abs(math.atan2(d @ up, depth)) < half


# -- a running server --------------------------------------------------------------------


@pytest.fixture(scope="module")
def running():
    scene = AnkleScene(port=free_port(), a1_m=A1_M)
    scene.start()
    try:
        yield scene
    finally:
        scene.stop()


def handle(scene, key):
    return scene.rig.nodes[key].handle


def colour(h):
    return tuple(int(c) for c in h.color)


def node_tf(scene, key):
    h = handle(scene, key)
    return {"position": np.array(h.position), "wxyz": np.array(h.wxyz), "height": float(h.height)}


def test_set_pose_moves_the_nodes_on_the_server(running, design, r_mid):
    sc = running
    sc.set_design(design, r_mid)
    for psi_deg, theta_deg in POSES_DEG[1:] + POSES_DEG[:1]:
        psi, theta = DEG(psi_deg), DEG(theta_deg)
        sent = sc.poses_sent
        sc.set_pose(psi, theta)
        assert sc.poses_sent == sent + 1
        assert sc.current_pose() == (psi, theta) and sc.pose_ok
        e = expected(design, r_mid, psi, theta)
        plat = handle(sc, "platform")
        np.testing.assert_allclose(plat.position, e["O"], atol=TOL, rtol=0)
        np.testing.assert_allclose(quat_matrix(plat.wxyz), e["R"], atol=TOL, rtol=0)
        # the foot plate: a box 3.6 x 1.4 a1 on the platform frame, lifted 0.12 a1 along w
        foot = handle(sc, "platform/foot")
        np.testing.assert_allclose(e["O"] + e["R"] @ np.array(foot.position),
                                   e["O"] + FOOT_LIFT * A1_M * e["R"][:, 2], atol=TOL, rtol=0)
        np.testing.assert_allclose(quat_matrix(foot.wxyz), np.eye(3), atol=TOL)
        np.testing.assert_allclose(np.array(foot.dimensions)[:2],
                                   [2 * FOOT_HALF_U * A1_M, 2 * FOOT_HALF_V * A1_M], atol=TOL)
        for k, i in enumerate((1, 2, 3, 4)):
            link = "distal" if i in (1, 3) else "rod"
            assert_segment(node_tf(sc, f"limb{i}/{link}"), e["P"][k], e["A"][k])
            np.testing.assert_allclose(handle(sc, f"limb{i}/joint_p").position, e["P"][k], atol=TOL, rtol=0)
        assert_segment(node_tf(sc, "limb2/stroke"), e["B"][1], e["P"][1])
        assert colour(handle(sc, "platform/foot")) == FOOT


def test_unreachable_pose_keeps_the_last_good_one_and_turns_the_plate_red(running, design, r_mid):
    sc = running
    sc.set_design(design, r_mid)
    good = (DEG(10.0), DEG(20.0))
    sc.set_pose(*good)
    plat = handle(sc, "platform")
    before = np.array(plat.position), np.array(plat.wxyz)
    distal = np.array(handle(sc, "limb1/distal").position)
    assert colour(handle(sc, "platform/foot")) == FOOT

    bad = (DEG(40.0), 0.0)
    lo, hi = reachable_r(design, *bad)
    assert not lo < r_mid < hi
    sent = sc.poses_sent
    sc.set_pose(*bad)
    assert sc.poses_sent == sent + 1
    assert not sc.pose_ok and sc.current_pose() == bad and sc.shown_pose == good
    np.testing.assert_array_equal(plat.position, before[0])
    np.testing.assert_array_equal(plat.wxyz, before[1])
    np.testing.assert_array_equal(handle(sc, "limb1/distal").position, distal)
    assert colour(handle(sc, "platform/foot")) == BAD
    assert colour(handle(sc, "platform/plate")) == BAD

    back = (DEG(-5.0), DEG(-15.0))
    sc.set_pose(*back)
    assert sc.pose_ok and sc.shown_pose == back
    assert colour(handle(sc, "platform/foot")) == FOOT
    assert colour(handle(sc, "platform/plate")) == PLATFORM
    np.testing.assert_allclose(plat.position, expected(design, r_mid, *back)["O"], atol=TOL, rtol=0)

    # a lift at which theta = 85 deg does not assemble (but theta = 0 does)
    r_high = 5.6
    lo, hi = reachable_r(design, 0.0, DEG(85.0))
    assert not lo < r_high < hi
    lo0, hi0 = reachable_r(design, 0.0, 0.0)
    assert lo0 < r_high < hi0
    sc.set_design(design, r_high)
    sc.set_pose(0.0, 0.0)
    plat = handle(sc, "platform")  # redrawn: new nodes
    np.testing.assert_allclose(plat.position, (0.0, 0.0, r_high * A1_M), atol=TOL)
    sc.set_pose(0.0, DEG(85.0))
    assert not sc.pose_ok and colour(handle(sc, "platform/foot")) == BAD
    np.testing.assert_allclose(plat.position, (0.0, 0.0, r_high * A1_M), atol=TOL)
    np.testing.assert_allclose(quat_matrix(plat.wxyz), np.eye(3), atol=TOL)
    sc.set_pose(0.0, DEG(30.0))
    assert sc.pose_ok and colour(handle(sc, "platform/foot")) == FOOT
    sc.set_design(design, r_mid)


def test_set_design_where_nothing_assembles_hides_the_moving_parts(running, design, r_mid):
    sc = running
    sc.set_pose(DEG(5.0), DEG(5.0))
    r_low = 1.0  # below every RRR limb's reach (eq. 8)
    assert not reachable_r(design, DEG(5.0), DEG(5.0))[0] < r_low
    assert not reachable_r(design, 0.0, 0.0)[0] < r_low
    sc.set_design(design, r_low)
    assert sc.shown_pose is None and not sc.pose_ok
    assert handle(sc, "moving").visible is False
    assert colour(handle(sc, "platform/foot")) == BAD
    sc.set_design(design, r_mid)  # the requested pose assembles again: shown, not red
    assert sc.shown_pose == (DEG(5.0), DEG(5.0)) and sc.pose_ok
    assert handle(sc, "moving").visible is True
    assert colour(handle(sc, "platform/foot")) == FOOT
    np.testing.assert_allclose(handle(sc, "platform").position,
                               expected(design, r_mid, DEG(5.0), DEG(5.0))["O"], atol=TOL, rtol=0)


@dataclass
class StandInSamples:
    """A foot-plate motion: ``pose_at(t_s) -> (psi_rad, theta_rad)``."""

    period_s: float = 2.0

    def pose_at(self, t_s):
        w = 2 * math.pi * t_s / self.period_s
        return DEG(15.0) * math.sin(w), DEG(30.0) * math.cos(w)


@dataclass
class StandInFrame:
    """The player's frame as the ankle scene reads it: ``q = (theta, psi, 0)``."""

    t_s: float
    samples: StandInSamples

    @property
    def q(self):
        psi, theta = self.samples.pose_at(self.t_s)
        return theta, psi, 0.0


def test_show_frame_plays_the_samples(running, design, r_mid):
    sc = running
    sc.set_design(design, r_mid)
    samples = StandInSamples()
    sent = sc.poses_sent
    for t in (0.1, 0.45, 1.3):
        sc.show_frame(StandInFrame(t, samples))
        want = samples.pose_at(t)
        assert sc.current_pose() == want
        np.testing.assert_allclose(handle(sc, "platform").position, expected(design, r_mid, *want)["O"],
                                   atol=TOL, rtol=0)
    assert sc.poses_sent == sent + 3


def test_set_path_draws_and_clears_the_trace(running, design, r_mid):
    sc = running
    sc.set_design(design, r_mid)
    t = np.linspace(0, 2 * math.pi, 50)
    sc.set_path(np.radians(15.0) * np.sin(t), np.radians(30.0) * np.cos(t))
    h = handle(sc, "trace")
    assert np.asarray(h.points).shape == (49, 2, 3)
    sc.set_path(None, None)
    assert "trace" not in sc.rig.nodes
    sc.set_path([], [])
    assert "trace" not in sc.rig.nodes
    with pytest.raises(ValueError):
        sc.set_path([0.0, 0.1], [0.0])


# -- lifecycle ------------------------------------------------------------------------------


def test_state_set_before_start_is_drawn_on_start_and_kept_after_stop(design):
    r = 4.6
    pose = (DEG(-8.0), DEG(22.0))
    port = free_port()
    sc = AnkleScene(port=port, a1_m=0.05)
    assert not sc.started and sc.port is None and sc.server is None
    assert "a1 = 50 mm" in sc.legend_md and "0.18 m" in sc.legend_md
    sc.set_design(design, r)
    t = np.linspace(0, 1, 20)
    sc.set_path(np.radians(10.0) * t, np.radians(-30.0) * t)
    sc.set_pose(*pose)
    assert sc.poses_sent == 0 and sc.current_pose() == pose and sc.rig.nodes == {}
    try:
        ports = []
        threads = [threading.Thread(target=lambda: ports.append(sc.start())) for _ in range(4)]
        for th in threads:
            th.start()
        for th in threads:
            th.join(30)
        assert ports == [port] * 4 and sc.started and sc.port == port
        server = sc.server
        assert sc.start() == port and sc.server is server  # idempotent
        from app.viewer.base import upstream_headers

        page = httpx.get(f"http://127.0.0.1:{port}/", headers=upstream_headers(), timeout=30)
        assert page.status_code == 200
        assert httpx.get(f"http://127.0.0.1:{port}/", timeout=30).status_code == 403  # only the proxy
        assert sc.r == r
        e = expected(design, r, *pose, a1_m=0.05)
        np.testing.assert_allclose(handle(sc, "platform").position, e["O"], atol=TOL, rtol=0)
        np.testing.assert_allclose(quat_matrix(handle(sc, "platform").wxyz), e["R"], atol=TOL, rtol=0)
        assert np.asarray(handle(sc, "trace").points).shape == (19, 2, 3)
        assert sc.poses_sent == 0  # drawing on start is not a set_pose
        sc.set_pose(DEG(3.0), DEG(4.0))
        assert sc.poses_sent == 1
    finally:
        sc.stop()
    assert not sc.started and sc.port is None and sc.server is None
    sc.stop()  # twice is fine
    sc.set_pose(DEG(1.0), DEG(2.0))
    sc.set_design(design, mid_r(design))
    assert sc.poses_sent == 1 and sc.current_pose() == (DEG(1.0), DEG(2.0)) and sc.pose_ok
    assert sc.shown_pose == (DEG(1.0), DEG(2.0))


def test_bad_arguments():
    with pytest.raises(ValueError):
        AnkleScene(a1_m=0.0)
    sc = AnkleScene()
    with pytest.raises(TypeError):
        sc.set_design(TABLE2_LAMBDAS, 5.0)
    with pytest.raises(ValueError):
        sc.set_design(make_design(TABLE2_LAMBDAS), float("nan"))
    sc.set_pose(float("nan"), 0.0)  # a player never crashes on a bad sample: not assembled
    assert not sc.pose_ok and sc.shown_pose == (0.0, 0.0)
