"""A patient's stored plans around the validator: the leg of a stored profile, validating
and keeping a plan with its result, and the REST payloads of patients and plans."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from robot import Leg

from ..deps import to_leg
from ..schemas import LegIn, LimitsIn
from ..store import PatientRecord, PlanRecord, Store
from .validation import limits_of, report_payload, validate_trajectory

__all__ = ["patient_payload", "plan_payload", "profile_leg", "save_plan", "plan_check",
           "plan_limits"]


def patient_payload(p: PatientRecord) -> dict[str, Any]:
    return p.to_dict()


def plan_payload(plan: PlanRecord) -> dict[str, Any]:
    return plan.to_dict()


def profile_leg(profile: Mapping[str, Any]) -> Leg:
    """The robot leg of a stored profile ``{"leg", "device"}`` (what a plan validates on)."""
    return to_leg(LegIn.model_validate(profile["leg"]), profile["device"])


def plan_limits(limits: Mapping[str, Any] | None) -> LimitsIn | None:
    """A stored plan's limits (REST units) as the request model they came from."""
    return LimitsIn.model_validate(limits) if limits else None


def plan_check(traj, limits: LimitsIn | None, ankle=None) -> Callable[[Leg], dict]:
    """``leg -> the validation payload`` (without samples) of a plan's trajectory."""
    def run(leg: Leg) -> dict:
        rep = validate_trajectory(leg, traj, limits_of(leg, limits), ankle=ankle)
        return report_payload(rep, traj.total_duration_s, include_samples=False)
    return run


def save_plan(store: Store, patient_id: int, *, name: str, trajectory: Mapping[str, Any],
              limits: Mapping[str, Any] | None,
              validate: Callable[[Leg], Mapping[str, Any]], audit=None) -> dict[str, Any]:
    """Validate a plan against the patient's stored profile and store it with the result.

    ``validate(leg)`` runs the validator and returns its answer (a mapping with
    ``valid``; without the samples, which are large and recomputed on demand).  404
    for an unknown patient; the plan is stored stale if the patient changed meanwhile.
    """
    profile = store.patient_profile(patient_id)
    report = validate(profile_leg(profile))
    plan = store.add_plan(patient_id, name, trajectory, limits, bool(report["valid"]), report, profile,
                          audit=audit)
    return plan_payload(plan)
