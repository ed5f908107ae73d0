"""The plain, immutable values the store hands out, and how a row becomes one."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from datetime import date, datetime
from typing import Any

from .profiles import make_profile, profile_hash
from .tables import Assessment, Patient, Plan, PlaySession


@dataclass(frozen=True)
class PatientRecord:
    id: int
    code: str
    leg: dict[str, Any]
    device: str
    notes: str
    created_at: datetime
    updated_at: datetime
    version: int
    profile_hash: str
    limits: dict[str, Any] | None = None

    @property
    def profile(self) -> dict[str, Any]:
        return make_profile(self.leg, self.device)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class PlanRecord:
    id: int
    patient_id: int
    name: str
    trajectory: dict[str, Any]
    limits: dict[str, Any] | None
    valid: bool
    validation: dict[str, Any] | None
    profile: dict[str, Any] | None
    profile_hash: str | None
    stale: bool
    created_at: datetime
    validated_at: datetime | None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class SessionRecord:
    """A session: a playback of a plan (``kind`` "playback") or a run on a device link
    (``kind`` "run", with how it ``ended``, its ``tracking`` summary and ``fault``; the
    trace is read with :meth:`app.store.Store.session_trace`)."""

    id: int
    patient_id: int | None
    plan_id: int | None
    plan_name: str
    started_at: datetime
    ended_at: datetime | None
    cycles_completed: int
    stopped_early: bool
    kind: str = "playback"
    ended: str | None = None
    leg: dict[str, Any] | None = None
    device: str | None = None
    link: dict[str, Any] | None = None
    trajectory: dict[str, Any] | None = None
    speed: float | None = None
    tracking: dict[str, Any] | None = None
    fault: dict[str, Any] | None = None
    repetitions: int | None = None
    trace_samples: int | None = None
    flushed_at: datetime | None = None

    @property
    def duration_s(self) -> float | None:
        return None if self.ended_at is None else (self.ended_at - self.started_at).total_seconds()

    def to_dict(self) -> dict[str, Any]:
        return asdict(self) | {"duration_s": self.duration_s}


@dataclass(frozen=True)
class AssessmentRecord:
    id: int
    patient_id: int
    date: date
    kind: str
    values: dict[str, Any]
    notes: str
    created_at: datetime
    created_by: str
    proposal: dict[str, Any] | None
    patient_version: int | None
    accepted_at: datetime | None
    accepted_by: str | None
    accept_reason: str | None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)



def _patient_hash(p: Patient) -> str:
    return profile_hash(make_profile(p.leg, p.device))


def _patient_record(p: Patient) -> PatientRecord:
    return PatientRecord(id=p.id, code=p.code, leg=dict(p.leg), device=p.device, notes=p.notes,
                         created_at=p.created_at, updated_at=p.updated_at, version=p.version,
                         profile_hash=_patient_hash(p),
                         limits=None if p.limits is None else dict(p.limits))


def _plan_record(pl: Plan, current_hash: str) -> PlanRecord:
    return PlanRecord(id=pl.id, patient_id=pl.patient_id, name=pl.name,
                      trajectory=pl.trajectory, limits=pl.limits, valid=pl.valid,
                      validation=pl.validation, profile=pl.profile, profile_hash=pl.profile_hash,
                      stale=pl.profile_hash is None or pl.profile_hash != current_hash,
                      created_at=pl.created_at, validated_at=pl.validated_at)


def _assessment_record(a: Assessment) -> AssessmentRecord:
    return AssessmentRecord(id=a.id, patient_id=a.patient_id, date=a.date, kind=a.kind,
                            values=dict(a.values), notes=a.notes, created_at=a.created_at,
                            created_by=a.created_by, proposal=a.proposal,
                            patient_version=a.patient_version, accepted_at=a.accepted_at,
                            accepted_by=a.accepted_by, accept_reason=a.accept_reason)


def _session_record(ps: PlaySession) -> SessionRecord:
    return SessionRecord(id=ps.id, patient_id=ps.patient_id, plan_id=ps.plan_id,
                         plan_name=ps.plan_name, started_at=ps.started_at, ended_at=ps.ended_at,
                         cycles_completed=ps.cycles_completed, stopped_early=ps.stopped_early,
                         kind=ps.kind or "playback", ended=ps.ended, leg=ps.leg, device=ps.device,
                         link=ps.link, trajectory=ps.trajectory, speed=ps.speed,
                         tracking=ps.tracking, fault=ps.fault, repetitions=ps.repetitions,
                         trace_samples=ps.trace_samples, flushed_at=ps.flushed_at)
