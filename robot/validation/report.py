"""The report family shared by the leg's validator and the ankle trainer's.

A :class:`Check` is one verdict over the whole motion (worst value, limit, a summary); a
:class:`Violation` one stretch of consecutive failing samples or instants, reported at
its worst (``index``/``t_s``), from ``start_index``/``start_s`` to ``end_index``/``end_s``,
with a ``code`` and its ``params`` in SI for the pages to say in their language.  A report
(:class:`Report` for the leg, :class:`robot.ankle.validation.AnkleReport` for the ankle
trainer) holds its checks and violations (:class:`Verdicts`) and its own sampled signals.

:class:`AnkleCheck` and :class:`AnkleViolation` are the same values with the ankle
trainer's names (``count``, ``first_index``, ``description``; ``worst_index``,
``end_t_s``) and its REST shape (``to_dict``).

:func:`runs` and :func:`worst_runs` find the stretches of a per-sample mask, for both.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .limits import Limits

__all__ = ["ANKLE_CHECKS", "CHECK_NAMES", "AnkleCheck", "AnkleViolation", "Check",
           "MAX_STRETCHES_PER_CHECK", "Report", "Verdicts", "Violation", "runs", "worst_runs"]

CHECK_NAMES = ("workspace", "joint_speed", "joint_acceleration", "actuator_stroke",
               "actuator_speed", "joint_torque", "singularity", "continuity")
#: the checks an ankle profile adds (:func:`validate_motion` with ``ankle``), listed after
#: the workspace; absent without a profile (the answers are then unchanged)
ANKLE_CHECKS = ("ankle_range", "ankle_speed", "ankle_acceleration")
#: the order of checks (and of violations at one instant) in a leg report
ORDER = {name: i for i, name in enumerate(CHECK_NAMES[:1] + ANKLE_CHECKS + CHECK_NAMES[1:])}
MAX_STRETCHES_PER_CHECK = 10


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    severity: Literal["error", "warning"]
    worst: float | None
    limit: float | None
    unit: str
    first_violation_s: float | None
    joint: str | None
    summary: str
    assumed: bool = False
    applicable: bool = True

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "ok": self.ok, "severity": self.severity,
                "worst": self.worst, "limit": self.limit, "unit": self.unit,
                "first_violation_s": self.first_violation_s, "joint": self.joint,
                "summary": self.summary, "assumed": self.assumed,
                "applicable": self.applicable}


@dataclass(frozen=True)
class AnkleCheck(Check):
    """A check of the ankle trainer: an error-severity :class:`Check` that also counts its
    failing samples (``count``) and names the first (``first_index``); ``description`` is
    its summary.  ``worst`` is the worst value met (deg beyond the ROM, r beyond the
    reachable interval in units of a1, or the lowest k), ``limit`` the bound it is
    compared with."""

    count: int = 0
    first_index: int | None = None

    @classmethod
    def of(cls, name: str, ok: bool, worst: float | None, limit: float | None, unit: str,
           count: int, first_index: int | None, first_violation_s: float | None,
           description: str) -> AnkleCheck:
        return cls(name, ok, "error", worst, limit, unit, first_violation_s, None, description,
                   count=count, first_index=first_index)

    @property
    def description(self) -> str:
        return self.summary

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "ok": self.ok, "worst": self.worst, "limit": self.limit,
                "unit": self.unit, "count": self.count, "first_index": self.first_index,
                "first_violation_s": self.first_violation_s, "description": self.description}


@dataclass(frozen=True)
class Violation:
    """One stretch of consecutive violating samples, reported at its worst sample."""

    check: str
    t_s: float
    index: int
    start_s: float
    end_s: float
    start_index: int
    end_index: int
    value: float | None  # None: it could not be computed there (the leg cannot reach)
    limit: float | None
    unit: str
    joint: str | None
    message: str
    #: what is wrong, as a code (``above_max``, ``speed_over``, ...; "" when not given) and
    #: its numbers in SI (``angle_rad``, ``limit_rad_s``, ``by_m`` ...): the web layer
    #: writes them in its units and the pages say them in their language
    code: str = ""
    params: Mapping[str, Any] = field(default_factory=dict, compare=False)

    @property
    def count(self) -> int:
        """How many returned samples the stretch spans."""
        return self.end_index - self.start_index + 1

    def to_dict(self) -> dict[str, Any]:
        return {"check": self.check, "t_s": self.t_s, "index": self.index,
                "start_s": self.start_s, "end_s": self.end_s,
                "start_index": self.start_index, "end_index": self.end_index,
                "value": self.value, "limit": self.limit, "unit": self.unit,
                "joint": self.joint, "message": self.message}


@dataclass(frozen=True)
class AnkleViolation(Violation):
    """A violation of the ankle trainer: its stretch of samples ``start_index..end_index``
    (inclusive), ``start_s..end_s``, its worst at ``index`` (``worst_index``), ``t_s``; the
    unit is in ``params`` too.  ``code`` is the pages' catalogue key ``ankle.viol.<code>``
    (``rom``, ``ik``, ``ik_none``, ``k_min``, ``speed``, ``acceleration``, ``lift``,
    ``lift_speed``, ``lift_acceleration``, ``uncertified``) and ``params`` its numbers:
    ``t0``, ``t1``, ``t`` (the worst instant, s), ``theta_deg``, ``psi_deg``, ``r`` (units
    of a1) there, ``value``, ``limit``, ``unit`` and the check's own (``lo``, ``hi``,
    ``axis``, the ROM's bounds, ``r_mm`` ...)."""

    @classmethod
    def of(cls, check: str, index: int, end_index: int, worst_index: int, t_s: float,
           end_t_s: float, value: float | None, limit: float | None, message: str, code: str,
           params: Mapping[str, Any]) -> AnkleViolation:
        """The stretch ``index..end_index`` (``t_s..end_t_s``) at its worst sample
        ``worst_index``, whose instant is ``params["t"]``."""
        return cls(check, float(params["t"]), worst_index, t_s, end_t_s, index, end_index, value,
                   limit, str(params.get("unit", "")), None, message, code, params)

    #: the trainer's names: the worst sample, the stretch's last instant
    worst_index = property(lambda self: self.index)
    end_t_s = property(lambda self: self.end_s)

    def to_dict(self) -> dict[str, Any]:
        """The trainer's REST shape: ``index``/``t_s`` are the stretch's first sample."""
        return {"check": self.check, "index": self.start_index, "end_index": self.end_index,
                "count": self.count, "worst_index": self.index,
                "t_s": self.start_s, "end_t_s": self.end_s, "value": self.value,
                "limit": self.limit, "message": self.message, "code": self.code,
                "params": dict(self.params)}


