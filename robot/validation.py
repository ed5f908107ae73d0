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
                                 patient's ROM, posture cap, tightened by margin_deg)
``joint_speed``        error     a joint turns faster than its limit
``joint_acceleration`` error     a joint accelerates harder than its limit
``actuator_stroke``    error     a screw leaves its stroke, or d2 its range
``actuator_speed``     error     a screw runs faster than its limit
``joint_torque``       error     a joint needs more torque than the device has
``singularity``        warning   the knee comes within singularity_warn_deg of full
                                 extension (the speed and acceleration checks decide
                                 whether that is feasible)
``continuity``         error     consecutive samples jump more than max_step_mm
=====================  ========  ==================================================

Limits (:func:`make_limits`): the device's maxima by default; a request may tighten any
of them and never loosen one past the device's.  Patient caps default to the device
maxima (documented in the README); the device files mark the values that no seed
publishes as assumed, and every check carries that mark.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .devices import Device
from .errors import InputError, format_value
from .leg import Leg
from .motion import JointMotion
from .plans.trajectory import Samples

__all__ = ["Limits", "Check", "Violation", "Report", "make_limits", "validate", "validate_motion",
           "validate_samples", "CHECK_NAMES", "ANKLE_CHECKS", "LIMIT_FIELDS", "warm_up"]

CHECK_NAMES = ("workspace", "joint_speed", "joint_acceleration", "actuator_stroke",
               "actuator_speed", "joint_torque", "singularity", "continuity")
#: the checks an ankle profile adds (:func:`validate_motion` with ``ankle``), listed after
#: the workspace; absent without a profile (the answers are then unchanged)
ANKLE_CHECKS = ("ankle_range", "ankle_speed", "ankle_acceleration")
_ORDER = {name: i for i, name in enumerate(CHECK_NAMES[:1] + ANKLE_CHECKS + CHECK_NAMES[1:])}
JOINTS = ("hip", "knee", "ankle")
MAX_STRETCHES_PER_CHECK = 10
_REL = 1e-9      # relative slack on a limit (round-off)
_ANGLE_TOL = 1e-7  # rad, as robot.workspace
_CHUNK = 8192
_POINT_TOL_M = 1e-8


def _limit_fields() -> dict[str, tuple[float, float, str]]:
    """REST limit fields: name -> (lowest, highest, unit) of what a request may ask."""
    f = {"margin_deg": (0.0, 30.0, "deg"), "singularity_warn_deg": (0.0, 45.0, "deg"),
         "max_step_mm": (0.01, 100.0, "mm")}
    for j in JOINTS:
        f[f"{j}_max_speed_dps"] = (0.0, math.inf, "deg/s")
        f[f"{j}_max_accel_dps2"] = (0.0, math.inf, "deg/s^2")
        f[f"{j}_max_torque_nm"] = (0.0, math.inf, "N m")
    f["screw_max_speed_mm_s"] = (0.0, math.inf, "mm/s")
    return f


LIMIT_FIELDS = _limit_fields()


@dataclass(frozen=True)
class Limits:
    """Limits in SI.  ``assumed`` marks the values that came from an assumed device figure."""

    margin_rad: float
    max_speed_rad_s: Mapping[str, float]
    max_accel_rad_s2: Mapping[str, float]
    max_torque_nm: Mapping[str, float]
    screw_max_speed_m_s: float | None
    singularity_warn_rad: float
    max_step_m: float
    assumed: Mapping[str, bool] = field(default_factory=dict)

    def to_rest(self) -> dict[str, float | None]:
        d: dict[str, float | None] = {"margin_deg": math.degrees(self.margin_rad),
                                      "singularity_warn_deg": math.degrees(self.singularity_warn_rad),
                                      "max_step_mm": self.max_step_m * 1e3}
        for j in JOINTS:
            d[f"{j}_max_speed_dps"] = math.degrees(self.max_speed_rad_s[j])
            d[f"{j}_max_accel_dps2"] = math.degrees(self.max_accel_rad_s2[j])
            d[f"{j}_max_torque_nm"] = self.max_torque_nm[j]
        d["screw_max_speed_mm_s"] = (None if self.screw_max_speed_m_s is None
                                     else self.screw_max_speed_m_s * 1e3)
        return d


def _screw_speed_limit(device: Device) -> tuple[float | None, bool]:
    if device.actuator_kind != "escm":
        return None, False
    vals = []
    assumed = False
    for j in ("hip", "knee"):
        spec = device.actuators.get(j, {})
        raw = spec.get("max_screw_speed_mm_s")
        if raw is None:
            continue
        if isinstance(raw, Mapping):
            vals.append(float(raw["value"]) * 1e-3)
            assumed |= bool(raw.get("assumed", False))
        else:
            vals.append(float(raw) * 1e-3)
    return (min(vals), assumed) if vals else (None, False)


def make_limits(device: Device, raw: Mapping[str, Any] | None = None, *, prefix: str = "limits"
                ) -> Limits:
    """The device's limits, tightened by a request's ``limits`` (REST names and units).

    Raises:
        InputError: an unknown field, a non-finite or negative value, or a value that
            would loosen a device limit (``allowed`` says the device's value).
    """
    raw = dict(raw or {})
    speed = {j: device.joint(j).max_speed_rad_s.value for j in JOINTS}
    accel = {j: device.joint(j).max_accel_rad_s2.value for j in JOINTS}
    torque = {j: device.joint(j).max_torque_nm.value for j in JOINTS}
    assumed = {}
    for j in JOINTS:
        js = device.joint(j)
        assumed[f"{j}_max_speed_dps"] = js.max_speed_rad_s.assumed
        assumed[f"{j}_max_accel_dps2"] = js.max_accel_rad_s2.assumed
        assumed[f"{j}_max_torque_nm"] = js.max_torque_nm.assumed
    screw, screw_assumed = _screw_speed_limit(device)
    assumed["screw_max_speed_mm_s"] = screw_assumed
    margin, warn, step = 0.0, math.radians(5.0), 0.010

    # console defaults that a request may only tighten: a larger margin narrows the ROM, a
    # larger warning angle warns earlier, a smaller step allows smaller jumps
    device_value = {"max_step_mm": step * 1e3}
    floor_value = {"margin_deg": 0.0, "singularity_warn_deg": math.degrees(warn)}
    for j in JOINTS:
        device_value[f"{j}_max_speed_dps"] = math.degrees(speed[j])
        device_value[f"{j}_max_accel_dps2"] = math.degrees(accel[j])
        device_value[f"{j}_max_torque_nm"] = torque[j]
    if screw is not None:
        device_value["screw_max_speed_mm_s"] = screw * 1e3

    for key, value in raw.items():
        fname = f"{prefix}.{key}"
        if key not in LIMIT_FIELDS:
            raise InputError(fname, value, "one of " + ", ".join(sorted(LIMIT_FIELDS)),
                             f"unknown limit {key!r}")
        if value is None:
            continue
        lo, hi, unit = LIMIT_FIELDS[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(fname, value, f"a finite number in {unit}",
                             f"{fname} must be a finite number, got {format_value(value)}")
        v = float(value)
        if key in device_value:
            dv = device_value[key]
            if not 0 < v <= dv * (1 + 1e-12):
                raise InputError(fname, v, f"0 < {key} <= {dv:g} {unit} (device {device.id!r})",
                                 f"{fname} = {v:g} {unit} would loosen the device's limit of "
                                 f"{dv:g} {unit}; a request may only tighten it" if v > dv else
                                 f"{fname} must be positive")
        elif key in floor_value and v < floor_value[key]:
            fv = floor_value[key]
            raise InputError(fname, v, f"{fv:g}..{hi:g} {unit} (device {device.id!r}: {fv:g} {unit})",
                             f"{fname} = {v:g} {unit} would loosen the device's {fv:g} {unit}; a "
                             "request may only tighten it")
        elif not lo <= v <= hi:
            raise InputError(fname, v, f"{lo:g}..{hi:g} {unit}")
        if key in assumed and key in device_value and v < device_value[key]:
            assumed[key] = False  # the patient's own limit applies, not the device's assumed one
        if key == "margin_deg":
            margin = math.radians(v)
        elif key == "singularity_warn_deg":
            warn = math.radians(v)
        elif key == "max_step_mm":
            step = v * 1e-3
        elif key == "screw_max_speed_mm_s":
            screw = v * 1e-3
        else:
            j, what = key.split("_max_")
            if what == "speed_dps":
                speed[j] = math.radians(v)
            elif what == "accel_dps2":
                accel[j] = math.radians(v)
            else:
                torque[j] = v
    return Limits(margin, speed, accel, torque, screw, warn, step, assumed)


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    severity: Literal["error", "warning"]
    worst: float | None
    limit: float | None
    unit: str
    first_violation_s: float | None
    joint: str | None
    summary: str
    assumed: bool = False
    applicable: bool = True

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "ok": self.ok, "severity": self.severity,
                "worst": self.worst, "limit": self.limit, "unit": self.unit,
                "first_violation_s": self.first_violation_s, "joint": self.joint,
                "summary": self.summary, "assumed": self.assumed,
                "applicable": self.applicable}


@dataclass(frozen=True)
class Violation:
    """One stretch of consecutive violating samples, reported at its worst sample."""

    check: str
    t_s: float
    index: int
    start_s: float
    end_s: float
    start_index: int
    end_index: int
    value: float | None  # None: it could not be computed there (the leg cannot reach)
    limit: float
    unit: str
    joint: str | None
    message: str
    #: what is wrong, as a code (``above_max``, ``speed_over``, ...; "" when not given) and
    #: its numbers in SI (``angle_rad``, ``limit_rad_s``, ``by_m`` ...): the web layer
    #: writes them in its units and the pages say them in their language
    code: str = ""
    params: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def to_dict(self) -> dict[str, Any]:
        return {"check": self.check, "t_s": self.t_s, "index": self.index,
                "start_s": self.start_s, "end_s": self.end_s,
                "start_index": self.start_index, "end_index": self.end_index,
                "value": self.value, "limit": self.limit, "unit": self.unit,
                "joint": self.joint, "message": self.message}


