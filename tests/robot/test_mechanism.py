"""The hip and knee ESCM of seed 000: published figures, geometry, inverses, statics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robot.devices import get_device
from robot.errors import InputError
from robot.escm import (
    HipESCM,
    KneeESCM,
    KneeLimits,
    extremes_on_grid,
    hip_lever_m,
    knee_screw_length_eq42_m,
    knee_screw_length_m,
)

rad = math.radians
HIP_LO, HIP_HI = 0.0, rad(70)           # seed 000 Table 2
KNEE_LO, KNEE_HI = rad(-130), rad(-10)
HIP_1DEG = np.radians(np.arange(0.0, 71.0))
KNEE_1DEG = np.radians(np.arange(-130.0, -9.0))

HIP_UNOPT = HipESCM(0.200, 0.200, 0.200, rad(150))      # Fig. 3(a)
HIP_OPT = HipESCM(0.150, 0.158, 0.200, rad(150))        # Fig. 3(b)
KNEE_UNOPT = KneeESCM(0.080, 0.060, rad(80))            # Fig. 5(a)
KNEE_OPT = KneeESCM(0.094, 0.077, rad(66))              # Fig. 5(b)


def mm2(x_m: float) -> float:
    """Metres -> mm rounded to the paper's two decimals."""
    return round(x_m * 1e3, 2)


def truncated_mm2(x_m: float) -> float:
    return math.trunc(x_m * 1e5) / 100


# -- published figures ------------------------------------------------------------------

def test_unoptimised_hip_minimum_torque_is_57_7_nm():
    exact = HIP_UNOPT.torque_range_nm(HIP_LO, HIP_HI, 1000.0)
    assert round(exact.min, 1) == 57.7
    assert round(float(HIP_UNOPT.torque_nm(HIP_1DEG, 1000.0).min()), 1) == 57.7
    assert math.degrees(exact.argmin_rad) == pytest.approx(70.0)


def test_optimised_hip_minimum_torque_is_163_55_nm():
    exact = HIP_OPT.torque_range_nm(HIP_LO, HIP_HI, 1000.0)
    assert round(exact.min, 2) == 163.55
    assert round(float(HIP_OPT.torque_nm(HIP_1DEG, 1000.0).min()), 2) == 163.55
    assert math.degrees(exact.argmin_rad) == pytest.approx(0.0)


def test_device_hip_is_the_optimised_design():
    assert HipESCM.from_device(get_device("orthosis-2014")) == HIP_OPT


def test_unoptimised_knee_d2_reaches_75_60_mm_and_its_exact_minimum_is_minus_73_765_mm():
    d2 = KNEE_UNOPT.d2_range_m(KNEE_LO, KNEE_HI)
    assert mm2(d2.max) == 75.60
    assert round(d2.min * 1e3, 3) == -73.765
    assert round(math.degrees(d2.argmin_rad), 1) == -129.3


def test_unoptimised_knee_d2_minimum_sampled_at_1_deg_prints_minus_73_74_only_truncated():
    # The paper's -73.74 mm: 1-deg sampling gives -73.7479 mm (minimum sample at
    # -129 deg), which is -73.74 truncated but -73.75 rounded.  The exact minimum is
    # -73.7647 mm at -129.335 deg.
    sampled = float(KNEE_UNOPT.d2_m(KNEE_1DEG).min())
    assert truncated_mm2(sampled) == -73.74
    assert sampled * 1e3 == pytest.approx(-73.7479, abs=1e-4)
    assert mm2(float(KNEE_UNOPT.d2_m(KNEE_1DEG).max())) == 75.60


def test_unoptimised_knee_screw_runs_from_31_47_to_193_45_mm():
    s = KNEE_UNOPT.screw_range_m(KNEE_LO, KNEE_HI)
    assert (mm2(s.min), mm2(s.max)) == (31.47, 193.45)
    sampled = KNEE_UNOPT.screw_length_m(KNEE_1DEG)
    assert (mm2(sampled.min()), mm2(sampled.max())) == (31.47, 193.45)


