"""Request and response schemas of the REST API (mm, deg, s, N, N m; units in the names).

Input schemas bound every field, refuse NaN and Infinity, refuse unknown fields (a
misspelt ``thigh`` is an error, not a silent default) and do not coerce strings to
numbers.  The device-dependent ranges are checked once more by
:func:`app.convert.leg_from_rest` (:func:`robot.make_leg` in SI),
whose errors name the device's range.
"""

from __future__ import annotations

import dataclasses
import functools
import operator
from types import NoneType, UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin, get_type_hints

from pydantic import BaseModel, ConfigDict, Field, create_model

from robot.bounds import (
    MAX_COORD_M,
    MAX_CYCLES,
    MAX_GIVEN_SAMPLES,
    MAX_RADIUS_M,
    MAX_SAMPLE_HZ,
    MAX_SPEED,
    MAX_TIME_S,
    MAX_WAYPOINTS,
    MIN_SAMPLE_HZ,
    MIN_SPEED,
    MIN_TIME_S,
)
from robot.validation.report import Check

# -- building blocks ---------------------------------------------------------------------

Mm = Annotated[float, Field(ge=-MAX_COORD_M * 1e3, le=MAX_COORD_M * 1e3)]
PointMm = Annotated[list[Mm], Field(min_length=2, max_length=2)]

DEVICE_FIELD = Field(
    None,
    min_length=1,
    max_length=64,
    pattern=r"^[A-Za-z0-9_.-]+$",
    description="device id (GET /api/devices); default orthosis-2014",
)


class In(BaseModel):
    """Base of every request body."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False,
                              frozen=True)


class Out(BaseModel):
    model_config = ConfigDict(allow_inf_nan=True)


def _unbounded(tp: Any) -> Any:
    """``tp`` without its bounds (``Annotated`` constraints, also inside lists and unions)."""
    origin = get_origin(tp)
    if origin is Annotated:
        return _unbounded(get_args(tp)[0])
    if origin is list:
        return list[_unbounded(get_args(tp)[0])]
    if origin in (Union, UnionType):
        return functools.reduce(operator.or_, (_unbounded(a) for a in get_args(tp)))
    return tp


def record_out(record: type, name: str, *, doc: str | None = None,
               descriptions: dict[str, str] | None = None, **replaced: Any) -> type[Out]:
    """The answer's model of a record the answer gives field for field (a robot or store
    dataclass written out by ``asdict``/``to_dict``), so that its shape is written once: the
    dataclass's fields in their order and with their types, every one required (an answer
    gives every field); ``descriptions`` per field; ``replaced`` fields
    (``field=(type, FieldInfo)``)."""
    hints = get_type_hints(record)
    descriptions = descriptions or {}
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(record):
        fields[f.name] = replaced.get(f.name) or (hints[f.name], Field(description=descriptions.get(f.name)))
    return create_model(name, __base__=Out, __doc__=doc, __module__=__name__, **fields)


def answer_of(request: type[In], name: str, *, doc: str | None = None,
              optional: tuple[str, ...] = (), not_null: tuple[str, ...] = (),
              **replaced: Any) -> type[Out]:
    """The answer's model of a request shape, so that each shape is written once: the
    request model's fields and descriptions, without its bounds (an answer, e.g. a plan
    the console timed, is not bound by what a request may ask) and without its defaults
    (an answer gives every field); but ``optional`` fields (absent or null), ``not_null``
    ones (a request may leave them to the console; the answer says what it used) and
    ``replaced`` ones (``field=(type, FieldInfo)``)."""
    fields: dict[str, Any] = {}
    for field, info in request.model_fields.items():
        if field in replaced:
            fields[field] = replaced[field]
            continue
        tp = _unbounded(info.annotation)
        if field in not_null:
            tp = functools.reduce(operator.or_, (a for a in get_args(tp) if a is not NoneType))
        if field in optional:
            fields[field] = (tp | None, Field(None, description=info.description))
        else:
            fields[field] = (tp, Field(description=info.description))
    return create_model(name, __base__=Out, __doc__=doc, __module__=request.__module__, **fields)


class LegIn(In):
    """A patient's leg. Lengths in mm; angles in degrees (knee flexion negative)."""

    thigh_mm: float = Field(gt=0, le=2000, description="hip axis to knee axis, mm")
    shank_mm: float = Field(gt=0, le=2000, description="knee axis to ankle axis, mm")
    hip_min_deg: float = Field(ge=-180, le=180)
    hip_max_deg: float = Field(ge=-180, le=180)
    knee_min_deg: float = Field(ge=-180, le=0, description="most flexed knee angle (negative)")
    knee_max_deg: float = Field(ge=-180, le=0, description="least flexed knee angle")
    ankle_min_deg: float | None = Field(None, ge=-90, le=90)
    ankle_max_deg: float | None = Field(None, ge=-90, le=90)
    body_mass_kg: float | None = Field(None, ge=20, le=250)
    posture: Literal["sitting", "lying"] | None = None
    side: Literal["left", "right"] | None = None
    backrest_deg: float | None = Field(None, ge=90, le=180,
                                       description="trunk angle from +x; posture default")
    safety_angle_deg: float | None = Field(None, ge=0, le=90,
                                           description="minimum thigh-trunk angle; posture default")
    end_point: Literal["ankle", "pedal"] | None = Field(
        None, description="the tracked end point: 'ankle' (default) or 'pedal', pedal_offset_mm "
        "beyond the ankle along the crus (seed 000 section 4.1)")
    pedal_offset_mm: float | None = Field(
        None, gt=0, le=2000, description="ankle axis to pedal along the crus, mm (end_point "
        "'pedal' only); default the middle of the device's ankle height range, checked against it")


