"""``Ros2Link``: the device link to a ros2_control robot over DDS.

What goes out (ROS 2 names; :mod:`.settings` has the topics):

* the run's reference as ``trajectory_msgs/JointTrajectory`` on
  ``/<controller>/joint_trajectory``, streamed: every ``stream_period_s`` a message
  covering ``stream_horizon_s`` ahead (:meth:`Schedule.window`; the same knots, so the
  controller's quintic interpolation is the trajectory's own), stamped in the robot's
  clock (estimated from the JointState stamps) and ``header.frame_id`` = this console's
  id;
* a controlled stop, a pause or a resume as a message whose reference ramps the rate
  along the path within the acceleration limits, taking effect ``command_lead_s`` after
  the call; once at rest, an empty trajectory (the JTC's stop-and-hold in ROS 1 and in
  ros2_controllers before 4.5.0; later ones reject it, the hold point of the ramp
  holds there);
* an emergency stop: a one-point trajectory at the measured position (hold there at
  once, what every JTC takes), the empty trajectory, and ``true`` on the e-stop topic;
* the heartbeat (``std_msgs/Header``: ``frame_id`` = console id) every
  ``heartbeat_period_s`` while connected; a zero stamp releases the robot.

What comes in: ``/joint_states`` (a best-effort reader: it matches any publisher),
the owner (``std_msgs/String``), other consoles' heartbeats.  Each JointState sample is
taken in stamp order: an older or repeated stamp is dropped (``out_of_order``), so is
one older than ``feedback_timeout_s`` on the robot's clock (``stale``), one from a
second publisher (``foreign``), one without the three joints (``malformed``).  The
accepted samples are :class:`~robot.links.base.FeedbackSample` s with the planned
values of the link's own reference at their stamps; the attached guards see every one
before the next is taken.

Three threads: the receiver (samples, guards, run transitions), the sender
(heartbeats, the stream, discovery) and the watchdog (every 5 ms: no fresh sample for
``feedback_timeout_s`` holds and latches a ``stale`` fault, whatever the other two are
doing; it takes what the reader holds itself when the receiver lags by half of that;
a robot whose trajectory subscriber
vanishes, or that grants itself to another console, is a ``link`` fault).

Connection: ``connect`` waits for the robot (a subscriber on the trajectory topic, a
publisher of JointState with the device's joint names), refuses when another console's
heartbeat is live or the robot names another owner, then claims it and waits for the
robot to name this console (when the robot has an owner topic).  An emergency stop
this console's process sent to the robot (``true`` on the e-stop topic) and did not
release (:meth:`Ros2Link.reset`) is released by the next link that connects to it from
this process, once the robot is claimed: a new run is a new, deliberate start, as with
the in-process simulation (``health["estop_released"]`` says it happened).  An
emergency stop another process sent is never released from here.
"""

from __future__ import annotations

import collections
import math
import os
import socket
import threading
import time
import uuid
from typing import Any

import numpy as np
from cyclonedds.core import ReadCondition, SampleState, WaitSet
from cyclonedds.util import duration

from ...leg import Leg
from ..base import (
    DeviceLink,
    Fault,
    FeedbackBlock,
    LinkError,
    LinkStatus,
    RunOutcome,
    TrajectoryRefused,
    check_trajectory,
)
from ..guard import GuardConfig, RuntimeGuard
from ..limits import JointLimits, joint_limits
from ..trajectory import JointTrajectory
from .dds import (
    QOS_COMMAND,
    QOS_FEEDBACK_READ,
    QOS_HEARTBEAT,
    QOS_LATCHED,
    Endpoints,
    open_participant,
)
from .msgs import (
    Bool,
    Header,
    JointState,
    JointTrajectoryPoint,
    String,
    Time,
    duration_of_s,
    stamp_ns,
    time_of_ns,
)
from .msgs import JointTrajectory as JointTrajectoryMsg
from .settings import Ros2Settings
from .stream import Schedule

__all__ = ["Ros2Link", "new_console_id"]

_BACK_S = 0.05          # each message starts this long before the robot's now
_START_LEAD_S = 0.25    # a run starts this long after execute() (its message arrives first)
_ALIGN_S = 0.01         # a run starts on the robot's 100 Hz sample grid
_WATCHDOG_S = 0.005
_OFFSET_WINDOW_S = 2.0


