"""The player: a continuous motion played through a time law, on its own paced thread.

The player owns *time*.  It plays a :class:`robot.motion.JointMotion` (the leg's
:class:`robot.motion.TrajectoryMotion`, the ankle's :class:`robot.ankle.motion.AnkleMotion`)
through a :class:`robot.played.TimeLaw` of C2 rate ramps, evaluates the motion at every
tick and hands the frame to ``on_frame`` (the 3D scene).  It never moves the pose along
anything but that law, so nothing it emits jumps:

* **start**: a motion at rest at its start plays at once at ``speed`` (its speeds there
  are 0 whatever the rate); one that is moving at its start ramps up from rest.  One that
  is moving at its end is brought to rest at the end by a ramp that ends there.
* **speed**: a new speed is a :class:`robot.motion.RateRamp` from the rate in force.  Its
  duration is the shortest of a ladder, from the least the change of rate needs at the
  start point up to the one :func:`robot.motion.ramp_duration_bound` proves within the
  acceleration limits over the peaks of the stretch it covers, whose played stretch
  passes ``check`` (the validator, :func:`robot.played.check_played_motion`); without a
  check only the proven one is used.  The target speed itself is the caller's to
  validate (the whole motion at that factor).
* **pause** and **stop** decelerate to rest the same way (never a frozen moving pose).
  If no ramp from now passes, later starts are tried (up to ``STOP_SEARCH_S``); if none
  passes, the motion runs to the end of its pass, where it is at rest.
* **resume** ramps up from rest.
* **seek** is refused while moving (``pause first``); while paused or finished it moves
  along the path, forwards or backwards, rest to rest (two ramps 0 -> r -> 0 whose rate
  ``r`` is bounded by :func:`robot.played.traverse_rate`, checked), and pauses there.
* **loop** is accepted only for a motion that returns to its start at rest with zero
  acceleration (:func:`robot.played.returns_to_start`); then the passes join C2.

States::

    idle --play--> playing --pause--> pausing --(at rest)--> paused --resume--> playing
    playing --end--> finished          (not loop; at rest at the end)
    playing/pausing/seeking --stop--> stopping --(at rest)--> idle
    paused/finished --stop--> idle     (at rest already)
    paused/finished --seek--> seeking --(there)--> paused
    idle/paused/finished --play--> playing (a new run; a paused run ends stopped early)

    play while moving (playing, pausing, stopping, seeking), seek while moving, resume
    while seeking or stopping, and pause/resume/seek while idle raise
    :class:`PlaybackStateError` (HTTP 409); a loop, speed, resume or seek the motion
    cannot take within the limits raises :class:`PlaybackRefused` (HTTP 409, with why).

Planning.  A transition (start, speed, pause, stop, resume, seek) is chosen and checked
outside the lock, so that the ticks go on meanwhile: checking its played stretch takes
milliseconds to hundreds of milliseconds on a loaded machine, and a device sent no new
pose that long holds a moving pose (an abrupt stop, then a jump).  The transition starts
at ``now`` plus the planning time the player has learned (0 until a plan has taken any
time on its clock); if the clock has passed that start when the plan is ready (the ticks
have played past it), or another control changed the run meanwhile, it is planned again,
later (``PLAN_TRIES`` times, then under the lock).

Pacing.  The thread ticks at ``rate_hz`` (30..240, default 60) on the monotonic clock
with absolute deadlines; a late tick shows the pose of its own time; every tick sleeps at
least ``MIN_SLEEP_S`` (an unpaced loop starves viser's thread).  The clock is injectable,
and ``threaded=False`` with :meth:`Player.step` emits frames on demand (tests).

``on_finish(cycles_completed, stopped_early)`` is called once per run, when it ends: at
its end (``stopped_early=False``), or at rest after a stop, or when a new play or
:meth:`close` ends it (``True``).  ``add_state_listener(fn(event, state))`` hears every
transition and refusal (``started``, ``pausing``, ``paused``, ``resumed``, ``stopping``,
``stopped``, ``finished``, ``seeking``, ``speed``, ``loop``, ``cycle``).  Callbacks run
outside the lock.  All public methods are thread-safe.
"""

from __future__ import annotations

import contextvars
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from robot.bounds import MAX_SPEED, MIN_SPEED
from robot.motion import JointMotion
from robot.played import (
    LawPiece,
    PlayedMotion,
    TimeLaw,
    at_rest,
    ramp_for,
    returns_to_start,
    stretch_peaks,
    traverse_rate,
)

__all__ = ["IDLE", "PLAYING", "PAUSING", "PAUSED", "STOPPING", "SEEKING", "FINISHED", "STATES",
           "MOVING", "Frame", "Player", "PlaybackStateError", "PlaybackRefused", "MIN_RATE_HZ",
           "DEFAULT_RATE_HZ", "MAX_SPEED", "MAX_SEEK_S", "STOP_SEARCH_S"]

log = logging.getLogger("rehab_console.playback")

