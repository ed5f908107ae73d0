"""The REST boundary of the ESCM mechanisms and their designs (app/convert_escm.py): mm
and deg in, SI mechanisms out, errors naming the REST fields; the design's REST shape."""

from __future__ import annotations

import math

import pytest

from app.convert_escm import (
    HIP_BOUNDS_MM_DEG,
    KNEE_BOUNDS_MM_DEG,
    design_to_dict,
    hip_bounds,
    hip_from_mm_deg,
    hip_to_mm_deg,
    knee_bounds,
    knee_from_mm_deg,
    knee_to_mm_deg,
)
from robot.design.escm import HIP_BOUNDS, KNEE_BOUNDS, optimise_hip, optimise_knee
from robot.errors import InputError
from robot.escm import HipESCM, KneeESCM

HIP_OPT = HipESCM(0.150, 0.158, 0.200, math.radians(150.0))
KNEE_OPT = KneeESCM(0.094, 0.077, math.radians(66.0))


@pytest.mark.parametrize("build, field", [
    (lambda: hip_from_mm_deg(a1_mm=150, b1_mm=158, r1_mm=200, beta1_deg=100), "beta1_deg"),
    (lambda: hip_from_mm_deg(a1_mm=150, b1_mm=158, r1_mm=0, beta1_deg=150), "r1_mm"),
    (lambda: knee_from_mm_deg(a2_mm=500, b2_mm=77, beta2_deg=66), "a2_mm"),
    (lambda: knee_from_mm_deg(a2_mm=94, b2_mm=77, beta2_deg=66, c2_mm=-1), "c2_mm"),
])
def test_rest_unit_builders_name_the_rest_fields_in_their_errors(build, field):
    with pytest.raises(InputError) as e:
        build()
    assert e.value.field == field


def test_mm_deg_helpers_round_trip():
    assert hip_from_mm_deg(**hip_to_mm_deg(HIP_OPT)) == HIP_OPT
    assert knee_from_mm_deg(**knee_to_mm_deg(KNEE_OPT)) == KNEE_OPT


def test_design_results_have_the_rest_shape_in_mm_and_deg():
    hip = optimise_hip(seed=0, iterations=200)
    h = design_to_dict(hip)
    assert set(h["design"]) == {"a1_mm", "b1_mm", "r1_mm", "beta1_deg"}
    assert h["objective_mm"] == pytest.approx(hip.objective_m * 1e3)
    assert h["feasible"] is True and "d1_min_mm" in h["margins"]
    assert len(h["history"]) == 200 and h["history"][-1] == pytest.approx(h["objective_mm"])
    for key, (lo, hi) in HIP_BOUNDS_MM_DEG.items():
        assert lo - 1e-9 <= h["design"][key] <= hi + 1e-9
    k = design_to_dict(optimise_knee(seed=0, iterations=200))
    assert set(k["design"]) == {"a2_mm", "b2_mm", "beta2_deg"}
    assert set(k["margins"]) == {"d2_min_mm", "d2_max_mm", "screw_min_mm", "screw_max_mm",
                                 "lever_min_mm"}
    for key, (lo, hi) in KNEE_BOUNDS_MM_DEG.items():
        assert lo - 1e-9 <= k["design"][key] <= hi + 1e-9


def test_the_default_boxes_are_the_seeds_in_si():
    assert hip_bounds().tobytes() == HIP_BOUNDS.tobytes()
    assert knee_bounds().tobytes() == KNEE_BOUNDS.tobytes()


def test_bounds_can_be_narrowed_in_mm_and_deg():
    r = optimise_hip(seed=0, iterations=100, bounds=hip_bounds({"beta1_deg": [140, 145]}))
    assert 140 - 1e-9 <= math.degrees(r.mechanism.beta1_rad) <= 145 + 1e-9
    k = optimise_knee(seed=0, iterations=60, bounds=knee_bounds({"a2_mm": (90, 95)}))
    assert 0.090 - 1e-12 <= k.mechanism.a2_m <= 0.095 + 1e-12


@pytest.mark.parametrize("bounds, field", [
    ({"c1_mm": [1, 2]}, "bounds.c1_mm"),
    ({"a1_mm": [200, 150]}, "bounds.a1_mm"),
    ({"beta1_deg": [100, 150]}, "bounds.beta1_deg"),
    ({"a1_mm": "wide"}, "bounds.a1_mm"),
])
def test_bad_hip_bounds_are_refused_by_field(bounds, field):
    with pytest.raises(InputError) as e:
        hip_bounds(bounds)
    assert e.value.field == field


def test_bad_knee_bounds_are_refused_by_field():
    with pytest.raises(InputError) as e:
        knee_bounds({"a2_mm": [80, 500]})
    assert e.value.field == "bounds.a2_mm"
