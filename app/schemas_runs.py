"""Response schemas of runs, the unpaced prediction, the demonstrations and the device
links (``/api/runs*``, ``/api/simulate``, ``/api/demos*``, ``/api/devices/{id}/links``),
and of the pieces a session shares with them (the tracking summary, a fault).

Written from what :mod:`app.runs` and :mod:`app.routes.runs` send (REST units: deg, mm,
N m, s); tests/app/test_typed_answers.py reads real answers back through them.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import ConfigDict, Field

from .schemas import LegIn, LimitsIn, Out, RunTrajectoryOut

__all__ = [
    "FaultOut", "JointTrackingOut", "TrackingOut", "EffortOut", "EffortsOut",
    "EndpointErrorOut", "TrackingSummaryOut", "LinkSpecOut", "RunWhatOut", "RunStateOut",
    "SimulateOut", "DemoOut", "DemoFiguresOut", "DeviceLinksOut",
]


# -- what a run or a simulation reports --------------------------------------------------

class FaultOut(Out):
    """A link or guard fault in REST units (angles in degrees: ``unit`` says which)."""

    check: str = Field(description="the check that tripped (tracking, setpoint, limit, ...)")
    joint: str | None = Field(description="hip, knee or ankle; null when not a joint's")
    value: float | None = Field(description="the value met, in ``unit``")
    limit: float | None = Field(description="the limit it passed, in ``unit``")
    unit: str
    t_s: float = Field(description="when, s")
    reason: str = Field(description="what happened, in words (English)")


class JointTrackingOut(Out):
    max_abs_deg: float | None = Field(description="the largest tracking error, deg (null: no "
                                      "sample of the plan measured)")
    rms_deg: float | None
    max_at_s: float | None = Field(None, description="when the largest error was met, s")
    tolerance_deg: float | None = Field(None, description="the runtime guard's path tolerance, deg")
    within_tolerance: bool | None = Field(None, description="null when nothing was measured")


class TrackingOut(Out):
    """Tracking errors per joint (``ankle`` absent in sessions recorded without it)."""

    hip: JointTrackingOut
    knee: JointTrackingOut
    ankle: JointTrackingOut | None = None


class EffortOut(Out):
    max_abs_nm: float
    rms_nm: float


class EffortsOut(Out):
    """The efforts' peaks per joint, N m (empty without a measured sample)."""

    hip: EffortOut | None = None
    knee: EffortOut | None = None
    ankle: EffortOut | None = None


class EndpointErrorOut(Out):
    x_max_abs: float | None = Field(description="mm; null when nothing was measured")
    y_max_abs: float | None
    x_rms: float | None = None
    y_rms: float | None = None


class TrackingSummaryOut(Out):
    """How a run went: tracking errors, end-point errors, efforts, how it ended.  A session
    recorded by an earlier version may keep only ``tracking`` and ``endpoint_error_mm``."""

    tracking: TrackingOut
    endpoint_error_mm: EndpointErrorOut
    effort_nm: EffortsOut | None = None
    ended: str | None = Field(None, description="completed, stopped or guard")
    emergency: bool | None = None
    fault: FaultOut | None = None
    samples: int | None = Field(None, description="measured samples")
    duration_s: float | None = Field(None, description="measured time, s")
    repetitions_done: int | None = None
    repetitions: int | None = None


class LinkSpecOut(Out):
    """A device link as asked for (``POST /api/runs``' ``link``): its ``kind`` and the
    settings it overrides (open: a ROS 2 link's settings, the console's id)."""

    model_config = ConfigDict(extra="allow")

    kind: str = Field(description="sim or ros2")


class LinkStateOut(Out):
    """The device link of a run now."""

    kind: str = Field(description="sim or ros2")
    state: str = Field(description="the link's state (connected, running, disconnected, ...)")
    #: open: the transport's own numbers (a ROS 2 link's discovery, rates, latency)
    health: dict[str, Any] | None = Field(description="the transport's health (null for the "
                                          "simulated orthosis)")
    spec: LinkSpecOut | None = Field(None, description="the link as asked for (start only)")


