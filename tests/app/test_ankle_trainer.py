"""The ankle trainer: (theta, psi) exercises checked sample by sample against the ROM, the
inverse kinematics and a k threshold (robot/ankle/validation.py, POST /api/ankle/validate)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robot import InputError, ankle
from robot.ankle import exercises as ax
from robot.ankle import validation as av
from robot.ankle.kinematics import mechanism_points

DESIGN = ankle.make_design(ankle.TABLE2_LAMBDAS)
WIDE = ax.AnkleROM(-45.0, 45.0, -85.0, 85.0)
#: for tests about the other checks: rates no path of theirs reaches
ANY_RATE = {"max_speed_dps": 1000.0, "max_accel_dps2": 100000.0}
CHECK_NAMES = ["rom", "ik", "k_min", "speed", "acceleration"]


# --------------------------------------------------------------------------------------
# an app with the trainer's routes (whether or not create_app includes them yet)
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tclient(tmp_path_factory):
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("ankle-data"), enable_viewer=False))
    with TestClient(app) as c:
        yield c


def _field(resp) -> str:
    assert resp.status_code == 422, resp.text[:500]
    return resp.json()["detail"][0]["field"]


# --------------------------------------------------------------------------------------
# numerics
# --------------------------------------------------------------------------------------
def test_an_ellipse_inside_the_task_workspace_passes_every_check():
    path = ax.ellipse_path([0, 0], [30, 12], 4.0)
    rep = av.validate_path(DESIGN, path)
    assert rep.valid and rep.ok.all()
    assert [c.name for c in rep.checks] == CHECK_NAMES
    assert all(c.ok and c.count == 0 for c in rep.checks)
    assert rep.violations == ()
    assert all(r is None for r in rep.reasons)
    assert rep.r == pytest.approx(ankle.mid_r(DESIGN))
    # Table 2's design: k spans about 0.61..0.82 over the task workspace
    assert 0.6 < float(np.min(rep.k)) < float(np.max(rep.k)) < 0.83


def test_the_ellipse_timing_starts_and_ends_at_rest_and_closes():
    path = ax.ellipse_path([5, -3], [20, 10], 4.0, cycles=2, sample_hz=100)
    assert path.duration_s == pytest.approx(2 * 4.0 + 2.0)  # cycles * period + ramp (period / 2)
    th, ps = np.degrees(path.theta_rad), np.degrees(path.psi_rad)
    assert th[0] == pytest.approx(25.0) and ps[0] == pytest.approx(-3.0)
    assert th[-1] == pytest.approx(25.0) and ps[-1] == pytest.approx(-3.0, abs=1e-9)
    v = np.hypot(np.diff(th), np.diff(ps)) * 100  # deg/s
    assert v[0] < 0.05 and v[-1] < 0.05 and v.max() > 20
    # the semi-axes are reached
    assert th.max() == pytest.approx(25.0, abs=1e-6) and th.min() == pytest.approx(-15.0, abs=1e-3)
    assert ps.max() == pytest.approx(7.0, abs=1e-3) and ps.min() == pytest.approx(-13.0, abs=1e-3)


def test_the_vectorised_ik_and_k_agree_with_the_pose_by_pose_functions():
    path = ax.line_path([-35, -15], [38, 18], 3.0, sample_hz=20)
    rep = av.validate_path(DESIGN, path, **ANY_RATE)
    assert rep.valid
    for i in range(0, len(path), 7):
        j = ankle.inverse_kinematics(DESIGN, rep.r, path.psi_rad[i], path.theta_rad[i])
        assert rep.joints[i] == pytest.approx([j.alpha1_rad, j.q2, j.alpha3_rad, j.q4], abs=1e-12)
        li = ankle.local_index(DESIGN, rep.r, path.psi_rad[i], path.theta_rad[i])
        assert rep.k[i] == pytest.approx(li.k, abs=1e-12)
        assert rep.case[i] == li.case


def test_reachability_agrees_with_a_brute_force_over_single_poses():
    theta = np.linspace(-85, 85, 35)
    psi = np.linspace(-45, 45, 31)
    T, P = np.meshgrid(theta, psi)
    path = ax.samples_path(T.ravel(), P.ravel())
    for r in (ankle.mid_r(DESIGN), 4.3):
        rep = av.validate_path(DESIGN, path, r=r, rom=WIDE)
        for i in range(len(path)):
            try:
                ankle.inverse_kinematics(DESIGN, r, path.psi_rad[i], path.theta_rad[i])
                ok = True
            except InputError:
                ok = False
            assert bool(rep.reachable[i]) == ok, (i, T.ravel()[i], P.ravel()[i])
        assert (~rep.reachable).any() and rep.reachable.any()


def test_the_reachable_lift_interval_matches_the_scalar_function():
    rng = np.random.default_rng(3)
    th = np.radians(rng.uniform(-80, 80, 200))
    ps = np.radians(rng.uniform(-45, 45, 200))
    lo, hi = av.reachable_r_intervals(DESIGN, ps, th)
    for i in range(200):
        a, b = ankle.reachable_r(DESIGN, ps[i], th[i])
        assert lo[i] == pytest.approx(a) and hi[i] == pytest.approx(b)


def test_a_path_beyond_the_rom_fails_at_the_first_sample_outside_with_the_reason():
    path = ax.ellipse_path([0, 0], [45, 12], 4.0)
    rep = av.validate_path(DESIGN, path, **ANY_RATE)
    assert not rep.valid
    outside = np.flatnonzero(np.abs(np.degrees(path.theta_rad)) > 40 + 1e-9)
    assert rep.check("rom").first_index == int(outside[0]) == 0
    assert rep.check("rom").count == outside.size
    assert np.array_equal(rep.failing_indices, outside)
    assert rep.reasons[0].startswith("rom: theta 45.0 deg beyond the ROM limit 40 deg")
    v = rep.violations[0]
    assert v.check == "rom" and v.start_index == 0 and v.value == pytest.approx(5.0)
    # the mechanism reaches it: only the ROM fails
    assert rep.check("ik").ok and rep.check("k_min").ok


def test_a_path_through_low_k_fails_with_the_samples_below_the_threshold():
    path = ax.line_path([0, 0], [75, 30], 4.0)
    rep = av.validate_path(DESIGN, path, rom=WIDE, k_min=0.5, **ANY_RATE)
    assert not rep.valid and rep.check("rom").ok and rep.check("ik").ok
    k = np.array([ankle.local_index(DESIGN, rep.r, p, t).k
                  for p, t in zip(path.psi_rad, path.theta_rad, strict=True)])
    low = np.flatnonzero(k < 0.5)
    assert low.size > 0
    assert np.array_equal(rep.failing_indices, low)
    c = rep.check("k_min")
    assert c.first_index == int(low[0]) and c.worst == pytest.approx(k.min())
    assert rep.reasons[low[0]].startswith("k_min: transmission index k = ")
    v = [x for x in rep.violations if x.check == "k_min"][0]
    assert v.start_index == int(low[0]) and "below the threshold 0.5" in v.message
    # a lower threshold passes the same path
    assert av.validate_path(DESIGN, path, rom=WIDE, k_min=0.2, **ANY_RATE).valid


def test_an_unreachable_pose_fails_naming_the_limb_and_the_lift_that_would_reach_it():
    path = ax.line_path([0, 0], [0, 40], 4.0)
    rep = av.validate_path(DESIGN, path, rom=WIDE)
    assert not rep.valid and rep.check("rom").ok
    bad = np.flatnonzero(~rep.reachable)
    assert bad.size and rep.check("ik").first_index == int(bad[0])
    i = int(bad[0])
    assert rep.failed_limbs[i].tolist() == [False, True, False, False]  # limb 2, the rod
    assert "limb 2 (P-S-S, eq. 5) cannot assemble" in rep.reasons[i]
    assert np.isnan(rep.joints[i]).all() and np.isnan(rep.k[i])
    lo, hi = ankle.reachable_r(DESIGN, path.psi_rad[i], path.theta_rad[i])
    assert f"{lo:.4g} < r < {hi:.4g}" in rep.reasons[i]
    v = [x for x in rep.violations if x.check == "ik"][0]
    assert v.start_index == i and v.worst_index == len(path) // 2  # psi 40 deg, the farthest
    assert "unreachable" in v.message
    # at a lower lift the same path assembles (psi 40 deg needs r below 4.32)
    assert av.validate_path(DESIGN, path, r=4.0, rom=WIDE).check("ik").ok


def test_an_orientation_no_lift_reaches_is_said_so():
    path = ax.samples_path([0.0, 0.0], [0.0, 60.0], [0.0, 2.0])
    rep = av.validate_path(DESIGN, path, rom=ax.AnkleROM(-70, 70, -40, 40), **ANY_RATE)
    assert not rep.reachable[1]
    assert "no lift r reaches this orientation" in rep.reasons[1]
    assert rep.violations[0].value is None


def test_the_checks_stack_on_one_sample():
    path = ax.samples_path([0, 50], [0, 45], [0, 2])  # outside the default ROM and unreachable
    rep = av.validate_path(DESIGN, path, **ANY_RATE)
    assert rep.reasons[0] is None
    assert rep.reasons[1].startswith("rom: ") and "; ik: " in rep.reasons[1]


def test_freeform_paths_are_smoothed_through_their_waypoints():
    pts = [[0, 0], [25, 8], [10, -12], [-20, -5]]
    path = ax.freeform_path(pts, 5.0, closed=True)
    rep = av.validate_path(DESIGN, path)
    assert rep.valid
    th, ps = np.degrees(path.theta_rad), np.degrees(path.psi_rad)
    for t, p in pts:  # the curve passes through every waypoint
        assert np.min(np.hypot(th - t, ps - p)) < 0.6
    assert th[0] == pytest.approx(0, abs=1e-9) and th[-1] == pytest.approx(0, abs=1e-9)


@pytest.mark.parametrize("call, field", [
    (lambda: ax.samples_path([0, 1, 2], [0, 1]), "trajectory.psi_deg"),
    (lambda: ax.samples_path([0, 95], [0, 1]), "trajectory.theta_deg[1]"),
    (lambda: ax.samples_path([0, 1], [0, float("nan")]), "trajectory.psi_deg[1]"),
    (lambda: ax.samples_path([0, 1], [0, 1], [1.0, 1.0]), "trajectory.t_s[1]"),
    (lambda: ax.AnklePath(np.array([0.0, 1.0]), np.zeros(2), np.array([0.0, np.nan])),
     "trajectory.psi_rad[1]"),
    (lambda: ax.ellipse_path([0, 0], [0, 0], 4.0), "trajectory.radii_deg"),
    (lambda: ax.ellipse_path([0, 0], [10, 5], 4.0, sample_hz=1000, cycles=100), "sample_hz"),
    (lambda: ax.line_path([1, 2], [1, 2], 4.0), "trajectory.end_deg"),
    (lambda: ax.freeform_path([[0, 0], [0, 0], [5, 5]], 3.0), "trajectory.waypoints_deg[1]"),
    (lambda: ax.freeform_path([[0, 0], [5, 5], [0, 0]], 3.0, closed=True), "trajectory.waypoints_deg[0]"),
    (lambda: ax.AnkleROM(10, 0), "psi_min_deg"),
    (lambda: ax.AnkleROM(theta_max_deg=120), "theta_max_deg"),
    (lambda: av.validate_path(DESIGN, ax.samples_path([0, 1], [0, 1]), k_min=1.5), "k_min"),
    (lambda: av.validate_path(DESIGN, ax.samples_path([0, 1], [0, 1]), r=float("inf")), "r"),
])
def test_bad_input_is_refused_naming_the_field(call, field):
    with pytest.raises(InputError) as e:
        call()
    assert e.value.field == field


def test_mechanism_points_hold_the_design_lengths():
    path = ax.ellipse_path([0, 0], [30, 12], 4.0, sample_hz=10)
    m = mechanism_points(DESIGN, ankle.mid_r(DESIGN), path.psi_rad, path.theta_rad)
    n = len(path)
    assert m["P"].shape == (n, 4, 3) and m["A"].shape == (n, 4, 3) and m["B"].shape == (4, 3)
    for k, l1, l2 in ((0, DESIGN.l11, DESIGN.l21), (2, DESIGN.l11, DESIGN.l21)):
        assert np.linalg.norm(m["P"][:, k] - m["B"][k], axis=-1) == pytest.approx(np.full(n, l1))
        assert np.linalg.norm(m["A"][:, k] - m["P"][:, k], axis=-1) == pytest.approx(np.full(n, l2))
    for k in (1, 3):  # sliders on vertical rails, rods of length l22
        assert m["P"][:, k, :2] == pytest.approx(np.broadcast_to(m["B"][k, :2], (n, 2)))
        assert np.linalg.norm(m["A"][:, k] - m["P"][:, k], axis=-1) == pytest.approx(np.full(n, DESIGN.l22))
    # the plate: A1 - O' = u (a1 = 1), A2 - O' = lambda1 v
    assert m["A"][:, 0] - m["O"] == pytest.approx(m["axes"][:, 0])
    assert m["A"][:, 1] - m["O"] == pytest.approx(DESIGN.lambda1 * m["axes"][:, 1])


def test_a_long_path_is_checked_in_one_batch_with_the_per_pose_answer_at_every_sample():
    """33 001 samples are checked together (the batch layer); its per-sample k equals the
    one-pose-at-a-time ``local_index`` on a spread of samples.  How long it takes is a
    benchmark figure (``python -m bench ankle``), not a test's."""
    path = ax.ellipse_path([0, 0], [30, 12], 60.0, cycles=5, sample_hz=100)  # 33 001 samples
    rep = av.validate_path(DESIGN, path)
    assert rep.valid and len(path) > 30_000
    assert len(rep.k) == len(path)
    for i in np.linspace(0, len(path) - 1, 7).astype(int):
        one = ankle.local_index(DESIGN, rep.r, path.psi_rad[i], path.theta_rad[i])
        assert rep.k[i] == pytest.approx(float(one.k), abs=1e-12), i


