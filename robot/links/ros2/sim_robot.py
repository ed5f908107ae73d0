"""``rehab-console sim-robot``: the simulated orthosis as a ROS 2 robot over DDS.

It behaves as a ros2_control robot with a joint trajectory controller would, plus the
console protocol of :mod:`robot.links.ros2.settings`:

* subscribes ``/<controller>/joint_trajectory`` (trajectory_msgs/JointTrajectory) and
  executes it with the JTC's semantics (:class:`~robot.links.ros2.jtc.JtcSim`), only
  from its owner (``header.frame_id``); an empty trajectory from anyone stops and holds;
* publishes ``/joint_states`` (sensor_msgs/JointState) every ``publish_every`` ticks of
  its 1 kHz physics (100 Hz by default), stamped with its tick times on the wall clock
  (``CLOCK_REALTIME`` at its start + ticks x 1 ms);
* subscribes the emergency-stop topic (std_msgs/Bool): ``true`` holds at once and
  refuses motion until ``false``;
* grants itself to one console (heartbeats on ``/rehab_console/heartbeat``) and says
  whom on ``/rehab_console/owner``;
* has its own watchdog: when its owner's heartbeat is silent for
  ``watchdog_timeout_s``, or while a streamed trajectory runs its owner sends none for
  that long, it decelerates along the trajectory within the acceleration limits and
  holds (and releases the owner whose heartbeat stopped).

The physics runs on absolute deadlines (tick ``k`` once ``monotonic() >= t0 + k dt``),
5 ticks a wake-up; commands are taken between wake-ups, so they act on the next tick.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import numpy as np
from cyclonedds.core import ReadCondition, SampleState, WaitSet
from cyclonedds.util import duration

from ...leg import Leg
from ...sim import SimParams
from ..limits import JointLimits
from .dds import QOS_COMMAND, QOS_FEEDBACK_WRITE, QOS_HEARTBEAT, QOS_LATCHED, Endpoints, open_participant
from .jtc import JtcSim
from .msgs import Bool, Header, JointState, JointTrajectory, String, duration_s, stamp_ns, time_of_ns
from .settings import Ros2Settings

__all__ = ["SimRobot"]

_WAKE_TICKS = 5
#: a turn of the loop this much later than the last one defers the watchdog by a turn
_STALL_S = 0.1



def _stamped_print(line: str) -> None:
    """One log line after the local wall-clock time (to the ms), flushed: a robot's log
    read beside the console's says what happened when."""
    now = time.time()
    stamp = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(now)) + f".{int(now % 1 * 1000):03d}"
    print(f"{stamp} {line}", flush=True)

