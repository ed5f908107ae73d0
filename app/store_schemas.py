"""Request and response schemas of the patient store's routes (patients, plans, sessions).

Inputs follow :mod:`app.schemas`: strict, unknown fields refused, NaN and Infinity
refused, a bound on every field.  Free-form JSON (a plan's trajectory or validation in an
imported file) is checked by :func:`check_json`: finite numbers, integers that fit in 53
bits, strings without NUL or lone surrogates (PostgreSQL and the JSON encoder refuse
them), at most :data:`MAX_JSON_DEPTH` levels.
"""

from __future__ import annotations

import math
from datetime import UTC, date, datetime
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, ConfigDict, Field, model_validator

from .api_errors import ErrorItemOut
from .schemas import DEVICE_FIELD, In, LegIn, LimitsIn, Out, TrajectoryIn, record_out
from .schemas_runs import EndpointErrorOut, FaultOut, LinkSpecOut, TrackingOut, TrackingSummaryOut
from .store.records import PlanRecord

__all__ = [
    "CODE_PATTERN", "EXPORT_FORMAT", "EXPORT_FORMAT_VERSION", "MAX_ID", "MAX_JSON_DEPTH",
    "check_json", "PatientIn", "PatientUpdateIn", "PatientOut", "PlanIn", "PlanOut",
    "SessionOut", "SessionDetailOut", "SessionTraceOut", "AuditRecordOut",
    "PatientExportIn", "PatientImportOut", "NotFoundOut", "ConflictOut",
]

EXPORT_FORMAT = "rehab-console.patient"
EXPORT_FORMAT_VERSION = 2    # 2: with the patient's assessments and audit trail (1 still imports)
MAX_ID = 2**63 - 1           # BIGINT / SQLite INTEGER
MAX_JSON_DEPTH = 32
_MAX_JSON_INT = 2**53        # what every JSON reader keeps exactly

CODE_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
Code = Annotated[str, Field(
    min_length=1, max_length=64, pattern=CODE_PATTERN,
    description="pseudonymous patient code (not a name): letters, digits, '_', '.', '-'",
)]
Notes = Annotated[str, Field(max_length=10_000, pattern=r"^[^\x00]*$",
                             description="free text, no NUL; do not put names here")]
Short64 = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[^\x00-\x1f\x7f]*$")]
Reason = Annotated[str, Field(max_length=10_000, pattern=r"^[^\x00]*$")]
PlanName = Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f]*$",
                                description="a name for the plan (no control characters)")]


def _utc(t: datetime) -> datetime:
    try:
        return t.replace(tzinfo=UTC) if t.tzinfo is None else t.astimezone(UTC)
    except OverflowError:
        raise ValueError("outside the years 1..9999 in UTC") from None


Timestamp = Annotated[datetime, Field(strict=False, description="ISO 8601; UTC if no offset"),
                      AfterValidator(_utc)]


def check_json(value: Any, path: str = "") -> Any:
    """``value`` if it is plain, storable JSON; else ``ValueError`` naming where it is not."""
    stack: list[tuple[Any, str, int]] = [(value, path, 0)]
    while stack:
        v, where, depth = stack.pop()
        if depth > MAX_JSON_DEPTH:
            raise ValueError(f"{where or 'value'}: nested deeper than {MAX_JSON_DEPTH} levels")
        if v is None or isinstance(v, bool):
            continue
        if isinstance(v, int):
            if abs(v) > _MAX_JSON_INT:
                raise ValueError(f"{where or 'value'}: integer {v} outside +-2**53")
        elif isinstance(v, float):
            if not math.isfinite(v):
                raise ValueError(f"{where or 'value'}: {v} is not allowed (finite numbers only)")
        elif isinstance(v, str):
            _check_str(v, where)
        elif isinstance(v, dict):
            for k, item in v.items():
                if not isinstance(k, str):
                    raise ValueError(f"{where or 'value'}: keys must be strings")
                _check_str(k, where)
                stack.append((item, f"{where}.{k}" if where else k, depth + 1))
        elif isinstance(v, list):
            for i, item in enumerate(v):
                stack.append((item, f"{where}[{i}]", depth + 1))
        else:
            raise ValueError(f"{where or 'value'}: {type(v).__name__} is not JSON")
    return value


