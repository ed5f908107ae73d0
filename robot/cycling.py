"""Seed 000's cycling exercise (section 4.1, eq. 49-50, Figs. 9-12) as a built-in
demonstration.

As published: ``orthosis-2014`` (the optimised hip and knee ESCMs), thigh 0.385 m and a
crus of 0.455 m "including the segment between the ankle joint and the pedal", the pedal
on a circle centred at (0.65, 0.06) m::

    x_p = x0 + r cos(pi - w t),  y_p = y0 + r sin(pi - w t),  w = 0.5 pi rad/s   (eq. 49)

for 8 s: two rounds, from the back-most point, clockwise in the console's frame (x
forward, y up).

Not published, chosen here and marked assumed:

* the radius ``r``.  :func:`max_radius_m` finds the largest circle about (0.65, 0.06)
  whose every point keeps seed 000 Table 2's joint ranges (hip 0..70 deg, knee
  -130..-10 deg) and the knee ESCM's limits of the optimisation (15 <= d2 <= 80 mm,
  60 <= d_LS2 <= 230 mm: Fig. 11(b) draws them): 144.8 mm, where the hip reaches 70 deg
  at the circle's front-top.  The demonstration rounds it down to the 5 mm below,
  :data:`RADIUS_M` = 140 mm (hip peak 69.3 deg).  The figures' axes are not in the
  seed's text, so no range could be read off Figs. 11-12 to pin it further.
* the split of the 455 mm crus into the shank (knee to ankle) and the pedal offset
  (ankle to pedal): 385 + 70 mm (both inside Table 1: crus 325-420, ankle height
  60-90 mm).  The kinematics see only the sum; the torque check sees the split.
* the start from rest: the paper's pedal is at full speed at t = 0, which no device can
  do from standstill (the validator finds an infinite acceleration).  The demonstration
  adds 1 s phase ramps at each end (:data:`RAMP_S`): two whole rounds in 9 s, at
  0.5 pi rad/s between 1 s and 8 s.  :func:`figures` evaluates eq. 49-50 as published
  (constant speed over 0..8 s) for Figs. 11-12.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .devices import get_device
from .escm import HipESCM, KneeESCM, KneeLimits
from .leg import Leg, inverse_kinematics, make_leg
from .plans.trajectory import CircleTrajectory

__all__ = ["DEMO_ID", "DEVICE_ID", "THIGH_M", "CRUS_M", "SHANK_M", "PEDAL_OFFSET_M",
           "CENTER_M", "OMEGA_RAD_S", "DURATION_S", "RADIUS_M", "RAMP_S", "cycling_leg",
           "max_radius_m", "CyclingDemo", "seed000_demo", "Figures", "figures"]

DEMO_ID = "seed000-cycling"
DEVICE_ID = "orthosis-2014"
THIGH_M = 0.385
CRUS_M = 0.455
SHANK_M = 0.385            # assumed split (module docstring)
PEDAL_OFFSET_M = CRUS_M - SHANK_M
CENTER_M = (0.65, 0.06)
OMEGA_RAD_S = 0.5 * math.pi
DURATION_S = 8.0           # two rounds at 0.5 pi rad/s
RADIUS_M = 0.140           # assumed: max_radius_m() rounded down to 5 mm
RAMP_S = 1.0               # assumed: start and stop from rest

#: seed 000 Table 2's joint ranges, rad
HIP_RANGE_RAD = (0.0, math.radians(70.0))
KNEE_RANGE_RAD = (math.radians(-130.0), math.radians(-10.0))


def cycling_leg() -> Leg:
    """The published leg on ``orthosis-2014``: Table 2's ranges, the pedal as the end
    point (shank 385 + pedal 70 mm = crus 455 mm)."""
    return make_leg(thigh_m=THIGH_M, shank_m=SHANK_M,
                    hip_min_rad=HIP_RANGE_RAD[0], hip_max_rad=HIP_RANGE_RAD[1],
                    knee_min_rad=KNEE_RANGE_RAD[0], knee_max_rad=KNEE_RANGE_RAD[1],
                    end_point="pedal", pedal_offset_m=round(PEDAL_OFFSET_M, 12),
                    device=DEVICE_ID)


def _margin(leg: Leg, hip: HipESCM, knee: KneeESCM, lim: KneeLimits, radius_m: float,
            n: int) -> float:
    """Smallest margin (rad or m, >= 0 inside) of the circle's samples to Table 2's joint
    ranges and the knee ESCM limits; -inf where a point is out of reach."""
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    p = np.asarray(CENTER_M) + radius_m * np.stack([np.cos(a), np.sin(a)], -1)
    h, k, ok = inverse_kinematics(leg, p)
    if not ok.all():
        return -math.inf
    d2, s2 = knee.d2_m(k), knee.screw_length_m(k)
    return float(min(np.min(h - HIP_RANGE_RAD[0]), np.min(HIP_RANGE_RAD[1] - h),
                     np.min(k - KNEE_RANGE_RAD[0]), np.min(KNEE_RANGE_RAD[1] - k),
                     np.min(d2 - lim.d2_min_m), np.min(lim.d2_max_m - d2),
                     np.min(s2 - lim.screw_min_m), np.min(lim.screw_max_m - s2)))


def max_radius_m(*, tol_m: float = 1e-6, samples: int = 20_000) -> float:
    """The largest radius about :data:`CENTER_M` whose circle keeps every Table 2 joint
    limit and the knee ESCM limits (bisection on the samples' smallest margin)."""
    leg, dev = cycling_leg(), get_device(DEVICE_ID)
    hip, knee, lim = HipESCM.from_device(dev), KneeESCM.from_device(dev), KneeLimits.from_device(dev)
    lo, hi = 1e-4, 0.5
    while hi - lo > tol_m:
        mid = 0.5 * (lo + hi)
        if _margin(leg, hip, knee, lim, mid, samples) >= 0.0:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class CyclingDemo:
    """The built-in demonstration: ``id``, the leg, the device id, the trajectory, and
    what is assumed (a sentence) with the largest radius the limits allow."""

    id: str
    leg: Leg
    device_id: str
    trajectory: CircleTrajectory
    max_radius_m: float
    assumed: str


@functools.cache
def seed000_demo() -> CyclingDemo:
    traj = CircleTrajectory(center_m=CENTER_M, radius_m=RADIUS_M,
                            period_s=2.0 * math.pi / OMEGA_RAD_S, cycles=2,
                            start_angle_rad=math.pi, direction=-1, ramp_s=RAMP_S)
    rmax = max_radius_m()
    return CyclingDemo(
        DEMO_ID, cycling_leg(), DEVICE_ID, traj, rmax,
        f"radius {RADIUS_M * 1e3:g} mm (not published: the largest circle about (650, 60) mm "
        f"keeping seed 000 Table 2's hip and knee ranges and the knee screw's limits is "
        f"{rmax * 1e3:.1f} mm, rounded down to 5 mm); the crus 455 mm split as shank "
        f"{SHANK_M * 1e3:g} + pedal {PEDAL_OFFSET_M * 1e3:g} mm; {RAMP_S:g} s phase ramps "
        f"at each end (the paper starts at full speed)")


@dataclass(frozen=True)
class Figures:
    """Figs. 11-12 (SI, each shape ``(N,)``): joint angles and rates, the lead-screw
    displacements (hip d_LS1, knee d_LS2, eq. 38 and 42 as corrected in
    :mod:`robot.escm`) and their velocities (eq. 39, 43), and the knee's d2."""

    t_s: np.ndarray
    pedal_m: np.ndarray          # (N, 2)
    hip_rad: np.ndarray
    knee_rad: np.ndarray
    hip_rate_rad_s: np.ndarray
    knee_rate_rad_s: np.ndarray
    hip_screw_m: np.ndarray
    knee_screw_m: np.ndarray
    knee_d2_m: np.ndarray
    hip_screw_m_s: np.ndarray
    knee_screw_m_s: np.ndarray


def figures(*, radius_m: float = RADIUS_M, sample_hz: float = 100.0,
            duration_s: float = DURATION_S) -> Figures:
    """Eq. 49-50 as published (constant 0.5 pi rad/s from t = 0), through the leg's
    inverse kinematics (eq. 46), the joint rates ``J^-1 v`` (eq. 48) and the ESCMs of
    ``orthosis-2014`` (:mod:`robot.escm`)."""
    leg, dev = cycling_leg(), get_device(DEVICE_ID)
    hip, knee = HipESCM.from_device(dev), KneeESCM.from_device(dev)
    n = int(round(duration_s * sample_hz)) + 1
    t = np.linspace(0.0, duration_s, n)
    th = math.pi - OMEGA_RAD_S * t
    p = np.asarray(CENTER_M) + radius_m * np.stack([np.cos(th), np.sin(th)], -1)
    v = OMEGA_RAD_S * radius_m * np.stack([np.sin(th), -np.cos(th)], -1)     # eq. 50
    h, k, ok = inverse_kinematics(leg, p)
    if not ok.all():
        raise ValueError(f"radius {radius_m:g} m: the circle leaves the leg's reach")
    l1, l2 = leg.thigh_m, leg.crus_m
    # J = [[-l1 s1 - l2 s12, -l2 s12], [l1 c1 + l2 c12, l2 c12]], det = l1 l2 sin k
    s1, c1, s12, c12 = np.sin(h), np.cos(h), np.sin(h + k), np.cos(h + k)
    det = l1 * l2 * np.sin(k)
    hd = (l2 * c12 * v[:, 0] + l2 * s12 * v[:, 1]) / det
    kd = (-(l1 * c1 + l2 * c12) * v[:, 0] - (l1 * s1 + l2 * s12) * v[:, 1]) / det
    return Figures(t, p, h, k, hd, kd, hip.screw_length_m(h), knee.screw_length_m(k),
                   knee.d2_m(k), hip.screw_velocity_m_s(h, hd), knee.screw_velocity_m_s(k, kd))
