"""Seed 001's experiment (Tables 3-4, Figs. 16-19) as built-in demonstrations.

The subjects (Table 3: thigh and calf lengths; Table 4: hip and knee ranges) on
``llr-ro-2018``, lying (the LLR-Ro is a sitting/lying trainer and its 80 deg hip needs
the lying posture: the sitting cap would be 70 deg).  Body mass: not published; the
console's default 75 kg (assumed).  The ankle is held at 0.

The circle.  The paper chooses "trajectories tangent to S1 and S2" with r12 = 110 mm,
20 s a round.  A 110 mm circle cannot touch both S1 and S2 for any of them ((R1 - R2)/2
is 192, 116 and 232 mm; issue 17), so :func:`seed001_circle` takes the 110 mm circles
that the console's planner (:func:`robot.plans.circles.plan_circles`, seed 001 eq. 5)
offers in each domain and keeps the one whose hip and knee ranges are nearest the
ranges the paper's discussion reports (the sum of the distances of the four range
ends, deg):

* subjects I and III: hip 0-24 deg and knee -120..-85 deg (contained); the O24 circle
  (tangent to S2 and S4) gives 0.0-29.2 / -120.0..-76.1 (I) and 0.0-24.7 /
  -120.0..-84.9 (III), as issue 17 found;
* subject II: hip 24-46.5 and knee -95..-55 deg, which no 110 mm circle gives; the
  nearest is O13 (21.3-50.0 / -97.8..-45.0).

The choice is computed, not stored: the test checks it and the ranges.  Each circle
runs counter-clockwise from its front-most point, one 20 s lap at constant speed
between 1 s quintic phase ramps at each end (22 s in all; the paper gives neither the
start point, the direction nor its start-up).  Run on the simulated orthosis with the
default parameters (:class:`robot.sim.SimParams`, all assumed), the joint errors stay
below the paper's 0.3 deg, and the knee shows the backlash signature: its largest
error follows a reversal of the knee torque, where the joint crosses the gear's dead
band, and it is smaller without backlash (:func:`backlash_signature`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .leg import Leg, make_leg
from .plans.circles import plan_circles
from .plans.trajectory import CircleTrajectory
from .runs import RunResult, prepare, simulate
from .sim import SimParams
from .workspace import Workspace

__all__ = ["Subject", "SEED001_SUBJECTS", "subject_leg", "seed001_circle", "Demo",
           "seed001_demo", "run_seed001", "BacklashSignature", "backlash_signature",
           "DEVICE_ID", "RADIUS_M", "PERIOD_S", "RAMP_S"]

DEVICE_ID = "llr-ro-2018"
RADIUS_M = 0.110
PERIOD_S = 20.0
RAMP_S = 2.0


@dataclass(frozen=True)
class Subject:
    """One subject of seed 001 Tables 3-4 (mm, deg as published) and the ranges its
    discussion reports (deg)."""

    number: int
    gender: str
    age: int
    height_mm: float
    thigh_mm: float
    calf_mm: float
    hip_min_deg: float
    hip_max_deg: float
    knee_min_deg: float
    knee_max_deg: float
    reported_hip_deg: tuple[float, float]
    reported_knee_deg: tuple[float, float]


SEED001_SUBJECTS: dict[int, Subject] = {
    1: Subject(1, "female", 25, 1610, 440, 345, 0, 80, -120, 0, (0.0, 24.0), (-120.0, -85.0)),
    2: Subject(2, "male", 26, 1670, 469, 372, 10, 50, -100, -45, (24.0, 46.5), (-95.0, -55.0)),
    3: Subject(3, "male", 24, 1830, 526, 421, 0, 80, -120, 0, (0.0, 24.0), (-120.0, -85.0)),
}


def subject_leg(number: int) -> Leg:
    s = SEED001_SUBJECTS[number]
    r = math.radians  # seed 001 Table 1 gives mm and degrees
    return make_leg(thigh_m=s.thigh_mm * 1e-3, shank_m=s.calf_mm * 1e-3,
                    hip_min_rad=r(s.hip_min_deg), hip_max_rad=r(s.hip_max_deg),
                    knee_min_rad=r(s.knee_min_deg), knee_max_rad=r(s.knee_max_deg),
                    posture="lying", device=DEVICE_ID)


def _ranges(leg: Leg, center, radius) -> tuple[tuple[float, float], tuple[float, float]]:
    from .leg import inverse_kinematics

    a = np.linspace(0.0, 2.0 * math.pi, 3601)
    p = np.asarray(center) + radius * np.stack([np.cos(a), np.sin(a)], axis=-1)
    h, k, _ = inverse_kinematics(leg, p)
    h, k = np.degrees(h), np.degrees(k)
    return (float(h.min()), float(h.max())), (float(k.min()), float(k.max()))


@dataclass(frozen=True)
class CircleChoice:
    domain: str
    center_m: tuple[float, float]
    radius_m: float
    hip_range_deg: tuple[float, float]
    knee_range_deg: tuple[float, float]
    distance_deg: float
    candidates: dict[str, tuple[tuple[float, float], tuple[float, float], float]]


def seed001_circle(number: int) -> CircleChoice:
    """The 110 mm circle of the subject (module docstring: the nearest reported ranges)."""
    s = SEED001_SUBJECTS[number]
    leg = subject_leg(number)
    plan = plan_circles(Workspace(leg), min_radius_m=RADIUS_M, radius_step_m=0.005)
    cands, best = {}, None
    for name, circles in plan.domains.items():
        for c in circles:
            if abs(c.radius_m - RADIUS_M) > 1e-9:
                continue
            hr, kr = _ranges(leg, c.center_m, c.radius_m)
            d = (abs(hr[0] - s.reported_hip_deg[0]) + abs(hr[1] - s.reported_hip_deg[1])
                 + abs(kr[0] - s.reported_knee_deg[0]) + abs(kr[1] - s.reported_knee_deg[1]))
            cands[name] = (hr, kr, d)
            if best is None or d < best.distance_deg:
                best = CircleChoice(name, c.center_m, c.radius_m, hr, kr, d, {})
            break
    if best is None:  # pragma: no cover - every subject has one
        raise ValueError(f"no {RADIUS_M * 1e3:g} mm circle for subject {number}")
    return replace(best, candidates=cands)


@dataclass(frozen=True)
class Demo:
    """A built-in demonstration: ``id`` (``seed001-subject-1..3``), the leg, the device
    id, the trajectory and the circle choice."""

    id: str
    subject: Subject
    leg: Leg
    device_id: str
    trajectory: CircleTrajectory
    circle: CircleChoice


def seed001_demo(number: int) -> Demo:
    c = seed001_circle(number)
    traj = CircleTrajectory(center_m=c.center_m, radius_m=c.radius_m, period_s=PERIOD_S,
                            cycles=1, start_angle_rad=0.0, direction=1, ramp_s=RAMP_S)
    return Demo(f"seed001-subject-{number}", SEED001_SUBJECTS[number], subject_leg(number),
                DEVICE_ID, traj, c)


def run_seed001(number: int, params: SimParams | None = None) -> RunResult:
    """Validate the demo's trajectory, then run it on the simulated orthosis."""
    d = seed001_demo(number)
    return simulate(d.leg, prepare(d.leg, d.trajectory), params=params)


