"""The continuous-time validator: :func:`validate_motion` checks a motion against every
limit at every instant (:mod:`robot.continuous` has the argument)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._checks import number
from ..devices import Device
from ..errors import InputError
from ..leg import Leg
from ..plans.trajectory import Samples
from .ankle import _ankle_kernel, _ankle_samples, _played_foot_angle, _whole_span
from .describe import _UNITS, _describe, _summarise
from .items import _ankle_items, _items
from .kernel import _POINT_TOL_M, _REL, _fmt_t, _hip_escm, _kernel, _per_sample
from .limits import Limits, make_limits
from .report import ANKLE_CHECKS, CHECK_NAMES, MAX_STRETCHES_PER_CHECK, ORDER, Check, Report, Violation, runs
from .sources import _JointSource, _PlayedSource, _source, _WarpedSource


def _returned_times(src, sample_hz: float, max_samples: int) -> np.ndarray:
    hz = number("sample_hz", sample_hz, lo=0.0, hi=1e4, lo_open=True, unit="Hz")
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
    from ..bounds import MAX_RETURNED_SAMPLES
    from ..continuous import Engine, compiled_evaluate, merge_runs
    from ..plans.trajectory import compiled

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
        from ..workspace import Workspace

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



class _Times:
    """The returned samples' times: the nearest sample of an instant, the samples of
    the violations' stretches."""

    def __init__(self, t_ret: np.ndarray):
        self.t = t_ret
        self.n = t_ret.shape[0]

    def index(self, ts: float) -> int:
        t, n = self.t, self.n
        i = int(np.searchsorted(t, ts))
        if i >= n:
            return n - 1
        if i > 0 and ts - t[i - 1] < t[i] - ts:
            return i - 1
        return i

    def mask_of(self, vs: list[Violation]) -> np.ndarray:
        m = np.zeros(self.n, dtype=bool)
        for v in vs:
            a = int(np.searchsorted(self.t, v.start_s - 1e-12))
            b = int(np.searchsorted(self.t, v.end_s + 1e-12, side="right"))
            m[a:b] = True
            m[self.index(v.t_s)] = True
        return m

    def violation(self, check, itm, s, e, tw, value, limit, unit, message, code="",
                  params=None) -> Violation:
        index = self.index
        return Violation(check, tw, index(tw), s, e, index(s), index(e), value, limit, unit,
                         itm.joint if itm is not None else None, message, code, params or {})


def _not_applicable(name: str, dev: Device) -> Check:
    return Check(name, True, "error", None, None, "mm" if name.endswith("stroke") else "mm/s",
                 None, None, f"not applicable: {dev.id} drives its joints with motors, not "
                 "lead screws", applicable=False)


def _uncertified(name, itm, a, b, u, unit, conv, times: _Times) -> Violation:
    lim_u = conv(itm.limit) if name not in ("workspace", "actuator_stroke") else 0.0
    val = conv(u) if math.isfinite(u) else None
    return times.violation(name, itm, a, b, 0.5 * (a + b), val, lim_u, unit,
                           f"{itm.joint or ''} {name.replace('_', ' ')} could not be "
                           f"certified between check points at t = {a:.3f}..{b:.3f} s "
                           "(the motion runs at its limit there, or near the straight "
                           "knee): slow it down a little", "uncertified",
                           {"check": name, "joint": itm.joint, "from_s": a, "to_s": b})


def _velocity_jumps(name, lim, segs, unit, times: _Times) -> list[Violation]:
    index = times.index
    return [Violation(name, ts, index(ts), ts, ts, index(ts), index(ts), None,
                      math.degrees(lim.max_accel_rad_s2["knee"]), unit, None,
                      f"the velocity jumps by {dv * 1e3:.1f} mm/s at {_fmt_t(ts)} "
                      "(ramp_s = 0): an infinite acceleration; give ramp_s > 0",
                      "velocity_jump", {"by_m_s": dv, "t_s": ts}) for ts, dv in segs.steps]


def _check_over_time(name, entries, leg, lim, src, segs, times: _Times
                     ) -> tuple[Check, list[Violation]]:
    """One check from the engine's tracks: its violations (each stretch at its worst, the
    uncertified cells, the velocity jumps) and its verdict."""
    unit, conv = _UNITS[name]
    vs: list[Violation] = []
    for itm, tr, stretches in entries:
        for s, e, tw, w in stretches[:MAX_STRETCHES_PER_CHECK]:
            vs.append(_describe(name, itm, s, e, tw, w, unit, conv, lim, leg, src, times.violation))
        for a, b, u in tr.uncertified[:MAX_STRETCHES_PER_CHECK]:
            vs.append(_uncertified(name, itm, a, b, u, unit, conv, times))
    if name == "joint_acceleration":
        vs += _velocity_jumps(name, lim, segs, unit, times)
    vs.sort(key=lambda v: v.start_s)
    return _summarise(name, entries, vs, unit, conv, lim, segs), vs


