"""The request and answer schemas of the ankle trainer's exercises (``POST
/api/ankle/validate``, ``/trainer-map``, ``/playback``): degrees, seconds, units of a1."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag

from robot import ankle
from robot.ankle import exercises as ax
from robot.ankle import lift as al
from robot.ankle import validation as av
from robot.bounds import MAX_SPEED, MIN_SPEED

from .schemas import In, Out, answer_of
from .schemas_design import Lambdas

Deg = Annotated[float, Field(ge=-90, le=90)]
PairDeg = Annotated[list[Deg], Field(min_length=2, max_length=2,
                                     description="[theta_deg, psi_deg]")]
RadiiDeg = Annotated[list[Annotated[float, Field(ge=0, le=90)]],
                     Field(min_length=2, max_length=2, description="[theta_deg, psi_deg] semi-axes")]
Seconds = Annotated[float, Field(ge=0.01, le=3600)]
Cycles = Annotated[int, Field(ge=1, le=1000)]
TABLE2 = list(ankle.TABLE2_LAMBDAS)


class AnkleRomIn(In):
    """The patient's ankle range of motion on the trainer (deg)."""

    psi_min_deg: Deg = Field(-20.0, description="inversion/eversion psi, signs as seed 003 eq. 1")
    psi_max_deg: Deg = 20.0
    theta_min_deg: Deg = Field(-40.0, description="plantar/dorsiflexion theta, signs as seed 003 eq. 1")
    theta_max_deg: Deg = 40.0


class AnkleEllipseIn(In):
    kind: Literal["ellipse"]
    center_deg: PairDeg = Field(description="[theta_deg, psi_deg] of the centre")
    radii_deg: RadiiDeg
    period_s: Seconds = Field(description="one lap, s")
    cycles: Cycles = 1
    start_angle_deg: float = Field(0.0, ge=-360, le=360)
    direction: Literal["ccw", "cw"] = "ccw"
    ramp_s: float | None = Field(None, ge=0, le=3600,
                                 description="speed ramp at the start and end, s")


class AnkleLineIn(In):
    kind: Literal["line"]
    start_deg: PairDeg
    end_deg: PairDeg
    duration_s: Seconds = Field(description="one whole out-and-back, s")
    cycles: Cycles = 1


class AnkleFreeformIn(In):
    kind: Literal["freeform"]
    waypoints_deg: list[PairDeg] = Field(min_length=2, max_length=10_000,
                                         description="[[theta_deg, psi_deg], ...]")
    duration_s: Seconds = Field(description="one pass, s")
    closed: bool = False
    cycles: Cycles = 1


class AnkleSamplesIn(In):
    kind: Literal["samples"] = "samples"
    theta_deg: list[Deg] = Field(min_length=2, max_length=ax.MAX_SAMPLES)
    psi_deg: list[Deg] = Field(min_length=2, max_length=ax.MAX_SAMPLES)
    t_s: list[Annotated[float, Field(ge=-1e6, le=1e6)]] | None = Field(
        None, min_length=2, max_length=ax.MAX_SAMPLES,
        description="sample times; default 1/sample_hz apart")


def _kind(v: Any) -> str:
    if isinstance(v, dict):
        return v.get("kind", "samples") if isinstance(v.get("kind", "samples"), str) else "?"
    return getattr(v, "kind", "samples")


AnkleTrajectoryIn = Annotated[
    Annotated[AnkleEllipseIn, Tag("ellipse")] | Annotated[AnkleLineIn, Tag("line")]
    | Annotated[AnkleFreeformIn, Tag("freeform")] | Annotated[AnkleSamplesIn, Tag("samples")],
    Discriminator(_kind, custom_error_type="trajectory_kind",
                  custom_error_message="kind must be 'ellipse', 'line', 'freeform' or "
                                       "'samples' (the default when theta_deg/psi_deg are given)"),
]


LiftR = Annotated[float, Field(ge=0, le=al.R_MAX, description="lift r, units of a1")]


class AnkleLiftConstantIn(In):
    """The lift held at ``r`` (as ``r`` does, but checked against eq. 9's range too)."""

    kind: Literal["constant"]
    r: LiftR


class AnkleLiftSweepIn(In):
    """A minimum-jerk lift from ``r_from`` to ``r_to`` over the exercise's whole duration:
    out and back ``cycles`` times (``back``, the default), or one way."""

    kind: Literal["sweep"]
    r_from: LiftR
    r_to: LiftR
    back: bool = Field(True, description="return to r_from by the end (out and back)")
    cycles: Cycles = Field(1, description="out-and-backs over the exercise (back only)")


