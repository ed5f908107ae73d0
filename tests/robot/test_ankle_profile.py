"""The ankle profile planned with the leg exercise, validated like the leg (issue 17 item 3).

The oracle shares no code with the validator: it samples ``trajectory.evaluate`` densely
(positions only), solves its own inverse kinematics (``acos``/``atan2``), builds the
ankle angle by its own formulas (the foot at a fixed angle to the floor, or the flexion
cosine), differentiates by central finite differences, and takes the torques from
pinocchio's RNEA (:meth:`robot.model.LegModel.rnea`), not the closed form the validator
uses.  Its tolerance is what can happen between two of its points: ``M dt^2 / 8`` for an
angle whose second derivative is at most ``M`` (the largest finite second difference,
doubled), and the finite-difference error ``|f'''| dt^2 / 6``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot import make_leg
from robot.ankle_profile import AnkleProfile
from robot.errors import InputError
from robot.model import build_model
from robot.plans.trajectory import CircleTrajectory, LineTrajectory, time_scaled
from robot.validation import ANKLE_CHECKS, make_limits, validate_motion

DT = 2e-3  # oracle grid, s


@pytest.fixture(scope="module")
def leg():
    return make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                    knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10))


def circle():
    return CircleTrajectory(center_m=(0.55, -0.1), radius_m=0.05, period_s=8.0)


def oracle_hk(leg, traj):
    T = traj.total_duration_s
    t = np.arange(0.0, T + DT / 2, DT)
    p = traj.evaluate(t)[0]
    l1, l2 = leg.thigh_m, leg.shank_m
    x, y = p[:, 0], p[:, 1]
    c = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    k = -np.arccos(np.clip(c, -1.0, 1.0))
    h = np.arctan2(y, x) - np.arctan2(l2 * np.sin(k), l1 + l2 * np.cos(k))
    return t, h, k


def oracle_ankle(leg, traj, mode, **kw):
    """(t, hip, knee, ankle) on the oracle grid, rad."""
    t, h, k = oracle_hk(leg, traj)
    if mode == "foot_angle":
        # the toes point along the shank turned by +90 deg + ankle; flat foot = angle 0
        a = math.radians(kw["foot_deg"]) - (h + k + math.pi / 2)
    else:
        T = traj.total_duration_s
        a = math.radians(kw["center_deg"]) - math.radians(kw["amplitude_deg"]) * np.cos(
            2 * math.pi * kw["cycles"] * t / T)
    return t, h, k, a


def fd(x):
    d1 = np.gradient(x, DT)
    d2 = np.gradient(d1, DT)
    return d1, d2


def between(x):
    """What a sampled peak can miss between two oracle points, plus the finite-difference
    error, from the sampled derivatives (doubled)."""
    d1, d2 = fd(x)
    d3 = np.gradient(d2, DT)
    return 2 * (np.abs(d2).max() * DT**2 / 8 + np.abs(d3).max() * DT**2 / 6) + 1e-9


def profile(mode, **kw):
    if mode == "foot_angle":
        return AnkleProfile("foot_angle", foot_rad=math.radians(kw["foot_deg"]))
    return AnkleProfile("flexion", amplitude_rad=math.radians(kw["amplitude_deg"]),
                        center_rad=math.radians(kw["center_deg"]), cycles=kw["cycles"])


CASES = [
    ("foot_angle", {"foot_deg": 0.0}),
    ("foot_angle", {"foot_deg": 15.0}),
    ("flexion", {"amplitude_deg": 20.0, "center_deg": 5.0, "cycles": 4}),
    ("flexion", {"amplitude_deg": 8.0, "center_deg": -10.0, "cycles": 1}),
]


@pytest.mark.parametrize("mode, kw", CASES)
def test_the_ankle_checks_agree_with_a_dense_oracle_of_their_own_formulas(leg, mode, kw):
    traj = circle()
    rep = validate_motion(leg, traj, ankle=profile(mode, **kw))
    t, h, k, a = oracle_ankle(leg, traj, mode, **kw)
    da, dda = fd(a)
    rng = rep.check("ankle_range")
    excess = max(np.max(a) - leg.ankle_max_rad, leg.ankle_min_rad - np.min(a))
    tol_a = between(a)
    assert rng.worst == pytest.approx(math.degrees(excess), abs=math.degrees(tol_a) + 1e-6)
    sp = rep.check("ankle_speed")
    assert sp.joint == "ankle"
    inner = slice(2, -2)  # central differences only
    assert sp.worst == pytest.approx(math.degrees(np.abs(da[inner]).max()),
                                     abs=math.degrees(between(da)) + 1e-6)
    ac = rep.check("ankle_acceleration")
    # the flexion's acceleration is largest at the very ends (A w^2 at rest), where the
    # one-sided differences are poor: compare the inner points and the exact end value
    peak_acc = np.abs(dda[inner]).max()
    if mode == "flexion":
        w = 2 * math.pi * kw["cycles"] / traj.total_duration_s
        peak_acc = max(peak_acc, math.radians(kw["amplitude_deg"]) * w * w)
    assert ac.worst == pytest.approx(math.degrees(peak_acc), abs=math.degrees(between(da)) * 4 + 1e-3)
    # the ankle torque of the moving ankle, against pinocchio's RNEA on the oracle grid
    model = build_model(leg)
    hd, hdd = fd(h)
    kd, kdd = fd(k)
    sl = slice(5, -5, 5)
    q = np.stack([h[sl], k[sl], a[sl]], -1)
    qd = np.stack([hd[sl], kd[sl], da[sl]], -1)
    qdd = np.stack([hdd[sl], kdd[sl], dda[sl]], -1)
    tau = model.rnea(q, qd, qdd)
    tq = rep.check("joint_torque")
    assert tq.worst >= np.abs(tau[:, 0]).max() - 0.05  # hip: the largest of the three here
    assert tq.worst <= np.abs(tau[:, 0]).max() + 0.05
    # the returned samples: the ankle torque at the returned times, against RNEA
    i = np.linspace(10, rep.t_s.shape[0] - 10, 7).astype(int)
    j = np.clip(np.round(rep.t_s[i] / DT).astype(int), 0, t.shape[0] - 1)
    assert np.allclose(rep.t_s[i], t[j], atol=DT / 2 + 1e-9)
    q = np.stack([h[j], k[j], a[j]], -1)
    qd = np.stack([hd[j], kd[j], da[j]], -1)
    qdd = np.stack([hdd[j], kdd[j], dda[j]], -1)
    ref = model.rnea(q, qd, qdd)
    assert np.allclose(rep.torque_nm[i], ref, atol=0.02)
    assert np.allclose(rep.ankle["ankle_rad"][i], a[j], atol=1e-3)


def test_without_a_profile_the_answer_has_no_ankle_lines(leg):
    rep = validate_motion(leg, circle())
    assert not {c.name for c in rep.checks} & set(ANKLE_CHECKS)
    assert rep.ankle == {}


def _flexion(leg, center_deg, amplitude_deg=20.0, cycles=2, limits=None, traj=None):
    traj = traj or circle()
    return validate_motion(leg, traj, make_limits(leg.device, limits),
                           ankle=profile("flexion", amplitude_deg=amplitude_deg,
                                         center_deg=center_deg, cycles=cycles))


@pytest.mark.parametrize("eps_deg", [0.01, 0.001])
def test_a_flexion_just_inside_the_ankle_range_passes_and_just_outside_fails(leg, eps_deg):
    top = math.degrees(leg.ankle_max_rad)  # 30 deg on orthosis-2014
    inside = _flexion(leg, top - 20.0 - eps_deg)
    outside = _flexion(leg, top - 20.0 + eps_deg)
    assert inside.check("ankle_range").ok
    c = outside.check("ankle_range")
    assert not c.ok and not outside.valid and "ankle_range" in outside.failed
    assert c.joint == "ankle"
    assert c.worst == pytest.approx(eps_deg, abs=1e-6)
    v = next(v for v in outside.violations if v.check == "ankle_range")
    # the peak c + A is reached at a quarter and three quarters of the motion (2 cycles)
    T = circle().total_duration_s
    assert min(abs(v.t_s - T / 4), abs(v.t_s - 3 * T / 4)) < 0.01
    assert f"{top:g} deg" in v.message and "ankle reaches" in v.message
    assert v.joint == "ankle"


def test_a_flexion_just_inside_the_ankle_minimum_passes_and_just_outside_fails(leg):
    bottom = math.degrees(leg.ankle_min_rad)
    assert _flexion(leg, bottom + 20.0 + 0.01).check("ankle_range").ok
    c = _flexion(leg, bottom + 20.0 - 0.01).check("ankle_range")
    assert not c.ok and c.worst == pytest.approx(0.01, abs=1e-6)


@pytest.mark.parametrize("rel", [1e-4, 1e-6])
def test_a_flexion_just_under_the_ankle_speed_limit_passes_and_just_over_fails(leg, rel):
    T = circle().total_duration_s
    peak = 20.0 * 2 * math.pi * 2 / T  # A w, deg/s
    ok = _flexion(leg, 0.0, limits={"ankle_max_speed_rad_s": math.radians(peak * (1 + rel))})
    bad = _flexion(leg, 0.0, limits={"ankle_max_speed_rad_s": math.radians(peak * (1 - rel))})
    assert ok.check("ankle_speed").ok and ok.valid
    c = bad.check("ankle_speed")
    assert not c.ok and not bad.valid
    assert c.joint == "ankle" and c.limit == pytest.approx(peak * (1 - rel))
    assert c.worst == pytest.approx(peak, rel=1e-7)
    v = next(v for v in bad.violations if v.check == "ankle_speed")
    assert "ankle turns at" in v.message and v.value == pytest.approx(peak, rel=1e-7)
    # A w sin(w t) peaks at t = T/8 (2 cycles): the first stretch is around it
    assert v.start_s <= T / 8 <= v.end_s


def test_a_flexion_just_under_the_ankle_acceleration_limit_passes_and_just_over_fails(leg):
    T = circle().total_duration_s
    peak = 20.0 * (2 * math.pi * 2 / T) ** 2
    assert _flexion(leg, 0.0, limits={"ankle_max_accel_rad_s2": math.radians(peak * (1 + 1e-4))}).valid
    c = _flexion(leg, 0.0, limits={"ankle_max_accel_rad_s2": math.radians(peak * (1 - 1e-4))}).check(
        "ankle_acceleration")
    assert not c.ok and c.worst == pytest.approx(peak, rel=1e-6)


def test_a_foot_kept_level_passes_just_inside_its_oracle_range_and_fails_just_outside(leg):
    traj = circle()
    t, h, k, a = oracle_ankle(leg, traj, "foot_angle", foot_deg=30.0)
    top = math.degrees(np.max(a))
    assert -30 < math.degrees(np.min(a)) and top < 29  # inside the device's -30..30 deg
    tol = math.degrees(between(a))
    eps = 0.01
    assert eps > 10 * tol
    prof = profile("foot_angle", foot_deg=30.0)

    def with_max(v):
        lg = make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                      knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10),
                          ankle_min_rad=math.radians(-30),
                      ankle_max_rad=math.radians(v))
        return validate_motion(lg, traj, ankle=prof)

    assert with_max(top + eps).check("ankle_range").ok
    bad = with_max(top - eps)
    c = bad.check("ankle_range")
    assert not c.ok and c.worst == pytest.approx(eps, abs=tol + 1e-6)
    v = next(v for v in bad.violations if v.check == "ankle_range")
    assert abs(v.t_s - t[np.argmax(a)]) < 0.2


def test_a_foot_kept_level_passes_just_under_its_oracle_speed_and_fails_just_over(leg):
    traj = circle()
    _, _, _, a = oracle_ankle(leg, traj, "foot_angle", foot_deg=0.0)
    da, _ = fd(a)
    peak = math.degrees(np.abs(da[2:-2]).max())
    tol = math.degrees(between(da))
    eps = max(1e-3 * peak, 20 * tol)
    prof = profile("foot_angle", foot_deg=0.0)
    ok = validate_motion(leg, traj, make_limits(
        leg.device, {"ankle_max_speed_rad_s": math.radians(peak + eps)}), ankle=prof)
    bad = validate_motion(leg, traj, make_limits(
        leg.device, {"ankle_max_speed_rad_s": math.radians(peak - eps)}), ankle=prof)
    assert ok.check("ankle_speed").ok
    assert not bad.check("ankle_speed").ok and bad.check("ankle_speed").joint == "ankle"


def test_the_flexion_scales_with_the_playback_speed(leg):
    traj = circle()
    one = _flexion(leg, 0.0).check("ankle_speed").worst
    two = _flexion(leg, 0.0, traj=time_scaled(traj, 2.0)).check("ankle_speed").worst
    assert two == pytest.approx(2 * one, rel=1e-9)


def test_the_ankle_torque_limit_counts_the_moving_foot(leg):
    # a fast flexion needs more ankle torque than the foot held still: the torque check
    # sees it (RNEA of the same states is the reference above)
    traj = LineTrajectory(start_m=(0.55, -0.1), end_m=(0.62, 0.0), duration_s=6.0)
    held = validate_motion(leg, traj).torque_nm[:, 2]
    fast = validate_motion(leg, traj, ankle=profile("flexion", amplitude_deg=25.0, center_deg=0.0,
                                                    cycles=12)).torque_nm[:, 2]
    assert np.abs(fast).max() > np.abs(held).max() + 0.1
    lim = make_limits(leg.device, {"ankle_max_torque_nm": float(np.abs(held).max()) + 0.05})
    assert validate_motion(leg, traj, lim).valid
    rep = validate_motion(leg, traj, lim, ankle=profile("flexion", amplitude_deg=25.0,
                                                        center_deg=0.0, cycles=12))
    assert "joint_torque" in rep.failed
    assert any(v.joint == "ankle" for v in rep.violations if v.check == "joint_torque")


@pytest.mark.parametrize("kw, field", [
    ({"mode": "flexion", "amplitude_rad": 0.0}, "amplitude_deg"),
    ({"mode": "flexion", "amplitude_rad": math.radians(91)}, "amplitude_deg"),
    ({"mode": "flexion", "amplitude_rad": 0.1, "center_rad": math.radians(-95)}, "center_deg"),
    ({"mode": "flexion", "amplitude_rad": 0.1, "cycles": 0}, "cycles"),
    ({"mode": "flexion", "amplitude_rad": 0.1, "cycles": 2.5}, "cycles"),
    ({"mode": "foot_angle", "foot_rad": math.nan}, "foot_deg"),
    ({"mode": "tilt"}, "mode"),
])
def test_a_bad_profile_is_refused_naming_the_field_and_the_range(kw, field):
    with pytest.raises(InputError) as e:
        AnkleProfile(**kw)
    assert e.value.field == field


def test_a_pause_ramp_of_a_level_foot_is_checked_with_its_ankle(leg):
    from robot.motion import RateRamp, TrajectoryMotion, WarpedMotion

    prof = profile("foot_angle", foot_deg=30.0)
    tm = TrajectoryMotion(leg, circle(), ankle=prof)
    warped = WarpedMotion(tm, RateRamp(t0_s=0.0, tau0_s=3.0, rate0=1.0, rate1=0.0, duration_s=1.5))
    rep = validate_motion(leg, warped)
    assert {"ankle_range", "ankle_speed", "ankle_acceleration"} <= {c.name for c in rep.checks}
    js = warped.joint_state(rep.t_s)
    assert np.allclose(rep.ankle["ankle_rad"], js.q[:, 2], atol=1e-9)
    assert np.allclose(rep.ankle["ankle_rate"], js.qd[:, 2], atol=1e-9)
    # the ramp slows the ankle to rest: its speed ends at 0 and never exceeds the plain one's
    plain = validate_motion(leg, circle(), ankle=prof).check("ankle_speed").worst
    assert rep.check("ankle_speed").worst <= plain + 1e-9
    assert abs(rep.ankle["ankle_rate"][-1]) < 1e-9
    # a flexion (a function of the motion's own time) is not carried into a ramp
    flex = WarpedMotion(TrajectoryMotion(leg, circle(), ankle=profile(
        "flexion", amplitude_deg=5.0, center_deg=0.0, cycles=1)), warped.ramp)
    assert "ankle_range" not in {c.name for c in validate_motion(leg, flex).checks}