def test_optimised_knee_d2_runs_from_26_08_to_79_56_mm_a_range_of_53_48_mm():
    d2 = KNEE_OPT.d2_range_m(KNEE_LO, KNEE_HI)
    assert (mm2(d2.min), mm2(d2.max)) == (26.08, 79.56)
    assert mm2(d2.max - d2.min) == 53.48
    sampled = KNEE_OPT.d2_m(KNEE_1DEG)
    assert (mm2(sampled.min()), mm2(sampled.max())) == (26.08, 79.56)


def test_optimised_knee_screw_minimum_is_61_36_mm():
    assert mm2(KNEE_OPT.screw_range_m(KNEE_LO, KNEE_HI).min) == 61.36


def test_optimised_knee_screw_maximum_is_229_98_mm_where_the_paper_prints_229_99():
    # Not reproducible from the published (rounded) design: the maximum is at the end
    # of the range (-10 deg), so no sampling changes it, and eq. 29 and the corrected
    # eq. 42 agree: 229.9846 mm.  An unrounded design such as (93.9934, 77.0040,
    # 65.9925 deg), which rounds to the published one, gives every Fig. 5(b) and
    # Fig. 6(a) figure including 229.99; the paper probably plotted the optimiser's
    # unrounded output.
    s = KNEE_OPT.screw_range_m(KNEE_LO, KNEE_HI)
    assert s.max * 1e3 == pytest.approx(229.9846, abs=1e-4)
    assert math.degrees(s.argmax_rad) == pytest.approx(-10.0)
    assert mm2(s.max) == 229.98


def test_optimised_knee_torque_at_1000_n_falls_from_99_68_nm_at_minus_100_deg_to_49_03_nm():
    t100 = float(KNEE_OPT.torque_nm(rad(-100), 1000.0))
    t20 = float(KNEE_OPT.torque_nm(rad(-20), 1000.0))
    assert (round(t100, 2), round(t20, 2)) == (99.68, 49.03)
    assert round(100 * (1 - round(t20, 2) / round(t100, 2)), 2) == 50.81   # "drops 50.81%"


def test_device_knee_is_the_optimised_design_with_the_eq_27_28_limits():
    dev = get_device("orthosis-2014")
    assert KneeESCM.from_device(dev) == KNEE_OPT
    lim = KneeLimits.from_device(dev)
    assert lim.to_mm() == pytest.approx({"d2_min_mm": 15, "d2_max_mm": 80,
                                         "screw_min_mm": 60, "screw_max_mm": 230})
    assert lim == KneeLimits()


def test_optimised_knee_meets_every_size_limit_and_the_unoptimised_does_not():
    ok = KneeLimits().margins_m(KNEE_OPT, KNEE_LO, KNEE_HI)
    assert all(v >= 0 for v in ok.values()), ok
    bad = KneeLimits().margins_m(KNEE_UNOPT, KNEE_LO, KNEE_HI)
    assert bad["d2_min"] < 0 and bad["screw_min"] < 0


# -- the seed's formulas, as printed and as corrected -----------------------------------

def test_hip_lever_is_eq_6_and_the_distance_from_the_hip_to_the_screw_line():
    q = np.linspace(-1.0, 2.0, 50)
    a, b, r, beta = 0.15, 0.158, 0.2, rad(150)
    xb, yb = a + r * np.cos(beta + q), b + r * np.sin(beta + q)              # eq. 4
    eq6 = (yb * a - xb * b) / np.sqrt(xb**2 + yb**2)
    np.testing.assert_allclose(HIP_OPT.lever_m(q), eq6, rtol=1e-12)
    p = HIP_OPT.points_m(q)
    (ax, ay), (bx, by), (cx, cy) = p["A1"], p["B1"], p["C1"]
    cross = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    dist = np.abs(cross) / np.hypot(bx - ax, by - ay)
    np.testing.assert_allclose(np.abs(HIP_OPT.lever_m(q)), dist)


