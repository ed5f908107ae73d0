"""Smoothing of drawn waypoints (seed 001, arbitrary curve mode): robot.plans.freeform."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import polynomial as P
from numpy.testing import assert_allclose, assert_array_equal
from scipy.interpolate import CubicSpline

from robot.errors import InputError
from robot.plans.freeform import MAX_SAMPLES, make_freeform, sample_times

# -- helpers ---------------------------------------------------------------------------


def piece(curve, j: int, tau: float, order: int = 0) -> np.ndarray:
    """The order-th derivative of piece j at local time tau, from its coefficients."""
    c = curve.coefficients[j]  # (6, 2), ascending powers
    if order:
        c = P.polyder(c, order, axis=0)
    return P.polyval(tau, c).T if c.ndim == 2 else P.polyval(tau, c)


def left_right(curve, i: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Left and right limits of the order-th derivative at knot i."""
    h = curve.knots_s[i] - curve.knots_s[i - 1]
    return piece(curve, i - 1, h, order), piece(curve, i, 0.0, order)


def polyline(seed: int, n: int, closed: bool = False) -> np.ndarray:
    """A drawn-looking polyline: steps of 5..60 mm in random directions."""
    rng = np.random.default_rng(seed)
    ang = rng.uniform(-math.pi, math.pi, n)
    length = rng.uniform(0.005, 0.06, n)
    pts = np.cumsum(np.stack([length * np.cos(ang), length * np.sin(ang)], 1), 0)
    pts += [0.5, -0.4]
    if closed:  # a wobbly loop so the closing chord is not degenerate
        th = np.linspace(0, 2 * math.pi, n, endpoint=False)
        pts = np.stack([0.5 + 0.1 * np.cos(th), -0.4 + 0.08 * np.sin(th)], 1)
        pts += rng.uniform(-0.01, 0.01, pts.shape)
    return pts


@st.composite
def waypoints(draw, min_n=2, max_n=12, closed=False):
    n = draw(st.integers(min_n, max_n))
    steps = draw(st.lists(
        st.tuples(st.floats(0.002, 0.2), st.floats(-math.pi, math.pi)),
        min_size=n - 1, max_size=n - 1))
    pts = [np.array([0.5, -0.4])]
    for length, ang in steps:
        pts.append(pts[-1] + length * np.array([math.cos(ang), math.sin(ang)]))
    pts = np.array(pts)
    if closed:
        from hypothesis import assume

        assume(np.linalg.norm(pts[-1] - pts[0]) > 0.002)
    return pts


durations = st.floats(0.5, 120.0)

# -- open curves -----------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(waypoints(), durations)
def test_an_open_curve_passes_through_every_waypoint_at_its_knot_time(pts, T):
    c = make_freeform(pts, T)
    p, _, _ = c.evaluate(c.knots_s)
    assert_allclose(p, pts, atol=1e-12)
    for j in range(c.n_segments):  # both ends of every piece, from its coefficients
        h = c.knots_s[j + 1] - c.knots_s[j]
        assert_allclose(piece(c, j, 0.0), pts[j], atol=1e-12)
        assert_allclose(piece(c, j, h), pts[j + 1], atol=1e-11)


@settings(max_examples=60, deadline=None)
@given(waypoints(min_n=3), durations)
def test_position_velocity_and_acceleration_are_continuous_at_every_inner_waypoint(pts, T):
    c = make_freeform(pts, T)
    for i in range(1, len(pts) - 1):
        for order in range(3):
            lo, hi = left_right(c, i, order)
            scale = 1.0 + np.abs(hi).max()
            assert_allclose(lo, hi, rtol=1e-9, atol=1e-9 * scale, err_msg=f"knot {i} d{order}")


@settings(max_examples=60, deadline=None)
@given(waypoints(), durations)
def test_an_open_curve_starts_and_ends_with_zero_velocity_and_acceleration(pts, T):
    c = make_freeform(pts, T)
    _, v, a = c.evaluate([0.0, T])
    vscale = 1e-12 * (1.0 + np.abs(c.evaluate(np.linspace(0, T, 50))[1]).max())
    assert_allclose(v, 0.0, atol=vscale)
    assert_allclose(a, 0.0, atol=vscale * 10 / T + 1e-12)


