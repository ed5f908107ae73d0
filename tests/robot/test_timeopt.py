"""Time-optimal timing (robot.plans.timeopt, POST /api/plans/fastest timing "time-optimal"):
the path is kept, the returned motion passes the continuous-time validator and an
independent oracle, it is never longer than uniform scaling, the jerk is bounded and the
motion starts and ends at rest; bad input is a 422 naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.convert import from_request, to_request
from bench.bench_timing import drawn_curves
from robot import make_leg
from robot.plans.circles import plan_circles
from robot.plans.fastest import fastest_safe
from robot.plans.lines import plan_lines
from robot.plans.timeopt import time_optimal
from robot.plans.trajectory import (
    CircleTrajectory,
    FreeformTrajectory,
    LineTrajectory,
    time_scaled,
)
from robot.validation import make_limits, validate_motion
from robot.workspace import Workspace
from tests.robot.test_continuous_oracle import KEYS_OF, limits_table, oracle_peaks

pytestmark = pytest.mark.xdist_group("timeopt")

LEG = {"thigh_mm": 350, "shank_mm": 380, "hip_min_deg": 0, "hip_max_deg": 70,
       "knee_min_deg": -130, "knee_max_deg": -10}  # as a request gives it
leg = make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
               knee_min_rad=math.radians(-130), knee_max_rad=math.radians(-10))
ws = Workspace(leg)
CIRCLE = plan_circles(ws).largest
LINE = plan_lines(ws).longest


def cases():
    out = [("largest circle", CircleTrajectory(CIRCLE.center_m, CIRCLE.radius_m, 10.0)),
           ("longest line", LineTrajectory(LINE.start_m, LINE.end_m, 10.0)),
           ("line x2", LineTrajectory(LINE.start_m, LINE.end_m, 10.0, cycles=2))]
    out += [(f"drawn curve {i + 1}", tr) for i, tr in enumerate(drawn_curves(leg, 4, seed=7))]
    c, r = np.asarray(CIRCLE.center_m), 0.6 * CIRCLE.radius_m
    w = c + r * np.array([[1.0, 0.0], [0.2, 0.9], [-0.8, 0.3], [-0.5, -0.7], [0.4, -0.8]])
    out.append(("closed curve", FreeformTrajectory(w, 6.0, closed=True)))
    return out


CASES = cases()
RESULTS: dict[str, tuple] = {}


def result(name, traj):
    if name not in RESULTS:
        RESULTS[name] = (time_optimal(leg, traj), fastest_safe(leg, traj))
    return RESULTS[name]


@pytest.mark.parametrize("name,traj", CASES, ids=[c[0] for c in CASES])
def test_the_time_optimal_motion_passes_the_validator_and_is_never_longer_than_uniform(name, traj):
    opt, uni = result(name, traj)
    assert opt.feasible and uni.feasible, (opt.reason, uni.reason)
    # what is returned (the REST trajectory, parsed again) is what passed
    again = from_request(to_request(opt.trajectory))
    rep = validate_motion(leg, again, make_limits(leg.device))
    assert rep.valid, rep.failed
    assert again.total_duration_s == pytest.approx(opt.duration_s, rel=1e-12)
    assert opt.duration_s <= uni.trajectory.total_duration_s, (opt.duration_s, uni.value_s)


@pytest.mark.parametrize("name,traj", CASES[:4], ids=[c[0] for c in CASES[:4]])
def test_an_independent_oracle_finds_every_limit_held_by_the_time_optimal_motion(name, traj):
    opt, _ = result(name, traj)
    motion = opt.trajectory
    span = motion.total_duration_s
    orc = oracle_peaks(leg, motion, span, span / 30000)
    assert orc["reach"]
    tab = limits_table(leg, make_limits(leg.device))
    n = 0
    for keys in KEYS_OF.values():
        for key in keys:
            if key in orc:
                value, tol = orc[key]
                assert value <= tab[key] + abs(tab[key]) * 1e-9 + tol + 1e-9, (key, value, tab[key])
                n += 1
    assert n >= 10


def test_the_largest_circle_and_longest_line_are_clearly_shorter_than_uniform_scaling():
    for name, traj in CASES[:2]:
        opt, uni = result(name, traj)
        assert opt.duration_s < 0.9 * uni.trajectory.total_duration_s, name


def test_the_path_is_kept_the_circle_stays_on_its_circle_and_the_line_on_its_segment():
    opt, _ = result(*CASES[0])
    p = opt.trajectory.evaluate(np.linspace(0, opt.duration_s, 5001))[0]
    r = np.hypot(p[:, 0] - CIRCLE.center_m[0], p[:, 1] - CIRCLE.center_m[1])
    # between samples the spline chord sags by at most ~ step^2 / (8 r)
    step = float(np.max(np.hypot(*np.diff(opt.trajectory.base.p_m if hasattr(opt.trajectory, "base")
                                             else opt.trajectory.p_m, axis=0).T)))
    assert np.abs(r - CIRCLE.radius_m).max() <= step**2 / (8 * CIRCLE.radius_m) * 1.5 + 1e-9
    opt, _ = result(*CASES[1])
    p = opt.trajectory.evaluate(np.linspace(0, opt.duration_s, 5001))[0]
    a, b = np.asarray(LINE.start_m), np.asarray(LINE.end_m)
    d = (b - a) / np.linalg.norm(b - a)
    off = (p - a) @ np.array([-d[1], d[0]])
    along = (p - a) @ d
    assert np.abs(off).max() < 1e-9
    assert along.min() > -1e-6 and along.max() < np.linalg.norm(b - a) + 1e-6
    assert along.max() > np.linalg.norm(b - a) - 1e-6  # it reaches the end


def test_the_motion_starts_and_ends_at_rest_with_the_jerk_bounded():
    for name, traj in CASES:
        opt, _ = result(name, traj)
        m = opt.trajectory
        T = m.total_duration_s
        t = np.linspace(0.0, T, 40001)
        _, v, a = m.evaluate(t)
        assert np.hypot(*v[0]) == 0.0 and np.hypot(*v[-1]) < 1e-9, name
        amax = np.hypot(a[:, 0], a[:, 1]).max()
        # the averaged time law starts and stops with zero acceleration; the spline through
        # its samples keeps that to within a few per cent of the peak
        assert np.hypot(*a[0]) < 0.05 * amax and np.hypot(*a[-1]) < 0.05 * amax, name
        # the jerk reported is the exact maximum of the spline's piecewise-constant jerk:
        # finite differences of the acceleration never exceed it
        jerk_fd = np.hypot(*np.diff(a, axis=0).T) / np.diff(t)
        assert jerk_fd.max() <= opt.max_jerk_m_s3 * (1 + 1e-6), name
        assert math.isfinite(opt.max_jerk_m_s3)


def test_with_no_headroom_the_timing_is_tight_five_percent_faster_fails():
    traj = CASES[0][1]
    opt = time_optimal(leg, traj, headroom=0.0)
    assert opt.feasible
    assert not validate_motion(leg, time_scaled(opt.trajectory, 1.05), make_limits(leg.device)).valid
    assert opt.duration_s < result(*CASES[0])[0].duration_s  # headroom costs time


def test_a_path_outside_the_workspace_is_infeasible_with_the_reason():
    traj = CircleTrajectory((0.45, -0.25), 0.5, 10.0)
    opt = time_optimal(leg, traj)
    assert not opt.feasible and opt.trajectory is None
    assert "workspace" in opt.reason or "reach" in opt.reason


# -- REST --------------------------------------------------------------------------------

def _circle_req():
    return {"kind": "circle", "center_mm": [c * 1e3 for c in CIRCLE.center_m],
            "radius_mm": CIRCLE.radius_m * 1e3, "period_s": 10}


def test_rest_timing_defaults_to_uniform_and_time_optimal_returns_a_validated_samples_motion(client):
    body = {"leg": LEG, "trajectory": _circle_req(), "include_samples": False}
    uni = client.post("/api/plans/fastest", json=body)
    assert uni.status_code == 200, uni.text
    u = uni.json()
    assert u["timing"] == "uniform" and u["method"] == "uniform" and u["field"] == "period_s"
    opt = client.post("/api/plans/fastest", json=body | {"timing": "time-optimal"})
    assert opt.status_code == 200, opt.text
    o = opt.json()
    assert o["timing"] == "time-optimal" and o["method"] == "time-optimal" and o["feasible"]
    assert o["trajectory"]["kind"] == "samples"
    assert o["duration_s"] <= u["duration_s"]
    assert o["validation"]["valid"] is True
    assert o["max_jerk_mm_s3"] > 0 and o["jerk_window_s"] > 0
    v = client.post("/api/validate", json={"leg": LEG, "trajectory": o["trajectory"],
                                           "include_samples": False})
    assert v.status_code == 200 and v.json()["valid"] is True


@pytest.mark.parametrize("extra,field", [
    ({"timing": "fastest"}, "timing"),
    ({"timing": "time-optimal", "headroom": 0.5}, "headroom"),
    ({"timing": "time-optimal", "headroom": -0.1}, "headroom"),
    ({"timing": "time-optimal", "jerk_window_s": 0}, "jerk_window_s"),
    ({"timing": "time-optimal", "jerk_window_s": 3}, "jerk_window_s"),
])
def test_rest_bad_time_optimal_input_is_a_422_naming_the_field(client, extra, field):
    r = client.post("/api/plans/fastest", json={"leg": LEG, "trajectory": _circle_req()} | extra)
    assert r.status_code == 422, r.text
    assert field in r.text


def test_rest_time_optimal_of_a_path_outside_the_workspace_is_infeasible_not_an_error(client):
    traj = {"kind": "circle", "center_mm": [450, -250], "radius_mm": 500, "period_s": 10}
    r = client.post("/api/plans/fastest", json={"leg": LEG, "trajectory": traj,
                                               "timing": "time-optimal", "include_samples": False})
    assert r.status_code == 200, r.text
    assert r.json()["feasible"] is False and r.json()["trajectory"] is None
