"""The parts of the ROS 2 link that need no DDS: the streamed reference, the JTC around
the simulated orthosis (replacement, hold, refusals, its own stop), the settings and
the link factory."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robot.links  # noqa: F401
from robot.demos import seed001_demo
from robot.errors import InputError
from robot.links import SimLink, joint_limits
from robot.links.factory import LINK_KINDS, check_link_spec, make_link
from robot.links.ros2.jtc import JtcSim
from robot.links.ros2.settings import dds_config_xml, device_ros2_settings, parse_ros2_settings
from robot.links.ros2.stream import Schedule
from robot.links.trajectory import JointTrajectory
from robot.runs import prepare, simulate


@pytest.fixture(scope="module")
def demo():
    return seed001_demo(1)


@pytest.fixture(scope="module")
def jt(demo):
    return prepare(demo.leg, demo.trajectory)


def test_windows_of_the_schedule_interpolate_to_the_trajectory_itself(jt):
    s = Schedule(jt, 3.0)
    t, q, qd, qdd = s.window(5.123, 7.5)
    w = JointTrajectory(t - t[0], q, qd, qdd)
    grid = np.linspace(5.123, 7.5, 997)
    a = w.evaluate(grid - t[0])[0]
    b = jt.evaluate(grid - 3.0)[0]
    np.testing.assert_allclose(a, b, atol=1e-12)  # cut anywhere: the same quintics


def test_a_stop_ramp_in_the_schedule_keeps_the_acceleration_limits_and_ends_at_rest(demo, jt):
    lim = joint_limits(demo.leg)
    s = Schedule(jt, 0.0)
    ramp = s.ramp_to(6.0, 0.0, max_accel_rad_s2=lim.max_accel_rad_s2, max_speed_rad_s=lim.max_speed_rad_s)
    s.add(ramp)
    assert s.end_s() == pytest.approx(ramp.end_s)
    t, q, qd, qdd = s.window(5.9, 8.0)
    w = JointTrajectory(t - t[0], q, qd, qdd)
    g = np.arange(0.0, w.duration_s, 1e-3)
    _, wd, wdd = w.evaluate(g)
    assert np.all(np.abs(wdd) <= lim.max_accel_rad_s2 * 1.01)
    np.testing.assert_allclose(wd[-1], 0.0, atol=1e-9)
    # continuous with the motion before the stop
    before = s.at(np.array([5.999]))[1][0]
    np.testing.assert_allclose(before, jt.evaluate([5.999])[0][0], atol=1e-12)


def test_the_jtc_run_equals_the_in_process_simulation_tick_for_tick(demo, jt):
    """The sim-robot's controller fed the whole trajectory in two overlapping messages
    gives the same trace as robot.runs.simulate (the same physics and setpoints)."""
    sim = JtcSim(demo.leg, initial_q=jt.start_rad)
    s = Schedule(jt, 0.0)
    for a, b in ((0.0, 12.0), (9.5, jt.duration_s + 1.0)):
        t, q, qd, qdd = s.window(a, b)
        if a == 0.0:
            assert sim.submit(t[0], t - t[0], q, qd, qdd) is None
            samples = sim.advance(10_000)
        else:
            assert sim.submit(t[0], t - t[0], q, qd, qdd) is None, sim.last_refusal
            samples += sim.advance(int(round((jt.duration_s - 10.0) * 1000)) + 1)
    ref = simulate(demo.leg, jt).trace
    got = np.array([x.position_rad for x in samples])
    assert len(got) == len(ref)
    np.testing.assert_allclose(got, ref.measured_q_rad, atol=1e-5 + 1e-12)


def test_the_jtc_refuses_a_jump_a_foreign_shape_and_a_trajectory_in_the_past(demo, jt):
    sim = JtcSim(demo.leg, initial_q=jt.start_rad)
    q = jt.positions_rad[:2] + math.radians(3.0)
    assert "1 deg" in sim.submit(None, [0.0, 1.0], q, np.zeros((2, 3)), np.zeros((2, 3)))
    assert "positions, velocities" in sim.submit(None, [0.0, 1.0], jt.positions_rad[:2],
                                                 np.zeros((2, 2)), np.zeros((2, 3)))
    sim.advance(100)
    assert "past" in sim.submit(-5.0, [0.0, 1.0], jt.positions_rad[:2], np.zeros((2, 3)),
                                np.zeros((2, 3)))
    lim = joint_limits(demo.leg)
    far = np.array([jt.start_rad, jt.start_rad])
    far[1, 0] = lim.upper_rad[0] + 0.1
    assert "range" in sim.submit(None, [0.0, 5.0], far, np.zeros((2, 3)), np.zeros((2, 3)))
    assert sim.refusals == 4 and not sim.moving()


def test_an_empty_trajectory_holds_at_once_and_the_watchdog_stop_decelerates_within_limits(demo, jt):
    lim = joint_limits(demo.leg)
    for stop in ("hold", "decelerate"):
        sim = JtcSim(demo.leg, initial_q=jt.start_rad)
        s = Schedule(jt, 0.0)
        t, q, qd, qdd = s.window(0.0, 8.0)
        assert sim.submit(0.0, t, q, qd, qdd) is None
        sim.advance(5000)
        assert sim.moving() and sim.moving_expected()  # it ends moving: a stream
        if stop == "hold":
            sim.hold_now()
        else:
            d = sim.decelerate()
            assert 0 < d < 1.0
        out = sim.advance(2000)
        v = np.array([x.velocity_rad_s for x in out])
        p = np.array([x.position_rad for x in out])
        assert not sim.moving()
        assert np.max(np.abs(v[-50:])) < 0.05 and np.ptp(p[-50:], axis=0).max() < math.radians(0.05)
        if stop == "decelerate":
            # the commanded deceleration: the reference's acceleration within the limits
            # (the measured speed follows it: its finite differences stay near them)
            acc = np.abs(np.diff(v, axis=0) / 0.01)
            assert np.all(acc <= 1.5 * lim.max_accel_rad_s2 + 0.5)


def test_settings_come_from_the_device_and_bad_values_name_their_field(demo):
    s = device_ros2_settings(demo.leg.device, {"domain_id": 7, "controller": "leg_controller"})
    assert (s.domain_id, s.trajectory_topic) == (7, "/leg_controller/joint_trajectory")
    assert s.joint_names == ("hip_joint", "knee_joint", "ankle_joint")
    for over, field in (({"domain_id": 300}, "link.domain_id"),
                        ({"controller": "bad name"}, "link.controller"),
                        ({"heartbeat_period_s": 0.4}, "link.heartbeat_period_s"),
                        ({"stream_horizon_s": 0.6}, "link.stream_horizon_s"),
                        ({"dds": {"peers": "x"}}, "link.dds.peers"),
                        ({"colour": 1}, "link.colour")):
        with pytest.raises(InputError) as e:
            device_ros2_settings(demo.leg.device, over)
        assert e.value.field == field
    xml = dds_config_xml(parse_ros2_settings({"dds": {"allow_multicast": False,
                                                      "peers": ["127.0.0.1"]}}))
    assert "<AllowMulticast>false</AllowMulticast>" in xml and 'Peer address="127.0.0.1"' in xml
    assert dds_config_xml(parse_ros2_settings(None)) is None


def test_the_link_factory_makes_each_kind_and_refuses_unknown_ones(demo):
    assert set(LINK_KINDS) == {"sim", "ros2"}
    assert isinstance(make_link(None, demo.leg, pacing="manual"), SimLink)
    link = make_link({"kind": "ros2", "domain_id": 9}, demo.leg)
    assert link.kind == "ros2" and link.settings.domain_id == 9
    assert link.status().state == "disconnected"
    with pytest.raises(InputError) as e:
        check_link_spec({"kind": "can"})
    assert e.value.field == "link.kind"
    with pytest.raises(InputError) as e:
        make_link({"kind": "sim", "domain_id": 3}, demo.leg)
    assert e.value.field == "link.domain_id"


def test_a_move_to_start_is_rest_to_rest_within_its_fraction_of_the_limits_and_no_longer(demo, jt):
    from robot.links.base import TrajectoryRefused
    from robot.links.move import move_to_start

    lim = joint_limits(demo.leg)
    q_from = 0.5 * (lim.lower_rad + lim.upper_rad)
    mv = move_to_start(q_from, jt.start_rad, lim, fraction=0.5, min_duration_s=0.1)
    g = np.linspace(0.0, mv.duration_s, 20001)
    q, qd, qdd = mv.evaluate(g)  # the quintic a link plays, brute force on a fine grid
    np.testing.assert_allclose(q[0], q_from, atol=1e-12)
    np.testing.assert_allclose(q[-1], jt.start_rad, atol=1e-12)
    np.testing.assert_allclose(np.vstack([qd[[0, -1]], qdd[[0, -1]]]), 0.0, atol=1e-9)
    speed = np.abs(qd).max(axis=0) / lim.max_speed_rad_s
    accel = np.abs(qdd).max(axis=0) / lim.max_accel_rad_s2
    assert np.all(speed <= 0.5 * (1 + 1e-3)) and np.all(accel <= 0.5 * (1 + 1e-3))
    # and it is as short as that allows: one joint reaches its half-limit
    assert max(speed.max(), accel.max()) == pytest.approx(0.5, rel=1e-3)
    assert np.all(q >= lim.lower_rad - 1e-12) and np.all(q <= lim.upper_rad + 1e-12)
    far = jt.start_rad.copy()
    far[0] = lim.upper_rad[0] + 0.2
    with pytest.raises(TrajectoryRefused):
        move_to_start(q_from, far, lim)


def test_a_link_spec_tightens_the_feedback_timeout_and_is_refused_loosening_it():
    from robot.links.factory import link_settings

    demo = seed001_demo(1)
    dev = device_ros2_settings(demo.leg.device).feedback_timeout_s
    assert link_settings({"kind": "ros2", "feedback_timeout_s": dev / 2}, demo.leg).feedback_timeout_s \
        == dev / 2
    assert link_settings({"kind": "ros2", "feedback_timeout_s": dev}, demo.leg).feedback_timeout_s == dev
    with pytest.raises(InputError) as e:
        link_settings({"kind": "ros2", "feedback_timeout_s": dev * 3}, demo.leg)
    assert e.value.field == "link.feedback_timeout_s" and e.value.value == dev * 3
    assert f"{dev:g} s" in e.value.allowed


@pytest.mark.parametrize("key", ["feedback_timeout_s", "watchdog_timeout_s", "command_lead_s",
                                 "stream_horizon_s"])
def test_a_link_spec_never_loosens_a_timeout_or_horizon_past_the_device_files_value(key):
    """Each tighten-only setting: the device's value and below are taken (with what the
    consistency rules need beside it), above is a 422 naming the field and the range up to
    the device's value, before any other check of the spec."""
    from robot.links.factory import TIGHTEN_ONLY, link_settings

    assert key in TIGHTEN_ONLY
    demo = seed001_demo(1)
    dev = device_ros2_settings(demo.leg.device)
    have = getattr(dev, key)
    assert getattr(link_settings({"kind": "ros2", key: have}, demo.leg), key) == have
    tighter = {"feedback_timeout_s": have / 2, "command_lead_s": have / 2,
               # the watchdog with the heartbeat and stream it needs; the horizon as low as
               # the device's period and watchdog allow
               "watchdog_timeout_s": 0.3, "stream_horizon_s": dev.stream_period_s
               + dev.watchdog_timeout_s + 0.5}[key]
    extra = {"watchdog_timeout_s": {"stream_period_s": 0.15}}.get(key, {})
    assert getattr(link_settings({"kind": "ros2", key: tighter, **extra}, demo.leg), key) \
        == pytest.approx(tighter)
    for loose in (have * 1.01, have + 1.0):
        with pytest.raises(InputError) as e:
            link_settings({"kind": "ros2", key: loose}, demo.leg)
        assert e.value.field == f"link.{key}" and e.value.value == loose
        assert e.value.allowed.endswith(f"..{have:g} s"), e.value.allowed
        assert f"device's {have:g} s" in str(e.value)


def test_a_run_summary_without_a_measured_sample_judges_no_joint():
    """A run the guard stopped before the plan began has no tracking error: its summary
    says nothing about the tolerance (None, shown as a dash in the Run view), never
    'outside' (the golden contract keeps true for a run with samples)."""
    from app.runs import summary_rest
    from robot.tracking import TraceRecorder, summarize

    demo = seed001_demo(1)
    tol = (math.radians(2.0),) * 3
    empty = summary_rest(summarize(TraceRecorder(demo.leg).trace()), tolerance_rad=tol)
    for j in ("hip", "knee", "ankle"):
        assert empty["tracking"][j]["max_abs_deg"] is None
        assert empty["tracking"][j]["within_tolerance"] is None
        assert empty["tracking"][j]["tolerance_deg"] == pytest.approx(2.0)