class Verdicts:
    """What every report has: ``valid``, ``checks`` and ``violations``."""

    valid: bool
    checks: tuple[Check, ...]
    violations: tuple[Violation, ...]

    def check(self, name: str) -> Check:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def failed(self) -> list[str]:
        """The checks that fail (warnings do not)."""
        return [c.name for c in self.checks if not c.ok and c.severity == "error"]


@dataclass(frozen=True, eq=False)
class Report(Verdicts):
    """The validation of one trajectory. Arrays are SI, shape ``(N,)`` or ``(N, k)``."""

    valid: bool
    checks: tuple[Check, ...]
    violations: tuple[Violation, ...]
    t_s: np.ndarray
    p_m: np.ndarray
    hip_rad: np.ndarray
    knee_rad: np.ndarray
    hip_rate: np.ndarray
    knee_rate: np.ndarray
    hip_acc: np.ndarray
    knee_acc: np.ndarray
    torque_nm: np.ndarray           # (N, 3): hip, knee, ankle
    bad: Mapping[str, np.ndarray]   # check -> (N,) bool
    actuators: Mapping[str, np.ndarray]  # hip_screw_m, knee_screw_m, knee_d2_m, ... (ESCM)
    limits: Limits
    #: how the motion was checked (continuous time: points, spans, the bound); empty for
    #: a per-sample check of given samples
    checked: Mapping[str, Any] = field(default_factory=dict)
    #: with an ankle profile: ``ankle_rad``, ``ankle_rate``, ``ankle_acc`` (N,) at ``t_s``
    #: (and ``torque_nm`` then holds the torques of the moving ankle); else empty
    ankle: Mapping[str, np.ndarray] = field(default_factory=dict)


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges ``[a, b)`` of consecutive True values."""
    if not mask.any():
        return []
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def worst_runs(mask: np.ndarray, score: np.ndarray, most: int | None = None
               ) -> list[tuple[int, int, int]]:
    """``(first, last, worst)`` of each run of ``mask`` (at most ``most``; ``last``
    inclusive), the worst at the highest ``score`` (the first of equals)."""
    return [(a, b - 1, a + int(np.argmax(score[a:b]))) for a, b in runs(mask)[:most]]
