"""The ankle trainer's lift exercised (issue 17 item 5): exercises in theta, psi and r,
validated at each sample's own r, and the absolute size a1 a setting.

The oracle assembles the mechanism by its loop closure at each sample's r with scipy
(root finding on the limbs' length constraints from the points of seed 003 section 3),
not with the trainer's inverse kinematics (eq. 5-8); the lift's r(t), speed and
acceleration are computed here from the minimum-jerk formula, not from the trainer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from robot import InputError, ankle
from robot.ankle import exercises as ax
from robot.ankle import lift as al
from robot.ankle import validation as av

DESIGN = ankle.make_design(ankle.TABLE2_LAMBDAS)
R_LO, R_HI = ankle.feasible_r_range(DESIGN)
ANY_RATE = {"max_speed_dps": 1000.0, "max_accel_dps2": 100000.0}
WIDE = ax.AnkleROM(-45.0, 45.0, -85.0, 85.0)
LIFT_CHECKS = ["lift", "lift_speed", "lift_acceleration"]


# --------------------------------------------------------------------------------------
# the oracle: loop closure at (r, psi, theta), scipy root finding
# --------------------------------------------------------------------------------------
def _frame(r, psi, theta):
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(theta), math.sin(theta)
    Rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    Ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    R = Rx @ Ry
    x = np.array([1.0, 0.0, 0.0])
    v = R[:, 1]
    w0 = np.cross(x, v)  # the P joint's direction, normal to x and the PR limb's R axis
    return R[:, 0], v, w0, r * w0


def oracle_assembles(d, r, psi, theta):
    """(assembles, margin, joints): every limb closes its loop.  RRR limbs 1, 3: the
    proximal link (l11) turns in the bracket plane (x, w0) about B_i; a root alpha of
    |A_i - P_i(alpha)|^2 - l21^2 exists (min < 0 < max over the circle), with the
    platform joint above the base joint along w0.  P-S-S limbs 2, 4: a slider along z
    from B_i with |A_i - P_i(q)| = l22, the slider below A_i.  ``margin``: how far the
    nearest verdict is from flipping (ambiguous samples are left out)."""
    u, v, w0, o = _frame(r, psi, theta)
    x = np.array([1.0, 0.0, 0.0])
    margin, joints, ok = math.inf, {}, True
    for i, A, B in ((1, o + u, np.array([d.b1, 0, 0])), (3, o - u, np.array([-d.b1, 0, 0]))):
        def f(a, A=A, B=B):
            return float(np.sum((A - B - d.l11 * (math.cos(a) * x + math.sin(a) * w0)) ** 2)
                         - d.l21 ** 2)
        grid = np.linspace(-math.pi, math.pi, 721)
        vals = np.array([f(a) for a in grid])
        j = int(np.argmin(vals))
        lo = minimize_scalar(f, bounds=(grid[max(j - 1, 0)], grid[min(j + 1, 720)]), method="bounded",
                             options={"xatol": 1e-12}).fun
        jm = int(np.argmax(vals))
        hi = -minimize_scalar(lambda a, f=f: -f(a), bounds=(grid[max(jm - 1, 0)], grid[min(jm + 1, 720)]),
                              method="bounded", options={"xatol": 1e-12}).fun
        above = float(np.dot(A - B, w0))
        margin = min(margin, abs(lo), abs(hi), abs(above))
        closes = lo < 0 < hi and above > 0
        ok &= closes
        if closes:  # the roots (two elbows)
            roots = []
            for k in range(720):
                if vals[k] == 0 or vals[k] * vals[k + 1] < 0:
                    roots.append(brentq(f, grid[k], grid[k + 1], xtol=1e-13))
            joints[i] = roots
    for i, A, B in ((2, o + d.a2 * v, np.array([0, d.b2, 0])), (4, o - d.a2 * v, np.array([0, -d.b2, 0]))):
        def g(q, A=A, B=B):
            return float(np.sum((A - B - np.array([0, 0, q])) ** 2) - d.l22 ** 2)
        top = float(A[2])
        margin = min(margin, abs(g(top)))
        if g(top) < 0:
            joints[i] = brentq(g, top - 2 * d.l22 - 1.0, top, xtol=1e-13)
        else:
            ok = False
    return ok, margin, joints


def _minjerk(u):
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def _minjerk_d(u):
    return 30 * u**2 - 60 * u**3 + 30 * u**4


def _minjerk_dd(u):
    return 60 * u - 180 * u**2 + 120 * u**3


# --------------------------------------------------------------------------------------
# r-varying validation against the brute force
# --------------------------------------------------------------------------------------
def _check_against_oracle(path, rep):
    r = np.asarray(rep.r_a1)
    agree = checked = 0
    seen = set()
    for i in range(0, len(path), 3):
        ok, margin, joints = oracle_assembles(DESIGN, float(r[i]), float(path.psi_rad[i]),
                                              float(path.theta_rad[i]))
        if margin < 1e-7:
            continue
        checked += 1
        seen.add(ok)
        assert bool(rep.reachable[i]) == ok, (i, float(r[i]), rep.reasons[i])
        agree += 1
        if ok:  # the trainer's actuated joints are the loop's own solutions
            assert rep.joints[i, 1] == pytest.approx(joints[2], abs=1e-9)
            assert rep.joints[i, 3] == pytest.approx(joints[4], abs=1e-9)
            for col, limb in ((0, 1), (2, 3)):
                a = rep.joints[i, col]
                assert min(abs(math.remainder(a - q, 2 * math.pi)) for q in joints[limb]) < 1e-8
    return checked, seen


def test_a_lift_sweep_is_validated_at_each_samples_own_r_as_the_loop_closure_says():
    # an ellipse wide in theta while the lift sweeps from far below eq. 9's range to above
    # it: low r fails the RRR limbs at large theta, then the poses assemble again
    path = ax.ellipse_path([0, 0], [40, 15], 4.0, sample_hz=40)
    lift = al.sweep_lift(2.6, 6.6, path.duration_s, back=False)
    lp = path.with_lift(lift)
    rep = av.validate_path(DESIGN, lp, rom=WIDE, k_min=0.0, **ANY_RATE)
    # r per sample: the minimum-jerk formula, computed here
    u = np.asarray(path.t_s) / path.duration_s
    assert np.allclose(rep.r_a1, 2.6 + 4.0 * _minjerk(u), atol=1e-12)
    checked, seen = _check_against_oracle(lp, rep)
    assert checked > 0.9 * len(range(0, len(path), 3))
    assert seen == {True, False}, "the sweep should hold both reachable and unreachable poses"
    # the same path at one fixed r reaches poses the sweep does not, and vice versa
    fixed = av.validate_path(DESIGN, path, r=4.9, rom=WIDE, k_min=0.0, **ANY_RATE)
    assert fixed.reachable.all() and not rep.reachable.all()
    assert not rep.valid and not rep.check("ik").ok and not rep.check("lift").ok


def test_per_waypoint_lift_of_a_drawn_path_is_checked_at_its_r_against_the_loop_closure():
    path = ax.freeform_path([[-35, -10], [0, 15], [38, 5], [10, -15]], 5.0, closed=True,
                            sample_hz=40)
    lift = al.waypoints_lift(path.motion[0], [3.0, 5.5, 3.2, 6.2])
    lp = path.with_lift(lift)
    rep = av.validate_path(DESIGN, lp, rom=WIDE, k_min=0.0, **ANY_RATE)
    # the lift passes through each waypoint's r when the plate is at that waypoint
    knots = path.motion[0].curve.knots_s
    ramp = path.motion[0].ramp_s
    # waypoints 1..3 fall in the constant-speed lap (phase = t - ramp/2); waypoint 0 in a ramp
    tk = np.array(knots[1:-1]) + ramp / 2
    assert np.all((tk > ramp) & (tk < path.duration_s - ramp))
    r_at = lift.evaluate(tk)[0]
    th_at = path.motion[0].evaluate(tk)[0]
    assert np.allclose(np.degrees(th_at), [[0, 15], [38, 5], [10, -15]], atol=1e-9)
    assert np.allclose(r_at, [5.5, 3.2, 6.2], atol=1e-9)
    checked, seen = _check_against_oracle(lp, rep)
    assert checked > 0 and seen == {True, False}


def test_k_is_taken_at_each_samples_own_lift():
    path = ax.line_path([-30, -10], [30, 12], 4.0, sample_hz=20)
    lp = path.with_lift(al.sweep_lift(4.1, 5.8, path.duration_s))
    rep = av.validate_path(DESIGN, lp, rom=WIDE, k_min=0.0, **ANY_RATE)
    assert rep.reachable.all()
    for i in range(0, len(path), 4):
        li = ankle.local_index(DESIGN, float(rep.r_a1[i]), float(path.psi_rad[i]),
                               float(path.theta_rad[i]))
        assert rep.k[i] == pytest.approx(li.k, abs=1e-12)
    # and it differs from k at a fixed r: the lift is not ignored
    fixed = av.validate_path(DESIGN, path, r=4.1, rom=WIDE, k_min=0.0, **ANY_RATE)
    assert np.max(np.abs(fixed.k - rep.k)) > 1e-3


# --------------------------------------------------------------------------------------
# the lift's speed and acceleration: limit +/- eps
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("a1_mm", [70.0, 40.0])
def test_the_lift_speed_passes_just_above_its_peak_and_fails_just_below(a1_mm):
    T, dr = 4.0, 1.0  # a one-way sweep over a 4 s out-and-back line
    path = ax.line_path([-20, 0], [20, 0], T, sample_hz=50)
    lp = path.with_lift(al.sweep_lift(4.4, 4.4 + dr, T, back=False))
    peak = 1.875 * dr * a1_mm / T  # max of s'(u) = 15/8, in mm/s
    for eps, ok in ((1e-6, True), (-1e-6, False)):
        rep = av.validate_path(DESIGN, lp, a1_mm=a1_mm, max_lift_speed_mm_s=peak * (1 + eps))
        c = rep.check("lift_speed")
        assert c.ok is ok and rep.valid is ok, (eps, c)
        assert c.worst == pytest.approx(peak, rel=1e-9)
        assert rep.check("lift").ok and rep.check("lift_acceleration").ok
    bad = [v for v in rep.violations if v.check == "lift_speed"]
    assert bad and bad[0].code == "lift_speed"
    assert bad[0].params["t"] == pytest.approx(T / 2, abs=0.05)
    assert bad[0].params["unit"] == "mm/s" and bad[0].params["a1_mm"] == a1_mm


def test_the_lift_acceleration_passes_just_above_its_peak_and_fails_just_below():
    T, dr = 4.0, 1.2
    path = ax.line_path([-20, 0], [20, 0], T, sample_hz=50)
    lp = path.with_lift(al.sweep_lift(4.3, 4.3 + dr, T, back=True))  # out and back: T/2 each way
    half = T / 2
    peak = (10 / math.sqrt(3)) * dr * 70.0 / half**2  # max |s''(u)| = 10/sqrt(3)
    u = np.linspace(0, 1, 100001)
    assert np.max(np.abs(_minjerk_dd(u))) == pytest.approx(10 / math.sqrt(3), rel=1e-8)
    # between check points the acceleration is certified by the mean of the two ends plus
    # J h / 2 (J the jerk bound 60 dr / half^3): at the finest split, h = cell / 16^3
    from robot.plans.trajectory import CELLS_PER_LAP
    h_min = (T / (CELLS_PER_LAP // 2)) / 16**3
    slack = 60 * dr / half**3 * 70.0 * h_min / 2
    above = 1e-4
    assert above * peak > slack  # the margin the continuous certification needs
    for eps, ok in ((above, True), (-1e-6, False)):
        rep = av.validate_path(DESIGN, lp, max_lift_accel_mm_s2=peak * (1 + eps))
        c = rep.check("lift_acceleration")
        assert c.ok is ok, (eps, c)
        # the worst met at a check point: below the peak by at most |r''''| (h/2)^2 / 2
        h = T / (CELLS_PER_LAP // 2)
        assert peak - 0.5 * 360 * dr * 70.0 / half**4 * (h / 2) ** 2 <= c.worst <= peak * (1 + 1e-12)


def test_a_played_speed_factor_scales_the_lift_speed_and_acceleration():
    path = ax.line_path([-20, 0], [20, 0], 4.0)
    lp = path.with_lift(al.sweep_lift(4.4, 5.4, 4.0, back=False))
    one = av.validate_path(DESIGN, lp)
    two = av.validate_path(DESIGN, lp.time_scaled(2.0))
    assert two.check("lift_speed").worst == pytest.approx(2 * one.check("lift_speed").worst, rel=1e-9)
    assert two.check("lift_acceleration").worst == pytest.approx(
        4 * one.check("lift_acceleration").worst, rel=1e-7)
    assert np.allclose(two.r_a1, one.r_a1)


def test_eq9s_range_bounds_the_lift_just_inside_and_just_outside():
    path = ax.ellipse_path([0, 0], [10, 5], 4.0)
    for r, ok in ((R_LO + 1e-6, True), (R_LO - 1e-6, False), (R_HI - 1e-6, True), (R_HI + 1e-6, False)):
        rep = av.validate_path(DESIGN, path.with_lift(al.constant_lift(r)))
        assert rep.check("lift").ok is ok, r
        if not ok:
            v = next(v for v in rep.violations if v.check == "lift")
            assert v.code == "lift" and v.params["lo"] == pytest.approx(R_LO)
            assert v.params["hi_mm"] == pytest.approx(R_HI * 70.0)


def test_a_request_may_only_tighten_the_lift_limits_and_a1_is_bounded():
    path = ax.ellipse_path([0, 0], [10, 5], 4.0).with_lift(al.constant_lift(4.9))
    for kw, field in (({"max_lift_speed_mm_s": al.DEFAULT_MAX_LIFT_SPEED_MM_S * 1.01}, "max_lift_speed_mm_s"),
                      ({"max_lift_accel_mm_s2": al.DEFAULT_MAX_LIFT_ACCEL_MM_S2 + 1}, "max_lift_accel_mm_s2"),
                      ({"a1_mm": 10.0}, "a1_mm"), ({"a1_mm": float("nan")}, "a1_mm"),
                      ({"r": 4.9}, "r")):
        with pytest.raises(InputError) as e:
            av.validate_path(DESIGN, path, **kw)
        assert e.value.field == field


# --------------------------------------------------------------------------------------
# REST
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tclient(tmp_path_factory):
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("lift-data"), enable_viewer=False))
    with TestClient(app) as c:
        yield c


ELLIPSE = {"kind": "ellipse", "center_deg": [0, 0], "radii_deg": [30, 12], "period_s": 4}


def test_todays_requests_keep_todays_answer_and_a_constant_lift_gives_the_same_verdicts(tclient):
    old = tclient.post("/api/ankle/validate", json={"trajectory": ELLIPSE, "r": 4.6}).json()
    assert "a1_mm" not in old and "lift" not in old and "r_mm" not in old["samples"]
    assert [c["name"] for c in old["checks"]] == ["rom", "ik", "k_min", "speed", "acceleration"]
    new = tclient.post("/api/ankle/validate",
                       json={"trajectory": ELLIPSE, "lift": {"kind": "constant", "r": 4.6}}).json()
    assert [c["name"] for c in new["checks"]] == [c["name"] for c in old["checks"]] + LIFT_CHECKS
    for c_old, c_new in zip(old["checks"], new["checks"], strict=False):
        assert c_old == c_new
    for key in old["samples"]:
        assert new["samples"][key] == old["samples"][key], key
    assert new["r"] == old["r"] == 4.6
    assert new["samples"]["r"] == [4.6] * len(old["samples"]["t_s"])
    assert new["size"]["assumed"] is True and new["a1_mm"] == 70.0
    assert new["samples"]["r_mm_s"] == [0.0] * len(old["samples"]["t_s"])


def test_a1_mm_gives_r_and_the_strokes_in_millimetres(tclient):
    body = {"trajectory": ELLIPSE, "a1_mm": 100.0}
    out = tclient.post("/api/ankle/validate", json=body).json()
    s = out["samples"]
    assert out["size"] == {"a1_mm": 100.0, "assumed": False, "basis": "given in the request"}
    assert out["r_mm"] == pytest.approx(100.0 * out["r"])
    assert out["r_range_mm"] == pytest.approx([100.0 * x for x in out["r_range"]])
    assert s["q2_mm"] == pytest.approx([100.0 * q for q in s["q2"]])
    assert s["q4_mm"] == pytest.approx([100.0 * q for q in s["q4"]])
    assert "lift" not in out  # no lift profile: no lift checks
    assert [c["name"] for c in out["checks"]] == ["rom", "ik", "k_min", "speed", "acceleration"]


@pytest.mark.parametrize("body, field", [
    ({"a1_mm": 19.9}, "a1_mm"), ({"a1_mm": 301}, "a1_mm"), ({"a1_mm": "big"}, "a1_mm"),
    ({"max_lift_speed_mm_s": 100.5}, "max_lift_speed_mm_s"),
    ({"max_lift_speed_mm_s": 0}, "max_lift_speed_mm_s"),
    ({"max_lift_accel_mm_s2": 501}, "max_lift_accel_mm_s2"),
    ({"lift": {"kind": "sweep", "r_from": 4, "r_to": 101}}, "lift.r_to"),
    ({"lift": {"kind": "sweep", "r_from": 4, "r_to": 4}}, "lift.r_to"),
    ({"lift": {"kind": "sweep", "r_from": 4, "r_to": 5, "back": False, "cycles": 2}}, "lift.cycles"),
    ({"lift": {"kind": "waypoints", "r": [4, 5]}}, "lift.kind"),
    ({"lift": {"kind": "constant", "r": 5}, "r": 5}, "r"),
    ({"lift": {"kind": "elevator"}}, "lift"),
])
def test_bad_lift_input_is_a_422_naming_the_field_and_its_range(tclient, body, field):
    resp = tclient.post("/api/ankle/validate", json={"trajectory": ELLIPSE, **body})
    assert resp.status_code == 422, resp.text[:300]
    item = resp.json()["errors"][0]
    assert item["field"] == field
    if item["reason"] == "out_of_range":
        assert "max" in item["params"] or "min" in item["params"]


def test_a_sweep_over_rest_answers_r_per_sample_with_its_limits_and_codes(tclient):
    body = {"trajectory": ELLIPSE, "lift": {"kind": "sweep", "r_from": 3.6, "r_to": 5.6},
            "a1_mm": 80.0, "max_lift_speed_mm_s": 60.0}
    out = tclient.post("/api/ankle/validate", json=body).json()
    s = out["samples"]
    t = np.array(s["t_s"])
    T = t[-1]
    u = np.where(t <= T / 2, t / (T / 2), (T - t) / (T / 2))
    assert np.allclose(s["r"], 3.6 + 2.0 * _minjerk(u), atol=1e-9)
    assert np.allclose(s["r_mm"], 80.0 * np.array(s["r"]))
    speed = 2.0 * 80.0 * _minjerk_d(u) / (T / 2)
    assert np.allclose(np.abs(s["r_mm_s"]), speed, atol=1e-9)
    checks = {c["name"]: c for c in out["checks"]}
    assert not checks["lift"]["ok"]  # 3.6 < eq. 9's lower end
    assert checks["lift_speed"]["ok"] is bool(1.875 * 2.0 * 80.0 / (T / 2) <= 60.0)
    assert out["lift_limits"]["max_lift_speed_mm_s"] == 60.0 and out["lift_limits"]["assumed"] is False
    for v in out["violations"]:
        assert v["code"] in {"rom", "ik", "ik_none", "k_min", "speed", "acceleration", "lift",
                             "lift_speed", "lift_acceleration", "uncertified"}
        assert {"t0", "t1", "t", "value", "limit", "unit"} <= set(v["params"])


def test_playing_a_moving_lift_in_3d_is_refused_by_name_and_a_constant_one_is_not(tclient):
    body = {"trajectory": ELLIPSE, "lift": {"kind": "sweep", "r_from": 4.2, "r_to": 5.6}}
    resp = tclient.post("/api/ankle/playback", json=body)
    assert resp.status_code == 422
    assert resp.json()["errors"][0]["field"] == "lift.kind"
    ok = tclient.post("/api/ankle/playback", json={"trajectory": ELLIPSE,
                                                   "lift": {"kind": "constant", "r": 4.5}})
    assert ok.status_code in (200, 201), ok.text[:300]
    tclient.post("/api/ankle/playback/stop")