class LegRequest(In):
    leg: LegIn
    device: str | None = DEVICE_FIELD


# -- health and devices ------------------------------------------------------------------

class NoteOut(Out):
    """A note in words (``message``, English) and as a ``code`` with its numbers."""

    code: str
    #: open: the numbers and names differ per code (see each answer's list of codes)
    params: dict[str, Any]
    message: str


class HealthOut(Out):
    status: Literal["ok"]
    version: str
    token_required: bool = Field(description="changes need 'Authorization: Bearer <token>' "
                                 "(remote mode)")
    warnings: list[str] = Field(default_factory=list,
                                description="problems the console works around, e.g. a user "
                                "device file that was skipped")
    warning_items: list[NoteOut] = Field(default_factory=list, description=(
        "the warnings as codes (device_file_unreadable: file; device_file_invalid: file, "
        "field; device_file_not_a_device: file): a page says them from its catalogue's "
        "note.<code>"))


class ViewerAccessOut(Out):
    token_required: bool
    cookie_set: bool = Field(description="whether the viewer cookie was set (remote mode only)")


class RangeOut(Out):
    min: float
    max: float


class LimitOut(Out):
    value: float
    assumed: bool
    basis: str | None = None


class JointOut(Out):
    min_deg: float
    max_deg: float
    max_torque_nm: LimitOut
    max_speed_dps: LimitOut
    max_accel_dps2: LimitOut


class ActuatorsOut(Out):
    """The device file's ``actuators`` block as written there: ``kind`` (``escm``: the
    hip and knee eccentric slider-crank lead screws of seed 000, with their ``hip`` and
    ``knee`` figures in mm, deg and N; ``motor``: joint motors).  Open beyond ``kind``: a
    user's device file may give any figure, as a number or as ``{value, assumed, basis}``."""

    model_config = ConfigDict(extra="allow")

    kind: str = Field(description="escm or motor")


class DevicePostureOut(Out):
    """A posture's backrest and thigh-trunk safety angle; hip flexion is capped at
    backrest - safety."""

    backrest_deg: LimitOut = Field(description="trunk angle from +x, deg")
    safety_angle_deg: LimitOut = Field(description="minimum thigh-trunk angle, deg")
    hip_cap_deg: float = Field(description="backrest - safety: the hip's highest angle, deg")
    assumed: bool = Field(description="either angle is an assumption, not a published figure")


class DevicePosturesOut(Out):
    sitting: DevicePostureOut
    lying: DevicePostureOut


class DeviceOut(Out):
    id: str
    name: str
    source: str
    thigh_mm: RangeOut
    shank_mm: RangeOut
    lengths_assumed: bool
    joints: dict[str, JointOut]
    actuators: ActuatorsOut
    links: dict[str, LimitOut]
    posture: DevicePosturesOut | None = None
    ankle_height_mm: RangeOut | None = Field(
        None, description="ankle axis to pedal (seed 000 Table 1), the range of a leg's "
        "pedal_offset_mm; only for a device that gives it")


