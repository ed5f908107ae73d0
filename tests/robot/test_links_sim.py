"""The simulated orthosis behind the device link: runs, the guard, stops, refusals."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from robot.demos import seed001_demo
from robot.links import (
    Fault,
    GuardConfig,
    JointTrajectory,
    LinkError,
    RuntimeGuard,
    SimLink,
    TrajectoryRefused,
    joint_limits,
)
from robot.links.trajectory import DenseProfile, plan_rate_ramp
from robot.plans.trajectory import CircleTrajectory
from robot.runs import prepare, simulate
from robot.sim import ActuatorModel, SimParams, SimulatedOrthosis
from robot.tracking import TraceRecorder
from robot.validation import make_limits, validate


@pytest.fixture(scope="module")
def demo():
    return seed001_demo(1)


@pytest.fixture(scope="module")
def jt(demo):
    return prepare(demo.leg, demo.trajectory)


def manual_link(demo, jt, **kw):
    link = SimLink(demo.leg, pacing="manual", initial_q=jt.start_rad, **kw)
    link.connect()
    guard = RuntimeGuard(link.limits)
    link.attach_guard(guard)
    rec = TraceRecorder(demo.leg)
    link.add_sink(rec)
    return link, rec


def test_a_valid_plan_runs_to_completion_within_the_path_tolerance(demo, jt):
    res = simulate(demo.leg, jt)
    assert res.outcome.ended == "completed" and res.outcome.fault is None
    assert res.outcome.repetitions_done == res.outcome.repetitions == 1
    tol = GuardConfig().path_tolerance_rad
    for j, name in enumerate(("hip", "knee", "ankle")):
        assert res.summary.joints[name].max_abs_rad < tol[j]
    # every planned sample is the trajectory's own, at 100 Hz over the whole motion
    assert len(res.trace) == int(round(jt.duration_s * 100)) + 1
    q, _, _ = jt.evaluate(res.trace.t_s)
    np.testing.assert_allclose(res.trace.planned_q_rad, q, atol=1e-5)


def test_the_simulation_is_deterministic_bit_for_bit(demo, jt):
    a, b = simulate(demo.leg, jt), simulate(demo.leg, jt)
    assert a.trace.equals(b.trace)


def test_high_spasticity_against_a_patient_torque_limit_is_stopped_by_the_guard_for_effort(demo):
    # a faster lap: the stretch reflex grows with speed; the patient's knee may take 12 N m
    fast = CircleTrajectory(center_m=demo.circle.center_m, radius_m=0.11, period_s=3.0, cycles=2)
    limits = make_limits(demo.leg.device, {"knee_max_torque_nm": 12.0})
    jt = prepare(demo.leg, fast, limits=limits)  # valid: the plan needs about 6.4 N m
    calm = simulate(demo.leg, jt, limits=limits)
    assert calm.outcome.ended == "completed"
    res = simulate(demo.leg, jt, limits=limits, params=SimParams().with_patient(spasticity_level=4.0))
    assert res.outcome.ended == "guard"
    f = res.outcome.fault
    assert (f.check, f.joint, f.unit, f.limit) == ("effort", "knee", "N m", 12.0)
    assert abs(f.value) >= 12.0
    # it ended by a controlled stop (not a hold) before the end of the plan
    assert not res.outcome.emergency and res.outcome.motion_t_s < jt.duration_s


def test_a_drive_too_weak_for_the_plan_is_stopped_by_the_guard_for_tracking(demo, jt):
    rep = validate(demo.leg, demo.trajectory.sample(100))
    need = np.abs(rep.torque_nm[:, 0])
    weak = 0.5 * (need[0] + need.max())  # holds the start, not the whole lap
    res = simulate(demo.leg, jt, params=SimParams(actuator=ActuatorModel(torque_limit_nm=(weak, 80, 10))))
    assert res.outcome.ended == "guard"
    f = res.outcome.fault
    assert (f.check, f.joint, f.unit) == ("tracking", "hip", "rad")
    assert f.value > f.limit == pytest.approx(GuardConfig().path_tolerance_rad[0])


def _fd(trace):
    dt = np.diff(trace.t_s)
    v = np.diff(trace.measured_q_rad, axis=0) / dt[:, None]
    a = np.diff(v, axis=0) / dt[1:, None]
    pv = trace.planned_qd_rad_s
    pa = np.diff(pv, axis=0) / dt[:, None]
    return v, a, pa


def test_stop_during_a_run_decelerates_within_the_limits_and_holds(demo, jt):
    link, rec = manual_link(demo, jt)
    feed = link.subscribe(maxsize=100000)
    rid = link.execute(jt)
    link.advance(8.0)
    t_stop = link.t_s
    link.stop()
    assert link.status().state == "stopping"
    out = link.run_until_ended(rid)
    assert out.ended == "stopped" and not out.emergency and out.fault is None
    assert link.status().state == "ready"
    link.advance(1.0)
    tr = rec.trace()
    lim = link.limits
    v, a, pa = _fd(tr)
    after = tr.t_s[1:] >= t_stop
    # the commanded deceleration (finite differences of the planned velocity) is within
    # the limits, and the measured one within them plus the encoder's noise at 100 Hz
    assert np.all(np.abs(pa[after]) <= lim.max_accel_rad_s2 * 1.001)
    noise = 4 * SimParams().encoder.resolution_rad / 0.01**2
    assert np.all(np.abs(a[after[1:]]) <= lim.max_accel_rad_s2 + noise)
    # it comes to rest: the planned speed falls to 0 and the leg stays where it stopped
    assert np.all(np.abs(tr.planned_qd_rad_s[-1]) < 0.01)
    idle = [x for x in feed.queue.drain() if x.run_id is None][-50:]
    assert len(idle) == 50 and all(x.state == "ready" for x in idle)
    assert all(x.planned_velocity_rad_s == (0.0, 0.0, 0.0) for x in idle)
    assert np.all(np.abs([x.velocity_rad_s for x in idle]) < 0.05)  # encoder flicker
    assert np.allclose([x.position_rad for x in idle], tr.measured_q_rad[-1], atol=math.radians(0.2))
    assert out.motion_t_s < jt.duration_s  # it stopped early, on the path


def test_emergency_stop_holds_at_once_within_the_limits(demo, jt):
    link, rec = manual_link(demo, jt)
    feed = link.subscribe(maxsize=100000)
    rid = link.execute(jt)
    link.advance(8.0)
    before = feed.queue.drain()
    q_at = np.array(before[-1].position_rad)
    speed_at = np.abs(before[-1].velocity_rad_s)
    assert speed_at.max() > 0.05  # it was moving
    link.estop()
    out = link.outcome(rid)
    assert out.ended == "stopped" and out.emergency
    st = link.status()
    assert st.state == "fault" and st.fault.check == "estop"
    link.advance(2.0)
    held = feed.queue.drain()
    assert len(held) == 200 and all(x.state == "fault" and x.run_id is None for x in held)
    # the setpoint is the position measured at the e-stop, at rest; the leg stays within
    # half a degree of it, at rest within 0.3 s, its torques within the drive's limits
    assert all(x.planned_velocity_rad_s == (0.0, 0.0, 0.0) for x in held)
    # (the latest tick's measurement: at most one 10 ms sample period after q_at)
    assert np.allclose([x.planned_position_rad for x in held], q_at, atol=speed_at.max() * 0.011)
    pos = np.array([x.position_rad for x in held])
    assert np.all(np.abs(pos - q_at) < math.radians(0.5))
    vel = np.array([x.velocity_rad_s for x in held])
    assert np.all(np.abs(vel[30:]) < 0.05)
    fd = np.diff(pos, axis=0) / 0.01
    assert np.all(np.abs(fd[30:]) < 0.05)
    eff = np.abs([x.effort_nm for x in held])
    assert np.all(eff <= np.array([150, 80, 10]) + 1e-9)
    with pytest.raises(LinkError):
        link.execute(jt)  # latched until reset
    link.reset()
    assert link.status().state == "ready"


def test_pause_and_resume_ramp_the_rate_and_the_run_completes(demo, jt):
    link, rec = manual_link(demo, jt)
    rid = link.execute(jt)
    link.advance(5.0)
    link.pause()
    link.advance(3.0)
    tau_paused = link.status().motion_t_s
    link.advance(1.0)
    assert link.status().state == "paused"
    assert link.status().motion_t_s == pytest.approx(tau_paused, abs=1e-12)
    link.resume()
    out = link.run_until_ended(rid)
    assert out.ended == "completed"
    _, _, pa = _fd(rec.trace())
    assert np.all(np.abs(pa) <= link.limits.max_accel_rad_s2 * 1.001)


def test_the_link_refuses_a_trajectory_outside_the_joint_limits_fed_directly(demo, jt):
    link, _ = manual_link(demo, jt)
    t = jt.time_from_start_s
    pos = np.repeat(jt.positions_rad[:1], len(t), axis=0)
    pos[:, 1] = demo.leg.knee_min_rad - 0.05  # the knee at rest past its range
    z = np.zeros_like(pos)
    bad = JointTrajectory(t, pos, z, z)
    with pytest.raises(TrajectoryRefused) as e:
        link.execute(bad)
    f = e.value.fault
    assert (f.check, f.joint, f.unit) == ("setpoint", "knee", "rad")
    assert f.value < f.limit == pytest.approx(demo.leg.knee_min_rad)
    # too fast: the same path in a tenth of the time
    fast = JointTrajectory(t / 10, jt.positions_rad, jt.velocities_rad_s * 10,
                           jt.accelerations_rad_s2 * 100)
    with pytest.raises(TrajectoryRefused) as e:
        link.execute(fast)
    assert e.value.fault.check == "setpoint" and e.value.fault.unit in ("rad/s", "rad/s^2")
    # starting away from the leg
    with pytest.raises(TrajectoryRefused, match="starts away"):
        link.execute(JointTrajectory(t, jt.positions_rad + [0.1, 0, 0], jt.velocities_rad_s,
                                     jt.accelerations_rad_s2))
    assert link.status().state == "ready"


def test_the_orthosis_refuses_a_setpoint_outside_the_limits_on_the_tick_itself(demo):
    orth = SimulatedOrthosis(demo.leg)
    lim = orth.limits
    q = np.repeat([[0.3, -1.5, 0.0]], 20, axis=0)
    q[12, 0] = lim.upper_rad[0] + 0.01
    z = np.zeros_like(q)
    blk = orth.run(q, z, z)
    assert blk.refused == (12, "hip", "position") and len(blk) == 12
    qd = z.copy()
    qd[3, 2] = lim.max_speed_rad_s[2] * 1.01
    assert orth.run(np.repeat([[0.3, -1.5, 0.0]], 20, axis=0), qd, z).refused == (3, "ankle", "speed")


def test_a_refused_setpoint_inside_a_run_latches_a_setpoint_fault_and_holds(demo, jt):
    # defence in depth below the trajectory check: a link whose own limits are narrower
    # than the trajectory it was (wrongly) given passes no setpoint beyond them
    link, _ = manual_link(demo, jt)
    narrow = joint_limits(demo.leg)
    rid = link.execute(jt)
    link._orth.P[42 + 1] = float(np.max(jt.positions_rad[:, 1])) - 0.2  # knee lower limit raised
    out = link.run_until_ended(rid)
    assert out.ended == "guard" and out.emergency
    assert out.fault.check == "setpoint" and out.fault.joint == "knee"
    assert link.status().state == "fault"
    assert narrow.lower_rad[1] == demo.leg.knee_min_rad


def test_a_stale_feed_holds_and_faults_after_the_timeout(demo, jt):
    now = [0.0]
    link = SimLink(demo.leg, pacing="manual", initial_q=jt.start_rad, clock=lambda: now[0])
    link.connect()
    link.attach_guard(RuntimeGuard(link.limits))
    rid = link.execute(jt)
    for _ in range(10):  # the clock moves with the simulation: samples are fresh
        now[0] += 0.1
        link.advance(0.1)
        link.check_fresh()
    assert link.status().state == "running"
    now[0] += 0.25  # the feed stops: no sample for 250 ms
    link.check_fresh()
    st = link.status()
    assert st.state == "fault"
    assert (st.fault.check, st.fault.unit, st.fault.limit) == ("stale", "s", 0.1)
    assert st.fault.value == pytest.approx(0.25)
    assert link.outcome(rid).ended == "guard" and link.outcome(rid).emergency


def test_a_device_thread_the_host_did_not_schedule_is_not_a_stale_feed(demo, jt):
    """The simulated device and its watchdog are one thread: when the host lets 300 ms
    pass in the middle of its ticks (a loaded machine), the samples are late, not stopped.
    A CI run faulted a demonstration this way; the ticks' samples keep their device times."""
    now = [0.0]

    class Descheduled(SimLink):
        def _transitions(self, *a, **kw):  # the host takes 300 ms after each block of ticks
            now[0] += 0.3
            return super()._transitions(*a, **kw)

    link = Descheduled(demo.leg, pacing="manual", initial_q=jt.start_rad, clock=lambda: now[0])
    link.connect()
    link.attach_guard(RuntimeGuard(link.limits))
    got = []
    link.subscribe(got.append)
    link.execute(jt)
    for _ in range(5):
        link.advance(0.05)
        link.check_fresh()
    assert link.status().state == "running", link.status().fault
    ts = np.array([s.t_s for s in got])
    assert np.allclose(np.diff(ts), 0.01)
    now[0] += 0.25  # and a feed that does stop is still caught
    link.check_fresh()
    assert link.status().state == "fault" and link.status().fault.check == "stale"


