"""The ROS 2 link on loopback: feedback rate and latency, and Stop to deceleration.

    python -m bench ros2            (or: python bench/bench_ros2.py [--stops N])

Starts ``rehab-console sim-robot`` (``python -m app sim-robot``, seed 001 subject I's
leg at the start of its circle) on its own DDS domain, unicast to 127.0.0.1 only, and
connects a :class:`robot.links.ros2.link.Ros2Link`.  Measured side by side in one run:

1. Feedback: JointState samples per second reaching the link, and their latency from
   the robot's stamp to their arrival, while the robot holds and while a run streams
   trajectories (p50, p99, max).  Both processes use this host's CLOCK_REALTIME, so the
   latency here is absolute (the link itself, not knowing that, measures it against the
   fastest sample of the last 2 s: that figure is shown too).
2. Stop: from ``stop()`` (wall clock) to the first JointState sample in which the
   robot is decelerating: its measured speed (norm of the three joints) below the
   un-stopped plan's speed at that stamp by more than 0.02 rad/s (the encoder's
   velocity noise; at the ramp's deceleration that threshold adds a few ms).  The
   link gives each stop ``command_lead_s`` (30 ms) to reach the robot before it acts:
   that is the floor of this figure by design.  Between stops the link drives the
   robot back to the plan's start with :func:`robot.links.move.move_to_start`.

Each part runs twice, side by side in one run: with cyclonedds's own (pure Python)
serializer in both processes, then with :mod:`robot.links.ros2.cdr` (the default).
``--rounds N`` repeats the pair.

Figures, not assertions.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
from cyclonedds.core import ReadCondition, SampleState, WaitSet
from cyclonedds.util import duration

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import robot.links  # noqa: E402,F401
from app.convert import leg_to_rest  # noqa: E402
from robot.demos import seed001_demo  # noqa: E402
from robot.links.move import move_to_start  # noqa: E402
from robot.links.ros2.dds import QOS_FEEDBACK_READ, Endpoints, open_participant  # noqa: E402
from robot.links.ros2.link import Ros2Link  # noqa: E402
from robot.links.ros2.msgs import JointState, stamp_ns, use_fast_codec  # noqa: E402
from robot.links.ros2.settings import device_ros2_settings  # noqa: E402
from robot.runs import prepare  # noqa: E402

try:
    from ._util import percentile, table
except ImportError:  # run as a script
    from _util import percentile, table  # type: ignore[no-redef]

LOOPBACK = {"allow_multicast": False, "peers": ["127.0.0.1"], "interface": "127.0.0.1"}


class Observer:
    def __init__(self, settings):
        self.ep = Endpoints(open_participant(settings))
        self.r = self.ep.reader(settings.joint_states_topic, JointState, QOS_FEEDBACK_READ)
        self.rows: list[tuple[float, float, list]] = []
        self._stop = threading.Event()
        self.th = threading.Thread(target=self._loop, daemon=True)
        self.th.start()

    def _loop(self):
        # woken by the data (a WaitSet), not polling: the link in this process gets the GIL
        ws = WaitSet(self.ep.dp)
        ws.attach(ReadCondition(self.r, SampleState.NotRead))
        while not self._stop.is_set():
            ws.wait(duration(milliseconds=20))
            now = time.time()
            for m in self.r.take(N=500):
                if isinstance(m, JointState):
                    self.rows.append((stamp_ns(m.header.stamp) * 1e-9, now, list(m.velocity)))

    def close(self):
        self._stop.set()
        self.th.join(5)
        self.ep.close()


def _latency_row(name, rows, t0, t1):
    sel = [(s, a) for s, a, _ in rows if t0 <= a <= t1]
    lat = [1e3 * (a - s) for s, a in sel]
    rate = len(sel) / max(t1 - t0, 1e-9)
    return [name, f"{rate:.1f}", f"{percentile(lat, 50):.2f}", f"{percentile(lat, 99):.2f}",
            f"{max(lat):.2f}"]


def _session(codec: str, args, demo, jt, feedback_rows, stop_rows) -> None:
    """One sim-robot process and one link, both serializing with ``codec`` ("cyclonedds":
    its own Python serializer; "fast": robot.links.ros2.cdr): feedback while holding and
    while running, then ``args.stops`` stops."""
    use_fast_codec(codec == "fast")
    domain = 100 + (os.getpid() + len(feedback_rows)) % 120
    over = {"domain_id": domain, "dds": LOOPBACK, "watchdog_timeout_s": 1.5,
            "feedback_timeout_s": 1.0, "stream_period_s": 0.5, "stream_horizon_s": 2.5,
            "connect_timeout_s": 60.0}
    s = device_ros2_settings(demo.leg.device, over)
    q0 = ",".join(repr(math.degrees(x)) for x in jt.start_rad)
    env = {**os.environ, "REHAB_CONSOLE_ROS2_CDR": codec}
    proc = subprocess.Popen([sys.executable, "-m", "app", "sim-robot", "--device", demo.leg.device.id,
                             "--domain", str(domain), "--dds", json.dumps(LOOPBACK), "--watchdog-s", "1.5",
                             "--leg", json.dumps(leg_to_rest(demo.leg)), "--initial-deg", q0],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        for line in proc.stdout:
            if line.strip().startswith("owner"):
                break
        threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()
        obs = Observer(s)
        link = Ros2Link(demo.leg, settings=s)
        link.connect()
        t0 = time.time()
        time.sleep(args.hold_s)
        t1 = time.time()
        link_hold = list(link.latencies_s)
        rid = link.execute(jt)
        t2 = time.time()
        link.wait(rid, timeout=jt.duration_s + 30)
        t3 = time.time()
        link_run = list(link.latencies_s)[len(link_hold):]
        feedback_rows += [[codec, *_latency_row("holding", obs.rows, t0, t1)],
                          [codec, *_latency_row("running (streaming)", obs.rows, t2 + 0.5, t3)],
                          [codec, "link's own estimate (running)", "",
                           f"{1e3 * percentile(link_run, 50):.2f}",
                           f"{1e3 * percentile(link_run, 99):.2f}", f"{1e3 * max(link_run):.2f}"]]

        # Stop -> decelerating, across the processes
        rng = random.Random(1)
        delays = []
        for _ in range(args.stops):
            rid = link.execute(jt)
            while (link.status().motion_t_s or 0.0) < 2.0 + 3.0 * rng.random():
                time.sleep(0.005)
            t_run0 = link._run.schedule.t_start_s
            robot_minus_wall = link.robot_now_s() - time.time()
            called = time.time()
            link.stop()
            link.wait(rid, timeout=30)
            time.sleep(0.2)
            found = None
            for st, _arr, v in obs.rows:
                if st < called:
                    continue
                tau = st + robot_minus_wall - t_run0
                plan_v = np.linalg.norm(jt.evaluate([tau])[1][0])
                if np.linalg.norm(v) < plan_v - 0.02:
                    found = st
                    break
            if found is not None:
                delays.append(1e3 * (found - called))
            # back to the start (the link refuses a plan that starts > 1 deg away)
            back = move_to_start(link._last_q, jt.start_rad, link.limits)
            link.wait(link.execute(back), timeout=back.duration_s + 30)
        if delays:
            stop_rows.append([codec, str(len(delays)), f"{percentile(delays, 50):.1f}",
                              f"{percentile(delays, 99):.1f}", f"{max(delays):.1f}",
                              f"{1e3 * s.command_lead_s:.0f}"])
        link.disconnect()
        obs.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stops", type=int, default=5)
    ap.add_argument("--hold-s", type=float, default=5.0)
    ap.add_argument("--rounds", type=int, default=1,
                    help="each round: cyclonedds's serializer, then the fast codec")
    args = ap.parse_args(argv)
    demo = seed001_demo(1)
    jt = prepare(demo.leg, demo.trajectory)
    feedback_rows: list[list[str]] = []
    stop_rows: list[list[str]] = []
    try:
        for _ in range(args.rounds):
            for codec in ("cyclonedds", "fast"):
                _session(codec, args, demo, jt, feedback_rows, stop_rows)
    finally:
        use_fast_codec(True)
    table("Feedback over DDS on loopback (sim-robot at 100 Hz; codec: how both processes "
          "serialize JointState/JointTrajectory)",
          ["codec", "phase", "samples/s", "p50 ms", "p99 ms", "max ms"], feedback_rows)
    if stop_rows:
        table("Stop across the processes: stop() to the robot decelerating (JointState)",
              ["codec", "stops", "p50 ms", "p99 ms", "max ms", "command lead ms"], stop_rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
