"""The hip and knee eccentric slider-crank (ESCM) lead-screw mechanisms of seed 000.

Seed 000 (Wang, Hou et al. 2014, "A novel leg orthosis ...") drives the hip and the knee
of the orthosis with a lead screw whose nut is turned by a DC motor through a timing
belt.  This module holds the geometry of both mechanisms: the lever of the screw about
the joint, the screw length (the distance between the two pivots of the screw), its
velocity, the inverse maps screw -> joint, and the force <-> torque conversion.

Units: SI throughout (metres, radians, seconds, newtons, N m).  Every function that
takes joint angles is vectorised: it accepts a scalar or an array of any shape and
returns an array of the same shape (a NumPy scalar for a scalar).

Hip (seed 000 Fig. 2b, eq. 3-6, 37-39), frame of eq. 4: the screw-nut pivot A1 at the
origin, the hip joint C1 at ``(a1, b1)``, the screw pivot B1 on a crank of radius
``r1`` about C1 at the angle ``beta1 + hip`` (``beta1`` is the angle between the thigh
link C1E1 and C1B1)::

    B1 = (a1 + r1 cos(beta1 + q), b1 + r1 sin(beta1 + q))              (eq. 4)
    d1 = (yB1 a1 - xB1 b1) / |A1B1|       (lever: distance C1 -> line A1B1, eq. 6)
    d_LS1 = |A1B1|                                                      (eq. 38)
    d d_LS1 / dq = -d1                                                  (eq. 39)

With ``rho = |A1C1|``, ``alpha = atan2(b1, a1)`` and ``psi = beta1 + q - alpha`` the
same read ``d_LS1^2 = r1^2 + rho^2 + 2 r1 rho cos psi`` and
``d1 = r1 rho sin psi / d_LS1``: the design branch (eq. 7, ``d1 > 0``) is
``0 < psi < pi``, on which the inverse screw -> hip is a single ``arccos``.

Knee (seed 000 Fig. 4b, eq. 19-29, 40-43), frame of Fig. 4b: the hip C1 at the origin,
the thigh C1C2 at 45 deg, the knee C2 at ``l_thigh (cos 45, sin 45)``, B2 on the thigh
``a2`` before the knee, the screw-nut pivot D2 at ``b2`` from B2 at the angle ``beta2``
from B2C1, the screw pivot E2 on the shank at ``c2`` from the knee, and the free end F2
of the screw (length ``l_LS2``) beyond D2 on the line E2D2.  ``d2`` is the signed
distance of F2 from the thigh line (positive below it, eq. 26) and ``d_LS2 = |E2D2|``
(eq. 29).  In the thigh frame (x along C1C2) let ``R = |C2D2|`` and ``gamma`` the
direction of D2 -> C2, ``tan gamma = b2 sin beta2 / (a2 + b2 cos beta2)``; then
``d_LS2^2 = R^2 + c2^2 + 2 c2 R cos(q - gamma)`` and the
lever is ``d d_LS2 / dq = -c2 R sin(q - gamma) / d_LS2``: the design branch is
``gamma - pi < q < gamma``.

Corrections to the seed (the geometry wins; each is also noted where it is used):

* eq. 25 places F2 at ``x_E2 - l_LS2 / sqrt(k2^2 + 1)``, i.e. it assumes D2 lies left
  of E2 (and eq. 24's slope ``k2`` is infinite for a vertical screw).  We use the unit
  vector E2 -> D2, which needs neither; the two agree whenever ``x_D2 < x_E2`` (true
  for both published designs over -130..-10 deg).
* eq. 42 has two sign errors.  Expanding eq. 41 (``R25 = R22 + R23 - R24`` with
  ``R24`` at ``beta2 - 3 pi/4``) gives ``+2 a2 b2 cos beta2`` and
  ``+2 b2 c2 cos(q - beta2)``, not ``-``.  Only the corrected form equals eq. 29 (the
  printed one gives 135.80..191.29 mm instead of the published 31.47..193.45 mm).
* eq. 43, the derivative of the printed eq. 42, inherits its sign: the corrected
  velocity is ``(-a2 c2 sin q - b2 c2 sin(q - beta2)) / d_LS2 * dq/dt``.

Sign of force and torque.  ``force_n`` is the axial force along the screw and
``torque_nm = force_n * lever_m``, the lever being positive on the design branch, so a
positive force drives the joint towards larger angles and the published magnitudes
(1000 N -> 57.7 .. 200 N m at the hip) come out positive.  For the hip that force is a
*pull* (the screw shortens as the hip flexes, ``d d_LS1/dq = -d1``); for the knee it is
a *push* (the screw lengthens as the knee extends, ``d d_LS2/dq = +lever``).  Virtual
work: ``torque * dq = force * (-d d_LS1)`` (hip) and ``= force * d d_LS2`` (knee);
:attr:`HipESCM.screw_sign` / :attr:`KneeESCM.screw_sign` hold that -1 / +1.

Published figures (tests/robot/test_mechanism.py): all reproduce from the published designs
except two last digits of Fig. 5.  Unoptimised d2 minimum: the paper's -73.74 mm is
the 1-deg sample -73.7479 mm *truncated* (rounded it is -73.75; exact -73.7647 mm at
-129.335 deg).  Optimised d_LS2 maximum: 229.9846 mm at -10 deg (an end of the range,
so independent of sampling), i.e. 229.98, not the printed 229.99; an unrounded design
that rounds to (94, 77, 66 deg), e.g. (93.9934, 77.0040, 65.9925 deg), gives 229.99
and every other Fig. 5(b)/6(a) figure, so the paper likely plotted the optimiser's
unrounded output.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ._checks import finite, finite_array, number
from .devices import Device
from .errors import InputError
from .escm import kernels as _k

__all__ = [
    "Extremes",
    "HipESCM",
    "KneeESCM",
    "KneeLimits",
    "hip_lever_m",
    "hip_screw_length_m",
    "knee_points_m",
    "knee_d2_m",
    "knee_screw_length_m",
    "knee_screw_length_eq42_m",
    "knee_lever_m",
    "extremes_on_grid",
]

_SQRT2 = math.sqrt(2.0)
_QUARTER = math.pi / 4.0  # the thigh C1C2 at 45 deg in the frame of seed 000 Fig. 4b
_DEAD_LEVER_M = 1e-9       # |lever| below this is a dead point (force -> torque is singular)


# --------------------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------------------

def _range(lo: Any, hi: Any, field: str) -> tuple[float, float]:
    lo_v, hi_v = finite(f"{field}_min", lo), finite(f"{field}_max", hi)
    if not lo_v <= hi_v:
        raise InputError(f"{field}_min", lo_v, f"<= {field}_max = {hi_v:g}",
                         f"{field}_min = {lo_v:g} must not exceed {field}_max = {hi_v:g}")
    return lo_v, hi_v


def _actuator(device: Device, joint: str) -> Mapping[str, Any]:
    if device.actuator_kind != "escm" or joint not in device.actuators:
        raise InputError("device", device.id, "a device with ESCM lead-screw actuators",
                         f"device {device.id!r} has no ESCM {joint} mechanism")
    return device.actuators[joint]


def _field(spec: Mapping[str, Any], key: str, device: Device, joint: str) -> float:
    where = f"device {device.id}.actuators.{joint}.{key}"
    raw = spec.get(key)
    if isinstance(raw, Mapping):
        raw = raw.get("value")
    if raw is None:
        raise InputError(where, None, "a number", f"{where} is missing")
    return finite(where, raw)


def _wrap_above(angle: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """``angle`` shifted by a multiple of 2 pi into ``[lo, lo + 2 pi)``."""
    return lo + np.mod(angle - lo, 2.0 * math.pi)


@dataclass(frozen=True)
class Extremes:
    """Minimum and maximum of a quantity over a joint range, with where they occur.

    ``min``/``max`` are in the quantity's unit (m for lengths, m/rad for levers);
    ``argmin_rad``/``argmax_rad`` are joint angles in radians.
    """

    min: float
    argmin_rad: float
    max: float
    argmax_rad: float


def _extremes_from_candidates(f: Callable[[np.ndarray], np.ndarray],
                              candidates: np.ndarray) -> Extremes:
    v = np.asarray(f(candidates), dtype=float)
    i, j = int(np.argmin(v)), int(np.argmax(v))
    return Extremes(float(v[i]), float(candidates[i]), float(v[j]), float(candidates[j]))


def extremes_on_grid(
    f: Callable[[np.ndarray], np.ndarray],
    lo: float,
    hi: float,
    *,
    samples: int = 241,
    refine: str = "golden",
    golden_iterations: int = 48,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Minimum and maximum of a smooth 1-D function over ``[lo, hi]``, batched.

    ``f`` maps angles of shape ``(..., k)`` to values of shape ``(..., k)`` (it may
    broadcast design parameters of shape ``(..., 1)``).  The extremes are bracketed on a
    grid of ``samples`` points (both ends included) and refined inside the bracket by
    golden-section search (``refine="golden"``, to about 1e-9 of the grid step) or by one
    parabola through the three samples around the grid extreme (``refine="parabola"``,
    cheap, error O(step^3)), or not at all (``refine="none"``).  The result is never worse
    than the best grid sample.

    Returns ``(vmin, qmin, vmax, qmax)``, each of the batch shape ``(...)``.
    """
    if samples < 3:
        raise InputError("samples", samples, ">= 3", "at least 3 grid samples are needed")
    t = np.linspace(lo, hi, samples)
    v = np.asarray(f(t), dtype=float)
    h = t[1] - t[0]
    out = []
    for sign in (1.0, -1.0):
        sv = sign * v
        i = np.argmin(sv, axis=-1)
        best = np.take_along_axis(sv, i[..., None], axis=-1)[..., 0]
        q_best = t[i]
        if refine == "golden" and h > 0:
            a = t[np.clip(i - 1, 0, samples - 1)][..., None]
            b = t[np.clip(i + 1, 0, samples - 1)][..., None]
            g = (math.sqrt(5.0) - 1.0) / 2.0
            c, d = b - g * (b - a), a + g * (b - a)
            fc, fd = sign * f(c), sign * f(d)
            for _ in range(golden_iterations):
                left = fc < fd                      # the minimum lies in [a, d]
                a, b = np.where(left, a, c), np.where(left, d, b)
                keep, f_keep = np.where(left, c, d), np.where(left, fc, fd)
                p = np.where(left, b - g * (b - a), a + g * (b - a))
                fp = sign * f(p)
                c, fc = np.where(left, p, keep), np.where(left, fp, f_keep)
                d, fd = np.where(left, keep, p), np.where(left, f_keep, fp)
            q_r = ((a + b) / 2.0)[..., 0]
            v_r = sign * np.asarray(f(q_r[..., None]), dtype=float)[..., 0]
            better = v_r < best
            best, q_best = np.where(better, v_r, best), np.where(better, q_r, q_best)
        elif refine == "parabola" and h > 0:
            im = np.clip(i, 1, samples - 2)
            y0 = np.take_along_axis(sv, (im - 1)[..., None], axis=-1)[..., 0]
            y1 = np.take_along_axis(sv, im[..., None], axis=-1)[..., 0]
            y2 = np.take_along_axis(sv, (im + 1)[..., None], axis=-1)[..., 0]
            den = y0 - 2.0 * y1 + y2
            interior = (i == im) & (den > 0)
            off = np.where(interior, 0.5 * (y0 - y2) / np.where(den > 0, den, 1.0), 0.0)
            v_p = y1 - 0.25 * (y0 - y2) * off
            q_p = t[im] + off * h
            better = interior & (v_p < best)
            best, q_best = np.where(better, v_p, best), np.where(better, q_p, q_best)
        elif refine not in ("golden", "parabola", "none"):
            raise InputError("refine", refine, "one of 'golden', 'parabola', 'none'")
        out.append((sign * best, q_best))
    (vmin, qmin), (vmax, qmax) = out
    return vmin, qmin, vmax, qmax


