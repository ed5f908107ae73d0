"""Largest circles and lines against independent dense searches and ray marches."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from robot import InputError, make_leg
from robot.plans.circles import DOMAINS, plan_circles
from robot.plans.lines import plan_lines
from robot.workspace import Workspace
from tests.conftest import SIM_LEG, SIM_LEG_SI
from tests.strategies import legs


def dense_max_inscribed(ws: Workspace, n: int = 300) -> tuple[float, np.ndarray]:
    """Brute force: the grid point farthest from the boundary, refined by a finer grid."""
    o = ws.outline()
    lo, hi = o.min(axis=0), o.max(axis=0)
    best_d, best_c = -1.0, None
    for _ in range(3):
        xs = np.linspace(lo[0], hi[0], n)
        ys = np.linspace(lo[1], hi[1], n)
        g = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
        g = g[ws.contains(g)]
        d = ws.boundary_distance(g)
        i = int(np.argmax(d))
        best_d, best_c = float(d[i]), g[i]
        span = (hi - lo) / n * 4
        lo, hi = best_c - span, best_c + span
        n = 120
    return best_d, best_c


def circle_points(c, r, n=720):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.asarray(c) + r * np.column_stack([np.cos(a), np.sin(a)])


@settings(max_examples=25, deadline=None)
@given(legs())
def test_the_largest_circle_agrees_with_a_dense_search_within_half_a_millimetre(leg):
    ws = Workspace(leg)
    plan = plan_circles(ws)
    d, _ = dense_max_inscribed(ws)
    assert abs(plan.largest.radius_m - d) < 0.5e-3
    assert plan.largest.radius_m >= d - 1e-9  # exact is never beaten by a grid
    # 0.1 um inside the circle: angles are ill-conditioned at the straight knee
    inner = np.asarray(plan.largest.center_m) + circle_points((0, 0), plan.largest.radius_m - 1e-7)
    assert ws.contains(inner).all()
    assert len(plan.largest.touches) >= 2


@settings(max_examples=25, deadline=None)
@given(legs())
def test_every_domain_circle_lies_inside_and_touches_its_arcs(leg):
    ws = Workspace(leg)
    plan = plan_circles(ws, min_radius_m=0.02, radius_step_m=0.01)
    for name, circles in plan.domains.items():
        for c in circles:
            pts = circle_points(c.center_m, c.radius_m - 1e-7)
            assert ws.contains(pts).all(), (name, c)
            res = c.residuals_m(ws)
            assert set(res) == set(c.touches)
            assert max(res.values()) < 1e-9  # 1e-6 mm
            if name != "O12":
                assert set(c.touches) == set(DOMAINS[name])


def test_the_seed_001_simulation_has_circles_in_all_four_domains_from_50_mm_in_5_mm_steps():
    ws = Workspace(make_leg(**SIM_LEG_SI, device="llr-ro-2018"))
    plan = plan_circles(ws)
    for name in ("O12", "O13", "O24", "O34"):
        radii = [round(c.radius_m * 1e3, 6) for c in plan.domains[name]]
        assert radii[0] == 50.0, name
        steps = np.diff([r for r in radii if abs((r - 50) % 5) < 1e-6])
        assert np.allclose(steps, 5.0), name
        assert len(radii) >= 15, name
    r_cap = (ws.arcs[0].radius_m - ws.arcs[1].radius_m) / 2
    o12_both = [c for c in plan.domains["O12"] if set(c.touches) == {"S1", "S2"}]
    assert len(o12_both) == 1 and o12_both[0].radius_m == pytest.approx(r_cap)
    assert all(c.touches == ("S1",) for c in plan.domains["O12"] if c.radius_m < r_cap - 1e-9)


def test_circles_refuse_a_step_that_would_make_millions():
    ws = Workspace(make_leg(**SIM_LEG_SI, device="llr-ro-2018"))
    with pytest.raises(InputError) as e:
        plan_circles(ws, radius_step_m=1e-7)
    assert e.value.field == "radius_step_m"


def ray_march_length(ws, start, angle, step=1e-5, max_len=1.6):
    d = np.array([math.cos(angle), math.sin(angle)])
    s = np.arange(step, max_len, step)
    ins = ws.contains(np.asarray(start) + s[:, None] * d)
    if not ins[0]:
        return 0.0
    first_out = np.argmin(ins) if not ins.all() else len(s)
    return float(s[first_out - 1])


def _lying(hip_max, knee_min):
    return make_leg(thigh_m=0.4, shank_m=0.3, hip_min_rad=0.0, hip_max_rad=math.radians(hip_max),
                    knee_min_rad=math.radians(knee_min), knee_max_rad=0.0, posture="lying",
                    device="llr-ro-2018")


@settings(max_examples=20, deadline=None)
@given(legs())
# found by this test: a ray exactly along S3's tangent at K once stopped at the start
# (a root at t = 4e-9 taken for an exit), and a ray a hair (0.016 deg) past the tangent,
# inside by contains()'s round-off margin, was refused as leaving at K
@example(leg=_lying(27.21875, -67.21875))
@example(leg=_lying(6.203125, -41.21875))
def test_line_lengths_agree_with_a_fine_ray_march_within_a_tenth_of_a_millimetre(leg):
    ws = Workspace(leg)
    plan = plan_lines(ws, min_length_m=0.0)
    for ln in plan.lines:
        march = ray_march_length(ws, ln.start_m, ln.angle_rad, max_len=ln.length_m + 5e-3)
        assert abs(ln.length_m - march) < 1e-4
    for rej in plan.rejected:
        if rej.length_m == 0:
            # the line leaves at K: a march finds (almost) nothing inside
            assert ray_march_length(ws, plan.start_m, rej.angle_rad) < 1e-3


def test_the_seed_001_lines_start_at_k_and_span_the_angles_that_enter_the_workspace():
    leg = make_leg(**SIM_LEG_SI, device="llr-ro-2018")
    ws = Workspace(leg)
    plan = plan_lines(ws)
    h1, k0 = math.radians(70), math.radians(-110)
    assert plan.start_m == pytest.approx(tuple(ws.corners_m["K"]))
    angles = [round(math.degrees(ln.angle_rad)) for ln in plan.lines]
    # the S3 tangent at K points at h1 + k0 + 90 = 50 deg and the S2 tangent at
    # angle(K) - 90 = -65.3 deg: -60..50 enter, 55 and 60 point out of the workspace
    assert angles == list(range(-60, 55, 5))
    assert [round(math.degrees(r.angle_rad)) for r in plan.rejected] == [55, 60]
    assert math.degrees(h1 + k0) + 90 == pytest.approx(50)
    assert plan.longest.length_m == max(ln.length_m for ln in plan.lines)


def test_lines_refuse_min_above_max():
    ws = Workspace(make_leg(**SIM_LEG_SI, device="llr-ro-2018"))
    with pytest.raises(InputError) as e:
        plan_lines(ws, angle_min_rad=0.5, angle_max_rad=0.1)
    assert e.value.field == "angle_min_rad"


@pytest.mark.parametrize("path", ["/api/plans/circles", "/api/plans/lines"])
def test_plan_endpoints_answer_the_contract(client, path):
    r = client.post(path, json={"leg": SIM_LEG, "device": "llr-ro-2018"})
    assert r.status_code == 200, r.text
    a = r.json()
    if path.endswith("circles"):
        assert set(a["domains"]) == {"O12", "O13", "O24", "O34"}
        assert {"domain", "center_mm", "radius_mm", "touches"} <= set(a["largest"])
    else:
        assert {"start_mm", "lines", "longest"} <= set(a)
        assert {"angle_deg", "end_mm", "length_mm"} <= set(a["lines"][0])


@pytest.mark.parametrize("change, field", [
    ({"min_radius_mm": -5.0}, "min_radius_mm"),
    ({"radius_step_mm": 0.0}, "radius_step_mm"),
    ({"radius_step_mm": float("nan")}, "radius_step_mm"),
])
def test_circles_bad_input_gets_422(client, change, field):
    import json

    body = json.dumps({"leg": SIM_LEG, "device": "llr-ro-2018", **change}, allow_nan=True)
    r = client.post("/api/plans/circles", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == field


@pytest.mark.parametrize("change, field", [
    ({"angle_step_deg": 0.0}, "angle_step_deg"),
    ({"angle_min_deg": 30.0, "angle_max_deg": 10.0}, "angle_min_deg"),
    ({"min_length_mm": -1.0}, "min_length_mm"),
    ({"angle_step_deg": 1e-6}, "angle_step_deg"),
])
def test_lines_bad_input_gets_422(client, change, field):
    r = client.post("/api/plans/lines", json={"leg": SIM_LEG, "device": "llr-ro-2018", **change})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == field


@given(st.floats(-1e4, 1e4))
@settings(max_examples=30, deadline=None)
def test_any_finite_angle_bounds_give_an_answer_not_a_crash(client, a):
    r = client.post("/api/plans/lines", json={"leg": SIM_LEG, "device": "llr-ro-2018",
                                             "angle_min_deg": a, "angle_max_deg": 60.0})
    assert r.status_code in (200, 422)


@settings(max_examples=8, deadline=None)
@given(legs())
def test_the_longest_segment_anywhere_matches_a_brute_force_over_boundary_pairs(leg):
    from robot.plans.lines import _segment_inside, longest_segment

    ws = Workspace(leg)
    seg = longest_segment(ws)
    a, b = np.array(seg.start_m), np.array(seg.end_m)
    s = np.linspace(0, 1, 2000)
    assert ws.contains(a + s[:, None] * (b - a)).all()
    o = ws.outline(points_per_rad=360 / math.pi)  # every 0.5 deg
    i, j = np.triu_indices(len(o), k=1)
    ok = _segment_inside(ws, o[i], o[j], 200)
    length = np.hypot(*(o[j] - o[i]).T)
    # 200 points along a pair can miss where it leaves the workspace between two of them:
    # the brute force keeps the longest pair that stays inside at 20,000 points (0.05 mm
    # apart on a 1 m chord), so it is a lower bound of the true longest segment
    brute = 0.0
    for c in np.flatnonzero(ok)[np.argsort(-length[ok])][:400]:
        if _segment_inside(ws, o[i][c:c + 1], o[j][c:c + 1], 20_000)[0]:
            brute = float(length[c])
            break
    assert brute > 0.0
    assert seg.length_m >= brute - 1e-3
    assert seg.length_m >= plan_lines(ws, min_length_m=0).longest.length_m - 1e-9 if \
        plan_lines(ws, min_length_m=0).longest else True


def test_lines_endpoint_answers_the_longest_segment_anywhere_on_request(client):
    r = client.post("/api/plans/lines", json={"leg": SIM_LEG, "device": "llr-ro-2018", "anywhere": True})
    a = r.json()
    assert a["longest_anywhere"]["length_mm"] > a["longest"]["length_mm"]