IDLE, PLAYING, PAUSING, PAUSED = "idle", "playing", "pausing", "paused"
STOPPING, SEEKING, FINISHED = "stopping", "seeking", "finished"
STATES = (IDLE, PLAYING, PAUSING, PAUSED, STOPPING, SEEKING, FINISHED)
MOVING = frozenset((PLAYING, PAUSING, STOPPING, SEEKING))
MIN_RATE_HZ = 30.0
DEFAULT_RATE_HZ = 60.0
MAX_RATE_HZ = 240.0
MIN_SLEEP_S = 0.001
#: The shortest ramp (a few ticks: a change of rate is always seen as a ramp).
MIN_RAMP_S = 0.05
#: A seek moves along the path for at most this long (wall time), else it is refused.
MAX_SEEK_S = 120.0
#: A pause or stop that cannot start at once is tried this much later, in STOP_STEP_S steps
#: (a speed change up to SPEED_SEARCH_S later).
STOP_SEARCH_S = 0.4
STOP_STEP_S = 0.05
SPEED_SEARCH_S = 0.2
#: A transition planned outside the lock is planned again at most this many times (the
#: clock passed its start, or the run changed meanwhile) before it is planned under it.
PLAN_TRIES = 5
#: A checked stretch goes this far past the end of its ramp (the pose held, or the new rate).
HOLD_S = 0.05
#: Ramp durations tried, each this much longer than the last, up to the proven one (or
#: RAMP_CAP_S when no ramp is proven from there).
RAMP_LADDER = 1.3
RAMP_STEPS = 10
RAMP_CAP_S = 20.0

Check = Callable[[PlayedMotion, float, float], "str | None"]


class PlaybackStateError(RuntimeError):
    """A control that the current state does not allow (pause while idle, ...)."""

    def __init__(self, action: str, state: str, allowed: str, why: str = ""):
        self.action = action
        self.state = state
        self.allowed = allowed
        super().__init__(f"cannot {action} while {state}; {action} is allowed when {allowed}"
                         + (f" ({why})" if why else ""))


class PlaybackRefused(RuntimeError):
    """A control the motion cannot take within the limits (loop on an open path, a
    transition whose played stretch fails its check): ``control`` and ``reason``."""

    def __init__(self, control: str, reason: str):
        self.control = control
        self.reason = reason
        super().__init__(f"{control} refused: {reason}")


@dataclass(frozen=True)
class Frame:
    """One tick: the motion time in its pass ``t_s`` and the played state there.

    ``q``, ``qd``, ``qdd``: the played joint angles, speeds (``q' tau'``) and
    accelerations (``q'' tau'^2 + q' tau''``); ``rate`` is ``tau'``.  For the leg the
    joints are (hip, knee, ankle) and ``point_m`` is the end point; for the ankle
    trainer (theta, psi, 0).
    """

    t_s: float
    wall_s: float
    q: tuple[float, float, float]
    qd: tuple[float, float, float]
    qdd: tuple[float, float, float]
    point_m: tuple[float, float] | None
    rate: float
    motion: JointMotion
    periodic: bool
    index: int

    @property
    def hip_rad(self) -> float:
        return self.q[0]

    @property
    def knee_rad(self) -> float:
        return self.q[1]

    @property
    def ankle_rad(self) -> float:
        return self.q[2]

    @property
    def duration_s(self) -> float:
        return float(self.motion.duration_s)

    def pose_at(self, t_s: float) -> tuple[float, float, float]:
        """The motion's joint angles at another time of its pass (e.g. a mirrored leg)."""
        q = self.motion.joint_state(np.array([float(t_s)])).q[0]
        return float(q[0]), float(q[1]), float(q[2])


FrameCallback = Callable[[Frame], None]
FinishCallback = Callable[[int, bool], None]
StateCallback = Callable[[str, dict], None]


def _speed(speed: Any) -> float:
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not math.isfinite(speed) \
            or not MIN_SPEED <= speed <= MAX_SPEED:
        raise ValueError(f"speed must be a number in [{MIN_SPEED:g}, {MAX_SPEED:g}], got {speed!r}")
    return float(speed)


