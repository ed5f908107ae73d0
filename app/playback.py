"""A paced playback loop over precomputed joint-angle samples (its own thread).

The player owns *time*, nothing else: it knows where in a sampled trajectory "now" is,
interpolates the joint angles there and hands each frame to ``on_frame`` (the 3D scene).
It never validates a trajectory; whoever calls :meth:`Player.play` has done that.

Pacing.  The thread ticks at ``rate_hz`` (default 60 Hz, at least 30) against
:func:`time.monotonic` with absolute deadlines (``next += period``), so the rate does
not drift with the cost of a frame; if a frame overruns by more than one period the
schedule is reset to "now" instead of bursting to catch up, and every tick sleeps at
least ``MIN_SLEEP_S`` so the viser thread is never starved (DESIGN.md: an unpaced loop
lets only ~3 frames/s reach the browser).  Playback time is wall time times ``speed``
from an anchor, so a late tick shows the right pose rather than a delayed one.

States and transitions (anything else raises :class:`PlaybackStateError`)::

    idle      --play-->   playing       (any state: play replaces the current run)
    playing   --pause-->  paused        paused  --resume--> playing
    playing   --end-->    finished      (not loop; t_s = duration_s, one frame at the end)
    playing   --end-->    playing       (loop; t_s wraps, cycles_completed += 1)
    playing/paused/finished --seek t--> same state at t (finished -> paused at t)
    any       --stop-->   idle          (idempotent)

    pause in paused and resume in playing are no-ops; pause/resume/seek in idle and
    pause/resume in finished raise :class:`PlaybackStateError` (HTTP 409).

``on_finish(cycles_completed, stopped_early)`` is called once per run: when a run
reaches its end (``stopped_early=False``, ``cycles_completed=1``), or when it is ended
by :meth:`stop`, a new :meth:`play` or :meth:`close` while playing or paused
(``stopped_early=True``, the whole passes completed so far).  Callbacks run outside the
player's lock: from the playback thread for a natural end, from the caller's thread
otherwise.  All public methods are thread-safe.
"""

from __future__ import annotations

import contextvars
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "IDLE",
    "PLAYING",
    "PAUSED",
    "FINISHED",
    "STATES",
    "Frame",
    "JointSamples",
    "AnkleSamples",
    "Player",
    "PlaybackStateError",
    "MIN_RATE_HZ",
    "DEFAULT_RATE_HZ",
    "MAX_SPEED",
]

log = logging.getLogger("rehab_console.playback")

IDLE, PLAYING, PAUSED, FINISHED = "idle", "playing", "paused", "finished"
STATES = (IDLE, PLAYING, PAUSED, FINISHED)
MIN_RATE_HZ = 30.0
DEFAULT_RATE_HZ = 60.0
MAX_RATE_HZ = 240.0
MAX_SPEED = 10.0
MIN_SLEEP_S = 0.001


class PlaybackStateError(RuntimeError):
    """A control that the current state does not allow (pause while idle, ...)."""

    def __init__(self, action: str, state: str, allowed: str):
        self.action = action
        self.state = state
        self.allowed = allowed
        super().__init__(f"cannot {action} while {state}; {action} is allowed when {allowed}")


def _vector(name: str, value: Any, n: int | None) -> np.ndarray:
    a = np.array(value, dtype=float, copy=True).reshape(-1)
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name} has {a.shape[0]} samples, t_s has {n}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    a.flags.writeable = False
    return a


def _time_base(t_s: Any) -> np.ndarray:
    """Sample times as a read-only array from 0: at least two, strictly increasing."""
    t = _vector("t_s", t_s, None)
    if t.shape[0] < 2:
        raise ValueError("playback needs at least two samples")
    if not np.all(np.diff(t) > 0):
        raise ValueError("t_s must increase strictly")
    t = t - t[0]
    t.flags.writeable = False
    return t


