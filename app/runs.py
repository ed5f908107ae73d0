"""The server's runs on a device link: one at a time, owned by the server.

A :class:`RunManager` (``app.state.runs``) starts a run from a prepared joint trajectory
(validated over continuous time by the route), on a new link of the requested kind
(:func:`robot.links.factory.make_link`; the simulated orthosis by default, placed at rest
at the trajectory's start), with the runtime guard attached.  Every run is a session of
the store (``kind`` "run"), with the patient when one is given; its trace is recorded by
a link sink and appended to the store every :data:`FLUSH_S` (robot.tracking's encoding),
so a server killed in the middle leaves the trace up to the last flush (the session is
marked ``interrupted`` at the next start).

The live channel (:mod:`app.live`) gets the source ``"run"`` (the state below, sent at
``state_hz`` while the run moves), an ``event`` at every transition (``started``,
``pausing``/``paused``, ``resumed``, ``stopping``, ``completed``, ``stopped``,
``faulted``), and ``samples`` messages: the planned and measured angles and end points
of every feedback sample (100 Hz), batched every :data:`SAMPLES_PERIOD_S`, at most
:data:`SAMPLES_BATCH_MAX` a message (older ones are dropped, counted in ``dropped``,
when the channel falls behind: the queues are bounded).

Run states (``GET /api/runs/current``): ``idle`` (no run since the start),
``ready``, ``running``, ``paused``, ``stopping``, then ``completed``, ``stopped``
(stop or emergency stop by the operator), ``faulted`` (the guard stopped it), or
``interrupted`` (the server was killed during the last run).  A run whose device is
away from the plan's start first moves there (validated; ``phase`` ``moving_to_start``,
state ``running`` so that every page's Stop stops it), then runs the plan (``phase``
``plan``).

The player and a run never move at once: :meth:`RunManager.gate` is held while either
starts, and each refuses while the other is active.
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from datetime import UTC, datetime
from typing import Any

import numpy as np

from robot.links.base import DeviceLink, Fault, FeedbackBlock
from robot.links.guard import GuardConfig, RuntimeGuard
from robot.links.trajectory import JointTrajectory
from robot.motion import JOINT_NAMES
from robot.tracking import Trace, TraceRecorder, TrackingSummary, summarize

__all__ = ["RunManager", "RunStartError", "fault_rest", "summary_rest", "FLUSH_S",
           "SAMPLES_PERIOD_S", "SAMPLES_BATCH_MAX", "ACTIVE_STATES"]

log = logging.getLogger("rehab_console.runs")

FLUSH_S = 1.0             # trace to the store this often during a run
SAMPLES_PERIOD_S = 0.02   # live samples batched this often (50 messages a second; the
#                           batching delay is most of a sample's p99 latency to a page:
#                           0.05 s gave p99 ~60 ms, bench/bench_runs.py measures both)
POSE_PERIOD_S = 1 / 30    # the 3D view's measured pose and planned ghost, this often
SAMPLES_BATCH_MAX = 200   # at most this many samples a message (2 s at 100 Hz)
_POLL_S = 0.01            # the monitor looks at the link this often
ACTIVE_STATES = ("ready", "running", "paused", "stopping")
_MOVING_STATES = ("running", "paused", "stopping")
_DEG_UNITS = {"rad": "deg", "rad/s": "deg/s", "rad/s^2": "deg/s^2"}


class RunStartError(Exception):
    """A run that cannot start now (409): ``reason`` in words, ``detail`` extra fields."""

    def __init__(self, reason: str, **detail: Any):
        self.reason = reason
        self.detail = detail
        super().__init__(reason)


def fault_rest(f: Fault | dict | None) -> dict | None:
    """A link fault in REST units: angles in degrees (``unit`` says which)."""
    if f is None:
        return None
    d = f.to_dict() if isinstance(f, Fault) else dict(f)
    unit = d.get("unit", "")
    if unit in _DEG_UNITS:
        for k in ("value", "limit"):
            if d.get(k) is not None:
                d[k] = math.degrees(d[k])
        d["unit"] = _DEG_UNITS[unit]
    return d


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def summary_rest(s: TrackingSummary, trace: Trace | None = None, *,
                 tolerance_rad: tuple[float, float, float] | None = None) -> dict:
    """A tracking summary in REST units: per joint ``max_abs_deg``, ``rms_deg``,
    ``max_at_s`` (and the guard's ``tolerance_deg`` with ``within_tolerance``: None when
    no sample of the plan was measured), the
    end-point errors in mm, the efforts' peaks (N m), how it ended."""
    tracking = {}
    for j, name in enumerate(JOINT_NAMES):
        e = s.joints[name]
        row = {"max_abs_deg": _finite(math.degrees(e.max_abs_rad)),
               "rms_deg": _finite(math.degrees(e.rms_rad)), "max_at_s": _finite(e.max_at_s)}
        if tolerance_rad is not None:
            tol = math.degrees(tolerance_rad[j])
            row["tolerance_deg"] = tol
            # no sample of the plan (a run that ended before it began): nothing to judge
            row["within_tolerance"] = None if row["max_abs_deg"] is None else bool(
                row["max_abs_deg"] <= tol)
        tracking[name] = row
    effort = {}
    if trace is not None and len(trace):
        for j, name in enumerate(JOINT_NAMES):
            a = trace.effort_nm[:, j]
            effort[name] = {"max_abs_nm": float(np.abs(a).max()),
                            "rms_nm": float(np.sqrt(np.mean(a * a)))}
    return {
        "tracking": tracking,
        "endpoint_error_mm": {"x_max_abs": _finite(s.endpoint_x_max_abs_m * 1e3),
                              "y_max_abs": _finite(s.endpoint_y_max_abs_m * 1e3),
                              "x_rms": _finite(s.endpoint_x_rms_m * 1e3),
                              "y_rms": _finite(s.endpoint_y_rms_m * 1e3)},
        "effort_nm": effort,
        "ended": s.ended, "emergency": s.emergency, "fault": fault_rest(s.fault),
        "samples": s.samples, "duration_s": s.duration_s,
        "repetitions_done": s.repetitions_done, "repetitions": s.repetitions,
    }