class Player:
    """The playback state machine and its paced thread (see the module docstring).

    Args:
        on_frame: called with each :class:`Frame` from the playback thread.
        on_finish: ``(cycles_completed, stopped_early)``, once per run; more listeners
            with :meth:`add_finish_listener`.
        rate_hz: tick rate while moving, ``30 <= rate_hz <= 240`` (default 60).
        clock: the monotonic clock (seconds); injectable for tests.
        threaded: False: no thread; :meth:`step` emits a frame at the clock's time.
    """

    def __init__(self, on_frame: FrameCallback | None = None, *,
                 on_finish: FinishCallback | None = None, rate_hz: float = DEFAULT_RATE_HZ,
                 clock: Callable[[], float] = time.monotonic, threaded: bool = True):
        if not MIN_RATE_HZ <= float(rate_hz) <= MAX_RATE_HZ:
            raise ValueError(f"rate_hz must be in {MIN_RATE_HZ:g}..{MAX_RATE_HZ:g}, got {rate_hz}")
        self.rate_hz = float(rate_hz)
        self._period = 1.0 / self.rate_hz
        self._clock = clock
        self._threaded = bool(threaded)
        self._on_frame = on_frame
        self._finish_listeners: list[FinishCallback] = [on_finish] if on_finish else []
        self._state_listeners: list[StateCallback] = []
        self._cond = threading.Condition(threading.RLock())
        self._state = IDLE
        self._motion: JointMotion | None = None
        self._D = 0.0
        self._loopable: str | None = "nothing plays"  # None: it may loop; else why not
        self._rest_end = True
        self._loop = False
        self._end = 0.0           # unwrapped motion time where the run ends (inf: loop)
        self._law: TimeLaw | None = None
        self._speed = 1.0
        self._accel = np.full(3, np.inf)
        self._check: Check | None = None
        self._info: dict | None = None
        self._cycles = 0
        self._transition: tuple[str, float] | None = None  # (kind, wall time it is over)
        self._seek_target: float | None = None
        self._seek_tau = 0.0
        self._pending_frame = False
        self._run_id = 0
        self._frames = 0
        self._last_frame: Frame | None = None
        self._closed = False
        self._thread: threading.Thread | None = None
        self._context: contextvars.Context | None = None
        self._plan: _Plan | None = None
        self._lead = 0.0  # how long planning a transition takes here (learned, s)
        self._snapshot: dict = {}
        self._snapshot = self._state_locked(self._clock())

    # -- wiring ------------------------------------------------------------------------
    @property
    def on_frame(self) -> FrameCallback | None:
        return self._on_frame

    @on_frame.setter
    def on_frame(self, fn: FrameCallback | None) -> None:
        self._on_frame = fn

    def add_finish_listener(self, fn: FinishCallback) -> None:
        with self._cond:
            self._finish_listeners.append(fn)

    def remove_finish_listener(self, fn: FinishCallback) -> None:
        with self._cond:
            if fn in self._finish_listeners:
                self._finish_listeners.remove(fn)

    def add_state_listener(self, fn: StateCallback) -> None:
        with self._cond:
            self._state_listeners.append(fn)

    @property
    def motion(self) -> JointMotion | None:
        return self._motion

    @property
    def frames_emitted(self) -> int:
        return self._frames

    @property
    def last_frame(self) -> Frame | None:
        return self._last_frame

    @property
    def info(self) -> dict | None:
        return self._info

    # -- controls ------------------------------------------------------------------------
    def play(self, motion: JointMotion, *, speed: float = 1.0, loop: bool = False,
             accel_limits: Any = None, check: Check | None = None, info: dict | None = None,
             on_start: Callable[[], None] | None = None) -> dict:
        """Start ``motion`` from its start (a new run).

        Args:
            motion: what to play (``duration_s > 0``).
            speed: the rate, ``0 < speed <= 10``; the caller has validated the motion at it.
            loop: repeat until stopped; refused (:class:`PlaybackRefused`) unless the
                motion returns to its start at rest.
            accel_limits: the acceleration limit of each of the motion's three joints
                (rad/s^2), for the ramps; default none (every ramp is then the shortest).
            check: ``(played, t0, t1) -> None | reason``: validates a played stretch of a
                transition before it is used (default: none).
            info: what plays (kind, description, patient, plan...): returned in the state.
            on_start: called once the run is accepted, before its first frame (the scene
                shows the new leg and path there).

        Raises:
            PlaybackStateError: something is moving (stop it first).
            PlaybackRefused: the loop, or the start or end ramp, does not pass.
        """
        sp = _speed(speed)
        d = float(motion.duration_s)
        if not (math.isfinite(d) and d > 0):
            raise ValueError(f"a motion to play lasts more than 0 s, got {d!r}")
        amax = np.full(3, np.inf) if accel_limits is None else np.asarray(accel_limits, dtype=float)
        loopable = returns_to_start(motion)
        if loop and loopable is not None:
            raise PlaybackRefused("loop", f"this motion cannot loop: {loopable}")
        context = contextvars.copy_context()  # the caller's (its app's device folder, ...)

        def decide(now):
            self._check_open()
            if self._state in MOVING:
                raise PlaybackStateError("play", self._state, "idle, paused or finished",
                                         "stop it first: a new run never replaces a moving one")
            plan = _Plan(motion, d, loopable is None, amax, check, self.rate_hz)
            return (lambda t0: plan.start(t0, sp, loop)), lambda got, t0, now: commit(plan, got, now)

        def commit(plan, got, now):
            start, law, rest_end = got
            if on_start is not None:
                on_start()
            ended = self._end_run_locked()
            self._context = context
            self._motion, self._D, self._loopable = motion, d, loopable
            self._rest_end = rest_end
            self._plan = plan
            self._speed, self._loop = sp, bool(loop)
            self._end = math.inf if loop else d
            self._law = law
            self._accel, self._check, self._info = amax, check, dict(info or {})
            self._cycles = 0
            self._run_id += 1
            self._state = PLAYING
            self._transition = ("start", law.settles_s) if start else None
            self._seek_target = None
            self._pending_frame = True
            self._ensure_thread()
            self._cond.notify_all()
            return self._publish_locked(now), "started", ended

        return self._planned(decide)

    def pause(self) -> dict:
        """Decelerate to rest (``pausing``, then ``paused``); a no-op while paused,
        pausing or stopping."""
        def decide(now):
            if self._state in (PAUSED, PAUSING, STOPPING):
                return ((self._publish_locked(now), None, None),)
            if self._state not in (PLAYING, SEEKING):
                raise PlaybackStateError("pause", self._state, "playing, pausing or paused")
            return self._deceleration(PAUSING, "pausing")

        return self._planned(decide)

    def resume(self) -> dict:
        """Ramp up from rest (or from the rate of a pause in progress) to the speed."""
        def decide(now):
            if self._state == PLAYING:
                return ((self._publish_locked(now), None, None),)
            if self._state not in (PAUSED, PAUSING):
                raise PlaybackStateError("resume", self._state, "paused, pausing or playing",
                                         "wait until it is at rest" if self._state in MOVING else "")
            def commit(got, t0, now):
                piece, new = got
                self._law = _splice(self._law, now, new, t0)
                self._state = PLAYING
                self._transition = ("resume", piece.end_s)
                self._pending_frame = True
                self._cond.notify_all()
                return self._publish_locked(now), "resumed", None

            return self._rate_change(self._speed, "resume", soon=False), commit

        return self._planned(decide)

    def stop(self) -> dict:
        """Decelerate to rest, then idle (at once when at rest already); idempotent."""
        def decide(now):
            if self._state in (PLAYING, PAUSING, SEEKING):
                return self._deceleration(STOPPING, "stopping")
            if self._state in (PAUSED, FINISHED):
                ended = self._end_run_locked()
                self._to_idle_locked()
                return ((self._publish_locked(now), "stopped", ended),)
            return ((self._publish_locked(now), None, None),)  # idle, or stopping already

        return self._planned(decide)

    def seek(self, t_s: float) -> dict:
        """Move along the path to ``t_s`` of this pass (0..duration_s, else ValueError),
        rest to rest, then pause there; refused while moving (pause first)."""
        def decide(now):
            if self._state == IDLE or self._motion is None:
                raise PlaybackStateError("seek", self._state, "paused or finished")
            if self._state in MOVING:
                raise PlaybackStateError("seek", self._state, "paused or finished",
                                         "pause first: a seek while moving would jump the pose")
            d = self._D
            t = float(t_s)
            if not (math.isfinite(t) and 0.0 <= t <= d):
                raise ValueError(f"t_s must be in 0..{d:g} s, got {t_s!r}")
            tau_a = self._law.state_at(now)[0]
            base = tau_a - self._cycle_time(tau_a)
            tau_b = base + t
            if abs(tau_b - tau_a) <= 1e-12 * max(d, 1.0):
                return ((self._publish_locked(now), None, None),)
            plan, speed = self._plan, self._speed

            def commit(got, t0, now):
                law, t_end = got
                self._law = _splice(self._law, now, law, t0)
                self._state = SEEKING
                self._seek_target, self._seek_tau = t, tau_b
                self._transition = ("seek", t_end)
                self._pending_frame = True
                self._ensure_thread()
                self._cond.notify_all()
                return self._publish_locked(now), "seeking", None

            return (lambda t0: plan.traverse(t0, tau_a, tau_b, speed)), commit

        return self._planned(decide)

    def set_speed(self, speed: float) -> dict:
        """The speed factor in force from now: while playing, a ramp to it (checked; else
        :class:`PlaybackRefused` and the speed stays); otherwise it applies at resume."""
        sp = _speed(speed)

        def decide(now):
            if sp == self._speed:
                return ((self._publish_locked(now), None, None),)
            if self._state != PLAYING:
                self._speed = sp
                return ((self._publish_locked(now), "speed", None),)
            def commit(got, t0, now):
                piece, new = got
                self._law = _splice(self._law, now, new, t0)
                self._transition = ("speed", piece.end_s)
                self._speed = sp
                return self._publish_locked(now), "speed", None

            return self._rate_change(sp, "speed", soon=True), commit

        return self._planned(decide)

    def set_loop(self, loop: bool) -> dict:
        """Loop on (only a motion that returns to its start at rest, else
        :class:`PlaybackRefused`) or off (the run ends at the end of the current pass)."""
        with self._cond:
            now = self._clock()
            self._advance_locked(now)
            if self._motion is None or self._state == IDLE:
                raise PlaybackStateError("loop", self._state, "playing, paused or finished")
            loop = bool(loop)
            if loop == self._loop:
                return self._publish_locked(now)
            if loop:
                if self._loopable is not None:
                    raise PlaybackRefused("loop", f"this motion cannot loop: {self._loopable}")
                if self._state == FINISHED:
                    raise PlaybackStateError("loop", self._state, "playing or paused",
                                             "it has finished: play it again")
                self._end = math.inf
            else:
                tau = self._law.state_at(now)[0]
                self._end = (math.floor(tau / self._D) + 1) * self._D
            self._loop = loop
            st = self._publish_locked(now)
            listeners = list(self._state_listeners)
        self._tell(listeners, "loop", st)
        return st

    def state(self) -> dict:
        """``{state, t_s, duration_s, speed, rate, loop, loopable, cycles_completed,
        transition, seek_target_s, q_rad, point_m, what, run_id, rate_hz}`` now."""
        with self._cond:
            now = self._clock()
            owed = self._advance_locked(now)
            st = self._publish_locked(now)
            listeners = list(self._state_listeners) if owed else []
        self._deliver(owed, listeners)
        return st

    def snapshot(self) -> dict:
        """The state as of the last tick or control, without taking the lock (cheap: for
        push channels polling at their own rate)."""
        return self._snapshot

    def step(self) -> Frame | None:
        """Emit one frame at the clock's time (as a tick does); for ``threaded=False``."""
        with self._cond:
            frame, owed = self._tick_locked()
            context = self._context
            listeners = list(self._state_listeners) if owed else []
        self._emit(frame, context)
        self._deliver(owed, listeners)
        return frame

    def reopen(self) -> None:
        """Make a closed player usable again (an app whose lifespan starts again)."""
        with self._cond:
            self._closed = False

    def close(self, timeout_s: float = 2.0) -> None:
        """End the run and the thread (the player refuses to play until :meth:`reopen`).
        Nothing moves any more: the view keeps the last pose."""
        with self._cond:
            ended = self._end_run_locked()
            self._to_idle_locked()
            self._closed = True
            self._cond.notify_all()
            thread = self._thread
            self._publish_locked(self._clock())
        self._fire(ended)
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout_s)

    def wait_for_state(self, state: str, timeout_s: float = 5.0) -> bool:
        """Block until the player is in ``state`` (True) or the timeout passes (False)."""
        deadline = time.monotonic() + timeout_s
        while True:
            if self.state()["state"] == state:
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            with self._cond:
                self._cond.wait(min(left, 0.02))

    # -- internals -------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("the player is closed")

    def _cycle_time(self, tau: float) -> float:
        """Where in its pass the unwrapped motion time ``tau`` is (``duration_s`` at the end)."""
        d = self._D
        if d <= 0:
            return 0.0
        if tau >= self._end:
            return d
        if self._loopable is not None:
            return min(max(tau, 0.0), d)
        return tau - math.floor(tau / d) * d

    def _played(self) -> PlayedMotion:
        return PlayedMotion(self._motion, self._law, period_s=self._D if self._loopable is None else None,
                            end_s=self._end)

    def _deceleration(self, target: str, event: str):
        """``(plan, commit)`` of :meth:`_planned` bringing the motion to rest (``target``
        PAUSING or STOPPING)."""
        plan, law, end, rest_end = self._plan, self._law, self._end, self._rest_end

        def commit(piece, t0, now):
            if piece is None:  # no ramp passes: run to the end of this pass (at rest there)
                tau = self._law.state_at(t0)[0]
                if self._loopable is None and math.isinf(self._end):
                    self._end = (math.floor(tau / self._D) + 1) * self._D
                self._transition = ("end of the pass", math.nan)
            elif piece is not False:
                self._law = self._law.since(now).then(piece)
                self._transition = ("pause" if target == PAUSING else "stop", piece.end_s)
                self._seek_target = None
            self._state = target
            if target == STOPPING:
                self._seek_target = None
            self._pending_frame = True
            self._cond.notify_all()
            return self._publish_locked(now), event, None

        return (lambda t0: plan.decelerate(law, t0, end, rest_end)), commit

    def _rate_change(self, rate: float, control: str, *, soon: bool):
        """``plan(t0)`` of :meth:`_planned` for a checked ramp to ``rate`` at ``t0``
        (``soon``: or a little later, as a speed change), with the end ramp after it:
        ``(piece, new law)``.  Reads the run under the lock (call it from ``decide``)."""
        plan, law, end, rest_end = self._plan, self._law, self._end, self._rest_end
        ramp = plan.ramp_soon if soon else plan.ramp

        def planned(t0):
            piece = ramp(law, t0, rate, end, control)
            return piece, plan.with_end_ramp(law.since(t0).then(piece), end, rest_end, control)

        return planned

    def _run_key(self) -> tuple:
        """What a transition was planned from: it is applied only if this is the same."""
        return (self._run_id, self._state, self._end, self._speed, self._loop, self._law)

    def _planned(self, decide) -> dict:
        """One control whose transition is planned outside the lock (the module
        docstring, "Planning").

        ``decide(now)`` runs under the lock, the law advanced to ``now``: it returns
        ``(answer,)`` when there is nothing to plan, or ``(plan, commit)``: ``plan(t0)``
        runs outside the lock and plans a transition that starts at wall time ``t0``;
        ``commit(planned, t0, now)`` applies it under the lock.  Answers are
        ``(state, event or None, the run ended or None)``.
        """
        lead = self._lead
        answer = None
        for _ in range(PLAN_TRIES):
            with self._cond:
                now = self._clock()
                self._advance_locked(now)
                got = decide(now)
                if len(got) == 1:
                    answer = got[0]
                    listeners = list(self._state_listeners)
                    break
                plan, commit = got
                key = self._run_key()
            t0 = now + lead
            planned = plan(t0)
            with self._cond:
                later = self._clock()
                spent = later - now
                same = self._run_key()
                if same[:-1] == key[:-1] and same[-1] is key[-1]:
                    if later <= t0:
                        self._lead = max(0.8 * self._lead,
                                         1.5 * spent + (self._period if spent > 0 else 0.0))
                        answer = commit(planned, t0, later)
                        listeners = list(self._state_listeners)
                        break
                    # the ticks have played past t0: plan again, that much later
                    lead = 2.0 * spent + self._period
                    self._lead = max(self._lead, lead)
        else:  # the last resort: plan under the lock (the ticks wait meanwhile)
            with self._cond:
                now = self._clock()
                self._advance_locked(now)
                got = decide(now)
                answer = got[0] if len(got) == 1 else got[1](got[0](now), now, now)
                listeners = list(self._state_listeners)
        st, event, ended = answer
        self._fire(ended)
        if event is not None:
            self._tell(listeners, event, st)
        return st

    def _advance_locked(self, now: float) -> list[tuple]:
        """Apply what time has brought by ``now``: the end, a transition at rest, cycles.
        Returns the events owed (finish calls and state events), delivered by the caller
        outside the lock."""
        owed: list[tuple] = []
        if self._state not in MOVING or self._law is None:
            return owed
        tau, rate, _ = self._law.state_at(now)
        d = self._D
        if self._loopable is None and d > 0:
            k = int(math.floor(min(tau, self._end) / d + 1e-12))
            if k > self._cycles:
                self._cycles = k
                owed.append(("state", "cycle"))
        at_rest_now = now >= self._law.settles_s and self._law.final_rate == 0.0
        forward = self._state != SEEKING
        if forward and (tau >= self._end - 1e-12 * max(d, 1.0)
                        or (self._state == PLAYING and at_rest_now)):
            if math.isfinite(self._end) and d > 0:
                self._cycles = max(1, int(round(self._end / d)))
            self._at_rest_locked(now, min(tau, self._end), FINISHED, owed)
            return owed
        if at_rest_now and self._state in (PAUSING, STOPPING, SEEKING):
            if self._seek_target is not None and self._state != STOPPING:
                tau = self._seek_tau  # the target exactly (no round-off drift)
            self._at_rest_locked(now, tau, PAUSED, owed)
        elif self._transition is not None and math.isfinite(self._transition[1]) \
                and now >= self._transition[1] and self._state == PLAYING:
            self._transition = None
        return owed

    def _at_rest_locked(self, now: float, tau: float, then: str, owed: list[tuple]) -> None:
        """The run has come to rest at ``tau`` by ``now``: a stopping run ends (stopped,
        idle); any other is ``then`` (FINISHED at its end, which also ends the run, or
        PAUSED).  The events go to ``owed``; the pose at rest is owed a frame, whoever
        noticed it."""
        self._law = TimeLaw.steady(now, tau, 0.0)
        self._transition = None
        if self._state == STOPPING:
            owed.append(("finish", list(self._finish_listeners), self._cycles, True))
            self._to_idle_locked()
            owed.append(("state", "stopped"))
        else:
            if then == FINISHED:
                owed.append(("finish", list(self._finish_listeners), self._cycles, False))
            self._state = then
            self._seek_target = None
            owed.append(("state", then))
        self._pending_frame = True
        self._cond.notify_all()

    def _to_idle_locked(self) -> None:
        self._state = IDLE
        self._motion = None
        self._law = None
        self._D = 0.0
        self._loop = False
        self._loopable = "nothing plays"
        self._transition = None
        self._seek_target = None
        self._info = None

    def _state_locked(self, now: float) -> dict:
        moving = self._state in MOVING
        if self._law is not None and self._motion is not None:
            tau, rate, _ = self._law.state_at(now)
            if tau > self._end or tau < 0:
                rate = 0.0
            tau = min(max(tau, 0.0), self._end)
            t = self._cycle_time(tau)
        else:
            t, rate = 0.0, 0.0
        f = self._last_frame
        trans = None
        if self._transition is not None:
            kind, until = self._transition
            trans = {"kind": kind, "ends_in_s": max(until - now, 0.0) if math.isfinite(until) else None}
        return {"state": self._state, "t_s": t, "duration_s": self._D, "speed": self._speed,
                "rate": abs(float(rate)), "loop": self._loop, "loopable": self._loopable is None,
                "loop_refused": self._loopable if self._motion is not None else None,
                "cycles_completed": self._cycles, "moving": moving, "transition": trans,
                "seek_target_s": self._seek_target, "run_id": self._run_id,
                "q_rad": list(f.q) if f is not None and self._motion is not None else None,
                "point_m": list(f.point_m) if f is not None and f.point_m is not None
                and self._motion is not None else None,
                "what": self._info, "rate_hz": self.rate_hz}

    def _publish_locked(self, now: float) -> dict:
        st = self._state_locked(now)
        self._snapshot = st
        return st

    def _end_run_locked(self) -> tuple[list[FinishCallback], int, bool] | None:
        """The finish call owed for a run ended early (moving or paused), else None."""
        if self._state in MOVING or self._state == PAUSED:
            return list(self._finish_listeners), self._cycles, True
        return None

    def _fire(self, ended: tuple[list[FinishCallback], int, bool] | None) -> None:
        if ended is None:
            return
        listeners, cycles, early = ended
        for fn in listeners:
            try:
                fn(cycles, early)
            except Exception:  # a listener must not break playback
                log.exception("playback on_finish listener failed")

    def _tell(self, listeners: list[StateCallback], event: str, st: dict) -> None:
        for fn in listeners:
            try:
                fn(event, st)
            except Exception:
                log.exception("playback state listener failed")

    def _deliver(self, owed: list[tuple], listeners: list[StateCallback]) -> None:
        for item in owed:
            if item[0] == "finish":
                self._fire(item[1:])
        if owed:
            st = self._snapshot
            for item in owed:
                if item[0] == "state":
                    self._tell(listeners, item[1], st)

    def _ensure_thread(self) -> None:
        if not self._threaded:
            return
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._run, name="rehab-playback", daemon=True)
            self._thread.start()

    def _tick_locked(self) -> tuple[Frame | None, list[tuple]]:
        """The frame of now and the events owed."""
        now = self._clock()
        was = self._state
        owed = self._advance_locked(now)
        motion = self._motion
        if motion is None:
            if was in MOVING:  # stopped: the pose stays where it came to rest
                self._publish_locked(now)
            return None, owed
        js, tau_a, rate_a = self._played().evaluate(np.array([now]))
        tau = float(tau_a[0])
        self._frames += 1
        q, qd, qdd = (tuple(float(x) for x in a[0]) for a in (js.q, js.qd, js.qdd))
        point = None
        if getattr(motion, "trajectory", None) is not None:
            point = (float(js.p_m[0, 0]), float(js.p_m[0, 1]))
        rate = float(rate_a[0]) if self._state in MOVING else 0.0
        frame = Frame(self._cycle_time(tau), now, q, qd, qdd, point, rate, motion,
                      self._loopable is None, self._frames)
        self._last_frame = frame
        self._publish_locked(now)
        return frame, owed

    def _emit(self, frame: Frame | None, context) -> None:
        callback = self._on_frame
        if frame is None or callback is None:
            return
        try:
            if context is not None:  # frames run in the context of the play() call
                context.run(callback, frame)
            else:
                callback(frame)
        except Exception:
            log.exception("playback on_frame callback failed")

    def _run(self) -> None:
        period = self._period
        next_tick = self._clock()
        while True:
            with self._cond:
                while not self._closed and self._state not in MOVING and not self._pending_frame:
                    self._cond.wait()
                    next_tick = self._clock()
                if self._closed:
                    return
                self._pending_frame = False
                frame, owed = self._tick_locked()
                moving = self._state in MOVING
                context = self._context
                listeners = list(self._state_listeners) if owed else []
            self._emit(frame, context)
            self._deliver(owed, listeners)
            if not moving:
                continue
            next_tick += period
            now = self._clock()
            if next_tick < now - period:
                next_tick = now  # fell behind by more than a frame: reset, do not burst
            delay = max(next_tick - now, MIN_SLEEP_S)
            with self._cond:
                if self._closed:
                    return
                if self._state in MOVING and not self._pending_frame:
                    self._cond.wait(delay)


