"""Parameters of the simulated orthosis and its patient: frozen values with provenance.

Seed 001 publishes no controller, gear, friction or encoder figure, and seed 000 no
drive figure beyond its example belt and lead; every default below is therefore
*assumed*, and each field's basis is in the class's ``BASIS`` (what
:func:`provenance` returns for a page to show).  Per-joint values are tuples in the
order (hip, knee, ankle).  SI throughout: rad, rad/s, N m, N m/rad, N m s/rad, kg m^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, ClassVar

from .._checks import finite_vector
from ..devices import Device

__all__ = [
    "ControllerGains",
    "ActuatorModel",
    "GearBacklash",
    "JointFriction",
    "Encoder",
    "PatientModel",
    "SimParams",
    "default_params",
    "provenance",
]

Triple = tuple[float, float, float]


def _triple(name: str, v: Any, *, lo: float = 0.0) -> Triple:
    at_least = f" >= {lo:g}" if math.isfinite(lo) else ""
    return finite_vector(name, v, length=3, lo=lo,  # type: ignore[return-value]
                         allowed=f"three finite values{at_least} (hip, knee, ankle)")


class _Checked:
    """Per-joint tuple fields are checked (finite, >= 0) and stored as tuples."""

    TRIPLES: ClassVar[tuple[str, ...]] = ()
    SIGNED: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        for name in self.TRIPLES:
            lo = -math.inf if name in self.SIGNED else 0.0
            object.__setattr__(self, name, _triple(name, getattr(self, name), lo=lo))
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"{f.name} must be finite, got {v!r}")


@dataclass(frozen=True)
class ControllerGains(_Checked):
    """Joint-space PD with computed-torque feed-forward:
    ``tau = M(q_r) qdd_r + b(q_r, qd_r) + J_rotor qdd_r + kp (q_r - q_m) + kd (qd_r - qd_m)``
    (the model's leg and orthosis; the patient's passive moments, friction and
    backlash are disturbances the PD corrects)."""

    kp_nm_per_rad: Triple = (3000.0, 1500.0, 150.0)
    kd_nm_s_per_rad: Triple = (120.0, 45.0, 4.0)
    velocity_filter_hz: float = 50.0
    feedforward: bool = True

    TRIPLES: ClassVar = ("kp_nm_per_rad", "kd_nm_s_per_rad")
    BASIS: ClassVar[dict[str, str]] = {
        "kp_nm_per_rad": "assumed: a closed-loop bandwidth of about 5-6 Hz on the leg's "
                         "inertia (hip ~2.5, knee ~0.6 kg m^2 with the rotors)",
        "kd_nm_s_per_rad": "assumed: about 0.7 of critical damping with kp",
        "velocity_filter_hz": "assumed: first-order low-pass of the encoder difference, "
                              "well above the motion (< 1 Hz) and below the 1 kHz loop",
        "feedforward": "the brief: PD plus computed-torque feed-forward",
    }


@dataclass(frozen=True)
class ActuatorModel(_Checked):
    """Drive saturation.  Motors: ``|tau| <= max torque``; lead screws (ESCM):
    ``|tau| <= max_screw_force_n * lever(q)``.  Driving torque (same sign as the
    speed) falls linearly to zero at the no-load speed, ``no_load_factor`` x the
    device's rated speed (ESCM: the screw's rated speed over the lever).  The rotor
    inertia (reflected through the transmission) adds to the joint; the knee's is on
    the motor side of the gear (see :class:`GearBacklash`)."""

    rotor_inertia_kg_m2: Triple = (0.5, 0.2, 0.02)
    no_load_factor: float = 2.0
    max_screw_force_n: float = 1000.0
    motor_viscous_nm_s_per_rad: float = 0.5
    torque_limit_nm: Triple | None = None

    TRIPLES: ClassVar = ("rotor_inertia_kg_m2",)

    def __post_init__(self):
        super().__post_init__()
        if self.torque_limit_nm is not None:
            object.__setattr__(self, "torque_limit_nm",
                               _triple("torque_limit_nm", self.torque_limit_nm))

    BASIS: ClassVar[dict[str, str]] = {
        "rotor_inertia_kg_m2": "assumed: a 100-200 W servo rotor (~2e-5 kg m^2) through a "
                               "100:1 to 150:1 reduction",
        "no_load_factor": "assumed: the rated speed taken as half the no-load speed of a "
                          "DC motor's linear torque-speed line",
        "max_screw_force_n": "assumed: the 1000 N axial force of seed 000 Figs. 3 and 6 "
                             "(orthosis-2014 only)",
        "motor_viscous_nm_s_per_rad": "assumed: motor-side viscous loss of the knee drive",
        "torque_limit_nm": "None: the device's; a lower (hip, knee, ankle) models a weak or "
                           "derated drive",
        "torque limits": "the device file's max_torque_nm (motors) or the screw force "
                         "through the ESCM lever (robot.escm)",
    }


@dataclass(frozen=True)
class GearBacklash(_Checked):
    """The knee gear as a dead band between the motor side and the joint: no torque
    while ``|theta_m - q_knee| < gap / 2``, a stiff spring-damper in contact.  The
    absolute encoder reads the joint, so a reversal of the knee torque lets the joint
    cross the gap: the tracking error's spike at a torque zero-crossing."""

    gap_rad: float = math.radians(0.25)
    stiffness_nm_per_rad: float = 1.0e4
    damping_nm_s_per_rad: float = 20.0

    BASIS: ClassVar[dict[str, str]] = {
        "gap_rad": "assumed: 0.25 deg total clearance at the joint; seed 001 names the "
                   "knee 'gear clearance' behind its largest knee error but gives no figure",
        "stiffness_nm_per_rad": "assumed: a spur-gear stage of about 10 kN m/rad at the joint",
        "damping_nm_s_per_rad": "assumed: contact damping (about 0.1 of critical with the rotor)",
    }


