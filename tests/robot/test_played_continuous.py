"""A played stretch (rate ramps forwards and backwards, loops, holds at the end) is
validated over continuous time, and the verdict holds against the independent oracle of
:mod:`tests.robot.test_continuous_oracle` (its own inverse kinematics, finite differences and
Newton-Euler torques on a grid far denser than the validator's).

What the player asks (:func:`robot.played.check_played_motion`) is proven for a
trajectory's motion: the check grid splits where the law changes piece or ends a ramp
and where the motion time crosses its end or a loop period, and bounds the jerk there by
the chain rule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot.motion import TrajectoryMotion
from robot.plans.trajectory import CircleTrajectory
from robot.played import LawPiece, PlayedMotion, TimeLaw, check_played_motion
from robot.validation import make_limits
from tests.robot.test_continuous_oracle import (
    LEGS,
    compare_with_oracle,
    inside_point,
    oracle_peaks,
    random_trajectory,
)


class _PlayedPositions:
    """The played end point as the oracle reads it: positions at wall times."""

    def __init__(self, played, t0):
        self.played, self.start_s = played, t0

    def evaluate(self, t):
        return self.played.cartesian(np.asarray(t, dtype=float))


def _random_law(rng, duration_s):
    """Start from rest, run at a rate, pause (ramp to 0), maybe resume backwards or
    forwards at another rate: the moves a player makes."""
    r1 = float(rng.uniform(0.3, 2.5))
    T1 = float(rng.uniform(0.05, 1.5))
    law = TimeLaw((LawPiece.starting(0.0, 0.0, 0.0, r1, T1),))
    t_pause = T1 + float(rng.uniform(0.0, 0.4)) * duration_s / r1
    tau = law.state_at(t_pause)[0]
    T2 = float(rng.uniform(0.05, 1.5))
    law = law.then(LawPiece.starting(t_pause, tau, r1, 0.0, T2))
    end = t_pause + T2
    if rng.uniform() < 0.6:
        t_res = end + float(rng.uniform(0.0, 0.3))
        tau = law.state_at(t_res)[0]
        r3, T3 = float(rng.uniform(0.3, 2.5)), float(rng.uniform(0.05, 1.5))
        sign = int(rng.choice([-1, 1]))
        law = law.then(LawPiece.starting(t_res, tau, 0.0, r3, T3, sign=sign))
        end = t_res + T3 + float(rng.uniform(0.1, 1.0))
    return law, end


def _check(rng, leg, kind):
    traj = random_trajectory(rng, leg, kind)
    motion = TrajectoryMotion(leg, traj)
    law, end = _random_law(rng, motion.duration_s)
    played = PlayedMotion(motion, law)
    lim = make_limits(leg.device)
    rep = check_played_motion(leg, played, lim, 0.0, end)
    assert rep.checked["proven"]
    h_or = max(min(traj.check_segments().max_cell_s / 8, end / 8000), end / 30000)
    h_or = min(h_or, min(p.ramp.duration_s for p in law.pieces if p.ramp.duration_s > 0) / 200)
    orc = oracle_peaks(leg, _PlayedPositions(played, 0.0), end, h_or)
    return compare_with_oracle(rep, orc, leg, lim, f"{kind} played through {len(law.pieces)} ramps")


@pytest.mark.parametrize("kind", ["circle", "line", "open", "samples"])
def test_no_played_stretch_called_valid_exceeds_a_limit_anywhere(kind):
    rng = np.random.default_rng({"circle": 11, "line": 12, "open": 13, "samples": 14}[kind])
    valid = checked = 0
    for i in range(60):
        v, n = _check(rng, LEGS[i % len(LEGS)], kind)
        valid += v
        checked += n
    assert 3 <= valid <= 57  # both verdicts were drawn
    assert checked > 100


def test_a_ramp_too_short_for_the_acceleration_limit_fails_and_the_oracle_agrees():
    leg = LEGS[0]
    traj = CircleTrajectory(tuple(inside_point(np.random.default_rng(1), leg, 0.35)), 0.03, 4.0)
    motion = TrajectoryMotion(leg, traj)
    lim = make_limits(leg.device)
    gentle = PlayedMotion(motion, TimeLaw((LawPiece.starting(0.0, 1.0, 0.0, 1.0, 1.0),)))
    abrupt = PlayedMotion(motion, TimeLaw((LawPiece.starting(0.0, 1.0, 0.0, 1.0, 0.002),)))  # mid-circle
    ok = check_played_motion(leg, gentle, lim, 0.0, 1.5)
    bad = check_played_motion(leg, abrupt, lim, 0.0, 0.5)
    assert ok.valid and ok.checked["proven"]
    assert not bad.valid and "joint_acceleration" in bad.failed
    orc = oracle_peaks(leg, _PlayedPositions(abrupt, 0.0), 0.5, 2e-5)
    assert max(orc["hip_acc"][0], orc["knee_acc"][0]) > min(
        lim.max_accel_rad_s2["hip"], lim.max_accel_rad_s2["knee"])


def test_a_loop_played_across_its_wraps_is_proven_and_its_grid_splits_at_each_wrap():
    from robot.validation import _PlayedSource

    leg = LEGS[0]
    # a circle returns to its start at rest: it may loop
    traj = CircleTrajectory(tuple(inside_point(np.random.default_rng(2), leg, 0.35)), 0.03, 2.0)
    motion = TrajectoryMotion(leg, traj)
    played = PlayedMotion(motion, TimeLaw.steady(0.0, 0.0, 1.0), period_s=motion.duration_s)
    win = played.window(0.5, 7.5)
    segs = _PlayedSource(win).check_segments()
    edges = set(np.round(np.concatenate([segs.t0_s, segs.t1_s]), 9))
    d = motion.duration_s  # the round and its start and stop ramps
    for wrap in (d, 2 * d):
        assert any(math.isclose(e, wrap, abs_tol=1e-9) for e in edges)
    rep = check_played_motion(leg, played, make_limits(leg.device), 0.5, 7.5)
    assert rep.valid and rep.checked["proven"]
