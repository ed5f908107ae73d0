"""Request and response schemas of assessments (``/api/patients/{id}/assessments``) and of
the progress series (``/api/patients/{id}/progress``).

A body is ``{date, kind, values, notes?}`` with ``kind`` one of ``"rom"``,
``"fugl-meyer-le"``, ``"scored-test"``; each kind's ``values`` is checked by its own
model, so a bad value is a 422 naming ``values.<field>`` and its range.

ROM angles are the clinical neutral-zero readings in degrees: ``hip_flexion_deg``
(0..180), ``hip_extension_deg`` (past neutral, -90..90; negative: the hip does not reach
neutral), ``knee_flexion_deg`` (0..180), ``knee_extension_deg`` (past straight, -180..30;
negative: an extension deficit, e.g. -10 stops 10 deg short of straight).  They map onto
the leg's limits as ``hip_max_deg = hip_flexion``, ``hip_min_deg = -hip_extension``,
``knee_min_deg = -knee_flexion``, ``knee_max_deg = knee_extension`` (knee flexion is
negative in the console).
"""

from __future__ import annotations

from datetime import UTC, date, datetime, timedelta
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field, model_validator

from .schemas import In, Out
from .store_schemas import PatientOut

__all__ = ["AssessmentIn", "AssessmentOut", "AcceptIn", "AcceptOut", "RomValues",
           "FuglMeyerValues", "ScoredTestValues", "FUGL_MEYER_LE_MAX", "EARLIEST_DATE",
           "ROM_FIELDS", "ProgressOut"]

FUGL_MEYER_LE_MAX = 34       # lower-extremity motor score: 17 items scored 0..2
EARLIEST_DATE = date(1900, 1, 1)
#: ROM reading -> (leg limit it sets, sign)
ROM_FIELDS = {"hip_flexion_deg": ("hip_max_deg", 1.0), "hip_extension_deg": ("hip_min_deg", -1.0),
              "knee_flexion_deg": ("knee_min_deg", -1.0), "knee_extension_deg": ("knee_max_deg", 1.0)}


def _not_future(d: date) -> date:
    # a day's grace: the clinic's date may be ahead of UTC
    if d > datetime.now(UTC).date() + timedelta(days=1):
        raise ValueError(f"{d.isoformat()} is in the future: an assessment is dated when it was made")
    return d


AssessmentDate = Annotated[date, Field(strict=False, ge=EARLIEST_DATE,
                                       description="the day it was measured (YYYY-MM-DD), "
                                       "1900-01-01 .. today"),
                           AfterValidator(_not_future)]
Notes = Annotated[str, Field(max_length=10_000, pattern=r"^[^\x00]*$",
                             description="free text, no NUL; do not put names here")]


class RomValues(In):
    """Range of motion, neutral-zero method, degrees (at least one angle)."""

    source: Literal["goniometer", "device"]
    hip_flexion_deg: float | None = Field(None, strict=False, ge=0, le=180)
    hip_extension_deg: float | None = Field(None, strict=False, ge=-90, le=90,
                                            description="past neutral; negative: short of neutral")
    knee_flexion_deg: float | None = Field(None, strict=False, ge=0, le=180)
    knee_extension_deg: float | None = Field(None, strict=False, ge=-180, le=30,
                                             description="past straight; negative: a deficit")

    @model_validator(mode="after")
    def _some_angle(self):
        if all(getattr(self, f) is None for f in ROM_FIELDS):
            raise ValueError("give at least one of " + ", ".join(ROM_FIELDS))
        return self


class FuglMeyerValues(In):
    score: int = Field(ge=0, le=FUGL_MEYER_LE_MAX,
                       description="lower-extremity Fugl-Meyer motor score, a whole number 0..34")


class ScoredTestValues(In):
    name: str = Field(min_length=1, max_length=100, pattern=r"^[^\x00-\x1f\x7f]*$",
                      description="the test's name, e.g. 'Berg balance'")
    # strict, as every input: a whole number is a number, a bool is not (false was stored as 0)
    score: float = Field(ge=0, le=1_000_000)
    max: float = Field(gt=0, le=1_000_000, description="the best possible score")

    @model_validator(mode="after")
    def _score_at_most_max(self):
        if self.score > self.max:
            raise ValueError(f"score = {self.score:g} is above max = {self.max:g}")
        return self


class _AssessmentBase(In):
    date: AssessmentDate
    notes: Notes = ""


class RomIn(_AssessmentBase):
    kind: Literal["rom"]
    values: RomValues


class FuglMeyerIn(_AssessmentBase):
    kind: Literal["fugl-meyer-le"]
    values: FuglMeyerValues


class ScoredTestIn(_AssessmentBase):
    kind: Literal["scored-test"]
    values: ScoredTestValues


AssessmentIn = Annotated[RomIn | FuglMeyerIn | ScoredTestIn, Field(discriminator="kind")]


class AcceptIn(In):
    reason: str = Field(min_length=1, max_length=2000, pattern=r"^[^\x00]*\S[^\x00]*$",
                        description="why the new limits are applied (kept in the audit trail)")


class LegLimitsOut(Out):
    """A leg's joint limits, deg (knee flexion negative)."""

    hip_min_deg: float
    hip_max_deg: float
    knee_min_deg: float
    knee_max_deg: float