def test_end_pieces_are_quartic_and_inner_pieces_cubic():
    pts = polyline(1, 9)
    c = make_freeform(pts, 12.0)
    assert_array_equal(c.degrees, [4, 3, 3, 3, 3, 3, 3, 4])
    k = c.knots_s
    mid = 0.5 * (k[:-1] + k[1:])
    d4 = c.derivative(mid, 4)
    assert np.all(np.abs(d4[[0, -1]]).max(axis=1) > 0)  # a true quartic at each end
    assert_array_equal(d4[1:-1], 0.0)  # cubic inside: 4th derivative zero
    assert_array_equal(c.derivative(np.linspace(0, 12.0, 101), 5), 0.0)
    # the jerk of a cubic piece is constant
    for j in range(1, c.n_segments - 1):
        jerk = c.derivative(np.linspace(k[j], k[j + 1], 7)[1:-1], 3)
        assert_allclose(jerk, np.broadcast_to(jerk[0], jerk.shape), rtol=1e-10, atol=1e-12)


def test_three_waypoints_give_two_quartics_and_two_give_one_rest_to_rest_quintic():
    c3 = make_freeform([[0.4, -0.4], [0.5, -0.35], [0.55, -0.45]], 3.0)
    assert_array_equal(c3.degrees, [4, 4])
    c2 = make_freeform([[0.4, -0.4], [0.5, -0.3]], 2.0)
    assert_array_equal(c2.degrees, [5])
    t = np.linspace(0.0, 2.0, 41)
    u = t / 2.0
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p, v, a = c2.evaluate(t)
    assert_allclose(p, np.array([0.4, -0.4]) + s[:, None] * [0.1, 0.1], atol=1e-15)
    assert_allclose(v, (30 * u**2 * (1 - u) ** 2 / 2.0)[:, None] * [0.1, 0.1], atol=1e-15)


def dense_reference(pts: np.ndarray, T: float) -> np.ndarray:
    """Brute force: all 4N-2 coefficients per axis from all conditions, one dense solve."""
    n = len(pts)
    chord = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    knots = T * np.concatenate([[0], np.cumsum(chord)]) / chord.sum()
    h = np.diff(knots)
    deg = [4] + [3] * (n - 3) + [4]
    offs = np.concatenate([[0], np.cumsum([d + 1 for d in deg])])
    m = offs[-1]
    assert m == 4 * n - 2

    def row(j, tau, order):
        r = np.zeros(m)
        for k in range(order, deg[j] + 1):
            r[offs[j] + k] = math.perm(k, order) * tau ** (k - order)
        return r

    A, B = [], []
    for j in range(n - 1):  # interpolation
        A += [row(j, 0.0, 0), row(j, h[j], 0)]
        B += [pts[j], pts[j + 1]]
    for i in range(1, n - 1):  # C1, C2
        for order in (1, 2):
            A.append(row(i - 1, h[i - 1], order) - row(i, 0.0, order))
            B.append(np.zeros(2))
    for order in (1, 2):  # rest at both ends
        A += [row(0, 0.0, order), row(n - 2, h[-1], order)]
        B += [np.zeros(2), np.zeros(2)]
    x = np.linalg.solve(np.array(A), np.array(B))
    out = np.zeros((n - 1, 6, 2))
    for j in range(n - 1):
        out[j, : deg[j] + 1] = x[offs[j]: offs[j + 1]]
    return out


@pytest.mark.parametrize("n", [3, 4, 5, 7, 12])
def test_the_banded_solve_equals_a_dense_solve_of_all_4n_minus_2_conditions(n):
    pts = polyline(n, n)
    c = make_freeform(pts, 7.0)
    ref = dense_reference(pts, 7.0)
    h = np.diff(c.knots_s)[:, None, None] ** np.arange(6)[None, :, None]
    assert_allclose(c.coefficients * h, ref * h, atol=1e-11)  # coefficient * h^k: metres


def test_knot_times_are_allocated_by_chord_length():
    pts = np.array([[0.0, 0.0], [0.03, 0.04], [0.03, 0.14], [0.33, 0.14]])  # 50, 100, 300 mm
    c = make_freeform(pts, 9.0)
    assert_allclose(c.knots_s, [0.0, 1.0, 3.0, 9.0], rtol=1e-14)
    cl = make_freeform(np.array([[0, 0], [0.3, 0], [0.3, 0.4]]), 6.0, closed=True)
    assert_allclose(cl.knots_s, [0.0, 1.5, 3.5, 6.0], rtol=1e-14)  # 300, 400, 500 mm


