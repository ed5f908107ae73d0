"""robot.motion: joint motion of a trajectory and time laws, against finite differences."""

import math

import numpy as np
import pytest

from robot.leg import make_leg
from robot.motion import RateRamp, TrajectoryMotion, WarpedMotion, ramp_duration_bound
from robot.plans.trajectory import CircleTrajectory, LineTrajectory


@pytest.fixture
def leg():
    return make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                    knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10))


def _fd(x, h):
    return np.gradient(x, h, axis=0)[2:-2]


def _integral_error(x, xdot, t):
    """max |x(t) - x(0) - integral of xdot| by the trapezoid rule: O(h^2), robust at
    the kinks of a jerk that is only piecewise continuous (the line's turns)."""
    h = np.diff(t)[:, None]
    cum = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(0.5 * h * (xdot[1:] + xdot[:-1]), axis=0)])
    return float(np.max(np.abs(x - x[0] - cum)))


@pytest.mark.parametrize("traj", [
    CircleTrajectory(center_m=(0.5, 0.0), radius_m=0.05, period_s=4.0),
    LineTrajectory(start_m=(0.45, -0.05), end_m=(0.55, 0.02), duration_s=3.0, cycles=2),
])
def test_joint_rates_and_accelerations_are_the_derivatives_of_the_angles(leg, traj):
    m = TrajectoryMotion(leg, traj)
    t = np.linspace(0.0, m.duration_s, 40001)
    h = t[1] - t[0]
    js = m.joint_state(t)
    assert js.reachable.all()
    # central differences: error <= h^2/6 max|q'''|; a few 1e-7 at this grid
    assert np.max(np.abs(_fd(js.q, h) - js.qd[2:-2])) < 1e-6
    assert _integral_error(js.qd, js.qdd, t) < 1e-7
    assert np.all(js.q[:, 2] == 0.0)


def test_a_rate_ramp_is_c1_in_motion_time_and_its_state_matches_finite_differences(leg):
    m = TrajectoryMotion(leg, CircleTrajectory(center_m=(0.5, 0.0), radius_m=0.05, period_s=4.0))
    ramp = RateRamp(t0_s=1.0, tau0_s=2.0, rate0=1.0, rate1=0.0, duration_s=0.8)
    assert ramp.tau_end_s == pytest.approx(2.4)
    tau, rate, rate_dot = ramp.at([0.5, 1.0, 1.4, 1.8, 5.0])
    assert tau.tolist() == pytest.approx([2.0, 2.0, 2.0 + 0.4 - 0.8 * 0.078125, 2.4, 2.4])
    assert rate.tolist() == pytest.approx([1.0, 1.0, 0.5, 0.0, 0.0])
    assert rate_dot[2] == pytest.approx(-15.0 / 8.0 / 0.8)
    w = WarpedMotion(m, ramp)
    t = np.linspace(1.0, 2.0, 20001)
    h = t[1] - t[0]
    js = w.joint_state(t)
    assert np.max(np.abs(_fd(js.q, h) - js.qd[2:-2])) < 1e-6
    assert _integral_error(js.qd, js.qdd, t) < 1e-7
    assert np.all(js.qd[-100:] == 0.0)


def test_the_ramp_duration_bound_keeps_the_acceleration_of_a_stop_within_the_limit(leg):
    m = TrajectoryMotion(leg, CircleTrajectory(center_m=(0.5, 0.0), radius_m=0.08, period_s=3.0))
    t = np.linspace(0.0, m.duration_s, 30001)
    js = m.joint_state(t)
    q1, q2 = np.abs(js.qd).max(axis=0), np.abs(js.qdd).max(axis=0)
    limit = 1.2 * q2 + 1e-3  # only 20 % headroom over the steady motion
    T = ramp_duration_bound(q1, q2, 1.0, 0.0, limit)
    assert 0.0 < T < math.inf
    for start in np.linspace(0.0, m.duration_s - T, 25):
        w = WarpedMotion(m, RateRamp(0.0, float(start), 1.0, 0.0, T))
        s = w.joint_state(np.linspace(0.0, T, 2001))
        assert np.all(np.abs(s.qdd) <= limit * (1 + 1e-9))
    assert ramp_duration_bound(q1, q2, 1.0, 0.0, 0.9 * q2) == math.inf
    assert ramp_duration_bound(q1, q2, 1.0, 1.0, limit) == 0.0


def test_a_stop_ramp_is_validated_over_continuous_time_and_fails_when_too_short(leg):
    from robot.validation import make_limits, validate_motion

    m = TrajectoryMotion(leg, CircleTrajectory(center_m=(0.5, 0.0), radius_m=0.08, period_s=3.0))
    lim = make_limits(leg.device)
    steady = validate_motion(leg, m, lim)
    assert steady.valid and steady.checked["proven"]
    t = np.linspace(0.0, m.duration_s, 30001)
    js = m.joint_state(t)
    q1, q2 = np.abs(js.qd).max(axis=0), np.abs(js.qdd).max(axis=0)
    limit = np.array([lim.max_accel_rad_s2["hip"], lim.max_accel_rad_s2["knee"], 1.0])
    T = ramp_duration_bound(q1, q2, 1.0, 0.0, limit)
    stop = WarpedMotion(m, RateRamp(10.0, 2.0, 1.0, 0.0, T))
    assert stop.start_s == 10.0 and stop.duration_s == pytest.approx(T)
    rep = validate_motion(leg, stop, lim)
    assert rep.valid and rep.checked["proven"] and rep.t_s[0] == 10.0
    # a stop in 1 ms needs far more than the joints may do
    abrupt = validate_motion(leg, WarpedMotion(m, RateRamp(10.0, 2.0, 1.0, 0.0, 1e-3)), lim)
    assert not abrupt.valid and "joint_acceleration" in abrupt.failed
    # played from the middle to its end at full rate: the rest of the motion
    rest = WarpedMotion(m, RateRamp(0.0, 1.0, 1.0, 1.0, 0.0))
    assert rest.duration_s == pytest.approx(m.duration_s - 1.0)
    assert validate_motion(leg, rest, lim).valid


def test_any_joint_motion_is_validated_with_an_estimated_bound(leg):
    from robot.motion import JointState
    from robot.validation import validate_motion

    class Swing:
        """The hip swinging 10 deg about 35 deg, the knee at -60 deg."""

        duration_s = 4.0

        def joint_state(self, t_s):
            t = np.atleast_1d(np.asarray(t_s, dtype=float))
            w = 2 * np.pi / 4.0
            a = np.radians(10.0) * 0.5 * (1 - np.cos(w * t))
            q = np.stack([np.radians(35.0) + a, np.full_like(t, np.radians(-60.0)), 0 * t], -1)
            qd = np.stack([np.radians(10.0) * 0.5 * w * np.sin(w * t), 0 * t, 0 * t], -1)
            qdd = np.stack([np.radians(10.0) * 0.5 * w * w * np.cos(w * t), 0 * t, 0 * t], -1)
            from robot.leg import forward_kinematics

            p = forward_kinematics(leg, q[:, 0], q[:, 1])
            return JointState(t, q, qd, qdd, p, np.ones(t.shape, dtype=bool))

    rep = validate_motion(leg, Swing())
    assert rep.valid and rep.checked["proven"] is False
    peak = rep.check("joint_speed").worst
    assert peak == pytest.approx(10.0 * 0.5 * 2 * np.pi / 4.0, rel=1e-6)  # deg/s