def test_the_guard_reports_position_speed_and_tracking_breaches_with_their_values():
    from robot.links.base import FeedbackBlock
    from robot.links.limits import JointLimits

    lim = JointLimits([0, -2, -0.3], [1.4, 0, 0.5], [1, 1.5, 1], [4, 6, 4], [150, 80, 10])
    g = RuntimeGuard(lim)

    def block(q, v=(0, 0, 0), e=(0, 0, 0), planned=None, state="running"):
        q = np.array([q], float)
        return FeedbackBlock(state, 1, np.array([0]), np.array([1.0]), np.array([0.5]), q,
                             np.array([v], float), np.array([e], float),
                             q if planned is None else np.array([planned], float), np.zeros((1, 3)))

    b = g.check(block([1.5, -1, 0]))
    assert (b.fault.check, b.fault.joint, b.action) == ("position", "hip", "hold")
    assert b.fault.limit == pytest.approx(1.4 + math.radians(1))
    b = g.check(block([0.5, -1, 0], v=[0, -1.7, 0]))
    assert (b.fault.check, b.fault.joint, b.fault.value, b.action) == ("speed", "knee", -1.7, "hold")
    b = g.check(block([0.5, -1, 0], planned=[0.5, -1.05, 0]))
    assert (b.fault.check, b.fault.joint, b.action) == ("tracking", "knee", "stop")
    assert b.fault.value == pytest.approx(0.05)
    assert g.check(block([0.5, -1, 0], planned=[0.5, -1.05, 0], state="stopping")) is None
    assert g.check(block([0.5, -1, 0])) is None


