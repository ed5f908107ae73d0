"""The run monitor does not wait for the 3D view: the scene starts in its own thread, so
the first live samples and the first trace flush come while a slow scene is starting."""

from __future__ import annotations

import threading

from app.live import LiveHub
from app.runs import RunManager
from robot.demos import seed001_demo
from robot.runs import prepare


class SlowScene:
    """A 3D view whose start() blocks until the test lets it go."""

    def __init__(self):
        self.release = threading.Event()
        self.started = threading.Event()
        self.poses = []
        self.legs = []

    def set_leg(self, leg):
        self.legs.append(leg)

    def set_trajectory(self, points):
        pass

    def start(self):
        self.started.set()
        assert self.release.wait(60)

    def show_run(self, q, planned):
        self.poses.append((q, planned))


class SpyHub(LiveHub):
    def __init__(self):
        super().__init__()
        self.samples = threading.Event()

    def publish(self, message):
        if message.get("type") == "samples":
            self.samples.set()
        super().publish(message)


class FlushStore:
    """Just what a run's session needs, and the flushes seen."""

    def __init__(self):
        self.flushed = threading.Event()

    def start_run(self, **kw):
        return type("S", (), {"id": 7})()

    def append_trace(self, sid, data, n, cycles_completed=None):
        self.flushed.set()
        return n

    def heartbeat(self, sid):
        pass

    def finish_run(self, sid, **kw):
        pass


def test_live_samples_and_the_first_flush_come_while_the_3d_view_is_still_starting():
    d = seed001_demo(1)
    jt = prepare(d.leg, d.trajectory)
    scene, hub, store = SlowScene(), SpyHub(), FlushStore()
    m = RunManager(hub, store, scene=scene)
    run = m.start(leg=d.leg, trajectory=jt, link_spec={"kind": "sim"}, limits=None, info={},
                  session={})
    try:
        assert scene.started.wait(30)
        assert hub.samples.wait(30), "no live samples while the scene was starting"
        assert store.flushed.wait(30), "no trace flush while the scene was starting"
        assert not scene.release.is_set() and scene.poses == []  # no pose before the leg is set
    finally:
        scene.release.set()
        m.control("estop")
        assert run.wait(30)
    assert run.state == "stopped" and scene.legs == [d.leg]
    assert scene.poses and scene.poses[-1][1] is None  # the last pose without its ghost


def test_without_a_3d_view_an_emergency_stop_answers_the_ended_run():
    d = seed001_demo(1)
    jt = prepare(d.leg, d.trajectory)
    m = RunManager(SpyHub(), FlushStore(), scene=None)
    run = m.start(leg=d.leg, trajectory=jt, link_spec={"kind": "sim"}, limits=None, info={},
                  session={})
    assert m.hub.samples.wait(30)
    st = m.control("estop")
    assert run.wait(30)
    # the run's end does not wait for a scene that is not there: the hold is answered
    # as the run's end within control()'s own wait (0.5 s), and the run is stopped
    assert m.snapshot()["state"] == "stopped"
    assert st["state"] in ("stopped",), st["state"]
