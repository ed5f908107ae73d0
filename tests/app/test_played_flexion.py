"""The ankle of a flexion profile through the player's ramps (robot.played.check_played_flexion).

A flexion profile is a function of motion time, so the leg's check of a played stretch
(robot.played.check_played_motion: hip and knee) does not see the ankle; played through a
ramp its acceleration gains ``A'(tau) tau''``.  The oracle here differentiates the played
ankle angle twice by central differences on a 0.1 ms grid (no derivative of the profile,
none of the bound's terms): a short pause ramp that drives the ankle past its limit is
refused, a long one that does not is accepted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.convert import leg_from_rest
from robot.ankle_profile import AnkleProfile
from robot.motion import TrajectoryMotion
from robot.plans.circles import plan_circles
from robot.plans.trajectory import CircleTrajectory
from robot.played import LawPiece, PlayedMotion, TimeLaw, check_played_flexion, check_played_motion
from robot.validation import make_limits, validate_motion
from robot.workspace import Workspace


@pytest.fixture(scope="module")
def setup():
    leg = leg_from_rest(thigh_mm=350, shank_mm=380, hip_min_deg=0, hip_max_deg=70, knee_min_deg=-130,
                        knee_max_deg=-10)
    lim = make_limits(leg.device)
    c = plan_circles(Workspace(leg)).largest
    traj = CircleTrajectory(tuple(c.center_m), 0.3 * c.radius_m, 10.0)
    v_lim, a_lim = lim.max_speed_rad_s["ankle"], lim.max_accel_rad_s2["ankle"]
    # whole cycles at about w = a / v, so that speed and acceleration both use about 85 %
    n = max(1, round(a_lim / v_lim * traj.total_duration_s / (2 * math.pi)))
    w = 2 * math.pi * n / traj.total_duration_s
    amp = 0.85 * min(v_lim / w, a_lim / w**2)
    prof = AnkleProfile("flexion", amplitude_rad=amp, center_rad=0.0, cycles=n)
    rep = validate_motion(leg, traj, lim, ankle=prof)
    assert rep.valid, rep.failed  # the motion itself passes
    return leg, lim, TrajectoryMotion(leg, traj, prof), w


def _pause_at(w: float, ramp_s: float) -> float:
    """A pause (after 1 s of play) whose ramp is halfway through when the ankle moves
    fastest (sin(w tau) = 1 at tau = (2.5 + 2 k) pi / w; by mid-ramp the motion has gone on
    about 0.45 of the ramp)."""
    k = 0
    while (2.5 + 2 * k) * math.pi / w - 0.45 * ramp_s < 1.0:
        k += 1
    return (2.5 + 2 * k) * math.pi / w - 0.45 * ramp_s


def _paused(motion, at_s: float, ramp_s: float) -> PlayedMotion:
    law = TimeLaw((LawPiece.starting(0.0, 0.0, 1.0, 1.0, 0.0),
                   LawPiece.starting(at_s, at_s, 1.0, 0.0, ramp_s)))
    return PlayedMotion(motion, law)


def _oracle_peaks(played: PlayedMotion, t0: float, t1: float) -> tuple[float, float]:
    """Peaks of |ankle'| and |ankle''| by central differences of the played angle."""
    h = 1e-4
    t = np.arange(t0, t1, h)
    q = played.joint_state(t).q[:, 2]
    v = (q[2:] - q[:-2]) / (2 * h)
    a = (q[2:] - 2 * q[1:-1] + q[:-2]) / (h * h)
    return float(np.abs(v).max()), float(np.abs(a).max())


def test_a_short_pause_ramp_that_drives_the_ankle_past_its_limit_is_refused(setup):
    leg, lim, motion, w = setup
    at = _pause_at(w, 0.3)
    played = _paused(motion, at, 0.3)
    t0, t1 = at - 0.05, at + 0.4
    _, a = _oracle_peaks(played, t0, t1)
    assert a > lim.max_accel_rad_s2["ankle"] * 1.05  # really too much for the ankle
    # the leg's check passes it: hip and knee stay within their limits
    assert check_played_motion(leg, played, lim, t0, t1).valid
    why = check_played_flexion(played, lim, t0, t1)
    assert why is not None and why.startswith("ankle_acceleration"), why


