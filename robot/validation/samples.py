"""The per-sample validator: :func:`validate_samples` checks given samples (and only them)
against every limit, one function per check, each returning its :class:`_Verdict`.

Not a safety verdict on a motion (what happens between the samples is not looked at):
that is :func:`robot.validation.validate_motion`.  Its violations carry the same codes and
params as the continuous-time validator's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ..devices import Device
from ..errors import InputError
from ..leg import Leg
from ..plans.trajectory import Samples
from .kernel import _ANGLE_TOL, _POINT_TOL_M, _REL, _deg, _fmt_t, _hip_stroke, _per_sample
from .limits import JOINTS, Limits, make_limits
from .report import CHECK_NAMES, MAX_STRETCHES_PER_CHECK, Check, Report, Violation, worst_runs

#: describe(i) -> (value, limit, message, code, params) of the worst sample i of a stretch
Describe = Callable[[int], tuple]


@dataclass
class _Verdict:
    """What one check gives: its verdict, its violations and its failing samples."""

    check: Check
    violations: list[Violation]
    bad: np.ndarray


@dataclass(frozen=True)
class _Sampled:
    """The samples and the compiled pass's rows at them."""

    leg: Leg
    dev: Device
    lim: Limits
    s: Samples
    rows: Mapping[str, np.ndarray]
    reach: np.ndarray  # the compiled pass sets the angles to NaN exactly where unreachable

    @property
    def t(self) -> np.ndarray:
        return self.s.t_s

    @property
    def n(self) -> int:
        return self.s.t_s.shape[0]


def _stretches(check: str, mask: np.ndarray, score: np.ndarray, t: np.ndarray,
               describe: Describe, unit: str, joint: str | None) -> list[Violation]:
    """A violation for each run of ``mask``, at the sample of highest ``score``."""
    out = []
    for a, b, i in worst_runs(mask, score, MAX_STRETCHES_PER_CHECK):
        value, limit, message, code, params = describe(i)
        out.append(Violation(check, float(t[i]), i, float(t[a]), float(t[b]), a, b,
                             None if value is None else float(value), float(limit), unit, joint,
                             message, code, params))
    return out