# --------------------------------------------------------------------------------------
# vectorised kernels (broadcast over design parameters and angles; no checks)
# --------------------------------------------------------------------------------------

def hip_screw_length_m(a1_m, b1_m, r1_m, beta1_rad, hip_rad):
    """Hip screw length ``d_LS1 = |A1B1|`` (seed 000 eq. 38), metres. Broadcasts."""
    phi = beta1_rad + hip_rad
    return np.hypot(*_k.hip_pivot(a1_m, b1_m, r1_m, np.cos(phi), np.sin(phi)))


def hip_lever_m(a1_m, b1_m, r1_m, beta1_rad, hip_rad):
    """Hip lever ``d1``: signed distance from the hip C1 to the screw line A1B1, metres.

    Seed 000 eq. 4-6: ``d1 = (yB1 a1 - xB1 b1) / sqrt(xB1^2 + yB1^2)``; positive on the
    design branch (eq. 7).  Equals ``-d d_LS1 / d hip`` (eq. 39).  Broadcasts.
    """
    phi = beta1_rad + hip_rad
    xb, yb = _k.hip_pivot(a1_m, b1_m, r1_m, np.cos(phi), np.sin(phi))
    return _k.hip_lever(a1_m, b1_m, xb, yb, np.hypot(xb, yb))


