"""A joint trajectory controller around the simulated orthosis (no transport, no clock).

:class:`JtcSim` is what ``rehab-console sim-robot`` runs: the simulated orthosis of
:mod:`robot.sim` (1 kHz physics, its PD + feed-forward joint controller) commanded the
way ros2_control's ``joint_trajectory_controller`` commands a robot:

* a trajectory (points with positions, velocities and accelerations, interpolated
  quintically) starts at its start time (``header.stamp``; None: now) and replaces the
  current one from then on; one that starts in the past replaces it at once, inside
  (ROS 1's "understanding trajectory replacement", which ROS 2's JTC approximates);
* when the first point is after the start time, the reference at the start time is
  prepended (the JTC interpolates from where it is to the first point);
* after the last point it holds that point;
* an empty trajectory stops and holds where the leg is, at once (ROS 1's JTC; ROS 2's
  JTC rejects empty trajectories since ros2_controllers 4.5.0, see the README);
* a one-point trajectory at ``time_from_start`` 0 holds that point.

Defence in depth, as a careful robot would: a trajectory is refused when its
interpolation leaves the joint limits (:func:`robot.links.base.check_trajectory`),
when it ends in the past, or when it would jump: at the time it takes over, its
position must be within 1 deg of the current reference and its velocity within
0.02 rad/s (a hold point: within 1 deg of the measured position).

:meth:`JtcSim.decelerate` is the robot's own stop (its watchdog's): a rate ramp to rest
along the current trajectory within the acceleration limits
(:func:`robot.links.trajectory.plan_rate_ramp`), or a hold at once when none fits in
the trajectory it has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...leg import Leg
from ...motion import RateRamp
from ...sim import SimParams, SimulatedOrthosis
from ..base import START_TOLERANCE_RAD, check_trajectory
from ..limits import JointLimits, joint_limits
from ..trajectory import MAX_POINTS, DenseProfile, JointTrajectory, plan_rate_ramp, reference

__all__ = ["JtcSim", "JUMP_POSITION_RAD", "JUMP_VELOCITY_RAD_S", "Sample"]

JUMP_POSITION_RAD = START_TOLERANCE_RAD
JUMP_VELOCITY_RAD_S = 0.02
_CHUNK = 50


@dataclass
class _Active:
    start_s: float
    traj: JointTrajectory
    ramp: RateRamp
    ends_moving: bool

    def end_s(self) -> float:
        r = self.ramp
        d = self.traj.duration_s
        if r.rate1 == 0.0:
            return r.end_s if r.tau_end_s < d else math.inf
        if r.tau_end_s >= d:
            return r.end_s
        return r.end_s + (d - r.tau_end_s) / r.rate1


@dataclass(frozen=True)
class Sample:
    """One published measurement: tick ``k``, its time ``t_s`` (ticks x dt), encoder
    angles, filtered velocities and joint torques (3,) each."""

    k: int
    t_s: float
    position_rad: np.ndarray
    velocity_rad_s: np.ndarray
    effort_nm: np.ndarray


class JtcSim:
    """The simulated orthosis behind a joint trajectory controller.

    Args:
        leg: the patient (dynamics) and device.
        params: simulator parameters.
        limits: what the controller refuses to go past (default: the leg's).
        initial_q: where the leg rests at the start (default mid-range).
        publish_every: a :class:`Sample` every this many ticks (10: 100 Hz).
    """

    def __init__(self, leg: Leg, *, params: SimParams | None = None,
                 limits: JointLimits | None = None, initial_q=None, publish_every: int = 10):
        self.params = params or SimParams()
        self.limits = limits or joint_limits(leg)
        self.orth = SimulatedOrthosis(leg, params=self.params, limits=self.limits)
        q0 = np.asarray(initial_q, dtype=float) if initial_q is not None else \
            0.5 * (self.limits.lower_rad + self.limits.upper_rad)
        bad = self.limits.first_breach(q0[None, :], np.zeros((1, 3)), np.zeros((1, 3)))
        if bad is not None:
            raise ValueError(f"initial position of the {('hip', 'knee', 'ankle')[bad[1]]} "
                             "outside the limits")
        self.orth.place(q0)
        self.hold_q = q0.copy()
        self.last_q = self.orth.true_q_rad
        self.active: _Active | None = None
        self.pending: list[_Active] = []
        self.publish_every = int(publish_every)
        self.refusals = 0
        self.last_refusal: str | None = None
        self._warm_up()

    def _warm_up(self) -> None:
        """Run every compiled function once (a first call compiles or loads it, which
        would otherwise stall the control loop at the first trajectory)."""
        q = self.hold_q
        jt = JointTrajectory([0.0, 0.5, 1.0], [q, q, q], np.zeros((3, 3)), np.zeros((3, 3)))
        check_trajectory(jt, self.limits)
        reference(jt, RateRamp(0.0, 0.0, 1.0, 1.0, 0.0), np.linspace(0.0, 1.0, 5))
        plan_rate_ramp(jt, DenseProfile.of(jt), t0_s=0.0, tau0_s=0.1, rate0=1.0, rate1=0.0,
                       max_accel_rad_s2=self.limits.max_accel_rad_s2)

    @property
    def dt_s(self) -> float:
        return self.params.dt_s

    @property
    def t_s(self) -> float:
        """Time of the next tick (ticks x dt)."""
        return self.orth.t_s

    # -- the reference -----------------------------------------------------------------
    def _eval(self, a: _Active | None, t: np.ndarray):
        if a is None:
            n = t.shape[0]
            return np.repeat(self.hold_q[None, :], n, axis=0), np.zeros((n, 3)), np.zeros((n, 3))
        _, q, qd, qdd = reference(a.traj, a.ramp, t)
        done = t >= a.end_s()
        if a.ramp.rate1 == 0.0:
            done |= t >= a.ramp.end_s
        qd[done] = 0.0
        qdd[done] = 0.0
        return q, qd, qdd

    def reference_at(self, t_s: float):
        """The setpoint ``(q, qd, qdd)`` (3,) expected at ``t_s`` with what is queued."""
        a = self.active
        for p in self.pending:
            if p.start_s <= t_s:
                a = p
        q, qd, qdd = self._eval(a, np.array([float(t_s)]))
        return q[0], qd[0], qdd[0]

    def moving_expected(self) -> bool:
        """A trajectory runs whose last point is not at rest: more is expected (a stream)."""
        a = self.active
        return a is not None and a.ends_moving and a.ramp.rate1 > 0.0 and self.t_s < a.end_s()

    def moving(self) -> bool:
        a = self.active
        return a is not None and self.t_s < a.end_s() and not (
            a.ramp.rate1 == 0.0 and self.t_s >= a.ramp.end_s)

    # -- commands ----------------------------------------------------------------------
    def hold_now(self) -> None:
        """Stop and hold where the leg is, at once (an empty trajectory, an e-stop)."""
        self.active = None
        self.pending = []
        self.hold_q = self.last_q.copy()

    def submit(self, start_s: float | None, time_from_start_s, positions, velocities,
               accelerations) -> str | None:
        """Take a trajectory (points (K,), (K, 3) x 3, ``start_s`` None: now).  Returns
        None when accepted, else why it was refused (nothing changes then)."""
        now = self.t_s
        S = now if start_s is None else float(start_s)
        got = self._points(S, now, time_from_start_s, positions, velocities, accelerations)
        if isinstance(got, str):
            return got
        tfs, q, qd, qdd = got
        if tfs.shape[0] == 1 and tfs[0] == 0.0:  # hold that point
            return self._hold_point(start_s, S, now, q, qd, qdd)
        if tfs[0] > 0.0:  # from the reference at the start time to the first point
            rq, rqd, rqdd = self.reference_at(S)
            tfs = np.concatenate([[0.0], tfs])
            q, qd, qdd = (np.vstack([r[None, :], a]) for r, a in ((rq, q), (rqd, qd), (rqdd, qdd)))
        t0 = S + tfs[0]
        try:
            jt = JointTrajectory(tfs - tfs[0], q, qd, qdd)
        except ValueError as e:
            return self._refuse(str(e))
        fault = check_trajectory(jt, self.limits)
        if fault is not None:
            return self._refuse(f"{fault.reason} ({fault.joint} at {fault.t_s:.3f} s)")
        t_sw = max(t0, now)
        nq, nqd, _ = (a[0] for a in jt.evaluate([t_sw - t0]))
        if t_sw - t0 >= jt.duration_s:
            nqd = np.zeros(3)
        rq, rqd, _ = self.reference_at(t_sw)
        if np.max(np.abs(nq - rq)) > JUMP_POSITION_RAD:
            return self._refuse("it starts more than 1 deg from the current reference")
        if np.max(np.abs(nqd - rqd)) > JUMP_VELOCITY_RAD_S:
            return self._refuse("its velocity jumps from the current reference's")
        new = _Active(t0, jt, RateRamp(t0, 0.0, 1.0, 1.0, 0.0),
                      bool(np.any(np.abs(jt.velocities_rad_s[-1]) > 1e-9)))
        self.pending = [p for p in self.pending if p.start_s < t0] + [new]
        return None

    def _points(self, S: float, now: float, time_from_start_s, positions, velocities,
                accelerations):
        """``(tfs, q, qd, qdd)`` of a submitted trajectory, or why it is refused: its
        shape, finiteness, strictly increasing times, and not ending in the past."""
        try:
            tfs = np.array(time_from_start_s, dtype=float).reshape(-1)
            k = tfs.shape[0]
            q = np.array(positions, dtype=float).reshape(k, 3)
            qd = np.array(velocities, dtype=float).reshape(k, 3)
            qdd = np.array(accelerations, dtype=float).reshape(k, 3)
        except ValueError:
            return self._refuse("points need positions, velocities and accelerations of every joint")
        if not 1 <= k <= MAX_POINTS:
            return self._refuse(f"a trajectory needs 1..{MAX_POINTS} points")
        if not all(np.all(np.isfinite(a)) for a in (tfs, q, qd, qdd)) or not math.isfinite(S):
            return self._refuse("non-finite values")
        if tfs[0] < 0 or np.any(np.diff(tfs) <= 0):
            return self._refuse("time_from_start must increase strictly from >= 0")
        if S + tfs[-1] < now - 1e-9:
            return self._refuse("the trajectory ends in the past")
        return tfs, q, qd, qdd

    def _hold_point(self, start_s, S: float, now: float, q, qd, qdd) -> str | None:
        """A one-point trajectory at its start time: hold that point (from ``S``)."""
        if np.any(qd != 0) or np.any(qdd != 0):
            return self._refuse("a one-point trajectory at its start time must be at rest")
        bad = self.limits.first_breach(q, qd, qdd)
        if bad is not None:
            return self._refuse("the hold point is outside the joint limits")
        if np.max(np.abs(q[0] - self.last_q)) > JUMP_POSITION_RAD:
            return self._refuse("the hold point is more than 1 deg from the leg")
        if S <= now:
            self.active, self.pending, self.hold_q = None, [], q[0].copy()
        else:  # a hold from a later time: a trajectory that reaches it and stays
            rq, _, _ = self.reference_at(S)
            return self.submit(start_s, [0.0, 1e-3], [rq, q[0]], [[0] * 3] * 2, [[0] * 3] * 2) \
                if np.max(np.abs(rq - q[0])) <= JUMP_POSITION_RAD else \
                self._refuse("the hold point is more than 1 deg from the reference")
        return None

    def _refuse(self, reason: str) -> str:
        self.refusals += 1
        self.last_refusal = reason
        return reason

    def decelerate(self) -> float:
        """Come to rest along the current trajectory within the acceleration limits and
        hold (the robot's own stop); returns the ramp's duration, 0 when it held at
        once (no ramp fits in the trajectory it has) and -1 when it was at rest."""
        self._activate_due()
        self.pending = []
        a = self.active
        if a is None or not self.moving():
            return -1.0
        t0 = self.t_s
        tau, rate, _ = a.ramp.at(np.array([t0]))
        ramp = plan_rate_ramp(a.traj, DenseProfile.of(a.traj), t0_s=t0, tau0_s=float(tau[0]),
                              rate0=float(rate[0]), rate1=0.0,
                              max_accel_rad_s2=self.limits.max_accel_rad_s2,
                              max_speed_rad_s=self.limits.max_speed_rad_s)
        if ramp is None or ramp.tau_end_s > a.traj.duration_s:
            self.hold_now()
            return 0.0
        a.ramp = ramp
        a.ends_moving = False
        return ramp.duration_s

    # -- stepping ----------------------------------------------------------------------
    def _activate_due(self) -> None:
        t = self.t_s
        while self.pending and self.pending[0].start_s <= t + 1e-12:
            self.active = self.pending.pop(0)

    def advance(self, n: int) -> list[Sample]:
        """Run ``n`` ticks; the samples published meanwhile."""
        out: list[Sample] = []
        dt = self.dt_s
        o = self.orth
        while n > 0:
            self._activate_due()
            m = min(n, _CHUNK)
            if self.pending:  # stop the chunk at the next activation
                k_next = int(math.ceil(self.pending[0].start_s / dt - 1e-9))
                m = max(1, min(m, k_next - o.ticks))
            a = self.active
            if a is not None and math.isfinite(a.end_s()):
                k_end = int(math.ceil(a.end_s() / dt - 1e-9))
                if k_end > o.ticks:
                    m = min(m, k_end - o.ticks)
            k0 = o.ticks
            t = (k0 + np.arange(m)) * dt
            q, qd, qdd = self._eval(a, t)
            blk = o.run(q, qd, qdd)
            ran = len(blk)
            for i in range(ran):
                if (k0 + i) % self.publish_every == 0:
                    out.append(Sample(k0 + i, float(blk.t_s[i]), blk.q_rad[i].copy(),
                                      blk.qd_rad_s[i].copy(), blk.effort_nm[i].copy()))
            if ran:
                self.last_q = blk.q_rad[ran - 1].copy()
            n -= ran
            if blk.refused is not None:
                self._refuse(f"the {blk.refused[1]} setpoint left its {blk.refused[2]} limit")
                self.hold_now()
                n -= 1
                continue
            if a is not None and self.t_s >= a.end_s() and self.active is a:
                q_end, _, _ = self._eval(a, np.array([a.end_s()]))
                self.active, self.hold_q = None, q_end[0].copy()
            elif a is not None and a.ramp.rate1 == 0.0 and self.t_s >= a.ramp.end_s \
                    and self.active is a:
                q_end, _, _ = self._eval(a, np.array([a.ramp.end_s]))
                self.active, self.hold_q = None, q_end[0].copy()
        return out