def _check_str(s: str, where: str) -> None:
    if "\x00" in s:
        raise ValueError(f"{where or 'value'}: strings may not contain NUL")
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:
        raise ValueError(f"{where or 'value'}: strings must be valid Unicode") from None


JsonObject = Annotated[dict[str, Any], AfterValidator(check_json)]


# -- patients ----------------------------------------------------------------------------

class PatientLimitsIn(LimitsIn):
    """The patient's own limits (tighter than the device's, as ``limits`` of a plan) and
    the comfort share a page applies to the limits left out (% of the device's)."""

    comfort_pct: float | None = Field(None, ge=1, le=100,
                                      description="% of the device's speed, acceleration and torque "
                                                  "limits to use where no limit is given")


class PatientIn(In):
    """A patient: a pseudonymous code and the leg profile on a device, with their own
    limits and comfort share (optional; not part of the profile plans validate against)."""

    code: Code
    leg: LegIn
    device: str | None = DEVICE_FIELD
    notes: Notes = ""
    limits: PatientLimitsIn | None = None


class PatientUpdateIn(PatientIn):
    """The whole patient again; ``version`` (from GET) makes the update conditional.
    ``limits`` left out keep the stored ones (null clears them)."""

    version: int | None = Field(None, ge=1, le=2**31 - 1,
                                description="refuse with 409 unless the stored version is this")
    reason: str | None = Field(None, max_length=2000, pattern=r"^[^\x00]*$",
                               description="why (kept in the audit trail), e.g. when a limit "
                                           "is loosened")


class PatientOut(Out):
    id: int
    code: str
    leg: LegIn
    device: str
    notes: str
    created_at: datetime
    updated_at: datetime
    version: int
    profile_hash: str = Field(description="sha256 of the leg profile and device")
    limits: dict[str, float] | None = Field(None, description="the patient's own limits and comfort_pct")


# -- plans -------------------------------------------------------------------------------

class PlanIn(In):
    """``POST /api/patients/{id}/plans``: validated against the patient's stored profile."""

    name: PlanName
    trajectory: TrajectoryIn
    limits: LimitsIn | None = None


#: a plan as stored; trajectory, limits, validation and profile are open: what was stored,
#: by this version or an earlier one, or imported from a file (the validation and the
#: profile of an imported plan are any JSON object)
PlanOut = record_out(PlanRecord, "PlanOut", descriptions={
    "stale": "the patient's profile changed since validation (or the plan was imported): "
             "revalidate before playing"})


class SessionOut(Out):
    id: int
    patient_id: int | None
    plan_id: int | None
    plan_name: str
    started_at: datetime
    ended_at: datetime | None
    duration_s: float | None
    cycles_completed: int
    stopped_early: bool
    kind: Literal["playback", "run"] = "playback"
    ended: str | None = Field(None, description="a run's end: completed, stopped, guard, "
                              "interrupted (running while it runs)")
    leg: LegIn | None = None
    device: str | None = None
    link: LinkSpecOut | None = Field(None, description="a run's link as asked for")
    #: open: the trajectory as it was stored (a playback's request, a run's trajectory)
    trajectory: dict[str, Any] | None = None
    speed: float | None = None
    tracking: TrackingSummaryOut | None = Field(None, description="a run's tracking summary")
    fault: FaultOut | None = None
    repetitions: int | None = None
    trace_samples: int | None = None
    flushed_at: datetime | None = None


class SessionDetailOut(SessionOut):
    """``GET /api/sessions/{id}``: the session with its run's summary spread out."""

    tracking: TrackingOut | None = Field(None, description="a run's tracking errors per joint")
    summary: TrackingSummaryOut | None = Field(None, description="a run's tracking summary")
    endpoint_error_mm: EndpointErrorOut | None = None
    trace: str | None = Field(None, description="where a run's trace is")