def test_a_stop_ramp_is_refused_when_no_ramp_within_the_limits_exists(jt, demo):
    prof = DenseProfile.of(jt)
    lim = joint_limits(demo.leg)
    ramp = plan_rate_ramp(jt, prof, t0_s=0.0, tau0_s=8.0, rate0=1.0, rate1=0.0,
                          max_accel_rad_s2=lim.max_accel_rad_s2)
    assert ramp is not None and ramp.duration_s > 0
    # the plan's own acceleration already at the limit: no ramp is provably safe
    peak = prof.peaks(0.0, jt.duration_s)[1]
    assert plan_rate_ramp(jt, prof, t0_s=0.0, tau0_s=8.0, rate0=1.0, rate1=0.0,
                          max_accel_rad_s2=peak * 0.5) is None


def test_a_realtime_link_streams_feedback_at_100_hz_and_stops_when_asked(demo, jt):
    link = SimLink(demo.leg, initial_q=jt.start_rad)
    link.connect()
    try:
        link.attach_guard(RuntimeGuard(link.limits))
        sub = link.subscribe(maxsize=10000)
        got = []
        cb = link.subscribe(got.append)
        rid = link.execute(jt)
        time.sleep(1.0)
        link.stop()
        out = link.wait(rid, timeout=20)
        assert out is not None and out.ended == "stopped", (out, link.status())
        samples = sub.queue.drain()
        run = [s for s in samples if s.run_id == rid]
        ts = np.array([s.t_s for s in run])
        assert np.allclose(np.diff(ts), 0.01), np.diff(ts)  # every 10 ms of device time
        assert sub.dropped == 0
        assert [s.seq for s in samples] == list(range(samples[0].seq, samples[0].seq + len(samples)))
        assert {s.state for s in run} >= {"running", "stopping"}, {s.state for s in run}
        assert link.stop_latencies_s and link.stop_latencies_s[-1] < 1.0, link.stop_latencies_s
        time.sleep(0.2)
        assert len(got) > 0
        cb.close()
    finally:
        link.disconnect()
    assert link.status().state == "disconnected"


