"""One report family (robot.validation.report): the per-sample validator's violations carry
the codes and SI params of the continuous-time validator's, and the ankle trainer's checks
and violations are the same types as the leg's, with the trainer's REST shape."""

import math

import numpy as np
import pytest

from app.services.validation import violation_codes
from robot import make_leg
from robot.ankle import TABLE2_LAMBDAS, make_design
from robot.ankle import exercises as ax
from robot.ankle import validation as av
from robot.plans.trajectory import CircleTrajectory
from robot.validation import Check, Report, Violation, make_limits, validate_motion, validate_samples
from robot.validation.report import Verdicts

LEG = dict(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
           knee_min_rad=math.radians(-130),
           knee_max_rad=math.radians(-10))
TIGHT = {"margin_rad": math.radians(10), "hip_max_speed_rad_s": math.radians(5),
         "knee_max_accel_rad_s2": math.radians(3), "hip_max_torque_nm": 2,
         "singularity_warn_rad": math.radians(40), "screw_max_speed_m_s": 1e-3, "max_step_m": 0.05e-3}


@pytest.fixture(scope="module")
def failing():
    """A circle on the ESCM orthosis that fails every error check under tight limits, as
    given samples and as a motion."""
    leg = make_leg(**LEG, device="orthosis-2014")
    lim = make_limits(leg.device, TIGHT)
    c = CircleTrajectory((0.45, -0.25), 0.12, 4.0)
    s = c.sample(100)
    return leg, lim, s, validate_samples(leg, s, lim), validate_motion(leg, c, lim)


def _codes(rep):
    return {(v.check, v.code, tuple(sorted(v.params))) for v in rep.violations}


def test_per_sample_violations_carry_the_codes_and_params_of_the_continuous_validator(failing):
    _, _, _, samples, motion = failing
    assert samples.failed and all(v.code for v in samples.violations)
    both = set(samples.failed) & set(motion.failed) - {"continuity"}
    assert {"workspace", "joint_speed", "joint_acceleration", "joint_torque", "actuator_stroke",
            "actuator_speed"} <= both
    for name in both:
        assert ({c for c in _codes(samples) if c[0] == name}
                == {c for c in _codes(motion) if c[0] == name}), name


def test_per_sample_params_are_the_failing_samples_own_numbers_in_si(failing):
    leg, lim, s, rep, _ = failing
    for v in rep.violations:
        assert v.params["t_s"] == v.t_s == s.t_s[v.index]
        assert v.start_index <= v.index <= v.end_index
        if v.code == "speed_over":
            rate = {"hip": rep.hip_rate, "knee": rep.knee_rate}[v.joint][v.index]
            assert v.params["worst_rad_s"] == abs(rate)
            assert v.params["limit_rad_s"] == lim.max_speed_rad_s[v.joint]
            assert math.degrees(v.params["worst_rad_s"]) == pytest.approx(v.value, rel=1e-12)
        elif v.code in ("above_max", "below_min"):
            q = {"hip": rep.hip_rad, "knee": rep.knee_rad}[v.params["joint"]][v.index]
            lo, hi = {"hip": leg.hip_range_rad, "knee": leg.knee_range_rad}[v.params["joint"]]
            bound = hi - lim.margin_rad if v.code == "above_max" else lo + lim.margin_rad
            assert v.params["angle_rad"] == q and v.params["bound_rad"] == pytest.approx(bound)
            assert v.params["by_rad"] == pytest.approx(abs(q - bound), abs=1e-12)
        elif v.code == "sample_jump":
            step = float(np.hypot(*(s.p_m[v.index] - s.p_m[v.index - 1])))
            assert v.params["by_m"] == pytest.approx(step, rel=1e-9)
            assert v.params["limit_m"] == lim.max_step_m


def test_the_rest_answer_adds_a_samples_code_and_its_params_in_rest_units(failing):
    rep = failing[3]
    v = next(v for v in rep.violations if v.code == "speed_over")
    d = violation_codes(v.to_dict(), v)
    assert d["code"] == "speed_over" and d["message"] == v.message
    assert d["params"]["worst_dps"] == pytest.approx(v.value, abs=1e-8)
    assert d["params"]["limit_dps"] == pytest.approx(5.0, abs=1e-8)


def test_the_ankle_trainers_checks_and_violations_are_the_leg_validators_types():
    design = make_design(TABLE2_LAMBDAS)
    rep = av.validate_path(design, ax.line_path([0, 0], [0, 40], 4.0),
                           rom=ax.AnkleROM(-45.0, 45.0, -85.0, 85.0))
    assert isinstance(rep, Verdicts) and not rep.valid and rep.failed == ["ik"]
    assert all(isinstance(c, Check) and c.severity == "error" for c in rep.checks)
    assert rep.violations and all(isinstance(v, Violation) for v in rep.violations)
    for v in rep.violations:
        d = v.to_dict()
        assert v.start_index <= v.index <= v.end_index
        assert (d["index"], d["end_index"], d["worst_index"]) == (v.start_index, v.end_index, v.index)
        assert (d["t_s"], d["end_t_s"]) == (v.start_s, v.end_s)
        assert d["count"] == v.end_index - v.start_index + 1
        assert v.t_s == v.params["t"] and v.unit == v.params["unit"]
    with pytest.raises(KeyError):
        rep.check("workspace")
    assert issubclass(Report, Verdicts)
