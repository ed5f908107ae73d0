"""The batched simulation path (a compiled call per 5 s of ticks) against the per-step
reference path (one tick per call, the guard after every tick): bit for bit the same
traces and outcomes, on the seed 001 demonstrations, on random circles, through a guard
breach (rolled back inside a batch) and through a stop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot.demos import seed001_demo
from robot.links import RuntimeGuard, SimLink
from robot.plans.trajectory import CircleTrajectory
from robot.runs import NotValidError, prepare, simulate
from robot.sim import ActuatorModel, SimParams
from robot.tracking import TraceRecorder
from robot.validation import validate


def _same(a, b):
    assert a.outcome.ended == b.outcome.ended
    assert a.outcome.fault == b.outcome.fault
    assert a.outcome.motion_t_s == b.outcome.motion_t_s
    assert len(a.trace) == len(b.trace) > 0
    assert a.trace == b.trace  # every column, bit for bit


@pytest.mark.parametrize("subject", [1, 2, 3])
def test_the_batched_path_gives_the_per_sample_path_bit_for_bit_on_the_seed001_demos(subject):
    d = seed001_demo(subject)
    jt = prepare(d.leg, d.trajectory)
    fast = simulate(d.leg, jt)
    per_sample = simulate(d.leg, jt, chunk_ticks=SimParams().decimation)  # one sample a call
    assert fast.outcome.ended == "completed"
    _same(fast, per_sample)


def _random_circles(n):
    rng = np.random.default_rng(20261217)
    d = seed001_demo(1)
    c = d.circle
    out = []
    while len(out) < n:
        traj = CircleTrajectory(center_m=c.center_m, radius_m=c.radius_m * rng.uniform(0.2, 1.0),
                                period_s=float(rng.uniform(1.5, 4.0)), cycles=1,
                                start_angle_rad=float(rng.uniform(0, 2 * math.pi)),
                                direction=int(rng.choice([-1, 1])), ramp_s=0.5)
        try:
            out.append(prepare(d.leg, traj))
        except NotValidError:
            continue
    return d.leg, out


def test_the_batched_path_gives_the_per_step_path_bit_for_bit_on_random_circles():
    leg, jts = _random_circles(3)
    for jt in jts:
        _same(simulate(leg, jt), simulate(leg, jt, chunk_ticks=1))
        _same(simulate(leg, jt), simulate(leg, jt, chunk_ticks=377))  # cuts off the sample grid


def test_a_guard_breach_inside_a_batch_rolls_back_to_the_per_step_result():
    d = seed001_demo(1)
    jt = prepare(d.leg, d.trajectory)
    need = np.abs(validate(d.leg, d.trajectory.sample(100)).torque_nm[:, 0])
    params = SimParams(actuator=ActuatorModel(torque_limit_nm=(0.5 * (need[0] + need.max()), 80, 10)))
    fast = simulate(d.leg, jt, params=params)
    assert fast.outcome.ended == "guard" and fast.outcome.fault.check == "tracking"
    _same(fast, simulate(d.leg, jt, params=params, chunk_ticks=1))


def _stopped(chunk_ticks):
    d = seed001_demo(2)
    jt = prepare(d.leg, d.trajectory)
    link = SimLink(d.leg, pacing="manual", initial_q=jt.start_rad, chunk_ticks=chunk_ticks)
    link.connect()
    link.attach_guard(RuntimeGuard(link.limits))
    rec = TraceRecorder(d.leg)
    link.add_sink(rec)
    rid = link.execute(jt)
    link.advance(3.217)
    link.stop()
    out = link.run_until_ended(rid)
    return out, rec.trace()


def test_a_stop_in_the_batched_path_gives_the_per_step_trace_bit_for_bit():
    (oa, ta), (ob, tb) = _stopped(None), _stopped(1)
    assert oa.ended == ob.ended == "stopped"
    assert oa.motion_t_s == ob.motion_t_s and oa.ended_t_s == ob.ended_t_s
    assert len(ta) == len(tb) and ta == tb


def test_chunk_ticks_must_be_a_positive_int():
    d = seed001_demo(1)
    for bad in (0, -3, 2.5):
        with pytest.raises(ValueError, match="chunk_ticks"):
            SimLink(d.leg, pacing="manual", chunk_ticks=bad)
