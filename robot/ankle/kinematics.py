"""Kinematics of the 2R1T ankle (seed 003): geometry, inverse and forward kinematics,
and the generalized Jacobian.  Units and frames: :mod:`.design`.

Geometry (each formula re-derived; where the seed and the geometry disagree the geometry
wins and the code says so next to the equation number):

* eq. 1, ``R = R_x(psi) R_y(theta)``; columns ``u, v, w``.  ``v = (0, cos psi, sin psi)``
  is the PR limb's R axis, ``w0 = x cross v = (0, -sin psi, cos psi)`` the P direction,
  ``r_vec = r w0``.  The bracket plane (x, w0) holds B1, B3, all of limbs 1 and 3, and
  A1, A3 (their v components vanish).  In that plane, A1 = (a1 cos t, r - a1 sin t),
  A3 = (-a1 cos t, r + a1 sin t), B1 = (b1, 0), B3 = (-b1, 0): limbs 1 and 3 do not
  depend on psi.  A2, A4 = r_vec +/- a2 v lie on the R axis: limbs 2 and 4 do not depend
  on theta.
* eq. 4-7 inverse kinematics; eq. 7's ``w_10 = (cos a, sin a, 0)`` is corrected to
  ``(cos a, 0, sin a)`` (the link lies in the bracket plane, not along v).  ``alpha_i`` is
  measured in the bracket plane from x towards w0, elbows outwards (eq. 7's sign of
  gamma); ``q_i`` takes eq. 5's root (slider below its S joint).
* eq. 8 is right; eq. 9 has a sign error (see :func:`feasible_r_range`), and it omits the
  reach of the P-S-S rods, ``|c_y,i| < l_2,2`` (eq. 5), which we add.

Generalized Jacobian (eq. 10-14) and the four non-redundant cases (Table 1)
---------------------------------------------------------------------------
Actuation wrenches: unit forces along the distal links ``w_2,i`` through A_i (eq. 10-11).
Constraint wrenches of the R(x)-P(w0)-R(v) passive limb (eq. 12): a force along x through
O', a force along v through O, a couple along ``x cross v``; these are also the common
constraints of limbs 1 and 3, so removing any one actuated limb leaves a non-redundant
3-DOF mechanism: case chi removes limb 4, 3, 2, 1 for chi = 1..4 (Table 1, whose case 4
misprints ``a_5 x w_2,2`` for ``a_2 x w_2,2``).  ``J = W^T`` with W = [W_a W_c] (6x7) and
``A = diag(w_a,i^T t_a,i, ..., 1, 1, 1)``, so ``J S = A rho`` and, for velocities,
``qdot_i = (w_a,i^T S) / (w_a,i^T t_a,i)`` with ``W_c^T S = 0``.  Eq. 13 writes the unit
input twist of limb 1, 3 as a rotation about +v; with eq. 7's alpha (growing from x towards
w0) a positive alpha-rate is a rotation about -v, so we use -v (the indices, being ratios
of magnitudes, do not change).  Eq. 16's ``A_1`` is block-diagonal (printed as a column).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import InputError, format_value
from .design import (
    CASE_LIMBS,
    PSI_RANGE_RAD,
    THETA_RANGE_RAD,
    AnkleDesign,
)

__all__ = [
    "AnkleJoints",
    "AnklePose",
    "GeneralizedJacobian",
    "feasible_r_range",
    "forward_kinematics",
    "generalized_jacobian",
    "inverse_kinematics",
    "limb_names",
    "mechanism_geometry",
    "mechanism_points",
    "mid_r",
    "pss_r_interval",
    "reachable_r",
    "rotation_matrix",
    "rrr_r_interval",
]

_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])
_SINGULAR_DET = 1e-12  # |det W| / prod |columns| below this: singular
_RANGE_SAMPLES = 1441  # samples of theta (psi) for eq. 9's extremes


@dataclass(frozen=True)
class AnkleJoints:
    """Actuated joint values (eq. 5, 7): RRR angles in radians, sliders in units of a1.

    Scalars for one pose, arrays of the pose batch's shape otherwise.
    """

    alpha1_rad: float | np.ndarray
    q2: float | np.ndarray
    alpha3_rad: float | np.ndarray
    q4: float | np.ndarray

    def as_array(self) -> np.ndarray:
        """``(..., 4)`` in eq. 14's order (alpha1, q2, alpha3, q4)."""
        return np.stack([np.asarray(v, dtype=float) for v in
                         (self.alpha1_rad, self.q2, self.alpha3_rad, self.q4)], -1)