@dataclass(frozen=True, eq=False)
class JointSamples:
    """Joint angles sampled in time (SI), ready to play.

    ``t_s`` is shifted to start at 0 and must increase strictly; ``ankle_rad`` defaults
    to zeros; ``points_m`` (N, 2), the sagittal target points, defaults to ``None``
    (the scene then places the target marker at the forward kinematics of the angles).
    """

    t_s: np.ndarray
    hip_rad: np.ndarray
    knee_rad: np.ndarray
    ankle_rad: np.ndarray | None = None
    points_m: np.ndarray | None = None

    def __post_init__(self):
        t = _time_base(self.t_s)
        n = t.shape[0]
        s = object.__setattr__
        s(self, "t_s", t)
        s(self, "hip_rad", _vector("hip_rad", self.hip_rad, n))
        s(self, "knee_rad", _vector("knee_rad", self.knee_rad, n))
        s(self, "ankle_rad", np.zeros(n) if self.ankle_rad is None
          else _vector("ankle_rad", self.ankle_rad, n))
        if self.points_m is not None:
            p = np.array(self.points_m, dtype=float, copy=True)
            if p.shape != (n, 2) or not np.all(np.isfinite(p)):
                raise ValueError(f"points_m must be finite, shape ({n}, 2)")
            p.flags.writeable = False
            s(self, "points_m", p)

    @classmethod
    def coerce(cls, obj: Any) -> JointSamples:
        """A :class:`JointSamples` from itself, a mapping with ``t_s``, ``hip_rad``,
        ``knee_rad`` (optional ``ankle_rad``, ``points_m``), or a tuple
        ``(t_s, hip_rad, knee_rad[, ankle_rad])``."""
        if isinstance(obj, cls):
            return obj
        if isinstance(obj, Mapping):
            return cls(obj["t_s"], obj["hip_rad"], obj["knee_rad"], obj.get("ankle_rad"),
                       obj.get("points_m"))
        if isinstance(obj, (tuple, list)) and len(obj) in (3, 4):
            return cls(*obj)
        raise TypeError("samples: a JointSamples, a mapping with t_s/hip_rad/knee_rad, or a "
                        "tuple (t_s, hip_rad, knee_rad[, ankle_rad])")

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])

    def at(self, t_s: float) -> tuple[float, float, float, tuple[float, float] | None]:
        """``(hip, knee, ankle, point or None)`` at ``t_s`` (clamped), linear between
        samples."""
        i, u = _bracket(self.t_s, t_s)

        def lerp(a: np.ndarray) -> float:
            return float(a[i] + (a[i + 1] - a[i]) * u)

        point = None
        if self.points_m is not None:
            p0, p1 = self.points_m[i], self.points_m[i + 1]
            point = (float(p0[0] + (p1[0] - p0[0]) * u), float(p0[1] + (p1[1] - p0[1]) * u))
        return lerp(self.hip_rad), lerp(self.knee_rad), lerp(self.ankle_rad), point


@dataclass(frozen=True, eq=False)
class AnkleSamples:
    """Foot-plate orientations of the ankle trainer sampled in time (radians, seconds).

    ``psi_rad`` inversion/eversion, ``theta_rad`` plantar/dorsiflexion (seed 003's
    ``R = Rx(psi) Ry(theta)``); ``t_s`` shifted to start at 0, strictly increasing.
    :meth:`at` gives the player's channel tuple ``(psi, theta, 0, None)`` (the frame's
    ``hip_rad``/``knee_rad`` fields then carry psi/theta); scenes should read
    :meth:`pose_at` on ``frame.samples`` instead.
    """

    t_s: np.ndarray
    psi_rad: np.ndarray
    theta_rad: np.ndarray

    def __post_init__(self):
        t = _time_base(self.t_s)
        n = t.shape[0]
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "psi_rad", _vector("psi_rad", self.psi_rad, n))
        object.__setattr__(self, "theta_rad", _vector("theta_rad", self.theta_rad, n))

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])

    def pose_at(self, t_s: float) -> tuple[float, float]:
        """``(psi, theta)`` at ``t_s`` (clamped), linear between samples."""
        i, u = _bracket(self.t_s, t_s)
        return (float(self.psi_rad[i] + (self.psi_rad[i + 1] - self.psi_rad[i]) * u),
                float(self.theta_rad[i] + (self.theta_rad[i + 1] - self.theta_rad[i]) * u))

    def at(self, t_s: float) -> tuple[float, float, float, None]:
        psi, theta = self.pose_at(t_s)
        return psi, theta, 0.0, None


def _bracket(t: np.ndarray, t_s: float) -> tuple[int, float]:
    """The interval ``i`` holding ``t_s`` (clamped to the samples) and the fraction in it."""
    x = min(max(float(t_s), 0.0), float(t[-1]))
    i = int(np.searchsorted(t, x, side="right")) - 1
    i = min(max(i, 0), len(t) - 2)
    return i, (x - t[i]) / (t[i + 1] - t[i])


@dataclass(frozen=True)
class Frame:
    """One tick: the playback time and the interpolated pose there."""

    t_s: float
    hip_rad: float
    knee_rad: float
    ankle_rad: float
    point_m: tuple[float, float] | None
    samples: JointSamples | AnkleSamples
    index: int


