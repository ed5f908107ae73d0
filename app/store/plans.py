"""A patient's plans, with the validation and the profile each was validated against."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from .audit import AuditEvent, _audit
from .db import Database
from .errors import NotFoundError
from .patients import patient_row
from .profiles import make_profile, profile_hash
from .records import PlanRecord, _patient_hash, _plan_record
from .tables import Plan
from .values import _now, _plain


class PlanRepository(Database):
    """A patient's plans; ``stale`` computed against the patient's profile now."""

    def add_plan(self, patient_id: int, name: str, trajectory: Mapping[str, Any],
                 limits: Mapping[str, Any] | None, valid: bool,
                 validation: Mapping[str, Any] | None,
                 profile: Mapping[str, Any] | None = None, *,
                 audit: AuditEvent | None = None) -> PlanRecord:
        """Store a plan with its validation and the profile it was validated against.

        ``profile`` should be what :meth:`patient_profile` gave before validating; if
        the patient changed meanwhile, the plan is stored stale (never wrongly fresh).
        ``None``: the patient's profile now."""
        try:
            with self._writing() as s:
                p = patient_row(s, patient_id)
                snap = make_profile(p.leg, p.device) if profile is None else _plain(dict(profile))
                now = _now()
                plan = Plan(patient_id=p.id, name=name, trajectory=_plain(dict(trajectory)),
                            limits=_plain(limits), valid=bool(valid),
                            validation=_plain(validation), profile=snap,
                            profile_hash=profile_hash(snap), created_at=now, validated_at=now)
                s.add(plan)
                s.flush()
                _audit(s, audit, "plan.create", f"plan/{plan.id}", p.id,
                       {"name": name, "trajectory": plan.trajectory, "limits": plan.limits,
                        "valid": plan.valid})
                return _plan_record(plan, _patient_hash(p))
        except IntegrityError:   # the patient was deleted concurrently (PostgreSQL)
            raise NotFoundError("patient", patient_id) from None

    def list_plans(self, patient_id: int) -> list[PlanRecord]:
        with self._reading() as s:
            h = _patient_hash(patient_row(s, patient_id))
            q = select(Plan).where(Plan.patient_id == patient_id).order_by(Plan.id)
            return [_plan_record(pl, h) for pl in s.scalars(q)]

    def get_plan(self, plan_id: int, *, patient_id: int | None = None) -> PlanRecord:
        """A plan with ``stale`` computed now; ``patient_id`` checks whose it is."""
        with self._reading() as s:
            pl = plan_row(s, plan_id, patient_id)
            return _plan_record(pl, _patient_hash(patient_row(s, pl.patient_id)))

    def revalidate_plan(self, plan_id: int, *, valid: bool, validation: Mapping[str, Any] | None,
                        profile: Mapping[str, Any], patient_id: int | None = None,
                        audit: AuditEvent | None = None) -> PlanRecord:
        """Record a new validation of a stored plan (clears ``stale`` if ``profile`` is
        the patient's current one)."""
        with self._writing() as s:
            pl = plan_row(s, plan_id, patient_id)
            snap = _plain(dict(profile))
            pl.valid, pl.validation = bool(valid), _plain(validation)
            pl.profile, pl.profile_hash, pl.validated_at = snap, profile_hash(snap), _now()
            s.flush()
            _audit(s, audit, "plan.revalidate", f"plan/{pl.id}", pl.patient_id, {"valid": pl.valid})
            return _plan_record(pl, _patient_hash(patient_row(s, pl.patient_id)))

    def delete_plan(self, plan_id: int, *, patient_id: int | None = None,
                    audit: AuditEvent | None = None) -> None:
        """Delete a plan; its sessions stay in the history (with ``plan_id`` null)."""
        with self._writing() as s:
            pl = plan_row(s, plan_id, patient_id)
            _audit(s, audit, "plan.delete", f"plan/{pl.id}", pl.patient_id, {"name": pl.name})
            s.delete(pl)


def plan_row(s: Session, plan_id: int, patient_id: int | None) -> Plan:
    pl = s.get(Plan, plan_id)
    if pl is None or (patient_id is not None and pl.patient_id != patient_id):
        raise NotFoundError("plan", plan_id)
    return pl