def _workspace_excess(d: _Sampled) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per sample: how far hip and knee are past their limits (with the margin; inf where
    unreachable), the larger of the two, and which samples fail."""
    leg, m = d.leg, d.lim.margin_rad
    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    with np.errstate(invalid="ignore"):
        ex_h = np.maximum(d.rows["hip"] - (h1 - m), (h0 + m) - d.rows["hip"])
        ex_k = np.maximum(d.rows["knee"] - (k1 - m), (k0 + m) - d.rows["knee"])
    if not d.reach.all():
        ex_h = np.where(d.reach, ex_h, np.inf)
        ex_k = np.where(d.reach, ex_k, np.inf)
    excess = np.maximum(ex_h, ex_k)
    ws_bad = excess > _ANGLE_TOL
    if ws_bad.any() and m == 0.0:
        # Near the straight knee an angle is ill-conditioned in the position (dk ~ dr /
        # sin k): a sample within 10 nm of the workspace counts as inside, as the
        # planners' circles do.
        from ..workspace import Workspace

        idx = np.flatnonzero(ws_bad & d.reach)
        near = Workspace(leg).boundary_distance(d.s.p_m[idx]) <= _POINT_TOL_M
        ws_bad[idx[near]] = False
        excess[idx[near]] = 0.0
    return ex_h, ex_k, excess, ws_bad


def _check_workspace(d: _Sampled) -> _Verdict:
    """Reach and joint limits (with the margin)."""
    leg, t, m = d.leg, d.t, d.lim.margin_rad
    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    lo = {"hip": h0 + m, "knee": k0 + m}
    hi = {"hip": h1 - m, "knee": k1 - m}
    ex_h, ex_k, excess, ws_bad = _workspace_excess(d)

    def describe(i: int):
        tw = float(t[i])
        if not d.reach[i]:
            x, y = d.s.p_m[i] * 1e3
            return (math.inf, 0.0, f"the point ({x:.1f}, {y:.1f}) mm at {_fmt_t(t[i])} is beyond "
                    "the leg's reach", "unreachable", {"x_m": x * 1e-3, "y_m": y * 1e-3, "t_s": tw})
        j = "hip" if ex_h[i] >= ex_k[i] else "knee"
        q = d.rows[j][i]
        above = q > hi[j]
        edge = hi[j] if above else lo[j]
        what = "maximum" if above else "minimum"
        extra = ""
        if j == "hip" and above and leg.hip_capped and abs(h1 - leg.hip_cap_rad) < 1e-12:
            extra = f" (the {leg.posture} posture's cap)"
        if m > 0:
            extra += f" with a {math.degrees(m):g} deg margin"
        by = max(ex_h[i], ex_k[i])
        return (_deg(by), 0.0,
                f"{j} reaches {_deg(q):.1f} deg at {_fmt_t(t[i])}; this patient's {what} is "
                f"{_deg(edge):g} deg{extra}", "above_max" if above else "below_min",
                {"joint": j, "angle_rad": float(q), "bound_rad": edge, "by_rad": float(by),
                 "margin_rad": m, "t_s": tw})

    all_reached = bool(d.reach.all())
    vs = _stretches("workspace", ws_bad, excess if all_reached else
                    np.where(np.isfinite(excess), excess, 1e9), t, describe, "deg", None)
    worst = float(np.max(excess))
    summary = (vs[0].message if ws_bad.any() else "every sample is reachable within the patient's "
               f"joint limits (worst {max(_deg(-worst), 0.0):.2f} deg inside)")
    return _Verdict(Check("workspace", not ws_bad.any(), "error",
                          math.inf if not math.isfinite(worst) else _deg(worst), 0.0, "deg",
                          vs[0].start_s if vs else None, None, summary), vs, ws_bad)


#: per joint check: the rows, the limits' attribute, unit, conversion, verb, the ``assumed``
#: key, the code, the params' SI unit and the joints
_JOINT_CHECKS = {
    "joint_speed": (("hd", "kd", None), "max_speed_rad_s", "deg/s", math.degrees, "turns at",
                    "max_speed_rad_s", "speed_over", "rad_s", ("hip", "knee")),
    "joint_acceleration": (("hdd", "kdd", None), "max_accel_rad_s2", "deg/s^2", math.degrees,
                           "accelerates at", "max_accel_rad_s2", "acceleration_over", "rad_s2",
                           ("hip", "knee")),
    "joint_torque": (("tau_hip", "tau_knee", "tau_ankle"), "max_torque_nm", "N m", float, "needs",
                     "max_torque_nm", "torque_over", "nm", JOINTS),
}


def _joint_values(d: _Sampled, rows: tuple) -> dict[str, np.ndarray]:
    return {j: (d.rows[r] if r is not None else np.zeros(d.n)) for j, r in zip(JOINTS, rows,
                                                                                strict=True)}


def _joint_stretches(name: str, j: str, a: np.ndarray, L: float, d: _Sampled
                     ) -> tuple[list[Violation], np.ndarray, float, int]:
    """One joint of a joint check: its violations, failing samples, peak and how many
    samples cannot be checked (NaN: the leg cannot reach the point)."""
    _, _, unit, to_unit, verb, _, code, si, _ = _JOINT_CHECKS[name]
    t = d.t
    # NaN: no finite value: it cannot be verified, so it fails, and the message says why
    mask = ~(a <= L * (1 + _REL))
    peak = float(a.max())  # NaN if any sample is unknown: then the known samples' peak
    unknown = None
    unchecked = 0
    if math.isnan(peak):
        unknown = np.isnan(a)
        unchecked = int(unknown.sum())
        peak = float(np.fmax.reduce(a))  # NaN-ignoring, no copy; NaN if all unknown
        a = np.where(unknown, np.inf, a)  # the stretch's worst sample: an unknown one

    def describe(i):
        tw = float(t[i])
        if unknown is not None and unknown[i]:
            return (None, to_unit(L),
                    f"{j} {name.removeprefix('joint_')} cannot be checked at {_fmt_t(t[i])}: "
                    "the leg cannot reach the point there (see the workspace check)",
                    "not_checkable", {"check": name, "joint": j, "t_s": tw})
        return (to_unit(a[i]), to_unit(L),
                f"{j} {verb} {to_unit(a[i]):.1f} {unit} at {_fmt_t(t[i])}; the limit is "
                f"{to_unit(L):g} {unit}", code,
                {"joint": j, f"worst_{si}": float(a[i]), f"limit_{si}": L, "t_s": tw})

    return _stretches(name, mask, a, t, describe, unit, j), mask, peak, unchecked


def _check_joint(name: str, d: _Sampled) -> _Verdict:
    """A joint's speed, acceleration or torque against its limit, every joint of the check."""
    rows, attr, unit, to_unit, _, assumed_key, _, _, joints = _JOINT_CHECKS[name]
    values = _joint_values(d, rows)
    limits = getattr(d.lim, attr)
    mask_all = np.zeros(d.n, dtype=bool)
    best = (-1.0, None, 0.0, 0.0)  # ratio, joint, value, limit
    vs: list[Violation] = []
    unchecked = 0
    for j in joints:
        L = limits[j]
        v_j, mask, peak, unk = _joint_stretches(name, j, np.abs(values[j]), L, d)
        vs += v_j
        mask_all |= mask
        unchecked = max(unchecked, unk)
        ratio = peak / L if L > 0 and math.isfinite(peak) else -1.0
        if ratio > best[0] or best[1] is None:
            best = (ratio, j, peak, L)
    vs.sort(key=lambda v: v.start_s)
    _, j, peak, L = best
    is_assumed = any(d.lim.assumed.get(f"{jj}_{assumed_key}", False) for jj in joints)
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
    return _Verdict(Check(name, not vs, "error", to_unit(peak) if math.isfinite(peak) else None,
                          to_unit(L), unit, vs[0].start_s if vs else None, j, summary, is_assumed),
                    vs, mask_all)