# -- what runs ---------------------------------------------------------------------------

class PlanRefOut(Out):
    id: int
    name: str


class PatientRefOut(Out):
    id: int
    code: str


class RunWhatOut(Out):
    """What a run or a simulation plays: its source, the leg, the device, the trajectory
    (REST units, given samples by kind only), the limits asked for."""

    source: Literal["plan", "demo", "trajectory"]
    plan: PlanRefOut | None = Field(None, description="source plan: the stored plan")
    demo: str | None = Field(None, description="source demo: the demonstration's id")
    leg: LegIn
    device: str
    trajectory: RunTrajectoryOut
    limits: LimitsIn | None
    patient: PatientRefOut | None = Field(None, description="a run for a patient")
    speed: float | None = Field(None, description="a run's speed factor")


class MoveOut(Out):
    """The move to the trajectory's start before a run's plan begins."""

    duration_s: float
    active: bool
    t_s: float | None = Field(description="along the move while it is active, s")
    from_deg: list[float] = Field(description="hip, knee, ankle where the move starts, deg")
    to_deg: list[float] = Field(description="hip, knee, ankle at the trajectory's start, deg")


class JointPoseOut(Out):
    hip_deg: float
    knee_deg: float
    ankle_deg: float


class RunPoseOut(JointPoseOut):
    """The last measured pose, and the planned one beside it."""

    planned: JointPoseOut


class RunSamplesOut(Out):
    recorded: int
    stored: int
    live_sent: int
    live_dropped: int


class RunStateOut(Out):
    """The run on the device, or the last one (idle: ``id`` null and only the first
    fields; a run a killed server left: ``interrupted``, its link as asked for)."""

    id: int | None
    state: Literal["idle", "ready", "running", "paused", "stopping", "completed", "stopped",
                   "faulted", "interrupted"]
    moving: bool
    session_id: int | None
    t_s: float | None = Field(description="along the trajectory, s")
    duration_s: float | None
    link: LinkStateOut | LinkSpecOut | None
    fault: FaultOut | None
    move: MoveOut | None = None
    phase: Literal["moving_to_start", "plan"] | None = None
    what: RunWhatOut | None = None
    pose: RunPoseOut | None = None
    repetitions: int | None = None
    samples: RunSamplesOut | None = None
    summary: TrackingSummaryOut | None = Field(None, description="at the end")
    store_error: str | None = None
    started_at: str | None = Field(None, description="ISO 8601")
    ended_at: str | None = Field(None, description="ISO 8601")


class SimulateOut(TrackingSummaryOut):
    """The unpaced prediction: the tracking summary (null parts when the simulated device
    refused the trajectory: ``ended`` ``refused``), whether it completes, what ran."""

    tracking: TrackingOut | None
    endpoint_error_mm: EndpointErrorOut | None
    effort_nm: EffortsOut | None
    completed: bool
    what: RunWhatOut
    duration_s: float = Field(description="the motion at its speed, s")


# -- the built-in demonstrations -----------------------------------------------------------

class SubjectOut(Out):
    """Seed 001's subject (Table 3, as published)."""

    number: int = Field(description="I, II, III: 1, 2, 3")
    gender: str
    age: int = Field(description="years")
    height_mm: float = Field(description="body height, mm")
    thigh_mm: float = Field(description="thigh length, mm")
    calf_mm: float = Field(description="calf length, mm")
    reported_hip_deg: list[float] = Field(description="the hip range the paper reports [min, max], deg")
    reported_knee_deg: list[float] = Field(description="the knee range the paper reports, deg")


