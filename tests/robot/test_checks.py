"""robot._checks, the one input toolkit: bounds, open and closed ends, what counts as a number,
and the allowed range each refusal names."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot import _checks as c
from robot.errors import InputError, Units


def refusal(fn, *args, **kw) -> InputError:
    with pytest.raises(InputError) as info:
        fn(*args, **kw)
    return info.value


@pytest.mark.parametrize("value", [True, False, np.bool_(True), "1", None, [1.0], 1j])
def test_a_bool_a_string_or_a_list_is_not_a_number(value):
    err = refusal(c.number, "x", value, lo=0.0, hi=2.0)
    assert err.field == "x" and err.reason.startswith("x must be a number")
    assert err.allowed == "0 <= x <= 2"


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_nan_and_infinity_are_refused_as_not_finite(value):
    err = refusal(c.number, "x", value)
    assert "must be finite" in err.reason and err.allowed == "a finite number"
    assert not math.isfinite(err.value)


@pytest.mark.parametrize("value", [np.float32(1.5), np.float64(1.5), np.int64(1), np.int8(2), 1, 1.5])
def test_numpy_scalars_and_python_numbers_are_accepted_as_floats(value):
    out = c.number("x", value, lo=0.0, hi=2.0)
    assert type(out) is float and out == float(value)


def test_closed_ends_accept_the_bound_and_open_ends_refuse_it():
    assert c.number("x", 0.0, lo=0.0, hi=1.0) == 0.0
    assert c.number("x", 1.0, lo=0.0, hi=1.0) == 1.0
    assert refusal(c.number, "x", 0.0, lo=0.0, hi=1.0, lo_open=True).allowed == "0 < x <= 1"
    assert refusal(c.number, "x", 1.0, lo=0.0, hi=1.0, hi_open=True).allowed == "0 <= x < 1"
    assert c.number("x", 1e-12, lo=0.0, hi=1.0, lo_open=True) == 1e-12


def test_a_value_just_beyond_either_bound_is_refused_with_the_value_given():
    for v in (np.nextafter(1.0, 2.0), np.nextafter(-1.0, -2.0)):
        err = refusal(c.number, "x", v, lo=-1.0, hi=1.0, unit="m")
        assert err.value == v and err.allowed == "-1 <= x <= 1 m"
        assert err.reason == f"x = {v:g} m is out of range"


def test_an_si_error_is_written_again_in_a_callers_names_and_units():
    assert c.number("r_m", 0.25, lo=0.0, hi=0.5, lo_open=True, unit="m") == 0.25
    err = refusal(c.number, "r_m", 0.6, lo=0.0, hi=0.5, lo_open=True, unit="m")
    assert err.allowed == "0 < r_m <= 0.5 m" and err.value == 0.6
    shown = err.shown_in(Units({"r_m": "r_mm"}, {"m": ("mm", 1e3)}))
    assert shown.field == "r_mm" and shown.value == 600.0
    assert str(shown) == "r_mm = 600 mm is out of range; allowed: 0 < r_mm <= 500 mm"
    nan = refusal(c.number, "r_m", math.nan, lo=0.0, hi=0.5, unit="m")
    assert str(nan.shown_in(Units({"r_m": "r_mm"}, {"m": ("mm", 1e3)}))) == \
        "r_mm must be finite, got NaN; allowed: 0 <= r_mm <= 500 mm"


def test_one_sided_bounds_are_written_as_a_finite_number_beyond_the_bound():
    assert refusal(c.number, "c1", -1.0, lo=0.0).allowed == "a finite number >= 0"
    assert refusal(c.number, "r", 0.0, lo=0.0, lo_open=True).allowed == "a finite number > 0"
    assert refusal(c.number, "t", 5.0, hi=4.0, unit="s").allowed == "a finite number <= 4 s"
    assert c.number("big", 1e300, lo=0.0) == 1e300


def test_a_span_writes_the_closed_range_the_short_way_with_its_unit_and_note():
    err = refusal(c.in_span, "thigh_mm", 400.0, 305.0, 395.0, "mm", "device thigh range")
    assert err.allowed == "305..395 mm (device thigh range)" and err.value == 400.0
    assert c.in_span("thigh_mm", 395, 305.0, 395.0, "mm") == 395.0


def test_a_count_takes_whole_numbers_in_its_range_and_refuses_the_rest():
    assert c.count("n", np.int64(3), lo=1, hi=5) == 3
    assert c.count("n", 5, lo=1) == 5
    assert refusal(c.count, "n", 0, lo=1, hi=5).allowed == "an integer 1..5"
    assert refusal(c.count, "n", 0, lo=1).allowed == "an integer >= 1"
    assert refusal(c.count, "n", 6, lo=1, hi=5).value == 6
    for bad in (True, 3.0, "3", None):
        assert "must be an integer" in refusal(c.count, "n", bad, lo=1, hi=5).reason


def test_a_count_with_integral_floats_takes_3_0_but_not_3_5_or_nan():
    assert c.count("n", 3.0, lo=1, hi=5, integral_floats=True) == 3
    for bad in (3.5, math.nan, math.inf, 0.0):
        err = refusal(c.count, "n", bad, lo=1, hi=5, integral_floats=True)
        assert err.reason.endswith("is not an integer 1..5")


def test_an_interval_needs_finite_ends_in_order():
    assert c.interval("b", 1, 2) == (1.0, 2.0)
    for lo, hi in ((2.0, 1.0), (1.0, 1.0), (math.nan, 1.0), (0.0, math.inf)):
        assert refusal(c.interval, "b", lo, hi).allowed == "finite low < high"


def test_a_finite_vector_has_its_length_and_lower_bound():
    assert c.finite_vector("kp", [1, 2, 3], length=3, lo=0.0) == (1.0, 2.0, 3.0)
    assert refusal(c.finite_vector, "kp", [1, 2], length=3, lo=0.0).allowed == "3 finite numbers >= 0"
    assert refusal(c.finite_vector, "kp", [1, -2, 3], length=3, lo=0.0).value == [1.0, -2.0, 3.0]
    assert refusal(c.finite_vector, "kp", [1, math.nan, 3], length=3).allowed == "3 finite numbers"
    assert refusal(c.finite_vector, "kp", "abc", length=3).value is None


def test_a_finite_array_keeps_its_shape_and_names_the_first_non_finite_value():
    a = c.finite_array("q", [[1, 2], [3, 4]])
    assert a.shape == (2, 2) and a.dtype == float
    assert refusal(c.finite_array, "q", [1.0, -math.inf, math.nan]).value == -math.inf
    assert refusal(c.finite_array, "q", ["a"]).allowed == "numbers"


def test_points_are_a_new_n_by_2_float_array_within_the_coordinate_limit():
    given = np.array([[0.0, 0.1], [0.2, -0.3]])
    out = c.points("p", given, min_count=2, max_count=3, max_abs=0.5, unit="m")
    assert out.dtype == float and out.shape == (2, 2) and np.array_equal(out, given)
    assert out is not given and not np.shares_memory(out, given)


@pytest.mark.parametrize("value, field, allowed", [
    ([[0.0, 0.0]], "p", "2..3 [x, y] pairs"),
    ([[0.0, 0.0]] * 4, "p", "2..3 [x, y] pairs"),
    ([[0.0, 0.0, 0.0]] * 2, "p", "2..3 [x, y] pairs"),
    ([["a", 0.0], [0.0, 0.0]], "p", "2..3 [x, y] pairs"),
    ([[True, False], [False, True]], "p", "2..3 [x, y] pairs"),
    ([[0.0, 0.0], [math.nan, 0.0]], "p[1]", "finite numbers, |x|, |y| <= 0.5 m"),
    ([[0.0, 0.0], [0.0, 0.6]], "p[1]", "|x|, |y| <= 0.5 m"),
])
def test_points_refuse_a_wrong_count_shape_type_or_coordinate_naming_the_point(value, field, allowed):
    err = refusal(c.points, "p", value, min_count=2, max_count=3, max_abs=0.5, unit="m")
    assert (err.field, err.allowed) == (field, allowed)


def test_a_point_beyond_the_limit_is_shown_in_the_callers_units():
    err = refusal(c.points, "p", [[0.0, 0.0], [0.4, 0.6]], min_count=2, max_count=3, max_abs=0.5,
                  unit="m", beyond="from the hip")
    assert err.value == [0.4, 0.6] and err.reason == "p[1] lies more than 0.5 m from the hip"
    mm = err.shown_in(Units({"p": "p_mm"}, {"m": ("mm", 1e3)}))
    assert mm.value == [400.0, 600.0] and mm.reason == "p_mm[1] lies more than 500 mm from the hip"