# --------------------------------------------------------------------------------------
# REST
# --------------------------------------------------------------------------------------
ELLIPSE = {"kind": "ellipse", "center_deg": [0, 0], "radii_deg": [30, 12], "period_s": 4}


def test_rest_a_valid_ellipse(tclient):
    r = tclient.post("/api/ankle/validate", json={"trajectory": ELLIPSE})
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["valid"] is True and d["failing"] == [] and d["violations"] == []
    assert [c["name"] for c in d["checks"]] == CHECK_NAMES
    s = d["samples"]
    n = len(s["t_s"])
    assert n == 301 and len(s["k"]) == n and all(s["ok"]) and all(x is None for x in s["reason"])
    assert s["theta_deg"][0] == pytest.approx(30.0) and min(s["k"]) > 0.6
    assert d["r"] == pytest.approx(ankle.mid_r(DESIGN)) and d["k_min"] == 0.5
    assert d["rom"] == {"psi_min_deg": -20.0, "psi_max_deg": 20.0, "theta_min_deg": -40.0,
                        "theta_max_deg": 40.0}
    assert "geometry" not in d or d["geometry"] is None


def test_rest_geometry_for_the_animation(tclient):
    r = tclient.post("/api/ankle/validate", json={"trajectory": ELLIPSE, "include_geometry": True,
                                                  "sample_hz": 10})
    g = r.json()["geometry"]
    assert len(g["A"]) == len(r.json()["samples"]["t_s"]) and len(g["A"][0]) == 4
    assert len(g["B"]) == 4 and len(g["axes"][0]) == 3