# -- workspace ---------------------------------------------------------------------------

class ArcOut(Out):
    name: Literal["S1", "S2", "S3", "S4"]
    center_mm: list[float]
    radius_mm: float
    start_deg: float
    end_deg: float
    about: Literal["hip", "knee"]


class EffectiveLimitsOut(Out):
    hip_min_deg: float
    hip_max_deg: float
    knee_min_deg: float
    knee_max_deg: float
    hip_capped_by_posture: bool


class WorkspacePostureOut(Out):
    """The posture the hip cap comes from."""

    posture: Literal["sitting", "lying"]
    backrest_deg: float = Field(description="trunk angle from +x, deg")
    safety_angle_deg: float = Field(description="minimum thigh-trunk angle, deg")
    hip_cap_deg: float = Field(description="backrest - safety: the hip's highest angle, deg")
    capped: bool = Field(description="the cap lowered the patient's hip_max_deg")
    assumed: bool = Field(description="either angle is an assumption, not a published figure")
    basis: str = Field(description="where the assumed angles come from; empty when none is")


class WorkspaceOut(Out):
    device: str
    arcs: list[ArcOut]
    outline_mm: list[list[float]]
    area_mm2: float
    corners_mm: dict[str, list[float]]
    effective: EffectiveLimitsOut
    posture: WorkspacePostureOut | None = None
    notes: list[str]
    note_items: list[NoteOut] = Field(default_factory=list, description=(
        "the notes as codes: a page says them from its catalogue's note.<code>"))


class ContainsRequest(LegRequest):
    points_mm: list[PointMm] = Field(max_length=200_000)


class ContainsOut(Out):
    inside: list[bool]
    hip_deg: list[float | None]
    knee_deg: list[float | None]


# -- mechanisms --------------------------------------------------------------------------

class HipMechanismRequest(In):
    """Hip ESCM (seed 000 Fig. 2b). Defaults: the optimised orthosis-2014 design."""

    a1_mm: float = Field(150.0, ge=1, le=1000)
    b1_mm: float = Field(158.0, ge=1, le=1000)
    r1_mm: float = Field(200.0, ge=1, le=1000)
    beta1_deg: float = Field(150.0, ge=110, le=180,
                             description="angle C1E1-C1B1; at least the 110 deg B1D1-D1C1 angle")
    force_n: float = Field(1000.0, gt=0, le=1e5)
    hip_min_deg: float = Field(0.0, ge=-90, le=180)
    hip_max_deg: float = Field(70.0, ge=-90, le=180)
    step_deg: float = Field(1.0, ge=0.01, le=90)


class DriveOut(Out):
    belt_ratio: LimitOut = Field(description="r_belt, nut over motor (belt wheel diameters)")
    lead_mm: LimitOut = Field(description="lead screw lead e, mm")


class HipMechanismOut(Out):
    hip_deg: list[float]
    lever_mm: list[float]
    torque_nm: list[float]
    screw_mm: list[float]
    transmission_ratio: list[float]
    drive: DriveOut | None = Field(None, description="the drive figures the transmission "
                                   "ratio uses (orthosis-2014's file)")
    torque_min_nm: float
    torque_max_nm: float
    lever_min_mm: float
    screw_min_mm: float
    screw_max_mm: float
    exact: dict[str, float]


class KneeMechanismRequest(In):
    """Knee ESCM (seed 000 Fig. 4). Defaults: the optimised orthosis-2014 design."""

    a2_mm: float = Field(94.0, ge=1, le=1000)
    b2_mm: float = Field(77.0, ge=1, le=1000)
    beta2_deg: float = Field(66.0, gt=0, lt=180)
    c2_mm: float = Field(100.0, ge=1, le=1000)
    thigh_mm: float = Field(400.0, gt=0, le=2000)
    screw_length_mm: float = Field(270.0, gt=0, le=2000)
    force_n: float = Field(1000.0, gt=0, le=1e5)
    knee_min_deg: float = Field(-130.0, ge=-180, le=0)
    knee_max_deg: float = Field(-10.0, ge=-180, le=0)
    step_deg: float = Field(1.0, ge=0.01, le=90)


class KneeMechanismOut(Out):
    knee_deg: list[float]
    d2_mm: list[float]
    screw_mm: list[float]
    torque_nm: list[float]
    d2_min_mm: float
    d2_max_mm: float
    screw_min_mm: float
    screw_max_mm: float
    torque_min_nm: float
    torque_max_nm: float
    exact: dict[str, float]


