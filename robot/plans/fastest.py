"""The fastest safe timing of a trajectory: the shortest period or duration that passes.

The path is kept and time is scaled: the trajectory *value* is played ``s`` times faster
(:func:`robot.plans.trajectory.time_scaled`: every time of the motion, ramps included,
divided by ``s``), so joint speeds scale by ``s`` and accelerations by ``s^2`` while the
geometry, and so the workspace check, stays as it is.  Each candidate is validated over
continuous time (:func:`robot.validation.validate_motion`), so the answer is valid at
every instant, whatever sample rate is asked for.  Torques tend to their gravity part as
the motion slows, so validity is monotone in the period for every practical leg; the
search brackets the boundary by doubling or halving, never below
:data:`robot.bounds.MIN_TIME_S` (the shortest period or duration a request may give),
then bisects to 0.01 s, rounding up, and validates the answer once more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..bounds import MAX_FASTEST_CHECK_POINTS, MIN_TIME_S
from ..errors import InputError
from ..leg import Leg
from ..validation import Limits, Report, validate_motion
from .trajectory import time_scaled

__all__ = ["FastestResult", "fastest_safe", "time_field", "time_value"]

_RESOLUTION_S = 0.01


@dataclass(frozen=True)
class FastestResult:
    feasible: bool
    field: str
    value_s: float | None
    report: Report | None
    reason: str
    trajectory: object | None = None  # the rescaled trajectory value
    #: ``reason`` as a code and its parameters (SI seconds, check names), for a client
    #: to say it in its own language: "shortest" (field, value_s), "none_at" (field,
    #: value_s), "none_up_to" (field, max_s, failed: the checks still failing)
    reason_code: str = ""
    reason_params: dict | None = None


def time_field(kind: str) -> str:
    return {"circle": "period_s", "line": "duration_s", "freeform": "duration_s",
            "samples": "t_s"}[kind]


def time_value(traj) -> float:
    """The period (circle), duration (line, freeform) or time span (samples), s."""
    if traj.kind == "samples":
        return float(traj.total_duration_s)
    return float(traj.period_s if traj.kind == "circle" else traj.duration_s)


def fastest_safe(leg: Leg, trajectory, limits: Limits | None = None, *,
                 sample_hz: float = 100.0, max_value_s: float = 600.0,
                 min_value_s: float = MIN_TIME_S, ankle=None) -> FastestResult:
    """The shortest timing (>= ``min_value_s``) for which every error-severity check
    passes over continuous time.

    Args:
        trajectory: a trajectory value (SI).
        sample_hz: density of the returned report's samples only.
        max_value_s: give up above this period/duration.
        ankle: the trajectory's :class:`robot.ankle_profile.AnkleProfile` (None: the
            ankle held at 0).  Every candidate is validated with it, so its range, speed,
            acceleration and the moving foot's torques bound the answer: a foot_angle
            ankle follows the leg's rates, a flexion's ``A w`` and ``A w^2`` scale with
            the candidate's duration (``w = 2 pi n / T``) as the hip and knee's do.
    """
    base = trajectory
    n = base.check_segments().n_points  # the same for every time scaling
    if n > MAX_FASTEST_CHECK_POINTS:
        raise InputError("trajectory", n, f"at most {MAX_FASTEST_CHECK_POINTS} check points per "
                         "candidate of a fastest search",
                         f"this motion needs {n} check points per candidate and the search "
                         "validates some 20: fewer cycles, waypoints or samples")
    field = time_field(base.kind)
    v0 = time_value(base)

    def scaled(value: float):
        return time_scaled(base, v0 / value)

    def run(value: float, hz: float = 1.0, n: int | None = 2) -> tuple[bool, Report | None]:
        try:
            rep = validate_motion(leg, scaled(value), limits, sample_hz=hz, max_samples=n,
                                  ankle=ankle)
        except InputError:
            return False, None
        return rep.valid, rep

    lo_bound = float(min_value_s)
    ok, _ = run(v0)
    if ok:
        lo, hi = _bracket_down(run, v0, lo_bound)
    else:
        bracket, rep_hi = _bracket_up(run, v0, max_value_s)
        if bracket is None:
            return _none_up_to(field, max_value_s, rep_hi)
        lo, hi = bracket
    while hi - lo > _RESOLUTION_S and hi > lo_bound:
        mid = max(0.5 * (lo + hi), lo_bound)
        ok_mid, _ = run(mid)
        if ok_mid:
            hi = mid
        else:
            lo = mid
    value = max(lo_bound, math.ceil(hi / _RESOLUTION_S - 1e-9) * _RESOLUTION_S)
    ok_v, rep_v = run(value, sample_hz, None)
    if not ok_v:  # round-off at the boundary: take the bracket's safe end
        value = hi
        ok_v, rep_v = run(value, sample_hz, None)
    traj = scaled(value)
    return FastestResult(ok_v, field, value, rep_v,
                         f"shortest {field} that passes every check: {value:.2f} s" if ok_v else
                         f"no {field} passes at {value:.2f} s", traj,
                         reason_code="shortest" if ok_v else "none_at",
                         reason_params={"field": field, "value_s": float(value)})


def _bracket_down(run, v0: float, lo_bound: float) -> tuple[float, float]:
    """``(lo, hi)`` from a passing ``v0``: halve until a value fails or ``lo_bound`` is
    reached (``hi`` passes, ``lo`` fails or is ``lo_bound``)."""
    hi, lo = v0, v0 / 2
    while True:
        if lo <= lo_bound:
            ok_lo, _ = run(lo_bound)
            if ok_lo:
                hi = lo_bound
            lo = lo_bound
            break
        ok_lo, _ = run(lo)
        if not ok_lo:
            break
        hi, lo = lo, lo / 2
    return lo, hi


def _bracket_up(run, v0: float, max_value_s: float
                ) -> tuple[tuple[float, float] | None, Report | None]:
    """``((lo, hi), None)`` from a failing ``v0``: double until a value passes,
    ``max_value_s`` at most; ``(None, report)`` when even ``max_value_s`` fails (the
    report None: it could not be validated)."""
    lo, hi = v0, v0 * 2
    while True:
        if hi > max_value_s:
            ok_hi, rep_hi = run(max_value_s)
            if not ok_hi:
                return None, rep_hi
            hi = max_value_s
            break
        ok_hi, _ = run(hi)
        if ok_hi:
            break
        lo, hi = hi, hi * 2
    return (lo, hi), None


def _none_up_to(field: str, max_value_s: float, rep_hi: Report | None) -> FastestResult:
    """No timing up to ``max_value_s`` passes: ``rep_hi`` is its report (or None)."""
    failed = ", ".join(rep_hi.failed) if rep_hi else "the work bounds"
    return FastestResult(False, field, None, rep_hi,
                         f"no {field} up to {max_value_s:g} s passes: "
                         f"{failed} still fail(s) when moving slowly",
                         reason_code="none_up_to",
                         reason_params={"field": field, "max_s": float(max_value_s),
                                        "failed": list(rep_hi.failed) if rep_hi else []})