def test_a_full_queue_drops_its_oldest_sample_and_never_blocks(demo, jt):
    link, _ = manual_link(demo, jt)
    sub = link.subscribe(maxsize=5)
    link.advance(1.0)  # 100 samples into a queue of 5
    assert len(sub.queue) == 5 and sub.dropped == 95
    last = sub.queue.drain()
    assert [s.seq for s in last] == list(range(last[0].seq, last[0].seq + 5))


def test_faults_and_trajectories_cross_a_process_boundary_as_plain_values(jt):
    import json

    d = json.loads(json.dumps(jt.to_dict()))
    back = JointTrajectory.from_dict(d)
    assert np.array_equal(back.positions_rad, jt.positions_rad)
    f = Fault("tracking", "knee", 0.05, 0.035, "rad", 3.2, "the tracking error exceeded")
    assert Fault.from_dict(json.loads(json.dumps(f.to_dict()))) == f


def test_an_unpaced_threaded_link_gives_the_manual_run_bit_for_bit(demo, jt):
    ref = simulate(demo.leg, jt)
    link = SimLink(demo.leg, pacing="unpaced", initial_q=jt.start_rad)
    link.connect()
    try:
        link.attach_guard(RuntimeGuard(link.limits))
        rec = TraceRecorder(demo.leg)
        link.add_sink(rec)
        rid = link.execute(jt)
        out = link.wait(rid, timeout=60)
    finally:
        link.disconnect()
    assert out.ended == "completed"
    assert rec.trace().equals(ref.trace)


