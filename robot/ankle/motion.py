"""The ankle trainer's exercise as a continuous motion of the foot plate.

:class:`AnkleMotion` is a :class:`robot.motion.JointMotion` whose joints are the plate's
angles: ``q[:, 0] = theta`` (plantar/dorsiflexion), ``q[:, 1] = psi``
(inversion/eversion), ``q[:, 2] = 0``; ``p_m`` holds ``(theta, psi)`` too (the plate has
no end point in metres).  It evaluates the same formula the exercise was sampled from
(:mod:`robot.ankle.exercises`: the ellipse's circle with its phase ramps, the line's
minimum-jerk out-and-back, the drawn curve's 4-3-...-3-4 or periodic spline), at any
time.  Given samples are played through a natural C2 cubic spline (the interpolant a
controller would run; it passes through every sample).
"""

from __future__ import annotations

import math

import numpy as np

from ..motion import JointState

__all__ = ["AnkleMotion"]


class _Spline:
    """(theta, psi) through given samples, C2 (scipy's natural cubic spline)."""

    def __init__(self, t_s: np.ndarray, q: np.ndarray):
        from scipy.interpolate import CubicSpline

        self._t0 = float(t_s[0])
        self.total_duration_s = float(t_s[-1] - t_s[0])
        self._cs = CubicSpline(np.asarray(t_s, dtype=float) - self._t0, q, axis=0, bc_type="natural")

    def evaluate(self, t_s):
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.total_duration_s)
        return self._cs(t), self._cs(t, 1), self._cs(t, 2)


class AnkleMotion:
    """The foot plate's (theta, psi) against time from 0 (module docstring).

    ``figure`` is a sagittal trajectory kind (``evaluate(t) -> p, v, a``,
    ``total_duration_s``) on a unit figure; ``(theta, psi) = offset + matrix @ p``.
    Build it with :meth:`from_path`.
    """

    def __init__(self, figure, offset_rad=(0.0, 0.0), matrix=((1.0, 0.0), (0.0, 1.0)), *,
                 kind: str = "samples"):
        self.figure = figure
        self.offset = np.asarray(offset_rad, dtype=float).reshape(2)
        self.matrix = np.asarray(matrix, dtype=float).reshape(2, 2)
        self.kind = kind

    @property
    def duration_s(self) -> float:
        return float(self.figure.total_duration_s)

    @classmethod
    def from_path(cls, path) -> AnkleMotion:
        """The motion of an :class:`robot.ankle.exercises.AnklePath` built by
        ``ellipse_path``, ``line_path``, ``freeform_path`` (from its ``spec``) or
        ``samples_path`` (its samples)."""
        from ..plans.trajectory import CircleTrajectory, FreeformTrajectory, LineTrajectory

        s, kind = path.spec, path.kind
        if kind == "ellipse":
            fig = CircleTrajectory((0.0, 0.0), 1.0, s["period_s"], cycles=s["cycles"],
                                   start_angle_rad=math.radians(s["start_angle_deg"]),
                                   direction=1 if s["direction"] == "ccw" else -1,
                                   ramp_s=s["ramp_s"])
            return cls(fig, np.radians(s["center_deg"]), np.diag(np.radians(s["radii_deg"])),
                       kind=kind)
        if kind == "line":
            fig = LineTrajectory((0.0, 0.0), (1.0, 0.0), s["duration_s"], cycles=s["cycles"])
            a, b = np.radians(s["start_deg"]), np.radians(s["end_deg"])
            return cls(fig, a, [[b[0] - a[0], 0.0], [b[1] - a[1], 0.0]], kind=kind)
        if kind == "freeform":
            fig = FreeformTrajectory(np.radians(np.asarray(s["waypoints_deg"], dtype=float)),
                                     s["duration_s"], closed=s["closed"], cycles=s["cycles"])
            return cls(fig, kind=kind)
        q = np.stack([np.asarray(path.theta_rad), np.asarray(path.psi_rad)], axis=-1)
        return cls(_Spline(np.asarray(path.t_s), q), kind="samples")

    def joint_state(self, t_s) -> JointState:
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        p, v, a = self.figure.evaluate(t)
        M = self.matrix
        ang = self.offset + p @ M.T
        z = np.zeros((t.shape[0], 1))
        q = np.concatenate([ang, z], axis=1)
        qd = np.concatenate([v @ M.T, z], axis=1)
        qdd = np.concatenate([a @ M.T, z], axis=1)
        return JointState(t, q, qd, qdd, ang, np.ones(t.shape[0], dtype=bool))