def _screws(d: _Sampled):
    from ..escm import HipESCM, KneeESCM, KneeLimits

    return HipESCM.from_device(d.dev), KneeESCM.from_device(d.dev), KneeLimits.from_device(d.dev)


def _actuator_signals(d: _Sampled) -> dict[str, np.ndarray]:
    """The lead screws' lengths, speeds and forces at every sample."""
    hip_m, knee_m, _ = _screws(d)
    r = d.rows
    out = {"hip_screw_m": r["hip_screw"], "knee_screw_m": r["knee_screw"], "knee_d2_m": r["knee_d2"],
           "hip_screw_m_s": hip_m.screw_sign * r["hip_lever"] * r["hd"],
           "knee_screw_m_s": knee_m.screw_sign * r["knee_lever"] * r["kd"],
           "hip_screw_force_n": r["hip_force"], "knee_screw_force_n": r["knee_force"]}
    for arr in out.values():
        arr.flags.writeable = False
    return out


def _check_stroke(d: _Sampled, act: Mapping[str, np.ndarray]) -> _Verdict:
    """Each screw within its stroke, the knee's d2 within its range."""
    hip_m, _, kl = _screws(d)
    t = d.t
    # the hip screw's stroke is the one that spans the device's hip range (not published)
    hs_lo, hs_hi = _hip_stroke(hip_m, d.dev.joint("hip").min_rad, d.dev.joint("hip").max_rad)
    ranges = [("hip screw length", act["hip_screw_m"], hs_lo, hs_hi, "hip"),
              ("knee screw length d_LS2", act["knee_screw_m"], kl.screw_min_m, kl.screw_max_m, "knee"),
              ("knee d2", act["knee_d2_m"], kl.d2_min_m, kl.d2_max_m, "knee")]
    mask_all = np.zeros(d.n, dtype=bool)
    vs: list[Violation] = []
    worst_ex, worst = -math.inf, (ranges[0][0], ranges[0][2], ranges[0][3])
    for label, x, lo, hi, joint in ranges:
        ex = np.maximum(x - hi, lo - x)
        if not d.reach.all():
            ex = np.where(d.reach, ex, -np.inf)
        mask = ex > 1e-9
        mask_all |= mask
        peak = float(ex.max())
        if peak > worst_ex:
            worst_ex, worst = peak, (label, lo, hi)

        def describe(i, label=label, x=x, lo=lo, hi=hi, ex=ex, joint=joint):
            return (ex[i] * 1e3, 0.0, f"{label} reaches {x[i] * 1e3:.1f} mm at {_fmt_t(t[i])}; "
                    f"allowed {lo * 1e3:.1f}..{hi * 1e3:.1f} mm", "stroke_outside",
                    {"joint": joint, "by_m": float(ex[i]), "min_m": lo, "max_m": hi,
                     "t_s": float(t[i])})

        vs += _stretches("actuator_stroke", mask, ex, t, describe, "mm", joint)
    vs.sort(key=lambda v: v.start_s)
    label, lo, hi = worst
    summary = (vs[0].message if vs else
               f"every stroke stays inside its range (closest: {label}, "
               f"{-worst_ex * 1e3:.1f} mm to spare)" if math.isfinite(worst_ex) else
               "no reachable sample to check")
    return _Verdict(Check("actuator_stroke", not vs, "error", worst_ex * 1e3, 0.0, "mm",
                          vs[0].start_s if vs else None, None, summary), vs, mask_all)


