"""An ankle profile planned with a leg exercise: the ankle angle as a function of time.

Seed 001 plans the ankle joint separately from the hip-knee trajectory; here the ankle
moves on the same time base as the end-point trajectory, in one of two modes:

``foot_angle``
    The foot keeps a chosen angle to the floor while hip and knee move.  The foot's
    heel-to-toe axis points along the shank direction turned by ``+90 deg + ankle``
    (:mod:`robot.model`), so its angle to the floor (``+x``, toes up positive) is
    ``phi_f = hip + knee + ankle + pi/2`` and the ankle follows the leg:
    ``ankle = phi_f - pi/2 - (hip + knee)``, ``ankle' = -(hip' + knee')``,
    ``ankle'' = -(hip'' + knee'')``.  ``phi_f = 0`` is the foot flat.
``flexion``
    A dorsi/plantar-flexion exercise, ``cycles`` whole cycles over the motion's span
    ``[t0, t0 + T]``: ``ankle = c - A cos(2 pi n (t - t0) / T)``, from rest at
    ``c - A`` (plantar side) through ``c + A`` and back to rest at ``c - A``.  Exactly:
    range ``[c - A, c + A]``, ``|ankle'| <= A w``, ``|ankle''| <= A w^2``,
    ``|ankle'''| <= A w^3`` with ``w = 2 pi n / T`` (:meth:`AnkleProfile.flexion_bounds`).

SI values only (rad, s); the REST names and degrees live in ``app``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._checks import count, finite
from .errors import InputError

__all__ = ["AnkleProfile", "ANKLE_MODES", "MAX_ANKLE_CYCLES"]

ANKLE_MODES = ("foot_angle", "flexion")
MAX_ANKLE_CYCLES = 1000
_HALF_PI = 0.5 * math.pi


def _angle(name: str, value, lo_deg: float, hi_deg: float, *, lo_open: bool = False) -> float:
    deg = math.degrees(finite(name, value, f"a finite number of degrees, {lo_deg:g}..{hi_deg:g} deg"))
    if not ((lo_deg < deg) if lo_open else (lo_deg - 1e-9 <= deg)) or deg > hi_deg + 1e-9:
        raise InputError(name, round(deg, 9), f"{'>' if lo_open else ''}{lo_deg:g}..{hi_deg:g} deg",
                         f"{name} = {deg:g} deg is outside "
                         f"{'(' if lo_open else '['}{lo_deg:g}, {hi_deg:g}] deg")
    return float(value)


@dataclass(frozen=True)
class AnkleProfile:
    """The ankle's motion during a leg exercise (module docstring).

    Attributes (SI):
        mode: ``"foot_angle"`` or ``"flexion"``.
        foot_rad: foot_angle: the foot's angle to the floor, toes up positive,
            -90..90 deg.
        amplitude_rad: flexion: half the swing, 0 < A <= 90 deg.
        center_rad: flexion: the middle of the swing, -90..90 deg.
        cycles: flexion: whole cycles over the motion, 1..1000.
    """

    mode: Literal["foot_angle", "flexion"]
    foot_rad: float = 0.0
    amplitude_rad: float = 0.0
    center_rad: float = 0.0
    cycles: int = 1

    def __post_init__(self):
        if self.mode not in ANKLE_MODES:
            raise InputError("mode", self.mode, "one of " + ", ".join(map(repr, ANKLE_MODES)),
                             f"unknown ankle mode {self.mode!r}")
        s = object.__setattr__
        if self.mode == "foot_angle":
            s(self, "foot_rad", _angle("foot_deg", self.foot_rad, -90.0, 90.0))
            return
        s(self, "amplitude_rad", _angle("amplitude_deg", self.amplitude_rad, 0.0, 90.0,
                                        lo_open=True))
        s(self, "center_rad", _angle("center_deg", self.center_rad, -90.0, 90.0))
        s(self, "cycles", count("cycles", self.cycles, lo=1, hi=MAX_ANKLE_CYCLES,
                                allowed=f"a whole number 1..{MAX_ANKLE_CYCLES}"))

    @property
    def follows_leg(self) -> bool:
        """True when the ankle is a function of the leg's state (foot_angle), False when
        it is a function of time (flexion)."""
        return self.mode == "foot_angle"

    def omega_rad_s(self, duration_s: float) -> float:
        """flexion: the angular frequency ``2 pi n / T`` of the swing, rad/s."""
        return 2.0 * math.pi * self.cycles / float(duration_s)

    def flexion_bounds(self, duration_s: float) -> tuple[float, float, float]:
        """flexion: ``(A w, A w^2, A w^3)``, the largest ``|ankle'|``, ``|ankle''|``,
        ``|ankle'''|`` over the motion (rad/s, rad/s^2, rad/s^3); zeros for foot_angle."""
        if self.mode != "flexion":
            return 0.0, 0.0, 0.0
        w = self.omega_rad_s(duration_s)
        A = self.amplitude_rad
        return A * w, A * w * w, A * w ** 3

    def state(self, t_s, *, start_s: float, duration_s: float, hip_rad, knee_rad, hip_rate,
              knee_rate, hip_acc, knee_acc) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Ankle angle, rate and acceleration at the times ``t_s`` (N,) of a motion that
        spans ``[start_s, start_s + duration_s]``, given the leg's joint state there (each
        (N,); used by foot_angle only).  Returns three (N,) arrays, rad, rad/s, rad/s^2."""
        t = np.asarray(t_s, dtype=float)
        if self.mode == "foot_angle":
            q = (self.foot_rad - _HALF_PI) - (np.asarray(hip_rad) + np.asarray(knee_rad))
            qd = -(np.asarray(hip_rate) + np.asarray(knee_rate))
            qdd = -(np.asarray(hip_acc) + np.asarray(knee_acc))
            return q, qd, qdd
        w = self.omega_rad_s(duration_s)
        A, c = self.amplitude_rad, self.center_rad
        u = np.clip(t - start_s, 0.0, duration_s)
        ph = w * u
        cs, sn = np.cos(ph), np.sin(ph)
        inside = (t >= start_s) & (t <= start_s + duration_s)
        q = c - A * cs
        qd = np.where(inside, A * w * sn, 0.0)
        qdd = np.where(inside, A * w * w * cs, 0.0)
        return q, qd, qdd

    def to_si_dict(self) -> dict:
        return {"mode": self.mode, "foot_rad": self.foot_rad, "amplitude_rad": self.amplitude_rad,
                "center_rad": self.center_rad, "cycles": self.cycles}