def test_hip_screw_length_is_eq_38():
    q = np.linspace(0, rad(70), 30)
    a, b, r, beta = 0.15, 0.158, 0.2, rad(150)
    eq38 = np.sqrt(r**2 + a**2 + b**2 + 2 * r * a * np.cos(q + beta) + 2 * r * b * np.sin(q + beta))
    np.testing.assert_allclose(HIP_OPT.screw_length_m(q), eq38, rtol=1e-12)


def test_hip_links_close_the_triangle_with_the_110_deg_angle_at_d1():
    p = HIP_OPT.points_m(rad(30))
    b = np.array([p["B1"][0], p["B1"][1]], dtype=float)
    c = np.array([p["C1"][0], p["C1"][1]], dtype=float)
    d = np.array([p["D1"][0], p["D1"][1]], dtype=float)
    assert np.linalg.norm(b - d) == pytest.approx(HIP_OPT.link_bd_m)
    assert np.linalg.norm(c - d) == pytest.approx(HIP_OPT.link_dc_m)
    u, v = b - d, c - d
    ang = math.degrees(math.acos(u @ v / np.linalg.norm(u) / np.linalg.norm(v)))
    assert ang == pytest.approx(110.0)


def test_knee_screw_length_eq_29_equals_the_corrected_eq_42_and_not_the_printed_one():
    q = np.radians(np.linspace(-130, -10, 121))
    for m in (KNEE_UNOPT, KNEE_OPT):
        a, b, beta, c = m.a2_m, m.b2_m, m.beta2_rad, m.c2_m
        p = m.points_m(q)
        eq29 = np.hypot(p["E2"][0] - p["D2"][0], p["E2"][1] - p["D2"][1])
        np.testing.assert_allclose(m.screw_length_m(q), eq29, rtol=1e-12)
        np.testing.assert_allclose(knee_screw_length_eq42_m(a, b, beta, c, q), eq29, rtol=1e-12)
        printed = np.sqrt(a**2 + c**2 + b**2 + 2 * a * c * np.cos(q) - 2 * a * b * np.cos(beta)
                          - 2 * b * c * np.cos(q - beta))
        assert np.max(np.abs(printed - eq29)) > 0.05


def test_knee_d2_is_eq_26_and_agrees_with_the_printed_eq_25_while_d2_is_left_of_e2():
    q = np.radians(np.linspace(-130, -10, 121))
    for m in (KNEE_UNOPT, KNEE_OPT):
        p = m.points_m(q)
        (xd, yd), (xe, ye), (xf, yf) = p["D2"], p["E2"], p["F2"]
        np.testing.assert_allclose(m.d2_m(q), (xf - yf) / math.sqrt(2), atol=1e-15)   # eq. 26
        assert np.all(xd < xe)
        k2 = (ye - yd) / (xe - xd)                                                    # eq. 24
        xf25 = xe - m.lead_screw_m / np.sqrt(k2**2 + 1)                                # eq. 25
        yf25 = k2 * (xf25 - xe) + ye
        np.testing.assert_allclose((xf25 - yf25) / math.sqrt(2), m.d2_m(q), atol=1e-14)
        # F2 lies on the line E2 D2, l_LS2 from E2, beyond D2
        assert np.allclose(np.hypot(xf - xe, yf - ye), m.lead_screw_m)
        assert np.all(np.hypot(xf - xe, yf - ye) > np.hypot(xd - xe, yd - ye))


def test_knee_d2_does_not_depend_on_the_thigh_length():
    q = np.radians(np.linspace(-130, -10, 25))
    other = KneeESCM(0.094, 0.077, rad(66), thigh_m=0.32)
    np.testing.assert_allclose(other.d2_m(q), KNEE_OPT.d2_m(q), atol=1e-15)
    np.testing.assert_allclose(other.screw_length_m(q), KNEE_OPT.screw_length_m(q), atol=1e-15)


# -- velocities, inverses, statics ------------------------------------------------------

def _central(f, q, h=1e-6):
    return (f(q + h) - f(q - h)) / (2 * h)