def _check_screw_speed(d: _Sampled, act: Mapping[str, np.ndarray]) -> _Verdict:
    """Each screw's speed within the device's limit."""
    t, L = d.t, d.lim.screw_max_speed_m_s
    vs: list[Violation] = []
    mask_all = np.zeros(d.n, dtype=bool)
    best = (-1.0, "hip")
    for j in ("hip", "knee"):
        a = np.abs(act[f"{j}_screw_m_s"])
        mask = ~(a <= L * (1 + _REL))
        if mask.any():
            a = np.where(np.isnan(a), np.inf, a)
        mask_all |= mask
        if a.max() > best[0]:
            best = (float(a.max()), j)
        vs += _stretches("actuator_speed", mask, a, t, lambda i, j=j, a=a: (
            a[i] * 1e3, L * 1e3, f"{j} screw runs at {a[i] * 1e3:.1f} mm/s at {_fmt_t(t[i])}; "
            f"the limit is {L * 1e3:g} mm/s", "screw_speed_over",
            {"joint": j, "worst_m_s": float(a[i]), "limit_m_s": L, "t_s": float(t[i])}), "mm/s", j)
    vs.sort(key=lambda v: v.start_s)
    assumed = d.lim.assumed.get("screw_max_speed_m_s", False)
    summary = (vs[0].message if vs else
               f"{best[1]} screw peaks at {best[0] * 1e3:.1f} mm/s of {L * 1e3:g} mm/s")
    if assumed:
        summary += " (device limit assumed, not published)"
    return _Verdict(Check("actuator_speed", not vs, "error", best[0] * 1e3, L * 1e3, "mm/s",
                          vs[0].start_s if vs else None, best[1], summary, assumed), vs, mask_all)


def _not_applicable(name: str, d: _Sampled) -> _Verdict:
    return _Verdict(Check(name, True, "error", None, None,
                          "mm" if name.endswith("stroke") else "mm/s", None, None,
                          f"not applicable: {d.dev.id} drives its joints with motors, not "
                          "lead screws", applicable=False), [], np.zeros(d.n, dtype=bool))