def knee_points_m(a2_m, b2_m, beta2_rad, c2_m, thigh_m, lead_screw_m, knee_rad):
    """Points C1, B2, C2, D2, E2, F2 of the knee ESCM in the frame of seed 000 Fig. 4b.

    Returns a dict of ``(x, y)`` tuples of arrays (metres), broadcast over the inputs.
    eq. 20-23 as printed; F2 from the unit vector E2 -> D2 (eq. 25 assumes
    ``x_D2 < x_E2`` and a finite slope eq. 24; the geometry needs neither).
    """
    s = thigh_m / _SQRT2
    xb = (thigh_m - a2_m) / _SQRT2                             # eq. 20
    xd = xb + b2_m * np.sin(beta2_rad - _QUARTER)              # eq. 22
    yd = xb - b2_m * np.cos(beta2_rad - _QUARTER)
    xe = s + c2_m * np.cos(knee_rad + _QUARTER)                # eq. 23 (C2 = (s, s), eq. 21)
    ye = s + c2_m * np.sin(knee_rad + _QUARTER)
    ux, uy = xd - xe, yd - ye
    n = np.hypot(ux, uy)
    xf = xe + lead_screw_m * ux / n                            # eq. 25, corrected (see above)
    yf = ye + lead_screw_m * uy / n
    zero = np.zeros_like(np.asarray(xe))
    return {
        "C1": (zero, zero),
        "B2": (xb + zero, xb + zero),
        "C2": (s + zero, s + zero),
        "D2": (xd + zero, yd + zero),
        "E2": (xe, ye),
        "F2": (xf, yf),
    }


def _knee_rel(a2_m, b2_m, beta2_rad, c2_m, knee_rad):
    """E2 -> D2 in the thigh frame (x along C1C2, y to its upper side), its length, E2."""
    dx, dy = _k.knee_nut_pivot(a2_m, b2_m, np.cos(beta2_rad), np.sin(beta2_rad))
    ux, uy, ey = _k.knee_screw_vector(dx, dy, c2_m, np.cos(knee_rad), np.sin(knee_rad))
    return ux, uy, np.hypot(ux, uy), ey


def knee_screw_length_m(a2_m, b2_m, beta2_rad, c2_m, knee_rad):
    """Knee screw length ``d_LS2 = |E2D2|`` (seed 000 eq. 29 with eq. 20-23), metres."""
    return _knee_rel(a2_m, b2_m, beta2_rad, c2_m, knee_rad)[2]


def knee_screw_length_eq42_m(a2_m, b2_m, beta2_rad, c2_m, knee_rad):
    """``d_LS2`` from the closed form of seed 000 eq. 42, with its sign errors corrected.

    eq. 41 expands to ``a2^2 + b2^2 + c2^2 + 2 a2 c2 cos q + 2 a2 b2 cos beta2
    + 2 b2 c2 cos(q - beta2)``; eq. 42 prints ``-`` before the last two terms.
    """
    return _k.knee_screw_eq42(a2_m, b2_m, c2_m, np.cos(knee_rad), np.cos(beta2_rad),
                              np.cos(knee_rad - beta2_rad))


def knee_lever_m(a2_m, b2_m, beta2_rad, c2_m, knee_rad):
    """Knee lever ``d d_LS2 / d knee`` (m/rad = moment arm of the screw about the knee).

    Corrected eq. 43: ``(-a2 c2 sin q - b2 c2 sin(q - beta2)) / d_LS2`` (the printed
    ``+ b2 c2 sin(q - beta2)`` follows the sign error of eq. 42).  Positive on the design
    branch: pushing the screw extends the knee.
    """
    return _k.knee_lever(a2_m, b2_m, c2_m, np.sin(knee_rad), np.sin(knee_rad - beta2_rad),
                         knee_screw_length_m(a2_m, b2_m, beta2_rad, c2_m, knee_rad))


def knee_d2_m(a2_m, b2_m, beta2_rad, c2_m, lead_screw_m, knee_rad):
    """``d2``: signed distance of the screw end F2 from the thigh line, metres.

    Positive below the thigh (seed 000 eq. 26: ``(x_F2 - y_F2) / sqrt 2``).  Computed in
    the thigh frame, where it is ``-(y_E2 + l_LS2 * u_y)``, ``u`` the unit vector
    E2 -> D2; it does not depend on the thigh length.  Broadcasts.
    """
    ux, uy, n, ey = _knee_rel(a2_m, b2_m, beta2_rad, c2_m, knee_rad)
    return _k.knee_d2(uy, ey, lead_screw_m, n)


# --------------------------------------------------------------------------------------
# what the hip and the knee share
# --------------------------------------------------------------------------------------

