"""Each check at its limit: the motion passes with the limit just above its continuous
peak and fails just below it, although that peak lies between the returned samples (the
samples alone would pass)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot import make_leg
from robot.plans.trajectory import CircleTrajectory, LineTrajectory, SampledTrajectory
from robot.validation import make_limits, validate_motion

LEG = make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
               knee_min_rad=math.radians(-130),
               knee_max_rad=math.radians(-10))
CIRCLE = CircleTrajectory((0.45, -0.25), 0.06, 2.3, cycles=2, start_angle_rad=0.3)
HZ = 1.0  # one returned sample a second: every peak falls between samples

#: check -> (limit name (SI), the report's per-sample array giving that quantity, eps)
CASES = {
    "joint_speed": ("knee_max_speed_rad_s", lambda r: np.degrees(np.abs(r.knee_rate)), 1e-4),
    "joint_acceleration": ("knee_max_accel_rad_s2", lambda r: np.degrees(np.abs(r.knee_acc)), 1e-3),
    "joint_torque": ("knee_max_torque_nm", lambda r: np.abs(r.torque_nm[:, 1]), 1e-3),
    "actuator_speed": ("screw_max_speed_m_s",
                       lambda r: 1e3 * np.maximum(np.abs(r.actuators["hip_screw_m_s"]),
                                                  np.abs(r.actuators["knee_screw_m_s"])), 1e-3),
}

#: the report's unit -> SI, per check
_SI = {"joint_speed": math.radians, "joint_acceleration": math.radians,
       "joint_torque": float, "actuator_speed": lambda v: v * 1e-3}


def _check(rep, name):
    return rep.check(name)



@pytest.mark.parametrize("name", list(CASES))
def test_a_rate_check_passes_just_above_its_continuous_peak_and_fails_just_below(name):
    field, per_sample, eps = CASES[name]
    ref = validate_motion(LEG, CIRCLE, sample_hz=HZ)
    peak = _check(ref, name).worst
    # the peak is the knee's (or the screws'): tighten that joint's limit around it
    joint = _check(ref, name).joint
    if field.startswith("knee") and joint != "knee":
        field = field.replace("knee", joint)
        per_sample_fn = {"joint_speed": lambda r: np.degrees(np.abs(r.hip_rate)),
                         "joint_acceleration": lambda r: np.degrees(np.abs(r.hip_acc)),
                         "joint_torque": lambda r: np.abs(r.torque_nm[:, 0])}[name]
    else:
        per_sample_fn = per_sample
    si = _SI[name]  # the check's worst is in the report's units (deg/s, deg/s^2, N m, mm/s)
    above = validate_motion(LEG, CIRCLE, make_limits(LEG.device, {field: si(peak * (1 + eps))}),
                            sample_hz=HZ)
    below = validate_motion(LEG, CIRCLE, make_limits(LEG.device, {field: si(peak * (1 - eps))}),
                            sample_hz=HZ)
    assert _check(above, name).ok, _check(above, name).summary
    assert not _check(below, name).ok
    # ... although no returned sample reaches the limit: the peak is between samples
    assert per_sample_fn(below).max() < peak * (1 - eps)
    v = next(v for v in below.violations if v.check == name)
    assert v.value == pytest.approx(peak, rel=eps)


def test_the_workspace_passes_with_a_margin_just_under_its_clearance_and_fails_just_over():
    ref = validate_motion(LEG, CIRCLE, sample_hz=HZ)
    inside = -_check(ref, "workspace").worst  # deg to spare at the closest instant
    assert inside > 0
    eps = 1e-4
    ok = validate_motion(LEG, CIRCLE, make_limits(LEG.device, {"margin_rad": math.radians(inside - eps)}),
                         sample_hz=HZ)
    bad = validate_motion(LEG, CIRCLE, make_limits(LEG.device, {"margin_rad": math.radians(inside + eps)}),
                          sample_hz=HZ)
    assert _check(ok, "workspace").ok and not _check(bad, "workspace").ok
    # the returned samples keep more clearance than the continuous motion
    lo = math.radians(0 + inside + eps)
    hip = np.asarray(bad.hip_rad)
    assert np.all(hip >= lo) or np.all(np.degrees(bad.knee_rad) <= -10 - inside - eps)


def _line_to_hip(hip_deg: float) -> LineTrajectory:
    """A line from inside the workspace to the point at hip = ``hip_deg``, knee -60 deg;
    its turn (the hip's peak) at t = 1.5 s falls between the 1 Hz samples."""
    l1, l2 = LEG.thigh_m, LEG.shank_m
    h, k = math.radians(hip_deg), math.radians(-60.0)
    end = (l1 * math.cos(h) + l2 * math.cos(h + k), l1 * math.sin(h) + l2 * math.sin(h + k))
    h0 = math.radians(40.0)
    start = (l1 * math.cos(h0) + l2 * math.cos(h0 + k), l1 * math.sin(h0) + l2 * math.sin(h0 + k))
    return LineTrajectory(start, end, 3.0)


def test_the_screw_stroke_passes_just_inside_its_range_and_fails_just_beyond():
    # the hip screw's stroke is the one that spans the device's hip range (0..70 deg), so the
    # stroke limit is met exactly at hip = 70 deg
    eps = 1e-4  # deg
    inside = validate_motion(LEG, _line_to_hip(70.0 - eps), sample_hz=HZ)
    beyond = validate_motion(LEG, _line_to_hip(70.0 + eps), sample_hz=HZ)
    assert _check(inside, "actuator_stroke").ok, _check(inside, "actuator_stroke").summary
    assert not _check(beyond, "actuator_stroke").ok
    assert np.degrees(beyond.hip_rad).max() < 70.0 - 1.0  # the samples never come near


def test_samples_continuity_passes_at_the_largest_step_and_fails_just_below_it():
    t = np.linspace(0.0, 2.0, 21)
    p = np.stack([0.45 + 0.03 * (1 - np.cos(np.pi * t / 2)), -0.25 + 0.0 * t], -1)
    traj = SampledTrajectory(t, p)
    step_mm = np.hypot(*np.diff(p, axis=0).T).max() * 1e3
    eps = 1e-6
    ok = validate_motion(LEG, traj, make_limits(LEG.device, {"max_step_m": step_mm * (1 + eps) * 1e-3}))
    bad = validate_motion(LEG, traj, make_limits(LEG.device, {"max_step_m": step_mm * (1 - eps) * 1e-3}))
    assert _check(ok, "continuity").ok and not _check(bad, "continuity").ok
    assert _check(bad, "continuity").worst == pytest.approx(step_mm)