class _Recorder:
    """The run's link sink: the trace (flushed in pieces) and the samples owed to the
    live channel, under one short lock (the link calls it in its own thread)."""

    def __init__(self, leg):
        self._lock = threading.Lock()
        self._rec = TraceRecorder(leg)
        self._live: collections.deque[FeedbackBlock] = collections.deque(maxlen=256)
        self.live_dropped = 0
        self.last: FeedbackBlock | None = None
        #: False while the device moves to the plan's start: that motion is not the
        #: session's (no trace, no live samples; the 3D view still follows it)
        self.recording = True

    def __call__(self, block: FeedbackBlock) -> None:
        with self._lock:
            if not self.recording:
                if block.run_id is not None and len(block):
                    self.last = block
                return
            self._rec(block)
            if block.run_id is not None and len(block):
                if len(self._live) == self._live.maxlen:
                    self.live_dropped += len(self._live[0])
                self._live.append(block)
                self.last = block

    def flush(self) -> Trace:
        with self._lock:
            return self._rec.flush()

    def trace(self) -> Trace:
        with self._lock:
            return self._rec.trace()

    def t0(self) -> float | None:
        return self._rec.t0

    def take_live(self) -> list[FeedbackBlock]:
        with self._lock:
            out = list(self._live)
            self._live.clear()
            return out


