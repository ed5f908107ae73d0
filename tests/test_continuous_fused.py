"""The fused compiled pass of the continuous validator against its detailed pass.

`validate_motion` first runs a motion through one fused compiled pass (trajectory
evaluation, joint state, cell bounds and judgement per point; `robot._fast.fused_spans`),
which only decides faster when nothing fails; a motion with no compiled form goes
through the detailed passes on evaluated points.  Both must agree: the compiled
evaluation with each kind's own `evaluate`, and the verdict, every check's worst value
and its place with the detailed pass's (forced here by hiding the compiled form).
"""

from __future__ import annotations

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

LEG = make_leg(thigh_mm=350, shank_mm=380, hip_min_deg=0, hip_max_deg=70, knee_min_deg=-130,
               knee_max_deg=-10)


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
TIGHT = {"knee_max_speed_dps": 40, "hip_max_accel_dps2": 120, "screw_max_speed_mm_s": 60}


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