def test_hip_screw_velocity_eq_39_matches_central_differences():
    q = np.linspace(0, rad(70), 40)
    rate = 0.7
    fd = _central(HIP_OPT.screw_length_m, q) * rate
    np.testing.assert_allclose(HIP_OPT.screw_velocity_m_s(q, rate), fd, rtol=1e-7, atol=1e-12)
    a, b, r, beta = 0.15, 0.158, 0.2, rad(150)
    eq39 = (-2 * r * a * np.sin(q + beta) + 2 * r * b * np.cos(q + beta)) \
        / (2 * HIP_OPT.screw_length_m(q)) * rate
    np.testing.assert_allclose(HIP_OPT.screw_velocity_m_s(q, rate), eq39, rtol=1e-12)


def test_knee_screw_velocity_corrected_eq_43_matches_central_differences():
    q = np.radians(np.linspace(-130, -10, 40))
    rate = -1.3
    for m in (KNEE_UNOPT, KNEE_OPT):
        fd = _central(m.screw_length_m, q) * rate
        np.testing.assert_allclose(m.screw_velocity_m_s(q, rate), fd, rtol=1e-7, atol=1e-12)
        a, b, beta, c = m.a2_m, m.b2_m, m.beta2_rad, m.c2_m
        printed = (-2 * a * c * np.sin(q) + 2 * b * c * np.sin(q - beta)) \
            / (2 * m.screw_length_m(q)) * rate
        assert np.max(np.abs(printed - fd)) > 1e-3


def test_rates_from_screw_velocities_invert_the_velocity_maps():
    q = np.radians(np.linspace(5, 65, 7))
    v = HIP_OPT.screw_velocity_m_s(q, 0.4)
    np.testing.assert_allclose(HIP_OPT.hip_rate_rad_s(q, v), 0.4)
    k = np.radians(np.linspace(-125, -15, 7))
    v = KNEE_OPT.screw_velocity_m_s(k, -0.9)
    np.testing.assert_allclose(KNEE_OPT.knee_rate_rad_s(k, v), -0.9)


def test_torque_times_joint_step_equals_force_times_screw_step_virtual_work():
    F, h = 1000.0, 1e-6
    for m, q in ((HIP_OPT, np.linspace(0, rad(70), 15)),
                 (HIP_UNOPT, np.linspace(0, rad(70), 15)),
                 (KNEE_OPT, np.radians(np.linspace(-130, -10, 15))),
                 (KNEE_UNOPT, np.radians(np.linspace(-130, -10, 15)))):
        d_screw = m.screw_length_m(q + h) - m.screw_length_m(q - h)
        work_joint = m.torque_nm(q, F) * 2 * h
        np.testing.assert_allclose(work_joint, F * m.screw_sign * d_screw, rtol=1e-6)
        np.testing.assert_allclose(m.torque_nm(q, F), F * m.lever_m(q))
        np.testing.assert_allclose(m.force_n(q, m.torque_nm(q, F)), F)


def test_hip_transmission_ratio_is_eq_2_and_exceeds_377_for_the_optimised_design():
    # Seed 000 after eq. 2: r_belt = 2, d1 >= 150 mm, e = 5 mm -> ratio > 377.
    ratio = HIP_OPT.transmission_ratio(HIP_1DEG, 2, 0.005)
    np.testing.assert_allclose(ratio, 2 * math.pi * 2 * HIP_OPT.lever_m(HIP_1DEG) / 0.005)
    assert ratio.min() > 377
    assert 2 * math.pi * 2 * 0.150 / 0.005 == pytest.approx(377, abs=0.5)


def test_every_map_keeps_the_shape_of_its_input():
    q = np.radians(np.arange(12.0).reshape(3, 4) * 5)
    for f in (HIP_OPT.lever_m, HIP_OPT.screw_length_m, HIP_OPT.screw_jacobian_m_per_rad):
        assert f(q).shape == (3, 4)
    k = -q - rad(15)
    for f in (KNEE_OPT.d2_m, KNEE_OPT.screw_length_m, KNEE_OPT.lever_m):
        assert f(k).shape == (3, 4)
    assert HIP_OPT.hip_from_screw(HIP_OPT.screw_length_m(q)).shape == (3, 4)
    assert KNEE_OPT.knee_from_screw(KNEE_OPT.screw_length_m(k)).shape == (3, 4)
    assert HIP_OPT.torque_nm(q, np.array([[1.0], [2.0], [3.0]])).shape == (3, 4)
    assert np.ndim(HIP_OPT.lever_m(0.3)) == 0


