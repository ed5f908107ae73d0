"""The ROS 2 link drives ``rehab-console sim-robot`` in another process over DDS on
loopback: runs, stops, emergency stops, the watchdogs on both sides, ownership.

Real processes, real DDS (Cyclone, unicast to 127.0.0.1 only, a domain per test).
Timings come from tests/ros2_support.py (watchdog 1.5 s, feedback timeout 1.0 s: a
loaded 2-core machine may not run a process for a few hundred ms)."""

from __future__ import annotations

import math
import re
import signal
import subprocess
import sys
import threading
import time
import warnings

import numpy as np
import pytest

pytest.importorskip("cyclonedds")

import robot.links  # noqa: E402,F401
from robot.demos import seed001_demo  # noqa: E402
from robot.links import GuardConfig, LinkError, RuntimeGuard  # noqa: E402
from robot.links.move import move_to_start  # noqa: E402
from robot.links.ros2.link import Ros2Link  # noqa: E402
from robot.links.ros2.settings import device_ros2_settings  # noqa: E402
from robot.runs import prepare, simulate  # noqa: E402
from robot.sim import SimParams  # noqa: E402
from robot.tracking import TraceRecorder  # noqa: E402
from tests.ros2_support import (  # noqa: E402
    FEEDBACK_S,
    ROOT,
    WATCHDOG_S,
    JointStateObserver,
    SimRobotProcess,
    fresh_domain,
    link_overrides,
    sim_robot,
    wait_until,
)

pytestmark = [pytest.mark.dds, pytest.mark.xdist_group("dds")]

#: one encoder count: the resolution of the measured angles
ENCODER_RAD = SimParams().encoder.resolution_rad
TRACE_RES_RAD = 1e-5
#: the resolution of the measured velocity: one count per 1 ms tick (a leg at rest
#: under its PD reads a few of those through the velocity filter)
COUNT_SPEED = ENCODER_RAD / SimParams().dt_s


@pytest.fixture(scope="module")
def demo():
    return seed001_demo(1)


@pytest.fixture(scope="module")
def jt(demo):
    return prepare(demo.leg, demo.trajectory)


def settings(demo, domain):
    return device_ros2_settings(demo.leg.device, link_overrides(domain))


def connected(demo, domain, **kw) -> tuple[Ros2Link, TraceRecorder]:
    link = Ros2Link(demo.leg, settings=settings(demo, domain), **kw)
    link.connect()
    link.attach_guard(RuntimeGuard(link.limits, GuardConfig(stale_timeout_s=FEEDBACK_S)))
    rec = TraceRecorder(demo.leg)
    link.add_sink(rec)
    return link, rec


def test_a_plan_runs_to_completion_on_the_sim_robot_and_its_trace_equals_the_in_process_simulation(
        demo, jt):
    domain = fresh_domain()
    # what this test compares is the trace, not the watchdog (test_ros2_heartbeat): a
    # longer watchdog, since on a loaded machine this process once went 1.5 s without
    # running its heartbeat thread and the robot released it mid-run
    with sim_robot(domain, demo.leg, initial_q=jt.start_rad, watchdog_s=5.0) as robot:
        link, rec = connected(demo, domain)
        try:
            st = link.status()
            assert st.kind == "ros2" and st.state == "ready"
            assert st.health["owner"] == link.console_id
            assert st.health["trajectory_subscribers"] == 1
            rid = link.execute(jt)
            out = link.wait(rid, timeout=jt.duration_s + 60)
        finally:
            link.disconnect()
        assert out is not None and out.ended == "completed", (out, robot.lines[-10:])
        assert out.repetitions_done == out.repetitions == 1
        h = link.health()
        assert h["out_of_order"] == 0 and h["foreign"] == 0
        # it says what it listens on, and SIGTERM ends it cleanly
        assert any("listens   /joint_trajectory_controller/joint_trajectory" in x for x in robot.lines)
        assert robot.close() == 0 and robot.lines[-1].endswith(" sim-robot: stopped")  # after its time stamp
    tr = rec.trace()
    ref = simulate(demo.leg, jt).trace
    # the same samples: the run starts on the robot's 100 Hz sample grid, so every
    # sample is at the same motion time as the in-process one
    assert len(tr) == len(ref) == int(round(jt.duration_s * 100)) + 1, \
        {k: h[k] for k in ("samples", "stale", "malformed", "latency_p99_s")}
    np.testing.assert_array_equal(tr.motion_t_s, ref.motion_t_s)
    np.testing.assert_array_equal(tr.planned_q_rad, ref.planned_q_rad)
    # The tolerance: one encoder count (plus the trace's 1e-5 rad grid).  Both runs are
    # the same physics fed the same setpoints at the same 1 kHz ticks from the same
    # settled rest; the setpoints differ only by the nanosecond rounding of the stamps
    # and of time_from_start (< 1e-9 s x < 1 rad/s), which may move a reading across
    # an encoder count, never further (the guard's path tolerance is 2 deg = 0.035 rad).
    d = np.abs(tr.measured_q_rad - ref.measured_q_rad)
    assert d.max() <= ENCODER_RAD + TRACE_RES_RAD, d.max(axis=0)
    # and most samples are the same reading
    assert np.mean(d.max(axis=1) == 0.0) > 0.9