class _Run:
    """One run: its link, session, recorder and monitor thread."""

    def __init__(self, manager: RunManager, *, link: DeviceLink, trajectory: JointTrajectory,
                 session_id: int | None, info: dict, leg, guard: GuardConfig):
        self.m = manager
        self.link = link
        self.traj = trajectory
        self.session_id = session_id
        self.id = session_id if session_id is not None else next(manager._ids)
        self.info = info
        self.leg = leg
        self.guard = guard
        self.rec = _Recorder(leg)
        self.state = "ready"
        self.outcome = None
        self.summary: dict | None = None
        self.run_id: int | None = None
        self.flushed_samples = 0
        self.live_sent = 0
        self.started_at = datetime.now(UTC)
        self.ended_at: datetime | None = None
        self.store_error: str | None = None
        self._done = threading.Event()
        self._thread: threading.Thread | None = None
        #: the validated move from where the device was to the plan's start (or None)
        self.move: JointTrajectory | None = None
        self.move_from_q: np.ndarray | None = None
        self.move_id: int | None = None
        self.in_move = False
        self.cancelled = False  # stop/estop asked: the plan is not started after the move
        self.phase_lock = threading.Lock()
        self._scene_ready = threading.Event()  # the 3D view has this run's leg and path

    # -- state -------------------------------------------------------------------------
    def snapshot(self) -> dict:
        st = self.link.status() if self.outcome is None else None
        t_s = st.motion_t_s if st is not None and st.motion_t_s is not None else (
            self.outcome.motion_t_s if self.outcome is not None else 0.0)
        move = None
        if self.move is not None:
            move = {"duration_s": self.move.duration_s, "active": self.in_move,
                    "t_s": float(t_s) if self.in_move else None,
                    "from_deg": [math.degrees(x) for x in self.move_from_q],
                    "to_deg": [math.degrees(x) for x in self.move.end_rad]}
        if self.in_move or (self.move is not None and self.run_id is None):
            t_s = 0.0  # the plan has not begun
        fault = None
        if self.outcome is not None and self.outcome.fault is not None:
            fault = fault_rest(self.outcome.fault)
        elif st is not None and st.fault is not None:
            fault = fault_rest(st.fault)
        last = self.rec.last
        pose = None
        if last is not None and len(last):
            q, pq = last.position_rad[-1], last.planned_position_rad[-1]
            pose = {"hip_deg": math.degrees(q[0]), "knee_deg": math.degrees(q[1]),
                    "ankle_deg": math.degrees(q[2]),
                    "planned": {"hip_deg": math.degrees(pq[0]), "knee_deg": math.degrees(pq[1]),
                                "ankle_deg": math.degrees(pq[2])}}
        link = {"kind": self.link.kind,
                "state": st.state if st is not None else self.link.status().state,
                "health": st.health if st is not None else None}
        return {"id": self.id, "state": self.state, "session_id": self.session_id,
                "moving": self.state in _MOVING_STATES, "move": move,
                "phase": "moving_to_start" if self.in_move else "plan",
                "t_s": float(t_s), "duration_s": self.traj.duration_s, "link": link,
                "fault": fault, "what": self.info, "pose": pose,
                "repetitions": len(self.traj.repetition_ends_s),
                "samples": {"recorded": len(self.rec._rec), "stored": self.flushed_samples,
                            "live_sent": self.live_sent, "live_dropped": self.rec.live_dropped},
                "summary": self.summary, "store_error": self.store_error,
                "started_at": self.started_at.isoformat(),
                "ended_at": None if self.ended_at is None else self.ended_at.isoformat()}

    def _set(self, state: str, event: str | None = None) -> None:
        if state == self.state and event is None:
            return
        self.state = state
        self.m._event(event or state, self.snapshot())

    # -- the monitor -------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._monitor, name=f"run-{self.id}", daemon=True)
        self._thread.start()

    def _scene(self):
        get = self.m.scene
        return get() if callable(get) else get

    def _show_start(self) -> None:
        """The 3D view shows this run's leg and its planned end-point path.  In its own
        thread (:meth:`_monitor` starts it): starting viser's scene may take a while,
        and the monitor's first flush and live samples must not wait for it."""
        scene = self._scene()
        if scene is None:
            self._scene_ready.set()
            return
        try:
            scene.set_leg(self.leg)
            q = self.traj.positions_rad
            h, k = q[:, 0], q[:, 0] + q[:, 1]
            scene.set_trajectory(np.stack([self.leg.thigh_m * np.cos(h) + self.leg.crus_m * np.cos(k),
                                           self.leg.thigh_m * np.sin(h) + self.leg.crus_m * np.sin(k)], -1))
            scene.start()  # as a playback does: the view is there when a page opens it
        except Exception:  # the 3D view never stops a run
            log.exception("run %s: 3D view not updated", self.id)
        finally:
            self._scene_ready.set()

    def _show_pose(self, *, ghost: bool = True) -> None:
        scene, b = self._scene(), self.rec.last
        if scene is None or b is None or not len(b) or not self._scene_ready.is_set():
            return  # (before the view has this run's leg, a pose would go to the old one)
        try:
            planned = b.planned_position_rad[-1] if ghost else None
            if planned is not None and not np.all(np.isfinite(planned[:2])):
                planned = None
            scene.show_run(b.position_rad[-1], planned)
        except Exception:
            log.exception("run %s: 3D view not updated", self.id)

    def _monitor(self) -> None:
        self._next = {"flush": time.monotonic() + FLUSH_S,
                      "samples": time.monotonic() + self.m.samples_period_s,
                      "pose": time.monotonic()}
        threading.Thread(target=self._show_start, name=f"run-{self.id}-scene",
                         daemon=True).start()
        try:
            if self.move_id is not None:
                out = self._follow(self.move_id)
                out = self._after_move(out)
                if out is not None:
                    self._end(out)
                    return
            self._end(self._follow(self.run_id))
        except Exception:  # pragma: no cover - never leave a run unowned
            log.exception("run %s monitor failed: holding", self.id)
            try:
                self.link.estop()
            finally:
                self.state = "faulted"
                self.m._event("faulted", self.snapshot())

    def _follow(self, rid: int):
        """Watch link run ``rid`` to its end (states, live samples, flushes, the 3D
        pose); its :class:`RunOutcome`."""
        nxt = self._next
        running = "running"
        while True:
            out = self.link.wait(rid, timeout=0)
            if out is not None:
                return out
            st = self.link.status().state
            mapped = {"running": running, "paused": "paused", "stopping": "stopping"}.get(st)
            if mapped is not None and mapped != self.state:
                self._set(mapped, {"paused": "paused", "stopping": "stopping",
                                   running: "resumed" if self.state == "paused" else running
                                   }[mapped])
            now = time.monotonic()
            if now >= nxt["samples"]:
                self._push_samples()
                nxt["samples"] = now + self.m.samples_period_s
            if now >= nxt["flush"]:
                self._flush()
                nxt["flush"] = now + FLUSH_S
            if now >= nxt["pose"]:
                self._show_pose()
                nxt["pose"] = now + POSE_PERIOD_S
            self._done.wait(_POLL_S)

    def _after_move(self, out):
        """The move to the start ended with ``out``: start the plan (None), or the
        outcome that ends the run (the move stopped or refused, a stop asked)."""
        from dataclasses import replace

        from robot.links.base import LinkError, TrajectoryRefused

        reps = len(self.traj.repetition_ends_s)
        plan_out = replace(out, motion_t_s=0.0, duration_s=self.traj.duration_s,
                           repetitions_done=0, repetitions=reps)
        with self.phase_lock:
            self.in_move = False
            if out.ended != "completed":
                return plan_out
            if self.cancelled:
                return replace(plan_out, ended="stopped")
            self.rec.recording = True
            try:
                self.run_id = self.link.execute(self.traj)
            except (TrajectoryRefused, LinkError) as e:
                f = getattr(e, "fault", None) or Fault("link", None, None, None, "",
                                                       float(out.ended_t_s), str(e))
                return replace(plan_out, ended="guard", fault=f)
        self._set("running", "at_start")  # the move ended at the start: the plan runs
        return None

    def _flush(self) -> None:
        piece = self.rec.flush()
        if not len(piece) and self.session_id is not None and self.outcome is None:
            try:  # no new samples (moving to the start, a stall): still alive
                self.m.store.heartbeat(self.session_id)
            except Exception as e:
                log.exception("run %s: heartbeat not stored", self.id)
                self.store_error = f"heartbeat not stored: {e}"
            return
        if not len(piece) or self.session_id is None:
            self.flushed_samples += len(piece) if self.session_id is None else 0
            return
        last_tau = float(piece.motion_t_s[-1])
        done = sum(1 for e in self.traj.repetition_ends_s if e <= last_tau + 1e-9)
        try:
            self.flushed_samples = self.m.store.append_trace(
                self.session_id, piece.encode(), len(piece), cycles_completed=done)
        except Exception as e:  # the run goes on; the page is told
            log.exception("run %s: trace not stored", self.id)
            self.store_error = f"trace not stored: {e}"

    def _push_samples(self) -> None:
        blocks = self.rec.take_live()
        if not blocks:
            return
        t0 = self.rec.t0() or 0.0
        cat = lambda k: np.concatenate([getattr(b, k) for b in blocks])  # noqa: E731
        t = cat("t_s") - t0
        q, pq = cat("position_rad"), cat("planned_position_rad")
        tau = cat("motion_t_s")
        if len(t) > SAMPLES_BATCH_MAX:  # fallen behind: the newest are what a page needs
            self.rec.live_dropped += len(t) - SAMPLES_BATCH_MAX
            t, q, pq, tau = (a[-SAMPLES_BATCH_MAX:] for a in (t, q, pq, tau))
        leg = self.leg

        def fk(a):
            h, k = a[:, 0], a[:, 0] + a[:, 1]
            return np.stack([leg.thigh_m * np.cos(h) + leg.crus_m * np.cos(k),
                             leg.thigh_m * np.sin(h) + leg.crus_m * np.sin(k)], axis=-1) * 1e3

        qd, pqd = np.degrees(q), np.degrees(pq)
        r = lambda a: np.round(a, 4).tolist()  # noqa: E731
        msg = {"type": "samples", "source": "run", "run_id": self.id, "n": int(len(t)),
               "t_s": r(t), "motion_t_s": r(np.nan_to_num(tau, nan=-1.0)),
               "hip_planned_deg": r(pqd[:, 0]), "hip_measured_deg": r(qd[:, 0]),
               "knee_planned_deg": r(pqd[:, 1]), "knee_measured_deg": r(qd[:, 1]),
               "ankle_planned_deg": r(pqd[:, 2]), "ankle_measured_deg": r(qd[:, 2]),
               "planned_mm": r(fk(pq)), "measured_mm": r(fk(q)),
               "sent_at": time.time()}
        self.live_sent += len(t)
        self.m.hub.publish(msg)

    def _end(self, out) -> None:
        self.outcome = out
        self._push_samples()
        self._scene_ready.wait(5.0)  # the last pose after the view's start, not before
        self._show_pose(ghost=False)  # the last measured pose stays, the ghost goes
        self._flush()
        trace = self.rec.trace()
        s = summarize(trace, out)
        self.summary = summary_rest(s, trace, tolerance_rad=self.guard.path_tolerance_rad)
        self.ended_at = datetime.now(UTC)
        if self.session_id is not None:
            try:
                self.m.store.finish_run(self.session_id, ended=out.ended, tracking=self.summary,
                                        fault=fault_rest(out.fault),
                                        cycles_completed=out.repetitions_done,
                                        ended_at=self.ended_at)
            except Exception as e:
                log.exception("run %s: session not closed", self.id)
                self.store_error = f"session not closed: {e}"
        if self.link.kind == "sim":  # the simulated device stays where the run left it
            q = self.link.measured_position_rad()
            if q is not None:
                self.m.sim_poses[self.leg.device.id] = q
        try:
            self.link.disconnect()
        except Exception:  # pragma: no cover
            log.exception("run %s: link did not disconnect", self.id)
        state = {"completed": "completed", "stopped": "stopped", "guard": "faulted"}[out.ended]
        self._set(state, state)
        self._done.set()

    def wait(self, timeout: float | None = None) -> bool:
        return self._done.wait(timeout)


