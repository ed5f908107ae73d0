"""The end-point motions the continuous-time validator checks: a trajectory as played
through a rate ramp, a time law, or any joint motion, each with its check grid."""

from __future__ import annotations

import math

import numpy as np

from ..motion import JointMotion


class _WarpedSource:
    """A trajectory played through a :class:`robot.motion.RateRamp` (wall time), as an
    end-point motion with its own check grid (jerk by the chain rule)."""

    def __init__(self, traj, ramp, duration_s: float, offset_s: float):
        self.traj, self.ramp = traj, ramp
        self.start_s = float(ramp.t0_s)
        self.total_duration_s = float(duration_s)
        self._off = offset_s
        self._D = float(traj.total_duration_s)
        self.kind = getattr(traj, "kind", "warped")

    def evaluate(self, t_s):
        t = np.asarray(t_s, dtype=float)
        tau, r, rd = self.ramp.at(t)
        done = tau >= self._D
        p, v, a = self.traj.evaluate(np.clip(tau, 0.0, self._D) + self._off)
        r = np.where(done, 0.0, r)[..., None]
        rd = np.where(done, 0.0, rd)[..., None]
        return p, v * r, a * r * r + v * rd

    def check_segments(self):
        from ..motion import SMOOTHSTEP_MAX_SLOPE
        from ..plans.trajectory import S2_MAX, _segs

        P1, P2, P3 = self.traj.derivative_bounds()
        rp = self.ramp
        rmax = max(rp.rate0, rp.rate1)
        dr = abs(rp.rate1 - rp.rate0)
        T = rp.duration_s
        j3 = P3 * rmax**3
        if T > 0.0:
            j3 += 3.0 * P2 * rmax * SMOOTHSTEP_MAX_SLOPE * dr / T + P1 * S2_MAX * dr / T**2
        base = self.traj.check_segments().max_cell_s
        h = min(self.total_duration_s / 1024, base / max(rmax, 1e-12))
        if T > 0.0:
            h = min(h, T / 64)
        n = max(1, math.ceil(self.total_duration_s / h - 1e-9))
        return _segs([(self.start_s, self.start_s + self.total_duration_s, n, j3)])


class _PlayedSource:
    """A stretch of a trajectory as played through a :class:`robot.played.TimeLaw` (rate
    ramps forwards or backwards, a loop period, a hold at the end), wall times
    ``start_s .. start_s + total_duration_s``, with a proven check grid.

    The grid splits the stretch where the law changes piece or ends a ramp and where the
    motion time crosses ``0``, the end or a multiple of the loop period (the played motion
    is smooth between those instants); on each part the end point's jerk is bounded by the
    chain rule, ``|d^3 p/dt^3| <= P3 r^3 + 3 P2 r |r'| + P1 |r''|`` with ``r <= max(rate0,
    rate1)``, ``|r'| <= |dr| SMOOTHSTEP_MAX_SLOPE / T``, ``|r''| <= |dr| S2_MAX / T^2``
    (``P1..P3`` the trajectory's :meth:`derivative_bounds`)."""

    def __init__(self, window):
        self.w = window
        self.played = window.played
        self.traj = self.played.motion.trajectory
        self.start_s = float(window.start_s)
        self.total_duration_s = float(window.duration_s)
        self.kind = getattr(self.traj, "kind", "played")

    def evaluate(self, t_s):
        return self.played.cartesian(np.atleast_1d(np.asarray(t_s, dtype=float)))

    def _crossings(self, a: float, b: float) -> list[float]:
        """Wall times in ``(a, b)`` where the motion time crosses 0, the end or a period
        multiple (the law is monotone between ``a`` and ``b``: one piece, one ramp state)."""
        pl = self.played
        tau = pl.law.at(np.array([a, b]))[0]
        ta, tb = float(tau[0]), float(tau[1])
        lo, hi = min(ta, tb), max(ta, tb)
        targets = [x for x in (0.0, pl.end_s) if lo < x < hi]
        if pl.period_s:
            k0, k1 = math.floor(lo / pl.period_s) + 1, math.ceil(hi / pl.period_s) - 1
            targets += [k * pl.period_s for k in range(k0, k1 + 1) if lo < k * pl.period_s < hi]
        out = []
        for x in sorted(set(targets)):
            u, v = a, b  # bisection on the monotone law
            for _ in range(80):
                m = 0.5 * (u + v)
                tm = float(pl.law.at(np.array([m]))[0][0])
                if (tm < x) == (ta < tb):
                    u = m
                else:
                    v = m
            out.append(0.5 * (u + v))
        return out

    def check_segments(self):
        from ..motion import SMOOTHSTEP_MAX_SLOPE
        from ..plans.trajectory import S2_MAX, _segs

        P1, P2, P3 = self.traj.derivative_bounds()
        base = self.traj.check_segments().max_cell_s
        t0, t1 = self.start_s, self.start_s + self.total_duration_s
        pieces = self.played.law.pieces
        nxt = [p.t0_s for p in pieces[1:]] + [math.inf]
        rows = []
        for p, stop in zip(pieces, nxt, strict=True):
            rp = p.ramp
            parts = [(p.t0_s, min(p.end_s, stop), True), (min(p.end_s, stop), stop, False)]
            if p is pieces[0]:
                parts.insert(0, (-math.inf, p.t0_s, False))  # held at the first start
            for a, b, ramping in parts:
                a, b = max(a, t0), min(b, t1)
                if b <= a:
                    continue
                T = rp.duration_s if ramping else 0.0
                rmax = max(rp.rate0, rp.rate1) if ramping else rp.rate1
                if not ramping and b <= p.t0_s:
                    rmax = 0.0
                j3 = P3 * rmax**3
                h = base / max(rmax, 1e-12)
                if T > 0.0:
                    dr = abs(rp.rate1 - rp.rate0)
                    j3 += 3.0 * P2 * rmax * SMOOTHSTEP_MAX_SLOPE * dr / T + P1 * S2_MAX * dr / T**2
                    h = min(h, T / 64)
                cuts = [a, *self._crossings(a, b), b]
                for u, v in zip(cuts, cuts[1:], strict=False):
                    if v > u:
                        rows.append((u, v, max(1, math.ceil((v - u) / h - 1e-9)), j3))
        if not rows:
            rows.append((t0, t1, 1, 0.0))
        return _segs(rows)