class SimRobot:
    """The simulated robot node (see the module docstring).

    Args:
        leg: the patient and device.
        settings: topics, domain, joint names, watchdog timeout (the device's).
        params: simulator parameters.
        limits: what its controller refuses (default: the leg's).
        initial_q: where the leg rests at the start.
        publish_every: ticks between JointState samples (10: 100 Hz).
        log: a function taking one line (default: print, flushed, after the local time
            to the millisecond).
    """

    def __init__(self, leg: Leg, settings: Ros2Settings, *, params: SimParams | None = None,
                 limits: JointLimits | None = None, initial_q=None, publish_every: int = 10,
                 log: Callable[[str], None] | None = None):
        if not 1 <= int(publish_every) <= 100:
            raise ValueError("publish_every must be 1..100 ticks")
        self.settings = settings
        self.jtc = JtcSim(leg, params=params, limits=limits, initial_q=initial_q,
                          publish_every=publish_every)
        self.log = log or _stamped_print
        self._stop = threading.Event()
        self.owner = ""
        self._owner_heard = 0.0
        self._loop_at = math.inf  # when the watchdog last looked; the first turn judges
        self._deferred = False
        self._last_traj = 0.0
        self.estopped = False
        self._refused_from: dict[str, float] = {}
        self._names = list(settings.joint_names)

    # -- wiring ------------------------------------------------------------------------
    def _open(self) -> None:
        s = self.settings
        self.ep = Endpoints(open_participant(s))
        self.w_js = self.ep.writer(s.joint_states_topic, JointState, QOS_FEEDBACK_WRITE)
        self.r_traj = self.ep.reader(s.trajectory_topic, JointTrajectory, QOS_COMMAND)
        self.r_hb = self.ep.reader(s.heartbeat_topic, Header, QOS_HEARTBEAT)
        self.r_estop = self.ep.reader(s.estop_topic, Bool, QOS_COMMAND) if s.estop_topic else None
        self.w_owner = self.ep.writer(s.owner_topic, String, QOS_LATCHED) if s.owner_topic else None
        self.ws = WaitSet(self.ep.dp)
        for r in (self.r_traj, self.r_hb, self.r_estop):
            if r is not None:
                self.ws.attach(ReadCondition(r, SampleState.NotRead))

    def describe(self) -> list[str]:
        s = self.settings
        hz = self.jtc.params.physics_hz / self.jtc.publish_every
        lines = [f"sim-robot: DDS domain {s.domain_id}",
                 f"  listens   {s.trajectory_topic} (trajectory_msgs/JointTrajectory)",
                 f"  publishes {s.joint_states_topic} (sensor_msgs/JointState) at {hz:g} Hz",
                 f"  joints    {', '.join(s.joint_names)}",
                 f"  heartbeat {s.heartbeat_topic} (std_msgs/Header), watchdog "
                 f"{s.watchdog_timeout_s:g} s"]
        if s.estop_topic:
            lines.append(f"  e-stop    {s.estop_topic} (std_msgs/Bool)")
        if s.owner_topic:
            lines.append(f"  owner     {s.owner_topic} (std_msgs/String)")
        return lines

    def stop(self) -> None:
        """Ask :meth:`run` to end (thread-safe; a signal handler may call it)."""
        self._stop.set()

    # -- the loop ----------------------------------------------------------------------
    def run(self) -> None:
        """Run until :meth:`stop`; then close the DDS entities."""
        self._open()
        for line in self.describe():
            self.log(line)
        jtc = self.jtc
        dt = jtc.dt_s
        self.epoch_ns = time.time_ns()
        mono0 = time.monotonic()
        self._publish_owner(force=True)
        next_owner_pub = time.monotonic() + 0.5
        try:
            while not self._stop.is_set():
                self._take()
                now = time.monotonic()
                self._take_heartbeats(now)  # what came while the commands were taken
                self._watchdog(now)
                due = int(math.floor((now - mono0) / dt)) + 1 - jtc.orth.ticks
                if due > 0:
                    for smp in jtc.advance(min(due, 200)):
                        self._publish_sample(smp)
                if now >= next_owner_pub:
                    self._publish_owner(force=True)
                    next_owner_pub = now + 0.5
                wait = mono0 + (jtc.orth.ticks + _WAKE_TICKS - 1) * dt - time.monotonic()
                if wait > 0:
                    self.ws.wait(duration(microseconds=int(wait * 1e6)))
        finally:
            self.log("sim-robot: stopped")
            self.ep.close()

    def _publish_sample(self, smp) -> None:
        msg = JointState(Header(time_of_ns(self.epoch_ns + smp.k * 1_000_000), ""), self._names,
                         smp.position_rad.tolist(), smp.velocity_rad_s.tolist(),
                         smp.effort_nm.tolist())
        self.w_js.write(msg)

    def _publish_owner(self, force: bool = False) -> None:
        if self.w_owner is not None:
            self.w_owner.write(String(self.owner))

    def _robot_s(self, ns: int) -> float:
        return (ns - self.epoch_ns) * 1e-9

    # -- messages ----------------------------------------------------------------------
    def _take(self) -> None:
        now = time.monotonic()
        self._take_heartbeats(now)
        if self.r_estop is not None:
            for m in self.r_estop.take(N=100):
                if not isinstance(m, Bool):
                    continue
                if m.data and not self.estopped:
                    self.jtc.hold_now()
                    self.estopped = True
                    self.log("sim-robot: emergency stop: holding")
                elif not m.data and self.estopped:
                    self.estopped = False
                    self.log("sim-robot: emergency stop released")
        for m in self.r_traj.take(N=100):
            if isinstance(m, JointTrajectory):
                self._on_trajectory(m, now)

    def _take_heartbeats(self, now: float) -> None:
        for hb in self.r_hb.take(N=100):
            if not isinstance(hb, Header):
                continue
            cid = hb.frame_id
            if stamp_ns(hb.stamp) == 0:  # release
                if cid and cid == self.owner:
                    self._release("released by its console")
                continue
            if not self.owner and cid:
                self.owner = cid
                self._owner_heard = now
                self._last_traj = now
                self.log(f"sim-robot: owner {cid}")
                self._publish_owner()
            elif cid == self.owner:
                self._owner_heard = now
            elif now - self._refused_from.get(cid, -math.inf) > 5.0:
                self._refused_from[cid] = now
                self.log(f"sim-robot: console {cid} refused: driven by {self.owner}")

    def _on_trajectory(self, m: JointTrajectory, now: float) -> None:
        jtc = self.jtc
        if not m.points:
            jtc.hold_now()
            self.log(f"sim-robot: empty trajectory from {m.header.frame_id or 'anonymous'}: holding")
            return
        who = m.header.frame_id
        reason = None
        if self.estopped:
            reason = "emergency stop engaged"
        elif not self.owner or who != self.owner:
            reason = f"not the owner (owner: {self.owner or 'none'})"
        elif sorted(m.joint_names) != sorted(self._names):
            reason = f"joint names {list(m.joint_names)} are not {self._names}"
        if reason is None:
            order = [list(m.joint_names).index(n) for n in self._names]
            try:
                tfs = [duration_s(p.time_from_start) for p in m.points]
                pos = [[p.positions[i] for i in order] for p in m.points]
                vel = [[p.velocities[i] for i in order] for p in m.points]
                acc = [[p.accelerations[i] for i in order] for p in m.points]
            except IndexError:
                reason = "points need positions, velocities and accelerations of every joint"
            else:
                ns = stamp_ns(m.header.stamp)
                start = None if ns == 0 else self._robot_s(ns)
                reason = jtc.submit(start, tfs, pos, vel, acc)
        if reason is None:
            self._last_traj = now
            return
        if now - self._refused_from.get("traj:" + reason, -math.inf) > 1.0:
            self._refused_from["traj:" + reason] = now
            self.log(f"sim-robot: trajectory from {who or 'anonymous'} refused: {reason}")

    # -- the watchdog ------------------------------------------------------------------
    def _watchdog(self, now: float) -> None:
        to = self.settings.watchdog_timeout_s
        # After a turn of the loop that came late (this process did not run for a while,
        # on a loaded machine), what the console sent meanwhile may still be in the
        # socket, not yet in the readers: judge silence on the next turn (a millisecond
        # on), after taking it.  Never two turns running: a loop that is always late
        # still judges every other turn.
        stalled = now - self._loop_at > _STALL_S and not self._deferred
        self._loop_at = now
        self._deferred = stalled
        if stalled:
            return
        if self.owner and now - self._owner_heard > to:
            self._release(f"heartbeat silent for {now - self._owner_heard:.3f} s")
        elif self.owner and self.jtc.moving_expected() and now - self._last_traj > to:
            self._decelerate(f"trajectory stream silent for {now - self._last_traj:.3f} s")

    def _decelerate(self, why: str) -> None:
        d = self.jtc.decelerate()
        if d > 0:
            self.log(f"sim-robot: watchdog: {why}: decelerating over {d:.3f} s, then holding")
        elif d == 0:
            self.log(f"sim-robot: watchdog: {why}: holding at once (no ramp fits)")

    def _release(self, why: str) -> None:
        old = self.owner
        self._decelerate(why)
        self.owner = ""
        self.log(f"sim-robot: owner {old} released: {why}")
        self._publish_owner()

    @property
    def position_rad(self) -> np.ndarray:
        return self.jtc.last_q.copy()