def test_rest_a_path_beyond_the_rom_names_the_samples_and_the_reason(tclient):
    body = {"trajectory": {"theta_deg": [0, 20, 44, 20, 0], "psi_deg": [0, 5, 5, 5, 0]},
            "sample_hz": 1, **ANY_RATE}
    d = tclient.post("/api/ankle/validate", json=body).json()
    assert d["valid"] is False and d["failing"] == [2]
    v = d["violations"][0]
    assert v["check"] == "rom" and v["index"] == 2 and v["end_index"] == 2
    assert v["value"] == pytest.approx(4.0) and "leave the patient's ROM" in v["message"]
    assert d["samples"]["reason"][2].startswith("rom: theta 44.0 deg")
    assert d["samples"]["t_s"] == pytest.approx([0, 1, 2, 3, 4])  # 1 / sample_hz apart


def test_rest_an_unreachable_pose_fails_with_its_index(tclient):
    body = {"trajectory": {"theta_deg": [0, 0, 0], "psi_deg": [0, 20, 40], "t_s": [0, 1, 2]},
            "rom": {"psi_min_deg": -45, "psi_max_deg": 45}}
    d = tclient.post("/api/ankle/validate", json=body).json()
    assert d["valid"] is False and d["failing"] == [2]
    v = d["violations"][0]
    assert v["check"] == "ik" and v["index"] == 2 and v["t_s"] == 2
    assert "limb 2 (P-S-S) cannot assemble" in v["message"]
    s = d["samples"]
    assert s["reachable"] == [True, True, False]
    assert s["alpha1_deg"][2] is None and s["k"][2] is None and s["case"][2] == 0
    assert s["r_reachable_max"][2] == pytest.approx(4.3228, abs=1e-3)
    # the lift that reaches it
    d2 = tclient.post("/api/ankle/validate", json={**body, "r": 4.1}).json()
    assert d2["valid"] is True and d2["r"] == 4.1


