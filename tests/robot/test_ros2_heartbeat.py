"""The console's heartbeat covers the whole claim: from its first heartbeat on, the
robot never hears it silent for a watchdog period, even when the robot takes longer
than that to name the console its owner.

The robot here is written in the test with plain DDS entities (no code of the
sim-robot): it subscribes the trajectory topic, publishes JointState at 100 Hz, notes
when each of the console's heartbeats arrives and names the console on the owner topic
only ``GRANT_AFTER_S`` (two watchdog periods) after its first heartbeat.  A console
that heartbeats only once the grant has come leaves a gap of about ``GRANT_AFTER_S``,
which a robot's watchdog takes for a dead console."""

from __future__ import annotations

import threading
import time

import pytest

pytest.importorskip("cyclonedds")

from robot.demos import seed001_demo  # noqa: E402
from robot.links.ros2.dds import (  # noqa: E402
    QOS_COMMAND,
    QOS_FEEDBACK_WRITE,
    QOS_HEARTBEAT,
    QOS_LATCHED,
    Endpoints,
    open_participant,
)
from robot.links.ros2.link import Ros2Link  # noqa: E402
from robot.links.ros2.msgs import (  # noqa: E402
    Header,
    JointState,
    JointTrajectory,
    String,
    stamp_ns,
    time_of_ns,
)
from robot.links.ros2.settings import device_ros2_settings  # noqa: E402
from tests.ros2_support import WATCHDOG_S, fresh_domain, link_overrides  # noqa: E402

pytestmark = [pytest.mark.dds, pytest.mark.xdist_group("dds")]

GRANT_AFTER_S = 2 * WATCHDOG_S


class SlowGrantRobot:
    """A robot on DDS that grants itself late and records the heartbeats it hears."""

    def __init__(self, settings):
        self.s = settings
        self.ep = Endpoints(open_participant(settings))
        self.r_traj = self.ep.reader(settings.trajectory_topic, JointTrajectory, QOS_COMMAND)
        self.w_js = self.ep.writer(settings.joint_states_topic, JointState, QOS_FEEDBACK_WRITE)
        self.r_hb = self.ep.reader(settings.heartbeat_topic, Header, QOS_HEARTBEAT)
        self.w_owner = self.ep.writer(settings.owner_topic, String, QOS_LATCHED)
        self.heard: list[tuple[float, str]] = []  # (arrival, console id) of live heartbeats
        self.granted_at: float | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def __enter__(self):
        self.w_owner.write(String(""))
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(10)
        self.ep.close()

    def _loop(self):
        names = list(self.s.joint_names)
        while not self._stop.wait(0.01):
            now = time.monotonic()
            for hb in self.r_hb.take(N=100):
                if isinstance(hb, Header) and stamp_ns(hb.stamp) != 0:
                    self.heard.append((now, hb.frame_id))
            self.r_traj.take(N=100)
            if self.heard and self.granted_at is None and now - self.heard[0][0] >= GRANT_AFTER_S:
                self.w_owner.write(String(self.heard[0][1]))
                self.granted_at = now
            self.w_js.write(JointState(Header(time_of_ns(time.time_ns()), ""), names,
                                       [0.3, -1.2, 0.0], [0.0] * 3, [0.0] * 3))


def test_the_console_heartbeats_from_its_claim_on_while_the_robot_is_slow_to_grant():
    demo = seed001_demo(1)
    settings = device_ros2_settings(demo.leg.device, link_overrides(fresh_domain()))
    assert settings.owner_topic and settings.heartbeat_period_s < WATCHDOG_S / 3
    with SlowGrantRobot(settings) as robot:
        link = Ros2Link(demo.leg, settings=settings)
        t0 = time.monotonic()
        link.connect()
        try:
            took = time.monotonic() - t0
            st = link.status()
            assert st.state == "ready", st
            assert robot.granted_at is not None and took >= GRANT_AFTER_S
            # the status right after connect says what DDS matched: this robot's reader
            assert st.health["trajectory_subscribers"] == 1, st.health
            time.sleep(0.5)  # heartbeats after the grant too
        finally:
            link.disconnect()
    mine = [t for t, cid in robot.heard if cid == link.console_id]
    assert len(mine) >= 2 and mine[-1] - mine[0] >= GRANT_AFTER_S
    gaps = [b - a for a, b in zip(mine, mine[1:], strict=False)]
    # never silent for a watchdog period (a robot's watchdog would have released it);
    # a late heartbeat of a few hundred ms on a loaded machine still passes
    assert max(gaps) < WATCHDOG_S, (max(gaps), len(mine))
    # and it heartbeats at its period, not once per watchdog: many in the grant's wait
    assert sum(1 for t in mine if t < robot.granted_at) >= GRANT_AFTER_S / WATCHDOG_S * 3


def test_the_sim_robots_watchdog_defers_one_turn_after_a_stall_and_never_two():
    """After the robot's own loop came late (its process did not run), the heartbeats
    sent meanwhile may not be in its reader yet: it judges on the next turn instead.
    A loop that is always late still judges every other turn, so a silent console is
    released all the same."""
    from robot.links.ros2.sim_robot import _STALL_S, SimRobot

    demo = seed001_demo(1)
    settings = device_ros2_settings(demo.leg.device, link_overrides(fresh_domain()))
    lines: list[str] = []
    r = SimRobot(demo.leg, settings, log=lines.append)
    r.w_owner = None  # no DDS: the owner topic is not written
    r.owner, r._owner_heard = "console-a", 0.0
    r._watchdog(1.0)  # the first turn judges: 1.0 s of silence is within the watchdog
    assert r.owner == "console-a"
    r._watchdog(1.0 + WATCHDOG_S + 0.5)  # a stall: 2 s silent, but the turn came late
    assert r.owner == "console-a", lines
    heard = 1.0 + WATCHDOG_S + 0.5
    r._owner_heard = heard  # what the next turn took from the reader
    r._watchdog(1.0 + WATCHDOG_S + 0.501)
    assert r.owner == "console-a", lines
    # from now on the console is silent and every turn comes late
    t = 1.0 + WATCHDOG_S + 0.501
    late = [t + (i + 1) * (_STALL_S * 3) for i in range(int(2 * WATCHDOG_S / (_STALL_S * 3)) + 2)]
    released_at = None
    for now in late:
        r._watchdog(now)
        if not r.owner:
            released_at = now
            break
    assert released_at is not None, lines
    silent = released_at - heard
    # released at most one late turn after the watchdog's timeout
    assert WATCHDOG_S < silent <= WATCHDOG_S + 2 * (_STALL_S * 3) + 1e-9, (silent, lines)