# -- plans -------------------------------------------------------------------------------

class CirclesRequest(LegRequest):
    min_radius_mm: float = Field(50.0, gt=0, le=2000)
    radius_step_mm: float = Field(5.0, gt=0, le=2000)


class CircleOut(Out):
    center_mm: list[float]
    radius_mm: float
    touches: list[str]


class LargestCircleOut(CircleOut):
    domain: str | None


class CirclesOut(Out):
    domains: dict[str, list[CircleOut]]
    largest: LargestCircleOut


class LinesRequest(LegRequest):
    angle_min_deg: float = Field(-60.0, ge=-360, le=360)
    angle_max_deg: float = Field(60.0, ge=-360, le=360)
    angle_step_deg: float = Field(5.0, gt=0, le=360)
    min_length_mm: float = Field(50.0, ge=0, le=5000)
    anywhere: bool = Field(False, description="also find the longest segment that fits anywhere")


class LineOut(Out):
    angle_deg: float
    start_mm: list[float]
    end_mm: list[float]
    length_mm: float
    exits_through: str


class RejectedLineOut(Out):
    angle_deg: float
    length_mm: float
    reason: str


class LinesOut(Out):
    start_mm: list[float]
    lines: list[LineOut]
    longest: LineOut | None
    rejected: list[RejectedLineOut]
    longest_anywhere: LineOut | None = None


# -- trajectories and validation ---------------------------------------------------------

Seconds = Annotated[float, Field(ge=MIN_TIME_S, le=MAX_TIME_S,
                                  description=f"seconds, {MIN_TIME_S:g}..{MAX_TIME_S:g}")]
Cycles = Annotated[int, Field(ge=1, le=MAX_CYCLES)]
SampleHz = Annotated[float, Field(ge=MIN_SAMPLE_HZ, le=MAX_SAMPLE_HZ,
                                  description="density of the returned samples only (the checks "
                                  "are continuous in time)")]


class FootAngleIn(In):
    """The foot kept at a chosen angle to the floor while hip and knee move."""

    mode: Literal["foot_angle"]
    foot_deg: float = Field(ge=-90, le=90, description="the foot's angle to the floor, toes up "
                            "positive, -90..90 deg (0: flat)")


class FlexionIn(In):
    """A dorsi/plantar-flexion exercise on the trajectory's time base:
    ``center - amplitude cos(2 pi cycles t / T)`` over the whole motion."""

    mode: Literal["flexion"]
    amplitude_deg: float = Field(gt=0, le=90, description="half the swing, 0 < A <= 90 deg")
    center_deg: float = Field(0.0, ge=-90, le=90, description="the middle of the swing, deg")
    cycles: int = Field(1, ge=1, le=1000, description="whole flexion cycles over the motion")


AnkleIn = Annotated[FootAngleIn | FlexionIn, Field(discriminator="mode")]
ANKLE_FIELD_DESCRIPTION = ("optional ankle profile moved with the leg (validated against the "
                           "ankle's range, speed, acceleration and torque); absent: the ankle "
                           "held at 0")


class CircleIn(In):
    kind: Literal["circle"]
    center_mm: PointMm = Field(description="[x, y], mm")
    radius_mm: float = Field(gt=0, le=MAX_RADIUS_M * 1e3, description="mm")
    period_s: Seconds
    cycles: Cycles = Field(1, description="laps")
    start_angle_deg: float | None = Field(None, ge=-360, le=360,
                                          description="where the lap starts, deg from +x")
    direction: Literal["ccw", "cw"] | None = None
    ramp_s: float | None = Field(None, ge=0, le=MAX_TIME_S,
                                 description="speed ramp at the start and end, s")
    ankle: AnkleIn | None = Field(None, description=ANKLE_FIELD_DESCRIPTION)


class LineIn(In):
    kind: Literal["line"]
    start_mm: PointMm = Field(description="[x, y], mm")
    end_mm: PointMm = Field(description="[x, y], mm")
    duration_s: Seconds = Field(description="one whole out-and-back, s")
    cycles: Cycles = Field(1, description="out-and-backs")
    ankle: AnkleIn | None = Field(None, description=ANKLE_FIELD_DESCRIPTION)