def test_a_long_pause_ramp_within_the_ankle_limits_is_accepted(setup):
    leg, lim, motion, w = setup
    at = _pause_at(w, 6.0)
    played = _paused(motion, at, 6.0)
    t0, t1 = at - 0.05, at + 6.1
    v, a = _oracle_peaks(played, t0, t1)
    assert a <= lim.max_accel_rad_s2["ankle"] and v <= lim.max_speed_rad_s["ankle"]
    assert check_played_flexion(played, lim, t0, t1) is None


def test_the_bound_is_never_below_what_the_oracle_sees(setup):
    """Ramps from 0.2 to 8 s: whenever the oracle sees the ankle over a limit, the check
    refuses (the converse may not hold: the bound is conservative by h times a derivative
    bound, under 1 %)."""
    leg, lim, motion, w = setup
    seen = set()
    for ramp_s in (0.2, 0.5, 1.0, 2.0, 4.0, 8.0):
        at = _pause_at(w, ramp_s)
        played = _paused(motion, at, ramp_s)
        t0, t1 = at - 0.05, at + ramp_s + 0.1
        v, a = _oracle_peaks(played, t0, t1)
        over = a > lim.max_accel_rad_s2["ankle"] * (1 + 1e-3) or v > lim.max_speed_rad_s["ankle"] * (1 + 1e-3)
        within = a < lim.max_accel_rad_s2["ankle"] * 0.99 and v < lim.max_speed_rad_s["ankle"] * 0.99
        why = check_played_flexion(played, lim, t0, t1)
        if over:
            assert why is not None, (ramp_s, v, a)
        if within:
            assert why is None, (ramp_s, v, a, why)
        seen |= {"over"} if over else {"within"} if within else set()
    assert seen == {"over", "within"}  # the ramps span both sides of the limit


def test_a_foot_angle_profile_or_none_is_left_to_the_legs_check(setup):
    leg, lim, motion, w = setup
    foot = TrajectoryMotion(leg, motion.trajectory, AnkleProfile("foot_angle", foot_rad=0.1))
    for m in (foot, TrajectoryMotion(leg, motion.trajectory)):
        assert check_played_flexion(_paused(m, 3.0, 0.3), lim, 2.9, 3.4) is None


def test_the_players_pause_keeps_a_flexing_ankle_within_its_limits_wherever_it_comes(setup):
    """Through the console's player (its ramp ladder and the leg's check of a played
    stretch): pauses at eight phases of the ankle's swing, frames every millisecond from
    the pause on (60 Hz before it); the
    emitted ankle angles' finite differences stay within the ankle's limits."""
    from app.services.playback import leg_accel_limits, leg_check
    from app.viewer.player import PAUSED, Player

    leg, lim, motion, w = setup
    v_lim, a_lim = lim.max_speed_rad_s["ankle"], lim.max_accel_rad_s2["ankle"]
    worst = 0.0
    for k in range(8):
        clock = [1000.0]
        frames = []
        pl = Player(frames.append, clock=lambda c=clock: c[0], threaded=False)
        pl.play(motion, accel_limits=leg_accel_limits(lim), check=leg_check(leg, lim))
        pause_at = 1.0 + k * (2 * math.pi / w) / 8
        while clock[0] < 1000.0 + pause_at:  # the 60 Hz ticks up to the pause
            clock[0] += 1 / 60
            pl.step()
        pl.pause()
        dt = 1e-3
        while pl.state()["state"] != PAUSED:
            assert clock[0] < 1000.0 + 60.0
            clock[0] += dt
            pl.step()
        t = np.array([f.wall_s for f in frames])
        q = np.array([f.q[2] for f in frames])
        v = np.diff(q) / np.diff(t)
        a = 2.0 * np.diff(v) / (t[2:] - t[:-2])
        assert np.abs(v).max() <= v_lim * (1 + 1e-3)
        assert np.abs(a).max() <= a_lim * (1 + 1e-3), (k, np.abs(a).max() / a_lim)
        worst = max(worst, float(np.abs(a).max() / a_lim))
    assert worst > 0.8  # the ankle's limit was really in play