# -- properties over the PSO search boxes (eq. 18 and eq. 36) ---------------------------

hip_designs = st.builds(
    lambda a, b, r, beta: HipESCM(a, b, r, beta),
    st.floats(0.15, 0.20), st.floats(0.15, 0.20), st.floats(0.15, 0.20),
    st.floats(rad(110), rad(180)))
knee_designs = st.builds(
    lambda a, b, beta: KneeESCM(a, b, beta),
    st.floats(0.08, 0.12), st.floats(0.06, 0.10), st.floats(rad(35), rad(105)))


@settings(max_examples=60, deadline=None)
@given(hip_designs, st.floats(0.02, math.pi - 0.02))
def test_hip_joint_to_screw_to_joint_round_trips_on_the_design_branch(m, psi):
    q = psi - (m.beta1_rad - m.alpha_rad)          # lever > 0 on 0 < psi < pi
    assert m.lever_m(q) > 0
    assert float(m.hip_from_screw(m.screw_length_m(q))) == pytest.approx(q, abs=1e-7)


@settings(max_examples=60, deadline=None)
@given(knee_designs, st.floats(0.02, math.pi - 0.02))
def test_knee_joint_to_screw_to_joint_round_trips_on_the_design_branch(m, off):
    q = m.gamma_rad - off                          # lever > 0 on gamma - pi < q < gamma
    assert m.lever_m(q) > 0
    assert float(m.knee_from_screw(m.screw_length_m(q))) == pytest.approx(q, abs=1e-7)


def test_the_published_ranges_lie_on_the_design_branches():
    for m in (HIP_OPT, HIP_UNOPT):
        m.require_drivable(HIP_LO, HIP_HI)
        back = m.hip_from_screw(m.screw_length_m(HIP_1DEG))
        np.testing.assert_allclose(back, HIP_1DEG, atol=1e-9)
    for m in (KNEE_OPT, KNEE_UNOPT):
        m.require_drivable(KNEE_LO, KNEE_HI)
        back = m.knee_from_screw(m.screw_length_m(KNEE_1DEG))
        np.testing.assert_allclose(back, KNEE_1DEG, atol=1e-9)


def sampling_miss_bound(h: float, slope: float, curvature: float) -> float:
    """How far the extreme of a sample on a grid of spacing ``h`` (ends included) can be
    from the exact extreme of ``f``, given ``|f'| <= slope`` and ``|f''| <= curvature``.

    An extreme at an end of the interval is sampled exactly.  An interior one, at x*, has
    a grid point within h/2: with f'(x*) = 0, Taylor gives |f(x*) - f(x)| <= curvature/2
    (h/2)^2 = curvature h^2/8; without using f'(x*) = 0 (a kink, where f'' is unbounded),
    |f(x*) - f(x)| <= slope h/2.  Plus 1e-12 m of rounding (values are ~0.1 m).
    """
    return min(curvature * h * h / 8.0, slope * h / 2.0) + 1e-12


def rotating_pivot_bounds(r: float, n_min: float) -> tuple[float, float, float, float]:
    """Derivative bounds for a screw from a fixed pivot to a point on a circle of radius
    ``r`` turning with the joint angle q: w(q) = D - E(q), |w'| = |w''| = r, length
    n = |w| >= ``n_min`` > 0, direction u = w / n.

    - n' = u.w'                 -> |n'| <= r
    - n'' = u.w'' + |P w'|^2/n  -> |n''| <= r + r^2/n      (P = I - u u^T, |P| <= 1)
    - u' = P w' / n             -> |u'| <= r/n
    - u'' = (P w'' + P' w')/n - P w' n'/n^2, |P'| <= 2|u'|  -> |u''| <= r/n + 3 r^2/n^2

    Returns (|n'|, |n''|, |u'|, |u''|) bounds (inf where n_min is 0: a dead point)."""
    n = np.float64(n_min)
    with np.errstate(divide="ignore"):
        return r, float(r + r * r / n), float(r / n), float(r / n + 3 * r * r / n**2)