class DemoCircleOut(Out):
    """The demonstration's circle: seed 001's (``domain``, joint ranges) or seed 000's
    (``radius_assumed``, ``omega_rad_s``, ...)."""

    center_mm: list[float]
    radius_mm: float
    domain: str | None = Field(None, description="seed 001: the workspace domain it is in")
    hip_range_deg: list[float] | None = Field(None, description="seed 001: the hip's [min, max] "
                                              "along it, deg")
    knee_range_deg: list[float] | None = Field(None, description="seed 001: the knee's, deg")
    radius_assumed: bool | None = Field(None, description="seed 000: the radius is not published")
    max_radius_mm: float | None = Field(None, description="seed 000: the largest circle about "
                                        "the centre inside the workspace, mm")
    omega_rad_s: float | None = Field(None, description="seed 000: its angular speed, rad/s")
    published_duration_s: float | None = Field(None, description="seed 000: the figures' span, s")


class DemoOut(Out):
    """A built-in demonstration: the leg, device and trajectory, ready for
    ``POST /api/simulate`` or ``POST /api/runs`` (``demo``: its id)."""

    id: str
    title: str
    source: str
    subject: SubjectOut | None = Field(None, description="seed 001's demonstrations")
    leg: LegIn
    device: str
    trajectory: RunTrajectoryOut
    circle: DemoCircleOut
    figures: str | None = Field(None, description="where its figures are (seed 000)")
    assumed: str


class FigureCurvesOut(Out):
    """Seed 000 Figs. 11-12's curves: one value per sample (or, as ``ranges``, [min, max])."""

    hip_deg: list[float]
    knee_deg: list[float]
    hip_dps: list[float]
    knee_dps: list[float]
    hip_screw_mm: list[float] = Field(description="hip lead screw d_LS1, mm")
    knee_screw_mm: list[float] = Field(description="knee lead screw d_LS2, mm")
    knee_d2_mm: list[float] = Field(description="the knee's d2, mm")
    hip_screw_mm_s: list[float]
    knee_screw_mm_s: list[float]


class FigureLimitsOut(Out):
    """[min, max] of the device's limits."""

    hip_deg: list[float]
    knee_deg: list[float]
    knee_screw_mm: list[float]
    knee_d2_mm: list[float]


class DemoFiguresOut(FigureCurvesOut):
    """Seed 000 Figs. 11-12 over the published 8 s: the curves, their ranges, the limits."""

    id: str
    source: str
    radius_mm: float
    radius_assumed: bool
    center_mm: list[float]
    omega_rad_s: float
    duration_s: float
    t_s: list[float]
    pedal_mm: list[list[float]] = Field(description="[[x, y], ...] of the pedal, mm")
    ranges: FigureCurvesOut = Field(description="[min, max] of each curve")
    limits: FigureLimitsOut
    limits_device: str


# -- device links --------------------------------------------------------------------------

class Ros2JointNamesOut(Out):
    hip: str
    knee: str
    ankle: str


class Ros2DdsOut(Out):
    """The DDS settings given (empty: ``CYCLONEDDS_URI`` or the defaults)."""

    allow_multicast: bool | None = None
    peers: list[str] | None = Field(None, description="addresses")
    interface: str | None = Field(None, description="an address or a name")
    config: str | None = Field(None, description="Cyclone XML or a file:// URI")


class Ros2SettingsOut(Out):
    """A ROS 2 link's settings, in the shape of a device file's ``ros2`` block."""

    domain_id: int
    controller: str
    joint_states_topic: str
    estop_topic: str | None
    heartbeat_topic: str
    owner_topic: str | None
    heartbeat_period_s: float
    watchdog_timeout_s: float
    feedback_timeout_s: float
    stream_horizon_s: float
    stream_period_s: float
    command_lead_s: float
    connect_timeout_s: float
    joint_names: Ros2JointNamesOut
    dds: Ros2DdsOut


class DeviceLinkOut(Out):
    kind: Literal["sim", "ros2"]
    label: str
    settings: Ros2SettingsOut | None = Field(description="ros2: the device file's settings")
    allowed: dict[str, str] | None = Field(None, description="ros2: what each setting allows")
    tighten_only: list[str] | None = Field(None, description="ros2: the settings a run may "
                                           "only lower")


class DeviceLinksOut(Out):
    device: str
    links: list[DeviceLinkOut]