def _refusal(link, traj):
    from robot.links import TrajectoryRefused

    try:
        link.execute(traj)
    except TrajectoryRefused as e:
        return e
    raise AssertionError("the trajectory was not refused")


def _planned_accel_within(trace, limits):
    """Finite differences of the planned velocity within the acceleration limits (with
    the 1e-3 rate tolerance, and the trace's 1e-4 rad/s velocity grid over 10 ms)."""
    pa = np.diff(trace.planned_qd_rad_s, axis=0) / np.diff(trace.t_s)[:, None]
    slack = 2e-4 / 0.01
    assert np.all(np.abs(pa) <= limits.max_accel_rad_s2 * (1 + 1e-3) + slack)


def test_stop_across_the_processes_decelerates_within_the_limits_and_holds(demo, jt):
    domain = fresh_domain()
    with sim_robot(domain, demo.leg, initial_q=jt.start_rad) as robot:
        link, _ = connected(demo, domain)
        rec = TraceRecorder(demo.leg, run_id=1)
        link.add_sink(rec)
        try:
            rid = link.execute(jt)
            assert rid == 1
            wait_until(lambda: (link.status().motion_t_s or 0) >= 4.0, 60, "4 s into the run")
            link.stop()
            assert link.status().state == "stopping"
            out = link.wait(rid, timeout=30)
            assert out is not None and out.ended == "stopped" and not out.emergency, out
            assert 4.0 <= out.motion_t_s < jt.duration_s
            # then it holds: a second of feedback after the stop stays where it stopped
            n0 = len(rec)
            q_stop = np.array(link._last_q)
            sub = link.subscribe(maxsize=10000)
            time.sleep(1.0)
            after = sub.queue.drain()
            sub.close()
            # the plan again needs a move back to its start: the validated rest-to-rest move
            assert "starts away" in str(_refusal(link, jt))
            back = move_to_start(link._last_q, jt.start_rad, link.limits)
            out_back = link.wait(link.execute(back), timeout=back.duration_s + 30)
        finally:
            link.disconnect()
        assert out_back.ended == "completed"
        assert np.max(np.abs(link._last_q - jt.start_rad)) < math.radians(0.3)
        assert after, "no feedback after the stop"
        drift = max(np.max(np.abs(np.array(s.position_rad) - q_stop)) for s in after)
        assert drift < math.radians(0.2), drift
        settled = [s for s in after if s.t_s >= after[0].t_s + 0.3]  # past the PD's settling
        assert max(np.max(np.abs(s.velocity_rad_s)) for s in settled) < COUNT_SPEED
        assert len(rec) == n0  # the run's trace ends with it
        assert robot.proc.poll() is None
    tr = rec.trace()
    # the commanded deceleration stays within the acceleration limits ...
    _planned_accel_within(tr, link.limits)
    # ... ends at rest, and the measured motion follows it to rest
    assert np.max(np.abs(tr.planned_qd_rad_s[-1])) == 0.0
    assert np.max(np.abs(tr.measured_qd_rad_s[-1])) < 0.05
    assert tr.motion_t_s[-1] == pytest.approx(out.motion_t_s, abs=1e-6)
    # the robot followed the ramp: the tracking error stayed within the guard's tolerance
    err = np.abs(tr.planned_q_rad - tr.measured_q_rad).max()
    assert err < GuardConfig().path_tolerance_rad[0]