@dataclass(frozen=True, eq=False)
class Report:
    """The validation of one trajectory. Arrays are SI, shape ``(N,)`` or ``(N, k)``."""

    valid: bool
    checks: tuple[Check, ...]
    violations: tuple[Violation, ...]
    t_s: np.ndarray
    p_m: np.ndarray
    hip_rad: np.ndarray
    knee_rad: np.ndarray
    hip_rate: np.ndarray
    knee_rate: np.ndarray
    hip_acc: np.ndarray
    knee_acc: np.ndarray
    torque_nm: np.ndarray           # (N, 3): hip, knee, ankle
    bad: Mapping[str, np.ndarray]   # check -> (N,) bool
    actuators: Mapping[str, np.ndarray]  # hip_screw_m, knee_screw_m, knee_d2_m, ... (ESCM)
    limits: Limits
    #: how the motion was checked (continuous time: points, spans, the bound); empty for
    #: a per-sample check of given samples
    checked: Mapping[str, Any] = field(default_factory=dict)
    #: with an ankle profile: ``ankle_rad``, ``ankle_rate``, ``ankle_acc`` (N,) at ``t_s``
    #: (and ``torque_nm`` then holds the torques of the moving ankle); else empty
    ankle: Mapping[str, np.ndarray] = field(default_factory=dict)

    def check(self, name: str) -> Check:
        return next(c for c in self.checks if c.name == name)

    @property
    def failed(self) -> list[str]:
        return [c.name for c in self.checks if not c.ok and c.severity == "error"]


# -- helpers -----------------------------------------------------------------------------