def test_rest_a_low_k_pose_fails_with_its_index(tclient):
    body = {"trajectory": {"kind": "line", "start_deg": [0, 0], "end_deg": [75, 30], "duration_s": 4},
            "rom": {"psi_min_deg": -45, "psi_max_deg": 45, "theta_min_deg": -85, "theta_max_deg": 85},
            "k_min": 0.5, **ANY_RATE}
    d = tclient.post("/api/ankle/validate", json=body).json()
    assert d["valid"] is False
    kv = [v for v in d["violations"] if v["check"] == "k_min"]
    assert len(kv) == 1
    k = np.array(d["samples"]["k"], dtype=float)
    low = np.flatnonzero(k < 0.5)
    assert kv[0]["index"] == low[0] and kv[0]["end_index"] == low[-1]
    assert kv[0]["value"] == pytest.approx(k.min()) and kv[0]["limit"] == 0.5
    assert d["failing"] == low.tolist()


def test_rest_freeform(tclient):
    body = {"trajectory": {"kind": "freeform", "waypoints_deg": [[0, 0], [20, 10], [-10, 5]],
                           "duration_s": 3, "closed": True}}
    d = tclient.post("/api/ankle/validate", json=body).json()
    assert d["valid"] is True and d["trajectory"]["kind"] == "freeform"