def test_emergency_stop_across_the_processes_holds_at_once_and_reset_releases_it(demo, jt):
    domain = fresh_domain()
    with sim_robot(domain, demo.leg, initial_q=jt.start_rad) as robot:
        link, rec = connected(demo, domain)
        try:
            rid = link.execute(jt)
            wait_until(lambda: (link.status().motion_t_s or 0) >= 4.0, 60, "4 s into the run")
            sub = link.subscribe(maxsize=10000)
            q_at = np.array(link._last_q)
            link.estop()
            out = link.wait(rid, timeout=5)
            assert out is not None and out.ended == "stopped" and out.emergency
            assert out.fault.check == "estop"
            assert link.status().state == "fault"
            line = robot.wait_line(r"emergency stop: holding", 10 * WATCHDOG_S).string
            # the robot's log says when, to the ms, in local time (read beside the console's)
            stamp = re.match(r"(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d{3}) sim-robot: ", line)
            assert stamp, line
            logged = time.mktime(time.strptime(stamp[1][:19], "%Y-%m-%d %H:%M:%S"))
            assert abs(time.time() - logged) < 10 * WATCHDOG_S + 1
            time.sleep(1.0)
            held = sub.queue.drain()
            sub.close()
            # a trajectory is refused while the e-stop is engaged: the link says why
            with pytest.raises(LinkError, match="emergency stop"):
                link.execute(jt)
            link.reset()
            robot.wait_line(r"emergency stop released", 10 * WATCHDOG_S)
            assert link.status().state == "ready"
        finally:
            link.disconnect()
    # held at once: within 1 deg of where the e-stop found it, and still after a second
    last = np.array(held[-1].position_rad)
    assert np.max(np.abs(last - q_at)) < math.radians(1.0)
    assert np.max(np.abs(held[-1].velocity_rad_s)) < COUNT_SPEED
    late = [s for s in held if s.t_s >= held[-1].t_s - 0.5]
    assert max(np.max(np.abs(np.array(s.position_rad) - last)) for s in late) < math.radians(0.05)


def test_the_next_link_of_this_console_releases_its_emergency_stop_and_the_plan_runs(demo, jt):
    """A run per link, as the console makes them: a run ends with an emergency stop and its
    link disconnects without reset; the next link to the robot releases the e-stop this
    process sent (health says so) and its plan moves the robot (it was refused before)."""
    domain = fresh_domain()
    with sim_robot(domain, demo.leg, initial_q=jt.start_rad) as robot:
        link, _ = connected(demo, domain)
        try:
            rid = link.execute(jt)
            wait_until(lambda: (link.status().motion_t_s or 0) >= 1.0, 60, "1 s into the run")
            link.estop()
            assert link.wait(rid, timeout=5).emergency
            n_hold = len(robot.lines)
            robot.wait_line(r"emergency stop: holding", 10 * WATCHDOG_S)
            assert not link.estop_released and link.health()["estop_released"] is False
        finally:
            link.disconnect()
        back = move_to_start(link._last_q, jt.start_rad, link.limits)
        second, _ = connected(demo, domain)
        rec = TraceRecorder(demo.leg, run_id=2)  # the plan (run 1 is the move back)
        second.add_sink(rec)
        try:
            robot.wait_line(r"emergency stop released", 10 * WATCHDOG_S, start=n_hold)
            assert second.health()["estop_released"] is True
            out = second.wait(second.execute(back), timeout=back.duration_s + 30)
            assert out.ended == "completed", out
            rid = second.execute(jt)
            assert rid == 2
            wait_until(lambda: (second.status().motion_t_s or 0) >= 2.0, 60, "2 s into the 2nd run")
            moving = len(robot.lines)  # the plan was accepted and moves
            second.stop()
            out = second.wait(rid, timeout=30)
            after = second.status()
        finally:
            second.disconnect()
        log = "\n".join(robot.lines[n_hold:])
        assert out.ended == "stopped" and not out.emergency, (out, log)
        released = next(i for i, x in enumerate(robot.lines) if "emergency stop released" in x)
        # nothing this link sent from the release until its plan moved was refused (the
        # lines after the stop are another matter: a guard may hold the robot then, and
        # the message says so)
        assert not any("refused" in x for x in robot.lines[released:moving]), \
            (log, after.state, after.fault)
        if after.state == "fault":  # seen once in CI (load): evidence for whoever looks next
            warnings.warn(f"the link held the robot after its controlled stop: {after.fault}\n{log}",
                          RuntimeWarning, stacklevel=1)
    tr = rec.trace()
    # the robot moved with the plan: it covered more than 2 s of the circle, tracking it
    assert len(tr.t_s) >= 150
    moved = np.ptp(tr.measured_q_rad[:, 0])
    assert moved > math.radians(1.0), moved
    assert np.abs(tr.planned_q_rad - tr.measured_q_rad).max() < GuardConfig().path_tolerance_rad[0]