def _screw_min_lower_bound(lengths: np.ndarray, h: float, r: float) -> float:
    """A lower bound of the screw length over the interval from its dense sample (|n'| <=
    r), independent of the extremes under test."""
    return max(float(lengths.min()) - r * h / 2.0, 0.0)


@settings(max_examples=40, deadline=None)
@given(hip_designs, st.floats(-1.0, 1.5), st.floats(0.05, 2.0))
def test_exact_hip_lever_and_screw_extremes_bound_a_dense_sample(m, lo, width):
    """The exact extremes enclose a 4001-point sample and are within the sampling bound
    of it: the screw |A1B1| turns with B1 on the crank circle (radius r1), the lever is
    d1 = A x u with |A| = |(a1, b1)| (``hip_lever_m``), so |d1'| <= |A| |u'| and
    |d1''| <= |A| |u''| (:func:`rotating_pivot_bounds`)."""
    hi = lo + width
    q = np.linspace(lo, hi, 4001)
    h = float(q[1] - q[0])
    lev, scr = m.lever_range_m(lo, hi), m.screw_range_m(lo, hi)
    lengths = m.screw_length_m(q)
    dn, ddn, du, ddu = rotating_pivot_bounds(m.r1_m, _screw_min_lower_bound(lengths, h, m.r1_m))
    arm = math.hypot(m.a1_m, m.b1_m)
    for ext, values, slope, curvature in ((lev, m.lever_m(q), arm * du, arm * ddu),
                                          (scr, lengths, dn, ddn)):
        tol = sampling_miss_bound(h, slope, curvature)
        # exact extremes enclose the samples and are as close as the sampling allows
        assert ext.min <= values.min() + 1e-15 and ext.max >= values.max() - 1e-15
        assert values.min() - ext.min <= tol and ext.max - values.max() <= tol, (tol, ext)
        assert lo - 1e-12 <= ext.argmin_rad <= hi + 1e-12


@settings(max_examples=30, deadline=None)
@given(knee_designs)
def test_knee_extremes_bound_a_dense_sample(m):
    """The exact extremes enclose a 12,001-point sample over -130..-10 deg and are within
    the sampling bound of it (:func:`sampling_miss_bound`): the screw |E2D2| turns with E2
    on a circle of radius c2 about the knee; d2 = -(c2 sin q + l_LS2 u_y), so |d2'| <=
    c2 + l_LS2 |u'| and |d2''| <= c2 + l_LS2 |u''| (:func:`rotating_pivot_bounds`).  A
    design whose screw passes through a dead point (length 0: |D2 - C2| = c2 with the
    crossing in range, which hypothesis finds) has a kink there: the slope bound
    c2 h / 2 holds (8.7e-6 m here, where a fixed 1e-6 m failed at 3.5e-6 m)."""
    q = np.radians(np.linspace(-130, -10, 12001))
    h = float(q[1] - q[0])
    d2, scr = m.d2_range_m(KNEE_LO, KNEE_HI), m.screw_range_m(KNEE_LO, KNEE_HI)
    lengths = m.screw_length_m(q)
    c, arm = m.c2_m, m.lead_screw_m
    dn, ddn, du, ddu = rotating_pivot_bounds(c, _screw_min_lower_bound(lengths, h, c))
    for ext, values, slope, curvature in ((d2, m.d2_m(q), c + arm * du, c + arm * ddu),
                                          (scr, lengths, dn, ddn)):
        tol = sampling_miss_bound(h, slope, curvature)
        assert ext.min <= values.min() + 1e-12 and ext.max >= values.max() - 1e-12
        assert values.min() - ext.min <= tol and ext.max - values.max() <= tol, (tol, ext)
        assert ext.min == pytest.approx(float(m.d2_m(ext.argmin_rad)) if ext is d2
                                        else float(m.screw_length_m(ext.argmin_rad)), abs=1e-15)