class RunManager:
    """The app's runs (module docstring).  ``store`` may be None (no session is kept)."""

    def __init__(self, hub, store=None, scene=None, *, keep_sim_pose: bool = False,
                 samples_period_s: float = SAMPLES_PERIOD_S):
        """``scene``: the 3D view (an :class:`app.viewer.leg.OrthosisScene`, or a callable
        answering it or None) that shows a run's measured pose and its planned ghost.
        ``keep_sim_pose``: the simulated orthosis of a device starts a run where the last
        run on it left it (then the run moves to the plan's start first, as a real robot
        does); False: at the plan's start.  ``samples_period_s``: how often the live
        samples are batched to the pages."""
        import itertools

        self.keep_sim_pose = keep_sim_pose
        self.samples_period_s = float(samples_period_s)
        #: this console's id, kept with each run's session (``link.console_id``): at
        #: start-up only this console's (or stale) running sessions are closed
        self.console_id: str | None = None
        self.sim_poses: dict[str, np.ndarray] = {}
        self.hub = hub
        self.store = store
        self.scene = scene
        self.gate = threading.RLock()
        self._lock = threading.Lock()
        self._run: _Run | None = None
        self._ids = itertools.count(1)
        self.interrupted: dict | None = None  # the last run a killed server left
        hub.add_source("run", self.snapshot)

    # -- reading -----------------------------------------------------------------------
    @property
    def current(self) -> _Run | None:
        return self._run

    def active(self) -> bool:
        r = self._run
        return r is not None and r.outcome is None

    def snapshot(self) -> dict:
        r = self._run
        if r is not None:
            return r.snapshot()
        if self.interrupted is not None:
            return {**self.interrupted, "moving": False}
        return {"id": None, "state": "idle", "moving": False, "session_id": None, "t_s": 0.0,
                "duration_s": None, "link": None, "fault": None}

    def _event(self, event: str, state: dict) -> None:
        self.hub.event("run", event, state=state)

    # -- starting ----------------------------------------------------------------------
    def start(self, *, leg, trajectory: JointTrajectory, link_spec: dict, limits,
              info: dict, session: dict | None, guard: GuardConfig | None = None,
              players=(), validation_limits=None) -> _Run:
        """Connect a link, pre-flight, open the session and execute.  Raises
        :class:`RunStartError` (409) when something else moves, the device is not
        ready or the link refuses the trajectory.

        Pre-flight: when the device is away from the plan's start
        (:func:`robot.links.move.needs_move`), a move there is planned from the measured
        pose (:func:`robot.links.move.move_to_start`, minimum jerk at half the limits)
        and validated over continuous time like any motion
        (:func:`robot.validation.validate_motion` with ``validation_limits``, the
        request's); the run's ``phase`` is ``moving_to_start`` while it plays (its state
        ``running``, so every page's Stop stops it; an ``at_start`` event when it ends),
        then ``plan``.  A move that is not valid is a 409 with its failed checks."""
        from robot.links.base import LinkError, TrajectoryRefused
        from robot.links.factory import make_link

        guard = guard or GuardConfig()
        self._refuse_if_active()
        sim_q = self._sim_start_q(leg, trajectory, link_spec, limits)
        link = make_link(link_spec, leg, limits=limits,
                         **({"initial_q": sim_q} if link_spec["kind"] == "sim" else {}))
        try:
            status = link.connect()
        except (LinkError, OSError, RuntimeError) as e:
            raise RunStartError(f"the device is not ready: {e}", link=link_spec["kind"],
                                code="device_not_ready") from None
        try:
            if status.state != "ready":
                why = f": {status.fault.reason}" if status.fault else ""
                raise RunStartError(f"the device is not ready (it is {status.state}{why})",
                                    link=link_spec["kind"], device_state=status.state,
                                    code="device_not_ready")
            guard = self._link_guard(link, guard)
            link.attach_guard(RuntimeGuard(link.limits, guard))
            move, q_now = self._plan_move(link, leg, trajectory, validation_limits)
            with self.gate:
                for name, player in players:
                    ps = player.state()["state"]
                    if ps not in ("idle", "finished"):
                        raise RunStartError(f"the {name} playback is {ps}: stop it first",
                                            playback=name, playback_state=ps)
                self._refuse_if_active()
                sid = None
                if session is not None and self.store is not None:
                    if self.console_id is not None:
                        session = {**session, "link": {**(session.get("link") or {}),
                                                       "console_id": self.console_id}}
                    sid = self.store.start_run(**session).id
                run = _Run(self, link=link, trajectory=trajectory, session_id=sid, info=info,
                           leg=leg, guard=guard)
                link.add_sink(run.rec)
                try:
                    if move is not None:
                        run.move, run.move_from_q, run.in_move = move, q_now, True
                        run.rec.recording = False
                        run.move_id = link.execute(move)
                    else:
                        run.run_id = link.execute(trajectory)
                except (TrajectoryRefused, LinkError) as e:
                    if sid is not None:
                        self.store.finish_run(sid, ended="guard", tracking=None,
                                              fault=fault_rest(getattr(e, "fault", None)),
                                              cycles_completed=0)
                    raise RunStartError(f"the device refused the trajectory: {e}",
                                        fault=fault_rest(getattr(e, "fault", None))) from None
                self._run = run
                self.interrupted = None
                run.state = "running"
                run.start()
        except BaseException:
            if self._run is None or self._run.link is not link:
                try:
                    link.disconnect()
                except Exception:  # pragma: no cover
                    pass
            raise
        self._event("started", run.snapshot())
        return run

    def _refuse_if_active(self) -> None:
        """A :class:`RunStartError` when a run is on the device (see :meth:`start`)."""
        if self.active():
            raise RunStartError("another run is on the device: stop it first",
                                state=self._run.state, run_id=self._run.id)

    def _sim_start_q(self, leg, trajectory: JointTrajectory, link_spec: dict, limits):
        """Where a simulated device starts (see :meth:`start`): the plan's start, or with
        ``keep_sim_pose`` where the last run on it left it."""
        sim_q = trajectory.start_rad
        if link_spec["kind"] == "sim" and self.keep_sim_pose:
            last = self.sim_poses.get(leg.device.id)
            jl = limits
            if last is not None and (jl is None or jl.first_breach(
                    last[None, :], np.zeros((1, 3)), np.zeros((1, 3))) is None):
                sim_q = last  # (a pose outside this patient's range: a fresh device)
        return sim_q

    @staticmethod
    def _link_guard(link, guard: GuardConfig) -> GuardConfig:
        """The run's guard settings for this link (see :meth:`start`)."""
        st_link = getattr(link, "settings", None)
        if st_link is not None and getattr(st_link, "feedback_timeout_s", None):
            # a networked link: feedback freshness is the device file's (ros2 block)
            # value, which the link itself watches too; the two must agree
            from dataclasses import replace

            guard = replace(guard, stale_timeout_s=float(st_link.feedback_timeout_s))
        return guard

    @staticmethod
    def _plan_move(link, leg, trajectory: JointTrajectory, validation_limits):
        """``(move, q_now)``: the validated move from the measured pose to the plan's
        start, or ``(None, q_now)`` when the device is there already (see :meth:`start`)."""
        from robot.links.base import TrajectoryRefused
        from robot.links.move import MinimumJerkMove, move_to_start, needs_move
        from robot.validation import validate_motion

        q_now = link.measured_position_rad()
        if q_now is None or not needs_move(q_now, trajectory.start_rad):
            return None, q_now
        at = [round(math.degrees(x), 3) for x in q_now]
        try:
            move = move_to_start(q_now, trajectory.start_rad, link.limits)
        except TrajectoryRefused as e:
            raise RunStartError(f"the device is at {at} deg, away from the plan's start, and "
                                f"no move there keeps the limits: {e}", measured_deg=at,
                                fault=fault_rest(e.fault)) from None
        rep = validate_motion(leg, MinimumJerkMove(q_now, trajectory.start_rad, move.duration_s),
                              limits=validation_limits, sample_hz=1.0)
        if not rep.valid:
            raise RunStartError(f"the device is at {at} deg, away from the plan's start, and the "
                                "move there is not valid: " + ", ".join(rep.failed),
                                measured_deg=at, failed=list(rep.failed))
        return move, q_now

    # -- controls ----------------------------------------------------------------------
    def control(self, action: str) -> dict:
        """``pause``, ``resume``, ``stop`` or ``estop`` the current run; the state after.
        Raises :class:`RunStartError` (409) when the state does not allow it."""
        from robot.links.base import LinkError

        r = self._run
        if r is None or r.outcome is not None:
            if action in ("stop", "estop"):  # nothing moves: stopping is always fine
                return self.snapshot()
            raise RunStartError(f"{action} needs a run on the device (there is none now)",
                                state=self.snapshot()["state"])
        try:
            if action == "pause":
                r.link.pause()
                r._set("paused", "pausing")
            elif action == "resume":
                r.link.resume()
                r._set("running", "resumed")
            elif action == "stop":
                with r.phase_lock:
                    r.cancelled = True
                r.link.stop()
                if r.outcome is None and r.link.status().state == "stopping":
                    r._set("stopping", "stopping")
            elif action == "estop":
                with r.phase_lock:
                    r.cancelled = True
                r.link.estop()
            else:  # pragma: no cover - the routes name the actions
                raise ValueError(action)
        except LinkError as e:
            raise RunStartError(f"{action} refused: {e}", state=r.state) from None
        if action in ("stop", "estop"):
            r.wait(0.5)  # a hold or a short stop ends at once: answer the end
        return r.snapshot()

    def shutdown(self, timeout_s: float = 5.0) -> None:
        """Stop a run (controlled, then hold) when the server shuts down."""
        r = self._run
        if r is None or r.outcome is not None:
            return
        try:
            with r.phase_lock:
                r.cancelled = True  # a move to the start ending now does not start the plan
            r.link.stop()
            if not r.wait(timeout_s):
                r.link.estop()
                r.wait(2.0)
        except Exception:  # pragma: no cover
            log.exception("run %s: stop at shutdown", r.id)