class SessionTraceOut(Out):
    """A run's trace: one list per column (degrees, deg/s, N m, mm, s from the run's first
    sample; null where a value is not finite)."""

    session_id: int
    ended: str | None
    samples: int
    columns: list[str]
    t_s: list[float | None]
    motion_t_s: list[float | None]
    hip_planned_deg: list[float | None]
    hip_measured_deg: list[float | None]
    knee_planned_deg: list[float | None]
    knee_measured_deg: list[float | None]
    ankle_planned_deg: list[float | None]
    ankle_measured_deg: list[float | None]
    hip_planned_dps: list[float | None]
    hip_measured_dps: list[float | None]
    knee_planned_dps: list[float | None]
    knee_measured_dps: list[float | None]
    ankle_planned_dps: list[float | None]
    ankle_measured_dps: list[float | None]
    hip_effort_nm: list[float | None]
    knee_effort_nm: list[float | None]
    ankle_effort_nm: list[float | None]
    planned_x_mm: list[float | None]
    planned_y_mm: list[float | None]
    measured_x_mm: list[float | None]
    measured_y_mm: list[float | None]


# -- the audit trail ---------------------------------------------------------------------

class AuditRecordOut(Out):
    id: int
    at: datetime
    user: str
    role: str | None
    client: str | None
    action: str
    target: str | None
    patient_id: int | None
    reason: str | None
    #: open: what each action records differs (a run's id and state, a device's file, ...)
    detail: dict[str, Any] | None
    imported_at: datetime | None
    original_id: int | None = Field(description="an imported record's id in its file")


# -- export and import -------------------------------------------------------------------

class ExportedPatient(In):
    code: Code
    leg: LegIn
    device: str | None = DEVICE_FIELD
    notes: Notes = ""
    limits: PatientLimitsIn | None = None
    id: int | None = Field(None, ge=1, le=MAX_ID, description="ignored: ids are remapped")
    created_at: Timestamp | None = None
    updated_at: Timestamp | None = None
    version: int | None = Field(None, ge=1, le=2**31 - 1, description="ignored")
    profile_hash: str | None = Field(None, max_length=64, description="ignored")


class ExportedPlan(In):
    name: PlanName
    trajectory: TrajectoryIn
    limits: LimitsIn | None = None
    valid: bool
    validation: JsonObject | None = None
    profile: JsonObject | None = None
    id: int | None = Field(None, ge=1, le=MAX_ID, description="ignored: ids are remapped")
    patient_id: int | None = Field(None, ge=1, le=MAX_ID, description="ignored")
    profile_hash: str | None = Field(None, max_length=64,
                                     description="ignored: imported plans are stale")
    stale: bool | None = Field(None, description="ignored")
    created_at: Timestamp | None = None
    validated_at: Timestamp | None = None


class _Loose(In):
    model_config = ConfigDict(extra="ignore", strict=False, allow_inf_nan=False, frozen=True)


Deg = Annotated[float, Field(ge=-360, le=360)]


class ExportedLimits(_Loose):
    hip_min_deg: Deg
    hip_max_deg: Deg
    knee_min_deg: Deg
    knee_max_deg: Deg


class ExportedClip(_Loose):
    field: Annotated[str, Field(max_length=64)]
    reading: Annotated[str, Field(max_length=64)] = ""
    measured_deg: Deg
    proposed_deg: Deg
    allowed: Annotated[str, Field(max_length=200)] = ""
    reason: Annotated[str, Field(max_length=2000)] = ""


class ExportedWorkspace(_Loose):
    area_mm2: Annotated[float, Field(ge=0, le=1e8)]
    effective: dict[str, Deg] | None = None


