"""Running a validated trajectory on a device link, and the unpaced prediction.

:func:`prepare` is the one door from a planner trajectory to a device: it validates the
trajectory over continuous time (:func:`robot.validation.validate_motion`;
:class:`NotValidError` with the report when it fails), makes the
:class:`~robot.links.trajectory.JointTrajectory` (points at 100 Hz, quintic between them)
with the trajectory's repetition ends.

:func:`simulate` runs a prepared trajectory on a :class:`~robot.links.sim.SimLink` in
manual pacing with a :class:`~robot.links.guard.RuntimeGuard` attached: the same code
path a paced run takes, unpaced and deterministic.  It answers the
:class:`RunResult` (outcome, trace, summary) that ``POST /api/simulate`` reports.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from .errors import RehabError
from .leg import Leg
from .links.base import RunOutcome
from .links.guard import GuardConfig, RuntimeGuard
from .links.limits import joint_limits
from .links.sim import SimLink
from .links.trajectory import DEFAULT_POINT_HZ, JointTrajectory, make_joint_trajectory, repetition_ends
from .motion import TrajectoryMotion
from .sim import SimParams
from .tracking import Trace, TraceRecorder, TrackingSummary, summarize

__all__ = ["NotValidError", "prepare", "simulate", "RunResult"]


class NotValidError(RehabError):
    """The trajectory failed validation; ``report`` is the validator's report."""

    def __init__(self, report):
        self.report = report
        super().__init__("the trajectory is not valid: " + ", ".join(report.failed))


def prepare(leg: Leg, trajectory, *, limits=None,
            point_hz: float = DEFAULT_POINT_HZ) -> JointTrajectory:
    """Validate ``trajectory`` (a planner trajectory) on ``leg`` at every instant and make
    its joint trajectory.  Raises :class:`NotValidError` when the validator refuses it."""
    from .validation import validate_motion

    report = validate_motion(leg, trajectory, limits=limits, sample_hz=1.0)
    if not report.valid:
        raise NotValidError(report)
    return make_joint_trajectory(TrajectoryMotion(leg, trajectory), rate_hz=point_hz,
                                 repetition_ends_s=repetition_ends(trajectory))


@dataclass(frozen=True, eq=False)
class RunResult:
    outcome: RunOutcome
    trace: Trace
    summary: TrackingSummary


def simulate(leg: Leg, joint_trajectory: JointTrajectory, *, params: SimParams | None = None,
             limits=None, guard: GuardConfig | None = None, max_extra_s: float = 60.0,
             chunk_ticks: int | None = None) -> RunResult:
    """Run ``joint_trajectory`` (from :func:`prepare`) on the simulated orthosis, unpaced,
    from rest at its first point, with the runtime guard; ``limits`` are the
    validation limits (:func:`robot.validation.make_limits`; the device's when None).
    ``chunk_ticks``: ticks per compiled call (:class:`SimLink`; 1 is the per-step
    reference path, bit for bit the same results)."""
    link = SimLink(leg, params=params, limits=joint_limits(leg, limits), pacing="manual",
                   initial_q=joint_trajectory.start_rad, chunk_ticks=chunk_ticks)
    link.connect()
    link.attach_guard(RuntimeGuard(link.limits, guard))
    rec = TraceRecorder(leg)
    link.add_sink(rec)
    rid = link.execute(joint_trajectory)
    out = link.run_until_ended(rid, max_s=joint_trajectory.duration_s + max_extra_s)
    if out is None:  # pragma: no cover - a run always ends within its duration + a stop
        raise RuntimeError("the simulated run did not end")
    trace = rec.trace()
    return RunResult(out, trace, summarize(trace, out))


_WARM = False
_WARM_LOCK = threading.Lock()


def warm_up() -> None:
    """Compile (or load from numba's cache) what a run on the simulated orthosis uses
    beyond the validator (the simulator's tick loop, the joint trajectory's evaluation,
    the dynamics), so that the first run of a new process does not wait for the
    compiler inside its request.  Safe to call from a background thread; once per
    process (later calls return at once)."""
    global _WARM
    with _WARM_LOCK:
        if _WARM:
            return
        _WARM = True
    from .leg import make_leg
    from .plans.trajectory import CircleTrajectory
    from .validation import warm_up as warm_validator

    warm_validator()
    leg = make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                   knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10))
    jt = prepare(leg, CircleTrajectory(center_m=(0.5, 0.0), radius_m=0.02, period_s=2.0))
    simulate(leg, jt, max_extra_s=5.0)
    # a run whose device rests away from the start validates a move there first (its
    # arrays are read-only: a kernel signature of its own)
    from .links.move import MinimumJerkMove, move_to_start
    from .validation import validate_motion

    away = jt.start_rad + np.radians([5.0, 5.0, 0.0])
    move = move_to_start(away, jt.start_rad, joint_limits(leg, None))
    validate_motion(leg, MinimumJerkMove(away, jt.start_rad, move.duration_s), sample_hz=1.0)