def test_the_sampling_bound_is_tight_and_holds_at_a_dead_point():
    """The bound is what a sample can really miss by, not a loose number: on a design
    whose screw passes a dead point (the case hypothesis found) the sample misses the
    minimum by most of c2 h / 2, above the former fixed 1e-6 m; on the published design
    the bound is below 1e-8 m (the second-order term)."""
    from scipy.optimize import brentq

    q = np.radians(np.linspace(-130, -10, 12001))
    h = float(q[1] - q[0])
    a, beta = 0.081, rad(103)
    b = brentq(lambda b: math.hypot(a + b * math.cos(beta), b * math.sin(beta)) - 0.1, 0.06, 0.10)
    dead = KneeESCM(a, b, beta)
    lengths = dead.screw_length_m(q)
    ext = dead.screw_range_m(KNEE_LO, KNEE_HI)
    assert ext.min == pytest.approx(0.0, abs=1e-12)  # the dead point is in range
    miss = float(lengths.min() - ext.min)
    dn, ddn, _, _ = rotating_pivot_bounds(0.1, _screw_min_lower_bound(lengths, h, 0.1))
    bound = sampling_miss_bound(h, dn, ddn)
    assert bound == pytest.approx(0.1 * h / 2, rel=1e-6)  # the slope term: a kink
    assert 1e-6 < miss <= bound and miss > 0.5 * bound, (miss, bound)
    lengths = KNEE_OPT.screw_length_m(q)
    ext = KNEE_OPT.screw_range_m(KNEE_LO, KNEE_HI)
    dn, ddn, _, _ = rotating_pivot_bounds(0.1, _screw_min_lower_bound(lengths, h, 0.1))
    bound = sampling_miss_bound(h, dn, ddn)
    assert max(lengths.min() - ext.min, ext.max - lengths.max()) <= bound < 1e-8, bound


def test_grid_extremes_refine_a_known_maximum_and_minimum():
    f = lambda t: np.sin(t)  # noqa: E731
    for refine, samples, tol in (("golden", 13, 1e-9), ("parabola", 61, 1e-5)):
        vmin, qmin, vmax, qmax = extremes_on_grid(f, 0.0, 6.0, samples=samples, refine=refine)
        assert vmax == pytest.approx(1.0, abs=tol) and qmax == pytest.approx(math.pi / 2, abs=1e-3)
        assert vmin == pytest.approx(-1.0, abs=tol)
        assert qmin == pytest.approx(3 * math.pi / 2, abs=1e-3)


def test_vectorised_kernels_broadcast_over_designs():
    a = np.array([[0.15], [0.2]])
    q = np.linspace(0, 1, 5)
    out = hip_lever_m(a, 0.158, 0.2, rad(150), q)
    assert out.shape == (2, 5)
    np.testing.assert_allclose(out[0], HIP_OPT.lever_m(q))
    np.testing.assert_allclose(knee_screw_length_m(0.094, 0.077, rad(66), 0.1, q),
                               KNEE_OPT.screw_length_m(q))


# -- refusals -----------------------------------------------------------------------------

def test_a_dead_point_design_is_refused_with_the_angle_named():
    # a1 = b1 and beta1 = 180 deg: B1 crosses the line A1C1 (psi = pi) at hip 45 deg
    m = HipESCM(0.15, 0.15, 0.2, math.pi)
    dead = math.pi - (m.beta1_rad - m.alpha_rad)
    with pytest.raises(InputError) as e:
        m.force_n(np.array([0.1, dead]), 10.0)
    assert e.value.field == "hip_rad"
    with pytest.raises(InputError):
        m.require_drivable(dead - 0.1, dead + 0.1)
    with pytest.raises(InputError):
        HIP_UNOPT.require_drivable(0.0, rad(100))       # d1 crosses zero past ~ 81 deg
    k = KneeESCM(0.094, 0.077, rad(66))
    with pytest.raises(InputError) as e:
        k.force_n(k.gamma_rad, 5.0)
    assert e.value.field == "knee_rad"
    with pytest.raises(InputError):
        k.require_drivable(rad(-10), rad(40))