class ExportedProposal(_Loose):
    """A ROM assessment's proposal as exported, in the shape the console wrote it (what
    the pages and reports read); unknown fields are dropped.  Imported, it is kept for the
    record and never accepted."""

    device: Annotated[str, Field(max_length=64)] | None = None
    before: ExportedLimits
    after: ExportedLimits
    measured: dict[str, Deg] = Field(default_factory=dict, max_length=8)
    clipped: list[ExportedClip] = Field(default_factory=list, max_length=8)
    unchanged: list[Annotated[str, Field(max_length=64)]] = Field(default_factory=list, max_length=8)
    acceptable: bool = False
    problems: list[Annotated[str, Field(max_length=2000)]] = Field(default_factory=list, max_length=8)
    workspace_before: ExportedWorkspace | None = None
    workspace_after: ExportedWorkspace | None = None
    area_change_mm2: Annotated[float, Field(ge=-1e8, le=1e8)] | None = None


class ExportedAssessment(In):
    """An assessment as exported: its values are checked as when it was entered (the
    per-kind models of :mod:`app.assessment_schemas`)."""

    date: Annotated[date, Field(strict=False)]
    kind: Literal["rom", "fugl-meyer-le", "scored-test"]
    values: JsonObject
    notes: Notes = ""
    id: int | None = Field(None, ge=1, le=MAX_ID, description="ignored: ids are remapped")
    patient_id: int | None = Field(None, ge=1, le=MAX_ID, description="ignored")
    created_at: Timestamp | None = None
    created_by: Short64 = "imported"
    proposal: ExportedProposal | None = None
    patient_version: int | None = Field(None, description="ignored: an imported proposal is not "
                                        "accepted here (enter the measurement again)")
    accepted_at: Timestamp | None = None
    accepted_by: Short64 | None = None
    accept_reason: Reason | None = None

    @model_validator(mode="after")
    def _values_of_the_kind(self):
        from pydantic import ValidationError

        from .assessment_schemas import FuglMeyerValues, RomValues, ScoredTestValues

        model = {"rom": RomValues, "fugl-meyer-le": FuglMeyerValues,
                 "scored-test": ScoredTestValues}[self.kind]
        try:
            model.model_validate(self.values)
        except ValidationError as e:
            first = e.errors()[0]
            where = ".".join(str(x) for x in ("values", *first["loc"]))
            raise ValueError(f"{where}: {first['msg']} (as for a {self.kind} assessment)") from None
        return self


class ExportedAuditRecord(In):
    """An audit record as exported; imported, it keeps who, when, what and why, and is
    marked imported (``imported_at``, ``original_id``)."""

    at: Timestamp
    user: Short64
    action: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[^\x00-\x1f\x7f]*$")]
    role: Annotated[str, Field(max_length=16, pattern=r"^[^\x00-\x1f\x7f]*$")] | None = None
    client: Annotated[str, Field(max_length=300, pattern=r"^[^\x00]*$")] | None = None
    target: Annotated[str, Field(max_length=200, pattern=r"^[^\x00]*$")] | None = None
    reason: Reason | None = None
    detail: JsonObject | None = None
    id: int | None = Field(None, ge=1, le=MAX_ID, description="kept as original_id")
    patient_id: int | None = Field(None, ge=1, le=MAX_ID, description="ignored: the new patient's")
    imported_at: Timestamp | None = None
    original_id: int | None = Field(None, ge=1, le=MAX_ID)


class PatientExportIn(In):
    """One patient with their plans, assessments and audit trail, as
    ``GET /api/patients/{id}/export`` writes it (format 1, without assessments and trail,
    still imports)."""

    format: Literal["rehab-console.patient"]
    format_version: Literal[1, 2]
    exported_at: Timestamp | None = None
    patient: ExportedPatient
    plans: list[ExportedPlan] = Field(default_factory=list, max_length=10_000)
    assessments: list[ExportedAssessment] = Field(default_factory=list, max_length=10_000)
    audit: list[ExportedAuditRecord] = Field(default_factory=list, max_length=100_000)


class PatientImportOut(PatientOut):
    plan_ids: dict[str, int] = Field(description="old plan id (as in the file) -> new id")


# -- errors ------------------------------------------------------------------------------

class NotFoundOut(Out):
    detail: str
    errors: list[ErrorItemOut] | None = Field(None, description="the error family's items")


class ConflictOut(Out):
    detail: list[ErrorItemOut]
    errors: list[ErrorItemOut] | None = Field(None, description="the error family's items")
