"""A patient exported to a file (with plans, assessments and audit trail) and imported back."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from .audit import AuditEvent, _audit, audit_dict
from .db import Database
from .patients import _code_taken, patient_row
from .profiles import _leg
from .records import _assessment_record, _patient_hash, _patient_record, _plan_record
from .tables import Assessment, AuditRow, Patient, Plan
from .values import _now, _plain


class TransferRepository(Database):
    """One patient to a file and back (new ids, imported plans stale)."""

    def export_patient(self, patient_id: int) -> dict[str, Any]:
        """One patient with their plans as plain JSON data (times as ISO 8601 strings),
        in the format :meth:`import_patient` reads."""
        from ..store_schemas import EXPORT_FORMAT, EXPORT_FORMAT_VERSION

        with self._reading() as s:
            p = patient_row(s, patient_id)
            h = _patient_hash(p)
            plans = [_plan_record(pl, h) for pl in
                     s.scalars(select(Plan).where(Plan.patient_id == p.id).order_by(Plan.id))]
            assessments = [_assessment_record(a) for a in s.scalars(
                select(Assessment).where(Assessment.patient_id == p.id)
                .order_by(Assessment.date, Assessment.id))]
            trail = [audit_dict(r) for r in s.scalars(
                select(AuditRow).where(AuditRow.patient_id == p.id).order_by(AuditRow.id))]
            patient = _patient_record(p)
        return _plain({
            "format": EXPORT_FORMAT,
            "format_version": EXPORT_FORMAT_VERSION,
            "exported_at": _now(),
            "patient": patient.to_dict(),
            "plans": [pl.to_dict() for pl in plans],
            "assessments": [a.to_dict() for a in assessments],
            "audit": trail,
        })

    def import_patient(self, data: Mapping[str, Any], *,
                       on_conflict: Literal["error", "suffix"] = "error") -> int:
        """Import an exported patient with their plans as new records; the new patient id.

        Ids are remapped (the file's are ignored).  If the code is taken:
        ``on_conflict="error"`` raises ConflictError (field ``patient.code``);
        ``"suffix"`` appends ``-2``, ``-3``, ... (the first free one, within 64
        characters).  Imported plans keep their validation and profile for the record
        but are stale until revalidated here.  The leg is not checked against the device
        here: the route does that (:func:`app.deps.to_leg`)."""
        return self.import_patient_with_plans(data, on_conflict=on_conflict)[0]

    def import_patient_with_plans(self, data: Mapping[str, Any], *,
                                  on_conflict: Literal["error", "suffix"] = "error",
                                  audit: AuditEvent | None = None,
                                  ) -> tuple[int, dict[str, int]]:
        """As :meth:`import_patient`; also the plan ids, old (as in the file) -> new."""
        from ..store_schemas import PatientExportIn

        doc = data if isinstance(data, PatientExportIn) else PatientExportIn.model_validate(data)
        src = doc.patient
        now = _now()
        try:
            with self._writing() as s:
                code = import_code(s, src.code, on_conflict)
                p = Patient(code=code, leg=_leg(src.leg.model_dump(exclude_none=True)),
                            device=src.device or "orthosis-2014", notes=src.notes,
                            limits=(src.limits.model_dump(exclude_none=True) or None)
                            if src.limits is not None else None,
                            created_at=src.created_at or now, updated_at=now)
                s.add(p)
                s.flush()
                plans = []
                for x in doc.plans:
                    pl = Plan(patient_id=p.id, name=x.name,
                              trajectory=x.trajectory.model_dump(exclude_unset=True),
                              limits=None if x.limits is None else x.limits.model_dump(exclude_unset=True),
                              valid=x.valid, validation=x.validation, profile=x.profile,
                              profile_hash=None, created_at=x.created_at or now,
                              validated_at=x.validated_at)
                    s.add(pl)
                    s.flush()
                    plans.append((x.id, pl.id))
                for x in doc.assessments:   # an imported proposal is never accepted here
                    s.add(Assessment(patient_id=p.id, date=x.date, kind=x.kind, values=_plain(x.values),
                                     notes=x.notes, created_at=x.created_at or now,
                                     created_by=x.created_by,
                                     proposal=None if x.proposal is None else x.proposal.model_dump(),
                                     patient_version=None, accepted_at=x.accepted_at,
                                     accepted_by=x.accepted_by, accept_reason=x.accept_reason))
                # the trail as it was written there, marked imported; append-only here too
                for x in doc.audit:
                    s.add(AuditRow(at=x.at, user=x.user, role=x.role, client=x.client, action=x.action,
                                   target=x.target, patient_id=p.id, reason=x.reason,
                                   detail=_plain(x.detail), imported_at=now,
                                   original_id=x.original_id or x.id))
                _audit(s, audit, "patient.import", f"patient/{p.id}", p.id,
                       {"code": code, "code_in_file": src.code, "plans": len(plans),
                        "assessments": len(doc.assessments), "audit_records": len(doc.audit)})
                return p.id, {str(old): new for old, new in plans if old is not None}
        except IntegrityError:
            raise _code_taken(src.code, field="patient.code") from None


def import_code(s: Session, code: str, on_conflict: str) -> str:
    def free(c: str) -> bool:
        return s.scalar(select(Patient.id).where(Patient.code == c)) is None

    if free(code):
        return code
    if on_conflict != "suffix":
        raise _code_taken(code, field="patient.code",
                          hint=" (import with on_conflict=suffix to take a new code)")
    n = 2
    while not free(candidate := code[:63 - len(str(n))] + f"-{n}"):
        n += 1
    return candidate
