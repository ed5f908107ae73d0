"""The joint trajectory value: quintic interpolation between points, rate ramps."""

from __future__ import annotations

import numpy as np
import pytest

from robot.demos import seed001_demo
from robot.links.limits import joint_limits
from robot.links.trajectory import (
    DenseProfile,
    JointTrajectory,
    make_joint_trajectory,
    plan_rate_ramp,
    reference,
    repetition_ends,
)
from robot.motion import TrajectoryMotion
from robot.plans.trajectory import CircleTrajectory, LineTrajectory


@pytest.fixture(scope="module")
def demo():
    return seed001_demo(1)


def test_the_quintic_passes_through_every_point_with_its_velocity_and_acceleration():
    rng = np.random.default_rng(0)
    t = np.cumsum(np.r_[0.0, rng.uniform(0.005, 0.02, 30)])
    p, v, a = rng.normal(size=(31, 3)), rng.normal(size=(31, 3)), rng.normal(size=(31, 3))
    jt = JointTrajectory(t, p, v, a)
    q, qd, qdd = jt.evaluate(t)
    np.testing.assert_allclose(q, p, atol=1e-12)
    np.testing.assert_allclose(qd, v, atol=1e-9)
    np.testing.assert_allclose(qdd, a, atol=1e-6)
    # C2 across a knot: each segment's polynomial ends (s = 1) on the next point's
    # position, velocity and acceleration
    c = jt._coef
    h = np.diff(t)[:, None]
    i = np.arange(6)[None, :, None]
    np.testing.assert_allclose(c.sum(axis=1), p[1:], atol=1e-12)
    np.testing.assert_allclose((i * c).sum(axis=1) / h, v[1:], atol=1e-9)
    np.testing.assert_allclose((i * (i - 1) * c).sum(axis=1) / h**2, a[1:], atol=1e-6)
    # the derivatives are those of the position (central differences)
    tm = 0.5 * (t[:-1] + t[1:])
    h = 1e-6
    fd = (jt.evaluate(tm + h)[0] - jt.evaluate(tm - h)[0]) / (2 * h)
    np.testing.assert_allclose(jt.evaluate(tm)[1], fd, rtol=1e-5, atol=1e-5)


def test_points_at_100_hz_reproduce_the_planned_motion_between_them(demo):
    motion = TrajectoryMotion(demo.leg, demo.trajectory)
    jt = make_joint_trajectory(motion)
    assert len(jt) == int(demo.trajectory.total_duration_s * 100) + 1
    assert jt.duration_s == demo.trajectory.total_duration_s
    t = np.linspace(0, jt.duration_s, 7777)
    q, qd, qdd = jt.evaluate(t)
    ref = motion.joint_state(t)
    enc = 2 * np.pi / 2**17
    assert np.abs(q - ref.q).max() < 0.01 * enc  # far below the encoder's resolution
    assert np.abs(qd - ref.qd).max() < 1e-6
    assert np.abs(qdd - ref.qdd).max() < 1e-4


def test_repetition_ends_are_where_each_lap_completes():
    c = CircleTrajectory(center_m=(0.5, -0.2), radius_m=0.1, period_s=10.0, cycles=3, ramp_s=2.0)
    ends = repetition_ends(c)
    # after the 1 s ramp the phase runs at rate 1: lap k ends at k * 10 + 1 s
    assert ends[:2] == pytest.approx((11.0, 21.0), abs=1.5e-3) and ends[2] == c.total_duration_s
    ln = LineTrajectory(start_m=(0.5, -0.2), end_m=(0.6, -0.2), duration_s=4.0, cycles=2)
    assert repetition_ends(ln) == (4.0, 8.0)


def test_a_stop_ramp_keeps_every_joint_within_its_acceleration_limit(demo):
    jt = make_joint_trajectory(TrajectoryMotion(demo.leg, demo.trajectory))
    prof = DenseProfile.of(jt)
    lim = joint_limits(demo.leg)
    for tau0 in (1.0, 5.0, 8.0, 13.0, 20.5):
        ramp = plan_rate_ramp(jt, prof, t0_s=100.0, tau0_s=tau0, rate0=1.0, rate1=0.0,
                              max_accel_rad_s2=lim.max_accel_rad_s2)
        assert ramp is not None
        t = 100.0 + np.linspace(0.0, ramp.duration_s + 0.5, 5001)
        _, _, qd, qdd = reference(jt, ramp, t)
        assert np.all(np.abs(qdd) <= lim.max_accel_rad_s2 * 1.001)
        assert np.all(np.abs(qd[t >= ramp.end_s]) < 1e-12)  # at rest after it
        speed = np.abs(qd).max(axis=1)
        assert np.all(np.diff(speed[t <= ramp.end_s]) <= 1e-9 + 1e-3 * speed.max())


def test_bad_trajectories_are_refused_at_construction():
    t = np.array([0.0, 0.1, 0.2])
    z = np.zeros((3, 3))
    with pytest.raises(ValueError):
        JointTrajectory(np.array([0.0, 0.2, 0.1]), z, z, z)
    with pytest.raises(ValueError):
        JointTrajectory(t + 0.1, z, z, z)
    with pytest.raises(ValueError):
        JointTrajectory(t, np.full((3, 3), np.nan), z, z)
    with pytest.raises(ValueError):
        JointTrajectory(t, z[:, :2], z, z)
