"""The compiled per-sample pass of the leg validator and its continuous-time kernel:
angles, rates, accelerations, torques and ESCM geometry of every sample or check point
(:mod:`robot._fast`), and the constants both read."""

from __future__ import annotations

import functools
import math

import numpy as np

from .._threads import ranges, submit
from ..devices import Device
from ..leg import Leg
from ..plans.trajectory import Samples
from .limits import Limits

_REL = 1e-9      # relative slack on a limit (round-off)
_ANGLE_TOL = 1e-7  # rad, as robot.workspace
_POINT_TOL_M = 1e-8
_MIN_PIECE = 16_384  # samples per thread of the per-sample pass (less: not worth a thread)


def _fmt_t(t: float) -> str:
    return f"t = {t:.2f} s"


def _escm_params(dev: Device) -> np.ndarray:
    if dev.actuator_kind != "escm":
        return np.zeros(12)
    from ..escm import HipESCM, KneeESCM

    h, k = HipESCM.from_device(dev), KneeESCM.from_device(dev)
    return np.array([1.0, math.cos(h.beta1_rad), math.sin(h.beta1_rad), h.a1_m, h.b1_m, h.r1_m,
                     k.a2_m, k.b2_m, k.c2_m, math.cos(k.beta2_rad), math.sin(k.beta2_rad),
                     k.lead_screw_m])


def _per_sample(leg: Leg, dev: Device, s: Samples) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Angles, rates, accelerations, torques and ESCM geometry of every sample, in one
    compiled pass (:func:`robot._fast.joint_pass`).

    Inverse kinematics without trigonometric round trips: ``cos k`` comes from the law
    of cosines, and the thigh direction ``(cos h, sin h)`` is the ankle direction turned
    by the hip-knee-ankle angle, ``r^2 u = (A x - B y, B x + A y)`` with
    ``A = (r^2 + l1^2 - l2^2) / (2 l1)``, ``B = sqrt(r^2 - A^2)`` (the flexed branch).
    """
    from .._arrays import readonly
    from .._fast import N_OUT, OUT, joint_pass
    from ..dynamics import dynamics_constants

    dyn = dynamics_constants(leg)
    n = s.t_s.shape[0]
    out = np.empty((N_OUT, n))
    reach = np.empty(n, dtype=np.bool_)
    mid = 0.5 * (leg.hip_min_rad + leg.hip_max_rad)
    args = (readonly(s.p_m), readonly(s.v_m_s), readonly(s.a_m_s2), leg.thigh_m, leg.crus_m,
            mid, readonly(dyn), readonly(_escm_params(dev)), out, reach)
    # disjoint column ranges on the shared threads (the pass holds no GIL); the caller
    # fills the first range itself
    pieces = ranges(n, _MIN_PIECE)
    futures = [submit(joint_pass, *args, a, b) for a, b in pieces[1:]]
    joint_pass(*args, *pieces[0])
    for f in futures:
        f.result()
    rows = dict(zip(OUT, out, strict=True))
    rows["tau"] = out[OUT.index("tau_hip"):OUT.index("tau_ankle") + 1].T
    # At the straight knee (|sin k| < 1e-6) J is singular and J^-1 v is 0/0 for motion
    # along S1 (a circle tangent to S1 touches it there).  That singularity is
    # removable: rates, accelerations and torques are taken from the regular
    # neighbouring samples, linearly in time.  Motion that really needs infinite joint
    # speed shows in the neighbours.
    singular = reach & (np.abs(rows["sk"]) < 1e-6)
    if singular.any():
        names = ("hd", "kd", "hdd", "kdd", "tau_hip", "tau_knee", "tau_ankle", "hip_force",
                 "knee_force")
        regular = reach & ~singular
        for nm in names:
            regular &= np.isfinite(rows[nm])
        if regular.sum() >= 2:
            t = s.t_s
            for nm in names:
                rows[nm][singular] = np.interp(t[singular], t[regular], rows[nm][regular])
    return rows, reach


def _deg(x) -> float:
    return math.degrees(float(x))



def _kernel(leg: Leg, dev: Device, lim: Limits):
    from ..continuous import Kernel, mechanism_bounds
    from ..dynamics import dynamics_constants

    dyn = dynamics_constants(leg)
    escm = _escm_params(dev)
    mech = mechanism_bounds(tuple(escm.tolist()), (dev.joint("hip").min_rad, dev.joint("hip").max_rad),
                            (dev.joint("knee").min_rad, dev.joint("knee").max_rad))
    limv = np.array([lim.max_speed_rad_s["hip"], lim.max_speed_rad_s["knee"],
                     lim.max_accel_rad_s2["hip"], lim.max_accel_rad_s2["knee"]])
    mid = 0.5 * (leg.hip_min_rad + leg.hip_max_rad)
    return Kernel(leg.thigh_m, leg.crus_m, mid, dyn, escm, mech, limv)



def _hip_escm(dev: Device):
    from ..escm import HipESCM

    return HipESCM.from_device(dev)



@functools.lru_cache(maxsize=64)
def _hip_stroke(hip_m, lo: float, hi: float) -> tuple[float, float]:
    """The hip screw's stroke: the lengths that span the device's hip range (exact)."""
    r = hip_m.screw_range_m(lo, hi)
    return float(r.min), float(r.max)