class FreeformIn(In):
    kind: Literal["freeform"]
    waypoints_mm: list[PointMm] = Field(min_length=2, max_length=MAX_WAYPOINTS,
                                        description="[[x, y], ...], mm")
    duration_s: Seconds
    closed: bool = Field(False, description="returns to the first waypoint (periodic)")
    cycles: Cycles = Field(1, description="passes")
    ramp_s: float | None = Field(None, ge=0, le=MAX_TIME_S, description="closed curves only: "
                                 "speed ramp at the start and end, s")
    ankle: AnkleIn | None = Field(None, description=ANKLE_FIELD_DESCRIPTION)


class SamplesIn(In):
    kind: Literal["samples"]
    t_s: list[Annotated[float, Field(ge=-1e6, le=1e6)]] = Field(
        min_length=2, max_length=MAX_GIVEN_SAMPLES, description="sample times, s")
    points_mm: list[PointMm] = Field(min_length=2, max_length=MAX_GIVEN_SAMPLES,
                                     description="[[x, y], ...] per sample, mm")
    ankle: AnkleIn | None = Field(None, description=ANKLE_FIELD_DESCRIPTION)


TrajectoryIn = Annotated[CircleIn | LineIn | FreeformIn | SamplesIn, Field(discriminator="kind")]


class LimitsIn(In):
    """Limits a request may tighten (never loosen past the device's)."""

    margin_deg: float | None = Field(None, ge=0, le=30,
                                     description="kept inside the patient's ROM, deg")
    hip_max_speed_dps: float | None = Field(None, gt=0, le=10_000, description="deg/s")
    knee_max_speed_dps: float | None = Field(None, gt=0, le=10_000, description="deg/s")
    ankle_max_speed_dps: float | None = Field(None, gt=0, le=10_000, description="deg/s")
    hip_max_accel_dps2: float | None = Field(None, gt=0, le=1e6, description="deg/s^2")
    knee_max_accel_dps2: float | None = Field(None, gt=0, le=1e6, description="deg/s^2")
    ankle_max_accel_dps2: float | None = Field(None, gt=0, le=1e6, description="deg/s^2")
    hip_max_torque_nm: float | None = Field(None, gt=0, le=10_000, description="N m")
    knee_max_torque_nm: float | None = Field(None, gt=0, le=10_000, description="N m")
    ankle_max_torque_nm: float | None = Field(None, gt=0, le=10_000, description="N m")
    screw_max_speed_mm_s: float | None = Field(None, gt=0, le=10_000, description="lead-screw "
                                               "speed, mm/s; null without lead screws")
    singularity_warn_deg: float | None = Field(None, ge=0, le=45, description="warn this close "
                                               "to the straight knee, deg")
    max_step_mm: float | None = Field(None, ge=0.01, le=100, description="largest end-point step "
                                      "between consecutive given samples (kind samples), mm")


class ValidateRequest(LegRequest):
    trajectory: TrajectoryIn
    limits: LimitsIn | None = None
    sample_hz: SampleHz = 100.0
    include_samples: bool = True


CheckOut = record_out(Check, "CheckOut")


class ViolationOut(Out):
    check: str
    t_s: float
    index: int
    start_s: float
    end_s: float
    start_index: int
    end_index: int
    value: float | None
    limit: float
    unit: str
    joint: str | None
    message: str
    code: str = Field("", description="what is wrong as a code (above_max, below_min, "
                                      "speed_over, ...; empty when none): a page says it from "
                                      "its catalogue's violation.<code>")
    #: open: the numbers differ per code
    params: dict[str, Any] = Field(default_factory=dict, description=(
        "the code's numbers in REST units (angle_deg, limit_dps, by_mm, t_s, joint ...)"))


class CheckedOut(Out):
    """How the motion was checked over continuous time (``robot.validation.motion``)."""

    continuous: bool = Field(description="checked over continuous time, not only at the "
                             "returned samples (always true at this interface)")
    proven: bool = Field(description="the bound between check points is proven (false: "
                         "estimated)")
    points: int = Field(description="internal check points, count")
    refined_points: int = Field(description="check points added where a limit was close, count")
    spans: int = Field(description="spans the motion was cut into, count")
    checked_s: float = Field(description="time checked, s (periodic repetitions once)")
    motion_s: float = Field(description="duration of the whole motion, s")
    max_cell_s: float = Field(description="largest interval between two check points, s")
    returned_samples: int = Field(description="samples returned in `samples`, count")
    bound: str = Field(description="the bound used between check points, in words")
    ankle: str | None = Field(None, description="with an ankle profile only: how the ankle "
                              "was checked, in words")