def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges of consecutive True values."""
    if not mask.any():
        return []
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _stretches(check: str, mask: np.ndarray, score: np.ndarray, t: np.ndarray,
               describe, unit: str, joint: str | None) -> list[Violation]:
    """A violation for each run of ``mask``, at the sample of highest ``score``."""
    out = []
    for a, b in _runs(mask)[:MAX_STRETCHES_PER_CHECK]:
        i = a + int(np.argmax(score[a:b]))
        value, limit, message = describe(i)
        out.append(Violation(check, float(t[i]), i, float(t[a]), float(t[b - 1]), a, b - 1,
                             None if value is None else float(value), float(limit), unit, joint,
                             message))
    return out


def _fmt_t(t: float) -> str:
    return f"t = {t:.2f} s"


def _escm_params(dev: Device) -> np.ndarray:
    if dev.actuator_kind != "escm":
        return np.zeros(12)
    from .mechanism import HipESCM, KneeESCM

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
    from ._fast import N_OUT, OUT, joint_pass
    from .model import _consts, planar_chain

    k = _consts(planar_chain(leg))
    dyn = np.array([k.d11, k.d22, k.d33, k.a12.real, k.a12.imag, k.a13.real, k.a13.imag,
                    k.a23.real, k.a23.imag, k.gb1.real, k.gb1.imag, k.gb2.real, k.gb2.imag,
                    k.gb3.real, k.gb3.imag])
    n = s.t_s.shape[0]
    out = np.empty((N_OUT, n))
    reach = np.empty(n, dtype=np.bool_)
    mid = 0.5 * (leg.hip_min_rad + leg.hip_max_rad)
    joint_pass(np.ascontiguousarray(s.p_m), np.ascontiguousarray(s.v_m_s),
               np.ascontiguousarray(s.a_m_s2), leg.thigh_m, leg.crus_m, mid, dyn,
               _escm_params(dev), out, reach)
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


# -- the validator -----------------------------------------------------------------------

def validate(leg: Leg, motion, limits: Limits | None = None, *,
             device: Device | None = None, sample_hz: float = 100.0) -> Report:
    """A trajectory or a motion: :func:`validate_motion` (every instant).  ``Samples``
    (given p, v, a): :func:`validate_samples`, which checks those samples only."""
    if isinstance(motion, Samples):
        return validate_samples(leg, motion, limits, device=device)
    return validate_motion(leg, motion, limits, device=device, sample_hz=sample_hz)


def validate_samples(leg: Leg, samples: Samples, limits: Limits | None = None, *,
                     device: Device | None = None) -> Report:
    """Check the given samples (and only them) against every limit.

    Not a safety verdict on a motion (what happens between the samples is not looked
    at): that is :func:`validate_motion`.  Kept for per-sample diagnostics and tests.

    Args:
        leg: the patient (effective hip range: posture applied).
        samples: ``t_s (N,)``, ``p_m``, ``v_m_s``, ``a_m_s2 (N, 2)``; N >= 2.
        limits: from :func:`make_limits` (default: the device's).
    """
    dev = device or leg.device
    lim = limits or make_limits(dev)
    t = samples.t_s
    n = t.shape[0]
    if n < 2:
        raise InputError("trajectory", n, "at least 2 samples", "a trajectory needs 2 or more samples")
    rows, reach = _per_sample(leg, dev, samples)
    hip, knee = rows["hip"], rows["knee"]
    hd, kd, hdd, kdd = rows["hd"], rows["kd"], rows["hdd"], rows["kdd"]
    checks: list[Check] = []
    violations: list[Violation] = []
    bad: dict[str, np.ndarray] = {}
    finite_q = reach  # the compiled pass sets the angles to NaN exactly where unreachable

    # -- workspace: reach and joint limits (with margin) ----------------------------------
    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    m = lim.margin_rad
    lo = {"hip": h0 + m, "knee": k0 + m}
    hi = {"hip": h1 - m, "knee": k1 - m}
    with np.errstate(invalid="ignore"):
        ex_h = np.maximum(hip - hi["hip"], lo["hip"] - hip)
        ex_k = np.maximum(knee - hi["knee"], lo["knee"] - knee)
    all_reached = bool(finite_q.all())
    if not all_reached:
        ex_h = np.where(finite_q, ex_h, np.inf)
        ex_k = np.where(finite_q, ex_k, np.inf)
    excess = np.maximum(ex_h, ex_k)
    ws_bad = excess > _ANGLE_TOL
    if ws_bad.any() and m == 0.0:
        # Near the straight knee an angle is ill-conditioned in the position (dk ~ dr /
        # sin k): a sample within 10 nm of the workspace counts as inside, as the
        # planners' circles do.
        from .workspace import Workspace

        idx = np.flatnonzero(ws_bad & finite_q)
        near = Workspace(leg).boundary_distance(samples.p_m[idx]) <= _POINT_TOL_M
        ws_bad[idx[near]] = False
        excess[idx[near]] = 0.0
    bad["workspace"] = ws_bad

    def ws_describe(i: int):
        if not finite_q[i]:
            x, y = samples.p_m[i] * 1e3
            return math.inf, 0.0, (f"the point ({x:.1f}, {y:.1f}) mm at {_fmt_t(t[i])} is beyond "
                                   "the leg's reach")
        j = "hip" if ex_h[i] >= ex_k[i] else "knee"
        q = hip[i] if j == "hip" else knee[i]
        above = q > hi[j]
        lim_v = hi[j] if above else lo[j]
        what = "maximum" if above else "minimum"
        extra = ""
        if j == "hip" and above and leg.hip_capped and abs(h1 - leg.hip_cap_rad) < 1e-12:
            extra = f" (the {leg.posture} posture's cap)"
        if m > 0:
            extra += f" with a {math.degrees(m):g} deg margin"
        return (_deg(max(ex_h[i], ex_k[i])), 0.0,
                f"{j} reaches {_deg(q):.1f} deg at {_fmt_t(t[i])}; this patient's {what} is "
                f"{_deg(lim_v):g} deg{extra}")

    v_ws = _stretches("workspace", ws_bad, excess if all_reached else
                      np.where(np.isfinite(excess), excess, 1e9), t, ws_describe, "deg", None)
    violations += v_ws
    worst_ws = float(np.max(excess))
    checks.append(Check(
        "workspace", not ws_bad.any(), "error",
        math.inf if not math.isfinite(worst_ws) else _deg(worst_ws), 0.0, "deg",
        v_ws[0].start_s if v_ws else None, None,
        ("every sample is reachable within the patient's joint limits (worst "
         f"{max(_deg(-worst_ws), 0.0):.2f} deg inside)") if not ws_bad.any() else v_ws[0].message))

    # -- joint speed and acceleration -----------------------------------------------------
    rates = {"hip": hd, "knee": kd, "ankle": np.zeros(n)}
    accs = {"hip": hdd, "knee": kdd, "ankle": np.zeros(n)}

    def joint_check(name: str, values: Mapping[str, np.ndarray], limits_by_joint: Mapping[str, float],
                    unit: str, to_unit, verb: str, assumed_key: str, joints=("hip", "knee")):
        nonlocal violations
        mask_all = np.zeros(n, dtype=bool)
        best = (-1.0, None, 0.0, 0.0)  # ratio, joint, value, limit
        first = None
        vs: list[Violation] = []
        unchecked = 0
        for j in joints:
            a = np.abs(values[j])
            L = limits_by_joint[j]
            # NaN: no finite value (the leg cannot reach the point): it cannot be verified,
            # so it fails, and the message says why rather than quoting a number
            mask = ~(a <= L * (1 + _REL))
            mask_all |= mask
            peak = float(a.max())  # NaN if any sample is unknown: then the known samples' peak
            unknown = None
            if math.isnan(peak):
                unknown = np.isnan(a)
                unchecked = max(unchecked, int(unknown.sum()))
                peak = float(np.fmax.reduce(a))  # NaN-ignoring, no copy; NaN if all unknown
                a = np.where(unknown, np.inf, a)  # the stretch's worst sample: an unknown one
            ratio = peak / L if L > 0 and math.isfinite(peak) else -1.0
            if ratio > best[0] or best[1] is None:
                best = (ratio, j, peak, L)

            def describe(i, j=j, a=a, L=L, unknown=unknown):
                if unknown is not None and unknown[i]:
                    return (None, to_unit(L),
                            f"{j} {name.removeprefix('joint_')} cannot be checked at {_fmt_t(t[i])}: "
                            "the leg cannot reach the point there (see the workspace check)")
                return (to_unit(a[i]), to_unit(L),
                        f"{j} {verb} {to_unit(a[i]):.1f} {unit} at {_fmt_t(t[i])}; the limit is "
                        f"{to_unit(L):g} {unit}")

            vs += _stretches(name, mask, a, t, describe, unit, j)
        vs.sort(key=lambda v: v.start_s)
        if vs:
            first = vs[0].start_s
        bad[name] = mask_all
        violations += vs
        _, j, peak, L = best
        is_assumed = any(lim.assumed.get(f"{jj}_{assumed_key}", False) for jj in joints)
        known_bad = [v for v in vs if v.value is not None]
        if not vs:
            summary = f"{j} peaks at {to_unit(peak):.1f} {unit} of {to_unit(L):g} {unit}"
        elif known_bad:
            summary = known_bad[0].message
        else:
            summary = (f"cannot be checked at {unchecked} sample(s) the leg cannot reach (see the "
                       "workspace check)" + (f"; elsewhere {j} peaks at {to_unit(peak):.1f} {unit} of "
                                             f"{to_unit(L):g} {unit}" if math.isfinite(peak) else ""))
        if is_assumed:
            summary += " (device limit assumed, not published)"
        checks.append(Check(name, not vs, "error", to_unit(peak) if math.isfinite(peak) else None,
                            to_unit(L), unit, first, j, summary, is_assumed))

    joint_check("joint_speed", rates, lim.max_speed_rad_s, "deg/s", math.degrees, "turns at",
                "max_speed_dps")
    joint_check("joint_acceleration", accs, lim.max_accel_rad_s2, "deg/s^2", math.degrees,
                "accelerates at", "max_accel_dps2")

    # -- torques (inverse dynamics) -------------------------------------------------------
    tau = rows["tau"]  # (N, 3) view: hip, knee, ankle
    torques = {"hip": rows["tau_hip"], "knee": rows["tau_knee"], "ankle": rows["tau_ankle"]}
    joint_check("joint_torque", torques, lim.max_torque_nm, "N m", float, "needs",
                "max_torque_nm", joints=JOINTS)

    # -- actuators (ESCM lead screws) -----------------------------------------------------
    actuators: dict[str, np.ndarray] = {}
    if dev.actuator_kind == "escm":
        _actuator_checks(dev, leg, lim, t, rows, hd, kd, tau, finite_q, checks, violations,
                         bad, actuators)
    else:
        for name in ("actuator_stroke", "actuator_speed"):
            bad[name] = np.zeros(n, dtype=bool)
            checks.append(Check(name, True, "error", None, None, "mm" if name.endswith("stroke")
                                else "mm/s", None, None,
                                f"not applicable: {dev.id} drives its joints with motors, not "
                                "lead screws", applicable=False))

    # -- singularity (warning) ------------------------------------------------------------
    margin_to_straight = np.where(finite_q, np.abs(knee), np.inf)
    near = margin_to_straight < lim.singularity_warn_rad
    bad["singularity"] = near
    v_s = _stretches("singularity", near, -margin_to_straight, t, lambda i: (
        _deg(margin_to_straight[i]), _deg(lim.singularity_warn_rad),
        f"the knee comes within {_deg(margin_to_straight[i]):.1f} deg of full extension at "
        f"{_fmt_t(t[i])} (near-singular: speeds there need care)"), "deg", "knee")
    violations += v_s
    worst_sing = float(np.min(margin_to_straight))
    checks.append(Check("singularity", not near.any(), "warning", _deg(worst_sing)
                        if math.isfinite(worst_sing) else None, _deg(lim.singularity_warn_rad),
                        "deg", v_s[0].start_s if v_s else None, "knee",
                        v_s[0].message if v_s else
                        f"the knee stays {_deg(worst_sing):.1f} deg or more from full extension"))

    # -- continuity ------------------------------------------------------------------------
    step = rows["step"]
    jump = step > lim.max_step_m * (1 + _REL)
    bad["continuity"] = jump
    v_c = _stretches("continuity", jump, step, t, lambda i: (
        step[i] * 1e3, lim.max_step_m * 1e3,
        f"the ankle jumps {step[i] * 1e3:.1f} mm between samples at {_fmt_t(t[i])}; at most "
        f"{lim.max_step_m * 1e3:g} mm is allowed"), "mm", None)
    violations += v_c
    checks.append(Check("continuity", not jump.any(), "error", float(step.max() * 1e3),
                        lim.max_step_m * 1e3, "mm", v_c[0].start_s if v_c else None, None,
                        v_c[0].message if v_c else
                        f"largest step between samples {step.max() * 1e3:.2f} mm"))

    order = {name: i for i, name in enumerate(CHECK_NAMES)}
    checks.sort(key=lambda c: order[c.name])
    violations.sort(key=lambda v: (v.start_s, order[v.check]))
    valid = all(c.ok for c in checks if c.severity == "error")
    for arr in (hip, knee, hd, kd, hdd, kdd, tau):
        arr.flags.writeable = False
    return Report(valid, tuple(checks), tuple(violations), t, samples.p_m, hip, knee, hd, kd, hdd,
                  kdd, tau, bad, actuators, lim)


# -- continuous time ---------------------------------------------------------------------

class _WarpedSource:
    """A trajectory played through a :class:`robot.motion.RateRamp` (wall time), as an
    end-point motion with its own check grid (jerk by the chain rule)."""

    def __init__(self, traj, ramp, duration_s: float, offset_s: float):
        self.traj, self.ramp = traj, ramp
        self.start_s = float(ramp.t0_s)
        self.total_duration_s = float(duration_s)
        self._off = offset_s
        self._D = float(traj.total_duration_s)
        self.kind = getattr(traj, "kind", "warped")

    def evaluate(self, t_s):
        t = np.asarray(t_s, dtype=float)
        tau, r, rd = self.ramp.at(t)
        done = tau >= self._D
        p, v, a = self.traj.evaluate(np.clip(tau, 0.0, self._D) + self._off)
        r = np.where(done, 0.0, r)[..., None]
        rd = np.where(done, 0.0, rd)[..., None]
        return p, v * r, a * r * r + v * rd

    def check_segments(self):
        from .motion import SMOOTHSTEP_MAX_SLOPE
        from .plans.trajectory import S2_MAX, _segs

        P1, P2, P3 = self.traj.derivative_bounds()
        rp = self.ramp
        rmax = max(rp.rate0, rp.rate1)
        dr = abs(rp.rate1 - rp.rate0)
        T = rp.duration_s
        j3 = P3 * rmax**3
        if T > 0.0:
            j3 += 3.0 * P2 * rmax * SMOOTHSTEP_MAX_SLOPE * dr / T + P1 * S2_MAX * dr / T**2
        base = self.traj.check_segments().max_cell_s
        h = min(self.total_duration_s / 1024, base / max(rmax, 1e-12))
        if T > 0.0:
            h = min(h, T / 64)
        n = max(1, math.ceil(self.total_duration_s / h - 1e-9))
        return _segs([(self.start_s, self.start_s + self.total_duration_s, n, j3)])


class _PlayedSource:
    """A stretch of a trajectory as played through a :class:`robot.played.TimeLaw` (rate
    ramps forwards or backwards, a loop period, a hold at the end), wall times
    ``start_s .. start_s + total_duration_s``, with a proven check grid.

    The grid splits the stretch where the law changes piece or ends a ramp and where the
    motion time crosses ``0``, the end or a multiple of the loop period (the played motion
    is smooth between those instants); on each part the end point's jerk is bounded by the
    chain rule, ``|d^3 p/dt^3| <= P3 r^3 + 3 P2 r |r'| + P1 |r''|`` with ``r <= max(rate0,
    rate1)``, ``|r'| <= |dr| SMOOTHSTEP_MAX_SLOPE / T``, ``|r''| <= |dr| S2_MAX / T^2``
    (``P1..P3`` the trajectory's :meth:`derivative_bounds`)."""

    def __init__(self, window):
        self.w = window
        self.played = window.played
        self.traj = self.played.motion.trajectory
        self.start_s = float(window.start_s)
        self.total_duration_s = float(window.duration_s)
        self.kind = getattr(self.traj, "kind", "played")

    def evaluate(self, t_s):
        return self.played.cartesian(np.atleast_1d(np.asarray(t_s, dtype=float)))

    def _crossings(self, a: float, b: float) -> list[float]:
        """Wall times in ``(a, b)`` where the motion time crosses 0, the end or a period
        multiple (the law is monotone between ``a`` and ``b``: one piece, one ramp state)."""
        pl = self.played
        tau = pl.law.at(np.array([a, b]))[0]
        ta, tb = float(tau[0]), float(tau[1])
        lo, hi = min(ta, tb), max(ta, tb)
        targets = [x for x in (0.0, pl.end_s) if lo < x < hi]
        if pl.period_s:
            k0, k1 = math.floor(lo / pl.period_s) + 1, math.ceil(hi / pl.period_s) - 1
            targets += [k * pl.period_s for k in range(k0, k1 + 1) if lo < k * pl.period_s < hi]
        out = []
        for x in sorted(set(targets)):
            u, v = a, b  # bisection on the monotone law
            for _ in range(80):
                m = 0.5 * (u + v)
                tm = float(pl.law.at(np.array([m]))[0][0])
                if (tm < x) == (ta < tb):
                    u = m
                else:
                    v = m
            out.append(0.5 * (u + v))
        return out

    def check_segments(self):
        from .motion import SMOOTHSTEP_MAX_SLOPE
        from .plans.trajectory import S2_MAX, _segs

        P1, P2, P3 = self.traj.derivative_bounds()
        base = self.traj.check_segments().max_cell_s
        t0, t1 = self.start_s, self.start_s + self.total_duration_s
        pieces = self.played.law.pieces
        nxt = [p.t0_s for p in pieces[1:]] + [math.inf]
        rows = []
        for p, stop in zip(pieces, nxt, strict=True):
            rp = p.ramp
            parts = [(p.t0_s, min(p.end_s, stop), True), (min(p.end_s, stop), stop, False)]
            if p is pieces[0]:
                parts.insert(0, (-math.inf, p.t0_s, False))  # held at the first start
            for a, b, ramping in parts:
                a, b = max(a, t0), min(b, t1)
                if b <= a:
                    continue
                T = rp.duration_s if ramping else 0.0
                rmax = max(rp.rate0, rp.rate1) if ramping else rp.rate1
                if not ramping and b <= p.t0_s:
                    rmax = 0.0
                j3 = P3 * rmax**3
                h = base / max(rmax, 1e-12)
                if T > 0.0:
                    dr = abs(rp.rate1 - rp.rate0)
                    j3 += 3.0 * P2 * rmax * SMOOTHSTEP_MAX_SLOPE * dr / T + P1 * S2_MAX * dr / T**2
                    h = min(h, T / 64)
                cuts = [a, *self._crossings(a, b), b]
                for u, v in zip(cuts, cuts[1:], strict=False):
                    if v > u:
                        rows.append((u, v, max(1, math.ceil((v - u) / h - 1e-9)), j3))
        if not rows:
            rows.append((t0, t1, 1, 0.0))
        return _segs(rows)


class _JointSource:
    """Any :class:`robot.motion.JointMotion`, as the end-point motion of its hip and knee
    (forward kinematics); its grid's jerk bound is *estimated* (twice the largest finite
    difference of the acceleration on the grid), so its verdict is not a proof."""

    proven = False

    def __init__(self, leg, motion):
        self.leg, self.motion = leg, motion
        self.start_s = float(getattr(motion, "start_s", 0.0))
        self.total_duration_s = float(motion.duration_s)
        self.kind = "joint motion"

    def evaluate(self, t_s):
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        js = self.motion.joint_state(t)
        h, k = js.q[:, 0], js.q[:, 1]
        hd, kd, hdd, kdd = js.qd[:, 0], js.qd[:, 1], js.qdd[:, 0], js.qdd[:, 1]
        l1, l2 = self.leg.thigh_m, self.leg.crus_m
        w = hd + kd
        e1 = np.stack([np.cos(h), np.sin(h)], -1)
        e12 = np.stack([np.cos(h + k), np.sin(h + k)], -1)
        n1 = np.stack([-e1[:, 1], e1[:, 0]], -1)
        n12 = np.stack([-e12[:, 1], e12[:, 0]], -1)
        p = l1 * e1 + l2 * e12
        v = l1 * hd[:, None] * n1 + l2 * w[:, None] * n12
        a = (l1 * (hdd[:, None] * n1 - (hd * hd)[:, None] * e1)
             + l2 * ((hdd + kdd)[:, None] * n12 - (w * w)[:, None] * e12))
        return p, v, a

    def check_segments(self):
        from .plans.trajectory import _segs

        T = self.total_duration_s
        n = max(64, min(200_000, math.ceil(T / 1e-3)))
        t = np.linspace(self.start_s, self.start_s + T, n + 1)
        _, _, a = self.evaluate(t)
        jerk = np.linalg.norm(np.diff(a, axis=0), axis=1) / np.diff(t)
        return _segs([(self.start_s, self.start_s + T, n, 2.0 * float(jerk.max()) + 1e-9)])


def _source(leg, motion):
    """The end-point motion behind ``motion`` and whether its bounds are proven."""
    from .motion import TrajectoryMotion, WarpedMotion

    if hasattr(motion, "check_segments") and hasattr(motion, "evaluate"):
        return motion, True
    if isinstance(motion, TrajectoryMotion):
        return motion.trajectory, True
    if isinstance(motion, WarpedMotion) and isinstance(motion.motion, TrajectoryMotion):
        tm = motion.motion
        return _WarpedSource(tm.trajectory, motion.ramp, motion.duration_s, tm._t0), True
    played = getattr(motion, "played", None)
    if played is not None and isinstance(getattr(played, "motion", None), TrajectoryMotion):
        return _PlayedSource(motion), True
    if isinstance(motion, JointMotion):
        return _JointSource(leg, motion), False
    raise TypeError(f"validate_motion: a trajectory or a JointMotion, got {type(motion).__name__}")


def _kernel(leg: Leg, dev: Device, lim: Limits):
    from .continuous import Kernel, mechanism_bounds
    from .model import _consts, planar_chain

    k = _consts(planar_chain(leg))
    dyn = np.array([k.d11, k.d22, k.d33, k.a12.real, k.a12.imag, k.a13.real, k.a13.imag,
                    k.a23.real, k.a23.imag, k.gb1.real, k.gb1.imag, k.gb2.real, k.gb2.imag,
                    k.gb3.real, k.gb3.imag])
    escm = _escm_params(dev)
    mech = mechanism_bounds(tuple(escm.tolist()), (dev.joint("hip").min_rad, dev.joint("hip").max_rad),
                            (dev.joint("knee").min_rad, dev.joint("knee").max_rad))
    limv = np.array([lim.max_speed_rad_s["hip"], lim.max_speed_rad_s["knee"],
                     lim.max_accel_rad_s2["hip"], lim.max_accel_rad_s2["knee"]])
    mid = 0.5 * (leg.hip_min_rad + leg.hip_max_rad)
    return Kernel(leg.thigh_m, leg.crus_m, mid, dyn, escm, mech, limv)


def _items(leg: Leg, dev: Device, lim: Limits) -> list:
    from .continuous import Item

    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    m = lim.margin_rad
    lo_h, hi_h, lo_k, hi_k = h0 + m, h1 - m, k0 + m, k1 - m
    it = [
        Item("workspace", "hip", 0, "hip", None, hi_h, 0.0, _ANGLE_TOL, "max", "q_hip", "max"),
        Item("workspace", "hip", 1, "hip", None, lo_h, 0.0, _ANGLE_TOL, "max", "q_hip", "min"),
        Item("workspace", "knee", 0, "knee", None, hi_k, 0.0, _ANGLE_TOL, "max", "q_knee", "max"),
        Item("workspace", "knee", 1, "knee", None, lo_k, 0.0, _ANGLE_TOL, "max", "q_knee", "min"),
    ]
    for j, row in (("hip", "hd"), ("knee", "kd")):
        L = lim.max_speed_rad_s[j]
        it.append(Item("joint_speed", j, 2, row, None, 0.0, L, L * _REL, "max", "qd"))
    for j, row in (("hip", "hdd"), ("knee", "kdd")):
        L = lim.max_accel_rad_s2[j]
        it.append(Item("joint_acceleration", j, 2, row, None, 0.0, L, L * _REL, "mean", "qdd"))
    for j in JOINTS:
        L = lim.max_torque_nm[j]
        it.append(Item("joint_torque", j, 2, f"tau_{j}", None, 0.0, L, L * _REL, "mean", f"tau_{j}"))
    if dev.actuator_kind == "escm":
        from .mechanism import KneeLimits

        kl = KneeLimits.from_device(dev)
        hs_lo, hs_hi = _hip_stroke(_hip_escm(dev), dev.joint("hip").min_rad, dev.joint("hip").max_rad)
        for label, row, lo, hi, joint in (
                ("hip screw length", "hip_screw", hs_lo, hs_hi, "hip"),
                ("knee screw length d_LS2", "knee_screw", kl.screw_min_m, kl.screw_max_m, "knee"),
                ("knee d2", "knee_d2", kl.d2_min_m, kl.d2_max_m, "knee")):
            sl = "knee_d2" if row == "knee_d2" else row
            it.append(Item("actuator_stroke", joint, 0, row, None, hi, 0.0, 1e-9, "max", sl,
                           f"{label}|{lo}|{hi}"))
            it.append(Item("actuator_stroke", joint, 1, row, None, lo, 0.0, 1e-9, "max", sl,
                           f"{label}|{lo}|{hi}"))
        L = lim.screw_max_speed_m_s
        for j, lev, rate in (("hip", "hip_lever", "hd"), ("knee", "knee_lever", "kd")):
            it.append(Item("actuator_speed", j, 3, lev, rate, 0.0, L, L * _REL, "mean",
                           f"{j}_screw_speed"))
    warn = lim.singularity_warn_rad
    it.append(Item("singularity", "knee", 4, "knee", None, 0.0, -warn, 0.0, "max", None))
    return it


def _hip_escm(dev: Device):
    from .mechanism import HipESCM

    return HipESCM.from_device(dev)


def _returned_times(src, sample_hz: float, max_samples: int) -> np.ndarray:
    from .plans.freeform import _number

    hz = _number("sample_hz", sample_hz, lo=0.0, hi=1e4, unit="Hz")
    t0, T = float(getattr(src, "start_s", 0.0)), float(src.total_duration_s)
    given = getattr(getattr(src, "base", src), "t_s", None)
    if given is not None and getattr(src, "kind", "") == "samples":
        t = t0 + (np.asarray(given) - given[0]) * (T / (given[-1] - given[0]))
        if t.shape[0] > max_samples:
            idx = np.unique(np.linspace(0, t.shape[0] - 1, max_samples).round().astype(np.int64))
            t = t[idx]
        return t
    n = max(2, min(int(math.ceil(T * hz - 1e-9)) + 1, max_samples))
    return np.linspace(t0, t0 + T, n)


def validate_motion(leg: Leg, motion, limits: Limits | None = None, *,
                    device: Device | None = None, sample_hz: float = 100.0,
                    max_samples: int | None = None, first_failure: bool = False,
                    ankle=None) -> Report:
    """Check a motion against every limit at every instant (:mod:`robot.continuous` has
    the argument).  The verdict does not depend on ``sample_hz``, which only sets how
    densely the report's samples (``t_s``, ``hip_rad``, ...) are given (at most
    :data:`robot.bounds.MAX_RETURNED_SAMPLES`, decimated beyond).

    Args:
        leg: the patient (effective hip range: posture applied).
        motion: a trajectory of :mod:`robot.plans.trajectory` (also a
            :func:`~robot.plans.trajectory.time_scaled` one: a speed factor), a
            :class:`robot.motion.TrajectoryMotion`, a :class:`robot.motion.WarpedMotion`
            of one (a pause, stop or speed change), or any :class:`robot.motion.JointMotion`
            (then the bound between checks is estimated, not proven: ``checked["proven"]``).
        limits: from :func:`make_limits` (default: the device's).
        first_failure: stop checking once a limit fails (a verdict for a caller that
            only needs yes or no, e.g. a player choosing a ramp); the report then names
            what failed first, not every stretch that fails.
        ankle: an :class:`robot.ankle_profile.AnkleProfile` moving the ankle on the
            motion's time base (default None: the ankle held at 0, as before).  Adds the
            checks ``ankle_range`` (the patient's ankle ROM, with the margin),
            ``ankle_speed`` and ``ankle_acceleration`` (the ankle's limits), all over
            continuous time (:func:`_ankle_kernel` states the bounds), and the torques of
            every joint then come from the dynamics with the ankle moving.  A flexion
            profile is a function of time: it needs a trajectory (or a time-scaled one),
            and the whole span is checked (no periodic shortcut).

    Raises:
        InputError: the motion needs more check points than
            :data:`robot.bounds.MAX_CHECK_POINTS` (field ``trajectory``), or a bad
            ``sample_hz``.
    """
    from .bounds import MAX_RETURNED_SAMPLES
    from .continuous import Engine, compiled_evaluate, merge_runs
    from .plans.trajectory import compiled

    dev = device or leg.device
    lim = limits or make_limits(dev)
    src, proven = _source(leg, motion)
    items = _items(leg, dev, lim)
    kernel = _kernel(leg, dev, lim)
    segs = src.check_segments()
    names: dict[str, Any] = {}
    t_lo = float(getattr(src, "start_s", 0.0))
    if ankle is None:
        ankle = _played_foot_angle(motion)
    if ankle is not None:
        if not ankle.follows_leg and isinstance(src, (_WarpedSource, _PlayedSource, _JointSource)):
            raise InputError("trajectory.ankle.mode", ankle.mode,
                             "'foot_angle' for a ramped, paused or joint-space motion",
                             "a flexion profile runs on a trajectory's own time base; this "
                             "motion is ramped or paused")
        kernel, names = _ankle_kernel(leg, kernel, ankle, t_lo, float(src.total_duration_s))
        items += _ankle_items(leg, lim)
        if not ankle.follows_leg:
            segs = _whole_span(src, segs)
    t_ret = _returned_times(src, sample_hz, max_samples or MAX_RETURNED_SAMPLES)
    # the fused compiled passes for a compiled trajectory; an ankle profile's kernel (rows
    # of its own) runs through the detailed passes (robot.continuous.Engine)
    form = compiled(src) if ankle is None else None
    if form is not None:
        eng = Engine(compiled_evaluate(form), kernel, items, form)
    else:
        eng = Engine(src.evaluate, kernel, items, **names)
    eng.run(segs, stop_on_failure=first_failure)
    if not (first_failure and eng.failed()):
        eng.refine_peaks(t_lo, t_lo + float(src.total_duration_s))

    # returned samples
    p, v, a = src.evaluate(t_ret)
    rows, reach = _per_sample(leg, dev, Samples(t_ret, p, v, a))
    ankle_rows: dict[str, np.ndarray] = {}
    if ankle is not None:
        ankle_rows = _ankle_samples(leg, ankle, t_ret, rows, t_lo, float(src.total_duration_s))
    gap = 2.0 * max(eng.max_cell_s, 1e-12)
    ws_near = None
    if lim.margin_rad == 0.0:
        from .workspace import Workspace

        ws = Workspace(leg)

        def ws_near(tw):
            return float(ws.boundary_distance(src.evaluate(np.array([tw]))[0])[0]) <= _POINT_TOL_M

    per_check: dict[str, list] = {name: [] for name in CHECK_NAMES + ANKLE_CHECKS}
    for itm, tr in zip(items, eng.track, strict=True):
        runs = merge_runs(tr.runs, gap)
        if itm.check == "workspace" and ws_near is not None:
            runs = [r for r in runs if not (math.isfinite(r[3]) and ws_near(r[2]))]
        per_check[itm.check].append((itm, tr, runs))
    return _build_report(leg, dev, lim, src, segs, eng, per_check, t_ret, p, rows, reach, proven,
                         ankle_rows)


_UNITS = {"workspace": ("deg", math.degrees), "joint_speed": ("deg/s", math.degrees),
          "joint_acceleration": ("deg/s^2", math.degrees), "joint_torque": ("N m", float),
          "actuator_stroke": ("mm", lambda x: x * 1e3), "actuator_speed": ("mm/s", lambda x: x * 1e3),
          "singularity": ("deg", math.degrees), "ankle_range": ("deg", math.degrees),
          "ankle_speed": ("deg/s", math.degrees), "ankle_acceleration": ("deg/s^2", math.degrees)}
_VERB = {"joint_speed": "turns at", "joint_acceleration": "accelerates at", "joint_torque": "needs",
         "ankle_speed": "turns at", "ankle_acceleration": "accelerates at"}
_OVER = {"joint_speed": "speed_over", "joint_acceleration": "acceleration_over",
         "joint_torque": "torque_over", "ankle_speed": "speed_over",
         "ankle_acceleration": "acceleration_over"}
#: the SI unit of each over-the-limit check's params (``worst_rad_s``, ``limit_nm``)
_SI_UNIT = {"joint_speed": "rad_s", "joint_acceleration": "rad_s2", "joint_torque": "nm",
            "ankle_speed": "rad_s", "ankle_acceleration": "rad_s2"}
_ASSUMED_KEY = {"joint_speed": "max_speed_dps", "joint_acceleration": "max_accel_dps2",
                "joint_torque": "max_torque_nm", "ankle_speed": "max_speed_dps",
                "ankle_acceleration": "max_accel_dps2"}


def _build_report(leg, dev, lim, src, segs, eng, per_check, t_ret, p_ret, rows, reach,
                  proven, ankle_rows=None) -> Report:
    n = t_ret.shape[0]
    checks: list[Check] = []
    violations: list[Violation] = []
    bad: dict[str, np.ndarray] = {}

    def index(ts: float) -> int:
        i = int(np.searchsorted(t_ret, ts))
        if i >= n:
            return n - 1
        if i > 0 and ts - t_ret[i - 1] < t_ret[i] - ts:
            return i - 1
        return i

    def mask_of(vs: list[Violation]) -> np.ndarray:
        m = np.zeros(n, dtype=bool)
        for v in vs:
            a = int(np.searchsorted(t_ret, v.start_s - 1e-12))
            b = int(np.searchsorted(t_ret, v.end_s + 1e-12, side="right"))
            m[a:b] = True
            m[index(v.t_s)] = True
        return m

    def violation(check, itm, s, e, tw, value, limit, unit, message, code="",
                  params=None) -> Violation:
        return Violation(check, tw, index(tw), s, e, index(s), index(e), value, limit, unit,
                         itm.joint if itm is not None else None, message, code, params or {})

    escm = dev.actuator_kind == "escm"
    for name in CHECK_NAMES + tuple(n for n in ANKLE_CHECKS if per_check.get(n)):
        if name == "continuity":
            continue
        if name in ("actuator_stroke", "actuator_speed") and not escm:
            bad[name] = np.zeros(n, dtype=bool)
            checks.append(Check(name, True, "error", None, None, "mm" if name.endswith("stroke")
                                else "mm/s", None, None,
                                f"not applicable: {dev.id} drives its joints with motors, not "
                                "lead screws", applicable=False))
            continue
        unit, conv = _UNITS[name]
        vs: list[Violation] = []
        for itm, tr, runs in per_check[name]:
            for s, e, tw, w in runs[:MAX_STRETCHES_PER_CHECK]:
                vs.append(_describe(name, itm, s, e, tw, w, unit, conv, lim, leg, src, violation))
            for a, b, u in tr.uncertified[:MAX_STRETCHES_PER_CHECK]:
                lim_u = conv(itm.limit) if name not in ("workspace", "actuator_stroke") else 0.0
                val = conv(u) if math.isfinite(u) else None
                vs.append(violation(name, itm, a, b, 0.5 * (a + b), val, lim_u, unit,
                                    f"{itm.joint or ''} {name.replace('_', ' ')} could not be "
                                    f"certified between check points at t = {a:.3f}..{b:.3f} s "
                                    "(the motion runs at its limit there, or near the straight "
                                    "knee): slow it down a little", "uncertified",
                                    {"check": name, "joint": itm.joint, "from_s": a, "to_s": b}))
        if name == "joint_acceleration":
            for ts, dv in segs.steps:
                vs.append(Violation(name, ts, index(ts), ts, ts, index(ts), index(ts), None,
                                    math.degrees(lim.max_accel_rad_s2["knee"]), unit, None,
                                    f"the velocity jumps by {dv * 1e3:.1f} mm/s at {_fmt_t(ts)} "
                                    "(ramp_s = 0): an infinite acceleration; give ramp_s > 0",
                                    "velocity_jump", {"by_m_s": dv, "t_s": ts}))
        vs.sort(key=lambda v: v.start_s)
        bad[name] = mask_of(vs)
        violations += vs
        checks.append(_summarise(name, per_check[name], vs, unit, conv, lim, segs))

    # continuity: a jump between given samples (the motion itself is C2 by construction)
    given = getattr(getattr(src, "base", src), "p_m", None) if getattr(src, "kind", "") == "samples" \
        else None
    L = lim.max_step_m
    if given is not None:
        tg = _returned_times(src, 1.0, given.shape[0] + 1)
        step = np.hypot(*np.diff(given, axis=0).T)
        jump = step > L * (1 + _REL)
        vc = []
        for a, b in _runs(jump)[:MAX_STRETCHES_PER_CHECK]:
            i = a + int(np.argmax(step[a:b]))
            vc.append(Violation("continuity", float(tg[i + 1]), index(tg[i + 1]), float(tg[a]),
                                float(tg[b]), index(tg[a]), index(tg[b]), float(step[i] * 1e3),
                                L * 1e3, "mm", None,
                                f"the ankle jumps {step[i] * 1e3:.1f} mm between given samples "
                                f"at {_fmt_t(tg[i + 1])}; at most {L * 1e3:g} mm is allowed",
                                "sample_jump", {"by_m": float(step[i]), "limit_m": L,
                                                "t_s": float(tg[i + 1])}))
        worst = float(step.max() * 1e3)
        bad["continuity"] = mask_of(vc)
        violations += vc
        checks.append(Check("continuity", not vc, "error", worst, L * 1e3, "mm",
                            vc[0].start_s if vc else None, None,
                            vc[0].message if vc else
                            f"largest step between given samples {worst:.2f} mm"))
    else:
        bad["continuity"] = np.zeros(n, dtype=bool)
        checks.append(Check("continuity", True, "error", 0.0, L * 1e3, "mm", None, None,
                            "the motion is continuous (C2 in position) by construction"))

    order = _ORDER
    checks.sort(key=lambda c: order[c.name])
    violations.sort(key=lambda v: (v.start_s, order[v.check]))
    valid = all(c.ok for c in checks if c.severity == "error")
    hip, knee = rows["hip"], rows["knee"]
    hd, kd, hdd, kdd, tau = rows["hd"], rows["kd"], rows["hdd"], rows["kdd"], rows["tau"]
    actuators: dict[str, np.ndarray] = {}
    if escm:
        from .mechanism import KneeESCM

        hsgn, ksgn = _hip_escm(dev).screw_sign, KneeESCM.from_device(dev).screw_sign
        actuators = {"hip_screw_m": rows["hip_screw"], "knee_screw_m": rows["knee_screw"],
                     "knee_d2_m": rows["knee_d2"],
                     "hip_screw_m_s": hsgn * rows["hip_lever"] * hd,
                     "knee_screw_m_s": ksgn * rows["knee_lever"] * kd,
                     "hip_screw_force_n": rows["hip_force"], "knee_screw_force_n": rows["knee_force"]}
    for arr in (hip, knee, hd, kd, hdd, kdd, tau, *actuators.values()):
        arr.flags.writeable = False
    checked = {
        "continuous": True, "proven": bool(proven),
        "points": int(eng.points), "refined_points": int(eng.refined),
        "spans": int(segs.t0_s.shape[0]), "checked_s": segs.checked_s,
        "motion_s": float(src.total_duration_s), "max_cell_s": float(eng.max_cell_s),
        "returned_samples": int(n),
        "bound": ("between check points: angles + Ac h^2/8, speeds + Jc h^2/8, accelerations "
                  "+ Jc h/2, torques + D h/2 (robot.continuous); periodic repetitions "
                  "checked once"),
    }
    if ankle_rows:
        checked["ankle"] = ("the ankle profile: angle + A_a h^2/8, speed + J_a h^2/8, acceleration "
                            "+ J_a h/2 with the ankle's own caps (robot.validation._ankle_kernel); "
                            "torques from the dynamics with the ankle moving")
        for arr in ankle_rows.values():
            arr.flags.writeable = False
    return Report(valid, tuple(checks), tuple(violations), t_ret, p_ret, hip, knee, hd, kd, hdd,
                  kdd, tau, bad, actuators, lim, checked, dict(ankle_rows or {}))


# -- the ankle profile -------------------------------------------------------------------

_ANKLE_ROWS = ("ankle_q", "ankle_qd", "ankle_qdd")
_SQRT2_UP = 1.4142136  # >= sqrt(2): |h''' + k'''| <= sqrt(2) |q'''|


def _played_foot_angle(motion):
    """The foot_angle profile of a :class:`robot.motion.TrajectoryMotion` inside a warped
    or played motion (a pause, a stop, a speed ramp): a function of the leg's state, it is
    checked there as it is on the plain motion.  (A flexion, a function of the motion's
    own time, is not: such ramps check hip and knee only.)"""
    from .motion import TrajectoryMotion

    inner = getattr(motion, "motion", None) or getattr(getattr(motion, "played", None), "motion", None)
    if isinstance(motion, TrajectoryMotion):
        inner = motion
    prof = getattr(inner, "ankle", None) if isinstance(inner, TrajectoryMotion) else None
    return prof if prof is not None and prof.follows_leg else None


def _ankle_items(leg: Leg, lim: Limits) -> list:
    from .continuous import Item

    m = lim.margin_rad
    lo, hi = leg.ankle_min_rad + m, leg.ankle_max_rad - m
    L, A = lim.max_speed_rad_s["ankle"], lim.max_accel_rad_s2["ankle"]
    return [
        Item("ankle_range", "ankle", 0, "ankle_q", None, hi, 0.0, _ANGLE_TOL, "max", "ankle_q", "max"),
        Item("ankle_range", "ankle", 1, "ankle_q", None, lo, 0.0, _ANGLE_TOL, "max", "ankle_q", "min"),
        Item("ankle_speed", "ankle", 2, "ankle_qd", None, 0.0, L, L * _REL, "max", "ankle_qd"),
        Item("ankle_acceleration", "ankle", 2, "ankle_qdd", None, 0.0, A, A * _REL, "mean",
             "ankle_qdd"),
    ]


def _whole_span(src, segs):
    """One span over the whole motion at the finest cell of its own grid, with the jerk
    bound of the whole motion (a time-based ankle profile does not repeat with the leg)."""
    from .plans.trajectory import _segs

    t0, T = float(getattr(src, "start_s", 0.0)), float(src.total_duration_s)
    j3 = float(src.derivative_bounds()[2])
    h = float(np.min((segs.t1_s - segs.t0_s) / segs.cells)) if segs.cells.size else T / 1024
    n = max(64, math.ceil(T / max(h, 1e-12) - 1e-9))
    return _segs([(t0, t0 + T, n, j3)], segs.steps)


def _ankle_kernel(leg: Leg, base, ankle, t0: float, T: float):
    """The compiled pass with the ankle moving: rows ``ankle_q``, ``ankle_qd``,
    ``ankle_qdd`` appended, the torques replaced by the dynamics with the ankle
    (:func:`robot.model.inverse_dynamics`), and their slacks between check points.

    The bounds use the cell's a-priori caps of the compiled pass (``|hd| <= vh``,
    ``|kd| <= vk``, ``|hdd| <= ah``, ``|kdd| <= ak``, the joint jerk ``|(h, k)'''| <= Jc``,
    valid where the cell is certified) and the ankle's:

    * foot_angle: ``ankle = const - (h + k)``: ``|ankle''| <= ah + ak``, the ankle's jerk
      at most ``sqrt(2) Jc``; the foot's absolute angle is constant;
    * flexion: ``|ankle'| <= A w``, ``|ankle''| <= A w^2``, jerk ``<= A w^3`` (exact,
      :meth:`robot.ankle_profile.AnkleProfile.flexion_bounds`).

    Angle ``+ |ankle''| h^2/8``, speed ``+ jerk h^2/8``, acceleration ``+ jerk h/2``
    (:mod:`robot.continuous`).  Torques ``+ D h/2``: in absolute link angles ``phi``
    (:mod:`robot.model`), ``Q_j = D_jj phi_j'' + sum_l [Re P_jl phi_l'' + Im P_jl
    phi_l'^2] + g Re(B_j z_j)`` with ``|P_jl| = |A_jl|`` turning at ``|(phi_j - phi_l)'|``,
    so ``|Q_j'| <= D_jj J_j + sum_l |A_jl| (r_jl A_l + J_l + r_jl W_l^2 + 2 W_l A_l) +
    g |B_j| W_j`` with ``W, A, J`` the caps of the rate, acceleration and jerk of ``phi``
    and ``r_jl`` of the relative rates; hip ``Q1 + Q2 + Q3``, knee ``Q2 + Q3``, ankle ``Q3``.
    """
    from ._fast import CAP_ROW, OUT, SLACK
    from .model import _consts, inverse_dynamics, planar_chain

    chain = planar_chain(leg)
    k = _consts(chain)
    d11, d22, d33 = abs(k.d11), abs(k.d22), abs(k.d33)
    m12, m13, m23 = abs(k.a12), abs(k.a13), abs(k.a23)
    g1, g2, g3 = abs(k.gb1), abs(k.gb2), abs(k.gb3)
    F1, F2, F3 = ankle.flexion_bounds(T)
    foot = ankle.follows_leg
    ih, ik, ihd, ikd, ihdd, ikdd = (OUT.index(n) for n in ("hip", "knee", "hd", "kd", "hdd", "kdd"))
    it = OUT.index("tau_hip")
    st = SLACK.index("tau_hip")

    def run(t, p, v, a, j3):
        out, reach, slack = base(t, p, v, a, j3)
        qa, qda, qdda = ankle.state(t, start_s=t0, duration_s=T, hip_rad=out[ih], knee_rad=out[ik],
                                    hip_rate=out[ihd], knee_rate=out[ikd], hip_acc=out[ihdd],
                                    knee_acc=out[ikdd])
        q = np.stack([out[ih], out[ik], qa], axis=-1)
        qd = np.stack([out[ihd], out[ikd], qda], axis=-1)
        qdd = np.stack([out[ihdd], out[ikdd], qdda], axis=-1)
        with np.errstate(invalid="ignore"):
            out[it:it + 3] = inverse_dynamics(chain, q, qd, qdd, threads=1).T
        m = t.shape[0]
        h = np.zeros(m)
        h[:-1] = np.diff(t)
        vh, vk, ah, ak, jh = (slack[CAP_ROW + i] for i in range(5))
        cert = slack[0] == 1.0
        with np.errstate(invalid="ignore", over="ignore"):
            w = vh + vk
            a1, a2, j1, j2 = ah, ah + ak, jh, _SQRT2_UP * jh
            if foot:
                aa, ja = a2, j2
                w3 = a3 = j3_ = 0.0
                r13, r23 = vh, w
            else:
                aa, ja = F2, F3
                w3, a3, j3_ = w + F1, a2 + F2, j2 + F3
                r13, r23 = vk + F1, F1
            r12 = vk
            D1 = (d11 * j1 + m12 * (r12 * a2 + j2 + r12 * w * w + 2.0 * w * a2)
                  + m13 * (r13 * a3 + j3_ + r13 * w3 * w3 + 2.0 * w3 * a3) + g1 * vh)
            D2 = (d22 * j2 + m12 * (r12 * a1 + j1 + r12 * vh * vh + 2.0 * vh * a1)
                  + m23 * (r23 * a3 + j3_ + r23 * w3 * w3 + 2.0 * w3 * a3) + g2 * w)
            D3 = (d33 * j3_ + m13 * (r13 * a1 + j1 + r13 * vh * vh + 2.0 * vh * a1)
                  + m23 * (r23 * a2 + j2 + r23 * w * w + 2.0 * w * a2) + g3 * w3)
            hh, h2 = 0.5 * h, 0.125 * h * h
            extra = np.stack([np.broadcast_to(aa * h2, (m,)), np.broadcast_to(ja * h2, (m,)),
                              np.broadcast_to(ja * hh, (m,))])
            tau_sl = np.stack([(D1 + D2 + D3) * hh, (D2 + D3) * hh, D3 * hh])
        tau_sl = np.where(cert, tau_sl, np.inf)
        extra = np.where(cert, extra, np.inf)
        slack[st:st + 3] = tau_sl
        return (np.vstack([out, qa[None], qda[None], qdda[None]]), reach,
                np.vstack([slack, extra]))

    return run, {"out_names": OUT + _ANKLE_ROWS, "slack_names": SLACK + _ANKLE_ROWS}


def _ankle_samples(leg: Leg, ankle, t, rows, t0: float, T: float) -> dict[str, np.ndarray]:
    """The ankle at the returned samples, and (in ``rows``) the torques and screw forces
    of the moving ankle."""
    from .model import inverse_dynamics

    qa, qda, qdda = ankle.state(t, start_s=t0, duration_s=T, hip_rad=rows["hip"],
                                knee_rad=rows["knee"], hip_rate=rows["hd"], knee_rate=rows["kd"],
                                hip_acc=rows["hdd"], knee_acc=rows["kdd"])
    q = np.stack([rows["hip"], rows["knee"], qa], axis=-1)
    qd = np.stack([rows["hd"], rows["kd"], qda], axis=-1)
    qdd = np.stack([rows["hdd"], rows["kdd"], qdda], axis=-1)
    with np.errstate(invalid="ignore"):
        tau = inverse_dynamics(leg, q, qd, qdd)
    rows["tau"] = tau
    rows["tau_hip"], rows["tau_knee"], rows["tau_ankle"] = tau[:, 0], tau[:, 1], tau[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        if "hip_lever" in rows and np.any(rows["hip_lever"]):
            rows["hip_force"] = np.where(rows["hip_lever"] != 0, tau[:, 0] / rows["hip_lever"], np.inf)
            rows["knee_force"] = np.where(rows["knee_lever"] != 0, tau[:, 1] / rows["knee_lever"],
                                          np.inf)
    return {"ankle_rad": np.array(qa, dtype=float), "ankle_rate": np.array(qda, dtype=float),
            "ankle_acc": np.array(qdda, dtype=float)}


def _describe(name, itm, s, e, tw, w, unit, conv, lim, leg, src, violation) -> Violation:
    t_txt = _fmt_t(tw)
    if name == "ankle_range":
        m = lim.margin_rad
        above = itm.label == "max"
        edge = leg.ankle_max_rad - m if above else leg.ankle_min_rad + m
        if not math.isfinite(w):
            return violation(name, itm, s, e, tw, None, 0.0, unit,
                             f"the ankle cannot be checked at {t_txt}: the leg cannot reach the "
                             "point there (see the workspace check)", "not_checkable",
                             {"check": name, "joint": "ankle", "t_s": tw})
        q = edge + w if above else edge - w
        extra = f" with a {math.degrees(m):g} deg margin" if m > 0 else ""
        return violation(name, itm, s, e, tw, conv(w), 0.0, unit,
                         f"ankle reaches {math.degrees(q):.1f} deg at {t_txt}; this patient's "
                         f"{'maximum' if above else 'minimum'} is {math.degrees(edge):g} deg{extra}",
                         "above_max" if above else "below_min",
                         {"joint": "ankle", "angle_rad": q, "bound_rad": edge, "by_rad": w,
                          "margin_rad": m, "t_s": tw})
    if name == "workspace":
        if not math.isfinite(w):
            x, y = src.evaluate(np.array([tw]))[0][0] * 1e3
            return violation(name, itm, s, e, tw, math.inf, 0.0, unit,
                             f"the point ({x:.1f}, {y:.1f}) mm at {t_txt} is beyond the leg's reach",
                             "unreachable", {"x_m": x * 1e-3, "y_m": y * 1e-3, "t_s": tw})
        h0, h1 = leg.hip_range_rad
        k0, k1 = leg.knee_range_rad
        m = lim.margin_rad
        above = itm.label == "max"
        edge = {("hip", True): h1 - m, ("hip", False): h0 + m, ("knee", True): k1 - m,
                ("knee", False): k0 + m}[(itm.joint, above)]
        q = edge + w if above else edge - w
        extra = ""
        if itm.joint == "hip" and above and leg.hip_capped and abs(h1 - leg.hip_cap_rad) < 1e-12:
            extra = f" (the {leg.posture} posture's cap)"
        if m > 0:
            extra += f" with a {math.degrees(m):g} deg margin"
        return violation(name, itm, s, e, tw, conv(w), 0.0, unit,
                         f"{itm.joint} reaches {math.degrees(q):.1f} deg at {t_txt}; this patient's "
                         f"{'maximum' if above else 'minimum'} is {math.degrees(edge):g} deg{extra}",
                         "above_max" if above else "below_min",
                         {"joint": itm.joint, "angle_rad": q, "bound_rad": edge, "by_rad": w,
                          "margin_rad": m, "t_s": tw})
    if name == "actuator_stroke":
        label, lo, hi = itm.label.split("|")
        lo, hi = float(lo), float(hi)
        return violation(name, itm, s, e, tw, conv(w), 0.0, unit,
                         f"{label} leaves its range by {w * 1e3:.1f} mm at {t_txt}; allowed "
                         f"{lo * 1e3:.1f}..{hi * 1e3:.1f} mm", "stroke_outside",
                         {"joint": itm.joint, "by_m": w, "min_m": lo, "max_m": hi, "t_s": tw})
    if name == "singularity":
        return violation(name, itm, s, e, tw, conv(-w), conv(-itm.limit), unit,
                         f"the knee comes within {conv(-w):.1f} deg of full extension at {t_txt} "
                         "(near-singular: speeds there need care)", "near_straight",
                         {"joint": "knee", "within_rad": -w, "warn_rad": -itm.limit, "t_s": tw})
    L = conv(itm.limit)
    if not math.isfinite(w):
        what = name.removeprefix("joint_").removeprefix("actuator_").removeprefix("ankle_")
        return violation(name, itm, s, e, tw, None, L, unit,
                         f"{itm.joint} {what} cannot be checked at {t_txt}: the leg cannot reach "
                         "the point there (see the workspace check)", "not_checkable",
                         {"check": name, "joint": itm.joint, "t_s": tw})
    if name == "actuator_speed":
        return violation(name, itm, s, e, tw, conv(w), L, unit,
                         f"{itm.joint} screw runs at {conv(w):.1f} mm/s at {t_txt}; the limit is "
                         f"{L:g} mm/s", "screw_speed_over",
                         {"joint": itm.joint, "worst_m_s": w, "limit_m_s": itm.limit, "t_s": tw})
    si = _SI_UNIT[name]
    return violation(name, itm, s, e, tw, conv(w), L, unit,
                     f"{itm.joint} {_VERB[name]} {conv(w):.1f} {unit} at {t_txt}; the limit is "
                     f"{L:g} {unit}", _OVER[name],
                     {"joint": itm.joint, f"worst_{si}": w, f"limit_{si}": itm.limit, "t_s": tw})


def _summarise(name, entries, vs, unit, conv, lim, segs) -> Check:
    first = vs[0].start_s if vs else None
    known = [v for v in vs if v.value is not None and math.isfinite(v.value)]
    msg = (known or vs)[0].message if vs else ""
    if name == "ankle_range":
        peak = max(tr.peak for _, tr, _ in entries)
        ok_peak = math.isfinite(peak)
        summary = msg or (f"the ankle stays inside its range (worst {max(-conv(peak), 0.0):.2f} deg "
                          "inside)" if ok_peak else "no reachable instant to check")
        return Check(name, not vs, "error", conv(peak) if ok_peak else None, 0.0, unit, first,
                     "ankle", summary)
    if name == "workspace":
        unknown = any(tr.unknown for _, tr, _ in entries)
        peak = max(tr.peak for _, tr, _ in entries)
        worst = math.inf if unknown else conv(peak)
        summary = msg or ("every instant is reachable within the patient's joint limits (worst "
                          f"{max(-conv(peak), 0.0):.2f} deg inside)")
        return Check(name, not vs, "error", worst, 0.0, unit, first, None, summary)
    if name == "actuator_stroke":
        best = max(entries, key=lambda e: e[1].peak)
        peak = best[1].peak
        label = best[0].label.split("|")[0]
        worst = conv(peak) if math.isfinite(peak) else None
        summary = msg or (f"every stroke stays inside its range (closest: {label}, "
                          f"{-peak * 1e3:.1f} mm to spare)" if math.isfinite(peak)
                          else "no reachable instant to check")
        return Check(name, not vs, "error", worst, 0.0, unit, first, None, summary)
    if name == "singularity":
        _, tr, _ = entries[0]
        worst = conv(-tr.peak) if math.isfinite(tr.peak) else None
        summary = msg or (f"the knee stays {worst:.1f} deg or more from full extension"
                          if worst is not None else "no reachable instant to check")
        return Check(name, not vs, "warning", worst, conv(-entries[0][0].limit), unit, first, "knee",
                     summary)
    best = None
    unknown = 0
    worst_v = None  # the violation at the check's worst (one joint, one value, one limit)
    for v in known:
        if worst_v is None or (v.value / v.limit if v.limit else v.value) > (
                worst_v.value / worst_v.limit if worst_v.limit else worst_v.value):
            worst_v = v
    if worst_v is not None:
        # the summary names the worst, as `worst`/`joint`/`limit` do (the first
        # violation in time may be another joint, a smaller excess): one story per check
        msg = worst_v.message + (f" (first over a limit at t = {first:.2f} s)"
                                 if first is not None and first < worst_v.start_s else "")
    for itm, tr, _ in entries:
        unknown = max(unknown, tr.unknown)
        ratio = tr.peak / itm.limit if itm.limit > 0 and math.isfinite(tr.peak) else -1.0
        if best is None or ratio > best[0]:
            best = (ratio, itm, tr)
    _, itm, tr = best
    peak = tr.peak
    L = conv(itm.limit)
    if name == "actuator_speed":
        is_assumed = lim.assumed.get("screw_max_speed_mm_s", False)
        summary = msg or f"{itm.joint} screw peaks at {conv(peak):.1f} mm/s of {L:g} mm/s"
    else:
        is_assumed = any(lim.assumed.get(f"{i.joint}_{_ASSUMED_KEY[name]}", False)
                         for i, _, _ in entries)
        if vs and not known:
            summary = (f"cannot be checked at {unknown} point(s) the leg cannot reach (see the "
                       "workspace check)" + (f"; elsewhere {itm.joint} peaks at {conv(peak):.1f} "
                                             f"{unit} of {L:g} {unit}" if math.isfinite(peak) else ""))
        else:
            summary = msg or f"{itm.joint} peaks at {conv(peak):.1f} {unit} of {L:g} {unit}"
    if is_assumed:
        summary += " (device limit assumed, not published)"
    worst = conv(peak) if math.isfinite(peak) else None
    if name == "joint_acceleration" and segs.steps:
        worst = math.inf
    return Check(name, not vs, "error", worst, L, unit, first, itm.joint, summary, is_assumed)


@functools.lru_cache(maxsize=64)
def _hip_stroke(hip_m, lo: float, hi: float) -> tuple[float, float]:
    """The hip screw's stroke: the lengths that span the device's hip range (exact)."""
    r = hip_m.screw_range_m(lo, hi)
    return float(r.min), float(r.max)


def _actuator_checks(dev, leg, lim, t, rows, hd, kd, tau, finite_q, checks, violations,
                     bad, actuators) -> None:
    from .mechanism import HipESCM, KneeESCM, KneeLimits

    n = t.shape[0]
    hip_m = HipESCM.from_device(dev)
    knee_m = KneeESCM.from_device(dev)
    kl = KneeLimits.from_device(dev)
    hs, hl = rows["hip_screw"], rows["hip_lever"]
    ks, kl_, d2 = rows["knee_screw"], rows["knee_lever"], rows["knee_d2"]
    hsv = hip_m.screw_sign * hl * hd
    ksv = knee_m.screw_sign * kl_ * kd
    hf, kf = rows["hip_force"], rows["knee_force"]
    # the hip screw's stroke is the one that spans the device's hip range (not published)
    hs_lo, hs_hi = _hip_stroke(hip_m, dev.joint("hip").min_rad, dev.joint("hip").max_rad)
    actuators.update(hip_screw_m=hs, knee_screw_m=ks, knee_d2_m=d2, hip_screw_m_s=hsv,
                     knee_screw_m_s=ksv, hip_screw_force_n=hf, knee_screw_force_n=kf)
    for arr in actuators.values():
        arr.flags.writeable = False

    ranges = [("hip screw length", hs, hs_lo, hs_hi, "hip"),
              ("knee screw length d_LS2", ks, kl.screw_min_m, kl.screw_max_m, "knee"),
              ("knee d2", d2, kl.d2_min_m, kl.d2_max_m, "knee")]
    mask_all = np.zeros(n, dtype=bool)
    vs: list[Violation] = []
    worst_ex, worst = -math.inf, (ranges[0][0], ranges[0][2], ranges[0][3])
    tol = 1e-9
    for label, x, lo, hi, joint in ranges:
        ex = np.maximum(x - hi, lo - x)
        if not finite_q.all():
            ex = np.where(finite_q, ex, -np.inf)
        mask = ex > tol
        mask_all |= mask
        peak = float(ex.max())
        if peak > worst_ex:
            worst_ex, worst = peak, (label, lo, hi)

        def describe(i, label=label, x=x, lo=lo, hi=hi, ex=ex):
            return (ex[i] * 1e3, 0.0, f"{label} reaches {x[i] * 1e3:.1f} mm at {_fmt_t(t[i])}; "
                    f"allowed {lo * 1e3:.1f}..{hi * 1e3:.1f} mm")

        vs += _stretches("actuator_stroke", mask, ex, t, describe, "mm", joint)
    vs.sort(key=lambda v: v.start_s)
    bad["actuator_stroke"] = mask_all
    violations += vs
    label, lo, hi = worst
    checks.append(Check("actuator_stroke", not vs, "error", worst_ex * 1e3, 0.0, "mm",
                        vs[0].start_s if vs else None, None,
                        vs[0].message if vs else
                        f"every stroke stays inside its range (closest: {label}, "
                        f"{-worst_ex * 1e3:.1f} mm to spare)" if math.isfinite(worst_ex) else
                        "no reachable sample to check"))

    L = lim.screw_max_speed_m_s
    speeds = {"hip": np.abs(hsv), "knee": np.abs(ksv)}
    vs = []
    mask_all = np.zeros(n, dtype=bool)
    best = (-1.0, "hip")
    for j, a in speeds.items():
        mask = ~(a <= L * (1 + _REL))
        if mask.any():
            a = np.where(np.isnan(a), np.inf, a)
        mask_all |= mask
        if a.max() > best[0]:
            best = (float(a.max()), j)
        vs += _stretches("actuator_speed", mask, a, t, lambda i, j=j, a=a: (
            a[i] * 1e3, L * 1e3, f"{j} screw runs at {a[i] * 1e3:.1f} mm/s at {_fmt_t(t[i])}; "
            f"the limit is {L * 1e3:g} mm/s"), "mm/s", j)
    vs.sort(key=lambda v: v.start_s)
    bad["actuator_speed"] = mask_all
    violations += vs
    assumed = lim.assumed.get("screw_max_speed_mm_s", False)
    summary = (vs[0].message if vs else
               f"{best[1]} screw peaks at {best[0] * 1e3:.1f} mm/s of {L * 1e3:g} mm/s")
    if assumed:
        summary += " (device limit assumed, not published)"
    checks.append(Check("actuator_speed", not vs, "error", best[0] * 1e3, L * 1e3, "mm/s",
                        vs[0].start_s if vs else None, best[1], summary, assumed))


def warm_up() -> None:
    """Compile (or load from numba's cache) the per-sample pass, so the first request
    does not wait for it.  Safe to call from a background thread."""
    from .leg import make_leg
    from .plans.trajectory import CircleTrajectory

    leg = make_leg(thigh_mm=350, shank_mm=380, hip_min_deg=0, hip_max_deg=70, knee_min_deg=-130,
                   knee_max_deg=-10)
    traj = CircleTrajectory(center_m=(0.5, 0.0), radius_m=0.05, period_s=10.0)
    validate_samples(leg, traj.sample(10))
    validate_motion(leg, traj, sample_hz=10)