def _given_continuity(src, lim, times: _Times) -> tuple[Check, list[Violation]]:
    """continuity: a jump between given samples (the motion itself is C2 by construction)."""
    given = getattr(getattr(src, "base", src), "p_m", None) if getattr(src, "kind", "") == "samples" \
        else None
    L = lim.max_step_m
    if given is None:
        return Check("continuity", True, "error", 0.0, L * 1e3, "mm", None, None,
                     "the motion is continuous (C2 in position) by construction"), []
    index = times.index
    tg = _returned_times(src, 1.0, given.shape[0] + 1)
    step = np.hypot(*np.diff(given, axis=0).T)
    jump = step > L * (1 + _REL)
    vc = []
    for a, b in runs(jump)[:MAX_STRETCHES_PER_CHECK]:
        i = a + int(np.argmax(step[a:b]))
        vc.append(Violation("continuity", float(tg[i + 1]), index(tg[i + 1]), float(tg[a]),
                            float(tg[b]), index(tg[a]), index(tg[b]), float(step[i] * 1e3),
                            L * 1e3, "mm", None,
                            f"the ankle jumps {step[i] * 1e3:.1f} mm between given samples "
                            f"at {_fmt_t(tg[i + 1])}; at most {L * 1e3:g} mm is allowed",
                            "sample_jump", {"by_m": float(step[i]), "limit_m": L,
                                            "t_s": float(tg[i + 1])}))
    worst = float(step.max() * 1e3)
    return Check("continuity", not vc, "error", worst, L * 1e3, "mm",
                 vc[0].start_s if vc else None, None,
                 vc[0].message if vc else f"largest step between given samples {worst:.2f} mm"), vc


def _actuator_signals(dev, rows) -> dict[str, np.ndarray]:
    """The lead screws at the returned samples (ESCM devices; else empty)."""
    if dev.actuator_kind != "escm":
        return {}
    from ..escm import KneeESCM

    hsgn, ksgn = _hip_escm(dev).screw_sign, KneeESCM.from_device(dev).screw_sign
    return {"hip_screw_m": rows["hip_screw"], "knee_screw_m": rows["knee_screw"],
            "knee_d2_m": rows["knee_d2"],
            "hip_screw_m_s": hsgn * rows["hip_lever"] * rows["hd"],
            "knee_screw_m_s": ksgn * rows["knee_lever"] * rows["kd"],
            "hip_screw_force_n": rows["hip_force"], "knee_screw_force_n": rows["knee_force"]}


def _checked(src, segs, eng, n: int, proven: bool, ankle: bool) -> dict[str, Any]:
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
    if ankle:
        checked["ankle"] = ("the ankle profile: angle + A_a h^2/8, speed + J_a h^2/8, acceleration "
                            "+ J_a h/2 with the ankle's own caps (robot.validation._ankle_kernel); "
                            "torques from the dynamics with the ankle moving")
    return checked


def _build_report(leg, dev, lim, src, segs, eng, per_check, t_ret, p_ret, rows, reach,
                  proven, ankle_rows=None) -> Report:
    times = _Times(t_ret)
    n = times.n
    checks: list[Check] = []
    violations: list[Violation] = []
    bad: dict[str, np.ndarray] = {}
    escm = dev.actuator_kind == "escm"
    for name in CHECK_NAMES + tuple(n for n in ANKLE_CHECKS if per_check.get(n)):
        if name == "continuity":
            check, vs = _given_continuity(src, lim, times)
        elif name in ("actuator_stroke", "actuator_speed") and not escm:
            check, vs = _not_applicable(name, dev), []
        else:
            check, vs = _check_over_time(name, per_check[name], leg, lim, src, segs, times)
        bad[name] = times.mask_of(vs) if vs else np.zeros(n, dtype=bool)
        violations += vs
        checks.append(check)

    checks.sort(key=lambda c: ORDER[c.name])
    violations.sort(key=lambda v: (v.start_s, ORDER[v.check]))
    valid = all(c.ok for c in checks if c.severity == "error")
    hip, knee = rows["hip"], rows["knee"]
    hd, kd, hdd, kdd, tau = rows["hd"], rows["kd"], rows["hdd"], rows["kdd"], rows["tau"]
    actuators = _actuator_signals(dev, rows)
    ankle_rows = dict(ankle_rows or {})
    for arr in (hip, knee, hd, kd, hdd, kdd, tau, *actuators.values(), *ankle_rows.values()):
        arr.flags.writeable = False
    return Report(valid, tuple(checks), tuple(violations), t_ret, p_ret, hip, knee, hd, kd, hdd,
                  kdd, tau, bad, actuators, lim, _checked(src, segs, eng, n, proven, bool(ankle_rows)),
                  ankle_rows)
