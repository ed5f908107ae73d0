"""Seed 001's experiment (Tables 3-4, Figs. 16-19) on the simulated orthosis, as numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot.demos import (
    SEED001_SUBJECTS,
    backlash_signature,
    run_seed001,
    seed001_circle,
    seed001_demo,
    torque_reversals,
)
from robot.validation import validate

deg = math.degrees

# subject: domain, hip range, knee range (deg) of its 110 mm circle
CIRCLES = {1: ("O24", (0.0, 29.25), (-120.0, -76.08)),
           2: ("O13", (21.34, 50.0), (-97.76, -45.0)),
           3: ("O24", (0.0, 24.73), (-120.0, -84.94))}
# subject: max |error| hip, knee (deg); end-point max |error| x, y (mm) -- what the
# default simulated parameters give (robot.sim.params, all assumed)
ERRORS = {1: (0.0773, 0.2618, 1.55, 0.59),
          2: (0.0596, 0.1175, 0.60, 0.44),
          3: (0.0768, 0.2469, 1.78, 0.57)}


@pytest.mark.parametrize("n", [1, 2, 3])
def test_each_subject_gets_the_110_mm_circle_whose_ranges_are_nearest_the_reported_ones(n):
    c = seed001_circle(n)
    domain, hip, knee = CIRCLES[n]
    assert c.domain == domain and c.radius_m == pytest.approx(0.110)
    assert c.hip_range_deg == pytest.approx(hip, abs=0.01)
    assert c.knee_range_deg == pytest.approx(knee, abs=0.01)
    assert c.distance_deg == min(d for _, _, d in c.candidates.values())
    s = SEED001_SUBJECTS[n]
    if n in (1, 3):  # the ranges the paper reports lie inside the O24 circle's
        assert hip[0] <= s.reported_hip_deg[0] + 0.01 and hip[1] >= s.reported_hip_deg[1]
        assert knee[0] <= s.reported_knee_deg[0] + 0.01 and knee[1] >= s.reported_knee_deg[1]


@pytest.mark.parametrize("n", [1, 2, 3])
def test_the_demo_trajectory_passes_the_validator_before_it_runs(n):
    d = seed001_demo(n)
    assert d.device_id == "llr-ro-2018" and d.trajectory.period_s == 20.0
    assert validate(d.leg, d.trajectory.sample(100)).valid


@pytest.mark.parametrize("n", [1, 2, 3])
def test_the_joint_errors_stay_below_0_3_deg_as_seed_001_reports(n):
    res = run_seed001(n)
    assert res.outcome.ended == "completed"
    s = res.summary
    hip, knee, ex, ey = ERRORS[n]
    assert deg(s.joints["hip"].max_abs_rad) < 0.3 and deg(s.joints["knee"].max_abs_rad) < 0.3
    assert deg(s.joints["hip"].max_abs_rad) == pytest.approx(hip, abs=0.005)
    assert deg(s.joints["knee"].max_abs_rad) == pytest.approx(knee, abs=0.005)
    assert s.endpoint_x_max_abs_m * 1e3 == pytest.approx(ex, abs=0.05)
    assert s.endpoint_y_max_abs_m * 1e3 == pytest.approx(ey, abs=0.05)
    # the theoretical and actual curves of Figs. 17-19 are the trace's columns
    tr = res.trace
    assert len(tr) == 2201 and tr.t_s[-1] == pytest.approx(22.0)


@pytest.mark.parametrize("n", [1, 3])
def test_the_knee_error_peaks_just_after_a_knee_torque_reversal_and_shrinks_without_backlash(n):
    b = backlash_signature(n)
    assert len(b.reversals_s) >= 1
    assert 0.0 <= b.after_reversal_s <= 0.3  # the joint crosses the gear's dead band
    assert b.knee_max_deg - b.error_at_peak_no_backlash_deg > 0.08
    assert b.knee_max_deg - b.knee_max_no_backlash_deg > 0.05


def test_subject_ii_has_no_knee_torque_reversal_so_no_backlash_signature():
    b = backlash_signature(2)
    assert b.reversals_s == ()
    assert b.knee_max_deg == pytest.approx(b.knee_max_no_backlash_deg, abs=1e-3)


def test_torque_reversals_count_a_noisy_crossing_once():
    t = np.linspace(0, 10, 1001)
    e = 5 * np.cos(t) + 0.5 * np.sin(97 * t)  # crosses zero at (2k + 1) pi / 2, noisily
    rev = torque_reversals(t, e)
    assert rev == pytest.approx((math.pi / 2, 3 * math.pi / 2, 5 * math.pi / 2), abs=0.15)
    raw = np.flatnonzero(np.diff(np.sign(e)) != 0)
    assert len(raw) > 3  # the noise alone crosses more often
