"""The validator: every sample of a trajectory against every patient and device limit.

For sampled ankle positions, velocities and accelerations (``Samples``) it computes, in
one vectorised pass:

* hip and knee angles (inverse kinematics, knee-flexed branch), rates ``qd = J^-1 v``
  and accelerations ``qdd = J^-1 (a + l1 hd^2 u(h) + l2 (hd + kd)^2 u(h + k))`` (the
  centripetal terms of ``a = J qdd + Jdot qd``), all analytic;
* joint torques by the closed-form inverse dynamics of the leg + orthosis model
  (:mod:`robot.model`'s constants, in the compiled pass of :mod:`robot._fast`;
  pinocchio is its oracle in the tests);
* for ESCM devices: the lead-screw lengths and speeds and the knee's d2 (seed 000
  eq. 27-28 limits), and the screw forces (torque over lever);

and checks them:

=====================  ========  ==================================================
check                  severity  fails when
=====================  ========  ==================================================
``workspace``          error     a sample is unreachable or past a joint limit (the
                                 patient's ROM, posture cap, tightened by margin_rad)
``joint_speed``        error     a joint turns faster than its limit
``joint_acceleration`` error     a joint accelerates harder than its limit
``actuator_stroke``    error     a screw leaves its stroke, or d2 its range
``actuator_speed``     error     a screw runs faster than its limit
``joint_torque``       error     a joint needs more torque than the device has
``singularity``        warning   the knee comes within singularity_warn_rad of full
                                 extension (the speed and acceleration checks decide
                                 whether that is feasible)
``continuity``         error     consecutive samples jump more than max_step_m
=====================  ========  ==================================================

Where things are: :mod:`.limits` (the limits and :func:`make_limits`), :mod:`.report`
(the report family, shared with the ankle trainer), :mod:`.samples` (the per-sample
validator, one function per check), :mod:`.motion` (the continuous-time validator),
:mod:`.items` (the continuous bounds, one item per limit), :mod:`.kernel` (the compiled
passes), :mod:`.sources` (the motions it checks), :mod:`.ankle` (a moving ankle),
:mod:`.describe` (messages, codes and summaries).

Limits (:func:`make_limits`, SI): the device's maxima by default; a caller may tighten any
of them (a request never loosens one past the device's: :mod:`app.convert` checks that).
Patient caps default to the device maxima (documented in the README); the device files
mark the values that no seed publishes as assumed, and every check carries that mark.
"""

from __future__ import annotations

from ..devices import Device
from ..leg import Leg
from ..plans.trajectory import Samples
from .ankle import _ankle_kernel
from .kernel import _per_sample
from .limits import JOINTS, LIMIT_NAMES, Limits, _screw_speed_limit, make_limits
from .motion import validate_motion
from .report import (
    ANKLE_CHECKS,
    CHECK_NAMES,
    MAX_STRETCHES_PER_CHECK,
    AnkleCheck,
    AnkleViolation,
    Check,
    Report,
    Verdicts,
    Violation,
    runs,
    worst_runs,
)
from .report import runs as _runs
from .samples import validate_samples
from .sources import _JointSource, _PlayedSource, _WarpedSource

__all__ = ["Limits", "Check", "Violation", "Report", "make_limits", "validate", "validate_motion",
           "validate_samples", "CHECK_NAMES", "ANKLE_CHECKS", "LIMIT_NAMES", "warm_up"]

#: kept for importers of the former module's internals (robot.motion, robot.plans.timeopt,
#: robot.sim.orthosis, app.routes.plans, tests)
_INTERNALS = (JOINTS, MAX_STRETCHES_PER_CHECK, AnkleCheck, AnkleViolation, Verdicts, runs,
              worst_runs, _runs, _per_sample, _screw_speed_limit, _ankle_kernel, _JointSource,
              _PlayedSource, _WarpedSource)


def validate(leg: Leg, motion, limits: Limits | None = None, *,
             device: Device | None = None, sample_hz: float = 100.0) -> Report:
    """A trajectory or a motion: :func:`validate_motion` (every instant).  ``Samples``
    (given p, v, a): :func:`validate_samples`, which checks those samples only."""
    if isinstance(motion, Samples):
        return validate_samples(leg, motion, limits, device=device)
    return validate_motion(leg, motion, limits, device=device, sample_hz=sample_hz)


def warm_up() -> None:
    """Compile (or load from numba's cache) every pass a validation uses, so that no
    request waits for the compiler: the per-sample pass, the fused passes of a closed form
    and of spline pieces (a closed curve with its ramp, given samples), and the detailed
    passes that report a failing motion.  While one request compiles, numba's compiler
    lock holds every other request that needs a pass it has not loaded yet (a Stop behind
    a heavy validation, CI).  Safe to call from a background thread."""
    import math

    import numpy as np

    from ..leg import make_leg
    from ..plans.trajectory import CircleTrajectory, FreeformTrajectory, SampledTrajectory

    leg = make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                   knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10))
    traj = CircleTrajectory(center_m=(0.5, 0.0), radius_m=0.05, period_s=10.0)
    validate_samples(leg, traj.sample(10))
    validate_motion(leg, traj, sample_hz=10)
    # too fast: the detailed passes of the report
    validate_motion(leg, CircleTrajectory(center_m=(0.5, 0.0), radius_m=0.05, period_s=0.5),
                    sample_hz=10)
    ring = np.array([[0.45 + 0.05 * math.cos(a), -0.25 + 0.05 * math.sin(a)]
                     for a in (2 * math.pi * i / 24 for i in range(24))])
    t = [0.1 * i for i in range(40)]
    given = np.array([[0.45 + 0.04 * math.sin(x), -0.25 + 0.04 * math.cos(x)] for x in t])
    for traj in (FreeformTrajectory(ring, 6.0, closed=True, cycles=2, ramp_s=2.0),
                 SampledTrajectory(t, given)):
        validate_motion(leg, traj, sample_hz=10)
