"""The request and answer schemas of the ankle trainer's exercises (``POST
/api/ankle/validate``, ``/trainer-map``, ``/playback``): degrees, seconds, units of a1."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag

from robot import ankle
from robot.ankle import lift as al
from robot.ankle import trainer as at
from robot.bounds import MAX_SPEED, MIN_SPEED

from .schemas import In, Out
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
    period_s: Seconds
    cycles: Cycles = 1
    start_angle_deg: float = Field(0.0, ge=-360, le=360)
    direction: Literal["ccw", "cw"] = "ccw"
    ramp_s: float | None = Field(None, ge=0, le=3600)


class AnkleLineIn(In):
    kind: Literal["line"]
    start_deg: PairDeg
    end_deg: PairDeg
    duration_s: Seconds = Field(description="one whole out-and-back")
    cycles: Cycles = 1


class AnkleFreeformIn(In):
    kind: Literal["freeform"]
    waypoints_deg: list[PairDeg] = Field(min_length=2, max_length=10_000)
    duration_s: Seconds
    closed: bool = False
    cycles: Cycles = 1


class AnkleSamplesIn(In):
    kind: Literal["samples"] = "samples"
    theta_deg: list[Deg] = Field(min_length=2, max_length=at.MAX_SAMPLES)
    psi_deg: list[Deg] = Field(min_length=2, max_length=at.MAX_SAMPLES)
    t_s: list[Annotated[float, Field(ge=-1e6, le=1e6)]] | None = Field(
        None, min_length=2, max_length=at.MAX_SAMPLES,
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
    r: list[LiftR] = Field(min_length=2, max_length=at.MAX_SAMPLES)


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
    k_min: float = Field(at.DEFAULT_K_MIN, ge=0, le=1, description="lowest allowed k")
    max_speed_dps: float = Field(at.DEFAULT_MAX_SPEED_DPS, gt=0, le=1000,
                                 description="fastest allowed plate rotation, each of theta and "
                                 "psi (deg/s; the default is an assumed console default)")
    max_accel_dps2: float = Field(at.DEFAULT_MAX_ACCEL_DPS2, gt=0, le=100000,
                                  description="largest allowed plate angular acceleration, each "
                                  "of theta and psi (deg/s^2; an assumed console default)")
    rom: AnkleRomIn | None = None
    sample_hz: float = Field(at.DEFAULT_SAMPLE_HZ, ge=1, le=1000)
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


class AnkleValidateOut(Out):
    valid: bool
    r: float
    r_range: list[float]
    k_min: float
    rom: dict[str, float]
    checks: list[dict[str, Any]]
    violations: list[dict[str, Any]]
    failing: list[int]
    samples: dict[str, Any]
    trajectory: dict[str, Any]
    geometry: dict[str, Any] | None = None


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