@dataclass(frozen=True)
class JointFriction(_Checked):
    """Coulomb + viscous friction at each joint: ``-(fc x / sqrt(1 + x^2) + fv qd)`` with
    ``x = qd / smoothing_rad_s``: the Coulomb step smoothed over ``smoothing_rad_s`` (a
    regularised, stiction-free model, so the explicit integrator stays stable at 1 kHz;
    the algebraic sigmoid costs a fifth of a ``tanh``)."""

    coulomb_nm: Triple = (1.0, 0.8, 0.2)
    viscous_nm_s_per_rad: Triple = (0.5, 0.3, 0.05)
    smoothing_rad_s: float = 0.01

    TRIPLES: ClassVar = ("coulomb_nm", "viscous_nm_s_per_rad")
    BASIS: ClassVar[dict[str, str]] = {
        "coulomb_nm": "assumed: about 1 % of the rated torques (bearings and gear mesh)",
        "viscous_nm_s_per_rad": "assumed",
        "smoothing_rad_s": "assumed: 0.6 deg/s, below the slowest planned joint speeds",
    }


@dataclass(frozen=True)
class Encoder(_Checked):
    """Absolute joint encoders (seed 001: 'absolute position encoder' at the knee and
    hip): the measured angle is the true one rounded to ``2 pi / 2^bits``."""

    bits: int = 17

    BASIS: ClassVar[dict[str, str]] = {
        "bits": "assumed: a common 17-bit single-turn absolute encoder (0.0027 deg); seed "
                "001 names the sensor, not its resolution",
    }

    def __post_init__(self):
        if isinstance(self.bits, bool) or not isinstance(self.bits, int) or not 8 <= self.bits <= 32:
            raise ValueError(f"bits must be an integer 8..32, got {self.bits!r}")

    @property
    def resolution_rad(self) -> float:
        return 2.0 * math.pi / (1 << self.bits)


