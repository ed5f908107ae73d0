"""The validator of ankle-trainer exercises (:mod:`.exercises`) on the 2R1T parallel
mechanism of seed 003.

:func:`validate_path` checks every sample, vectorised over the whole path, and, for a
path with a continuous motion, every instant between them:

``rom``
    theta and psi within the patient's range of motion (:class:`~.exercises.AnkleROM`;
    default the task workspace of seed 003 section 2: psi in [-20, 20], theta in
    [-40, 40] deg).
``ik``
    the inverse kinematics (eq. 1-7) assembles all four limbs at (r, psi, theta): eq. 8
    for the RRR limbs 1 and 3 and the rods' reach (eq. 5) for the P-S-S limbs 2 and 4.
    A failing sample names the limbs, and the interval of r that would reach that
    orientation (or that no r does).
``k_min``
    the local transmission index k (eq. 21-22) never falls below a threshold (default
    0.5; Table 2's design spans 0.61..0.82 over the task workspace at the middle r).
``speed``, ``acceleration``
    the plate's angular speed and acceleration, each of theta and psi, within limits
    (defaults 60 deg/s and 300 deg/s^2: assumed console defaults, seed 003 gives none);
    exact for the formula paths (ellipse, line, drawn curve), finite differences for
    given samples.  :meth:`~.exercises.AnklePath.time_scaled` checks a playback at
    another speed.
``lift``, ``lift_speed``, ``lift_acceleration``
    for an exercise with a lift profile (:mod:`.lift`): r within eq. 9's range, the
    lift's speed and acceleration.

The report (:class:`AnkleReport`) is of the leg validator's family
(:mod:`robot.validation.report`).  This module uses the batched, non-raising layer of
:mod:`robot.ankle` (``mechanism_geometry``, ``index_arrays``, ``rrr_r_interval``,
``pss_r_interval``): the geometry that ``inverse_kinematics`` and ``local_index`` are
built on, which never raises, because those raise at the first unreachable pose and a
trainer needs the verdict of every sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from .._arrays import frozen_copy
from .._checks import in_span
from ..errors import InputError
from ..validation.report import AnkleCheck, AnkleViolation, Verdicts, runs, worst_runs
from . import kinematics
from . import lift as _lift
from .design import AnkleDesign
from .exercises import DEFAULT_ROM, AnklePath, AnkleROM
from .transmission import index_arrays

__all__ = [
    "ALL_CHECKS",
    "AnkleReport",
    "CHECKS",
    "DEFAULT_K_MIN",
    "DEFAULT_MAX_ACCEL_DPS2",
    "DEFAULT_MAX_SPEED_DPS",
    "LIFT_CHECKS",
    "reachable_r_intervals",
    "validate_path",
]

DEFAULT_K_MIN = 0.5
#: Console defaults for the foot plate's angular speed and acceleration (each of theta and
#: psi).  ASSUMED: seed 003 gives no speeds; slow passive motion suits spastic ankles
#: (the stretch reflex is velocity dependent).  A request sets its own.
DEFAULT_MAX_SPEED_DPS = 60.0
DEFAULT_MAX_ACCEL_DPS2 = 300.0
CHECKS = ("rom", "ik", "k_min", "speed", "acceleration")
#: the checks an exercise with a lift profile adds: r within eq. 9's range, the lift's
#: speed and acceleration (mm/s, mm/s^2 at the absolute size a1_mm)
LIFT_CHECKS = ("lift", "lift_speed", "lift_acceleration")
ALL_CHECKS = CHECKS + LIFT_CHECKS
_LIMB_KIND = {1: "RRR", 2: "P-S-S", 3: "RRR", 4: "P-S-S"}
_LIMB_EQ = {1: "eq. 8", 2: "eq. 5", 3: "eq. 8", 4: "eq. 5"}


# --------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class AnkleReport(Verdicts):
    """Every sample's verdict, plus the checks and the failing stretches.

    Arrays are (N,) and read-only; NaN where a value does not exist (joints and k of an
    unreachable sample).  ``joints`` is (N, 4): alpha1 (rad), q2, alpha3 (rad), q4 (units
    of a1).  ``reasons[i]`` is None for a good sample, else a sentence per failed check.
    """

    valid: bool
    design: AnkleDesign
    r: float
    r_range: tuple[float, float]
    k_min: float
    rom: AnkleROM
    path: AnklePath
    rom_ok: np.ndarray
    reachable: np.ndarray
    k_ok: np.ndarray
    ok: np.ndarray
    k: np.ndarray
    case: np.ndarray
    joints: np.ndarray
    joint_rates: np.ndarray
    r_lo: np.ndarray
    r_hi: np.ndarray
    failed_limbs: np.ndarray  # (N, 4) bool: limb i+1 does not assemble
    reasons: tuple[str | None, ...]
    checks: tuple[AnkleCheck, ...]
    violations: tuple[AnkleViolation, ...]
    #: the lift r of every sample (units of a1), the absolute size used for mm, whether
    #: the path has a lift profile, and the lift's speed and acceleration limits (mm)
    r_a1: np.ndarray | None = None
    a1_mm: float = _lift.DEFAULT_A1_MM
    lifted: bool = False
    lift_limits: tuple[float, float] = (_lift.DEFAULT_MAX_LIFT_SPEED_MM_S,
                                        _lift.DEFAULT_MAX_LIFT_ACCEL_MM_S2)

    @property
    def failing_indices(self) -> np.ndarray:
        return np.flatnonzero(~self.ok)


def reachable_r_intervals(design: AnkleDesign, psi_rad: np.ndarray, theta_rad: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`robot.design.kinematics.reachable_r`: the open interval of r that
    assembles each orientation (lo >= hi: none does)."""
    psi = np.asarray(psi_rad, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    lo = np.zeros(np.broadcast(psi, theta).shape)
    hi = np.full(lo.shape, np.inf)
    for i in (1, 3):
        a, b = kinematics.rrr_r_interval(design, theta, i)
        lo, hi = np.maximum(lo, a), np.minimum(hi, b)
    for i in (2, 4):
        a, b = kinematics.pss_r_interval(design, psi, i)
        lo, hi = np.maximum(lo, a), np.minimum(hi, b)
    return lo, hi


def _pose(path: AnklePath, i: int) -> str:
    return (f"theta {math.degrees(path.theta_rad[i]):.1f} deg, "
            f"psi {math.degrees(path.psi_rad[i]):.1f} deg")


def _samples_text(a: int, b: int, t: np.ndarray) -> str:
    if a == b:
        return f"sample {a} (t {t[a]:.2f} s)"
    return f"samples {a}..{b} (t {t[a]:.2f}..{t[b]:.2f} s)"


#: how far (deg, units of a1) a sample may pass the ROM or eq. 9's range and still pass
_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class _Samples:
    """What :func:`validate_path` found at every sample (arrays (N,), ``failed``,
    ``joints``, ``rates``, ``speed`` and ``accel`` (N, 4) or (N, 2)), with the limits it
    checked them against; the ``lift_*`` and ``l*`` arrays only for a path with a lift
    profile (``lifted``)."""

    path: AnklePath
    rom: AnkleROM
    r_range: tuple[float, float]
    k_min: float
    vmax: float
    amax: float
    a1: float
    lvmax: float
    lamax: float
    rv: np.ndarray
    th_d: np.ndarray
    ps_d: np.ndarray
    ex_th: np.ndarray
    ex_ps: np.ndarray
    rom_excess: np.ndarray
    rom_ok: np.ndarray
    reachable: np.ndarray
    failed: np.ndarray
    k: np.ndarray
    case: np.ndarray
    joints: np.ndarray
    rates: np.ndarray
    r_lo: np.ndarray
    r_hi: np.ndarray
    k_ok: np.ndarray
    speed: np.ndarray
    accel: np.ndarray
    speed_worst: np.ndarray
    accel_worst: np.ndarray
    speed_ok: np.ndarray
    accel_ok: np.ndarray
    ok: np.ndarray
    lifted: bool = False
    lift_excess: np.ndarray | None = None
    lift_ok: np.ndarray | None = None
    lspeed: np.ndarray | None = None
    laccel: np.ndarray | None = None
    lspeed_ok: np.ndarray | None = None
    laccel_ok: np.ndarray | None = None

    @property
    def t(self) -> np.ndarray:
        return self.path.t_s


def _limits(k_min, max_speed_dps, max_accel_dps2, a1_mm, max_lift_speed_mm_s,
            max_lift_accel_mm_s2) -> tuple[float, float, float, float, float, float]:
    """:func:`validate_path`'s limits checked, in the order of its arguments: ``(k_min,
    vmax, amax, a1, lvmax, lamax)``."""
    k_min = in_span("k_min", k_min, lo=0.0, hi=1.0)
    vmax = in_span("max_speed_dps", max_speed_dps, lo=1e-3, hi=1000.0, unit="deg/s")
    amax = in_span("max_accel_dps2", max_accel_dps2, lo=1e-3, hi=100000.0, unit="deg/s^2")
    a1 = in_span("a1_mm", a1_mm, lo=_lift.A1_MM_RANGE[0], hi=_lift.A1_MM_RANGE[1], unit="mm")
    lvmax = in_span("max_lift_speed_mm_s", max_lift_speed_mm_s, lo=1e-3,
                 hi=_lift.DEFAULT_MAX_LIFT_SPEED_MM_S, unit="mm/s")
    lamax = in_span("max_lift_accel_mm_s2", max_lift_accel_mm_s2, lo=1e-3,
                 hi=_lift.DEFAULT_MAX_LIFT_ACCEL_MM_S2, unit="mm/s^2")
    return k_min, vmax, amax, a1, lvmax, lamax


def _lift_r(design: AnkleDesign, path: AnklePath, r: float | None) -> tuple[float, np.ndarray]:
    """``(the report's r, the r of every sample)``: the lift profile's (its first sample's),
    else ``r`` (default the middle of eq. 9's range) at every sample."""
    if path.r_a1 is not None:
        if r is not None:
            raise InputError("r", r, "absent when the exercise has a lift profile (lift)",
                             "give the lift either as r or as lift, not both")
        rv = np.asarray(path.r_a1, dtype=float)
        return float(rv[0]), rv
    rr = kinematics.mid_r(design) if r is None else in_span("r", r, lo=0.0, hi=100.0,
                                                         unit="(units of a1)")
    return rr, np.full(len(path), rr)


def _ik_arrays(design: AnkleDesign, rv, ps, th, t) -> tuple[np.ndarray, ...]:
    """Inverse kinematics and k, every sample at once, each at its own r: ``(reachable,
    failed limbs, k, case, joints, joint rates)``."""
    n = len(t)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        g = kinematics.mechanism_geometry(design, rv, ps, th)
        reachable = np.asarray(g["ok"], dtype=bool)
        failed = np.stack([~np.asarray(g["limbs"][i]["ok"], dtype=bool) for i in (1, 2, 3, 4)], -1)
        parts = index_arrays(g)
    k = np.where(reachable, parts["k"], np.nan)
    case = np.where(reachable, parts["case"], 0).astype(int)
    joints = np.stack([g["limbs"][i]["joint"] for i in (1, 2, 3, 4)], -1)
    joints = np.where(reachable[:, None], joints, np.nan)
    if n >= 3:
        rates = np.gradient(joints, t, axis=0, edge_order=1)
    else:
        rates = np.repeat(np.diff(joints, axis=0) / np.diff(t)[:, None], n, axis=0)
    return reachable, failed, k, case, joints, rates


def _lift_verdicts(path: AnklePath, rv, r_range, a1, lvmax, lamax) -> dict[str, np.ndarray]:
    """The lift's checks at every sample: eq. 9's range, speed and acceleration (mm)."""
    lift_excess = np.maximum(r_range[0] - rv, rv - r_range[1])
    lr, la = path.lift_rates()
    lspeed, laccel = np.abs(lr) * a1, np.abs(la) * a1
    return {"lift_excess": lift_excess, "lift_ok": lift_excess <= _TOL,
            "lspeed": lspeed, "laccel": laccel,
            "lspeed_ok": lspeed <= lvmax * (1 + 1e-9), "laccel_ok": laccel <= lamax * (1 + 1e-9)}


def _sample_verdicts(design: AnkleDesign, path: AnklePath, rom: AnkleROM, rv, r_range,
                     limits) -> _Samples:
    """Every check at every sample (:func:`validate_path`)."""
    k_min, vmax, amax, a1, lvmax, lamax = limits
    th, ps, t = path.theta_rad, path.psi_rad, path.t_s
    th_d, ps_d = np.degrees(th), np.degrees(ps)
    ex_th = np.maximum(th_d - rom.theta_max_deg, rom.theta_min_deg - th_d)
    ex_ps = np.maximum(ps_d - rom.psi_max_deg, rom.psi_min_deg - ps_d)
    rom_excess = np.maximum(ex_th, ex_ps)
    rom_ok = rom_excess <= _TOL
    reachable, failed, k, case, joints, rates = _ik_arrays(design, rv, ps, th, t)
    r_lo, r_hi = reachable_r_intervals(design, ps, th)
    k_ok = reachable & (k >= k_min - 1e-12)
    plate_v, plate_a = path.rates()
    speed = np.degrees(np.abs(plate_v))   # (N, 2) deg/s: theta, psi
    accel = np.degrees(np.abs(plate_a))
    speed_worst, accel_worst = speed.max(axis=1), accel.max(axis=1)
    speed_ok = speed_worst <= vmax * (1 + 1e-9)
    accel_ok = accel_worst <= amax * (1 + 1e-9)
    ok = rom_ok & reachable & k_ok & speed_ok & accel_ok
    lifted = path.r_a1 is not None
    lift = _lift_verdicts(path, rv, r_range, a1, lvmax, lamax) if lifted else {}
    if lifted:
        ok = ok & lift["lift_ok"] & lift["lspeed_ok"] & lift["laccel_ok"]
    return _Samples(path, rom, r_range, k_min, vmax, amax, a1, lvmax, lamax, rv, th_d, ps_d,
                    ex_th, ex_ps, rom_excess, rom_ok, reachable, failed, k, case, joints, rates,
                    r_lo, r_hi, k_ok, speed, accel, speed_worst, accel_worst, speed_ok, accel_ok,
                    ok, lifted, **lift)


# -- reasons per sample -----------------------------------------------------------------
def _rom_reason(s: _Samples, i: int) -> str:
    rom, th_d, ps_d = s.rom, s.th_d, s.ps_d
    bits = []
    if s.ex_th[i] > _TOL:
        lim = rom.theta_max_deg if th_d[i] > rom.theta_max_deg else rom.theta_min_deg
        bits.append(f"theta {th_d[i]:.1f} deg beyond the ROM limit {lim:g} deg")
    if s.ex_ps[i] > _TOL:
        lim = rom.psi_max_deg if ps_d[i] > rom.psi_max_deg else rom.psi_min_deg
        bits.append(f"psi {ps_d[i]:.1f} deg beyond the ROM limit {lim:g} deg")
    return "rom: " + " and ".join(bits)


def _ik_reason(s: _Samples, i: int) -> str:
    limbs = ", ".join(f"limb {j + 1} ({_LIMB_KIND[j + 1]}, {_LIMB_EQ[j + 1]})"
                      for j in range(4) if s.failed[i, j])
    if s.r_lo[i] < s.r_hi[i]:
        where = (f"lift r = {s.rv[i]:.4g} is outside {s.r_lo[i]:.4g} < r < {s.r_hi[i]:.4g} "
                 "that reaches this orientation")
    else:
        where = "no lift r reaches this orientation"
    return f"ik: {limbs} cannot assemble; {where}"


def _rate_reasons(s: _Samples, i: int) -> list[str]:
    out = []
    for name, arr, lim, unit in (("speed", s.speed, s.vmax, "deg/s"),
                                 ("acceleration", s.accel, s.amax, "deg/s^2")):
        over = [f"{axis} {arr[i, j]:.1f} {unit}" for j, axis in enumerate(("theta", "psi"))
                if arr[i, j] > lim * (1 + 1e-9)]
        if over:
            out.append(f"{name}: {' and '.join(over)} beyond {lim:g} {unit}")
    return out


def _lift_reasons(s: _Samples, i: int) -> list[str]:
    out = []
    if not s.lift_ok[i]:
        out.append(f"lift: r = {s.rv[i]:.4g} outside eq. 9's range "
                   f"{s.r_range[0]:.4g}..{s.r_range[1]:.4g} (units of a1)")
    if not s.lspeed_ok[i]:
        out.append(f"lift_speed: {s.lspeed[i]:.1f} mm/s beyond {s.lvmax:g} mm/s")
    if not s.laccel_ok[i]:
        out.append(f"lift_acceleration: {s.laccel[i]:.1f} mm/s^2 beyond {s.lamax:g} mm/s^2")
    return out


def _sample_reason(s: _Samples, i: int) -> str:
    """The reason sample ``i`` fails: a sentence per failed check, in :data:`ALL_CHECKS`'
    order."""
    parts_i = []
    if not s.rom_ok[i]:
        parts_i.append(_rom_reason(s, i))
    if not s.reachable[i]:
        parts_i.append(_ik_reason(s, i))
    elif not s.k_ok[i]:
        parts_i.append(f"k_min: transmission index k = {s.k[i]:.3f} below {s.k_min:g} "
                       f"(best case {s.case[i]})")
    parts_i += _rate_reasons(s, i)
    if s.lifted:
        parts_i += _lift_reasons(s, i)
    return "; ".join(parts_i)


def _sample_reasons(s: _Samples) -> list[str | None]:
    reasons: list[str | None] = [None] * len(s.path)
    for i in np.flatnonzero(~s.ok).tolist():
        reasons[i] = _sample_reason(s, i)
    return reasons


# -- checks and stretches ---------------------------------------------------------------
def _rom_params(rom: AnkleROM) -> dict[str, float]:
    return {"theta_min_deg": rom.theta_min_deg, "theta_max_deg": rom.theta_max_deg,
            "psi_min_deg": rom.psi_min_deg, "psi_max_deg": rom.psi_max_deg}


def _where(s: _Samples, a: int, b: int, w: int) -> dict:
    """The params every violation has: its times and the worst sample's pose."""
    t, rv = s.t, s.rv
    return {"t0": float(t[a]), "t1": float(t[b]), "t": float(t[w]),
            "theta_deg": float(s.th_d[w]), "psi_deg": float(s.ps_d[w]), "r": float(rv[w]),
            "r_mm": float(rv[w] * s.a1)}


def _add_check(s: _Samples, out: tuple[list, list], name: str, bad: np.ndarray,
               worst_of: np.ndarray, worst_is_max: bool, limit: float | None, unit: str,
               desc: str, describe) -> None:
    """Append check ``name`` to ``out[0]`` and its failing stretches (``describe(a, b, w)``:
    value, limit, message, code and extra params of the stretch a..b worst at w) to
    ``out[1]``."""
    checks, violations = out
    t = s.t
    cnt = int(bad.sum())
    first = int(np.flatnonzero(bad)[0]) if cnt else None
    finite = worst_of[np.isfinite(worst_of)]
    if not finite.size:
        worst = None
    else:
        worst = float(finite.max()) if worst_is_max else float(finite.min())
    checks.append(AnkleCheck.of(name, cnt == 0, worst, limit, unit, cnt, first,
                                None if first is None else float(t[first]), desc))
    score = np.where(np.isfinite(worst_of), worst_of, np.inf if worst_is_max else -np.inf)
    for a, b, w in worst_runs(bad, score if worst_is_max else -score):
        value, lim, msg, code, extra = describe(a, b, w)
        params = {**_where(s, a, b, w), "value": value, "limit": lim, "unit": unit, **extra}
        violations.append(AnkleViolation.of(name, a, b, w, float(t[a]), float(t[b]), value, lim,
                                            msg, code, params))


def _rom_text(s: _Samples, rom_params: dict, a, b, w):
    rom, rom_excess = s.rom, s.rom_excess
    return (float(rom_excess[w]), 0.0,
            f"{_samples_text(a, b, s.t)} leave the patient's ROM (theta "
            f"{rom.theta_min_deg:g}..{rom.theta_max_deg:g}, psi {rom.psi_min_deg:g}.."
            f"{rom.psi_max_deg:g} deg); worst at sample {w}: {_pose(s.path, w)}, "
            f"{rom_excess[w]:.2f} deg beyond", "rom", rom_params)


def _ik_text(s: _Samples, r_excess: np.ndarray, a, b, w):
    r_lo, r_hi, a1, path = s.r_lo, s.r_hi, s.a1, s.path
    limbs = [j + 1 for j in range(4) if s.failed[a:b + 1, j].any()]
    names = ", ".join(f"limb {j} ({_LIMB_KIND[j]})" for j in limbs)
    extra: dict = {"limbs": limbs}
    if math.isfinite(r_excess[w]):
        tail = (f"at sample {w} ({_pose(path, w)}) the lift would have to be in "
                f"{r_lo[w]:.4g}..{r_hi[w]:.4g} (units of a1), it is {s.rv[w]:.4g}")
        value = float(r_excess[w])
        code = "ik"
        extra.update(lo=float(r_lo[w]), hi=float(r_hi[w]), lo_mm=float(r_lo[w] * a1),
                     hi_mm=float(r_hi[w] * a1))
    else:
        tail = f"no lift reaches the orientation of sample {w} ({_pose(path, w)})"
        value = None
        code = "ik_none"
    return (value, 0.0, f"{_samples_text(a, b, s.t)} are unreachable: {names} cannot "
            f"assemble (inverse kinematics, eq. 8 / eq. 5); {tail}", code, extra)


def _k_text(s: _Samples, a, b, w):
    k = s.k
    return (float(k[w]), s.k_min,
            f"{_samples_text(a, b, s.t)}: transmission index k falls to {k[w]:.3f} at "
            f"sample {w} ({_pose(s.path, w)}), below the threshold {s.k_min:g}", "k_min",
            {"case": int(s.case[w])})


def _rate_text(s: _Samples, name, arr, worst, lim, unit, a, b, w):
    j = int(np.argmax(arr[w]))
    axis = ("theta", "psi")[j]
    return (float(worst[w]), lim,
            f"{_samples_text(a, b, s.t)} move the plate too fast: {axis} {name} "
            f"{worst[w]:.1f} {unit} at sample {w} ({_pose(s.path, w)}), above {lim:g} "
            f"{unit}; a longer period or duration, or a smaller range, lowers it",
            name, {"axis": axis})


def _lift_text(s: _Samples, a, b, w):
    lo9, hi9 = s.r_range
    a1 = s.a1
    return (float(s.lift_excess[w]), 0.0,
            f"{_samples_text(a, b, s.t)} put the lift outside eq. 9's range "
            f"{lo9:.4g}..{hi9:.4g} (units of a1): r = {s.rv[w]:.4g} at sample {w}",
            "lift", {"lo": lo9, "hi": hi9, "lo_mm": lo9 * a1, "hi_mm": hi9 * a1})


def _lift_rate_text(s: _Samples, name, arr, lim, unit, a, b, w):
    return (float(arr[w]), lim,
            f"{_samples_text(a, b, s.t)} move the lift too fast: {name.replace('_', ' ')} "
            f"{arr[w]:.1f} {unit} at sample {w} (r = {s.rv[w]:.4g}), above {lim:g} {unit}; "
            "a smaller or slower sweep lowers it", name, {"a1_mm": s.a1})


def _add_lift_checks(s: _Samples, out: tuple[list, list]) -> None:
    lo9, hi9 = s.r_range
    lvmax, lamax = s.lvmax, s.lamax
    _add_check(s, out, "lift", ~s.lift_ok, s.lift_excess, True, 0.0, "a1",
               f"lift r within eq. 9's range {lo9:.4g}..{hi9:.4g} (units of a1) at every sample",
               partial(_lift_text, s))
    _add_check(s, out, "lift_speed", ~s.lspeed_ok, s.lspeed, True, lvmax, "mm/s",
               f"lift speed <= {lvmax:g} mm/s at every sample",
               partial(_lift_rate_text, s, "lift_speed", s.lspeed, lvmax, "mm/s"))
    _add_check(s, out, "lift_acceleration", ~s.laccel_ok, s.laccel, True, lamax, "mm/s^2",
               f"lift acceleration <= {lamax:g} mm/s^2 at every sample",
               partial(_lift_rate_text, s, "lift_acceleration", s.laccel, lamax, "mm/s^2"))


def _sample_checks(s: _Samples, rom_params: dict) -> tuple[list[AnkleCheck], list[AnkleViolation]]:
    """The checks over the samples and their failing stretches (sorted by first sample,
    then :data:`ALL_CHECKS`' order)."""
    r_lo, r_hi, rv, reachable = s.r_lo, s.r_hi, s.rv, s.reachable
    # r beyond the reachable interval (units of a1; inf where no r reaches)
    r_excess = np.where(r_lo < r_hi, np.maximum(r_lo - rv, rv - r_hi), np.inf)
    out: tuple[list, list] = ([], [])
    _add_check(s, out, "rom", ~s.rom_ok, s.rom_excess, True, 0.0, "deg",
               "theta and psi within the patient's range of motion",
               partial(_rom_text, s, rom_params))
    _add_check(s, out, "ik", ~reachable, np.where(reachable, 0.0, r_excess), True, 0.0, "a1",
               "inverse kinematics assembles all four limbs at the lift r",
               partial(_ik_text, s, r_excess))
    k_bad = reachable & ~s.k_ok
    _add_check(s, out, "k_min", k_bad, np.where(reachable, s.k, np.nan), False, s.k_min, "",
               f"transmission index k >= {s.k_min:g} at every reachable sample",
               partial(_k_text, s))
    vmax, amax = s.vmax, s.amax
    _add_check(s, out, "speed", ~s.speed_ok, s.speed_worst, True, vmax, "deg/s",
               f"plate angular speed (theta, psi) <= {vmax:g} deg/s at every sample",
               partial(_rate_text, s, "speed", s.speed, s.speed_worst, vmax, "deg/s"))
    _add_check(s, out, "acceleration", ~s.accel_ok, s.accel_worst, True, amax, "deg/s^2",
               f"plate angular acceleration (theta, psi) <= {amax:g} deg/s^2 at every sample",
               partial(_rate_text, s, "acceleration", s.accel, s.accel_worst, amax, "deg/s^2"))
    if s.lifted:
        _add_lift_checks(s, out)
    checks, violations = out
    violations.sort(key=lambda v: (v.start_index, ALL_CHECKS.index(v.check)))
    return checks, violations


def _motion_checks(design: AnkleDesign, rr: float, s: _Samples, checks, violations, reasons,
                   rom_params: dict):
    """The checks over the path's continuous motion merged into the samples':
    ``(checks, violations, ok, reasons)``."""
    path = s.path
    lift = path.lift if s.lifted else None
    if s.lifted and lift is None:
        raise ValueError("a path with a continuous motion and a lift needs its lift profile")
    cont = _continuous(design, rr, s.rom, s.k_min, s.vmax, s.amax, path, lift=lift,
                       r_range=s.r_range, a1=s.a1, lvmax=s.lvmax, lamax=s.lamax)
    return _merge_continuous(checks, violations, cont, s.t, s.ok, reasons, a1=s.a1,
                             rom_params=rom_params)


def validate_path(design: AnkleDesign, path: AnklePath, *, r: float | None = None,
                  k_min: float = DEFAULT_K_MIN, rom: AnkleROM | None = None,
                  max_speed_dps: float = DEFAULT_MAX_SPEED_DPS,
                  max_accel_dps2: float = DEFAULT_MAX_ACCEL_DPS2,
                  a1_mm: float = _lift.DEFAULT_A1_MM,
                  max_lift_speed_mm_s: float = _lift.DEFAULT_MAX_LIFT_SPEED_MM_S,
                  max_lift_accel_mm_s2: float = _lift.DEFAULT_MAX_LIFT_ACCEL_MM_S2) -> AnkleReport:
    """Check every sample of ``path`` at lift ``r`` (default: the middle of eq. 9's range),
    or, for a path with a lift profile (``path.r_a1``, :meth:`AnklePath.with_lift`), at
    each sample's own r: the ROM, the inverse kinematics, k >= ``k_min``, and the plate's
    angular speed and acceleration (each of theta and psi) within ``max_speed_dps`` /
    ``max_accel_dps2``.  A lift profile adds ``lift`` (r within eq. 9's range, every pose
    of the task workspace assembles there), ``lift_speed`` and ``lift_acceleration``
    (|r'| a1_mm <= ``max_lift_speed_mm_s``, |r''| a1_mm <= ``max_lift_accel_mm_s2``).

    Raises:
        InputError: ``r`` not a finite number in 0..100 (units of a1), or given with a lift
            profile; ``k_min`` outside 0..1, a speed or acceleration limit outside its range
            (the lift's may only tighten the console's), ``a1_mm`` outside its range, or a
            design whose eq. 9 range is empty when ``r`` is not given.
    """
    rom = DEFAULT_ROM if rom is None else rom
    limits = _limits(k_min, max_speed_dps, max_accel_dps2, a1_mm, max_lift_speed_mm_s,
                     max_lift_accel_mm_s2)
    r_range = kinematics.feasible_r_range(design)
    rr, rv = _lift_r(design, path, r)
    s = _sample_verdicts(design, path, rom, rv, r_range, limits)
    reasons = _sample_reasons(s)
    rom_params = _rom_params(rom)
    checks, violations = _sample_checks(s, rom_params)
    ok = s.ok
    if path.motion is not None:
        checks, violations, ok, reasons = _motion_checks(design, rr, s, checks, violations,
                                                         reasons, rom_params)
    return AnkleReport(
        valid=bool(ok.all()) and all(c.ok for c in checks), design=design, r=float(rr),
        r_range=(float(r_range[0]), float(r_range[1])), k_min=s.k_min, rom=rom, path=path,
        rom_ok=frozen_copy(s.rom_ok, bool), reachable=frozen_copy(s.reachable, bool),
        k_ok=frozen_copy(s.k_ok, bool), ok=frozen_copy(ok, bool), k=frozen_copy(s.k),
        case=frozen_copy(s.case, int), joints=frozen_copy(s.joints),
        joint_rates=frozen_copy(s.rates), r_lo=frozen_copy(s.r_lo), r_hi=frozen_copy(s.r_hi),
        failed_limbs=frozen_copy(s.failed, bool),
        reasons=tuple(reasons), checks=tuple(checks), violations=tuple(violations),
        r_a1=frozen_copy(rv), a1_mm=s.a1, lifted=s.lifted,
        lift_limits=(s.lvmax, s.lamax),
    )


# --------------------------------------------------------------------------------------
# continuous time
# --------------------------------------------------------------------------------------
#: Most internal check points of one ankle exercise (before refinement).
ANKLE_MAX_CHECK_POINTS = 400_000
_SPLIT, _DEPTH = 16, 3


def _node_verdicts(design, rr, rom, k_min, q, qd, qdd):
    """Per check point: ROM excess (deg), reachable, k, |rate| and |acceleration| (the
    larger of theta and psi; deg/s, deg/s^2); ``rr`` the lift, a number or one per point."""
    th, ps = q[:, 0], q[:, 1]
    th_d, ps_d = np.degrees(th), np.degrees(ps)
    rom_ex = np.maximum(np.maximum(th_d - rom.theta_max_deg, rom.theta_min_deg - th_d),
                        np.maximum(ps_d - rom.psi_max_deg, rom.psi_min_deg - ps_d))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        g = kinematics.mechanism_geometry(design, np.broadcast_to(rr, th.shape), ps, th)
        reach = np.asarray(g["ok"], dtype=bool)
        k = np.where(reach, index_arrays(g)["k"], np.nan)
    speed = np.degrees(np.abs(qd)).max(axis=1)
    accel = np.degrees(np.abs(qdd)).max(axis=1)
    return rom_ex, reach, k, speed, accel


_DEG = 180.0 / math.pi


@dataclass(frozen=True, eq=False)
class _ContinuousRun:
    """One :func:`_continuous`: the motion ``q = off + A p(t)`` (``traj``), the lift (a
    profile ``lift``, else the fixed ``rr``), the limits, the bounds (``an`` the largest
    row norm of A, ``P2`` of ``|p''|``, ``R2``, ``R3`` of the lift's ``|r''|``, ``|r'''|``)
    and the accumulator ``acc`` of every check in ``names``."""

    design: AnkleDesign
    rr: Any
    rom: AnkleROM
    k_min: float
    traj: Any
    A: np.ndarray
    off: np.ndarray
    lift: Any
    r_range: Any
    a1: float
    an: float
    P2: float
    R2: float
    R3: float
    names: tuple[str, ...]
    limits: dict
    acc: dict


def _block_values(run: _ContinuousRun, t, j3):
    """At the points ``t``: the poses, the lift, and per check its value, whether it fails
    and (for the checks with a derivative bound) the slack of each cell between points."""
    p, v, a = run.traj.evaluate(t)
    q, qd, qdd = run.off + p @ run.A.T, v @ run.A.T, a @ run.A.T
    lift, limits, k_min = run.lift, run.limits, run.k_min
    if lift is not None:
        r_t, rd_t, rdd_t = lift.evaluate(t)
    else:
        r_t = run.rr
    rom_ex, reach, k, speed, accel = _node_verdicts(run.design, r_t, run.rom, k_min, q, qd, qdd)
    vals = {"rom": rom_ex, "ik": np.where(reach, -1.0, 1.0), "k_min": k,
            "speed": speed, "acceleration": accel}
    bad = {"rom": ~(rom_ex <= limits["rom"]), "ik": ~reach,
           "k_min": reach & ~(k >= k_min - 1e-12),
           "speed": ~(speed <= limits["speed"]), "acceleration": ~(accel <= limits["acceleration"])}
    h = np.diff(t)
    an, P2, deg = run.an, run.P2, _DEG
    slack = {"rom": an * P2 * h * h / 8 * deg, "speed": an * j3[:-1] * h * h / 8 * deg,
             "acceleration": an * j3[:-1] * h / 2 * deg}
    if lift is not None:
        a1, r_range = run.a1, run.r_range
        vals["lift"] = np.maximum(r_range[0] - r_t, r_t - r_range[1])
        vals["lift_speed"] = np.abs(rd_t) * a1
        vals["lift_acceleration"] = np.abs(rdd_t) * a1
        for c in LIFT_CHECKS:
            bad[c] = ~(vals[c] <= limits[c])
        slack["lift"] = run.R2 * h * h / 8
        slack["lift_speed"] = run.R3 * h * h / 8 * a1
        slack["lift_acceleration"] = run.R3 * h / 2 * a1
    return q, r_t, vals, bad, slack


def _track_worst(st: dict, name: str, x, t) -> None:
    """The worst value of check ``name`` so far (the lowest k; none for ``ik``)."""
    if name == "k_min":
        xx = np.where(np.isnan(x), np.inf, x)
        i = int(np.argmin(xx))
        if xx[i] < st["worst"]:
            st["worst"], st["t"] = float(xx[i]), float(t[i])
    elif name != "ik":
        i = int(np.argmax(x))
        if x[i] > st["worst"]:
            st["worst"], st["t"] = float(x[i]), float(t[i])


def _record_runs(st: dict, name: str, x, b, t, q, r_t) -> None:
    """The first 10 runs of failing points of the block, each with its worst point."""
    for s0, e0 in ((i, j - 1) for i, j in runs(b)[:10]):
        seg = x[s0:e0 + 1]
        w = s0 + int(np.argmin(seg) if name == "k_min" else np.argmax(seg))
        rw = float(np.broadcast_to(r_t, t.shape)[w])
        st["runs"].append((float(t[s0]), float(t[e0]), float(t[w]), float(x[w]), w, q[w], rw))


def _undecided(run: _ContinuousRun, st: dict, name: str, x, b, t, cell, slack, depth):
    """The cells whose points pass check ``name`` but whose bound does not, to be split
    (None: none, or at the last depth, where they are recorded as uncertified)."""
    if name not in slack or st["runs"]:
        return None
    xi, xj = x[:-1], x[1:]
    u = (np.maximum(xi, xj) if not name.endswith("acceleration") else 0.5 * (xi + xj)) \
        + slack[name]
    over = cell & ~b[:-1] & ~b[1:] & ~(u <= run.limits[name])
    if not over.any():
        return None
    if depth < _DEPTH:
        return over
    for c in np.flatnonzero(over)[:10].tolist():
        st["unc"].append((float(t[c]), float(t[c + 1]), float(u[c])))
    return None


def _check_block(run: _ContinuousRun, t, j3, depth: int) -> None:
    """Check the points ``t`` (``j3`` the jerk bound of the cell each starts, < 0: none),
    then split the undecided cells into :data:`_SPLIT` and check those, recursively."""
    q, r_t, vals, bad, slack = _block_values(run, t, j3)
    cell = j3[:-1] >= 0.0
    und = np.zeros(t.shape[0] - 1, dtype=bool)
    for name in run.names:
        x, b = vals[name], bad[name]
        st = run.acc[name]
        _track_worst(st, name, x, t)
        _record_runs(st, name, x, b, t, q, r_t)
        over = _undecided(run, st, name, x, b, t, cell, slack, depth)
        if over is not None:
            und |= over
    idx = np.flatnonzero(und)
    if idx.size:
        kk = np.arange(_SPLIT + 1) / _SPLIT
        tt = (t[idx, None] + (t[idx + 1] - t[idx])[:, None] * kk).ravel()
        jj = np.repeat(j3[idx], _SPLIT + 1).reshape(-1, _SPLIT + 1)
        jj[:, -1] = -1.0
        _check_block(run, tt, jj.ravel(), depth + 1)


def _continuous(design, rr, rom, k_min, vmax, amax, path, *, lift=None, r_range=None,
                a1=_lift.DEFAULT_A1_MM, lvmax=math.inf, lamax=math.inf) -> dict:
    """Every check over continuous time (the leg validator's argument, :mod:`robot.continuous`,
    on the plate angles ``q = offset + A p(t)``):

    * ``rom``: ``|q''| <= |A_i| P2`` (P2 bounds ``|p''|`` over the motion), so between two
      points the angle exceeds the larger by at most ``|A_i| P2 h^2 / 8``;
    * ``speed``: ``+ |A_i| P3 h^2 / 8``; ``acceleration``: mean of the two ``+ |A_i| P3 h / 2``
      (P3 the span's jerk bound);
    * with a lift profile ``lift`` (:mod:`robot.ankle.lift`, evaluated exactly at every
      point), the same argument on r with the profile's own bounds over the whole motion
      (R2 for ``lift``, R3 for ``lift_speed`` and ``lift_acceleration``);
    * a cell whose points pass but whose bound does not is split into 16, up to 3 times,
      then fails as uncertified;
    * ``ik`` and ``k_min`` are checked at every internal point, each at its own r (no
      derivative bound on k is known: dense, not proven).
    """
    from ..continuous import iter_chunks

    traj, A, off = path.motion
    segs = traj.check_segments()
    if segs.n_points > ANKLE_MAX_CHECK_POINTS:
        raise InputError("trajectory", segs.n_points,
                         f"at most {ANKLE_MAX_CHECK_POINTS} internal check points",
                         f"certifying this exercise at every instant needs {segs.n_points} "
                         "check points: fewer cycles, waypoints or samples")
    _, P2, _ = traj.derivative_bounds()
    an = float(np.max(np.linalg.norm(A, axis=1)))
    names = CHECKS + (LIFT_CHECKS if lift is not None else ())
    acc = {c: {"worst": -math.inf, "t": math.nan, "runs": [], "unc": []} for c in names}
    acc["k_min"]["worst"] = math.inf
    limits = {"rom": 1e-9, "speed": vmax * (1 + 1e-9), "acceleration": amax * (1 + 1e-9),
              "lift": 1e-9, "lift_speed": lvmax * (1 + 1e-9),
              "lift_acceleration": lamax * (1 + 1e-9)}
    _, R2, R3 = lift.derivative_bounds() if lift is not None else (0.0, 0.0, 0.0)
    run = _ContinuousRun(design, rr, rom, k_min, traj, A, off, lift, r_range, a1, an, P2, R2, R3,
                         names, limits, acc)
    for t, j3 in iter_chunks(segs):
        _check_block(run, t, j3, 0)
    acc["_r_range"] = r_range
    acc["_design"] = design
    return acc


_UNITS = {"rom": "deg", "ik": "a1", "k_min": "", "speed": "deg/s", "acceleration": "deg/s^2",
          "lift": "a1", "lift_speed": "mm/s", "lift_acceleration": "mm/s^2"}


def _nearest_index(t, ts) -> int:
    """The returned sample nearest the instant ``ts``."""
    n = t.shape[0]
    i = int(np.clip(np.searchsorted(t, ts), 0, n - 1))
    return i - 1 if i > 0 and ts - t[i - 1] < t[i] - ts else i


def _sample_span(t, s0, e0, tw) -> tuple[int, int]:
    """The returned samples inside [s0, e0], or the one nearest the worst instant."""
    a = int(np.searchsorted(t, s0 - 1e-12))
    b = int(np.searchsorted(t, e0 + 1e-12, side="right")) - 1
    return (a, b) if a <= b else (_nearest_index(t, tw), _nearest_index(t, tw))


def _motion_what(name: str, w: float, limit) -> str:
    """What a failing stretch of the motion does, for check ``name`` (worst value ``w``)."""
    return {"rom": f"leaves the patient's ROM by {w:.2f} deg",
            "ik": "cannot be assembled (inverse kinematics, eq. 8 / eq. 5)",
            "k_min": f"has transmission index k = {w:.3f} below {limit:g}",
            "speed": f"moves the plate at {w:.1f} deg/s, above {limit:g} deg/s",
            "acceleration": f"accelerates the plate at {w:.1f} deg/s^2, above {limit:g} "
                            "deg/s^2",
            "lift": f"puts the lift {w:.4g} (units of a1) outside eq. 9's range",
            "lift_speed": f"moves the lift at {w:.1f} mm/s, above {limit:g} mm/s",
            "lift_acceleration": f"accelerates the lift at {w:.1f} mm/s^2, above "
                                 f"{limit:g} mm/s^2"}[name]


def _motion_violation(c: AnkleCheck, found: tuple, cont: dict, t, a1, rom_params) -> AnkleViolation:
    """The violation of a failing stretch ``found`` of the motion (one of
    :func:`_continuous`' runs) of check ``c``."""
    s0, e0, tw, w, _, q, rw = found
    r_range = cont.get("_r_range")
    pose = f"theta {math.degrees(q[0]):.1f} deg, psi {math.degrees(q[1]):.1f} deg"
    what = _motion_what(c.name, w, c.limit)
    msg = f"the motion at t {s0:.2f}..{e0:.2f} s {what} (worst at t {tw:.2f} s: {pose})"
    a, b = _sample_span(t, s0, e0, tw)
    params = {"t0": s0, "t1": e0, "t": tw, "theta_deg": math.degrees(q[0]),
              "psi_deg": math.degrees(q[1]), "r": rw, "r_mm": rw * a1,
              "value": None if c.name == "ik" else w, "limit": c.limit,
              "unit": _UNITS[c.name]}
    code = c.name
    if c.name == "rom":
        params.update(rom_params or {})
    elif c.name == "ik":
        lo, hi = reachable_r_intervals_at(cont, q)
        if lo < hi:
            params.update(lo=lo, hi=hi, lo_mm=lo * a1, hi_mm=hi * a1)
        else:
            code = "ik_none"
    elif c.name == "lift" and r_range is not None:
        params.update(lo=r_range[0], hi=r_range[1], lo_mm=r_range[0] * a1,
                      hi_mm=r_range[1] * a1)
    elif c.name in ("lift_speed", "lift_acceleration"):
        params["a1_mm"] = a1
    return AnkleViolation.of(c.name, a, b, _nearest_index(t, tw), s0, e0,
                             None if c.name == "ik" else w, c.limit, msg, code, params)


def _uncertified(c: AnkleCheck, a0: float, b0: float, u: float, t) -> AnkleViolation:
    """The violation of a cell of check ``c`` at t a0..b0 whose bound ``u`` did not pass."""
    a, b = _sample_span(t, a0, b0, a0)
    return AnkleViolation.of(c.name, a, b, _nearest_index(t, a0), a0, b0, u, c.limit,
                             f"{c.name} could not be certified between check points at "
                             f"t {a0:.3f}..{b0:.3f} s (bound {u:.3g} {_UNITS[c.name]})",
                             "uncertified",
                             {"t0": a0, "t1": b0, "t": a0, "check": c.name, "value": u,
                              "limit": c.limit, "unit": _UNITS[c.name]})


def _motion_violations(c: AnkleCheck, cont: dict, t, a1, rom_params) -> list[AnkleViolation]:
    """Check ``c``'s violations over the motion: its first 20 failing stretches, then its
    first 10 uncertified cells."""
    st = cont[c.name]
    vs = [_motion_violation(c, found, cont, t, a1, rom_params) for found in sorted(st["runs"])[:20]]
    vs += [_uncertified(c, a0, b0, u, t) for a0, b0, u in st["unc"][:10]]
    return vs


def _mark_samples(vs, ok, reasons) -> None:
    """The samples of the violations ``vs`` fail; a sample without a reason gets the first's."""
    for v in vs:
        for i in range(v.start_index, v.end_index + 1):
            ok[i] = False
            if reasons[i] is None:
                reasons[i] = f"{v.check}: {v.message}"


def _motion_check(c: AnkleCheck, st: dict, vs) -> AnkleCheck:
    """Check ``c`` (which passed at the samples) over the motion, failing with ``vs``."""
    good = not vs and c.ok
    worst = st["worst"] if math.isfinite(st["worst"]) else c.worst
    if c.name == "ik":
        worst = c.worst
    first = min((v.start_s for v in vs), default=c.first_violation_s)
    first_i = min((v.start_index for v in vs), default=c.first_index)
    return AnkleCheck.of(c.name, good, worst, c.limit, c.unit, max(c.count, len(vs)), first_i,
                         first, c.description.replace("at every sample", "at every instant"))


def _merge_continuous(checks, violations, cont, t, ok, reasons, *, a1=_lift.DEFAULT_A1_MM,
                      rom_params=None):
    """The checks' verdicts and worst values from continuous time; violations at their
    times (index: the nearest returned sample)."""
    ok = np.array(ok, dtype=bool)
    reasons = list(reasons)
    out_checks, out_v = [], []
    for c in checks:
        st = cont[c.name]
        vs = _motion_violations(c, cont, t, a1, rom_params)
        if not c.ok:  # the samples already fail: their stretches and reasons stand
            worst = st["worst"] if math.isfinite(st["worst"]) and c.name != "ik" else c.worst
            out_checks.append(AnkleCheck.of(c.name, False, worst, c.limit, c.unit, c.count,
                                            c.first_index, c.first_violation_s, c.description))
            out_v += [v for v in violations if v.check == c.name]
            continue
        _mark_samples(vs, ok, reasons)
        out_checks.append(_motion_check(c, st, vs))
        out_v += vs or [v for v in violations if v.check == c.name]
    out_v.sort(key=lambda v: (v.start_s, ALL_CHECKS.index(v.check)))
    return out_checks, out_v, ok, reasons


def reachable_r_intervals_at(cont, q) -> tuple[float, float]:
    """The r interval reaching the pose ``q = (theta, psi)`` (rad) of a continuous-time
    violation (the design is the one :func:`_continuous` ran with)."""
    d = cont.get("_design")
    if d is None:
        return math.inf, -math.inf
    lo, hi = reachable_r_intervals(d, np.asarray(q[1]), np.asarray(q[0]))
    return float(lo), float(hi)
