"""Assessments of a patient (ROM, Fugl-Meyer, scored tests) and accepting a ROM proposal."""

from __future__ import annotations

from collections.abc import Mapping
from datetime import date
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from .audit import AuditEvent, _audit
from .db import Database
from .errors import ConflictError, NotFoundError
from .patients import patient_row
from .profiles import _leg
from .records import AssessmentRecord, PatientRecord, _assessment_record, _patient_record
from .tables import Assessment
from .values import _now, _plain

#: the leg's joint limits an accepted ROM assessment sets
LIMIT_FIELDS = ("hip_min_deg", "hip_max_deg", "knee_min_deg", "knee_max_deg")


class AssessmentRepository(Database):
    """A patient's dated assessments and accepting a ROM proposal."""

    def add_assessment(self, patient_id: int, *, date: date, kind: str, values: Mapping[str, Any],
                       notes: str = "", created_by: str = "anonymous",
                       proposal: Mapping[str, Any] | None = None,
                       patient_version: int | None = None,
                       audit: AuditEvent | None = None) -> AssessmentRecord:
        """Store an assessment (and, for ROM, the limits it proposes, computed against the
        patient at ``patient_version``: the proposal is stored as not accepted)."""
        try:
            with self._writing() as s:
                p = patient_row(s, patient_id)
                a = Assessment(patient_id=p.id, date=date, kind=kind, values=_plain(dict(values)),
                               notes=notes, created_at=_now(), created_by=created_by[:64],
                               proposal=_plain(proposal), patient_version=patient_version)
                s.add(a)
                s.flush()
                _audit(s, audit, "assessment.create", f"assessment/{a.id}", p.id,
                       {"date": date.isoformat(), "kind": kind, "values": a.values,
                        "proposal": None if proposal is None else a.proposal.get("after")})
                return _assessment_record(a)
        except IntegrityError:   # the patient was deleted concurrently (PostgreSQL)
            raise NotFoundError("patient", patient_id) from None

    def list_assessments(self, patient_id: int, *, kind: str | None = None) -> list[AssessmentRecord]:
        """A patient's assessments by date (then as entered)."""
        q = (select(Assessment).where(Assessment.patient_id == patient_id)
             .order_by(Assessment.date, Assessment.id))
        if kind is not None:
            q = q.where(Assessment.kind == kind)
        with self._reading() as s:
            patient_row(s, patient_id)
            return [_assessment_record(a) for a in s.scalars(q)]

    def get_assessment(self, patient_id: int, assessment_id: int) -> AssessmentRecord:
        with self._reading() as s:
            return _assessment_record(assessment_row(s, patient_id, assessment_id))

    def delete_assessment(self, patient_id: int, assessment_id: int, *,
                          audit: AuditEvent | None = None) -> None:
        """Delete an assessment (limits it set when accepted stay: the trail says so)."""
        with self._writing() as s:
            a = assessment_row(s, patient_id, assessment_id)
            _audit(s, audit, "assessment.delete", f"assessment/{a.id}", patient_id,
                   {"date": a.date.isoformat(), "kind": a.kind, "values": a.values,
                    "accepted": a.accepted_at is not None})
            s.delete(a)

    def accept_assessment(self, patient_id: int, assessment_id: int, *, leg: Mapping[str, Any],
                          expected_version: int, accepted_by: str,
                          audit: AuditEvent | None = None) -> tuple[PatientRecord, AssessmentRecord]:
        """Apply a ROM assessment's proposal: the patient's leg becomes ``leg`` (the route
        built it from the proposal and checked it on the device) in one transaction with
        the assessment marked accepted and one audit record.  ConflictError when the
        assessment has no proposal or was accepted already, or when the patient is no
        longer at ``expected_version`` (the version the proposal was computed at)."""
        with self._writing() as s:
            p = patient_row(s, patient_id, lock=True)
            a = assessment_row(s, patient_id, assessment_id)
            if a.proposal is None:
                raise ConflictError("assessment_id", assessment_id, "a ROM assessment",
                                    f"assessment {assessment_id} ({a.kind}) proposes no limits")
            if a.patient_version is None and a.accepted_at is None:
                raise ConflictError("assessment_id", assessment_id, "a proposal made on this console",
                                    f"assessment {assessment_id} was imported: its proposal was made "
                                    "against the patient as exported; enter the measurement again "
                                    "for a proposal here")
            if a.accepted_at is not None:
                raise ConflictError("assessment_id", assessment_id, "an assessment not yet accepted",
                                    f"assessment {assessment_id} was accepted already "
                                    f"({a.accepted_at.isoformat()} by {a.accepted_by})")
            if p.version != expected_version or a.patient_version != expected_version:
                raise ConflictError(
                    "version", a.patient_version, f"the patient's current version ({p.version})",
                    f"the patient changed since this proposal (it was made at version "
                    f"{a.patient_version}, the patient is at {p.version}): enter the "
                    "measurement again for a new proposal")
            before = {k: p.leg.get(k) for k in LIMIT_FIELDS}
            p.leg = _leg(leg)
            p.updated_at = _now()
            a.accepted_at, a.accepted_by = p.updated_at, accepted_by[:64]
            a.accept_reason = audit.reason if audit is not None else None
            _audit(s, audit, "assessment.accept", f"assessment/{a.id}", p.id,
                   {"before": before, "after": {k: p.leg.get(k) for k in LIMIT_FIELDS},
                    "date": a.date.isoformat()})
            s.flush()
            return _patient_record(p), _assessment_record(a)



def assessment_row(s: Session, patient_id: int, assessment_id: int) -> Assessment:
    a = s.get(Assessment, assessment_id)
    if a is None or a.patient_id != patient_id:
        patient_row(s, patient_id)
        raise NotFoundError("assessment", assessment_id)
    return a