def test_evenly_spaced_collinear_waypoints_stay_on_their_line():
    x = np.linspace(0.3, 0.6, 8)
    pts = np.stack([x, -0.2 + 0.5 * x], 1)
    c = make_freeform(pts, 5.0)
    p, v, a = c.evaluate(np.linspace(0, 5, 501))
    assert_allclose(p[:, 1], -0.2 + 0.5 * p[:, 0], atol=1e-14)
    assert_allclose(v[:, 1], 0.5 * v[:, 0], atol=1e-14)


@settings(max_examples=40, deadline=None)
@given(waypoints(min_n=2, max_n=8), durations, st.booleans())
def test_analytic_derivatives_match_finite_differences(pts, T, closed):
    if closed and len(pts) < 3:
        pts = np.vstack([pts, pts[-1] + [0.0, 0.05]])
    if closed and np.linalg.norm(pts[-1] - pts[0]) < 0.002:
        return
    c = make_freeform(pts, T, closed=closed)
    k = c.knots_s
    t = np.concatenate([np.linspace(k[j], k[j + 1], 5)[1:-1] for j in range(len(k) - 1)])
    h = 1e-6 * T
    p1, v1, _ = c.evaluate(t + h)
    p0, v0, _ = c.evaluate(t - h)
    _, v, a = c.evaluate(t)
    vs = np.abs(v).max() + 1e-9
    assert_allclose((p1 - p0) / (2 * h), v, atol=1e-6 * vs)
    assert_allclose((v1 - v0) / (2 * h), a, atol=1e-6 * (np.abs(a).max() + vs / T))


def test_an_open_curve_rests_at_its_end_points_outside_its_duration():
    pts = polyline(3, 5)
    c = make_freeform(pts, 4.0)
    p, v, a = c.evaluate([-1.0, 5.0])
    assert_allclose(p, pts[[0, -1]], atol=1e-12)
    assert_allclose(v, 0.0, atol=1e-12)
    assert_allclose(a, 0.0, atol=1e-12)


# -- closed curves ---------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(waypoints(min_n=3, closed=True), durations)
def test_a_closed_curve_passes_through_every_waypoint_and_is_periodic_c2(pts, T):
    c = make_freeform(pts, T, closed=True)
    assert c.n_segments == len(pts)
    p, _, _ = c.evaluate(c.knots_s[:-1])
    assert_allclose(p, pts, atol=1e-12)
    h_last = c.knots_s[-1] - c.knots_s[-2]
    for order in range(3):  # at t = T (end of the last piece) and t = 0 (first piece)
        end = piece(c, c.n_segments - 1, h_last, order)
        start = piece(c, 0, 0.0, order)
        scale = 1.0 + np.abs(start).max()
        assert_allclose(end, start, rtol=1e-9, atol=1e-9 * scale)
        for i in range(1, c.n_segments):
            lo, hi = left_right(c, i, order)
            assert_allclose(lo, hi, rtol=1e-9, atol=1e-9 * (1.0 + np.abs(hi).max()))
    assert_array_equal(c.degrees <= 3, True)


@pytest.mark.parametrize("n", [3, 4, 9, 40])
def test_a_closed_curve_equals_scipys_periodic_cubic_spline(n):
    pts = polyline(n, n, closed=True)
    c = make_freeform(pts, 10.0, closed=True)
    ref = CubicSpline(c.knots_s, np.vstack([pts, pts[:1]]), bc_type="periodic")
    t = np.linspace(0.0, 10.0, 2001)
    p, v, a = c.evaluate(t)
    assert_allclose(p, ref(t), atol=1e-13)
    assert_allclose(v, ref(t, 1), atol=1e-12)
    assert_allclose(a, ref(t, 2), atol=1e-11)


def test_a_closed_curve_repeats_outside_its_duration():
    c = make_freeform(polyline(5, 6, closed=True), 3.0, closed=True)
    t = np.linspace(0.1, 2.9, 13)
    for k in (-2, 1, 3):
        for x, y in zip(c.evaluate(t), c.evaluate(t + 3.0 * k), strict=True):
            assert_allclose(x, y, atol=1e-12)


# -- scale, copies, sampling -----------------------------------------------------------


@pytest.mark.parametrize("closed", [False, True])
def test_a_thousand_waypoints_are_smoothed_through_every_waypoint(closed):
    """How fast is a benchmark's figure (``python -m bench plans``), not a test's."""
    pts = polyline(7, 1000, closed=closed)
    c = make_freeform(pts, 120.0, closed=closed)
    t, p, v, a = c.sample(100)
    assert_allclose(c.evaluate(c.knots_s[: len(pts)])[0], pts, atol=1e-12)
    assert np.isfinite(a).all()