@pytest.mark.parametrize("body, field", [
    ({"lambdas": [1, 1, 2, 5, 4], "trajectory": ELLIPSE}, "lambdas"),
    ({"lambdas": [2.0, 1, 2, 5, 4, 1.5], "trajectory": ELLIPSE}, "lambdas[0]"),
    ({"trajectory": {"theta_deg": [0, 95], "psi_deg": [0, 0]}}, "trajectory.theta_deg.1"),
    ({"trajectory": {"theta_deg": [0, 5, 6], "psi_deg": [0, 0]}}, "trajectory.psi_deg"),
    ({"trajectory": {"kind": "spiral", "theta_deg": [0, 1]}}, "trajectory"),
    ({"trajectory": {**ELLIPSE, "radii_deg": [-5, 3]}}, "trajectory.radii_deg.0"),
    ({"trajectory": {**ELLIPSE, "period_s": 0}}, "trajectory.period_s"),
    ({"trajectory": ELLIPSE, "k_min": 1.5}, "k_min"),
    ({"trajectory": ELLIPSE, "r": -1}, "r"),
    ({"trajectory": ELLIPSE, "rom": {"psi_min_deg": 10, "psi_max_deg": 0}}, "rom.psi_min_deg"),
    ({"trajectory": ELLIPSE, "rom": {"theta_max_deg": "40"}}, "rom.theta_max_deg"),
    ({"trajectory": ELLIPSE, "colour": "red"}, "colour"),
    ({"trajectory": {**ELLIPSE, "period_s": 3600, "cycles": 1000}}, "trajectory"),
    ({"trajectory": {**ELLIPSE, "period_s": 300}, "sample_hz": 1000}, "sample_hz"),
    ({}, "trajectory"),
])
def test_rest_bad_input_is_a_422_naming_the_field(tclient, body, field):
    got = _field(tclient.post("/api/ankle/validate", json=body))
    assert got.replace("[", ".").replace("]", "") == field.replace("[", ".").replace("]", "")


