"""The fused compiled pass of the continuous validator against its detailed pass.

`validate_motion` first runs a motion through one fused compiled pass (trajectory
evaluation, joint state, cell bounds and judgement per point; `robot._fast.fused_spans`),
which only decides faster when nothing fails; a motion with no compiled form goes
through the detailed passes on evaluated points.  Both must agree: the compiled
evaluation with each kind's own `evaluate`, and the verdict, every check's worst value
and its place with the detailed pass's (forced here by hiding the compiled form), for a
leg tracking the ankle and one tracking the pedal (whose pedal speeds a hand-written
oracle checks).  A motion with an ankle profile (rows of its own) takes the detailed
passes: with the fused passes made to raise, it gives the same report.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import robot.plans.trajectory as trajectory_module
from robot import make_leg
from robot.continuous import compiled_evaluate
from robot.plans.trajectory import (
    CircleTrajectory,
    FreeformTrajectory,
    LineTrajectory,
    SampledTrajectory,
    compiled,
    time_scaled,
)
from robot.validation import make_limits, validate_motion

LEG = make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
               knee_min_rad=math.radians(-130),
               knee_max_rad=math.radians(-10))


def _motions(seed: int) -> list:
    """Circles, lines, open and closed freeform curves, given samples and time-scaled
    ones, inside and across the workspace, slow and fast."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(4):
        c = (rng.uniform(0.35, 0.55), rng.uniform(-0.35, -0.15))
        out.append(CircleTrajectory(c, rng.uniform(0.02, 0.12), rng.uniform(1.0, 8.0),
                                    cycles=int(rng.integers(1, 4)),
                                    start_angle_rad=rng.uniform(0, 6.28),
                                    direction=int(rng.choice([-1, 1]))))
        a = (rng.uniform(0.3, 0.6), rng.uniform(-0.4, -0.1))
        b = (rng.uniform(0.3, 0.6), rng.uniform(-0.4, -0.1))
        out.append(LineTrajectory(a, b, rng.uniform(0.5, 6.0), cycles=int(rng.integers(1, 3))))
        w = np.column_stack([rng.uniform(0.3, 0.6, 6), rng.uniform(-0.4, -0.1, 6)])
        closed = bool(rng.integers(0, 2))
        out.append(FreeformTrajectory(w, rng.uniform(2.0, 10.0), closed=closed,
                                      cycles=int(rng.integers(1, 3)) if closed else 1))
        t = np.cumsum(rng.uniform(0.05, 0.3, 40))
        p = np.column_stack([0.45 + 0.08 * np.sin(t), -0.25 + 0.06 * np.cos(1.3 * t)])
        out.append(SampledTrajectory(t, p))
    out.append(time_scaled(out[0], 2.5))
    out.append(time_scaled(out[2], 0.4))
    return out


MOTIONS = _motions(20261217)


@pytest.mark.parametrize("i", range(len(MOTIONS)))
def test_the_compiled_evaluation_equals_each_kinds_own_formula(i):
    m = MOTIONS[i]
    form = compiled(m)
    assert form is not None, f"{m.kind} has no compiled form"
    lo = float(getattr(m, "start_s", 0.0))
    t = np.linspace(lo, lo + float(m.total_duration_s), 2001)
    p, v, a = m.evaluate(t)
    pc, vc, ac = compiled_evaluate(form)(t)
    scale = lambda x: max(1.0, float(np.abs(x).max()))  # noqa: E731
    assert np.abs(pc - p).max() <= 1e-12 * scale(p)
    assert np.abs(vc - v).max() <= 1e-10 * scale(v)
    assert np.abs(ac - a).max() <= 1e-9 * scale(a)


def _detailed(monkeypatch, *args, **kw):
    """validate_motion with the compiled form hidden: the detailed passes only."""
    with monkeypatch.context() as mp:
        mp.setattr(trajectory_module, "compiled", lambda _t: None)
        return validate_motion(*args, **kw)


#: tight limits make some motions fail, in several checks
TIGHT = {"knee_max_speed_rad_s": math.radians(40), "hip_max_accel_rad_s2": math.radians(120),
         "screw_max_speed_m_s": 60e-3}