class AnkleLiftWaypointsIn(In):
    """One r per waypoint of a drawn (freeform) path, smoothed on the path's own knots."""

    kind: Literal["waypoints"]
    r: list[LiftR] = Field(min_length=2, max_length=10_000)


class AnkleLiftSamplesIn(In):
    """One r per given sample (a ``samples`` trajectory)."""

    kind: Literal["samples"]
    r: list[LiftR] = Field(min_length=2, max_length=ax.MAX_SAMPLES)


def _lift_kind(v: Any) -> str:
    if isinstance(v, dict):
        return v.get("kind") if isinstance(v.get("kind"), str) else "?"
    return getattr(v, "kind", "?")


AnkleLiftIn = Annotated[
    Annotated[AnkleLiftConstantIn, Tag("constant")] | Annotated[AnkleLiftSweepIn, Tag("sweep")]
    | Annotated[AnkleLiftWaypointsIn, Tag("waypoints")] | Annotated[AnkleLiftSamplesIn, Tag("samples")],
    Discriminator(_lift_kind, custom_error_type="lift_kind",
                  custom_error_message="kind must be 'constant', 'sweep', 'waypoints' or 'samples'"),
]


class AnkleValidateRequest(In):
    lambdas: Lambdas = Field(default_factory=lambda: list(TABLE2),
                             description="lambda1..lambda6 (eq. 23); default Table 2")
    r: float | None = Field(None, ge=0, le=100, description="lift: translation along the "
                            "P joint in units of a1; default the middle of eq. 9's range")
    trajectory: AnkleTrajectoryIn
    k_min: float = Field(av.DEFAULT_K_MIN, ge=0, le=1, description="lowest allowed k")
    max_speed_dps: float = Field(av.DEFAULT_MAX_SPEED_DPS, gt=0, le=1000,
                                 description="fastest allowed plate rotation, each of theta and "
                                 "psi (deg/s; the default is an assumed console default)")
    max_accel_dps2: float = Field(av.DEFAULT_MAX_ACCEL_DPS2, gt=0, le=100000,
                                  description="largest allowed plate angular acceleration, each "
                                  "of theta and psi (deg/s^2; an assumed console default)")
    rom: AnkleRomIn | None = None
    sample_hz: float = Field(ax.DEFAULT_SAMPLE_HZ, ge=1, le=1000)
    include_geometry: bool = Field(False, description="joint centres for drawing the "
                                   "mechanism at every sample")
    lift: AnkleLiftIn | None = Field(None, description="the lift r along the exercise "
                                     "(constant, a sweep, per waypoint or per sample; units "
                                     "of a1), checked at every instant at its own r: within "
                                     "eq. 9's range, its speed and acceleration within the "
                                     "limits; instead of r")
    a1_mm: float = Field(al.DEFAULT_A1_MM, ge=al.A1_MM_RANGE[0], le=al.A1_MM_RANGE[1],
                         description="the absolute size: a1, the RRR limbs' platform radius "
                         "(mm). ASSUMED 70 by default: " + al.A1_MM_BASIS)
    max_lift_speed_mm_s: float = Field(al.DEFAULT_MAX_LIFT_SPEED_MM_S, gt=0,
                                       le=al.DEFAULT_MAX_LIFT_SPEED_MM_S,
                                       description="fastest allowed lift (mm/s); the default "
                                       "is an assumed console limit a request may only tighten")
    max_lift_accel_mm_s2: float = Field(al.DEFAULT_MAX_LIFT_ACCEL_MM_S2, gt=0,
                                        le=al.DEFAULT_MAX_LIFT_ACCEL_MM_S2,
                                        description="largest allowed lift acceleration "
                                        "(mm/s^2); an assumed console limit a request may "
                                        "only tighten")


class AnkleCheckOut(Out):
    """One check of the ankle trainer over every sample."""

    name: str = Field(description="rom, ik, k_min, speed, acceleration, lift, lift_speed, ...")
    ok: bool
    worst: float | None = Field(description="the worst value met, in `unit` (deg beyond the "
                                "ROM, r beyond the reachable interval in units of a1, the "
                                "lowest k, ...)")
    limit: float | None = Field(description="the bound `worst` is compared with, in `unit`")
    unit: str
    count: int = Field(description="failing samples, count")
    first_index: int | None = Field(description="the first failing sample's index")
    first_violation_s: float | None = Field(description="the first failing sample's time, s")
    description: str = Field(description="the check in words")