class ValidationSamplesOut(Out):
    """The sampled motion at ``sample_hz``, one value per sample; ``null`` where the leg
    cannot reach the point (no joint angles there)."""

    t_s: list[float] = Field(description="sample times, s")
    points_mm: list[list[float]] = Field(description="end point [x, y] per sample, mm")
    hip_deg: list[float | None] = Field(description="hip angle, deg")
    knee_deg: list[float | None] = Field(description="knee angle, deg (flexion negative)")
    hip_dps: list[float | None] = Field(description="hip speed, deg/s")
    knee_dps: list[float | None] = Field(description="knee speed, deg/s")
    hip_dps2: list[float | None] = Field(description="hip acceleration, deg/s^2")
    knee_dps2: list[float | None] = Field(description="knee acceleration, deg/s^2")
    hip_torque_nm: list[float | None] = Field(description="hip torque, N m")
    knee_torque_nm: list[float | None] = Field(description="knee torque, N m")
    ankle_torque_nm: list[float | None] = Field(description="ankle torque, N m")
    violating: list[bool] = Field(description="the sample fails an error-severity check")
    ankle_deg: list[float | None] | None = Field(
        None, description="with trajectory.ankle only: ankle angle, deg (dorsiflexion positive)")
    ankle_dps: list[float | None] | None = Field(
        None, description="with trajectory.ankle only: ankle speed, deg/s")
    ankle_dps2: list[float | None] | None = Field(
        None, description="with trajectory.ankle only: ankle acceleration, deg/s^2")
    hip_screw_mm: list[float | None] | None = Field(
        None, description="lead-screw devices only: hip screw length, mm")
    knee_screw_mm: list[float | None] | None = Field(
        None, description="lead-screw devices only: knee screw length, mm")
    knee_d2_mm: list[float | None] | None = Field(
        None, description="lead-screw devices only: knee slider position d2, mm")
    hip_screw_mm_s: list[float | None] | None = Field(
        None, description="lead-screw devices only: hip screw speed, mm/s")
    knee_screw_mm_s: list[float | None] | None = Field(
        None, description="lead-screw devices only: knee screw speed, mm/s")
    hip_screw_force_n: list[float | None] | None = Field(
        None, description="lead-screw devices only: hip screw force, N")
    knee_screw_force_n: list[float | None] | None = Field(
        None, description="lead-screw devices only: knee screw force, N")


LimitsUsedOut = answer_of(LimitsIn, "LimitsUsedOut", doc=(
    "The limits a validation used, in REST units (``null``: none applies, e.g. no lead\n"
    "screw to limit)."))


class ValidationOut(Out):
    valid: bool
    duration_s: float
    n_samples: int
    checked: CheckedOut = Field(description="how the motion was checked over continuous "
                                "time: internal check points, spans, largest cell, the bound "
                                "between points")
    checks: list[CheckOut]
    violations: list[ViolationOut]
    limits: LimitsUsedOut = Field(description="the limits the motion was checked against "
                                  "(the device's, tightened by the request)")
    samples: ValidationSamplesOut | None = Field(description="the sampled motion; null when "
                                                 "include_samples is false")


# -- trajectories as answered (a plan the console made: REST units, as a request gives them)

FootAngleOut = answer_of(FootAngleIn, "FootAngleOut")
FlexionOut = answer_of(FlexionIn, "FlexionOut")
AnkleOut = Annotated[FootAngleOut | FlexionOut, Field(discriminator="mode")]
ANKLE_OUT_DESCRIPTION = "the request's ankle profile, kept with the new timing (absent: none)"
_ANKLE_OUT = (AnkleOut | None, Field(None, description=ANKLE_OUT_DESCRIPTION))

#: a request may leave where a circle starts, its direction and ramp to the console; an
#: answer says what was used
CircleTrajectoryOut = answer_of(CircleIn, "CircleTrajectoryOut", ankle=_ANKLE_OUT,
                                not_null=("start_angle_deg", "direction", "ramp_s"))
LineTrajectoryOut = answer_of(LineIn, "LineTrajectoryOut", ankle=_ANKLE_OUT)
#: ramp_s: closed curves only
FreeformTrajectoryOut = answer_of(FreeformIn, "FreeformTrajectoryOut", ankle=_ANKLE_OUT,
                                  optional=("ramp_s",))