FrameCallback = Callable[[Frame], None]
FinishCallback = Callable[[int, bool], None]


def _speed(speed: Any) -> float:
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) or not math.isfinite(speed) \
            or not 0 < speed <= MAX_SPEED:
        raise ValueError(f"speed must be a number in (0, {MAX_SPEED:g}], got {speed!r}")
    return float(speed)


class Player:
    """The playback state machine and its paced thread (see the module docstring).

    Args:
        on_frame: called with each :class:`Frame` from the playback thread.
        on_finish: ``(cycles_completed, stopped_early)``, once per run; more listeners
            with :meth:`add_finish_listener`.
        rate_hz: tick rate while playing, ``30 <= rate_hz <= 240`` (default 60).
        clock: the monotonic clock (seconds); injectable for tests.
    """

    def __init__(self, on_frame: FrameCallback | None = None, *,
                 on_finish: FinishCallback | None = None, rate_hz: float = DEFAULT_RATE_HZ,
                 clock: Callable[[], float] = time.monotonic):
        if not MIN_RATE_HZ <= float(rate_hz) <= MAX_RATE_HZ:
            raise ValueError(f"rate_hz must be in {MIN_RATE_HZ:g}..{MAX_RATE_HZ:g}, got {rate_hz}")
        self.rate_hz = float(rate_hz)
        self._period = 1.0 / self.rate_hz
        self._clock = clock
        self._on_frame = on_frame
        self._finish_listeners: list[FinishCallback] = [on_finish] if on_finish else []
        self._cond = threading.Condition(threading.RLock())
        self._state = IDLE
        self._samples: JointSamples | AnkleSamples | None = None
        self._speed = 1.0
        self._loop = False
        self._anchor_media = 0.0     # playback time at _anchor_wall
        self._anchor_wall = 0.0
        self._cycles = 0
        self._pending_frame = False  # emit one frame although not playing (seek, finish)
        self._run_id = 0
        self._frames = 0
        self._closed = False
        self._thread: threading.Thread | None = None
        self._context: contextvars.Context | None = None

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

    @property
    def samples(self) -> JointSamples | AnkleSamples | None:
        return self._samples

    @property
    def frames_emitted(self) -> int:
        return self._frames

    # -- controls ------------------------------------------------------------------------
    def play(self, samples: Any, speed: float = 1.0, loop: bool = False) -> dict:
        """Start ``samples`` from t = 0 (replacing any current run): a
        :class:`JointSamples` (or what :meth:`JointSamples.coerce` takes) or an
        :class:`AnkleSamples`."""
        js = samples if isinstance(samples, AnkleSamples) else JointSamples.coerce(samples)
        sp = _speed(speed)
        context = contextvars.copy_context()  # the caller's (its app's device folder, ...)
        with self._cond:
            self._check_open()
            ended = self._end_run_locked()
            self._context = context
            self._samples = js
            self._speed = sp
            self._loop = bool(loop)
            self._cycles = 0
            self._run_id += 1
            self._anchor(0.0)
            self._state = PLAYING
            self._pending_frame = True
            self._ensure_thread()
            self._cond.notify_all()
            st = self._state_locked()
        self._fire(ended)
        return st

    def pause(self) -> dict:
        with self._cond:
            if self._state == PLAYING:
                self._anchor(self._media_time())
                self._state = PAUSED
                self._cond.notify_all()
            elif self._state != PAUSED:
                raise PlaybackStateError("pause", self._state, "playing or paused")
            return self._state_locked()

    def resume(self) -> dict:
        with self._cond:
            if self._state == PAUSED:
                self._anchor(self._anchor_media)
                self._state = PLAYING
                self._cond.notify_all()
            elif self._state != PLAYING:
                raise PlaybackStateError("resume", self._state, "paused or playing")
            return self._state_locked()

    def seek(self, t_s: float) -> dict:
        """Jump to ``t_s`` (0..duration_s, else ValueError)."""
        with self._cond:
            if self._state == IDLE or self._samples is None:
                raise PlaybackStateError("seek", self._state, "playing, paused or finished")
            d = self._samples.duration_s
            t = float(t_s)
            if not (math.isfinite(t) and 0.0 <= t <= d):
                raise ValueError(f"t_s must be in 0..{d:g} s, got {t_s!r}")
            self._anchor(t)
            if self._state == FINISHED:
                self._state = PAUSED
            self._pending_frame = True
            self._cond.notify_all()
            return self._state_locked()

    def set_speed(self, speed: float) -> dict:
        sp = _speed(speed)
        with self._cond:
            if self._state == PLAYING:
                self._anchor(self._media_time())
            self._speed = sp
            return self._state_locked()

    def stop(self) -> dict:
        with self._cond:
            ended = self._end_run_locked()
            self._state = IDLE
            self._samples = None
            self._anchor(0.0)
            self._cond.notify_all()
            st = self._state_locked()
        self._fire(ended)
        return st

    def state(self) -> dict:
        """``{state, t_s, duration_s, speed, loop, cycles_completed, rate_hz}``."""
        with self._cond:
            return self._state_locked()

    def reopen(self) -> None:
        """Make a closed player usable again (an app whose lifespan starts again)."""
        with self._cond:
            self._closed = False

    def close(self, timeout_s: float = 2.0) -> None:
        """Stop and end the thread (the player refuses to play until :meth:`reopen`)."""
        with self._cond:
            ended = self._end_run_locked()
            self._state = IDLE
            self._closed = True
            self._cond.notify_all()
            thread = self._thread
        self._fire(ended)
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout_s)

    def wait_for_state(self, state: str, timeout_s: float = 5.0) -> bool:
        """Block until the player is in ``state`` (True) or the timeout passes (False)."""
        deadline = self._clock() + timeout_s
        with self._cond:
            while self._state != state:
                left = deadline - self._clock()
                if left <= 0:
                    return False
                self._cond.wait(min(left, 0.05))
            return True

    # -- internals -------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("the player is closed")

    def _anchor(self, media_t: float) -> None:
        self._anchor_media = float(media_t)
        self._anchor_wall = self._clock()

    def _media_time(self) -> float:
        if self._state == PLAYING:
            return self._anchor_media + (self._clock() - self._anchor_wall) * self._speed
        return self._anchor_media

    def _state_locked(self) -> dict:
        d = self._samples.duration_s if self._samples is not None else 0.0
        t = min(self._media_time(), d) if self._samples is not None else 0.0
        if self._state == PLAYING and self._loop and d > 0:
            t = math.fmod(self._media_time(), d)
        return {"state": self._state, "t_s": t, "duration_s": d, "speed": self._speed,
                "loop": self._loop, "cycles_completed": self._cycles, "rate_hz": self.rate_hz}

    def _end_run_locked(self) -> tuple[list[FinishCallback], int, bool] | None:
        """The finish call owed for a run ended early (playing or paused), else None."""
        if self._state in (PLAYING, PAUSED):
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

    def _ensure_thread(self) -> None:
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._run, name="rehab-playback", daemon=True)
            self._thread.start()

    def _tick_locked(self) -> tuple[Frame | None, tuple | None]:
        """Advance the clock: the frame to emit now and a finish call owed, if any."""
        js = self._samples
        if js is None:
            return None, None
        d = js.duration_s
        t = self._media_time()
        ended = None
        if self._state == PLAYING and t >= d:
            if self._loop:
                n = int(t // d)
                self._cycles += n
                t -= n * d
                # re-anchor at the wrapped time so the clock never grows without bound
                self._anchor_media = t
                self._anchor_wall = self._clock()
            else:
                t = d
                self._cycles += 1
                self._state = FINISHED
                self._anchor_media = d
                ended = (list(self._finish_listeners), self._cycles, False)
                self._cond.notify_all()
        hip, knee, ankle, point = js.at(t)
        self._frames += 1
        return Frame(t, hip, knee, ankle, point, js, self._frames), ended

    def _run(self) -> None:
        period = self._period
        next_tick = self._clock()
        while True:
            with self._cond:
                while not self._closed and self._state != PLAYING and not self._pending_frame:
                    self._cond.wait()
                    next_tick = self._clock()
                if self._closed:
                    return
                self._pending_frame = False
                frame, ended = self._tick_locked()
                playing = self._state == PLAYING
                context = self._context
            callback = self._on_frame
            if frame is not None and callback is not None:
                try:
                    if context is not None:  # frames run in the context of the play() call
                        context.run(callback, frame)
                    else:
                        callback(frame)
                except Exception:
                    log.exception("playback on_frame callback failed")
            if ended is not None:
                self._fire(ended)
            if not playing:
                continue
            # pacing: absolute deadlines on the monotonic clock; never unpaced
            next_tick += period
            now = self._clock()
            if next_tick < now - period:
                next_tick = now  # fell behind by more than a frame: reset, do not burst
            delay = max(next_tick - now, MIN_SLEEP_S)
            with self._cond:
                if self._closed:
                    return
                if self._state == PLAYING and not self._pending_frame:
                    self._cond.wait(delay)