@pytest.mark.parametrize("kwargs, field", [
    ({"a1_m": 0.15, "b1_m": 0.158, "r1_m": 0.2, "beta1_rad": rad(100)}, "beta1_rad"),
    ({"a1_m": 0.15, "b1_m": 0.158, "r1_m": 0.2, "beta1_rad": rad(190)}, "beta1_rad"),
    ({"a1_m": 0.15, "b1_m": 0.158, "r1_m": -0.2, "beta1_rad": rad(150)}, "r1_m"),
    ({"a1_m": float("nan"), "b1_m": 0.158, "r1_m": 0.2, "beta1_rad": rad(150)}, "a1_m"),
    ({"a1_m": 0.0, "b1_m": 0.0, "r1_m": 0.2, "beta1_rad": rad(150)}, "a1_m"),
])
def test_bad_hip_parameters_are_refused_by_field(kwargs, field):
    with pytest.raises(InputError) as e:
        HipESCM(**kwargs)
    assert e.value.field == field


@pytest.mark.parametrize("kwargs, field", [
    ({"a2_m": 0.5, "b2_m": 0.077, "beta2_rad": rad(66)}, "a2_m"),
    ({"a2_m": 0.094, "b2_m": 0.0, "beta2_rad": rad(66)}, "b2_m"),
    ({"a2_m": 0.094, "b2_m": 0.077, "beta2_rad": float("inf")}, "beta2_rad"),
    ({"a2_m": 0.094, "b2_m": 0.077, "beta2_rad": rad(66), "lead_screw_m": 0}, "lead_screw_m"),
])
def test_bad_knee_parameters_are_refused_by_field(kwargs, field):
    with pytest.raises(InputError) as e:
        KneeESCM(**kwargs)
    assert e.value.field == field


def test_unreachable_screw_lengths_and_non_finite_angles_are_refused():
    with pytest.raises(InputError) as e:
        HIP_OPT.hip_from_screw([0.2, 1.0])
    assert e.value.field == "screw_m" and e.value.value == 1.0
    with pytest.raises(InputError):
        KNEE_OPT.knee_from_screw(0.0)
    with pytest.raises(InputError) as e:
        HIP_OPT.lever_m([0.1, float("nan")])
    assert e.value.field == "hip_rad"
    with pytest.raises(InputError):
        HIP_OPT.transmission_ratio(0.1, 2, 0.0)
    with pytest.raises(InputError):
        KNEE_OPT.d2_range_m(rad(-10), rad(-130))


def test_a_device_without_escm_actuators_is_refused():
    with pytest.raises(InputError) as e:
        HipESCM.from_device(get_device("llr-ro-2018"))
    assert e.value.field == "device"


def test_from_trig_equals_the_angle_methods_for_both_published_designs():
    from robot.devices import get_device

    dev = get_device("orthosis-2014")
    hip, knee = HipESCM.from_device(dev), KneeESCM.from_device(dev)
    q = np.radians(np.linspace(-20, 90, 301))
    length, lever = hip.from_trig(np.cos(q), np.sin(q))
    np.testing.assert_allclose(length, hip.screw_length_m(q), rtol=0, atol=1e-14)
    np.testing.assert_allclose(lever, hip.lever_m(q), rtol=0, atol=1e-14)
    k = np.radians(np.linspace(-135, 0, 301))
    n, klev, d2 = knee.from_trig(np.cos(k), np.sin(k))
    np.testing.assert_allclose(n, knee.screw_length_m(k), rtol=0, atol=1e-14)
    np.testing.assert_allclose(klev, knee.lever_m(k), rtol=0, atol=1e-14)
    np.testing.assert_allclose(d2, knee.d2_m(k), rtol=0, atol=1e-14)