SamplesTrajectoryOut = answer_of(SamplesIn, "SamplesTrajectoryOut", ankle=_ANKLE_OUT)
TrajectoryOut = Annotated[CircleTrajectoryOut | LineTrajectoryOut | FreeformTrajectoryOut
                          | SamplesTrajectoryOut, Field(discriminator="kind")]


class SamplesKindOut(Out):
    """Given samples, by kind only (their points are the request's)."""

    kind: Literal["samples"]
    ankle: AnkleOut | None = Field(None, description=ANKLE_OUT_DESCRIPTION)


#: a trajectory as a run, a simulation or a demonstration names it (given samples by kind)
RunTrajectoryOut = Annotated[CircleTrajectoryOut | LineTrajectoryOut | FreeformTrajectoryOut
                             | SamplesKindOut, Field(discriminator="kind")]


class FreeformRequest(In):
    waypoints_mm: list[PointMm] = Field(min_length=2, max_length=MAX_WAYPOINTS)
    duration_s: Seconds
    closed: bool = False
    sample_hz: SampleHz = 100.0
    leg: LegIn | None = None
    device: str | None = DEVICE_FIELD


class LeaveOut(Out):
    """A stretch of the returned samples outside the workspace."""

    t_s: float = Field(description="its first sample's time, s")
    until_s: float = Field(description="its last sample's time, s")
    index: int = Field(description="its first sample's index")
    point_mm: list[float] = Field(description="its first sample's point [x, y], mm")


class FreeformOut(Out):
    t_s: list[float]
    points_mm: list[list[float]]
    velocity_mm_s: list[list[float]]
    knots_s: list[float]
    inside: bool | None
    leaves: list[LeaveOut] | None = Field(description="with a leg: the stretches of the "
                                          "returned samples outside the workspace (at most "
                                          "20); null without a leg")


class FitRequest(LegRequest):
    waypoints_mm: list[PointMm] = Field(min_length=2, max_length=MAX_WAYPOINTS)
    closed: bool = False
    margin_mm: float = Field(10.0, ge=0, le=200)


class FitOut(Out):
    waypoints_mm: list[list[float]]
    scale: float
    shift_mm: list[float]
    changed: bool
    inside: bool


class FastestRequest(ValidateRequest):
    max_duration_s: float = Field(600.0, gt=0, le=3600)
    timing: Literal["uniform", "time-optimal"] = Field(
        "uniform", description="uniform: the given timing played faster or slower as a whole "
        "(constant speed stays constant); time-optimal: the speed along the path varies, "
        "toppra under every limit with the headroom, jerk bounded, validated")
    headroom: float = Field(0.10, ge=0.0, lt=0.5, description="time-optimal: fraction of each "
                            "speed, acceleration and torque limit the planner leaves free")
    jerk_window_s: float | None = Field(None, gt=0.0, le=2.0, description="time-optimal: the "
                                        "averaging window of the time law (jerk <= 2 max "
                                        "path acceleration / window); default 2 % of the "
                                        "duration, 0.04..0.08 s")


class FastestOut(Out):
    feasible: bool
    field: str
    value_s: float | None
    trajectory: TrajectoryOut | None = Field(description="the trajectory with the answered "
                                             "timing (a time-optimal one as samples); null "
                                             "when none is feasible")
    reason: str
    #: the reason as a catalogue code (``fastest.<code>``) and its parameters (seconds,
    #: check names), which the pages say in their language; ``reason`` stays English
    reason_code: str | None = None
    #: open: the numbers differ per reason_code
    reason_params: dict[str, Any] = Field(default_factory=dict, description="the reason "
                                          "code's numbers (s) and check names")
    validation: ValidationOut | None
    timing: Literal["uniform", "time-optimal"] = "uniform"
    method: Literal["uniform", "time-optimal"] | None = None
    duration_s: float | None = None
    uniform_duration_s: float | None = None
    max_jerk_mm_s3: float | None = None
    jerk_window_s: float | None = None


class PlaybackRequest(ValidateRequest):
    speed: float = Field(1.0, ge=MIN_SPEED, le=MAX_SPEED)
    loop: bool = False
    include_samples: bool = False
    patient_id: int | None = Field(None, ge=1)
    plan_id: int | None = Field(None, ge=1)
