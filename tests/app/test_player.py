"""The player plays only validated, continuous motion (issue 11, item 3).

Every test drives the player with an injected clock and no thread (``step()`` emits the
frame of the clock's time), so nothing depends on the machine's timing.  The oracle is
the frames themselves: finite differences of the joint angles actually emitted, at the
tick rate (60 Hz) and at a fine clock (1 kHz), against the limits.  It shares no code
with the validator or the ramp bounds.

Tolerances.  A second difference over steps of h of a motion whose jerk is at most J is
within ``J h^2 / 12`` of the acceleration at the middle step, and a first difference
within ``A h / 2`` of the speed at the middle (A the acceleration bound); the tests use
``TOL`` on top of the limit for round-off, and check the reported rates against the
differences with these bounds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.convert import leg_from_rest, limits_from_request
from app.services.playback import leg_accel_limits, leg_check
from app.viewer.player import (
    FINISHED,
    IDLE,
    PAUSED,
    PAUSING,
    PLAYING,
    SEEKING,
    STOPPING,
    PlaybackRefused,
    PlaybackStateError,
    Player,
)
from robot.motion import JointState, TrajectoryMotion
from robot.plans.trajectory import CircleTrajectory, FreeformTrajectory, LineTrajectory
from robot.validation import make_limits
from tests.conftest import ORTHOSIS_LEG

TOL = 1e-3  # relative, on a limit (round-off of the differences)

# a circle and a line inside the orthosis leg's workspace; the limits are tightened so
# that the motion at speed 1 uses about 90 % of them (every ramp must be a real one)
CIRCLE = CircleTrajectory(center_m=(0.45, -0.15), radius_m=0.08, period_s=2.0, cycles=3)
LINE = LineTrajectory(start_m=(0.40, -0.20), end_m=(0.50, -0.10), duration_s=1.5, cycles=2)
TIGHT = {"hip_max_speed_dps": 50.0, "knee_max_speed_dps": 58.0,
         "hip_max_accel_dps2": 185.0, "knee_max_accel_dps2": 195.0}


class Clock:
    def __init__(self, t: float = 1000.0):
        self.t = t

    def __call__(self) -> float:
        return self.t


@pytest.fixture(scope="module")
def leg():
    return leg_from_rest(**ORTHOSIS_LEG)


@pytest.fixture(scope="module")
def limits(leg):
    return limits_from_request(leg.device, TIGHT)


def vmax(limits) -> np.ndarray:
    return np.array([limits.max_speed_rad_s[j] for j in ("hip", "knee")])


def amax(limits) -> np.ndarray:
    return np.array([limits.max_accel_rad_s2[j] for j in ("hip", "knee")])


class Run:
    """A threadless player on a fake clock, recording every frame."""

    def __init__(self, leg, limits, *, check=True):
        self.clock = Clock()
        self.frames = []
        self.finished = []
        self.events = []
        self.player = Player(self.frames.append, clock=self.clock, threaded=False,
                             on_finish=lambda c, e: self.finished.append((c, e)))
        self.player.add_state_listener(lambda ev, st: self.events.append(ev))
        self.leg, self.limits = leg, limits
        self.kw = {"accel_limits": leg_accel_limits(limits),
                   "check": leg_check(leg, limits) if check else None}

    def play(self, traj_or_motion, **kw):
        m = traj_or_motion if hasattr(traj_or_motion, "joint_state") \
            else TrajectoryMotion(self.leg, traj_or_motion)
        return self.player.play(m, **{**self.kw, **kw})

    def run(self, seconds: float, dt: float) -> None:
        for _ in range(int(round(seconds / dt))):
            self.clock.t += dt
            self.player.step()

    def until(self, state: str, dt: float, limit_s: float = 60.0) -> None:
        self.until_one_of((state,), dt, limit_s)

    def until_one_of(self, states, dt: float, limit_s: float = 60.0) -> None:
        t_end = self.clock.t + limit_s
        while self.player.state()["state"] not in states:
            assert self.clock.t < t_end, f"never {states}: {self.player.state()}"
            self.clock.t += dt
            self.player.step()

    def arrays(self, since: int = 0):
        fr = self.frames[since:]
        t = np.array([f.wall_s for f in fr])
        q = np.array([f.q[:2] for f in fr])
        return t, q, np.array([f.qd[:2] for f in fr]), np.array([f.qdd[:2] for f in fr])


def assert_within_limits(t, q, limits, *, what: str) -> tuple[float, float]:
    """Finite differences of the emitted angles stay within the speed and acceleration
    limits; returns the worst ratios (speed, acceleration)."""
    assert np.all(np.diff(t) > 0)
    h = np.diff(t)
    v = np.diff(q, axis=0) / h[:, None]
    a = 2.0 * np.diff(v, axis=0) / (h[1:] + h[:-1])[:, None]
    rv = float(np.max(np.abs(v) / vmax(limits)))
    ra = float(np.max(np.abs(a) / amax(limits)))
    assert rv <= 1 + TOL, f"{what}: a frame-to-frame speed of {rv:.4f} x the limit"
    assert ra <= 1 + TOL, f"{what}: a frame-to-frame acceleration of {ra:.4f} x the limit"
    return rv, ra


# -- loop ----------------------------------------------------------------------------------

def test_a_loop_is_refused_on_a_path_that_does_not_return_to_its_start(leg, limits):
    r = Run(leg, limits)
    open_curve = FreeformTrajectory(np.array([[0.42, -0.18], [0.46, -0.12], [0.50, -0.16]]), 4.0)
    with pytest.raises(PlaybackRefused, match="cannot loop: it ends .* from where it starts") as e:
        r.play(open_curve, loop=True)
    assert e.value.control == "loop"
    assert r.player.state()["state"] == IDLE and not r.frames
    # an even number of passes of the same open curve comes back to its start at rest
    back_and_forth = FreeformTrajectory(open_curve.waypoints_m, 4.0, cycles=2)
    st = r.play(back_and_forth, loop=True)
    assert st["loop"] and st["loopable"]
    r.player.stop()
    r.until(IDLE, 1 / 60)
    # played once, the open curve may not be looped later either; a circle may
    st = r.play(open_curve)
    assert st["loopable"] is False and "ends" in st["loop_refused"]
    with pytest.raises(PlaybackRefused, match="cannot loop"):
        r.player.set_loop(True)
    r.player.stop()
    r.until(IDLE, 1 / 60)
    assert r.play(CIRCLE)["loopable"] is True


def test_looped_passes_join_at_rest_and_the_frames_stay_within_the_limits(leg, limits):
    r = Run(leg, limits)
    r.play(LINE, loop=True)
    d = LINE.total_duration_s
    r.run(0.8 * d, 1 / 60)
    r.run(0.4 * d, 1e-3)  # across the first join, finely
    r.run(0.6 * d, 1 / 60)
    r.run(0.4 * d, 1e-3)  # and the second
    st = r.player.state()
    assert st["state"] == PLAYING and st["cycles_completed"] == 2 and 0 < st["t_s"] < d
    t, q, qd, _ = r.arrays()
    assert_within_limits(t, q, limits, what="looped line")
    passes = np.array([f.t_s for f in r.frames])
    wraps = np.flatnonzero(np.diff(passes) < 0)
    assert len(wraps) == 2  # the pass time wraps twice, the pose moves on as ever there:
    for i in wraps:
        assert np.all(np.abs(q[i + 1] - q[i]) <= vmax(limits) * (t[i + 1] - t[i]))
        assert t[i + 1] - t[i] == pytest.approx(1e-3)
    # loop off: the run ends at the end of the pass in progress, at rest
    r.player.set_loop(False)
    r.until(FINISHED, 1 / 60)
    st = r.player.state()
    assert st["cycles_completed"] == 3 and st["t_s"] == pytest.approx(d)
    assert r.finished == [(3, False)]
    t, q, _, _ = r.arrays()
    assert_within_limits(t, q, limits, what="looped line to its end")


# -- seek ----------------------------------------------------------------------------------

def test_a_seek_while_moving_is_refused_and_the_pose_does_not_jump(leg, limits):
    r = Run(leg, limits)
    r.play(CIRCLE)
    r.run(1.0, 1 / 60)
    n = len(r.frames)
    for state in (PLAYING, PAUSING):
        if state == PAUSING:
            r.player.pause()
        assert r.player.state()["state"] == state
        with pytest.raises(PlaybackStateError, match="pause first"):
            r.player.seek(0.1)
    r.until(PAUSED, 1 / 60)
    t, q, _, _ = r.arrays()
    assert_within_limits(t, q, limits, what="playing, then pausing")
    assert len(r.frames) > n


@pytest.mark.parametrize("target", [0.2, 4.0, 6.9])
def test_a_seek_while_paused_moves_along_the_path_rest_to_rest(leg, limits, target):
    r = Run(leg, limits)
    m = TrajectoryMotion(leg, CIRCLE)
    r.play(m)
    r.run(2.3, 1 / 60)
    r.player.pause()
    r.until(PAUSED, 1 / 250)
    start = r.player.state()["t_s"]
    k = len(r.frames)
    st = r.player.seek(target)
    assert st["state"] == SEEKING and st["seek_target_s"] == target
    r.until(PAUSED, 1 / 250)
    st = r.player.state()
    assert st["t_s"] == pytest.approx(target, abs=1e-9) and st["rate"] == 0.0
    fr = r.frames[k:]
    # every pose is the motion's own pose at the frame's time (along the path), and the
    # time moves one way, from where it paused to the target
    ts = np.array([f.t_s for f in fr])
    steps = np.diff(ts)
    assert np.all(steps * np.sign(target - start) >= -1e-12)
    q_path = m.joint_state(ts).q[:, :2]
    np.testing.assert_allclose([f.q[:2] for f in fr], q_path, atol=1e-12, rtol=0)
    t, q, _, _ = r.arrays(k - 2)
    assert_within_limits(t, q, limits, what=f"seek {start:.2f} -> {target} s")
    assert abs(fr[0].rate) < 0.05 and fr[-1].rate == 0.0  # from rest, to rest


def test_a_seek_from_the_end_goes_back_along_the_path_and_the_run_goes_on(leg, limits):
    r = Run(leg, limits)
    r.play(LINE)
    r.until(FINISHED, 1 / 60)
    assert r.finished == [(1, False)]
    with pytest.raises(PlaybackStateError):
        r.player.pause()
    r.player.seek(1.0)
    r.until(PAUSED, 1 / 250)
    assert r.player.state()["t_s"] == pytest.approx(1.0)
    r.player.resume()
    r.until(FINISHED, 1 / 250)
    t, q, _, _ = r.arrays()
    assert_within_limits(t, q, limits, what="back and on to the end")
    assert r.finished == [(1, False), (1, False)]


def test_a_seek_needing_more_than_the_allowed_time_is_refused(leg, limits):
    r = Run(leg, limits)
    slow = CircleTrajectory(center_m=(0.45, -0.15), radius_m=0.08, period_s=2.0, cycles=200)
    r.play(slow, speed=0.2)
    r.player.pause()
    r.until(PAUSED, 1 / 60)
    with pytest.raises(PlaybackRefused, match="takes .* s .*stop and play again"):
        r.player.seek(399.0)
    assert r.player.state()["state"] == PAUSED


# -- pause, stop, resume --------------------------------------------------------------------

@pytest.mark.parametrize("dt", [1 / 60, 1e-3], ids=["60 Hz", "1 kHz"])
def test_pause_and_stop_decelerate_within_the_limits_wherever_they_come(leg, limits, dt):
    """Pause and stop at many points of the fastest stretches: the emitted poses slow down
    within the limits (never a frozen moving pose), then rest; resume ramps up again.
    (Frames at the 60 Hz tick rate up to the pause, then at ``dt``.)"""
    rng = np.random.default_rng(7)
    worst = [0.0, 0.0]
    for traj in (CIRCLE, LINE):
        for when in rng.uniform(0.3, traj.total_duration_s - 1.0, 3):
            r = Run(leg, limits)
            r.play(traj)
            r.run(float(when), 1 / 60)
            r.player.pause()
            r.until_one_of((PAUSED, FINISHED), dt)  # near the end, the end may come first
            pose = r.frames[-1].q
            r.run(0.1, dt)
            assert all(f.q == pose for f in r.frames[-5:])  # at rest: still
            if r.player.state()["state"] == PAUSED:
                r.player.resume()
                r.run(0.3, dt)
                r.player.stop()
                assert r.player.state()["state"] in (STOPPING, IDLE, FINISHED)
            else:
                r.player.stop()
            r.until(IDLE, dt)
            t, q, _, _ = r.arrays()
            rv, ra = assert_within_limits(t, q, limits, what=f"pause at {when:.2f} s, resume, stop")
            worst = [max(worst[0], rv), max(worst[1], ra)]
            assert len(r.finished) == 1 and r.events.count("started") == 1
    print(f"\nworst frame-to-frame speed {worst[0]:.3f}, acceleration {worst[1]:.3f} of the limits")
    assert worst[1] > 0.5  # the limits were really in play


def test_a_pause_decelerates_instead_of_freezing_the_pose(leg, limits):
    r = Run(leg, limits)
    r.play(CIRCLE)
    r.run(2.9, 1 / 60)
    r.run(0.1, 1e-3)  # full speed
    v_before = np.abs(np.array(r.frames[-1].qd[:2]))
    assert np.all(v_before > 0.1 * vmax(limits))
    st = r.player.pause()
    assert st["state"] == PAUSING and st["transition"]["kind"] == "pause"
    ramp = st["transition"]["ends_in_s"]
    # the slowest stop the limits allow: at least |v| / a_max, whatever the ramp shape
    assert ramp >= float(np.max(v_before / amax(limits)))
    k = len(r.frames)
    r.until(PAUSED, 1e-3)
    t, q, qd, qdd = r.arrays(k - 1)
    assert t[-1] - t[0] >= ramp - 2e-3
    h = np.diff(t)[:, None]
    fd = np.diff(q, axis=0) / h
    mid = 0.5 * (qd[1:] + qd[:-1])
    # the speeds the frames report are the emitted poses' own (within A h / 2 + A h^2 ...)
    assert np.max(np.abs(fd - mid)) <= amax(limits).max() * 1e-3
    assert np.all(np.abs(qd[-1]) == 0.0)


@pytest.mark.parametrize("control", ["pause", "stop", "speed"])
def test_the_ticks_go_on_while_a_transition_is_planned_and_it_starts_after_the_last_frame(
        leg, limits, control):
    """Checking a transition's played stretch takes time (hundreds of ms on a loaded
    machine).  Here every check takes 40 ms of the clock, and at each one another thread
    ticks: it must get its frame (the planning holds no lock; a player that planned under
    its lock would block it, and a device would hold a moving pose meanwhile).  The
    transition then starts after the last frame played before it was applied: the frames
    at 1 ms around that moment, together with the coarse ones played during planning, stay
    within the limits by finite differences (one planned from a start already played
    past would kink the frames by about a_max * 40 ms per ms)."""
    import threading

    r = Run(leg, limits)
    base = r.kw["check"]
    ticked, blocked = [], []

    def slow_check(played, t0, t1):
        r.clock.t += 0.04
        if not blocked:
            th = threading.Thread(target=lambda: ticked.append(r.player.step()), daemon=True)
            th.start()
            th.join(5.0)
            if th.is_alive():
                blocked.append(r.clock.t)
        return base(played, t0, t1)

    r.play(CIRCLE)
    r.run(2.9, 1 / 60)
    r.run(0.1, 1e-3)  # full speed
    r.player._plan.check = slow_check  # the run's checks from now on take clock time
    k0 = len(r.frames)
    if control == "pause":
        st = r.player.pause()
        assert st["state"] == PAUSING
    elif control == "stop":
        st = r.player.stop()
        assert st["state"] == STOPPING
    else:
        st = r.player.set_speed(0.6)
        assert st["speed"] == 0.6 and st["transition"]["kind"] == "speed"
    assert not blocked, "a tick waited for the planning"
    assert len(ticked) >= 2 and all(f is not None for f in ticked)
    assert len(r.frames) - k0 == len(ticked)  # the frames played during planning
    r.run(0.3, 1e-3)
    if control != "speed":
        r.until_one_of((PAUSED, IDLE), 1e-3)
    t, q, _, _ = r.arrays(k0 - 5)
    assert_within_limits(t, q, limits, what=f"{control} planned over {len(ticked)} checks")


def test_stop_from_rest_is_at_once_and_a_stopped_run_is_told_once(leg, limits):
    r = Run(leg, limits)
    r.play(CIRCLE)
    r.run(0.5, 1 / 60)
    r.player.pause()
    r.until(PAUSED, 1 / 60)
    st = r.player.stop()
    assert st["state"] == IDLE and st["what"] is None and st["duration_s"] == 0.0
    assert r.finished == [(0, True)]
    assert r.player.stop()["state"] == IDLE and len(r.finished) == 1  # idempotent


def test_play_while_moving_is_refused_and_a_paused_run_is_replaced(leg, limits):
    r = Run(leg, limits)
    r.play(CIRCLE, info={"kind": "circle"})
    r.run(0.5, 1 / 60)
    with pytest.raises(PlaybackStateError, match="stop it first"):
        r.play(LINE)
    assert r.player.state()["what"] == {"kind": "circle"}
    r.player.pause()
    with pytest.raises(PlaybackStateError):  # still decelerating
        r.play(LINE)
    r.until(PAUSED, 1 / 60)
    st = r.play(LINE, info={"kind": "line"})
    assert st["state"] == PLAYING and st["what"] == {"kind": "line"}
    assert r.finished == [(0, True)]


# -- speed ----------------------------------------------------------------------------------

def test_a_speed_change_is_a_ramp_within_the_limits(leg, limits):
    r = Run(leg, limits)
    slow = CircleTrajectory(center_m=(0.45, -0.15), radius_m=0.08, period_s=4.0, cycles=3)
    r.play(slow, speed=1.0)
    r.run(2.95, 1 / 60)
    r.run(0.05, 1e-3)
    k = len(r.frames)
    st = r.player.set_speed(1.8)
    assert st["speed"] == 1.8 and st["transition"]["kind"] == "speed"
    ramp = st["transition"]["ends_in_s"]
    r.run(ramp + 0.2, 1e-3)
    rates = np.array([f.rate for f in r.frames[k - 1:]])
    assert rates[0] == pytest.approx(1.0) and rates[-1] == pytest.approx(1.8)
    assert np.all(np.diff(rates) >= -1e-12)  # it rises ...
    assert np.max(np.diff(rates)) < 0.8 * 1e-3 / ramp * 15 / 8 * 1.01  # ... no faster than the ramp
    assert ramp > 0.05
    t, q, _, _ = r.arrays()
    assert_within_limits(t, q, make_limits(leg.device), what="speed 1 -> 1.8")


def test_a_speed_whose_ramp_fails_its_check_is_refused_and_the_speed_stays(leg, limits):
    """(The target speed itself is validated by the caller over the whole motion; the
    player checks the ramp to it.)"""
    r = Run(leg, limits)
    r.play(CIRCLE, loop=True)  # no end where a slow ramp could come to rest
    r.run(3.0, 1 / 60)
    with pytest.raises(PlaybackRefused) as e:
        r.player.set_speed(6.0)  # 36 x the accelerations of speed 1
    assert e.value.control == "speed" and "joint_acceleration" in e.value.reason
    st = r.player.state()
    assert st["speed"] == 1.0 and st["rate"] == pytest.approx(1.0) and st["transition"] is None
    r.run(0.5, 1 / 60)
    t, q, _, _ = r.arrays()
    assert_within_limits(t, q, limits, what="a refused speed change")


# -- motion that does not start or end at rest -------------------------------------------------

class Swing:
    """A joint motion moving at both ends: hip = 0.6 + 0.2 sin(w t), knee = -1.2 - 0.3 sin(w t)."""

    duration_s = 3.0
    w = 1.3

    def joint_state(self, t_s):
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        s, c = np.sin(self.w * t), np.cos(self.w * t)
        z = np.zeros_like(t)
        q = np.stack([0.6 + 0.2 * s, -1.2 - 0.3 * s, z], -1)
        qd = np.stack([0.2 * self.w * c, -0.3 * self.w * c, z], -1)
        qdd = np.stack([-0.2 * self.w**2 * s, 0.3 * self.w**2 * s, z], -1)
        return JointState(t, q, qd, qdd, np.zeros((t.shape[0], 2)), np.ones(t.shape[0], bool))


def test_a_motion_moving_at_its_start_ramps_up_and_is_brought_to_rest_at_its_end(leg, limits):
    r = Run(leg, limits, check=False)
    st = r.play(Swing())
    assert st["transition"]["kind"] == "start" and st["rate"] == 0.0
    assert st["loopable"] is False
    r.run(0.5, 1e-3)  # the ramp up, finely
    r.until(FINISHED, 1 / 250)
    t, q, qd, _ = r.arrays()
    assert_within_limits(t, q, limits, what="swing from rest to rest")
    assert np.all(np.abs(qd[0]) < 1e-6) and np.all(qd[-1] == 0.0)
    assert r.player.state()["t_s"] == pytest.approx(Swing.duration_s, abs=1e-6)


# -- a check that refuses ----------------------------------------------------------------------

def test_a_transition_that_fails_its_check_is_not_used(leg, limits):
    seen = []

    def refuse_seeks(played, t0, t1):
        seen.append(t1 - t0)
        return "the test's check says no" if played.law.pieces[-1].sign < 0 else None

    r = Run(leg, limits)
    r.kw["check"] = refuse_seeks
    r.play(CIRCLE)
    r.run(2.0, 1 / 60)
    r.player.pause()
    r.until(PAUSED, 1 / 60)
    at = r.player.state()["t_s"]
    with pytest.raises(PlaybackRefused, match="the test's check says no"):
        r.player.seek(0.5)  # backwards
    st = r.player.state()
    assert st["state"] == PAUSED and st["t_s"] == at and seen
    assert math.isfinite(max(seen))


# -- the ankle trainer's player ---------------------------------------------------------------

def test_the_ankle_plate_slows_to_rest_within_its_limits_and_an_open_exercise_does_not_loop():
    from robot.ankle import (
        TABLE2_LAMBDAS,
        make_design,
    )
    from robot.ankle import exercises as ax
    from robot.ankle.motion import AnkleMotion
    from robot.played import check_played_ankle

    design = make_design(TABLE2_LAMBDAS)
    v_lim, a_lim = 60.0, 150.0  # deg/s, deg/s^2: the ellipse below uses most of them
    checks = {"max_speed_dps": v_lim, "max_accel_dps2": a_lim}

    def check(played, t0, t1):
        rep = check_played_ankle(design, played, t0, t1, **checks)
        return None if rep.valid else "; ".join(v.message for v in rep.violations[:2])

    ellipse = AnkleMotion.from_path(ax.ellipse_path([0, 0], [30, 12], 5.0, cycles=3))
    a = math.radians(a_lim)
    clock, frames = Clock(), []
    pl = Player(frames.append, clock=clock, threaded=False)
    pl.play(ellipse, loop=True, accel_limits=[a, a, math.inf], check=check)
    for _ in range(int(4.0 * 60)):
        clock.t += 1 / 60
        pl.step()
    pl.pause()
    while pl.state()["state"] != PAUSED:
        clock.t += 1e-3
        pl.step()
    t = np.array([f.wall_s for f in frames])
    q = np.degrees(np.array([f.q[:2] for f in frames]))  # theta, psi
    v = np.diff(q, axis=0) / np.diff(t)[:, None]
    acc = 2.0 * np.diff(v, axis=0) / (np.diff(t)[1:] + np.diff(t)[:-1])[:, None]
    assert np.max(np.abs(v)) <= v_lim * (1 + TOL) and np.max(np.abs(acc)) <= a_lim * (1 + TOL)
    assert np.max(np.abs(acc)) > 0.5 * a_lim
    open_line = AnkleMotion.from_path(ax.freeform_path([[0, 0], [10, 5], [20, -3]], 5.0))
    pl.stop()
    with pytest.raises(PlaybackRefused, match="cannot loop"):
        pl.play(open_line, loop=True, accel_limits=[a, a, math.inf], check=check)
