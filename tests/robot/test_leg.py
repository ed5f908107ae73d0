import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robot import InputError, forward_kinematics, inverse_kinematics, make_leg
from robot.devices import load_devices
from tests.conftest import ORTHOSIS_LEG, SIM_LEG
from tests.strategies import legs


def test_a_valid_profile_is_converted_to_si_once():
    leg = make_leg(**ORTHOSIS_LEG)
    assert leg.thigh_m == pytest.approx(0.35)
    assert leg.knee_min_rad == pytest.approx(math.radians(-130))
    assert leg.device_id == "orthosis-2014"
    assert leg.to_mm_deg()["shank_mm"] == pytest.approx(380)


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("thigh_mm", float("nan"), "finite"),
        ("thigh_mm", float("inf"), "finite"),
        ("thigh_mm", -350.0, "305..395"),
        ("thigh_mm", 0.0, "305..395"),
        ("shank_mm", 500.0, "325..420"),
        ("hip_max_deg", 90.0, "0..70"),
        ("knee_min_deg", -150.0, "-130..-10"),
        ("thigh_mm", "350", "number"),
    ],
)
def test_each_bad_field_is_named_with_its_value_and_range(field, value, needle):
    with pytest.raises(InputError) as e:
        make_leg(**dict(ORTHOSIS_LEG, **{field: value}))
    assert e.value.field == field
    assert needle in str(e.value)


def test_min_above_max_is_refused_naming_both_ends():
    with pytest.raises(InputError) as e:
        make_leg(**dict(ORTHOSIS_LEG, hip_min_deg=50, hip_max_deg=40))
    assert e.value.field == "hip_min_deg" and "hip_max_deg" in str(e.value)


def test_unknown_device_lists_the_known_ones():
    with pytest.raises(InputError) as e:
        make_leg(**ORTHOSIS_LEG, device="no-such-robot")
    assert e.value.field == "device" and "orthosis-2014" in e.value.allowed


def test_sitting_posture_caps_hip_flexion_and_says_so():
    leg = make_leg(**dict(SIM_LEG, hip_min_deg=0, hip_max_deg=80), device="llr-ro-2018",
                   posture="sitting")
    assert leg.hip_max_effective_rad == pytest.approx(math.radians(70))
    assert leg.hip_capped and "caps hip flexion at 70" in leg.posture_note()
    lying = make_leg(**dict(SIM_LEG, hip_min_deg=0, hip_max_deg=80), device="llr-ro-2018",
                     posture="lying")
    assert not lying.hip_capped and lying.hip_max_effective_rad == pytest.approx(math.radians(80))


def test_a_posture_that_leaves_no_hip_range_is_refused():
    with pytest.raises(InputError) as e:
        make_leg(**dict(ORTHOSIS_LEG, hip_min_deg=30), backrest_deg=100, safety_angle_deg=75)
    assert e.value.field == "hip_min_deg"


def test_a_user_device_file_adds_a_device(tmp_path):
    src = (load_devices()["orthosis-2014"].raw)
    import json

    raw = json.loads(json.dumps(dict(src), default=lambda o: dict(o) if hasattr(o, "keys") else list(o)))
    raw["id"] = "clinic-custom"
    raw["thigh_mm"] = {"min": 300, "max": 500}
    (tmp_path / "custom.json").write_text(json.dumps(raw))
    devs = load_devices(tmp_path)
    assert "clinic-custom" in devs and "orthosis-2014" in devs
    leg = make_leg(**dict(ORTHOSIS_LEG, thigh_mm=480), device=devs["clinic-custom"])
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
    leg = make_leg(**ORTHOSIS_LEG)
    h, k, ok = inverse_kinematics(leg, np.array([[2.0, 0.0], [0.0, 0.0], [0.5, 0.2]]))
    assert ok.tolist() == [False, False, True]
    assert np.isnan(h[:2]).all() and np.isnan(k[:2]).all()


def test_fk_accepts_arrays_of_any_shape_and_length():
    leg = make_leg(**ORTHOSIS_LEG)
    assert forward_kinematics(leg, 0.1, -0.5).shape == (2,)
    assert forward_kinematics(leg, np.zeros((3, 4)), np.zeros((3, 4))).shape == (3, 4, 2)
    assert forward_kinematics(leg, np.zeros(0), np.zeros(0)).shape == (0, 2)
    assert inverse_kinematics(leg, np.zeros((0, 2)))[0].shape == (0,)


def test_a_posture_cap_equal_to_the_entered_hip_maximum_does_not_cap_it():
    """Backrest 120 minus safety 40 is 80 deg: in radians 1e-14 below the entered 80 deg,
    which used to be reported as a cap (with a warning note) though nothing changed."""
    leg = make_leg(thigh_mm=400, shank_mm=380, hip_min_deg=0, hip_max_deg=80,
                   knee_min_deg=-120, knee_max_deg=-10, device="llr-ro-2018",
                   posture="sitting", backrest_deg=120, safety_angle_deg=40)
    assert not leg.hip_capped
    assert leg.posture_note() is None
    assert leg.hip_max_effective_rad == leg.hip_max_rad
    lower = make_leg(thigh_mm=400, shank_mm=380, hip_min_deg=0, hip_max_deg=80,
                     knee_min_deg=-120, knee_max_deg=-10, device="llr-ro-2018",
                     posture="sitting", backrest_deg=119.9, safety_angle_deg=40)
    assert lower.hip_capped and "79.9" in lower.posture_note()


def test_a_leg_prints_readably_in_a_test_report():
    """A failing property test prints its Leg: the device by its id, not its whole file
    (hypothesis' printer once showed ``leg=,``)."""
    from hypothesis.vendor.pretty import pretty

    leg = make_leg(thigh_mm=350, shank_mm=380, hip_min_deg=0, hip_max_deg=70,
                   knee_min_deg=-130, knee_max_deg=-10)
    for text in (repr(leg), pretty(leg)):
        assert "device=Device(id='orthosis-2014')" in text and "thigh_m=0.35" in text
        assert len(text) < 800, len(text)