def test_rest_the_trainer_map_at_a_lift_and_a_wider_box(tclient):
    body = {"r": 4.5, "psi_min_deg": -40, "psi_max_deg": 40, "n_psi": 17, "n_theta": 9}
    d = tclient.post("/api/ankle/trainer-map", json=body).json()
    assert d["r"] == 4.5 and len(d["k"]) == 17 and len(d["k"][0]) == 9
    flat = [v for row in d["k"] for v in row]
    assert None in flat and d["unreachable"] == flat.count(None)
    assert d["k_min"] == pytest.approx(min(v for v in flat if v is not None))
    # at psi = 0 it equals the pose-by-pose index
    mid = d["k"][8][4]
    assert mid == pytest.approx(ankle.local_index(DESIGN, 4.5, 0.0, 0.0).k)
    assert _field(tclient.post("/api/ankle/trainer-map", json={"theta_min_deg": 5,
                                                                "theta_max_deg": 0})) == "theta_min_deg"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(center=st.lists(st.floats(-120, 120), min_size=2, max_size=2),
       radii=st.lists(st.floats(-5, 120), min_size=2, max_size=2),
       period=st.floats(-1, 50), r=st.one_of(st.none(), st.floats(-1, 12)),
       kmin=st.floats(-0.5, 1.5))
def test_rest_never_answers_500(tclient, center, radii, period, r, kmin):
    body = {"trajectory": {"kind": "ellipse", "center_deg": center, "radii_deg": radii,
                           "period_s": period}, "k_min": kmin, "sample_hz": 10}
    if r is not None:
        body["r"] = r
    resp = tclient.post("/api/ankle/validate", json=body)
    assert resp.status_code in (200, 422), resp.text[:500]
    if resp.status_code == 200:
        d = resp.json()
        assert d["valid"] == (d["failing"] == [])
        assert all((x is None) == ok for x, ok in zip(d["samples"]["reason"], d["samples"]["ok"],
                                                       strict=True))
        assert math.isfinite(d["r"])