class AnkleViolationOut(Out):
    """A stretch of failing samples ``index..end_index`` (inclusive), at its worst sample
    ``worst_index``."""

    check: str
    index: int = Field(description="the stretch's first sample")
    end_index: int = Field(description="the stretch's last sample")
    count: int = Field(description="samples in the stretch")
    worst_index: int = Field(description="the stretch's worst sample")
    t_s: float = Field(description="the stretch's first instant, s")
    end_t_s: float = Field(description="the stretch's last instant, s")
    value: float | None = Field(description="the worst value, in params.unit")
    limit: float | None = Field(description="the bound, in params.unit")
    message: str = Field(description="what is wrong, in words (English)")
    code: str = Field(description="what is wrong as a code: a page says it from its "
                      "catalogue's ankle.viol.<code> (rom, ik, ik_none, k_min, speed, "
                      "acceleration, lift, lift_speed, lift_acceleration, uncertified)")
    #: open: the numbers differ per ``code`` (t0, t1, t, theta_deg, psi_deg, r, value,
    #: limit, unit and the check's own: lo, hi, axis, the ROM's bounds, r_mm ...)
    params: dict[str, Any] = Field(description="the code's numbers (t0, t1, t s; theta_deg, "
                                   "psi_deg deg; r units of a1; value, limit, unit; and the "
                                   "check's own, e.g. lo, hi, axis, r_mm)")


LiftList = list[float | None]


class AnkleSamplesOut(Out):
    """The exercise at every sample; ``null`` where a value does not exist there (the
    mechanism does not assemble, no reachable lift)."""

    t_s: list[float] = Field(description="sample times, s")
    theta_deg: list[float] = Field(description="plantar/dorsiflexion theta, deg")
    psi_deg: list[float] = Field(description="inversion/eversion psi, deg")
    k: list[float | None] = Field(description="transmission index k (eq. 21-22), 0..1")
    case: list[int] = Field(description="which inverse-kinematics case gives k")
    ok: list[bool] = Field(description="the sample passes every check")
    rom_ok: list[bool] = Field(description="inside the patient's range of motion")
    reachable: list[bool] = Field(description="the inverse kinematics has a solution at r")
    k_ok: list[bool] = Field(description="k at least k_min")
    reason: list[str | None] = Field(description="why the sample fails; null when it passes")
    alpha1_deg: list[float | None] = Field(description="limb 1 joint angle, deg")
    q2: list[float | None] = Field(description="limb 2 length, units of a1")
    alpha3_deg: list[float | None] = Field(description="limb 3 joint angle, deg")
    q4: list[float | None] = Field(description="limb 4 length, units of a1")
    alpha1_dps: list[float | None] = Field(description="limb 1 joint speed, deg/s")
    q2_per_s: list[float | None] = Field(description="limb 2 speed, units of a1 per s")
    alpha3_dps: list[float | None] = Field(description="limb 3 joint speed, deg/s")
    q4_per_s: list[float | None] = Field(description="limb 4 speed, units of a1 per s")
    r_reachable_min: list[float | None] = Field(description="lowest lift that reaches the "
                                                "pose, units of a1; null: none")
    r_reachable_max: list[float | None] = Field(description="highest lift that reaches the "
                                                "pose, units of a1; null: none")
    r: LiftList | None = Field(None, description="in mm answers only: the lift, units of a1")
    r_mm: LiftList | None = Field(None, description="in mm answers only: the lift, mm")
    q2_mm: LiftList | None = Field(None, description="in mm answers only: limb 2 length, mm")
    q4_mm: LiftList | None = Field(None, description="in mm answers only: limb 4 length, mm")
    q2_mm_s: LiftList | None = Field(None, description="in mm answers only: limb 2 speed, mm/s")
    q4_mm_s: LiftList | None = Field(None, description="in mm answers only: limb 4 speed, mm/s")
    r_reachable_min_mm: LiftList | None = Field(None, description="in mm answers only: "
                                                "r_reachable_min, mm")
    r_reachable_max_mm: LiftList | None = Field(None, description="in mm answers only: "
                                                "r_reachable_max, mm")
    r_mm_s: LiftList | None = Field(None, description="with a moving lift only: lift speed, mm/s")
    r_mm_s2: LiftList | None = Field(None, description="with a moving lift only: lift "
                                     "acceleration, mm/s^2")


AnkleEllipseOut = answer_of(AnkleEllipseIn, "AnkleEllipseOut", not_null=("ramp_s",))
AnkleLineOut = answer_of(AnkleLineIn, "AnkleLineOut")
AnkleFreeformOut = answer_of(AnkleFreeformIn, "AnkleFreeformOut")


class AnkleSamplesSpecOut(Out):
    kind: Literal["samples"]
    n: int = Field(description="samples given, count")