class _ESCM:
    """The statics, dead points and ranges the hip and knee ESCM share, over the
    subclass's :meth:`lever_m` and :meth:`lever_range_m`; the messages name its joint."""

    _joint: ClassVar[str]           # "hip" / "knee": the joint in fields and messages
    _lever_name: ClassVar[str]      # the lever in messages
    _lever_symbol: ClassVar[str]    # its symbol in messages
    _drivable_rule: ClassVar[str]   # what require_drivable allows

    def transmission_ratio(self, q_rad: Any, belt_ratio: float, lead_m: float) -> np.ndarray:
        """Joint torque over motor torque, ``2 pi r_belt lever / e`` (seed 000 eq. 2);
        shape of ``q_rad``.  ``belt_ratio`` = ``r_belt`` (nut wheel over motor wheel),
        ``lead_m`` = the screw lead ``e`` in metres."""
        br = number("belt_ratio", belt_ratio, lo=0.0, lo_open=True)
        e = number("lead_m", lead_m, lo=0.0, lo_open=True)
        return 2.0 * math.pi * br * self.lever_m(q_rad) / e

    def torque_nm(self, q_rad: Any, force_n: Any) -> np.ndarray:
        """Joint torque of an axial screw force, ``tau = F * lever``, N m; broadcast of the
        inputs.  A positive force drives the joint towards larger angles: a pull at the
        hip, a push at the knee (:attr:`screw_sign`)."""
        return finite_array("force_n", force_n) * self.lever_m(q_rad)

    def _drivable_lever(self, q_rad: Any) -> np.ndarray:
        lever = self.lever_m(q_rad)
        dead = np.abs(lever) < _DEAD_LEVER_M
        if np.any(dead):
            j = self._joint
            q = np.broadcast_to(finite_array(f"{j}_rad", q_rad), lever.shape)[dead].ravel()[0]
            raise InputError(f"{j}_rad", float(q), f"angles where {self._lever_name} is not zero",
                             f"{j} {math.degrees(q):g} deg is a dead point of the {j} ESCM "
                             f"(the screw passes through the {j} axis)")
        return lever

    def torque_range_nm(self, min_rad: float, max_rad: float, force_n: float) -> Extremes:
        """Extremes of the torque of a constant screw force over the joint range, N m."""
        f = finite("force_n", force_n)
        e = self.lever_range_m(min_rad, max_rad)
        if f >= 0:
            return Extremes(f * e.min, e.argmin_rad, f * e.max, e.argmax_rad)
        return Extremes(f * e.max, e.argmax_rad, f * e.min, e.argmin_rad)

    def require_drivable(self, min_rad: float, max_rad: float) -> None:
        """Check that the lever stays positive over the joint range (no dead point; at the
        hip seed 000 eq. 7, ``d1 > 0``).

        Raises:
            InputError: naming the worst angle and its lever.
        """
        e = self.lever_range_m(min_rad, max_rad)
        if not e.min > _DEAD_LEVER_M:
            j = self._joint
            raise InputError(
                f"{j}_rad", e.argmin_rad, self._drivable_rule,
                f"the {j} ESCM has a dead point or crosses it: {self._lever_symbol} = "
                f"{e.min * 1e3:.4g} mm at {j} {math.degrees(e.argmin_rad):.4g} deg")


def _grid_extremes(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float,
                   samples: int) -> Extremes:
    """:func:`extremes_on_grid` of ``f`` over ``[lo, hi]`` as :class:`Extremes`."""
    vmin, qmin, vmax, qmax = extremes_on_grid(f, lo, hi, samples=samples)
    return Extremes(float(vmin), float(qmin), float(vmax), float(qmax))