class ClipOut(Out):
    """A measured limit clipped to the device's range."""

    field: str = Field(description="the limit clipped, e.g. hip_max_deg")
    reading: str = Field("", description="the reading it comes from, e.g. hip_flexion_deg")
    measured_deg: float = Field(description="the limit the reading gives, deg")
    proposed_deg: float = Field(description="the limit proposed, deg")
    allowed: str = Field("", description="the device's range, in words")
    reason: str = Field("", description="why, in words")


class WorkspaceSummaryOut(Out):
    area_mm2: float = Field(description="workspace area, mm^2")
    effective: dict[str, float] | None = Field(None, description="the joint limits in force "
                                               "(hip_min_deg ... knee_max_deg), deg")


class ProposalOut(Out):
    """A ROM assessment's proposed limits.  The optional fields are those a proposal
    stored by an earlier version or imported from a file may lack."""

    device: str | None = None
    before: LegLimitsOut = Field(description="the patient's limits when measured")
    after: LegLimitsOut = Field(description="the limits proposed")
    measured: dict[str, float] = Field(default_factory=dict, description="each measured "
                                       "limit before clipping (hip_max_deg ...), deg")
    clipped: list[ClipOut] = Field(default_factory=list)
    unchanged: list[str] = Field(default_factory=list, description="limits not measured")
    acceptable: bool = Field(False, description="the limits leave a range and fit the device")
    problems: list[str] = Field(default_factory=list, description="why not acceptable, in words")
    workspace_before: WorkspaceSummaryOut | None = None
    workspace_after: WorkspaceSummaryOut | None = Field(None, description="null when not "
                                                        "acceptable")
    area_change_mm2: float | None = Field(None, description="after - before, mm^2")


class AssessmentOut(Out):
    id: int
    patient_id: int
    date: date
    kind: str
    #: open here: its shape is the kind's (RomValues, FuglMeyerValues, ScoredTestValues of
    #: the request), and ``kind`` is beside it, not inside, so nothing would tell them apart
    values: dict[str, Any]
    notes: str
    created_at: datetime
    created_by: str
    proposal: ProposalOut | None = Field(
        None, description="ROM only: the limits proposed (before/after, what was clipped and "
        "why, the workspace area before and after); applied only by .../accept")
    patient_version: int | None
    accepted_at: datetime | None
    accepted_by: str | None
    accept_reason: str | None


class AcceptOut(Out):
    patient: PatientOut = Field(description="the patient with the accepted limits")
    assessment: AssessmentOut


class RomReadingsOut(Out):
    """The ROM readings as entered (neutral-zero, deg); only the angles given."""

    hip_flexion_deg: float | None = None
    hip_extension_deg: float | None = None
    knee_flexion_deg: float | None = None
    knee_extension_deg: float | None = None


class ProgressRomOut(Out):
    date: date
    assessment_id: int
    source: Literal["goniometer", "device"] | None
    readings: RomReadingsOut
    limits: LegLimitsOut | None = Field(description="the limits the readings propose")
    clipped: list[str] = Field(description="limit fields the device's range clipped")
    workspace_area_mm2: float | None = Field(description="workspace area with the proposed "
                                             "limits, mm^2")
    workspace_area_before_mm2: float | None = Field(description="workspace area with the "
                                                    "limits before, mm^2")
    accepted: bool = Field(description="the proposal was applied (.../accept)")


class ProgressScoreOut(Out):
    date: date
    assessment_id: int
    kind: Literal["fugl-meyer-le", "scored-test"]
    name: str
    score: float
    max: float = Field(description="the best possible score")


class ProgressDayOut(Out):
    """The sessions of one day."""

    date: date
    count: int = Field(description="sessions, count")
    runs: int = Field(description="runs on the orthosis, count")
    playbacks: int = Field(description="playbacks in the 3D view, count")
    duration_s: float = Field(description="summed duration of the closed sessions, s")
    open: int = Field(description="sessions without a duration (running or never closed)")


class ProgressExerciseOut(Out):
    date: date
    session_id: int
    kind: Literal["circle", "line", "freeform"]
    measure: Literal["radius", "length", "path length"]
    size_mm: float = Field(description="the circle's radius, the line's length or the drawn "
                           "path's length, mm")


class ProgressTrackingOut(Out):
    """A run's tracking errors, deg (joints the run's record holds)."""

    date: date
    session_id: int
    ended: str | None
    hip_max_abs_deg: float | None = None
    hip_rms_deg: float | None = None
    knee_max_abs_deg: float | None = None
    knee_rms_deg: float | None = None
    ankle_max_abs_deg: float | None = None
    ankle_rms_deg: float | None = None


class ProgressOut(Out):
    patient_id: int
    code: str
    device: str
    from_: date | None = Field(None, alias="from")
    to: date | None
    dates: list[date]
    rom: list[ProgressRomOut]
    scores: list[ProgressScoreOut]
    sessions: list[ProgressDayOut]
    exercises: list[ProgressExerciseOut]
    tracking: list[ProgressTrackingOut]
    limits_now: LegLimitsOut = Field(description="the patient's limits now")
    earliest_date: date = Field(description="the earliest date an assessment may have")
