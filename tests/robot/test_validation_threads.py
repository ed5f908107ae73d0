"""The validator's compiled passes on several threads give the same report as on one.

The per-sample pass fills disjoint column ranges on the shared threads, and the
continuous-time engine runs the fused passes of the next span groups ahead while the
calling thread judges the groups in order (robot._threads).  Everything a report holds
(verdict, checks, violations, peaks and their instants, check-point counts, samples) must
be the same whatever the number of threads: these tests compare one thread with two and
three on motions of several span groups (robot.bounds.CHECK_CHUNK points each), passing,
failing, stopping at the first failure and refining undecided cells.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot import _threads, make_leg
from robot.bounds import CHECK_CHUNK
from robot.devices import get_device
from robot.plans.trajectory import FreeformTrajectory, SampledTrajectory, Samples
from robot.validation import make_limits, validate, validate_motion
from robot.validation.kernel import _per_sample

LEG = dict(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
           knee_min_rad=math.radians(-130),
           knee_max_rad=math.radians(-10))


@pytest.fixture
def leg():
    return make_leg(**LEG)


@pytest.fixture(autouse=True)
def _restore_threads():
    before = _threads.threads()
    yield
    _threads.set_threads(before)


def _plain(obj):
    """A report as nested plain values (arrays as lists), NaN made comparable."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, float) and math.isnan(obj):
        return "nan"
    return obj


def _report(rep) -> dict:
    d = {"valid": rep.valid, "checks": [c.to_dict() for c in rep.checks],
         "violations": [v.to_dict() for v in rep.violations], "checked": dict(rep.checked)}
    for name in ("t_s", "p_m", "hip_rad", "knee_rad", "hip_rate", "knee_rate", "hip_acc",
                 "knee_acc", "torque_nm"):
        d[name] = getattr(rep, name)
    d["bad"] = {k: v for k, v in rep.bad.items()}
    d["actuators"] = {k: v for k, v in rep.actuators.items()}
    return _plain(d)


def _each_threads(fn):
    out = {}
    for n in (1, 2, 3):
        _threads.set_threads(n)
        out[n] = fn()
    return out


def _samples_motion(n: int) -> SampledTrajectory:
    """A slow loop given as ``n`` samples at 100 Hz, from rest to rest."""
    c0 = np.array([0.45, -0.25])
    ts = np.arange(n) * 0.01
    ph = 2 * np.pi * ts / 20 - 0.5 * np.pi
    env = np.sin(np.pi * ts / ts[-1])[:, None] ** 2
    pts = c0 + 0.04 * np.stack([np.cos(ph), np.sin(ph) + 1], -1) * env
    return SampledTrajectory(ts, pts)


def test_a_long_motion_takes_several_span_groups(leg):
    """The cases below exercise the threaded path: their check grids span several groups."""
    rep = validate_motion(leg, _samples_motion(30_000), sample_hz=1, max_samples=2)
    assert rep.checked["points"] > 2 * CHECK_CHUNK


def test_a_passing_motion_gets_the_same_report_on_one_two_and_three_threads(leg):
    m = _samples_motion(30_000)
    reps = _each_threads(lambda: _report(validate_motion(leg, m, sample_hz=5)))
    assert reps[1]["valid"] is True
    assert reps[2] == reps[1]
    assert reps[3] == reps[1]


def _knee_peak_dps(leg, m) -> float:
    """The largest knee speed of the motion's samples at 200 Hz (deg/s)."""
    _threads.set_threads(1)
    return math.degrees(float(np.max(np.abs(validate_motion(leg, m, sample_hz=200).knee_rate))))


