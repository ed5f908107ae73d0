"""The knee ESCM of seed 000.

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
from .common import (
    _ESCM,
    Extremes,
    _actuator,
    _critical_in,
    _extremes_from_candidates,
    _field,
    _grid_extremes,
    _range,
)

__all__ = ["KneeESCM", "KneeLimits", "knee_points_m", "knee_d2_m", "knee_screw_length_m",
           "knee_screw_length_eq42_m", "knee_lever_m"]

_SQRT2 = math.sqrt(2.0)
_QUARTER = math.pi / 4.0  # the thigh C1C2 at 45 deg in the frame of seed 000 Fig. 4b


# --------------------------------------------------------------------------------------
# vectorised (broadcast over design parameters and angles; no checks)
# --------------------------------------------------------------------------------------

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