def _check_singularity(d: _Sampled) -> _Verdict:
    """A warning where the knee comes within ``singularity_warn_rad`` of full extension."""
    t, warn = d.t, d.lim.singularity_warn_rad
    to_straight = np.where(d.reach, np.abs(d.rows["knee"]), np.inf)
    near = to_straight < warn
    vs = _stretches("singularity", near, -to_straight, t, lambda i: (
        _deg(to_straight[i]), _deg(warn),
        f"the knee comes within {_deg(to_straight[i]):.1f} deg of full extension at "
        f"{_fmt_t(t[i])} (near-singular: speeds there need care)", "near_straight",
        {"joint": "knee", "within_rad": float(to_straight[i]), "warn_rad": warn,
         "t_s": float(t[i])}), "deg", "knee")
    worst = float(np.min(to_straight))
    summary = (vs[0].message if vs else
               f"the knee stays {_deg(worst):.1f} deg or more from full extension")
    return _Verdict(Check("singularity", not near.any(), "warning",
                          _deg(worst) if math.isfinite(worst) else None, _deg(warn), "deg",
                          vs[0].start_s if vs else None, "knee", summary), vs, near)


def _check_continuity(d: _Sampled) -> _Verdict:
    """Consecutive samples at most ``max_step_m`` apart."""
    t, step, L = d.t, d.rows["step"], d.lim.max_step_m
    jump = step > L * (1 + _REL)
    vs = _stretches("continuity", jump, step, t, lambda i: (
        step[i] * 1e3, L * 1e3,
        f"the ankle jumps {step[i] * 1e3:.1f} mm between samples at {_fmt_t(t[i])}; at most "
        f"{L * 1e3:g} mm is allowed", "sample_jump",
        {"by_m": float(step[i]), "limit_m": L, "t_s": float(t[i])}), "mm", None)
    summary = vs[0].message if vs else f"largest step between samples {step.max() * 1e3:.2f} mm"
    return _Verdict(Check("continuity", not jump.any(), "error", float(step.max() * 1e3), L * 1e3,
                          "mm", vs[0].start_s if vs else None, None, summary), vs, jump)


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
    n = samples.t_s.shape[0]
    if n < 2:
        raise InputError("trajectory", n, "at least 2 samples", "a trajectory needs 2 or more samples")
    rows, reach = _per_sample(leg, dev, samples)
    d = _Sampled(leg, dev, lim, samples, rows, reach)
    verdicts = [_check_workspace(d), _check_joint("joint_speed", d),
                _check_joint("joint_acceleration", d), _check_joint("joint_torque", d)]
    actuators: dict[str, np.ndarray] = {}
    if dev.actuator_kind == "escm":
        actuators = _actuator_signals(d)
        verdicts += [_check_stroke(d, actuators), _check_screw_speed(d, actuators)]
    else:
        verdicts += [_not_applicable("actuator_stroke", d), _not_applicable("actuator_speed", d)]
    verdicts += [_check_singularity(d), _check_continuity(d)]

    order = {name: i for i, name in enumerate(CHECK_NAMES)}
    checks = sorted((v.check for v in verdicts), key=lambda c: order[c.name])
    violations = sorted((x for v in verdicts for x in v.violations),
                        key=lambda v: (v.start_s, order[v.check]))
    bad = {v.check.name: v.bad for v in verdicts}
    valid = all(c.ok for c in checks if c.severity == "error")
    hip, knee, tau = rows["hip"], rows["knee"], rows["tau"]
    hd, kd, hdd, kdd = rows["hd"], rows["kd"], rows["hdd"], rows["kdd"]
    for arr in (hip, knee, hd, kd, hdd, kdd, tau):
        arr.flags.writeable = False
    return Report(valid, tuple(checks), tuple(violations), samples.t_s, samples.p_m, hip, knee,
                  hd, kd, hdd, kdd, tau, bad, actuators, lim)