@pytest.mark.parametrize("tight", [False, True], ids=["device limits", "tight limits"])
@pytest.mark.parametrize("i", range(len(MOTIONS)))
def test_the_fused_pass_gives_the_detailed_passes_verdict_worsts_and_places(
        i, tight, monkeypatch):
    m = MOTIONS[i]
    lim = make_limits(LEG.device, TIGHT if tight else None)
    fast = validate_motion(LEG, m, lim, sample_hz=50)
    slow = _detailed(monkeypatch, LEG, m, lim, sample_hz=50)
    assert fast.valid == slow.valid
    assert [c.name for c in fast.checks] == [c.name for c in slow.checks]
    for cf, cs in zip(fast.checks, slow.checks, strict=True):
        assert cf.ok == cs.ok, cf.name
        assert cf.joint == cs.joint, cf.name
        if cs.worst is None:
            assert cf.worst is None, cf.name
        else:
            # both are the check's peak refined by two rounds of 64-cell grids about the
            # point where the pass found it (robot.continuous.Engine.refine_peaks); the two
            # passes may hand over neighbouring points, so the refined peaks agree to the
            # refinement's resolution (a cell / 4096, second order at a smooth peak), not
            # to rounding
            assert cf.worst == pytest.approx(cs.worst, rel=1e-6, abs=1e-9), cf.name
        if cs.first_violation_s is not None:
            assert cf.first_violation_s == pytest.approx(cs.first_violation_s, abs=1e-9), cf.name
    assert [(v.check, v.joint) for v in fast.violations] == \
        [(v.check, v.joint) for v in slow.violations]


def test_some_of_these_motions_fail_and_some_pass():
    """The comparison above covers both verdicts (else it would prove little)."""
    lim = make_limits(LEG.device, TIGHT)
    verdicts = {validate_motion(LEG, m, lim, sample_hz=20).valid for m in MOTIONS}
    verdicts |= {validate_motion(LEG, m, sample_hz=20).valid for m in MOTIONS}
    assert verdicts == {True, False}


# -- the pedal end point ------------------------------------------------------------------

#: seed 000's leg tracking the pedal: crus = shank 385 + pedal offset 70 = 455 mm
PEDAL = make_leg(thigh_m=0.385, shank_m=0.385, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                 knee_min_rad=math.radians(-130),
                 knee_max_rad=math.radians(-10), end_point="pedal", pedal_offset_m=0.07)
PEDAL_MOTIONS = _motions(20261218)[:8] + [time_scaled(_motions(20261218)[1], 1.7)]


@pytest.mark.parametrize("tight", [False, True], ids=["device limits", "tight limits"])
@pytest.mark.parametrize("i", range(len(PEDAL_MOTIONS)))
def test_for_a_pedal_leg_the_fused_pass_gives_the_detailed_passes_verdict_worsts_and_places(
        i, tight, monkeypatch):
    m = PEDAL_MOTIONS[i]
    lim = make_limits(PEDAL.device, TIGHT if tight else None)
    fast = validate_motion(PEDAL, m, lim, sample_hz=50)
    slow = _detailed(monkeypatch, PEDAL, m, lim, sample_hz=50)
    assert fast.valid == slow.valid
    assert [(c.name, c.ok, c.joint) for c in fast.checks] == \
        [(c.name, c.ok, c.joint) for c in slow.checks]
    for cf, cs in zip(fast.checks, slow.checks, strict=True):
        if cs.worst is None:
            assert cf.worst is None, cf.name
        else:  # to the peak refinement's resolution (see the test above)
            assert cf.worst == pytest.approx(cs.worst, rel=1e-6, abs=1e-9), cf.name
    assert [(v.check, v.joint) for v in fast.violations] == \
        [(v.check, v.joint) for v in slow.violations]


def _pedal_oracle_speed_dps(traj, dt):
    """The hip and knee speed peaks (deg/s) of ``traj`` tracked by ``leg``'s pedal, by
    hand-written trigonometry (crus = shank + pedal offset, law of cosines, knee flexed)
    and central differences on a grid of step ``dt``; and what a peak can hide between
    two grid points plus the differences' error (from the sampled next derivatives,
    doubled)."""
    t = np.arange(0.0, float(traj.total_duration_s) + dt / 2, dt)
    x, y = traj.evaluate(t)[0].T
    l1, l2 = 0.385, 0.385 + 0.070
    c = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    k = -np.arccos(np.clip(c, -1.0, 1.0))
    h = np.arctan2(y, x) - np.arctan2(l2 * np.sin(k), l1 + l2 * np.cos(k))
    out = {}
    for name, q in (("hip", h), ("knee", k)):
        d1 = np.gradient(q, dt)
        d2 = np.gradient(d1, dt)
        d3 = np.gradient(d2, dt)
        err = 2 * (np.abs(d2).max() * dt / 2 + np.abs(d3).max() * dt**2 / 6)
        out[name] = (np.degrees(np.abs(d1[1:-1]).max()), np.degrees(err))
    return out