@dataclass(frozen=True)
class PatientModel(_Checked):
    """The patient's passive joint moments and spasticity, added to the leg's dynamics.

    ``tau_j = -k_j (q_j - q0_j) - c_j qd_j - level * g_j * max(|qd_j| - v_th, 0) sign(qd_j)
    + effort_j``: linear passive stiffness about a rest angle, damping, a
    velocity-dependent resistance above a threshold (spasticity, ``spasticity_level``
    0 = none; a modified-Ashworth-like 0..4 is the intended range, any level >= 0 is
    accepted) and a constant voluntary effort (positive assists counter-clockwise).
    """

    stiffness_nm_per_rad: Triple = (6.0, 3.5, 14.0)
    damping_nm_s_per_rad: Triple = (1.0, 0.5, 0.1)
    rest_angle_rad: Triple = (math.radians(30.0), math.radians(-60.0), 0.0)
    spasticity_level: float = 0.0
    spasticity_gain_nm_s_per_rad: Triple = (5.0, 5.0, 1.0)
    spasticity_threshold_rad_s: float = 0.1
    effort_nm: Triple = (0.0, 0.0, 0.0)

    TRIPLES: ClassVar = ("stiffness_nm_per_rad", "damping_nm_s_per_rad", "rest_angle_rad",
                         "spasticity_gain_nm_s_per_rad", "effort_nm")
    SIGNED: ClassVar = ("rest_angle_rad", "effort_nm")
    BASIS: ClassVar[dict[str, str]] = {
        "stiffness_nm_per_rad": "assumed: the mid-range slopes (hip 30, knee 60 deg flexion, "
                                "ankle 0) of the passive moments of Riener & Edrich, J. Biomech. "
                                "32 (1999) 539-544, rounded",
        "damping_nm_s_per_rad": "assumed: of the order of pendulum-test values",
        "rest_angle_rad": "assumed: a relaxed leg's hip 30, knee -60, ankle 0 deg",
        "spasticity_level": "settable; 0 (none) by default",
        "spasticity_gain_nm_s_per_rad": "assumed: resistance per level per rad/s above the "
                                        "threshold (velocity-dependent, as spasticity is)",
        "spasticity_threshold_rad_s": "assumed: about 6 deg/s",
        "effort_nm": "0: a passive patient",
    }

    def __post_init__(self):
        super().__post_init__()
        if not (math.isfinite(self.spasticity_level) and self.spasticity_level >= 0):
            raise ValueError(f"spasticity_level must be >= 0, got {self.spasticity_level!r}")


@dataclass(frozen=True)
class SimParams:
    """Everything the simulated orthosis needs beyond the leg and the device."""

    physics_hz: float = 1000.0
    substeps: int = 2
    feedback_hz: float = 100.0
    settle_s: float = 1.0
    controller: ControllerGains = field(default_factory=ControllerGains)
    actuator: ActuatorModel = field(default_factory=ActuatorModel)
    backlash: GearBacklash = field(default_factory=GearBacklash)
    friction: JointFriction = field(default_factory=JointFriction)
    encoder: Encoder = field(default_factory=Encoder)
    patient: PatientModel = field(default_factory=PatientModel)

    BASIS: ClassVar[dict[str, str]] = {
        "physics_hz": "the brief: 1 kHz physics and control",
        "substeps": "two RK4 substeps per 1 ms tick: the free leg's energy drifts < 1e-6 in 10 s "
                    "(a single 1 ms step: up to ~1e-5 for a light foot swinging freely)",
        "feedback_hz": "the brief: feedback at 100 Hz or more",
        "settle_s": "the leg settles under the hold before t = 0 (not recorded)",
    }

    def __post_init__(self):
        if not (math.isfinite(self.physics_hz) and 100.0 <= self.physics_hz <= 10000.0):
            raise ValueError(f"physics_hz must be 100..10000, got {self.physics_hz!r}")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) \
                or not 1 <= self.substeps <= 16:
            raise ValueError(f"substeps must be an integer 1..16, got {self.substeps!r}")
        ratio = self.physics_hz / self.feedback_hz if self.feedback_hz > 0 else math.nan
        if not (math.isfinite(ratio) and ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
            raise ValueError("feedback_hz must divide physics_hz (a whole number of ticks "
                             f"per sample), got {self.feedback_hz!r}")
        if not (math.isfinite(self.settle_s) and 0 <= self.settle_s <= 10):
            raise ValueError(f"settle_s must be 0..10 s, got {self.settle_s!r}")

    @property
    def dt_s(self) -> float:
        return 1.0 / self.physics_hz

    @property
    def decimation(self) -> int:
        return int(round(self.physics_hz / self.feedback_hz))

    def with_patient(self, **changes) -> SimParams:
        return replace(self, patient=replace(self.patient, **changes))


def default_params(device: Device | None = None) -> SimParams:
    """The defaults (the same for both presets today: every figure is assumed)."""
    return SimParams()


def provenance(params: SimParams) -> dict[str, dict[str, Any]]:
    """``{"group.field": {"value", "assumed", "basis"}}`` for every parameter."""
    out: dict[str, dict[str, Any]] = {}
    for f in fields(params):
        v = getattr(params, f.name)
        if hasattr(v, "BASIS"):
            for g in fields(v):
                basis = v.BASIS.get(g.name, "assumed")
                out[f"{f.name}.{g.name}"] = {"value": getattr(v, g.name),
                                             "assumed": basis.startswith("assumed"),
                                             "basis": basis}
        else:
            basis = params.BASIS.get(f.name, "")
            out[f.name] = {"value": v, "assumed": basis.startswith("assumed"), "basis": basis}
    return out