#: (domain, e-stop topic) of the robots this process's links sent ``true`` to, not
#: released since (a new link per run: the next connect releases it, see the docstring).
_ESTOPS_SENT: set[tuple[int, str]] = set()
_ESTOPS_LOCK = threading.Lock()


def new_console_id() -> str:
    """``rehab-console@<host>:<pid>:<random>``: unique per link."""
    return f"rehab-console@{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


class _Run:
    def __init__(self, run_id: int, traj: JointTrajectory, schedule: Schedule):
        self.id = run_id
        self.traj = traj
        self.schedule = schedule
        self.started_t = schedule.t_start_s
        self.stopping = False
        self.pausing = False
        self.fault: Fault | None = None
        self.tau = 0.0
        self.stop_called_wall: float | None = None
        self.stop_ramp_t0: float | None = None


class Ros2Link(DeviceLink):
    """The ROS 2 link (see the module docstring).

    Args:
        leg: the patient (limits, and the device whose ``ros2`` block gave ``settings``).
        settings: :class:`Ros2Settings`.
        limits: the link's limits (default :func:`joint_limits` of the leg).
        console_id: this console's id on the wire (default :func:`new_console_id`).
    """

    kind = "ros2"

    def __init__(self, leg: Leg, *, settings: Ros2Settings, limits: JointLimits | None = None,
                 console_id: str | None = None):
        super().__init__()
        self.leg = leg
        self.settings = settings
        self.limits = limits or joint_limits(leg)
        self.console_id = console_id or new_console_id()
        self._lock = threading.RLock()
        self._take_lock = threading.Lock()
        self._ended = threading.Condition(self._lock)
        self._state = "disconnected"
        self._fault: Fault | None = None
        self._run: _Run | None = None
        self._guards: list[RuntimeGuard] = []
        self._fresh_guard = RuntimeGuard(self.limits, GuardConfig(
            stale_timeout_s=settings.feedback_timeout_s))
        self._outcomes: dict[int, RunOutcome] = {}
        self._last_outcome: RunOutcome | None = None
        self._threads: list[threading.Thread] = []
        self._shutdown = threading.Event()
        self._ep: Endpoints | None = None
        #: this link released an e-stop an earlier link of this process had sent
        self.estop_released = False
        self._reset_counters()

    def _reset_counters(self) -> None:
        self._seq = 0
        self._epoch_ns: int | None = None
        self._offsets: collections.deque[tuple[float, int]] = collections.deque()
        self._offset_ns = 0
        self._last_stamp_ns: int | None = None
        self._publisher: Any = None
        self._map: tuple[tuple[str, ...], list[int] | None] = ((), None)
        self.last_feedback_clock_s: float | None = None
        self._last_q = np.zeros(3)
        self._last_t = 0.0
        self._hold_q = np.zeros(3)
        self.counters = {"samples": 0, "out_of_order": 0, "stale": 0, "foreign": 0, "malformed": 0,
                         "messages_sent": 0}
        #: seconds from each sample's stamp to its arrival (robot clock, estimated)
        self.latencies_s: collections.deque[float] = collections.deque(maxlen=20000)
        self._arrivals: collections.deque[float] = collections.deque(maxlen=2000)
        self._owner: str | None = None
        self._others: dict[str, float] = {}
        self._matched = {"trajectory_subscribers": 0, "joint_state_publishers": 0}
        #: wall seconds (perf_counter) from each stop() to the robot time its ramp starts
        self.stop_leads_s: list[float] = []

    # -- robot time ---------------------------------------------------------------------
    def _robot_s(self, ns: int) -> float:
        return (ns - self._epoch_ns) * 1e-9

    def _robot_ns(self, t_s: float) -> int:
        return self._epoch_ns + int(round(t_s * 1e9))

    def robot_now_s(self) -> float:
        """The robot's time now (s since the first sample), from the clock offset that
        the JointState stamps show."""
        return self._robot_s(time.time_ns() + self._offset_ns)

    # -- connection ---------------------------------------------------------------------
    def connect(self) -> LinkStatus:
        with self._lock:
            if self._state != "disconnected":
                return self.status()
            self._reset_counters()
            self._fault = None
            s = self.settings
            self._ep = ep = Endpoints(open_participant(s))
            self._w_traj = ep.writer(s.trajectory_topic, JointTrajectoryMsg, QOS_COMMAND)
            self._w_hb = ep.writer(s.heartbeat_topic, Header, QOS_HEARTBEAT)
            self._w_estop = ep.writer(s.estop_topic, Bool, QOS_COMMAND) if s.estop_topic else None
            self._r_js = ep.reader(s.joint_states_topic, JointState, QOS_FEEDBACK_READ)
            self._r_hb = ep.reader(s.heartbeat_topic, Header, QOS_HEARTBEAT)
            self._r_owner = ep.reader(s.owner_topic, String, QOS_LATCHED) if s.owner_topic else None
            self._ws = WaitSet(ep.dp)
            for r in (self._r_js, self._r_hb, self._r_owner):
                if r is not None:
                    self._ws.attach(ReadCondition(r, SampleState.NotRead))
            self._state = "connected"
            self._shutdown.clear()
            self._claiming = False
        # the receiver and the sender from the start: the sender heartbeats from the
        # claim on (the robot's watchdog counts from the first heartbeat, and waiting for
        # the grant or releasing an e-stop may take longer than it) and keeps the
        # discovery counts current before the link says ready
        self._threads = []
        for target, name in ((self._rx_loop, "ros2-link-rx"), (self._tx_loop, "ros2-link-tx")):
            th = threading.Thread(target=target, name=name, daemon=True)
            th.start()
            self._threads.append(th)
        try:
            self._await_robot()
        except LinkError:
            self._close()
            raise
        th = threading.Thread(target=self._watchdog_loop, name="ros2-link-watchdog", daemon=True)
        th.start()
        self._threads.append(th)
        return self.status()

    def _await_robot(self) -> None:
        s = self.settings
        deadline = time.monotonic() + s.connect_timeout_s

        def until(cond, what: str) -> None:
            while not cond():
                if time.monotonic() > deadline:
                    raise LinkError(f"no robot on DDS domain {s.domain_id} within "
                                    f"{s.connect_timeout_s:g} s: {what}")
                time.sleep(0.01)

        until(lambda: bool(self._w_traj.get_matched_subscriptions()),
              f"nothing subscribes {s.trajectory_topic}")
        until(lambda: self.last_feedback_clock_s is not None,
              f"no {s.joint_states_topic} with the joints {', '.join(s.joint_names)}")
        # another console driving it?  listen one watchdog period for live heartbeats
        t_listen = time.monotonic() + min(s.watchdog_timeout_s, max(0.0, deadline - time.monotonic()))
        while time.monotonic() < t_listen:
            self._refuse_if_taken()
            time.sleep(0.01)
        self._refuse_if_taken()
        with self._lock:
            self._claiming = True
        self._heartbeat()
        if s.owner_topic is not None:
            def granted():
                self._refuse_if_taken()
                return self._owner == self.console_id
            until(granted, f"the robot did not name this console on {s.owner_topic}")
        self._release_own_estop(deadline)
        self._discovery()  # what the status says from now on is what DDS matched now
        with self._lock:
            self._state = "ready"
            self._hold_q = self._last_q.copy()

    def _estop_key(self) -> tuple[int, str] | None:
        s = self.settings
        return None if s.estop_topic is None else (s.domain_id, s.estop_topic)

    def _release_own_estop(self, deadline: float) -> None:
        """Send ``false`` on the e-stop topic when this process sent ``true`` there and
        did not release it (reliably: to every matched subscriber, acknowledged, before
        the first trajectory)."""
        key = self._estop_key()
        with _ESTOPS_LOCK:
            if key is None or key not in _ESTOPS_SENT:
                return
        w = self._w_estop
        until = min(deadline, time.monotonic() + 2.0)
        while not w.get_matched_subscriptions() and time.monotonic() < until:
            time.sleep(0.01)
        if not w.get_matched_subscriptions():
            return  # nobody listens to the e-stop topic (a stock robot): nothing to release
        self._write(w, Bool(False))
        w.wait_for_acks(duration(seconds=max(0.1, min(2.0, deadline - time.monotonic()))))
        with _ESTOPS_LOCK:
            _ESTOPS_SENT.discard(key)
        self.estop_released = True

    def _refuse_if_taken(self) -> None:
        now = time.monotonic()
        with self._lock:
            others = [c for c, t in self._others.items()
                      if now - t <= self.settings.watchdog_timeout_s]
            owner = self._owner
        if owner and owner != self.console_id:
            raise LinkError(f"the robot is driven by another console ({owner}): refused")
        if others and owner != self.console_id:
            raise LinkError(f"another console ({others[0]}) is driving on DDS domain "
                            f"{self.settings.domain_id}: refused")

    def disconnect(self) -> None:
        with self._lock:
            if self._state == "disconnected":
                return
            if self._run is not None:
                self._send_hold(self._last_q.copy())
                self._finish("stopped", emergency=True, fault=None)
        self._close()

    def _close(self) -> None:
        with self._lock:
            if self._ep is not None and getattr(self, "_claiming", False):
                try:
                    self._w_hb.write(Header(Time(0, 0), self.console_id))  # release
                except Exception:  # noqa: BLE001 - closing anyway
                    pass
            self._shutdown.set()
        for th in self._threads:
            if th is not threading.current_thread():
                th.join(timeout=5.0)
        self._threads = []
        with self._lock:
            if self._ep is not None:
                self._ep.close()
                self._ep = None
            self._state = "disconnected"
            self._claiming = False

    def measured_position_rad(self) -> np.ndarray:
        """The joint angles of the last feedback sample (rad, (3,)): where the device is,
        for a run's pre-flight (a move to the plan's start when it is away from it)."""
        with self._lock:
            return self._last_q.copy()

    def status(self) -> LinkStatus:
        with self._lock:
            r = self._run
            return LinkStatus(self.kind, self._state, self._fault, self._last_t,
                              None if r is None else r.id, None if r is None else r.tau,
                              None if r is None else r.traj.duration_s, self._last_outcome,
                              self.health())

    def health(self) -> dict[str, Any]:
        """What the Run view shows about the link: where it points, discovery, the
        feedback's rate, age and latency, and the samples it dropped."""
        now = time.monotonic()
        with self._lock:
            arr = [a for a in self._arrivals if now - a <= 1.0]
            lat = np.array(list(self.latencies_s)[-500:]) if self.latencies_s else None
            age = None if self.last_feedback_clock_s is None else now - self.last_feedback_clock_s
            return {
                "domain_id": self.settings.domain_id,
                "controller": self.settings.controller,
                "trajectory_topic": self.settings.trajectory_topic,
                "joint_states_topic": self.settings.joint_states_topic,
                "console_id": self.console_id,
                "owner": self._owner,
                "other_consoles": sorted(c for c, t in self._others.items()
                                         if now - t <= self.settings.watchdog_timeout_s),
                **self._matched,
                "feedback_hz": float(len(arr)),
                "feedback_age_s": age,
                "latency_p50_s": None if lat is None else float(np.percentile(lat, 50)),
                "latency_p99_s": None if lat is None else float(np.percentile(lat, 99)),
                "estop_released": self.estop_released,
                **self.counters,
            }

    @property
    def t_s(self) -> float:
        return self._last_t

    # -- guards ---------------------------------------------------------------------------
    def attach_guard(self, guard: RuntimeGuard) -> None:
        with self._lock:
            self._guards.append(guard)

    def check_fresh(self) -> None:
        """The watchdog's check (its thread calls it every 5 ms).  When the receiver has
        accepted no sample for half of ``feedback_timeout_s``, the watchdog takes what
        the reader holds itself (samples that came while the receiver thread had no turn:
        a loaded machine, a busy interpreter), then checks freshness as always: no
        accepted sample for ``feedback_timeout_s`` holds the robot with a ``stale`` fault,
        and so does a take that was due anyway and found only samples too old to keep."""
        with self._lock:
            if self._state in ("disconnected", "connected", "fault") or self._shutdown.is_set():
                return
            last = self.last_feedback_clock_s
            age = None if last is None else time.monotonic() - last
            half = 0.5 * self.settings.feedback_timeout_s
            stale_before = self.counters["stale"]
        if age is not None and age > half:
            try:
                self._take_samples()
            except Exception:  # noqa: BLE001 - entities deleted while closing
                if self._shutdown.is_set():
                    return
                raise
        with self._lock:
            if self._state in ("disconnected", "connected", "fault") or self._shutdown.is_set():
                return
            now = time.monotonic()
            if age is not None and self.counters["stale"] > stale_before:
                b = self._fresh_guard.check_fresh(now, last, self._last_t)
                if b is not None:  # due before the take, which kept nothing fresh enough
                    self._estop(b.fault, ended="guard")
                    return
            for g in [self._fresh_guard, *self._guards]:
                b = g.check_fresh(now, self.last_feedback_clock_s, self._last_t)
                if b is not None:
                    self._estop(b.fault, ended="guard")
                    return

    # -- motion ---------------------------------------------------------------------------
    def execute(self, trajectory: JointTrajectory) -> int:
        with self._lock:
            if self._state != "ready":
                raise LinkError(f"execute needs the link ready (it is {self._state}"
                                + (f": {self._fault.reason}" if self._fault else "") + ")")
            fault = check_trajectory(trajectory, self.limits, current_q=self._last_q)
            if fault is not None:
                raise TrajectoryRefused(fault)
            t0 = self.robot_now_s() + _START_LEAD_S
            t0 = self._last_stamp_t() + math.ceil((t0 - self._last_stamp_t()) / _ALIGN_S) * _ALIGN_S
            rid = next(self._run_ids)
            self._run = _Run(rid, trajectory, Schedule(trajectory, t0))
            self._state = "running"
            for g in self._guards:
                g.reset()
            self._stream(force_from=t0)
        return rid

    def _last_stamp_t(self) -> float:
        return self._robot_s(self._last_stamp_ns)

    def _ramp(self, rate1: float):
        r = self._run
        t0 = self.robot_now_s() + self.settings.command_lead_s
        return t0, r.schedule.ramp_to(t0, rate1, max_accel_rad_s2=self.limits.max_accel_rad_s2,
                                      max_speed_rad_s=self.limits.max_speed_rad_s)

    def pause(self) -> None:
        with self._lock:
            r = self._run
            if r is None or self._state != "running":
                raise LinkError(f"pause needs a running trajectory (the link is {self._state})")
            _, ramp = self._ramp(0.0)
            if ramp is None:
                raise LinkError("no pause ramp keeps the acceleration limits here; stop instead")
            r.schedule.add(ramp)
            r.pausing = True
            self._state = "paused"
            self._stream()

    def resume(self) -> None:
        with self._lock:
            r = self._run
            if r is None or self._state != "paused":
                raise LinkError(f"resume needs a paused run (the link is {self._state})")
            _, ramp = self._ramp(1.0)
            if ramp is None:
                raise LinkError("no resume ramp keeps the acceleration limits here")
            r.schedule.add(ramp)
            r.pausing = False
            self._state = "running"
            self._stream()

    def stop(self, fault: Fault | None = None) -> None:
        called = time.perf_counter()
        with self._lock:
            r = self._run
            if r is None or self._state not in ("running", "paused", "stopping"):
                return
            if r.stopping:
                if fault is not None and r.fault is None:
                    r.fault = fault
                return
            t0, ramp = self._ramp(0.0)
            if ramp is None:
                if r.schedule.rate_at(t0)[0] >= r.traj.duration_s:  # it ends before the stop would
                    r.stopping, r.fault = True, fault
                    self._state = "stopping"
                    return
                self._estop(fault or Fault("no_safe_stop", None, None, None, "", self._last_t,
                                           "no controlled stop keeps the acceleration limits"),
                            ended="guard" if fault is not None else "stopped")
                return
            r.schedule.add(ramp)
            r.stopping, r.fault = True, fault
            r.stop_called_wall = called
            r.stop_ramp_t0 = t0
            self._state = "stopping"
            self._stream()
            self.stop_leads_s.append(t0 - self.robot_now_s() + (time.perf_counter() - called))

    def estop(self, fault: Fault | None = None) -> None:
        with self._lock:
            if self._state in ("disconnected", "connected"):
                return
            self._estop(fault, ended="guard" if fault is not None else "stopped")

    def reset(self) -> None:
        with self._lock:
            if self._state == "fault":
                if self._w_estop is not None:
                    self._write(self._w_estop, Bool(False))
                    with _ESTOPS_LOCK:
                        _ESTOPS_SENT.discard(self._estop_key())
                self._fault = None
                self._state = "ready"
                for g in self._guards:
                    g.reset()

    def wait(self, run_id: int, timeout: float | None = None) -> RunOutcome | None:
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._ended:
            while run_id not in self._outcomes:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return None
                self._ended.wait(left)
            return self._outcomes[run_id]

    def outcome(self, run_id: int) -> RunOutcome | None:
        with self._lock:
            return self._outcomes.get(run_id)

    # -- what goes out --------------------------------------------------------------------
    def _write(self, writer, msg) -> None:
        try:
            writer.write(msg)
            self.counters["messages_sent"] += 1
        except Exception:  # noqa: BLE001 - a closed writer: the watchdog reports the link
            pass

    def _trajectory_msg(self, t: np.ndarray, q, qd, qdd) -> JointTrajectoryMsg:
        pts = [JointTrajectoryPoint(q[i].tolist(), qd[i].tolist(), qdd[i].tolist(), [],
                                    duration_of_s(t[i] - t[0])) for i in range(len(t))]
        return JointTrajectoryMsg(Header(time_of_ns(self._robot_ns(t[0])), self.console_id),
                                  list(self.settings.joint_names), pts)

    def _stream(self, force_from: float | None = None) -> None:
        """Send the window of the current run's reference from now (under the lock)."""
        r = self._run
        if r is None:
            return
        now = self.robot_now_s()
        t_a = force_from if force_from is not None else max(r.schedule.t_start_s, now - _BACK_S)
        t_end = r.schedule.end_s()
        if t_a >= t_end + 1.0:
            return
        t_b = min(max(now, t_a) + self.settings.stream_horizon_s, t_end + 0.5)
        t, q, qd, qdd = r.schedule.window(t_a, t_b)
        self._write(self._w_traj, self._trajectory_msg(t, q, qd, qdd))
        self._last_stream = time.monotonic()

    def _send_hold(self, q) -> None:
        """Hold ``q`` at once: a one-point trajectory now, then the empty one."""
        s = self.settings
        hold = JointTrajectoryMsg(Header(Time(0, 0), self.console_id), list(s.joint_names),
                                  [JointTrajectoryPoint(list(map(float, q)), [0.0] * 3, [0.0] * 3, [],
                                                        duration_of_s(0.0))])
        self._write(self._w_traj, hold)
        self._send_empty()

    def _send_empty(self) -> None:
        self._write(self._w_traj, JointTrajectoryMsg(Header(Time(0, 0), self.console_id),
                                                     list(self.settings.joint_names), []))

    def _heartbeat(self) -> None:
        ns = time.time_ns()
        self._write(self._w_hb, Header(time_of_ns(ns), self.console_id))

    def _tx_loop(self) -> None:
        s = self.settings
        next_hb = next_stream = time.monotonic()
        next_disc = 0.0
        while not self._shutdown.is_set():
            now = time.monotonic()
            if now >= next_hb:
                with self._lock:  # never after _close's release (it holds the lock)
                    if self._claiming and not self._shutdown.is_set():
                        self._heartbeat()
                next_hb = now + s.heartbeat_period_s
            with self._lock:
                if self._run is not None and now >= next_stream:
                    self._stream()
                    next_stream = now + s.stream_period_s
                elif self._run is None:
                    next_stream = now
            if now >= next_disc:
                self._discovery()
                next_disc = now + 0.05
            self._shutdown.wait(max(0.0, min(next_hb, next_stream, next_disc) - time.monotonic()))

    def _discovery(self) -> None:
        try:
            subs = len(self._w_traj.get_matched_subscriptions())
            pubs = len(self._r_js.get_matched_publications())
        except Exception:  # noqa: BLE001 - closing
            return
        with self._lock:
            self._matched = {"trajectory_subscribers": subs, "joint_state_publishers": pubs}
            if self._state in ("running", "paused", "stopping", "ready") and subs == 0:
                self._link_fault("the robot's trajectory subscriber vanished")

    def _link_fault(self, reason: str) -> None:
        f = Fault("link", None, None, None, "", self._last_t, reason)
        self._estop(f, ended="guard")

    def _watchdog_loop(self) -> None:
        # ahead of the other work on a loaded machine where the OS allows it (Linux
        # threads have their own nice value; raising priority needs the privilege)
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), -10)
        except (OSError, AttributeError):
            pass
        while not self._shutdown.wait(_WATCHDOG_S):
            self.check_fresh()

    # -- what comes in --------------------------------------------------------------------
    def _rx_loop(self) -> None:
        while not self._shutdown.is_set():
            try:
                self._ws.wait(duration(milliseconds=20))
                if self._r_owner is not None:
                    for m in self._r_owner.take(N=10):
                        if isinstance(m, String):
                            self._on_owner(m.data)
                now = time.monotonic()
                for m in self._r_hb.take(N=100):
                    if isinstance(m, Header) and m.frame_id and m.frame_id != self.console_id:
                        with self._lock:
                            if stamp_ns(m.stamp) == 0:
                                self._others.pop(m.frame_id, None)
                            else:
                                self._others[m.frame_id] = now
                self._rx_take_samples()
            except Exception:  # noqa: BLE001 - entities deleted while closing
                if self._shutdown.is_set():
                    return
                raise

    def _rx_take_samples(self) -> None:
        """The receiver's turn: what JointState samples the reader holds."""
        self._take_samples()

    def _take_samples(self) -> bool:
        """Take and process the samples the reader holds (the receiver and the watchdog
        both may, one at a time, so stamp order is kept); whether there were any."""
        with self._take_lock:
            samples = self._r_js.take(N=200)
            if samples:
                self._on_samples(samples)
            return bool(samples)

    def _on_owner(self, owner: str) -> None:
        with self._lock:
            was = self._owner
            self._owner = owner
            if was == self.console_id and owner != self.console_id \
                    and self._state in ("ready", "running", "paused", "stopping"):
                self._link_fault(f"the robot released this console (owner now: {owner or 'none'})")

    def _mapping(self, names) -> list[int] | None:
        key = tuple(names)
        if self._map[0] != key:
            try:
                idx = [key.index(n) for n in self.settings.joint_names]
            except ValueError:
                idx = None
            self._map = (key, idx)
        return self._map[1]

    def _on_samples(self, samples) -> None:
        recv_ns = time.time_ns()
        recv = time.monotonic()
        rows = []
        with self._lock:
            for m in samples:
                if not isinstance(m, JointState):
                    continue
                pub = getattr(getattr(m, "sample_info", None), "publication_handle", None)
                if self._publisher is None:
                    self._publisher = pub
                elif pub != self._publisher:
                    self.counters["foreign"] += 1
                    continue
                idx = self._mapping(m.name)
                if idx is None or len(m.position) != len(m.name) or len(m.velocity) != len(m.name) \
                        or len(m.effort) != len(m.name):
                    self.counters["malformed"] += 1
                    continue
                ns = stamp_ns(m.header.stamp)
                if self._last_stamp_ns is not None and ns <= self._last_stamp_ns:
                    self.counters["out_of_order"] += 1
                    continue
                # the robot's clock: the largest stamp - arrival seen lately
                off = ns - recv_ns
                self._offsets.append((recv, off))
                while self._offsets and recv - self._offsets[0][0] > _OFFSET_WINDOW_S:
                    self._offsets.popleft()
                self._offset_ns = max(o for _, o in self._offsets)
                age_s = (self._offset_ns - off) * 1e-9
                self._last_stamp_ns = ns
                if age_s > self.settings.feedback_timeout_s:
                    self.counters["stale"] += 1
                    continue
                if self._epoch_ns is None:
                    self._epoch_ns = ns
                self.latencies_s.append(age_s)
                self._arrivals.append(recv)
                rows.append((self._robot_s(ns), [m.position[i] for i in idx],
                             [m.velocity[i] for i in idx], [m.effort[i] for i in idx]))
            if not rows:
                return
            self.counters["samples"] += len(rows)
            self._commit(rows, recv)

    def _commit(self, rows, recv: float) -> None:
        """Guard, publish and act on accepted samples (under the lock), in pieces of one
        state and run."""
        i = 0
        while i < len(rows):
            state = self._state
            r = self._run
            # the samples up to the first run transition (and those before the run's
            # start apart: the robot holds the first point then, not yet the run's)
            pre = r is not None and rows[i][0] < r.schedule.t_start_s
            j = self._block_end(rows, i, r, pre)
            block_rows = rows[i:j]
            t = np.array([b[0] for b in block_rows])
            pos = np.array([b[1] for b in block_rows], dtype=float)
            vel = np.array([b[2] for b in block_rows], dtype=float)
            eff = np.array([b[3] for b in block_rows], dtype=float)
            tau, pq, pqd = self._planned_at(state, r, pre, t, pos)
            seq = self._seq + np.arange(len(t))
            fb = FeedbackBlock(state, None if r is None or pre else r.id, seq, t, tau, pos, vel, eff,
                               pq, pqd)
            breach = self._first_breach(state, fb)
            if breach is not None:
                fb = fb.head(breach.index + 1)
            self._seq += len(fb)
            self._last_q = pos[len(fb) - 1].copy()
            self._last_t = float(t[len(fb) - 1])
            if r is not None and not pre:
                r.tau = float(tau[len(fb) - 1])
            self.last_feedback_clock_s = recv
            self._hub.publish(fb)
            if breach is not None:
                if breach.action == "hold" or r is None:
                    self._estop(breach.fault, ended="guard")
                else:
                    self.stop(breach.fault)
                i += len(fb)
                continue
            self._transitions()
            i = j

    @staticmethod
    def _block_end(rows, i: int, r, pre: bool) -> int:
        """The end of the block of ``rows`` from ``i``: up to the run's start (``pre``),
        its end, or the end of its stop, whichever comes first."""
        j = i
        while j < len(rows):
            if r is not None and (rows[j][0] < r.schedule.t_start_s) != pre:
                break
            j += 1
            if r is not None and not pre:
                tau, _ = r.schedule.rate_at(rows[j - 1][0])
                if tau >= r.traj.duration_s - 1e-12 or \
                        (r.stopping and rows[j - 1][0] >= r.schedule.end_s()):
                    break
        return j

    def _planned_at(self, state: str, r, pre: bool, t: np.ndarray, pos: np.ndarray):
        """``(tau, planned q, planned qd)`` at the block's times: the run's schedule, its
        start point before it starts, else the hold point (taken from the leg while
        connected)."""
        if r is not None and not pre:
            tau, pq, pqd, _ = r.schedule.at(t)
            return np.clip(tau, 0.0, r.traj.duration_s), pq, pqd
        if r is not None:
            return (np.full(len(t), np.nan), np.repeat(r.traj.start_rad[None, :], len(t), axis=0),
                    np.zeros((len(t), 3)))
        if state == "connected":
            self._hold_q = pos[-1].copy()
        return (np.full(len(t), np.nan), np.repeat(self._hold_q[None, :], len(t), axis=0),
                np.zeros((len(t), 3)))

    def _first_breach(self, state: str, fb: FeedbackBlock):
        """The earliest breach any guard finds in ``fb`` (none while not connected)."""
        breach = None
        if state not in ("connected", "disconnected"):
            for g in self._guards:
                b = g.check(fb)
                if b is not None and (breach is None or b.index < breach.index):
                    breach = b
        return breach

    def _transitions(self) -> None:
        r = self._run
        if r is None:
            return
        t = self._last_t
        if r.tau >= r.traj.duration_s - 1e-12:
            self._hold_q = r.traj.end_rad.copy()
            if r.stopping:
                self._finish("guard" if r.fault else "stopped", emergency=False, fault=r.fault)
            else:
                self._finish("completed", emergency=False, fault=None)
        elif r.stopping and t >= r.schedule.end_s():
            _, q, _, _ = r.schedule.at(np.array([t]))
            self._hold_q = q[0].copy()
            self._send_empty()
            self._finish("guard" if r.fault else "stopped", emergency=False, fault=r.fault)

    def _estop(self, fault: Fault | None, *, ended: str) -> None:
        self._hold_q = self._last_q.copy()
        if self._ep is not None:
            self._send_hold(self._hold_q)
            if self._w_estop is not None:
                self._write(self._w_estop, Bool(True))
                with _ESTOPS_LOCK:
                    _ESTOPS_SENT.add(self._estop_key())
        f = fault or Fault("estop", None, None, None, "", self._last_t, "emergency stop")
        if self._run is not None:
            self._finish(ended, emergency=True, fault=f)
        self._fault = f
        self._state = "fault"

    def _finish(self, ended: str, *, emergency: bool, fault: Fault | None) -> None:
        r = self._run
        ends = r.traj.repetition_ends_s
        done = sum(1 for e in ends if e <= r.tau + 1e-9)
        out = RunOutcome(r.id, ended, emergency, fault, r.started_t, self._last_t, r.tau,
                         r.traj.duration_s, done, len(ends))
        self._outcomes[r.id] = out
        self._last_outcome = out
        self._run = None
        if fault is not None:
            self._fault = fault
            self._state = "fault"
        else:
            self._state = "ready"
        self._ended.notify_all()
