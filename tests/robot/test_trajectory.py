"""The REST trajectory kinds in SI with one sampling interface: robot.plans.trajectory."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from robot.errors import InputError
from robot.plans.trajectory import (
    CircleTrajectory,
    FreeformTrajectory,
    LineTrajectory,
    SampledTrajectory,
)

C = (0.65, 0.06)  # seed 000 cycling centre, m


def fd_check(traj, t, h=1e-6, rtol=1e-6):
    """Central differences of p and v against the analytic v and a."""
    p1, v1, _ = traj.evaluate(t + h)
    p0, v0, _ = traj.evaluate(t - h)
    _, v, a = traj.evaluate(t)
    assert_allclose((p1 - p0) / (2 * h), v, atol=rtol * (np.abs(v).max() + 1e-9))
    assert_allclose((v1 - v0) / (2 * h), a, atol=rtol * (np.abs(a).max() + 1e-9))


def angular_speed(traj, t):
    p, v, _ = traj.evaluate(t)
    d = p - np.asarray(traj.center_m)
    return (d[:, 0] * v[:, 1] - d[:, 1] * v[:, 0]) / (d**2).sum(1)


# -- circle ----------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(st.floats(0.02, 0.3), st.floats(1.0, 60.0), st.integers(1, 3),
       st.floats(-math.pi, math.pi), st.sampled_from([1, -1]))
def test_a_circle_keeps_its_radius_and_turns_at_exactly_two_pi_over_period_in_the_middle(
        r, period, cycles, angle, direction):
    c = CircleTrajectory(C, r, period, cycles=cycles, start_angle_rad=angle,
                         direction=direction)
    s = c.sample(200)
    assert_allclose(np.linalg.norm(s.p_m - C, axis=1), r, rtol=1e-12)
    middle = np.linspace(c.ramp_s, c.total_duration_s - c.ramp_s, 101)
    assert_allclose(angular_speed(c, middle), direction * 2 * math.pi / period, rtol=1e-12)
    assert_allclose(np.linalg.norm(c.evaluate(middle)[1], axis=1), 2 * math.pi * r / period,
                    rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.02, 0.3), st.floats(1.0, 60.0), st.integers(1, 3))
def test_a_circle_starts_and_stops_at_rest_at_its_start_point_after_whole_laps(r, period, n):
    c = CircleTrajectory(C, r, period, cycles=n, start_angle_rad=0.3)
    assert c.total_duration_s == pytest.approx(n * period + period / 2)
    p, v, a = c.evaluate([0.0, c.total_duration_s])
    start = np.asarray(C) + r * np.array([math.cos(0.3), math.sin(0.3)])
    assert_allclose(p, [start, start], atol=1e-12)
    assert_allclose(v, 0.0, atol=1e-15)
    assert_allclose(a, 0.0, atol=1e-15)


def test_the_phase_ramp_is_smooth_where_it_joins_the_constant_speed_part():
    c = CircleTrajectory(C, 0.1, 4.0, cycles=2)
    for tj in (c.ramp_s, c.total_duration_s - c.ramp_s):
        left = c.evaluate(np.array([tj - 1e-9]))
        right = c.evaluate(np.array([tj + 1e-9]))
        for x, y in zip(left, right, strict=True):
            assert_allclose(x, y, atol=1e-8)
    t = np.linspace(0.01, c.total_duration_s - 0.01, 777)
    fd_check(c, t)


def test_the_default_ramp_never_exceeds_the_steady_centripetal_acceleration():
    r, period = 0.11, 20.0  # seed 001 experiment: r12 = 110 mm, 20 s a round
    c = CircleTrajectory(C, r, period)
    assert c.ramp_s == 10.0 and c.total_duration_s == 30.0
    a = np.linalg.norm(c.sample(100).a_m_s2, axis=1)
    assert a.max() <= r * (2 * math.pi / period) ** 2 * (1 + 1e-12)


def test_without_a_ramp_the_circle_is_seed_000_eq_49_and_its_velocity_eq_50():
    x0, y0, r, w = 0.65, 0.06, 0.1, 0.5 * math.pi
    c = CircleTrajectory((x0, y0), r, 2 * math.pi / w, cycles=2, start_angle_rad=math.pi,
                         direction=-1, ramp_s=0.0)
    assert c.total_duration_s == pytest.approx(8.0)  # the paper's 8 s simulation
    t = np.linspace(0.0, 8.0, 801)
    p, v, a = c.evaluate(t)
    assert_allclose(p, np.stack([x0 + r * np.cos(math.pi - w * t),
                                 y0 + r * np.sin(math.pi - w * t)], 1), atol=1e-14)
    assert_allclose(v, np.stack([w * r * np.sin(math.pi - w * t),
                                 -w * r * np.cos(math.pi - w * t)], 1), atol=1e-14)
    assert_allclose(a, -(w**2) * (p - [x0, y0]), atol=1e-14)


def test_clockwise_turns_the_other_way():
    ccw = CircleTrajectory(C, 0.1, 5.0)
    cw = CircleTrajectory(C, 0.1, 5.0, direction=-1)
    t = np.array([2.5, 3.0])
    assert np.all(angular_speed(ccw, t) > 0) and np.all(angular_speed(cw, t) < 0)
    assert_allclose(cw.evaluate(t)[0][:, 1] - C[1], -(ccw.evaluate(t)[0][:, 1] - C[1]),
                    atol=1e-15)


# -- line ------------------------------------------------------------------------------


def test_a_line_goes_out_and_back_and_returns_to_its_start_at_rest():
    ln = LineTrajectory((0.4, -0.5), (0.55, -0.3), 6.0, cycles=3)
    assert ln.total_duration_s == 18.0
    turns = np.arange(0.0, 18.0 + 1e-9, 3.0)  # start, ends and starts of every leg
    p, v, a = ln.evaluate(turns)
    expect = np.array([ln.start_m if k % 2 == 0 else ln.end_m for k in range(len(turns))])
    assert_allclose(p, expect, atol=1e-15)
    assert_allclose(v, 0.0, atol=1e-15)
    assert_allclose(a, 0.0, atol=1e-15)
    s = ln.sample(100)
    assert_allclose(s.p_m[-1], ln.start_m, atol=1e-15)
    d = np.asarray(ln.end_m) - ln.start_m
    cross = (s.p_m - ln.start_m) @ np.array([-d[1], d[0]])
    assert_allclose(cross, 0.0, atol=1e-15)  # never leaves the segment
    speed = np.linalg.norm(s.v_m_s, axis=1)
    assert speed.max() == pytest.approx(3.75 * ln.length_m / 6.0, rel=1e-6)
    t = np.linspace(0.01, 17.99, 555)
    fd_check(ln, t[np.abs(t / 3.0 - np.round(t / 3.0)) > 1e-4])  # jerk jumps at the turns


# -- freeform --------------------------------------------------------------------------

WAY = np.array([[0.45, -0.5], [0.5, -0.42], [0.58, -0.45], [0.62, -0.38], [0.55, -0.33]])


def test_an_open_freeform_retraces_backwards_and_forwards_with_cycles():
    f = FreeformTrajectory(WAY, 5.0, cycles=3)
    assert f.total_duration_s == 15.0
    p, v, a = f.evaluate([0.0, 5.0, 10.0, 15.0])
    assert_allclose(p, WAY[[0, -1, 0, -1]], atol=1e-12)
    assert_allclose(v, 0.0, atol=1e-12)
    t = np.array([1.3, 2.2, 4.1])
    pf, vf, af = f.evaluate(t)
    pb, vb, ab = f.evaluate(10.0 - t)  # the second pass is the first, time-reversed
    assert_allclose(pb, pf, atol=1e-14)
    assert_allclose(vb, -vf, atol=1e-14)
    assert_allclose(ab, af, atol=1e-12)
    fd_check(f, np.linspace(0.01, 14.99, 431))


def test_a_closed_freeform_ramps_up_runs_whole_laps_and_stops_at_its_first_waypoint():
    f = FreeformTrajectory(WAY, 6.0, closed=True, cycles=2)
    assert f.ramp_s == 3.0 and f.total_duration_s == 15.0
    p, v, a = f.evaluate([0.0, 15.0])
    assert_allclose(p, WAY[[0, 0]], atol=1e-12)
    assert_allclose(v, 0.0, atol=1e-15)
    assert_allclose(a, 0.0, atol=1e-15)
    # the constant-speed part is the periodic curve itself, shifted by ramp_s / 2
    t = np.linspace(3.0, 12.0, 50)
    for x, y in zip(f.evaluate(t), f.curve.evaluate(t - 1.5), strict=True):
        assert_allclose(x, y, atol=1e-12)
    fd_check(f, np.linspace(0.01, 14.99, 431))


def test_an_open_freeform_has_no_ramp():
    with pytest.raises(InputError) as e:
        FreeformTrajectory(WAY, 5.0, ramp_s=1.0)
    assert e.value.field == "ramp_s"


# -- samples ---------------------------------------------------------------------------


def test_given_samples_play_as_a_clamped_c2_spline_through_them():
    t = np.cumsum(np.random.default_rng(3).uniform(0.005, 0.02, 60))
    p = np.stack([0.5 + 0.1 * np.sin(9 * t), -0.4 + 0.05 * np.cos(7 * t)], 1)
    traj = SampledTrajectory(t, p)
    s = traj.sample()
    assert_allclose(s.p_m, p, atol=1e-15)
    assert_allclose(s.v_m_s[[0, -1]], 0.0, atol=1e-12)  # starts and stops at rest
    # C2 at every inner sample: left and right limits of p, v, a agree
    eps = 1e-9
    for side in (-eps, eps):
        pl, vl, al = traj.evaluate(t[1:-1] + side)
        assert_allclose(pl, p[1:-1], atol=1e-9)
        assert_allclose(vl, s.v_m_s[1:-1], atol=1e-6)
        assert_allclose(al, s.a_m_s2[1:-1], atol=1e-4)
    # the jerk is constant on each interval (what the validator bounds)
    mid = 0.5 * (t[:-1] + t[1:])
    h = 1e-6
    jerk = (traj.evaluate(mid + h)[2] - traj.evaluate(mid - h)[2]) / (2 * h)
    assert_allclose(jerk, 6.0 * traj.coefficients[:, 3], rtol=1e-5, atol=1e-3)


def test_a_sampled_smooth_motion_converges_to_it_away_from_the_clamped_ends():
    c = CircleTrajectory(C, 0.1, 4.0)
    errors = []
    for hz in (100, 200):
        exact = c.sample(hz)
        spl = SampledTrajectory(exact.t_s, exact.p_m).sample()
        errors.append(np.abs(spl.a_m_s2 - exact.a_m_s2)[20:-20].max())
        assert_allclose(spl.v_m_s, exact.v_m_s, atol=1e-4)
    assert errors[1] < errors[0] / 3.5  # halving h divides the error by about 4 (or more)


def test_sampled_trajectories_keep_their_times_and_rest_outside_them():
    t = np.array([1.0, 1.5, 2.5])
    p = np.array([[0.4, -0.4], [0.42, -0.4], [0.42, -0.38]])
    traj = SampledTrajectory(t, p)
    assert traj.total_duration_s == 1.5 and traj.start_s == 1.0
    assert_allclose(traj.evaluate([1.5])[0], [[0.42, -0.4]])
    q, v, a = traj.evaluate([0.0, 3.0])
    assert_allclose(q, p[[0, -1]]) and np.all(v == 0.0) and np.all(a == 0.0)
    two = SampledTrajectory([0.0, 2.0], [[0.4, -0.4], [0.5, -0.4]])
    # two samples: the rest-to-rest cubic, peak speed 1.5 x the mean in the middle
    assert_allclose(two.evaluate([1.0])[1], [[0.075, 0.0]], atol=1e-12)


@pytest.mark.parametrize(
    "t, p, field",
    [
        ([0.0, 1.0, 1.0], [[0, 0], [1, 0], [2, 0]], "t_s[2]"),
        ([0.0, 2.0, 1.0], [[0, 0], [1, 0], [2, 0]], "t_s[2]"),
        ([0.0, math.nan], [[0, 0], [1, 0]], "t_s[1]"),
        ([0.0], [[0, 0]], "t_s"),
        ([0.0, 1.0, 2.0], [[0, 0], [1, 0]], "p_m"),
        ([0.0, 1.0], [[0, 0], [1, math.inf]], "p_m[1]"),
        ("abc", [[0, 0], [1, 0]], "t_s"),
        (["0", "1"], [[0, 0], [1, 0]], "t_s"),
    ],
)
def test_bad_samples_raise_input_error_naming_the_field(t, p, field):
    with pytest.raises(InputError) as e:
        SampledTrajectory(t, np.array(p, dtype=float) * 1e-3)
    assert e.value.field == field


def test_more_than_two_million_samples_are_refused_naming_sample_hz():
    c = CircleTrajectory(C, 0.1, 3600.0, cycles=10)
    with pytest.raises(InputError) as e:
        c.sample(100)
    assert e.value.field == "sample_hz"
    assert "sample_hz <=" in e.value.allowed
    assert len(c.sample(5)) == 189_001  # (10 * 3600 + 1800) s at 5 Hz, both ends


def test_outputs_are_read_only_and_callers_arrays_are_not_kept():
    way = WAY.copy()
    f = FreeformTrajectory(way, 5.0)
    t = np.array([0.0, 0.1, 0.2])
    p = np.array([[0.4, -0.4], [0.41, -0.4], [0.43, -0.4]])
    s = SampledTrajectory(t, p)
    way[:] = 0.0
    t[:] = 9.0
    p[:] = 9.0
    assert_allclose(f.waypoints_m, WAY)
    assert_allclose(s.t_s, [0.0, 0.1, 0.2])
    for traj in (f, s, CircleTrajectory(C, 0.1, 4.0), LineTrajectory((0, 0), (0.1, 0), 2.0)):
        smp = traj.sample(20)
        for arr in (smp.t_s, smp.p_m, smp.v_m_s, smp.a_m_s2):
            assert not arr.flags.writeable
    assert not f.waypoints_m.flags.writeable and not s.p_m.flags.writeable
    with pytest.raises(AttributeError):
        f.duration_s = 3.0  # frozen


@pytest.mark.parametrize("ramp_s", [5e-324, 1e-200, 1e-4, 0.000999])
def test_a_ramp_shorter_than_the_shortest_is_refused_naming_the_field(ramp_s):
    """A subnormal ramp made the continuous-time check divide by ramp_s**2 = 0 (a 500 on
    POST /api/ankle/playback, found by schemathesis): a ramp is 0 or at least MIN_RAMP_S."""
    from robot.bounds import MIN_RAMP_S

    for make in (lambda: CircleTrajectory(center_m=(0.5, -0.25), radius_m=0.04, period_s=10.0,
                                          ramp_s=ramp_s),
                 lambda: FreeformTrajectory(waypoints_m=((0.45, -0.3), (0.5, -0.25), (0.55, -0.3)),
                                            duration_s=5.0, closed=True, ramp_s=ramp_s)):
        with pytest.raises(InputError) as e:
            make()
        assert e.value.field == "ramp_s" and f"{MIN_RAMP_S:g}" in e.value.allowed


@pytest.mark.parametrize("ramp_s", [0.0, 0.001, 2.5])
def test_no_ramp_and_ramps_from_the_shortest_on_are_taken_and_checkable(ramp_s):
    c = CircleTrajectory(center_m=(0.5, -0.25), radius_m=0.04, period_s=10.0, ramp_s=ramp_s)
    assert c.ramp_s == ramp_s
    segs = c.check_segments()
    assert segs is not None