@pytest.mark.parametrize("first_failure", [False, True])
def test_a_failing_motion_gets_the_same_report_and_stops_at_the_same_group(leg, first_failure):
    """With the knee's speed limit at 70 % of the loop's peak, the loop fails in its middle
    groups (its envelope is largest there); with ``first_failure`` the engine stops after
    that group on any number of threads (the groups computed ahead are dropped, not
    merged)."""
    m = _samples_motion(30_000)
    lim = make_limits(get_device(), {"knee_max_speed_rad_s": math.radians(0.7 * _knee_peak_dps(leg, m))})
    reps = _each_threads(lambda: _report(validate_motion(leg, m, lim, sample_hz=5,
                                                         first_failure=first_failure)))
    assert reps[1]["valid"] is False
    assert reps[2] == reps[1]
    assert reps[3] == reps[1]


def test_undecided_cells_are_refined_the_same_on_every_number_of_threads(leg):
    """With the leading joint's speed limit 1e-7 above the motion's peak, cells near the
    peak are undecided by their bound and refined: the same refinement and peaks on any
    number of threads."""
    m = _samples_motion(30_000)
    _threads.set_threads(1)
    c = validate_motion(leg, m, sample_hz=1, max_samples=2).check("joint_speed")
    lim = make_limits(get_device(), {f"{c.joint}_max_speed_rad_s": math.radians(c.worst * (1 + 1e-7))})
    reps = _each_threads(lambda: _report(validate_motion(leg, m, lim, sample_hz=5)))
    assert reps[1]["checked"]["refined_points"] > 0
    assert reps[2] == reps[1]
    assert reps[3] == reps[1]


def test_a_closed_curve_of_many_laps_gets_the_same_report_on_two_threads(leg):
    ang = 2 * np.pi * np.arange(400) / 400
    c0 = np.array([0.45, -0.25])
    m = FreeformTrajectory(c0 + 0.06 * np.stack([np.cos(ang), np.sin(ang)], -1), 20.0,
                           closed=True, cycles=100, ramp_s=1000.0)
    reps = _each_threads(lambda: _report(validate_motion(leg, m, sample_hz=2)))
    assert reps[1]["checked"]["points"] > 2 * CHECK_CHUNK
    assert reps[2] == reps[1]
    assert reps[3] == reps[1]


def test_the_per_sample_pass_gives_the_same_rows_on_several_threads(leg):
    """validate() of given samples: the compiled pass fills column ranges on the threads
    (the step row reads the sample before each range's first)."""
    n = 70_000
    t = np.linspace(0.0, n / 100.0, n)
    h = 0.6 + 0.3 * np.sin(2 * np.pi * t / 7)
    k = -1.2 + 0.4 * np.cos(2 * np.pi * t / 5)
    from robot import forward_kinematics

    p = forward_kinematics(leg, h, k)
    v = np.gradient(p, t, axis=0)
    a = np.gradient(v, t, axis=0)
    s = Samples(t, p, v, a)
    reps = _each_threads(lambda: _report(validate(leg, s)))
    assert reps[2] == reps[1]
    assert reps[3] == reps[1]
    # every row of the pass, the step between samples at each range's edge included
    rows = _each_threads(lambda: _per_sample(leg, get_device(), s))
    for n in (2, 3):
        assert rows[n][1].tolist() == rows[1][1].tolist()
        for name, r in rows[1][0].items():
            np.testing.assert_array_equal(rows[n][0][name], r, err_msg=name)


@pytest.mark.parametrize("raw", ["0", "9", "two", "1.5"])
def test_a_bad_thread_count_in_the_environment_is_refused_with_its_range(monkeypatch, raw):
    monkeypatch.setenv("REHAB_VALIDATION_THREADS", raw)
    with pytest.raises(ValueError, match="REHAB_VALIDATION_THREADS must be"):
        _threads._default()


def test_the_thread_count_comes_from_the_environment(monkeypatch):
    monkeypatch.setenv("REHAB_VALIDATION_THREADS", "3")
    assert _threads._default() == 3
    monkeypatch.delenv("REHAB_VALIDATION_THREADS")
    assert 1 <= _threads._default() <= 8
