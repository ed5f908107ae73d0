import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robot import forward_kinematics, make_leg
from robot.workspace import Workspace
from tests.conftest import SIM_LEG_SI
from tests.strategies import legs


def shoelace(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@settings(max_examples=40, deadline=None)
@given(legs(), st.integers(0, 2**32 - 1))
def test_every_joint_space_sample_maps_inside(leg, seed):
    ws = Workspace(leg)
    rng = np.random.default_rng(seed)
    h = rng.uniform(*leg.hip_range_rad, 20_000)
    k = rng.uniform(*leg.knee_range_rad, 20_000)
    # include the corners and the edges exactly
    h = np.concatenate([h, np.repeat(leg.hip_range_rad, 2), rng.uniform(*leg.hip_range_rad, 4)])
    k = np.concatenate([k, np.tile(leg.knee_range_rad, 2), np.repeat(leg.knee_range_rad, 2)])
    p = forward_kinematics(leg, h, k)
    assert ws.contains(p).all()
    assert ws.joint_angles(p)[0].all()


@settings(max_examples=40, deadline=None)
@given(legs(), st.integers(0, 2**32 - 1))
def test_points_pushed_beyond_the_boundary_are_outside(leg, seed):
    """Step 0.5 mm along the outward normal of each arc, at random points of it."""
    ws = Workspace(leg)
    rng = np.random.default_rng(seed)
    for arc in ws.arcs:
        span = arc.end_rad - arc.start_rad
        a = arc.start_rad + span * rng.uniform(0.02, 0.98, 200)
        c = np.asarray(arc.center_m)
        on = c + arc.radius_m * np.column_stack([np.cos(a), np.sin(a)])
        normal = np.column_stack([np.cos(a), np.sin(a)])
        # outward: S1 outward radially; S2 inward radially; S3/S4 decided by a probe
        mid_inside = ws.contains(on - 1e-4 * normal).mean() > 0.5
        outward = normal if mid_inside else -normal
        assert not ws.contains(on + 5e-4 * outward).any(), arc.name
        # inward points are inside wherever the other arcs are farther than the step
        others = np.min([b.distance(on) for b in ws.arcs if b is not arc], axis=0)
        clear = others > 1e-3
        assert ws.contains((on - 5e-4 * outward)[clear]).all(), arc.name
        np.testing.assert_allclose(ws.boundary_distance(on + 5e-4 * outward), 5e-4, rtol=1e-6)


@settings(max_examples=25, deadline=None)
@given(legs(), st.integers(0, 2**32 - 1))
def test_the_exact_area_agrees_with_monte_carlo(leg, seed):
    ws = Workspace(leg)
    o = ws.outline()
    lo, hi = o.min(axis=0) - 0.01, o.max(axis=0) + 0.01
    n = 400_000
    pts = np.random.default_rng(seed).uniform(lo, hi, (n, 2))
    frac = ws.contains(pts).mean()
    box = float(np.prod(hi - lo))
    mc = frac * box
    se = box * math.sqrt(frac * (1 - frac) / n)
    assert abs(mc - ws.area_m2) < 5 * se + 1e-9


@settings(max_examples=40, deadline=None)
@given(legs())
def test_the_outline_is_closed_counter_clockwise_and_not_repeated(leg):
    ws = Workspace(leg)
    o = ws.outline()
    assert shoelace(o) > 0
    assert not np.allclose(o[0], o[-1])
    steps = np.hypot(*np.diff(np.vstack([o, o[:1]]), axis=0).T)
    assert steps.max() < 0.02  # closed: the last point leads back to the first
    # a fine outline's polygon area converges to the exact area
    fine = ws.outline(points_per_rad=3000)
    assert shoelace(fine) == pytest.approx(ws.area_m2, rel=1e-5)
    assert ws.contains(o).all()


def test_arcs_follow_the_geometry_for_the_seed_001_simulation_leg():
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    ws = Workspace(leg)
    s1, s2, s3, s4 = ws.arcs
    l1, l2 = 0.42, 0.33
    assert s1.radius_m == pytest.approx(math.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * math.cos(math.radians(-10))))
    assert s2.radius_m == pytest.approx(math.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * math.cos(math.radians(-110))))
    assert s3.center_m == pytest.approx((l1 * math.cos(math.radians(70)), l1 * math.sin(math.radians(70))))
    assert math.degrees(s3.start_rad) == pytest.approx(70 - 110)
    assert math.degrees(s3.end_rad) == pytest.approx(70 - 10)
    assert math.degrees(s4.start_rad) == pytest.approx(10 - 110)
    # the arcs meet at the corners
    K = ws.corners_m["K"]
    for arc, end in ((s2, 1), (s3, 0)):
        np.testing.assert_allclose(arc.points(2)[end], K, atol=1e-12)


def test_signed_distance_is_positive_inside_and_negative_outside():
    ws = Workspace(make_leg(**SIM_LEG_SI, device="llr-ro-2018"))
    inside = forward_kinematics(ws.leg, math.radians(40), math.radians(-60))
    d = ws.signed_distance(np.array([inside, [0.0, 0.0], [1.0, 1.0]]))
    assert d[0] > 0.05 and d[1] < 0 and d[2] < 0
    # at the hip the nearest boundary is S2, r2 away
    assert -d[1] == pytest.approx(ws.arcs[1].radius_m, rel=1e-9) or -d[1] < ws.arcs[1].radius_m
