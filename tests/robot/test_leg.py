import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robot import InputError, forward_kinematics, inverse_kinematics, make_leg
from robot.devices import load_devices
from tests.conftest import ORTHOSIS_LEG_SI, SIM_LEG_SI
from tests.strategies import legs


def test_a_valid_profile_is_checked_and_kept_in_si():
    leg = make_leg(**ORTHOSIS_LEG_SI)
    assert leg.thigh_m == 0.35 and leg.shank_m == 0.38
    assert leg.knee_min_rad == math.radians(-130)
    assert leg.device_id == "orthosis-2014"
    assert (leg.ankle_min_rad, leg.ankle_max_rad) == (leg.device.joint("ankle").min_rad,
                                                      leg.device.joint("ankle").max_rad)


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("thigh_m", float("nan"), "finite"),
        ("thigh_m", float("inf"), "finite"),
        ("thigh_m", -0.35, "0.305..0.395 m"),
        ("thigh_m", 0.0, "0.305..0.395 m"),
        ("shank_m", 0.5, "0.325..0.42 m"),
        ("hip_max_rad", math.radians(90.0), "0..1.22173 rad"),
        ("knee_min_rad", math.radians(-150.0), "-2.26893..-0.174533 rad"),
        ("thigh_m", "0.35", "number"),
    ],
)
def test_each_bad_field_is_named_in_si_with_its_value_and_range(field, value, needle):
    with pytest.raises(InputError) as e:
        make_leg(**dict(ORTHOSIS_LEG_SI, **{field: value}))
    assert e.value.field == field
    assert needle in str(e.value)


def test_min_above_max_is_refused_naming_both_ends():
    with pytest.raises(InputError) as e:
        make_leg(**dict(ORTHOSIS_LEG_SI, hip_min_rad=math.radians(50), hip_max_rad=math.radians(40)))
    assert e.value.field == "hip_min_rad" and "hip_max_rad" in str(e.value)


def test_unknown_device_lists_the_known_ones():
    with pytest.raises(InputError) as e:
        make_leg(**ORTHOSIS_LEG_SI, device="no-such-robot")
    assert e.value.field == "device" and "orthosis-2014" in e.value.allowed


def test_sitting_posture_caps_hip_flexion_and_says_so():
    leg = make_leg(**dict(SIM_LEG_SI, hip_min_rad=0.0, hip_max_rad=math.radians(80)),
                   device="llr-ro-2018", posture="sitting")
    assert leg.hip_max_effective_rad == pytest.approx(math.radians(70))
    assert leg.hip_capped and leg.hip_cap_rad == pytest.approx(math.radians(70))
    lying = make_leg(**dict(SIM_LEG_SI, hip_min_rad=0.0, hip_max_rad=math.radians(80)),
                     device="llr-ro-2018", posture="lying")
    assert not lying.hip_capped and lying.hip_max_effective_rad == pytest.approx(math.radians(80))


def test_a_posture_that_leaves_no_hip_range_is_refused():
    with pytest.raises(InputError) as e:
        make_leg(**dict(ORTHOSIS_LEG_SI, hip_min_rad=math.radians(30)),
                 backrest_rad=math.radians(100), safety_angle_rad=math.radians(75))
    assert e.value.field == "hip_min_rad"


def test_a_hip_cap_equal_to_the_hip_minimum_is_refused_though_radians_differ_by_an_ulp():
    """110 - 40 deg and 70 deg differ in the last bit once in radians: a cap at the hip
    minimum leaves no hip range and is refused, as it was in degrees."""
    r = math.radians
    for back, safety, lo in ((110, 40, 70), (119, 40, 79), (100.5, 30.25, 70.25)):
        with pytest.raises(InputError) as e:
            make_leg(**dict(SIM_LEG_SI, hip_min_rad=r(lo), hip_max_rad=r(lo + 1)),
                     backrest_rad=r(back), safety_angle_rad=r(safety), device="llr-ro-2018")
        assert e.value.field == "hip_min_rad"


