"""The hip ESCM of seed 000.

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

Units: SI (metres, radians, newtons, N m); every method that takes joint angles is
vectorised.  Sign of force and torque: :mod:`robot.escm`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._checks import finite, finite_array, number
from ..devices import Device
from ..errors import InputError
from . import kernels as _k
from .common import _ESCM, Extremes, _actuator, _critical_in, _extremes_from_candidates, _field, _range

__all__ = ["HipESCM", "hip_lever_m", "hip_screw_length_m"]


# --------------------------------------------------------------------------------------
# vectorised (broadcast over design parameters and angles; no checks)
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