def test_the_lead_screw_orthosis_limits_torque_through_the_escm_lever():
    from robot.escm import HipESCM, KneeESCM
    from robot.leg import make_leg
    from robot.sim.orthosis import drive_tables

    leg = make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                   knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10), device="orthosis-2014")
    params = SimParams()
    tq, w0, q0, dq = drive_tables(leg, params)
    for j, mech in ((0, HipESCM.from_device(leg.device)), (1, KneeESCM.from_device(leg.device))):
        g = q0[j] + dq[j] * np.arange(tq.shape[1])
        inside = (g >= leg.device.joint(("hip", "knee")[j]).min_rad) & \
            (g <= leg.device.joint(("hip", "knee")[j]).max_rad)
        lever = np.asarray(mech.lever_m(g[inside]))
        np.testing.assert_allclose(tq[j][inside], params.actuator.max_screw_force_n * lever)
    # seed 000 Fig. 6 at 1000 N: 99.68 N m at knee -100 deg, 49.03 N m at -20 deg
    gk = q0[1] + dq[1] * np.arange(tq.shape[1])
    assert np.interp(math.radians(-100), gk, tq[1]) == pytest.approx(99.68, abs=0.05)
    assert np.interp(math.radians(-20), gk, tq[1]) == pytest.approx(49.03, abs=0.05)


def test_every_simulator_parameter_has_a_default_with_its_basis():
    from robot.sim import provenance

    prov = provenance(SimParams())
    assert len(prov) > 25
    for name, p in prov.items():
        assert p["basis"], name
    assumed = [n for n, p in prov.items() if p["assumed"]]
    for must in ("controller.kp_nm_per_rad", "backlash.gap_rad", "friction.coulomb_nm",
                 "encoder.bits", "patient.stiffness_nm_per_rad", "actuator.max_screw_force_n"):
        assert must in assumed


def test_the_effort_window_spans_blocks_of_one_sample_and_empty_ones():
    from robot.links.base import FeedbackBlock
    from robot.links.limits import JointLimits

    lim = JointLimits([0, -2, -0.3], [1.4, 0, 0.5], [1, 1.5, 1], [4, 6, 4], [150, 80, 10])
    g = RuntimeGuard(lim)

    def block(t, e, m=1):
        q = np.tile([[0.5, -1.0, 0.0]], (m, 1))
        return FeedbackBlock("running", 1, np.arange(m), np.full(m, t), np.full(m, t), q,
                             np.zeros((m, 3)), np.tile([e], (m, 1)), q, np.zeros((m, 3)))

    assert g.check(block(0.00, [0, 81, 0])) is None  # at the limit: the window starts
    assert g.check(block(0.005, [0, 0, 0], m=0)) is None  # a chunk without a sample
    assert g.check(block(0.01, [0, 82, 0])) is None
    b = g.check(block(0.02, [0, 83, 0]))  # 20 ms at or above the limit
    assert b is not None and (b.fault.check, b.fault.joint, b.action) == ("effort", "knee", "stop")
    assert b.fault.value == 83 and b.fault.limit == 80
    g.reset()
    assert g.check(block(0.00, [0, 81, 0])) is None
    assert g.check(block(0.01, [0, 10, 0])) is None  # dropped below: the window restarts
    assert g.check(block(0.02, [0, 81, 0])) is None