class _JointSource:
    """Any :class:`robot.motion.JointMotion`, as the end-point motion of its hip and knee
    (forward kinematics); its grid's jerk bound is *estimated* (twice the largest finite
    difference of the acceleration on the grid), so its verdict is not a proof."""

    proven = False

    def __init__(self, leg, motion):
        self.leg, self.motion = leg, motion
        self.start_s = float(getattr(motion, "start_s", 0.0))
        self.total_duration_s = float(motion.duration_s)
        self.kind = "joint motion"

    def evaluate(self, t_s):
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        js = self.motion.joint_state(t)
        h, k = js.q[:, 0], js.q[:, 1]
        hd, kd, hdd, kdd = js.qd[:, 0], js.qd[:, 1], js.qdd[:, 0], js.qdd[:, 1]
        l1, l2 = self.leg.thigh_m, self.leg.crus_m
        w = hd + kd
        e1 = np.stack([np.cos(h), np.sin(h)], -1)
        e12 = np.stack([np.cos(h + k), np.sin(h + k)], -1)
        n1 = np.stack([-e1[:, 1], e1[:, 0]], -1)
        n12 = np.stack([-e12[:, 1], e12[:, 0]], -1)
        p = l1 * e1 + l2 * e12
        v = l1 * hd[:, None] * n1 + l2 * w[:, None] * n12
        a = (l1 * (hdd[:, None] * n1 - (hd * hd)[:, None] * e1)
             + l2 * ((hdd + kdd)[:, None] * n12 - (w * w)[:, None] * e12))
        return p, v, a

    def check_segments(self):
        from ..plans.trajectory import _segs

        T = self.total_duration_s
        n = max(64, min(200_000, math.ceil(T / 1e-3)))
        t = np.linspace(self.start_s, self.start_s + T, n + 1)
        _, _, a = self.evaluate(t)
        jerk = np.linalg.norm(np.diff(a, axis=0), axis=1) / np.diff(t)
        return _segs([(self.start_s, self.start_s + T, n, 2.0 * float(jerk.max()) + 1e-9)])


def _source(leg, motion):
    """The end-point motion behind ``motion`` and whether its bounds are proven."""
    from ..motion import TrajectoryMotion, WarpedMotion

    if hasattr(motion, "check_segments") and hasattr(motion, "evaluate"):
        return motion, True
    if isinstance(motion, TrajectoryMotion):
        return motion.trajectory, True
    if isinstance(motion, WarpedMotion) and isinstance(motion.motion, TrajectoryMotion):
        tm = motion.motion
        return _WarpedSource(tm.trajectory, motion.ramp, motion.duration_s, tm._t0), True
    played = getattr(motion, "played", None)
    if played is not None and isinstance(getattr(played, "motion", None), TrajectoryMotion):
        return _PlayedSource(motion), True
    if isinstance(motion, JointMotion):
        return _JointSource(leg, motion), False
    raise TypeError(f"validate_motion: a trajectory or a JointMotion, got {type(motion).__name__}")