def _rest_time(samples, t_from, v_tol=COUNT_SPEED, q_tol=0.05 * math.pi / 180):
    """The stamp from which the robot stays at rest: every later sample slower than
    ``v_tol`` and within ``q_tol`` of the last position."""
    st = np.array([s[0] for s in samples])
    q = np.array([s[2] for s in samples])
    v = np.array([s[3] for s in samples])
    moving = (np.abs(v).max(axis=1) >= v_tol) | (np.abs(q - q[-1]).max(axis=1) >= q_tol)
    idx = np.flatnonzero(moving & (st >= t_from))
    return st[idx[-1] + 1] if len(idx) else t_from


def test_sigkill_of_the_console_makes_the_sim_robot_stop_and_hold_within_its_watchdog(demo, jt):
    domain = fresh_domain()
    with sim_robot(domain, demo.leg, initial_q=jt.start_rad) as robot:
        obs = JointStateObserver(settings(demo, domain))
        child = subprocess.Popen([sys.executable, "tests/ros2_console_child.py", str(domain)],
                                 cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            line = ""
            deadline = time.monotonic() + 240
            while "RUNNING" not in line and time.monotonic() < deadline and child.poll() is None:
                line = child.stdout.readline()
            assert "RUNNING" in line, child.stdout.read() if child.poll() is not None else line
            n_lines = len(robot.lines)
            time.sleep(0.5)
            t_kill = time.time()
            child.send_signal(signal.SIGKILL)
            child.wait(10)
            # whichever goes silent first past the timeout: the heartbeat or the stream
            m = robot.wait_line(r"watchdog: (?:heartbeat|trajectory stream) silent for ([0-9.]+) s: "
                                r"decelerating over ([0-9.]+) s", 20 * WATCHDOG_S, start=n_lines)
            robot.wait_line(r"owner child-console released", 10 * WATCHDOG_S, start=n_lines)
            time.sleep(1.5)
            samples = obs.snapshot()
        finally:
            if child.poll() is None:
                child.kill()
            obs.close()
    silent_s, ramp_s = float(m.group(1)), float(m.group(2))
    # it was moving when the console died
    before = [s for s in samples if s[0] <= t_kill]
    assert np.max(np.abs(before[-1][3])) > 0.02
    t_rest = _rest_time(samples, t_kill)
    # measured on the JointState stream: at rest within the watchdog timeout + the
    # deceleration ramp (+ the 5 ms loop and 0.5 s for a loaded machine's scheduling)
    assert silent_s >= WATCHDOG_S
    assert t_rest - t_kill <= WATCHDOG_S + ramp_s + 0.5, (t_rest - t_kill, silent_s, ramp_s)
    # and it decelerated, not jumped: the measured speed falls smoothly (finite
    # differences of the measured velocity within the acceleration limits x 1.5 for the
    # PD's overshoot and the velocity filter)
    seg = [s for s in samples if t_kill <= s[0] <= t_rest + 0.2]
    st = np.array([s[0] for s in seg])
    v = np.array([s[3] for s in seg])
    acc = np.abs(np.diff(v, axis=0) / np.diff(st)[:, None])
    limits = robot_limits(demo)
    assert np.all(acc <= 1.5 * limits.max_accel_rad_s2 + 0.5), acc.max(axis=0)
    # held afterwards
    late = [s for s in samples if s[0] >= t_rest]
    assert late and max(np.max(np.abs(np.array(s[2]) - np.array(late[-1][2]))) for s in late) \
        < math.radians(0.05)


def robot_limits(demo):
    from robot.links import joint_limits

    return joint_limits(demo.leg)


def test_killing_the_sim_robot_makes_the_consoles_guard_stop_the_run_and_record_the_fault(demo, jt):
    domain = fresh_domain()
    robot = SimRobotProcess(domain, demo.leg, initial_q=jt.start_rad)
    try:
        robot.wait_ready()
        link, rec = connected(demo, domain)
        rid = link.execute(jt)
        wait_until(lambda: (link.status().motion_t_s or 0) >= 3.0, 60, "3 s into the run")
        robot.proc.send_signal(signal.SIGKILL)
        robot.proc.wait(10)
        out = link.wait(rid, timeout=10 * FEEDBACK_S)
        st = link.status()
        link.disconnect()
    finally:
        robot.close()
    assert out is not None and out.ended == "guard" and out.emergency, out
    f = out.fault
    assert f.check == "stale" and f.unit == "s" and f.limit == FEEDBACK_S
    # detected within 100 ms of the timeout: f.value is the feedback's age when the
    # watchdog thread saw it (it looks every 5 ms)
    assert FEEDBACK_S < f.value <= FEEDBACK_S + 0.1, f.value
    assert st.state == "fault" and st.fault == f


def test_a_second_console_is_refused_and_the_robot_ignores_its_trajectories(demo, jt):
    domain = fresh_domain()
    with sim_robot(domain, demo.leg, initial_q=jt.start_rad) as robot:
        a, _ = connected(demo, domain, console_id="console-a")
        try:
            b = Ros2Link(demo.leg, settings=settings(demo, domain), console_id="console-b")
            with pytest.raises(LinkError, match="console-a"):
                b.connect()
            assert b.status().state == "disconnected"
            # a console that skips the link's check and publishes anyway: ignored
            from robot.links.ros2.dds import QOS_COMMAND, Endpoints, open_participant
            from robot.links.ros2.msgs import Header, JointTrajectoryPoint, Time, duration_of_s
            from robot.links.ros2.msgs import JointTrajectory as Msg

            s = settings(demo, domain)
            ep = Endpoints(open_participant(s))
            w = ep.writer(s.trajectory_topic, Msg, QOS_COMMAND)
            q0 = list(map(float, a._last_q))
            q1 = [q0[0] + 0.005, q0[1], q0[2]]
            msg = Msg(Header(Time(0, 0), "intruder"), list(s.joint_names),
                      [JointTrajectoryPoint(q0, [0.0] * 3, [0.0] * 3, [], duration_of_s(0.0)),
                       JointTrajectoryPoint(q1, [0.0] * 3, [0.0] * 3, [], duration_of_s(1.0))])
            wait_until(lambda: w.get_matched_subscriptions(), 30, "the robot's subscriber")
            w.write(msg)
            robot.wait_line(r"trajectory from intruder refused: not the owner", 10 * WATCHDOG_S)
            ep.close()
            # the owner still drives it
            rid = a.execute(jt)
            wait_until(lambda: (a.status().motion_t_s or 0) >= 1.0, 60, "1 s into the run")
            a.stop()
            assert a.wait(rid, timeout=30).ended == "stopped"
        finally:
            a.disconnect()
        # released: now the second console may drive it
        robot.wait_line(r"owner console-a released: released by its console", 10 * WATCHDOG_S)
        b2 = Ros2Link(demo.leg, settings=settings(demo, domain), console_id="console-b")
        b2.connect()
        try:
            assert b2.status().health["owner"] == "console-b"
        finally:
            b2.disconnect()


class _StalledReceiver(Ros2Link):
    """A link whose receiver thread never takes a JointState sample (as one that gets no
    turn on a busy machine): only the watchdog's own take sees them."""

    def _rx_take_samples(self) -> None:
        return None


def test_samples_that_came_in_time_are_not_a_stale_robot_when_the_receiver_has_no_turn(demo, jt):
    """The watchdog takes what the reader holds before it holds the robot: a run whose
    receiver never runs goes on past several feedback timeouts, and the guard still sees
    the samples; the robot going silent is still a stale fault."""
    domain = fresh_domain()
    with sim_robot(domain, demo.leg, initial_q=jt.start_rad) as robot:
        link = _StalledReceiver(demo.leg, settings=settings(demo, domain))
        # connect waits for a first sample, which this receiver never takes: the watchdog
        # is not running yet, so take for it until connected
        stop = threading.Event()

        def feed():
            while not stop.is_set():
                try:
                    link._take_samples()
                except Exception:  # noqa: BLE001 - not open yet / closed
                    pass
                time.sleep(0.01)

        th = threading.Thread(target=feed, daemon=True)
        th.start()
        link.connect()
        stop.set()
        th.join(5)
        link.attach_guard(RuntimeGuard(link.limits, GuardConfig(stale_timeout_s=FEEDBACK_S)))
        rec = TraceRecorder(demo.leg)
        link.add_sink(rec)
        try:
            rid = link.execute(jt)
            t_run = 3 * FEEDBACK_S + 1.0
            wait_until(lambda: (link.status().motion_t_s or 0) >= t_run or link.status().state == "fault",
                       60 + t_run, f"{t_run:g} s into the run")
            st = link.status()
            assert st.state == "running", st.fault
            assert len(rec) > 50 * t_run  # the guard saw the samples (100 Hz, some dropped late)
            # the robot going silent is still a stale fault
            robot.proc.kill()
            out = link.wait(rid, timeout=10 * FEEDBACK_S + 30)
            assert out is not None and out.fault is not None and out.fault.check in ("stale", "link")
        finally:
            link.disconnect()