@dataclass(frozen=True)
class BacklashSignature:
    """The knee's largest error with and without backlash, when it happens, and the
    knee torque reversals (times the knee effort changes sign, s)."""

    knee_max_deg: float
    knee_max_at_s: float
    knee_max_no_backlash_deg: float
    reversals_s: tuple[float, ...]
    after_reversal_s: float  # from the nearest preceding reversal to the largest error
    error_at_peak_no_backlash_deg: float


def torque_reversals(t_s: np.ndarray, effort: np.ndarray, *, hysteresis_nm: float = 1.0
                     ) -> tuple[float, ...]:
    """Times the effort crosses zero, with a hysteresis band (so noise about zero counts
    once): a reversal is when it passes from <= -band to >= +band or back; reported at
    its last zero crossing before it left the band."""
    out, side, last_zero = [], 0, None
    for i in range(1, len(effort)):
        if (effort[i - 1] <= 0) != (effort[i] <= 0):
            last_zero = float(t_s[i])
        e = effort[i]
        new = 1 if e >= hysteresis_nm else (-1 if e <= -hysteresis_nm else side)
        if side != 0 and new != side and last_zero is not None:
            out.append(last_zero)
        side = new
    return tuple(out)


def backlash_signature(number: int, params: SimParams | None = None) -> BacklashSignature:
    """Run the demo with the default backlash and with none; compare the knee errors."""
    p = params or SimParams()
    with_bl = run_seed001(number, p)
    without = run_seed001(number, replace(p, backlash=replace(p.backlash, gap_rad=0.0)))
    tr, tr0 = with_bl.trace, without.trace
    err = np.degrees(np.abs(tr.planned_q_rad[:, 1] - tr.measured_q_rad[:, 1]))
    err0 = np.degrees(np.abs(tr0.planned_q_rad[:, 1] - tr0.measured_q_rad[:, 1]))
    i = int(np.argmax(err))
    rev = torque_reversals(tr.t_s, tr.effort_nm[:, 1])
    before = [r for r in rev if r <= tr.t_s[i] + 1e-9]
    return BacklashSignature(float(err[i]), float(tr.t_s[i]), float(err0.max()), rev,
                             float(tr.t_s[i] - before[-1]) if before else math.inf,
                             float(err0[i]))