def test_the_plate_speed_and_acceleration_are_exact_and_agree_with_finite_differences():
    """Formula paths carry their exact rates; a 1 kHz finite difference of the samples
    agrees; the limits fail at the samples where the rate passes them."""
    path = ax.ellipse_path([0, 0], [30, 12], 4.0, sample_hz=1000)
    v, a = path.rates()
    q = np.stack([path.theta_rad, path.psi_rad], -1)
    fd_v = np.gradient(q, path.t_s, axis=0)
    fd_a = np.gradient(fd_v, path.t_s, axis=0)
    assert np.abs(np.degrees(v - fd_v))[1:-1].max() < 1e-3
    assert np.abs(np.degrees(a - fd_a))[2:-2].max() < 0.05
    rep = av.validate_path(DESIGN, path)
    sp = rep.check("speed")
    assert sp.ok and sp.worst == pytest.approx(30 * 2 * math.pi / 4, rel=1e-9)  # a omega
    assert rep.check("acceleration").ok
    tight = av.validate_path(DESIGN, path, max_speed_dps=45.0)
    bad = np.degrees(np.abs(v)).max(axis=1) > 45.0
    assert not tight.valid and np.array_equal(tight.failing_indices, np.flatnonzero(bad))
    assert tight.check("speed").first_index == int(np.flatnonzero(bad)[0])
    assert "move the plate too fast: theta speed" in tight.violations[0].message
    assert tight.reasons[int(np.flatnonzero(bad)[0])].startswith("speed: theta ")
    # played twice as fast: twice the speed, four times the acceleration
    fast = path.time_scaled(2.0)
    v2, a2 = fast.rates()
    assert np.allclose(fast.t_s, path.t_s / 2) and np.allclose(v2, 2 * v) and np.allclose(a2, 4 * a)
    assert av.validate_path(DESIGN, fast).check("speed").worst == pytest.approx(2 * sp.worst)
    # given samples: the rates of the played clamped spline (at rest at both ends; the
    # end condition fades within a few samples)
    t = np.linspace(0, 4, 401)
    s = ax.samples_path(20 * np.sin(t), np.zeros_like(t), t)
    vs, _ = s.rates()
    assert np.degrees(vs[10:-10, 0]) == pytest.approx(20 * np.cos(t[10:-10]), abs=0.02)
    assert np.degrees(vs[[0, -1], 0]) == pytest.approx(0.0, abs=1e-9)


def test_a_too_fast_exercise_fails_speed_and_acceleration():
    rep = av.validate_path(DESIGN, ax.ellipse_path([0, 0], [30, 12], 0.5))
    assert not rep.valid and rep.check("rom").ok and rep.check("ik").ok
    assert not rep.check("speed").ok and not rep.check("acceleration").ok
    line = av.validate_path(DESIGN, ax.line_path([-30, 0], [30, 15], 1.0, sample_hz=400))
    # min-jerk: peak 1.875 * 60 deg / 0.5 s = 225 deg/s for theta
    assert line.check("speed").worst == pytest.approx(1.875 * 60 / 0.5, rel=1e-6)


def test_rest_a_tiny_period_is_refused_for_speed(tclient):
    body = {"trajectory": {**ELLIPSE, "period_s": 0.1, "cycles": 1000}}  # the shortest period
    d = tclient.post("/api/ankle/validate", json=body).json()
    assert d["valid"] is False
    r = tclient.post("/api/ankle/validate",
                     json={"trajectory": {**ELLIPSE, "period_s": 0.01, "cycles": 1000}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "trajectory.period_s"
    assert "0.1 <= period_s" in r.json()["detail"][0]["allowed"]
    failed = {c["name"] for c in d["checks"] if not c["ok"]}
    assert {"speed", "acceleration"} <= failed
    for field, value in (("max_speed_dps", 0), ("max_speed_dps", 2000), ("max_accel_dps2", -1)):
        r = tclient.post("/api/ankle/validate", json={"trajectory": ELLIPSE, field: value})
        assert r.status_code == 422 and r.json()["detail"][0]["field"] == field