# --------------------------------------------------------------------------------------
# hip
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class HipESCM(_ESCM):
    """The hip ESCM of seed 000 (Fig. 2b).  SI: metres, radians.

    Attributes:
        a1_m, b1_m: horizontal and vertical offset of the hip joint C1 from the screw-nut
            pivot A1 (eq. 4).
        r1_m: crank radius |B1C1|.
        beta1_rad: angle between the thigh link C1E1 and C1B1.
        bdc_angle_rad: angle B1D1-D1C1 (110 deg in the seed); with ``r1`` and ``beta1``
            it fixes the links B1D1 and D1C1 (:attr:`link_bd_m`, :attr:`link_dc_m`), so
            ``bdc_angle_rad <= beta1_rad <= pi`` is required.  It does not enter the
            kinematics of the screw.

    Raises:
        InputError: a non-finite or non-positive length, A1 on C1, or ``beta1`` outside
            ``[bdc_angle, 180 deg]`` (no triangle B1D1C1).
    """

    a1_m: float
    b1_m: float
    r1_m: float
    beta1_rad: float
    bdc_angle_rad: float = math.radians(110.0)

    #: ``d d_LS1 / dq = screw_sign * lever``: a positive force is a pull.
    screw_sign: ClassVar[int] = -1
    _joint = "hip"
    _lever_name = "the lever d1"
    _lever_symbol = "d1"
    _drivable_rule = "a range with d1 > 0 throughout (seed 000 eq. 7)"

    def __post_init__(self) -> None:
        a = finite("a1_m", self.a1_m)
        b = finite("b1_m", self.b1_m)
        r = number("r1_m", self.r1_m, lo=0.0, lo_open=True)
        bdc = finite("bdc_angle_rad", self.bdc_angle_rad)
        beta = finite("beta1_rad", self.beta1_rad)
        if not 0 < bdc < math.pi:
            raise InputError("bdc_angle_rad", bdc, "0..pi rad (0..180 deg)",
                             "the angle B1D1-D1C1 must lie strictly between 0 and 180 deg")
        if not bdc <= beta <= math.pi:
            raise InputError(
                "beta1_rad", beta, f"{bdc:.6g}..{math.pi:.6g} rad "
                f"({math.degrees(bdc):g}..180 deg)",
                f"beta1 = {math.degrees(beta):g} deg leaves no triangle B1D1C1 with the "
                f"angle B1D1-D1C1 = {math.degrees(bdc):g} deg")
        if math.hypot(a, b) == 0:
            raise InputError("a1_m", a, "a1, b1 not both zero",
                             "the screw-nut pivot A1 coincides with the hip C1")
        for name, v in (("a1_m", a), ("b1_m", b), ("r1_m", r), ("beta1_rad", beta),
                        ("bdc_angle_rad", bdc)):
            object.__setattr__(self, name, v)

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_device(cls, device: Device) -> HipESCM:
        """The hip ESCM of a device file (``actuators.hip``: mm and deg fields)."""
        spec = _actuator(device, "hip")
        f = lambda k: _field(spec, k, device, "hip")  # noqa: E731
        kw = {}
        if "bdc_angle_deg" in spec:
            kw["bdc_angle_rad"] = math.radians(f("bdc_angle_deg"))
        return cls(f("a1_mm") * 1e-3, f("b1_mm") * 1e-3, f("r1_mm") * 1e-3,
                   math.radians(f("beta1_deg")), **kw)

    @classmethod
    def from_mm_deg(cls, *, a1_mm: float, b1_mm: float, r1_mm: float, beta1_deg: float,
                    bdc_angle_deg: float = 110.0) -> HipESCM:
        """Build from the REST units (mm, deg); errors name the mm/deg fields.

        Raises:
            InputError: as the constructor, with ``r1_mm``, ``beta1_deg`` ... as field.
        """
        a, b = finite("a1_mm", a1_mm), finite("b1_mm", b1_mm)
        r = number("r1_mm", r1_mm, lo=0.0, lo_open=True)
        beta, bdc = finite("beta1_deg", beta1_deg), finite("bdc_angle_deg", bdc_angle_deg)
        if not 0 < bdc < 180:
            raise InputError("bdc_angle_deg", bdc, "0..180 deg (exclusive)",
                             "the angle B1D1-D1C1 must lie strictly between 0 and 180 deg")
        if not bdc <= beta <= 180:
            raise InputError("beta1_deg", beta, f"{bdc:g}..180 deg",
                             f"beta1 = {beta:g} deg leaves no triangle B1D1C1 with the angle "
                             f"B1D1-D1C1 = {bdc:g} deg")
        if a == 0 and b == 0:
            raise InputError("a1_mm", a, "a1, b1 not both zero",
                             "the screw-nut pivot A1 coincides with the hip C1")
        return cls(a * 1e-3, b * 1e-3, r * 1e-3, min(math.radians(beta), math.pi),
                   math.radians(bdc))

    def to_mm_deg(self) -> dict[str, float]:
        """``{a1_mm, b1_mm, r1_mm, beta1_deg, bdc_angle_deg}``."""
        return {"a1_mm": self.a1_m * 1e3, "b1_mm": self.b1_m * 1e3, "r1_mm": self.r1_m * 1e3,
                "beta1_deg": math.degrees(self.beta1_rad),
                "bdc_angle_deg": math.degrees(self.bdc_angle_rad)}

    # -- derived constants -------------------------------------------------------------
    @property
    def rho_m(self) -> float:
        """|A1C1|, metres."""
        return math.hypot(self.a1_m, self.b1_m)

    @property
    def alpha_rad(self) -> float:
        """Direction of A1 -> C1, radians."""
        return math.atan2(self.b1_m, self.a1_m)

    @property
    def link_bd_m(self) -> float:
        """Length of link B1D1 (law of sines in B1D1C1; angle at C1 is pi - beta1)."""
        return self.r1_m * math.sin(math.pi - self.beta1_rad) / math.sin(self.bdc_angle_rad)

    @property
    def link_dc_m(self) -> float:
        """Length of link D1C1 (angle at B1 is beta1 - bdc_angle)."""
        return self.r1_m * math.sin(self.beta1_rad - self.bdc_angle_rad) \
            / math.sin(self.bdc_angle_rad)

    def _psi(self, hip: np.ndarray) -> np.ndarray:
        return self.beta1_rad + hip - self.alpha_rad

    # -- kinematics -------------------------------------------------------------------
    def from_trig(self, cos_q: np.ndarray, sin_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(screw_length_m, lever_m)`` from the cosine and sine of the hip angle.

        The same eq. 4-6 and 38 as :meth:`screw_length_m` and :meth:`lever_m`, with
        ``cos/sin(beta1 + q)`` by the sum formulas, so a caller that already has the
        angle's trigonometry (the validator) pays no transcendental function here.
        """
        cb, sb = math.cos(self.beta1_rad), math.sin(self.beta1_rad)
        a, b = self.a1_m, self.b1_m
        xb, yb = _k.hip_pivot(a, b, self.r1_m, *_k.cos_sin_sum(cb, sb, cos_q, sin_q))
        length = np.sqrt(xb * xb + yb * yb)
        return length, _k.hip_lever(a, b, xb, yb, length)

    def lever_m(self, hip_rad: Any) -> np.ndarray:
        """Lever ``d1`` (eq. 4-6), metres; shape of ``hip_rad``.  Positive on the design
        branch; zero at a dead point."""
        q = finite_array("hip_rad", hip_rad)
        return hip_lever_m(self.a1_m, self.b1_m, self.r1_m, self.beta1_rad, q)

    def screw_length_m(self, hip_rad: Any) -> np.ndarray:
        """Screw length ``d_LS1 = |A1B1|`` (eq. 38), metres; shape of ``hip_rad``."""
        q = finite_array("hip_rad", hip_rad)
        return hip_screw_length_m(self.a1_m, self.b1_m, self.r1_m, self.beta1_rad, q)

    def screw_jacobian_m_per_rad(self, hip_rad: Any) -> np.ndarray:
        """``d d_LS1 / d hip`` (eq. 39 divided by the hip rate) = ``-d1``, m/rad."""
        return -self.lever_m(hip_rad)

    def screw_velocity_m_s(self, hip_rad: Any, hip_rate_rad_s: Any) -> np.ndarray:
        """Screw velocity ``v_LS1`` (eq. 39), m/s; broadcast of the two inputs.

        eq. 39 ``(-2 r1 a1 sin(q + beta1) + 2 r1 b1 cos(q + beta1)) / (2 d_LS1) * dq/dt``
        is right as printed and equals ``-d1 * dq/dt``.
        """
        rate = finite_array("hip_rate_rad_s", hip_rate_rad_s)
        return self.screw_jacobian_m_per_rad(hip_rad) * rate

    def hip_rate_rad_s(self, hip_rad: Any, screw_velocity_m_s: Any) -> np.ndarray:
        """Hip rate from the screw velocity (inverse of eq. 39), rad/s.

        Raises:
            InputError: at a dead point (``d1 = 0``).
        """
        lever = self._drivable_lever(hip_rad)
        return -finite_array("screw_velocity_m_s", screw_velocity_m_s) / lever

    def hip_from_screw(self, screw_m: Any) -> np.ndarray:
        """Hip angle for a screw length (inverse of eq. 38), radians; shape of ``screw_m``.

        Closed form on the design branch ``d1 > 0``:
        ``q = alpha - beta1 + arccos((L^2 - r1^2 - rho^2) / (2 r1 rho))``, which lies in
        ``(alpha - beta1, alpha - beta1 + pi)``.

        Raises:
            InputError: a length outside ``[|r1 - rho|, r1 + rho]`` (unreachable).
        """
        L = finite_array("screw_m", screw_m)
        r, rho = self.r1_m, self.rho_m
        lo, hi = abs(r - rho), r + rho
        tol = 1e-12 * hi
        if np.any((L < lo - tol) | (L > hi + tol)):
            bad = L[(L < lo - tol) | (L > hi + tol)].ravel()[0]
            raise InputError("screw_m", float(bad), f"{lo:.6g}..{hi:.6g} m",
                             "the hip screw cannot reach that length")
        c = np.clip((L * L - r * r - rho * rho) / (2 * r * rho), -1.0, 1.0)
        return self.alpha_rad - self.beta1_rad + np.arccos(c)

    # -- statics -----------------------------------------------------------------------
    def force_n(self, hip_rad: Any, torque_nm: Any) -> np.ndarray:
        """Axial screw force for a hip torque, ``F = tau / d1``, N (sign as
        :meth:`torque_nm`).

        Raises:
            InputError: at a dead point (``|d1| < 1 nm``), where no force makes a torque.
        """
        lever = self._drivable_lever(hip_rad)
        return finite_array("torque_nm", torque_nm) / lever

    # -- ranges ------------------------------------------------------------------------
    def lever_range_m(self, hip_min_rad: float, hip_max_rad: float) -> Extremes:
        """Exact extremes of ``d1`` over ``[hip_min, hip_max]``, metres.

        ``d1(psi) = r1 rho sin psi / sqrt(r1^2 + rho^2 + 2 r1 rho cos psi)`` is odd and
        2 pi-periodic with one maximum on ``(0, pi)`` where
        ``cos psi* = -k + sqrt(k^2 - 1)``, ``k = (r1^2 + rho^2) / (2 r1 rho)``; the
        extremes are among the ends and ``+-psi*`` (mod 2 pi) inside the range.
        """
        lo, hi = _range(hip_min_rad, hip_max_rad, "hip_rad")
        r, rho = self.r1_m, self.rho_m
        k = (r * r + rho * rho) / (2 * r * rho)
        # -k + sqrt(k^2 - 1) written as -1 / (k + sqrt(k^2 - 1)): no cancellation, and
        # no overflow to inf - inf for a vanishing crank
        root = math.sqrt(max(k * k - 1.0, 0.0)) if k < 1e150 else k
        psi_star = math.acos(min(1.0, max(-1.0, -1.0 / (k + root))))
        return _extremes_from_candidates(
            self.lever_m, _critical_in(lo, hi, [psi_star - self._psi(0.0),
                                                -psi_star - self._psi(0.0)]))

    def screw_range_m(self, hip_min_rad: float, hip_max_rad: float) -> Extremes:
        """Exact extremes of ``d_LS1`` over the range (critical at ``psi = 0, pi``), m."""
        lo, hi = _range(hip_min_rad, hip_max_rad, "hip_rad")
        p0 = self._psi(0.0)
        return _extremes_from_candidates(self.screw_length_m,
                                         _critical_in(lo, hi, [-p0, math.pi - p0]))

    def points_m(self, hip_rad: Any) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Points A1, B1, C1, D1 in the frame of eq. 4 (A1 at the origin), metres.

        D1 lies on the thigh line through C1, behind C1 (links D1C1 and C1E1 collinear).
        """
        q = finite_array("hip_rad", hip_rad)
        phi = self.beta1_rad + q
        xb, yb = _k.hip_pivot(self.a1_m, self.b1_m, self.r1_m, np.cos(phi), np.sin(phi))
        xd = self.a1_m - self.link_dc_m * np.cos(q)
        yd = self.b1_m - self.link_dc_m * np.sin(q)
        z = np.zeros_like(q)
        return {"A1": (z, z), "B1": (xb, yb), "C1": (z + self.a1_m, z + self.b1_m),
                "D1": (xd, yd)}


def _critical_in(lo: float, hi: float, offsets: list[float]) -> np.ndarray:
    """The ends of ``[lo, hi]`` plus every ``offset + 2 pi k`` inside it."""
    pts = [lo, hi]
    two_pi = 2.0 * math.pi
    for off in offsets:
        c = float(_wrap_above(np.asarray(off), np.asarray(lo)))
        while c <= hi:
            pts.append(c)
            c += two_pi
    return np.asarray(pts)


# --------------------------------------------------------------------------------------
# knee
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class KneeLimits:
    """Size limits of the knee ESCM (seed 000 eq. 27-28), metres.

    ``d2_min_m <= d2 <= d2_max_m`` (eq. 27: 15..80 mm) and
    ``screw_min_m <= d_LS2 <= screw_max_m`` (eq. 28: 60 .. l_LS2 - 40 = 230 mm).
    """

    d2_min_m: float = 0.015
    d2_max_m: float = 0.080
    screw_min_m: float = 0.060
    screw_max_m: float = 0.230

    def __post_init__(self) -> None:
        for name in ("d2_min_m", "d2_max_m", "screw_min_m", "screw_max_m"):
            object.__setattr__(self, name, finite(name, getattr(self, name)))
        if not self.d2_min_m < self.d2_max_m:
            raise InputError("d2_min_m", self.d2_min_m, f"< d2_max_m = {self.d2_max_m:g}")
        if not 0 <= self.screw_min_m < self.screw_max_m:
            raise InputError("screw_min_m", self.screw_min_m,
                             f"0 <= screw_min_m < screw_max_m = {self.screw_max_m:g}")

    @classmethod
    def from_device(cls, device: Device) -> KneeLimits:
        """The limits of a device file (``actuators.knee``: ``d2_min_mm``, ``d2_max_mm``,
        ``screw_min_mm``, ``screw_max_mm``); a missing one keeps the seed's value."""
        spec = _actuator(device, "knee")
        kw = {}
        for key in ("d2_min", "d2_max", "screw_min", "screw_max"):
            if f"{key}_mm" in spec:
                kw[f"{key}_m"] = _field(spec, f"{key}_mm", device, "knee") * 1e-3
        return cls(**kw)

    def to_mm(self) -> dict[str, float]:
        return {"d2_min_mm": self.d2_min_m * 1e3, "d2_max_mm": self.d2_max_m * 1e3,
                "screw_min_mm": self.screw_min_m * 1e3, "screw_max_mm": self.screw_max_m * 1e3}

    def margins_m(self, knee: KneeESCM, knee_min_rad: float,
                  knee_max_rad: float) -> dict[str, float]:
        """Margins of eq. 27-28 over the knee range, metres (>= 0 means met).

        Keys: ``d2_min`` (min d2 - limit), ``d2_max`` (limit - max d2), ``screw_min``,
        ``screw_max``.
        """
        d2 = knee.d2_range_m(knee_min_rad, knee_max_rad)
        ls = knee.screw_range_m(knee_min_rad, knee_max_rad)
        return {"d2_min": d2.min - self.d2_min_m, "d2_max": self.d2_max_m - d2.max,
                "screw_min": ls.min - self.screw_min_m, "screw_max": self.screw_max_m - ls.max}


@dataclass(frozen=True)
class KneeESCM(_ESCM):
    """The knee ESCM of seed 000 (Fig. 4b).  SI: metres, radians.

    Attributes:
        a2_m: |B2C2|, the screw-nut bracket's foot on the thigh before the knee.
        b2_m: |B2D2|, the bracket to the screw-nut pivot D2.
        beta2_rad: angle between B2D2 and the thigh C1C2.
        c2_m: |C2E2|, the screw pivot on the shank (eq. 19: 100 mm).
        thigh_m: |C1C2| (eq. 19: 400 mm); only places the points, ``d2`` and ``d_LS2``
            do not depend on it.
        lead_screw_m: length ``l_LS2`` of lead screw 2, the sliding bar E2F2 (eq. 19:
            270 mm).  (The seed calls it "the length of lead screw 2"; the method
            :meth:`screw_length_m` is the working length ``d_LS2 = |E2D2|``.)

    Raises:
        InputError: a non-finite or non-positive length, ``a2 >= thigh`` (B2 off the
            thigh) or D2 on the knee axis.
    """

    a2_m: float
    b2_m: float
    beta2_rad: float
    c2_m: float = 0.1
    thigh_m: float = 0.4
    lead_screw_m: float = 0.27

    #: ``d d_LS2 / dq = screw_sign * lever``: a positive force is a push.
    screw_sign: ClassVar[int] = 1
    _joint = "knee"
    _lever_name = "the knee lever"
    _lever_symbol = "lever"
    _drivable_rule = "a range with a positive knee lever throughout"

    def __post_init__(self) -> None:
        for name in ("a2_m", "b2_m", "c2_m", "thigh_m", "lead_screw_m"):
            object.__setattr__(self, name, number(name, getattr(self, name), lo=0.0, lo_open=True))
        object.__setattr__(self, "beta2_rad", finite("beta2_rad", self.beta2_rad))
        if not self.a2_m < self.thigh_m:
            raise InputError("a2_m", self.a2_m, f"0..{self.thigh_m:g} m (the thigh)",
                             "B2 must lie on the thigh: a2 must be shorter than the thigh")
        if self.rho_m == 0:
            raise InputError("b2_m", self.b2_m, "a design with D2 off the knee axis",
                             "the screw-nut pivot D2 coincides with the knee C2")

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_device(cls, device: Device) -> KneeESCM:
        """The knee ESCM of a device file (``actuators.knee``: mm and deg fields;
        ``c2_mm``, ``thigh_mm`` and ``screw_length_mm`` default to the seed's values)."""
        spec = _actuator(device, "knee")
        f = lambda k: _field(spec, k, device, "knee")  # noqa: E731
        kw = {}
        for key, arg in (("c2_mm", "c2_m"), ("thigh_mm", "thigh_m"),
                         ("screw_length_mm", "lead_screw_m")):
            if key in spec:
                kw[arg] = f(key) * 1e-3
        return cls(f("a2_mm") * 1e-3, f("b2_mm") * 1e-3, math.radians(f("beta2_deg")), **kw)

    @classmethod
    def from_mm_deg(cls, *, a2_mm: float, b2_mm: float, beta2_deg: float, c2_mm: float = 100.0,
                    thigh_mm: float = 400.0, screw_length_mm: float = 270.0) -> KneeESCM:
        """Build from the REST units (mm, deg); ``screw_length_mm`` is ``l_LS2``.

        Raises:
            InputError: as the constructor, with ``a2_mm``, ``thigh_mm`` ... as field.
        """
        v = {k: number(k, x, lo=0.0, lo_open=True) for k, x in (
            ("a2_mm", a2_mm), ("b2_mm", b2_mm), ("c2_mm", c2_mm), ("thigh_mm", thigh_mm),
            ("screw_length_mm", screw_length_mm))}
        beta = finite("beta2_deg", beta2_deg)
        if not v["a2_mm"] < v["thigh_mm"]:
            raise InputError("a2_mm", v["a2_mm"], f"0..{v['thigh_mm']:g} mm (the thigh)",
                             "B2 must lie on the thigh: a2 must be shorter than the thigh")
        br = math.radians(beta)
        if math.hypot(v["a2_mm"] + v["b2_mm"] * math.cos(br), v["b2_mm"] * math.sin(br)) == 0:
            raise InputError("b2_mm", v["b2_mm"], "a design with D2 off the knee axis",
                             "the screw-nut pivot D2 coincides with the knee C2")
        return cls(v["a2_mm"] * 1e-3, v["b2_mm"] * 1e-3, br, v["c2_mm"] * 1e-3,
                   v["thigh_mm"] * 1e-3, v["screw_length_mm"] * 1e-3)

    def to_mm_deg(self) -> dict[str, float]:
        """``{a2_mm, b2_mm, beta2_deg, c2_mm, thigh_mm, screw_length_mm}``."""
        return {"a2_mm": self.a2_m * 1e3, "b2_mm": self.b2_m * 1e3,
                "beta2_deg": math.degrees(self.beta2_rad), "c2_mm": self.c2_m * 1e3,
                "thigh_mm": self.thigh_m * 1e3, "screw_length_mm": self.lead_screw_m * 1e3}

    # -- derived constants -------------------------------------------------------------
    @property
    def rho_m(self) -> float:
        """``R = |C2D2| = sqrt(a2^2 + b2^2 + 2 a2 b2 cos beta2)``, metres."""
        return math.hypot(*self._nut())

    @property
    def gamma_rad(self) -> float:
        """The knee angle at which E2 points straight away from D2 (``d_LS2`` maximal):
        ``d_LS2^2 = R^2 + c2^2 + 2 c2 R cos(q - gamma)``."""
        dx, dy = self._nut()
        return math.atan2(-dy, -dx)

    def _nut(self) -> tuple[float, float]:
        """D2 - C2 in the thigh frame (:func:`robot.escm.kernels.knee_nut_pivot`)."""
        return _k.knee_nut_pivot(self.a2_m, self.b2_m, math.cos(self.beta2_rad),
                                 math.sin(self.beta2_rad))

    def from_trig(self, cos_q: np.ndarray, sin_q: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(screw_length_m, lever_m, d2_m)`` from the cosine and sine of the knee angle
        (eq. 20-29 and corrected eq. 43 as :meth:`screw_length_m`, :meth:`lever_m` and
        :meth:`d2_m`, with no transcendental function)."""
        a2, b2, c2 = self.a2_m, self.b2_m, self.c2_m
        cb, sb = math.cos(self.beta2_rad), math.sin(self.beta2_rad)
        ux, uy, ey = _k.knee_screw_vector(*_k.knee_nut_pivot(a2, b2, cb, sb), c2, cos_q, sin_q)
        n = np.sqrt(ux * ux + uy * uy)
        lever = _k.knee_lever(a2, b2, c2, sin_q, _k.sin_diff(cos_q, sin_q, cb, sb), n)
        return n, lever, _k.knee_d2(uy, ey, self.lead_screw_m, n)

    def _args(self) -> tuple[float, float, float, float]:
        return self.a2_m, self.b2_m, self.beta2_rad, self.c2_m

    # -- kinematics -------------------------------------------------------------------
    def d2_m(self, knee_rad: Any) -> np.ndarray:
        """``d2`` (eq. 20-26, eq. 25 corrected): distance of F2 below the thigh, metres;
        shape of ``knee_rad``."""
        q = finite_array("knee_rad", knee_rad)
        return knee_d2_m(*self._args(), self.lead_screw_m, q)

    def screw_length_m(self, knee_rad: Any) -> np.ndarray:
        """Screw working length ``d_LS2 = |E2D2|`` (eq. 29), metres; shape of
        ``knee_rad``.  Equals the corrected eq. 42."""
        q = finite_array("knee_rad", knee_rad)
        return knee_screw_length_m(*self._args(), q)

    def lever_m(self, knee_rad: Any) -> np.ndarray:
        """Moment arm of the screw about the knee, ``d d_LS2 / dq`` (corrected eq. 43),
        metres (= m/rad); positive on the design branch, zero at a dead point."""
        q = finite_array("knee_rad", knee_rad)
        return knee_lever_m(*self._args(), q)

    def screw_jacobian_m_per_rad(self, knee_rad: Any) -> np.ndarray:
        """``d d_LS2 / d knee`` = :meth:`lever_m`, m/rad."""
        return self.lever_m(knee_rad)

    def screw_velocity_m_s(self, knee_rad: Any, knee_rate_rad_s: Any) -> np.ndarray:
        """Screw velocity ``v_LS2`` (corrected eq. 43), m/s; broadcast of the inputs."""
        return self.lever_m(knee_rad) * finite_array("knee_rate_rad_s", knee_rate_rad_s)

    def knee_rate_rad_s(self, knee_rad: Any, screw_velocity_m_s: Any) -> np.ndarray:
        """Knee rate from the screw velocity (inverse of eq. 43), rad/s.

        Raises:
            InputError: at a dead point.
        """
        return finite_array("screw_velocity_m_s", screw_velocity_m_s) / self._drivable_lever(knee_rad)

    def knee_from_screw(self, screw_m: Any) -> np.ndarray:
        """Knee angle for a screw working length (inverse of eq. 29/42), radians.

        Closed form on the design branch (lever > 0):
        ``q = gamma - arccos((L^2 - R^2 - c2^2) / (2 c2 R))`` in ``(gamma - pi, gamma)``.

        Raises:
            InputError: a length outside ``[|R - c2|, R + c2]``.
        """
        L = finite_array("screw_m", screw_m)
        R, c = self.rho_m, self.c2_m
        lo, hi = abs(R - c), R + c
        tol = 1e-12 * hi
        out = (L < lo - tol) | (L > hi + tol)
        if np.any(out):
            raise InputError("screw_m", float(L[out].ravel()[0]), f"{lo:.6g}..{hi:.6g} m",
                             "the knee screw cannot reach that length")
        cos = np.clip((L * L - R * R - c * c) / (2 * c * R), -1.0, 1.0)
        return self.gamma_rad - np.arccos(cos)

    # -- statics -----------------------------------------------------------------------
    def force_n(self, knee_rad: Any, torque_nm: Any) -> np.ndarray:
        """Axial screw force for a knee torque, ``F = tau / lever``, N.

        Raises:
            InputError: at a dead point.
        """
        return finite_array("torque_nm", torque_nm) / self._drivable_lever(knee_rad)

    # -- ranges ------------------------------------------------------------------------
    def screw_range_m(self, knee_min_rad: float, knee_max_rad: float) -> Extremes:
        """Exact extremes of ``d_LS2`` over the range (critical at ``gamma + k pi``), m."""
        lo, hi = _range(knee_min_rad, knee_max_rad, "knee_rad")
        g = self.gamma_rad
        return _extremes_from_candidates(self.screw_length_m,
                                         _critical_in(lo, hi, [g, g + math.pi]))

    def d2_range_m(self, knee_min_rad: float, knee_max_rad: float, *,
                   samples: int = 241) -> Extremes:
        """Extremes of ``d2`` over the range, metres: a grid of ``samples`` points
        refined by golden-section search (to ~1e-9 of the grid step)."""
        lo, hi = _range(knee_min_rad, knee_max_rad, "knee_rad")
        return _grid_extremes(lambda q: knee_d2_m(*self._args(), self.lead_screw_m, q), lo, hi,
                              samples)

    def lever_range_m(self, knee_min_rad: float, knee_max_rad: float, *,
                      samples: int = 241) -> Extremes:
        """Extremes of the knee lever over the range, metres (grid + golden section)."""
        lo, hi = _range(knee_min_rad, knee_max_rad, "knee_rad")
        return _grid_extremes(lambda q: knee_lever_m(*self._args(), q), lo, hi, samples)

    def points_m(self, knee_rad: Any) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Points C1, B2, C2, D2, E2, F2 in the frame of seed 000 Fig. 4b, metres."""
        q = finite_array("knee_rad", knee_rad)
        return knee_points_m(*self._args(), self.thigh_m, self.lead_screw_m, q)