def test_the_callers_array_is_copied_and_every_output_is_read_only():
    pts = polyline(2, 6)
    c = make_freeform(pts, 5.0)
    before = c.evaluate([1.0])[0].copy()
    pts[:] = 0.0
    assert_allclose(c.evaluate([1.0])[0], before)
    for arr in (c.waypoints_m, c.knots_s, c.coefficients, *c.sample(50)):
        assert not arr.flags.writeable
    with pytest.raises(ValueError):
        c.coefficients[0, 0, 0] = 1.0


def test_samples_cover_both_ends_no_farther_apart_than_one_over_sample_hz():
    t = sample_times(2.0, 100)
    assert len(t) == 201 and t[0] == 0.0 and t[-1] == 2.0
    assert_allclose(np.diff(t), 0.01, rtol=1e-12)
    t = sample_times(2.005, 100)
    assert t[-1] == 2.005 and np.diff(t).max() <= 0.01 + 1e-15
    c = make_freeform(polyline(4, 4), 2.0)
    ts, p, v, a = c.sample(100)
    assert p.shape == v.shape == a.shape == (201, 2)


def test_too_many_samples_are_refused_naming_sample_hz():
    c = make_freeform(polyline(4, 4), 3600.0)
    with pytest.raises(InputError) as e:
        c.sample(1000)
    assert e.value.field == "sample_hz"
    assert str(MAX_SAMPLES - 1) in e.value.allowed
    with pytest.raises(InputError) as e:
        sample_times(1.0, 0.0)
    assert e.value.field == "sample_hz"


GOOD = [[0.4, -0.4], [0.45, -0.35], [0.5, -0.42]]


@pytest.mark.parametrize(
    "waypoints, duration, closed, field, needle",
    [
        ([[0.4, -0.4]], 2.0, False, "waypoints_m", "2.."),
        ([], 2.0, False, "waypoints_m", "2.."),
        ([[0.4, -0.4], [0.5, -0.4]], 2.0, True, "waypoints_m", "3.."),
        ([[0.4, -0.4, 0.0], [0.5, -0.4, 0.0]], 2.0, False, "waypoints_m", "shape"),
        ([0.4, -0.4, 0.5], 2.0, False, "waypoints_m", "shape"),
        ([[0.4, -0.4], [0.5]], 2.0, False, "waypoints_m", "pairs"),
        ([["a", "b"], [0.5, 0.1]], 2.0, False, "waypoints_m", "pairs"),
        ([["0.4", "-0.4"], ["0.5", "0.1"]], 2.0, False, "waypoints_m", "pairs"),
        ([[True, False], [False, True]], 2.0, False, "waypoints_m", "pairs"),
        ([[0.4, -0.4], [math.nan, 0.1], [0.5, 0.1]], 2.0, False, "waypoints_m[1]", "finite"),
        ([[0.4, -0.4], [0.5, math.inf]], 2.0, False, "waypoints_m[1]", "finite"),
        ([[0.4, -0.4], [50.0, 0.0]], 2.0, False, "waypoints_m[1]", "10 m"),
        ([[0.4, -0.4], [0.4, -0.4], [0.5, 0.1]], 2.0, False, "waypoints_m[1]", "repeats"),
        ([[0.4, -0.4], [0.5, 0.1], [0.5, 0.1]], 2.0, False, "waypoints_m[2]", "repeats"),
        (GOOD + [GOOD[0]], 2.0, True, "waypoints_m[3]", "do not repeat the first"),
        (GOOD, 0.0, False, "duration_s", "0.1 <= duration_s"),
        (GOOD, -1.0, False, "duration_s", "0.1 <= duration_s"),
        (GOOD, math.nan, False, "duration_s", "finite"),
        (GOOD, math.inf, True, "duration_s", "finite"),
        (GOOD, 1e5, False, "duration_s", "3600"),
        (GOOD, "2", False, "duration_s", "number"),
        (GOOD, 2.0, "yes", "closed", "boolean"),
    ],
)
def test_bad_input_raises_input_error_naming_the_field(waypoints, duration, closed, field,
                                                       needle):
    with pytest.raises(InputError) as e:
        make_freeform(waypoints, duration, closed=closed)
    assert e.value.field == field
    assert needle in str(e.value)
    e.value.to_dict()  # serialisable without NaN floats