AnkleTrajectoryOut = Annotated[AnkleEllipseOut | AnkleLineOut | AnkleFreeformOut
                               | AnkleSamplesSpecOut, Field(discriminator="kind")]


class AnkleGeometryOut(Out):
    """Joint centres for drawing the mechanism, units of a1, base frame K (z up); ``null``
    rows where a sample does not assemble."""

    B: list[list[float | None]] = Field(description="(4, 3) base joints of limbs 1..4")
    P: list[list[list[float | None]]] = Field(description="(N, 4, 3) middle joints per sample")
    A: list[list[list[float | None]]] = Field(description="(N, 4, 3) platform joints per sample")
    O: list[list[float | None]] = Field(description="(N, 3) the platform centre O' per sample")
    axes: list[list[list[float | None]]] = Field(description="(N, 3, 3) the platform's u, v, "
                                                 "w (rows) per sample")
    lambdas: list[float] = Field(description="lambda1..lambda6 (eq. 23)")


class AnkleUnitsOut(Out):
    """The units of the answer's lift and limb lengths, in words."""

    r: str
    q2: str
    q4: str
    r_mm: str | None = None
    q2_mm: str | None = None
    q4_mm: str | None = None


class AnkleSizeOut(Out):
    a1_mm: float = Field(description="a1, the RRR limbs' platform radius, mm")
    assumed: bool = Field(description="the assumed default, not a measured size")
    basis: str


AnkleLiftConstantOut = answer_of(AnkleLiftConstantIn, "AnkleLiftConstantOut")
AnkleLiftSweepOut = answer_of(AnkleLiftSweepIn, "AnkleLiftSweepOut")
AnkleLiftWaypointsOut = answer_of(AnkleLiftWaypointsIn, "AnkleLiftWaypointsOut")
AnkleLiftSamplesOut = answer_of(AnkleLiftSamplesIn, "AnkleLiftSamplesOut", optional=("r",))
AnkleLiftOut = Annotated[AnkleLiftConstantOut | AnkleLiftSweepOut | AnkleLiftWaypointsOut
                         | AnkleLiftSamplesOut, Field(discriminator="kind")]


class AnkleLiftLimitsOut(Out):
    max_lift_speed_mm_s: float = Field(description="mm/s")
    max_lift_accel_mm_s2: float = Field(description="mm/s^2")
    assumed: bool
    basis: str


class AnkleValidateOut(Out):
    valid: bool
    r: float = Field(description="the lift, units of a1")
    r_range: list[float] = Field(description="eq. 9's range of r, units of a1")
    k_min: float
    rom: dict[str, float] = Field(description="the patient's ROM used: psi_min_deg, "
                                  "psi_max_deg, theta_min_deg, theta_max_deg")
    checks: list[AnkleCheckOut]
    violations: list[AnkleViolationOut]
    failing: list[int] = Field(description="indices of the failing samples")
    samples: AnkleSamplesOut
    trajectory: AnkleTrajectoryOut = Field(description="the exercise as made (degrees)")
    units: AnkleUnitsOut
    geometry: AnkleGeometryOut | None = Field(None, description="with include_geometry only")
    a1_mm: float | None = Field(None, description="in mm answers only (a1_mm or a lift "
                                "given): a1, mm")
    size: AnkleSizeOut | None = Field(None, description="in mm answers only")
    r_mm: float | None = Field(None, description="in mm answers only: the lift, mm")
    r_range_mm: list[float] | None = Field(None, description="in mm answers only: r_range, mm")
    lift: AnkleLiftOut | None = Field(None, description="with a moving lift only: the lift "
                                      "as given (units of a1)")
    lift_limits: AnkleLiftLimitsOut | None = Field(None, description="with a moving lift only")


class AnkleTrainerMapRequest(In):
    lambdas: Lambdas = Field(default_factory=lambda: list(TABLE2))
    r: float | None = Field(None, ge=0, le=100)
    psi_min_deg: Deg = -20.0
    psi_max_deg: Deg = 20.0
    theta_min_deg: Deg = -40.0
    theta_max_deg: Deg = 40.0
    n_psi: int = Field(41, ge=2, le=201)
    n_theta: int = Field(81, ge=2, le=401)


class AnkleTrainerMapOut(Out):
    r: float
    r_range: list[float]
    psi_deg: list[float]
    theta_deg: list[float]
    k: list[list[float | None]]
    k_min: float | None
    k_max: float | None
    unreachable: int


class AnklePlaybackRequest(AnkleValidateRequest):
    speed: float = Field(1.0, ge=MIN_SPEED, le=MAX_SPEED, allow_inf_nan=False,
                         description="playback speed factor (1 = real time)")
    loop: bool = Field(False, description="repeat until stopped")