def test_a_user_device_file_adds_a_device(tmp_path):
    src = (load_devices()["orthosis-2014"].raw)
    import json

    raw = json.loads(json.dumps(dict(src), default=lambda o: dict(o) if hasattr(o, "keys") else list(o)))
    raw["id"] = "clinic-custom"
    raw["thigh_mm"] = {"min": 300, "max": 500}
    (tmp_path / "custom.json").write_text(json.dumps(raw))
    devs = load_devices(tmp_path)
    assert "clinic-custom" in devs and "orthosis-2014" in devs
    leg = make_leg(**dict(ORTHOSIS_LEG_SI, thigh_m=0.48), device=devs["clinic-custom"])
    assert leg.thigh_m == pytest.approx(0.48)


@settings(max_examples=60, deadline=None)
@given(legs(), st.integers(0, 2**32 - 1))
def test_ik_inverts_fk_on_the_flexed_branch(leg, seed):
    rng = np.random.default_rng(seed)
    h = rng.uniform(*leg.hip_range_rad, 500)
    k = rng.uniform(*leg.knee_range_rad, 500)
    p = forward_kinematics(leg, h, k)
    h2, k2, ok = inverse_kinematics(leg, p)
    assert ok.all()
    np.testing.assert_allclose(forward_kinematics(leg, h2, k2), p, atol=1e-12)
    np.testing.assert_allclose(k2, k, atol=1e-6)
    np.testing.assert_allclose(h2, h, atol=1e-6)


def test_ik_marks_points_beyond_reach_and_gives_nan():
    leg = make_leg(**ORTHOSIS_LEG_SI)
    h, k, ok = inverse_kinematics(leg, np.array([[2.0, 0.0], [0.0, 0.0], [0.5, 0.2]]))
    assert ok.tolist() == [False, False, True]
    assert np.isnan(h[:2]).all() and np.isnan(k[:2]).all()


def test_fk_accepts_arrays_of_any_shape_and_length():
    leg = make_leg(**ORTHOSIS_LEG_SI)
    assert forward_kinematics(leg, 0.1, -0.5).shape == (2,)
    assert forward_kinematics(leg, np.zeros((3, 4)), np.zeros((3, 4))).shape == (3, 4, 2)
    assert forward_kinematics(leg, np.zeros(0), np.zeros(0)).shape == (0, 2)
    assert inverse_kinematics(leg, np.zeros((0, 2)))[0].shape == (0,)


def test_a_posture_cap_equal_to_the_entered_hip_maximum_does_not_cap_it():
    """Backrest 120 minus safety 40 is 80 deg: in radians 1e-14 below the entered 80 deg,
    which used to be reported as a cap (with a warning note) though nothing changed (the
    note itself: tests/app/test_convert.py)."""
    leg = make_leg(thigh_m=0.4, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(80),
                   knee_min_rad=math.radians(-120), knee_max_rad=math.radians(-10), device="llr-ro-2018",
                   posture="sitting", backrest_rad=math.radians(120), safety_angle_rad=math.radians(40))
    assert not leg.hip_capped
    assert leg.hip_max_effective_rad == leg.hip_max_rad
    lower = make_leg(thigh_m=0.4, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(80),
                     knee_min_rad=math.radians(-120), knee_max_rad=math.radians(-10), device="llr-ro-2018",
                     posture="sitting", backrest_rad=math.radians(119.9), safety_angle_rad=math.radians(40))
    assert lower.hip_capped and lower.hip_cap_rad == pytest.approx(math.radians(79.9))


def test_a_leg_prints_readably_in_a_test_report():
    """A failing property test prints its Leg: the device by its id, not its whole file
    (hypothesis' printer once showed ``leg=,``)."""
    from hypothesis.vendor.pretty import pretty

    leg = make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
                   knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10))
    for text in (repr(leg), pretty(leg)):
        assert "device=Device(id='orthosis-2014')" in text and "thigh_m=0.35" in text
        assert len(text) < 800, len(text)