@dataclass(frozen=True)
class AnklePose:
    """A platform pose: translation r (units of a1), psi, theta (radians)."""

    r: float
    psi_rad: float
    theta_rad: float
    residual: float = 0.0  #: FK only: norm of IK(pose) - joints at the solution


# --------------------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------------------
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (np.cross's overhead dominates on small batches)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(-1)


def rotation_matrix(psi_rad, theta_rad) -> np.ndarray:
    """Eq. 1: ``R = R_x(psi) R_y(theta)``, shape ``(..., 3, 3)``, columns u, v, w."""
    psi, theta = np.broadcast_arrays(np.asarray(psi_rad, float), np.asarray(theta_rad, float))
    cp, sp, ct, st = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta)
    zero = np.zeros_like(psi)
    return np.stack([
        np.stack([ct, zero, st], -1),
        np.stack([sp * st, cp, -sp * ct], -1),
        np.stack([-cp * st, sp, cp * ct], -1),
    ], -2)


def mechanism_geometry(d: AnkleDesign, r, psi, theta) -> dict:
    """Every point, direction and joint value of the mechanism, batched over the poses.

    Never raises for a pose that does not assemble: ``ok`` says which do (the public
    functions above it raise instead).

    Returns a dict with the frame vectors (``u``, ``v``, ``w0``, ``rv``: ``(..., 3)``) and
    ``limbs[i]`` (i = 1..4) holding ``a`` (O'A_i), ``B``, ``P``, ``A`` (absolute points),
    ``w2`` (unit P_iA_i), ``w1`` (unit B_iP_i, RRR only), ``joint`` and ``ok`` (assembles).
    """
    r, psi, theta = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (r, psi, theta)))
    shape = r.shape
    cp, sp, ct, st = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta)
    zero = np.zeros(shape)
    u = np.stack([ct, sp * st, -cp * st], -1)
    v = np.stack([zero, cp, sp], -1)
    w0 = np.stack([zero, -sp, cp], -1)
    x = np.broadcast_to(_X, shape + (3,))
    rv = r[..., None] * w0  # eq. 2: r = r (0, -sin psi, cos psi)
    g: dict = {"r": r, "psi": psi, "theta": theta, "u": u, "v": v, "w0": w0, "x": x, "rv": rv}
    limbs: dict[int, dict] = {}
    l11, l21, l22 = d.l11, d.l21, d.l22
    # limbs 1 and 3: planar RRR in the bracket plane (x, w0)
    for i, a_vec, b_vec in ((1, d.a1 * u, d.b1 * _X), (3, -d.a1 * u, -d.b1 * _X)):
        lw = rv + a_vec - b_vec  # eq. 4: l_i w_i = r - b_i + a_i
        X = lw[..., 0]
        Zc = (lw * w0).sum(-1)
        li = np.hypot(X, Zc)
        with np.errstate(invalid="ignore", divide="ignore"):
            cg = (l11**2 + li**2 - l21**2) / (2.0 * l11 * li)  # eq. 6
        ok = (np.abs(cg) < 1.0) & (Zc > 0.0)  # eq. 8 (strict triangle) and A_i above B_i
        gamma = np.arccos(np.clip(cg, -1.0, 1.0))
        # eq. 7: alpha = arccos(x . w_i) + (i-2) gamma; atan2 equals the arccos for Zc > 0
        alpha = np.arctan2(Zc, X) + (i - 2) * gamma
        # eq. 7: w_1,i = R_x(psi) (cos a, 0, sin a); the seed's (cos a, sin a, 0) would take
        # the link out of the bracket plane (geometry wins)
        w1 = np.cos(alpha)[..., None] * x + np.sin(alpha)[..., None] * w0
        B = np.broadcast_to(b_vec, shape + (3,))
        P = B + l11 * w1
        A = rv + a_vec
        w2 = (A - P) / l21  # eq. 7, third line
        limbs[i] = {"a": a_vec, "B": B, "P": P, "A": A, "w1": w1, "w2": w2, "l": li,
                    "joint": alpha, "ok": ok}
    # limbs 2 and 4: P-S-S, sliders along z from B_i
    for i, a_vec, b_vec in ((2, d.a2 * v, d.b2 * _Y), (4, -d.a2 * v, -d.b2 * _Y)):
        c = rv + a_vec - b_vec  # eq. 5: c = (c_x, c_y, c_z), c_x = 0 here
        disc = l22**2 - c[..., 0] ** 2 - c[..., 1] ** 2
        ok = disc > 0.0
        q = c[..., 2] - np.sqrt(np.maximum(disc, 0.0))  # eq. 5, slider below A_i
        B = np.broadcast_to(b_vec, shape + (3,))
        P = B + q[..., None] * _Z
        A = rv + a_vec
        w2 = (A - P) / l22
        limbs[i] = {"a": a_vec, "B": B, "P": P, "A": A, "w2": w2, "joint": q, "ok": ok}
    g["limbs"] = limbs
    g["ok"] = limbs[1]["ok"] & limbs[2]["ok"] & limbs[3]["ok"] & limbs[4]["ok"]
    return g