def test_a_pedal_legs_fused_joint_speed_is_the_pedals_own_by_an_oracle_not_the_ankles():
    """The fused pass runs the pedal's crus (shank + offset) through its kinematics: its
    joint speed peak is a hand-written oracle's for the pedal, and not the ankle's."""
    traj = CircleTrajectory((0.55, -0.2), 0.08, 3.0, cycles=1)
    assert compiled(traj) is not None
    rep = validate_motion(PEDAL, traj, sample_hz=20)
    ankle = validate_motion(make_leg(thigh_m=0.385, shank_m=0.385, hip_min_rad=0.0,
                                     hip_max_rad=math.radians(70), knee_min_rad=math.radians(-130),
                                     knee_max_rad=math.radians(-10)), traj, sample_hz=20)
    assert rep.checked and rep.check("workspace").ok and ankle.check("workspace").ok
    want = _pedal_oracle_speed_dps(traj, 1e-4)
    for joint in ("hip", "knee"):
        # the check's worst is the joint nearest its limit: a 1 deg/s limit on this joint
        # makes it the one (limits only tighten)
        lim = make_limits(PEDAL.device, {f"{joint}_max_speed_rad_s": math.radians(1.0)})
        got = validate_motion(PEDAL, traj, lim, sample_hz=20).check("joint_speed")
        peak, tol = want[joint]
        assert got.joint == joint
        assert got.worst == pytest.approx(peak, abs=tol + 1e-9 * peak)
        got_a = validate_motion(make_leg(thigh_m=0.385, shank_m=0.385, hip_min_rad=0.0,
                                         hip_max_rad=math.radians(70),
                                         knee_min_rad=math.radians(-130),
                                         knee_max_rad=math.radians(-10)),
                                traj, lim, sample_hz=20).check("joint_speed")
        assert abs(got_a.worst - peak) > 10 * tol, joint


# -- the ankle profile takes the detailed passes ------------------------------------------

def _no_fused(monkeypatch):
    """Any call of a fused pass raises (``robot.continuous`` imports them per call)."""
    import robot._fast as fast

    def boom(*_a, **_k):
        raise AssertionError("a fused pass ran")

    monkeypatch.setattr(fast, "fused_spans", boom)
    monkeypatch.setattr(fast, "fused_points", boom)


def _same_report(a, b):
    assert a.valid == b.valid
    assert [c.to_dict() for c in a.checks] == [c.to_dict() for c in b.checks]
    assert [v.to_dict() for v in a.violations] == [v.to_dict() for v in b.violations]
    for name in ("t_s", "hip_rad", "knee_rad", "torque_nm"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.ankle.keys() == b.ankle.keys()
    for k in a.ankle:
        np.testing.assert_array_equal(a.ankle[k], b.ankle[k])


ANKLE_CASES = [
    ("foot_angle", {"foot_rad": 0.2}, LEG),
    ("flexion", {"amplitude_rad": 0.35, "center_rad": 0.05, "cycles": 4}, LEG),
    ("foot_angle", {"foot_rad": 0.0}, PEDAL),
    ("flexion", {"amplitude_rad": 0.6, "center_rad": 0.0, "cycles": 6}, PEDAL),
]


@pytest.mark.parametrize("mode, kw, leg", ANKLE_CASES,
                         ids=["foot angle", "flexion", "pedal foot angle", "pedal fast flexion"])
def test_a_motion_with_an_ankle_profile_takes_the_detailed_passes_and_gives_the_same_report(
        mode, kw, leg, monkeypatch):
    from robot.ankle_profile import AnkleProfile

    traj = CircleTrajectory((0.5, -0.35), 0.06, 4.0, cycles=2)
    prof = AnkleProfile(mode, **kw)
    plain = validate_motion(leg, traj, ankle=prof, sample_hz=25)
    with monkeypatch.context() as mp:
        _no_fused(mp)
        detailed = validate_motion(leg, traj, ankle=prof, sample_hz=25)
        with pytest.raises(AssertionError, match="a fused pass ran"):
            validate_motion(leg, traj, sample_hz=25)  # without a profile: the fused pass
    _same_report(plain, detailed)
    assert {c.name for c in plain.checks} >= {"ankle_range", "ankle_speed", "ankle_acceleration"}


def test_some_ankle_profile_cases_fail_and_some_pass():
    """The comparison above covers both verdicts."""
    from robot.ankle_profile import AnkleProfile

    traj = CircleTrajectory((0.5, -0.35), 0.06, 4.0, cycles=2)
    verdicts = {validate_motion(leg, traj, ankle=AnkleProfile(mode, **kw), sample_hz=10).valid
                for mode, kw, leg in ANKLE_CASES}
    assert verdicts == {True, False}
