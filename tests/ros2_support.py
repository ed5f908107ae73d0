"""Helpers of the DDS tests: loopback settings on a domain of their own, the sim-robot
as a real process (``python -m app sim-robot`` from the worktree), a JointState observer.

Timings are generous, derived from the watchdog (these tests run on a loaded 2-core
machine, where a process may not run for a few hundred ms): the robot's watchdog is
``WATCHDOG_S``, the console's feedback timeout ``FEEDBACK_S``, and every wait is for a
condition, bounded by a multiple of them."""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from app.convert import leg_to_rest

ROOT = Path(__file__).resolve().parent.parent
LOOPBACK = {"allow_multicast": False, "peers": ["127.0.0.1"], "interface": "127.0.0.1"}
WATCHDOG_S = 1.5
FEEDBACK_S = 1.0
STARTUP_S = 180.0  # a cold start imports numba/pinocchio and may compile
_domains = itertools.count((os.getpid() * 7) % 120)


def fresh_domain() -> int:
    """A DDS domain id for one test (100..229): tests, and test runs of other
    worktrees on this machine, do not cross."""
    return 100 + next(_domains) % 130


def lab_device_file(folder: Path, device_id: str = "llr-ro-2018") -> Path:
    """The preset ``device_id`` written into a console's devices folder (a site's own
    device file replaces the preset) with this machine's loose timings
    (:data:`LAB_TIMINGS`: ``FEEDBACK_S``, ``WATCHDOG_S`` and what follows from them) in
    its ``ros2`` block: a request's link spec may only tighten those."""
    raw = json.loads((ROOT / "robot" / "data" / "devices" / f"{device_id}.json").read_text())
    raw["ros2"] = {**raw["ros2"], **LAB_TIMINGS}
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{device_id}.json"
    path.write_text(json.dumps(raw, indent=2))
    return path


def rest_link_overrides(domain: int) -> dict:
    """:func:`link_overrides` as a REST request may give them (with a device file from
    :func:`lab_device_file`): without the tighten-only timings (``LAB_TIMINGS``), which
    only the device file may loosen."""
    return {k: v for k, v in link_overrides(domain).items() if k not in LAB_TIMINGS}


#: The timings of this loaded machine, looser than the presets' (a device file's values).
LAB_TIMINGS = {"watchdog_timeout_s": WATCHDOG_S, "feedback_timeout_s": FEEDBACK_S,
               "stream_period_s": 0.5, "stream_horizon_s": 0.5 + WATCHDOG_S + 0.5}


def link_overrides(domain: int) -> dict:
    return {"domain_id": domain, "dds": dict(LOOPBACK), **LAB_TIMINGS, "connect_timeout_s": 60.0}


class SimRobotProcess:
    """``python -m app sim-robot`` in its own process; its output lines in ``lines``."""

    def __init__(self, domain: int, leg, *, initial_q=None, watchdog_s: float = WATCHDOG_S):
        args = [sys.executable, "-m", "app", "sim-robot", "--device", leg.device.id,
                "--domain", str(domain), "--dds", json.dumps(LOOPBACK),
                "--leg", json.dumps(leg_to_rest(leg)), "--watchdog-s", repr(watchdog_s)]
        if initial_q is not None:
            args += ["--initial-deg", ",".join(repr(math.degrees(float(x))) for x in initial_q)]
        self.proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, bufsize=1)
        self.lines: list[str] = []
        self._eof = False
        self._cv = threading.Condition()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self):
        for line in self.proc.stdout:
            with self._cv:
                self.lines.append(line.rstrip("\n"))
                self._cv.notify_all()
        with self._cv:
            self._eof = True
            self._cv.notify_all()

    def wait_line(self, pattern: str, timeout: float, start: int = 0) -> re.Match:
        """The first output line from ``start`` on matching ``pattern``."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        with self._cv:
            while True:
                for line in self.lines[start:]:
                    m = rx.search(line)
                    if m:
                        return m
                left = deadline - time.monotonic()
                if left <= 0 or self._eof:
                    raise AssertionError(f"no line matching {pattern!r}; output:\n"
                                         + "\n".join(self.lines))
                self._cv.wait(min(left, 0.5))

    def wait_ready(self):
        self.wait_line(r"owner\s+/", STARTUP_S)  # the last line of what it listens on

    def close(self) -> int | None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        return self.proc.returncode


@contextlib.contextmanager
def sim_robot(domain: int, leg, **kw):
    p = SimRobotProcess(domain, leg, **kw)
    try:
        p.wait_ready()
        yield p
    finally:
        p.close()


class JointStateObserver:
    """A reader of ``/joint_states`` in the test: every sample with its arrival time,
    ``(stamp_s, arrival_s (time.time), position (3,), velocity (3,))``."""

    def __init__(self, settings):
        from robot.links.ros2.dds import QOS_FEEDBACK_READ, Endpoints, open_participant
        from robot.links.ros2.msgs import JointState

        self.ep = Endpoints(open_participant(settings))
        self.reader = self.ep.reader(settings.joint_states_topic, JointState, QOS_FEEDBACK_READ)
        self.samples: list[tuple[float, float, list, list]] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self):
        from robot.links.ros2.msgs import JointState, stamp_ns

        while not self._stop.is_set():
            got = self.reader.take(N=500)
            now = time.time()
            with self._lock:
                for m in got:
                    if isinstance(m, JointState):
                        self.samples.append((stamp_ns(m.header.stamp) * 1e-9, now,
                                             list(m.position), list(m.velocity)))
            self._stop.wait(0.005)

    def snapshot(self):
        with self._lock:
            return list(self.samples)

    def close(self):
        self._stop.set()
        self._thread.join(5)
        self.ep.close()


def wait_until(cond, timeout: float, what: str, period: float = 0.01):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = cond()
        if v:
            return v
        time.sleep(period)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