def _splice(law: TimeLaw, now: float, planned: TimeLaw, t0: float) -> TimeLaw:
    """``law`` from ``now`` until ``t0``, then the pieces of ``planned`` that start at
    ``t0`` or later (``planned`` was made from ``law`` for a transition at ``t0``)."""
    out = law.since(now)
    for piece in planned.pieces:
        if piece.t0_s >= t0:
            out = out.then(piece)
    return out


class _Plan:
    """How one run's transitions are chosen: ramps bounded by the peaks of the stretch
    they cover and checked as played (the module docstring)."""

    def __init__(self, motion: JointMotion, duration_s: float, periodic: bool, accel: np.ndarray,
                 check: Check | None, rate_hz: float):
        self.motion = motion
        self.D = duration_s
        self.periodic = periodic
        self.accel = accel
        self.check = check
        self.min_s = max(MIN_RAMP_S, 3.0 / rate_hz)

    def played(self, law: TimeLaw, end: float) -> PlayedMotion:
        return PlayedMotion(self.motion, law, period_s=self.D if self.periodic else None, end_s=end)

    def _checked(self, law: TimeLaw, end: float, t0: float, t1: float) -> str | None:
        if self.check is None:
            return None
        return self.check(self.played(law, end), t0, t1)

    # -- the start and the end of a run ---------------------------------------------------
    def start(self, now: float, speed: float, loop: bool) -> tuple[bool, TimeLaw, bool]:
        """``(ramped, law, rest_at_end)``: the law from the start of the motion."""
        end = math.inf if loop else self.D
        ramped = not at_rest(self.motion, 0.0)
        if ramped:
            law = TimeLaw.steady(now, 0.0, 0.0)
            piece = self.ramp(law, now, speed, end, "start")
            law = TimeLaw((piece,))
        else:
            law = TimeLaw.steady(now, 0.0, speed)
        rest_end = self.periodic or at_rest(self.motion, self.D)
        law = self.with_end_ramp(law, end, rest_end, "play")
        return ramped, law, rest_end

    def with_end_ramp(self, law: TimeLaw, end: float, rest_end: bool, control: str) -> TimeLaw:
        """A motion moving at its end is brought to rest there: a ramp to 0 that ends at
        the end, once the law is steady (else :class:`PlaybackRefused`)."""
        if rest_end or math.isinf(end) or law.final_rate == 0.0:
            return law
        r = law.final_rate
        t_s = law.settles_s
        tau_s = law.state_at(t_s)[0]
        guess = self.min_s
        T = math.inf
        for _ in range(24):
            q1, q2 = stretch_peaks(self.motion, max(end - r * guess, 0.0), end)
            from robot.motion import ramp_duration_bound

            T = max(ramp_duration_bound(q1, q2, r, 0.0, self.accel), self.min_s)
            if not math.isfinite(T) or T <= guess:
                break
            guess = T * 1.25
        tau_start = end - 0.5 * r * T
        if not math.isfinite(T) or tau_start < tau_s:
            raise PlaybackRefused(control, "the motion is moving at its end and is too short to be "
                                  f"brought to rest there at speed x{r:g} within the limits")
        t_start = t_s + (tau_start - tau_s) / r
        piece = LawPiece.starting(t_start, tau_start, r, 0.0, T)
        new = law.then(piece)
        why = self._checked(new, end, t_start, t_start + T + HOLD_S)
        if why is not None:
            raise PlaybackRefused(control, f"the stop at the end of the motion fails: {why}")
        return new

    # -- ramps ----------------------------------------------------------------------------
    def _ramp_at(self, law: TimeLaw, t0: float, rate1: float, end: float) -> tuple[LawPiece | None, str]:
        """The shortest ramp from the rate at ``t0`` to ``rate1`` whose played stretch
        passes the check: a ladder of durations from the least any ramp needs (the rate's
        own change at the start point) up by RAMP_LADDER, ending with the one
        :func:`robot.played.ramp_for` proves (``ramp_duration_bound`` over the peaks of the
        stretch); (None, why) when none passes."""
        tau, rate, _ = law.state_at(t0)
        sign = law.piece_at(t0).sign
        r0 = abs(rate)
        periodic = self.D if self.periodic else None
        proof = ramp_for(self.motion, tau, sign, r0, rate1, self.accel, period_s=periodic,
                         end_s=None if self.periodic else end, min_s=self.min_s)
        js = self.motion.joint_state(np.array([self._pass_t(tau) if self.periodic else
                                               min(max(tau, 0.0), self.D)]))
        with np.errstate(divide="ignore", invalid="ignore"):
            need = np.where(self.accel > 0, 15.0 / 8.0 * abs(rate1 - r0) * np.abs(js.qd[0]) / self.accel, 0.0)
        lo = max(self.min_s, float(np.nanmax(need)) if need.size else 0.0)
        top = proof if math.isfinite(proof) else RAMP_CAP_S
        ladder = []
        if lo < top:  # at most RAMP_STEPS durations, each RAMP_LADDER or more longer
            ratio = max(RAMP_LADDER, (top / lo) ** (1.0 / RAMP_STEPS))
            T = lo
            while T < top:
                ladder.append(T)
                T *= ratio
        ladder.append(top)
        if math.isfinite(proof):
            ladder += [proof * 1.5, proof * 2.25]
        why = (f"no change of rate from x{r0:g} to x{rate1:g} at t = {self._pass_t(tau):.2f} s "
               "passes within the limits")
        for T in ladder:
            piece = LawPiece.starting(t0, tau, r0, rate1, T, sign)
            if self.check is None and T < proof:
                continue  # nothing to check a shorter ramp against: only the proven one
            new = law.since(t0).then(piece)
            got = self._checked(new, end, t0, t0 + T + HOLD_S)
            if got is None:
                return piece, ""
            why = got
        return None, why

    def _pass_t(self, tau: float) -> float:
        return tau - math.floor(tau / self.D) * self.D if self.periodic else tau

    def ramp(self, law: TimeLaw, now: float, rate1: float, end: float, control: str) -> LawPiece:
        """A checked ramp from the rate at ``now`` to ``rate1``, starting now."""
        piece, why = self._ramp_at(law, now, rate1, end)
        if piece is None:
            raise PlaybackRefused(control, why)
        return piece

    def ramp_soon(self, law: TimeLaw, now: float, rate1: float, end: float, control: str) -> LawPiece:
        """A checked ramp from now, or a little later when none passes now (as a stop)."""
        why = ""
        for k in range(int(round(SPEED_SEARCH_S / STOP_STEP_S)) + 1):
            piece, why = self._ramp_at(law, now + k * STOP_STEP_S, rate1, end)
            if piece is not None:
                return piece
        raise PlaybackRefused(control, why)

    def decelerate(self, law: TimeLaw, now: float, end: float, rest_end: bool):
        """The checked ramp to rest from now or soon after; ``False`` when the law comes
        to rest by itself first (a seek, the end ramp); None when none passes."""
        tau, rate, _ = law.state_at(now)
        if law.final_rate == 0.0 and (law.settles_s <= now or rate == 0.0):
            return False
        for k in range(int(round(STOP_SEARCH_S / STOP_STEP_S)) + 1):
            t0 = now + k * STOP_STEP_S
            piece, _ = self._ramp_at(law, t0, 0.0, end)
            if piece is None:
                continue
            if law.final_rate == 0.0 and law.settles_s <= piece.end_s:
                return False  # the law is at rest sooner
            stop_tau = piece.tau_at(piece.end_s)
            if not rest_end and piece.sign > 0 and stop_tau > end and law.final_rate == 0.0:
                return False  # the end ramp stops the motion at its end first
            return piece
        if law.final_rate == 0.0:
            return False
        return None

    def traverse(self, now: float, tau_a: float, tau_b: float, cap: float) -> tuple[TimeLaw, float]:
        """A checked rest-to-rest move along the motion from ``tau_a`` to ``tau_b``:
        ``(law, wall time it arrives)``; :class:`PlaybackRefused` if none passes."""
        sign = 1 if tau_b > tau_a else -1
        dist = abs(tau_b - tau_a)
        period = self.D if self.periodic else None
        r = traverse_rate(self.motion, tau_a, tau_b, self.accel, cap, period_s=period)
        why = "no rate of the move can be proven within the acceleration limits"
        end = math.inf if self.periodic else self.D
        for _ in range(5):
            if not r > 0:
                break
            T = max(dist / r, self.min_s)
            r = dist / T
            if 2 * T > MAX_SEEK_S:
                raise PlaybackRefused("seek", f"moving along the path there takes {2 * T:.0f} s "
                                      f"(more than {MAX_SEEK_S:g} s): stop and play again instead")
            up = LawPiece.starting(now, tau_a, 0.0, r, T, sign)
            down = LawPiece.starting(now + T, tau_a + sign * 0.5 * r * T, r, 0.0, T, sign)
            law = TimeLaw((up, down))
            why = self._checked(law, end, now, now + 2 * T + HOLD_S)
            if why is None:
                return law, now + 2 * T
            r *= 0.6
        raise PlaybackRefused("seek", f"the move along the path fails: {why}")
