"""Patients: create, read, update (optimistic versions), delete."""

from __future__ import annotations

from collections.abc import Mapping
from types import EllipsisType
from typing import Any

from sqlalchemy import delete, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session
from sqlalchemy.orm.exc import StaleDataError

from .audit import AuditEvent, _audit
from .db import Database
from .errors import ConflictError, NotFoundError
from .profiles import _leg
from .records import PatientRecord, _patient_record
from .tables import Patient
from .values import _now, _plain


class PatientRepository(Database):
    """The patients table: one transaction per method."""

    def create_patient(self, code: str, leg: Mapping[str, Any], device: str,
                       notes: str = "", *, limits: Mapping[str, Any] | None = None,
                       audit: AuditEvent | None = None) -> PatientRecord:
        """A new patient. ``leg`` in mm/deg as the API takes it (already checked);
        ``limits`` the patient's own limits and comfort share (already checked).

        Raises ConflictError (field ``code``) when another patient has ``code``."""
        now = _now()
        try:
            with self._writing() as s:
                code_free(s, code)
                p = Patient(code=code, leg=_leg(leg), device=device, notes=notes,
                            limits=_plain(limits) if limits else None,
                            created_at=now, updated_at=now)
                s.add(p)
                s.flush()
                _audit(s, audit, "patient.create", f"patient/{p.id}", p.id,
                       {"code": code, "device": device, "leg": p.leg})
                return _patient_record(p)
        except IntegrityError:
            raise _code_taken(code) from None

    def list_patients(self, *, code: str | None = None, limit: int | None = None,
                      offset: int = 0) -> list[PatientRecord]:
        q = select(Patient).order_by(Patient.id).offset(offset).limit(limit)
        if code is not None:
            q = q.where(Patient.code == code)
        with self._reading() as s:
            return [_patient_record(p) for p in s.scalars(q)]

    def get_patient(self, patient_id: int) -> PatientRecord:
        with self._reading() as s:
            return _patient_record(patient_row(s, patient_id))

    def patient_profile(self, patient_id: int) -> dict[str, Any]:
        """The patient's current profile ``{"leg", "device"}`` (what plans validate against)."""
        return self.get_patient(patient_id).profile

    def update_patient(self, patient_id: int, *, code: str, leg: Mapping[str, Any], device: str,
                       notes: str = "", expected_version: int | None = None,
                       limits: Mapping[str, Any] | None | EllipsisType = ...,
                       audit: AuditEvent | None = None) -> PatientRecord:
        """Replace a patient's code, leg, device and notes (and ``limits``, unless left
        ``...``: then they stay); ``version`` goes up by one.

        With ``expected_version``, refuse (ConflictError, field ``version``) unless the
        stored version is that: of concurrent updates of one version one wins, the
        others get ConflictError.  Without it, concurrent updates queue on the row."""
        try:
            with self._writing() as s:
                p = patient_row(s, patient_id, lock=True)
                if expected_version is not None and p.version != expected_version:
                    raise _outdated(expected_version, p.version)
                if code != p.code:
                    code_free(s, code)
                before = {"code": p.code, "device": p.device, "leg": dict(p.leg),
                          "notes_changed": p.notes != notes}
                p.code, p.leg, p.device, p.notes = code, _leg(leg), device, notes
                if limits is not ...:
                    p.limits = _plain(limits) if limits else None
                _audit(s, audit, "patient.update", f"patient/{p.id}", p.id,
                       {"before": before, "after": {"code": code, "device": device, "leg": p.leg}})
                p.updated_at = _now()
                s.flush()
                return _patient_record(p)
        except IntegrityError:
            raise _code_taken(code) from None
        except StaleDataError:   # pragma: no cover - the row lock prevents it
            raise _outdated(expected_version, None) from None

    def delete_patient(self, patient_id: int, *, audit: AuditEvent | None = None) -> None:
        """Delete a patient with their plans and sessions (their audit trail stays)."""
        with self._writing() as s:
            code = s.scalar(select(Patient.code).where(Patient.id == patient_id))
            if s.execute(delete(Patient).where(Patient.id == patient_id)).rowcount != 1:
                raise NotFoundError("patient", patient_id)
            _audit(s, audit, "patient.delete", f"patient/{patient_id}", patient_id, {"code": code})


def patient_row(s: Session, patient_id: int, *, lock: bool = False) -> Patient:
    """The patient; ``lock``: ``SELECT ... FOR UPDATE`` (PostgreSQL; SQLite writes are
    serialised anyway)."""
    p = s.get(Patient, patient_id, with_for_update=True if lock else None)
    if p is None:
        raise NotFoundError("patient", patient_id)
    return p


def code_free(s: Session, code: str) -> None:
    if s.scalar(select(Patient.id).where(Patient.code == code)) is not None:
        raise _code_taken(code)


def _code_taken(code: str, *, field: str = "code", hint: str = "") -> ConflictError:
    return ConflictError(field, code, "a code no other patient has",
                         f"{field} = {code!r} is already another patient's code{hint}",
                         code="exists")


def _outdated(expected: int | None, current: int | None) -> ConflictError:
    now = "" if current is None else f" (it is {current} now)"
    return ConflictError("version", expected, "the patient's current version (GET it again)",
                         f"version = {expected} is not the patient's current version{now}: "
                         "someone else changed the patient", code="stale",
                         params={"current": current})