def rrr_r_interval(d: AnkleDesign, theta: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 8-9 for limb i (1 or 3): the open interval of r that closes its triangle.

    With ``h = r + (i-2) a1 sin theta`` (the height of A_i above the base line) and
    ``dx = b1 - a1 cos theta``, eq. 8 is ``(l21-l11)^2 < dx^2 + h^2 < (l21+l11)^2``, so
    ``r = sqrt(L^2 - dx^2) - (i-2) a1 sin theta``.  Eq. 9 prints ``+ (i-2) a_i sin theta``:
    a sign error (geometry wins).  It does not change eq. 9's range over theta in a
    symmetric interval and both limbs, because limb 1 at theta is limb 3 at -theta.
    Where ``|l21 - l11| <= |dx|`` (eq. 9's side condition fails) the lower bound is h > 0.
    """
    dx = d.b1 - d.a1 * np.cos(theta)
    shift = -(i - 2) * d.a1 * np.sin(theta)
    lo = np.sqrt(np.maximum((d.l21 - d.l11) ** 2 - dx**2, 0.0)) + shift
    hi = np.sqrt(np.maximum((d.l21 + d.l11) ** 2 - dx**2, 0.0)) + shift
    return lo, hi


def pss_r_interval(d: AnkleDesign, psi: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
    """The reach of rod i (2 or 4), ``|c_y,i| < l22`` (eq. 5), as an interval of r.

    ``c_y,2 = a2 cos psi - b2 - r sin psi`` and ``c_y,4 = b2 - a2 cos psi - r sin psi``;
    eq. 9 leaves this condition out.
    """
    sgn = 1.0 if i == 2 else -1.0
    c0 = sgn * (d.a2 * np.cos(psi) - d.b2)  # c_y at r = 0
    s = np.sin(psi)
    lo = np.full(np.shape(psi), -np.inf)
    hi = np.full(np.shape(psi), np.inf)
    # -l22 < c0 - r s < l22
    with np.errstate(divide="ignore", invalid="ignore"):
        r_a = (c0 - d.l22) / s  # c0 - r s = l22
        r_b = (c0 + d.l22) / s  # c0 - r s = -l22
    pos, neg = s > 0, s < 0
    lo = np.where(pos, r_a, np.where(neg, r_b, lo))
    hi = np.where(pos, r_b, np.where(neg, r_a, hi))
    flat = ~(pos | neg)
    infeasible = flat & (np.abs(c0) >= d.l22)
    lo = np.where(infeasible, np.inf, lo)
    return lo, hi


def reachable_r(design: AnkleDesign, psi_rad: float, theta_rad: float) -> tuple[float, float]:
    """The open interval of r (units of a1) in which the pose (psi, theta) assembles.

    Intersects eq. 8 for limbs 1 and 3, the rods' reach for limbs 2 and 4 and r > 0.  The
    interval is empty (lo >= hi) where no translation reaches the orientation.
    """
    lo, hi = 0.0, math.inf
    th, ps = np.asarray(float(theta_rad)), np.asarray(float(psi_rad))
    for i in (1, 3):
        a, b = rrr_r_interval(design, th, i)
        lo, hi = max(lo, float(a)), min(hi, float(b))
    for i in (2, 4):
        a, b = pss_r_interval(design, ps, i)
        lo, hi = max(lo, float(a)), min(hi, float(b))
    return lo, hi


def _sampled_extremum(values: np.ndarray, kind: Literal["max", "min"]) -> float:
    """Max or min of a smooth function sampled on a uniform grid (endpoints included).

    An interior extremum is refined by the parabola through it and its two neighbours
    (error of order h^4); an extremum at an end of the interval is exact.
    """
    f = values if kind == "max" else -values
    j = int(np.argmax(f))
    best = float(f[j])
    if 0 < j < f.size - 1:
        fm, f0, fp = float(f[j - 1]), best, float(f[j + 1])
        curv = fp - 2.0 * f0 + fm
        if curv < 0.0:
            best = f0 - (fp - fm) ** 2 / (8.0 * curv)
    return best if kind == "max" else -best


def feasible_r_range(
    design: AnkleDesign,
    *,
    psi_range_rad: tuple[float, float] = PSI_RANGE_RAD,
    theta_range_rad: tuple[float, float] = THETA_RANGE_RAD,
) -> tuple[float, float]:
    """Eq. 9 (corrected, with the rods' reach): the r for which every pose of the box assembles.

    ``max r_0 < r < min r_1`` over theta and limbs 1, 3 (eq. 9), intersected with the reach
    of limbs 2 and 4 over psi.  Limbs 1, 3 depend only on theta and limbs 2, 4 only on psi,
    so the box's r range is the intersection of the two one-dimensional ranges.  Returns
    ``(r_min, r_max)``; ``r_min >= r_max`` means the design cannot cover the box.
    """
    lo, hi = 0.0, math.inf
    theta = np.linspace(*theta_range_rad, _RANGE_SAMPLES)
    psi = np.linspace(*psi_range_rad, _RANGE_SAMPLES)
    for i in (1, 3):
        r0, r1 = rrr_r_interval(design, theta, i)
        lo, hi = max(lo, _sampled_extremum(r0, "max")), min(hi, _sampled_extremum(r1, "min"))
    for i in (2, 4):
        r0, r1 = pss_r_interval(design, psi, i)
        lo, hi = max(lo, _sampled_extremum(r0, "max")), min(hi, _sampled_extremum(r1, "min"))
    return lo, hi


def mid_r(design: AnkleDesign) -> float:
    """The translation at which the task workspace is evaluated: the middle of eq. 9's range.

    Raises:
        InputError: field ``lambdas`` when no r assembles every pose of the task workspace.
    """
    lo, hi = feasible_r_range(design)
    if not lo < hi:
        raise InputError(
            "lambdas", list(design.lambdas),
            "a design whose eq. 9 range of r is not empty",
            f"no translation r assembles all four limbs over psi in [-20, 20] deg and theta "
            f"in [-40, 40] deg (eq. 9 gives r_min = {lo:.4g} >= r_max = {hi:.4g})",
        )
    return 0.5 * (lo + hi)


def _check_pose(r, psi, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    arrays = []
    for name, value in (("r", r), ("psi_rad", psi), ("theta_rad", theta)):
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(name, value, "a finite number", f"{name} must be a number") from None
        if not np.all(np.isfinite(a)):
            bad = a.ravel()[~np.isfinite(a.ravel())][0]
            raise InputError(name, float(bad), "a finite number",
                             f"{name} must be finite, got {format_value(float(bad))}")
        arrays.append(a)
    try:
        return tuple(np.broadcast_arrays(*arrays))  # type: ignore[return-value]
    except ValueError:
        raise InputError("r", None, "r, psi and theta of broadcastable shapes",
                         "r, psi and theta have incompatible shapes") from None


def limb_names(limbs) -> str:
    """``limb 1 (RRR), limb 2 (P-S-S)``: the limbs ``limbs`` (numbers 1..4) and their kinds."""
    return ", ".join(f"limb {i} ({'RRR' if i in (1, 3) else 'P-S-S'})" for i in limbs)


def _raise_unreachable(design: AnkleDesign, g: dict, scalar: bool) -> None:
    """Raise for the first pose of ``g`` that does not assemble: field ``r`` when some
    translation reaches its orientation, else the angle to blame (``theta_rad`` when an RRR
    limb fails, else ``psi_rad``), ``[j]`` the flat index in a batch; ``params``: ``r``,
    ``psi_rad``, ``theta_rad``, ``limbs`` (the failing limbs, 1..4) and ``r_lo``, ``r_hi``
    (the reachable interval of r at that orientation, empty when ``r_lo >= r_hi``)."""
    bad = np.flatnonzero(~g["ok"].ravel())
    j = int(bad[0])
    r = float(g["r"].ravel()[j])
    psi = float(g["psi"].ravel()[j])
    theta = float(g["theta"].ravel()[j])
    suffix = "" if scalar else f"[{j}]"
    which = [i for i in (1, 2, 3, 4) if not bool(g["limbs"][i]["ok"].ravel()[j])]
    limbs = limb_names(which)
    lo, hi = reachable_r(design, psi, theta)
    params = {"r": r, "psi_rad": psi, "theta_rad": theta, "limbs": which, "r_lo": lo, "r_hi": hi}
    where = f"psi = {psi:.6g} rad, theta = {theta:.6g} rad"
    if lo < hi:
        raise InputError(
            "r" + suffix, r, f"{lo:.6g} < r < {hi:.6g} (units of a1) at {where}",
            f"the pose r = {r:g}, {where} is unreachable: {limbs} cannot assemble (eq. 8, eq. 5)",
            params=params,
        )
    blame = "theta_rad" if any(i in (1, 3) for i in which) else "psi_rad"
    raise InputError(
        blame + suffix, theta if blame == "theta_rad" else psi,
        "an orientation some translation r can reach",
        f"no translation reaches {where}: {limbs} cannot assemble (eq. 8, eq. 5)",
        params=params,
    )


def inverse_kinematics(design: AnkleDesign, r, psi_rad, theta_rad) -> AnkleJoints:
    """Eq. 1-7: the actuated joints (alpha1, q2, alpha3, q4) of the pose (r, psi, theta).

    Args:
        r: translation along the P joint, units of a1; scalar or array.
        psi_rad, theta_rad: inversion/eversion and plantar/dorsiflexion; broadcast with r.

    Returns:
        :class:`AnkleJoints` with scalars for scalar input, arrays of the broadcast shape
        otherwise.

    Raises:
        InputError: a non-finite input (``r``, ``psi_rad``, ``theta_rad``), or an
            unreachable pose (the field is ``r`` with the reachable interval at that
            orientation, or ``theta_rad``/``psi_rad`` when no r reaches it; ``[j]`` names
            the flat index in a batch; ``params`` the pose, the failing limbs and the
            interval, radians and units of a1).
    """
    r, psi, theta = _check_pose(r, psi_rad, theta_rad)
    g = mechanism_geometry(design, r, psi, theta)
    scalar = g["r"].ndim == 0
    if not np.all(g["ok"]):
        _raise_unreachable(design, g, scalar)
    L = g["limbs"]
    vals = [L[1]["joint"], L[2]["joint"], L[3]["joint"], L[4]["joint"]]
    if scalar:
        return AnkleJoints(*(float(v) for v in vals))
    frozen = []
    for v in vals:
        a = np.array(v, dtype=float)
        a.setflags(write=False)
        frozen.append(a)
    return AnkleJoints(*frozen)


def forward_kinematics(
    design: AnkleDesign,
    joints: AnkleJoints | Sequence[float],
    *,
    guess: AnklePose | tuple[float, float, float] | None = None,
    tol: float = 1e-9,
) -> AnklePose:
    """The pose whose inverse kinematics gives ``joints``: a numerical solve.

    Four actuators over-determine three degrees of freedom, so the four values must agree;
    the solve is a least-squares fit of eq. 5, 7 from ``guess`` (default: the best point of
    a coarse grid), and the fit's residual must vanish.

    Raises:
        InputError: field ``joints`` for a wrong count or non-finite values, or when no
            pose reproduces the four values within ``tol`` (inconsistent actuators, or an
            unreachable set).
    """
    from scipy.optimize import least_squares

    q = joints.as_array() if isinstance(joints, AnkleJoints) else np.asarray(joints, float)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise InputError("joints", q.tolist() if q.ndim else float(q),
                         "four finite values [alpha1_rad, q2, alpha3_rad, q4]",
                         "joints must be four finite numbers")

    def residual(x: np.ndarray) -> np.ndarray:
        g = mechanism_geometry(design, x[0], x[1], x[2])
        L = g["limbs"]
        return np.array([L[1]["joint"], L[2]["joint"], L[3]["joint"], L[4]["joint"]]) - q

    if guess is None:
        lo, hi = feasible_r_range(design)
        if not lo < hi:
            lo, hi = 0.5 * (design.l21 - design.l11), design.l21 + design.l11
        rs = np.linspace(lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo), 17)
        ps = np.radians(np.linspace(-60.0, 60.0, 13))
        ts = np.radians(np.linspace(-80.0, 80.0, 17))
        R_, P_, T_ = np.meshgrid(rs, ps, ts, indexing="ij")
        g = mechanism_geometry(design, R_, P_, T_)
        L = g["limbs"]
        res = np.stack([L[i]["joint"] for i in (1, 2, 3, 4)], -1) - q
        cost = np.where(g["ok"], np.sum(res**2, -1), np.inf)
        j = np.unravel_index(int(np.argmin(cost)), cost.shape)
        x0 = np.array([R_[j], P_[j], T_[j]])
    elif isinstance(guess, AnklePose):
        x0 = np.array([guess.r, guess.psi_rad, guess.theta_rad], float)
    else:
        x0 = np.asarray(guess, float)
    sol = least_squares(residual, x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    x = sol.x
    g = mechanism_geometry(design, x[0], x[1], x[2])
    err = float(np.linalg.norm(residual(x)))
    if not bool(g["ok"]) or not err <= tol:
        raise InputError(
            "joints", q.tolist(), "four actuator values that one reachable pose produces",
            f"no pose reproduces these four actuator values (least-squares residual "
            f"{err:.3g}); the redundant actuators must agree",
        )
    return AnklePose(float(x[0]), float(x[1]), float(x[2]), err)


# --------------------------------------------------------------------------------------
# Generalized Jacobian (eq. 10-14) and the four cases (Table 1)
# --------------------------------------------------------------------------------------
def _screws(g: dict) -> tuple[dict, dict, list, dict]:
    """Unit wrenches and twists at O' (axes of K): each ``(..., 6)``.

    Returns (actuation wrenches by limb, unit input twists by limb, [three constraint
    wrenches], the point (relative to O') where each actuation force enters its input link).
    """
    rv, v, x = g["rv"], g["v"], g["x"]
    wa, ta, p_in = {}, {}, {}
    zeros = np.zeros_like(rv)
    for i, L in g["limbs"].items():
        wa[i] = np.concatenate([L["w2"], _cross(L["a"], L["w2"])], -1)  # eq. 10-11
        if i in (1, 3):
            # eq. 13 prints +v; alpha (eq. 7) grows from x towards w0, which is a rotation
            # about -v, so the unit twist of a positive alpha-rate is about -v
            s = -v
            ta[i] = np.concatenate([_cross(L["B"] - rv, s), s], -1)
        else:
            ta[i] = np.concatenate([np.broadcast_to(_Z, rv.shape), zeros], -1)
        p_in[i] = L["P"] - rv
    wc = [  # eq. 12
        np.concatenate([x, zeros], -1),
        np.concatenate([v, _cross(-rv, v)], -1),
        np.concatenate([zeros, _cross(x, v)], -1),
    ]
    return wa, ta, wc, p_in




@dataclass(frozen=True)
class GeneralizedJacobian:
    """Eq. 13 at one pose or a batch (leading shape ``...``).

    Attributes:
        W: ``(..., 6, 7)`` unit wrenches as columns: actuation of limbs 1-4, then the three
            constraints of eq. 12.
        A: ``(..., 7, 7)`` diagonal: ``w_a,i^T t_a,i`` for the actuators, then 1, 1, 1.
        input_twists: ``(..., 6, 4)`` unit twists of the actuated joints (per unit rate of
            alpha1, q2, alpha3, q4).
        twist_basis: ``(..., 6, 3)`` platform twist per unit rate of (r, psi, theta):
            ``S = (rdot w0 - r psidot v, psidot x + thetadot v)``.
    """

    W: np.ndarray
    A: np.ndarray
    input_twists: np.ndarray
    twist_basis: np.ndarray

    @property
    def J(self) -> np.ndarray:
        """``(..., 7, 6)``: the generalized Jacobian ``W^T`` (eq. 13)."""
        return np.swapaxes(self.W, -1, -2)

    def case_wrenches(self, case: int) -> np.ndarray:
        """Table 1: ``(..., 6, 6)`` wrench basis ``W_chi = [W_a,chi W_c]`` of case 1..4."""
        if case not in (1, 2, 3, 4):
            raise InputError("case", case, "1, 2, 3 or 4 (Table 1)", f"unknown case {case!r}")
        cols = [i - 1 for i in CASE_LIMBS[case - 1]] + [4, 5, 6]
        return self.W[..., :, cols]

    def velocity_jacobian(self) -> np.ndarray:
        """``(..., 4, 3)``: d(alpha1, q2, alpha3, q4) / d(r, psi, theta) = A_a^-1 W_a^T G."""
        Wa = self.W[..., :, :4]
        Aa = np.diagonal(self.A, axis1=-2, axis2=-1)[..., :4]
        return (np.swapaxes(Wa, -1, -2) @ self.twist_basis) / Aa[..., :, None]


def generalized_jacobian(design: AnkleDesign, r, psi_rad, theta_rad) -> GeneralizedJacobian:
    """Eq. 10-14 at a pose or a batch of poses (raises :class:`InputError` if unreachable)."""
    r, psi, theta = _check_pose(r, psi_rad, theta_rad)
    g = mechanism_geometry(design, r, psi, theta)
    if not np.all(g["ok"]):
        _raise_unreachable(design, g, g["r"].ndim == 0)
    wa, ta, wc, _ = _screws(g)
    W = np.stack([wa[1], wa[2], wa[3], wa[4], *wc], -1)
    Aa = np.stack([_dot(wa[i], ta[i]) for i in (1, 2, 3, 4)], -1)
    diag = np.concatenate([Aa, np.ones(Aa.shape[:-1] + (3,))], -1)
    A = diag[..., :, None] * np.eye(7)
    T_in = np.stack([ta[1], ta[2], ta[3], ta[4]], -1)
    zeros = np.zeros_like(g["rv"])
    G = np.stack([
        np.concatenate([g["w0"], zeros], -1),
        np.concatenate([-g["r"][..., None] * g["v"], g["x"]], -1),
        np.concatenate([zeros, g["v"]], -1),
    ], -1)
    out = []
    for a in (W, A, T_in, G):
        a = np.array(a)
        a.setflags(write=False)
        out.append(a)
    return GeneralizedJacobian(*out)


def mechanism_points(design: AnkleDesign, r, psi_rad, theta_rad) -> dict[str, np.ndarray]:
    """Joint centres for drawing the mechanism, units of a1, base frame K (z up); ``r``
    one lift for every pose, or one per pose.

    Returns ``B`` (4, 3) base joints, ``P`` and ``A`` (N, 4, 3) the middle and platform
    joints of limbs 1..4, ``O`` (N, 3) the platform centre O' and ``axes`` (N, 3, 3) the
    platform's u, v, w (rows); NaN rows where a sample does not assemble.
    """
    ps = np.atleast_1d(np.asarray(psi_rad, dtype=float))
    th = np.atleast_1d(np.asarray(theta_rad, dtype=float))
    with np.errstate(invalid="ignore", divide="ignore"):
        g = mechanism_geometry(
            design, np.broadcast_to(np.asarray(r, dtype=float), ps.shape).copy(), ps, th)
    ok = np.asarray(g["ok"], dtype=bool)
    L = g["limbs"]
    B = np.stack([np.asarray(L[i]["B"])[0] if np.ndim(L[i]["B"]) > 1 else L[i]["B"]
                  for i in (1, 2, 3, 4)], 0)
    P = np.stack([L[i]["P"] for i in (1, 2, 3, 4)], -2)
    A = np.stack([L[i]["A"] for i in (1, 2, 3, 4)], -2)
    w = rotation_matrix(ps, th)[..., :, 2]
    axes = np.stack([g["u"], g["v"], w], -2)
    nan = ~ok
    P[nan], A[nan] = np.nan, np.nan
    O = np.array(g["rv"], dtype=float)
    O[nan] = np.nan
    axes = np.array(axes)
    axes[nan] = np.nan
    return {"B": B, "P": P, "A": A, "O": O, "axes": axes, "ok": ok}
