"""The simulated orthosis with its patient: plant + joint controller, stepped tick by tick.

:class:`SimulatedOrthosis` owns no thread and reads no clock: its owner (a device link,
a test, :func:`robot.runs.simulate`) hands it the setpoints of the next ticks and gets
the measurements back, so a run is a pure function of its inputs (deterministic).

The plant is the leg + orthosis of :mod:`robot.dynamics` (de Leva segments and the
device's link masses) with, from :class:`~robot.sim.params.SimParams`: the rotors'
inertia, the knee gear's backlash, joint friction, the patient's passive moments and
spasticity, drive saturation through the transmission (motor torque, or the ESCM screw
force through its lever, :mod:`robot.escm`), and absolute encoders.  The compiled
tick is :func:`robot.sim._physics.run_ticks`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..dynamics import dynamics_constants, gravity_forces
from ..leg import Leg
from ..links.limits import POSITION_TOL_RAD, RATE_TOL_REL, JointLimits, joint_limits
from ..motion import JOINT_NAMES
from . import _physics
from .params import SimParams

__all__ = ["SimulatedOrthosis", "TickBlock", "pack", "drive_tables", "REFUSAL_KINDS"]

REFUSAL_KINDS = {1: "position", 2: "speed", 3: "acceleration"}
_GRID = 512


@dataclass(frozen=True, eq=False)
class TickBlock:
    """What ``n`` ticks measured.  Arrays (n,) or (n, 3), SI.

    ``t_s``: the tick's time (the measurement is taken at its start, the torque held
    over it); ``q_rad``, ``qd_rad_s``: encoder angles and filtered velocities;
    ``effort_nm``: joint torques (hip and ankle motors, the knee through its gear);
    ``command_nm``: the saturated commanded torques; ``refused``: ``(tick, joint,
    what)`` when a setpoint was refused (the ticks from it on did not run), else None.
    """

    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    effort_nm: np.ndarray
    command_nm: np.ndarray
    refused: tuple[int, str, str] | None

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


def drive_tables(leg: Leg, params: SimParams) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                        np.ndarray]:
    """Torque limit and no-load speed against the joint angle, ``(tq (3, G), w0 (3, G),
    q0 (3,), dq (3,))`` on a uniform grid over each joint's device range +- 0.3 rad.

    Motors: the device's ``max_torque_nm`` and ``no_load_factor`` x its rated speed.
    ESCM (hip, knee): ``max_screw_force_n * lever(q)`` and ``no_load_factor`` x the
    screw's rated speed / lever (0 torque past a dead point, lever <= 0)."""
    dev = leg.device
    a = params.actuator
    tq = np.empty((3, _GRID))
    w0 = np.empty((3, _GRID))
    q0 = np.empty(3)
    dq = np.empty(3)
    mech = {}
    if dev.actuator_kind == "escm":
        from ..escm import HipESCM, KneeESCM
        from ..validation import _screw_speed_limit

        mech = {"hip": HipESCM.from_device(dev), "knee": KneeESCM.from_device(dev)}
        screw_speed = _screw_speed_limit(dev)[0]
    for j, name in enumerate(JOINT_NAMES):
        spec = dev.joint(name)
        lo, hi = spec.min_rad - 0.3, spec.max_rad + 0.3
        g = np.linspace(lo, hi, _GRID)
        q0[j], dq[j] = lo, g[1] - g[0]
        if name in mech:
            lever = np.asarray(mech[name].lever_m(g), dtype=float)
            ok = lever > 1e-6
            tq[j] = np.where(ok, a.max_screw_force_n * np.where(ok, lever, 1.0), 0.0)
            w0[j] = np.where(ok, a.no_load_factor * screw_speed / np.where(ok, lever, 1.0), 1e-9)
        else:
            tq[j] = spec.max_torque_nm.value
            w0[j] = a.no_load_factor * spec.max_speed_rad_s.value
        if a.torque_limit_nm is not None:
            tq[j] = np.minimum(tq[j], a.torque_limit_nm[j])
    return tq, w0, q0, dq


def pack(params: SimParams, limits: JointLimits) -> np.ndarray:
    """The parameter vector of :func:`robot.sim._physics.run_ticks`."""
    L = _physics.P_LAYOUT
    P = np.zeros(_physics.N_P)
    c, a, bl, f, pt = (params.controller, params.actuator, params.backlash, params.friction,
                       params.patient)

    def put(name, v):
        v = np.atleast_1d(np.asarray(v, dtype=float))
        P[L[name]:L[name] + v.size] = v

    put("kp", c.kp_nm_per_rad)
    put("kd", c.kd_nm_s_per_rad)
    put("vel_alpha", math.exp(-2.0 * math.pi * c.velocity_filter_hz * params.dt_s))
    put("feedforward", 1.0 if c.feedforward else 0.0)
    put("rotor", a.rotor_inertia_kg_m2)
    put("motor_viscous", a.motor_viscous_nm_s_per_rad)
    put("gap", bl.gap_rad)
    put("gear_k", bl.stiffness_nm_per_rad)
    put("gear_c", bl.damping_nm_s_per_rad)
    put("fc", f.coulomb_nm)
    put("fv", f.viscous_nm_s_per_rad)
    put("v_smooth", f.smoothing_rad_s)
    put("enc_res", params.encoder.resolution_rad)
    put("pk", pt.stiffness_nm_per_rad)
    put("pc", pt.damping_nm_s_per_rad)
    put("prest", pt.rest_angle_rad)
    put("spas_level", pt.spasticity_level)
    put("spas_gain", pt.spasticity_gain_nm_s_per_rad)
    put("spas_thr", pt.spasticity_threshold_rad_s)
    put("peffort", pt.effort_nm)
    put("dt", params.dt_s)
    put("substeps", params.substeps)
    put("lo", limits.lower_rad)
    put("hi", limits.upper_rad)
    put("vmax", limits.max_speed_rad_s)
    put("amax", limits.max_accel_rad_s2)
    put("tol_pos", POSITION_TOL_RAD)
    put("tol_rel", RATE_TOL_REL)
    if P[L["rotor"] + 1] <= 0:
        raise ValueError("the knee rotor inertia must be > 0 (it carries the gear's motor side)")
    return P


class SimulatedOrthosis:
    """Leg + orthosis + patient + joint controller at ``params.physics_hz``.

    Args:
        leg: the patient (its device gives the drive limits and link masses).
        params: :class:`SimParams` (defaults: every value assumed, see its BASIS).
        limits: the setpoint limits checked on every tick (default: the leg's ranges
            and the device's speeds and accelerations).
        sex: de Leva column of the segments.
    """

    def __init__(self, leg: Leg, *, params: SimParams | None = None,
                 limits: JointLimits | None = None, sex: str = "male"):
        self.leg = leg
        self.params = params or SimParams()
        self.limits = limits or joint_limits(leg)
        self.K = dynamics_constants(leg, sex=sex)
        self._chain_sex = sex
        self.P = pack(self.params, self.limits)
        self._tq, self._w0, self._gq0, self._gdq = drive_tables(leg, self.params)
        self.x = np.zeros(8)
        self.c = np.zeros(8)
        self.ticks = 0
        self._flag = np.zeros(3, dtype=np.int64)
        self.place(np.array([0.5 * (self.limits.lower_rad[j] + self.limits.upper_rad[j])
                             for j in range(3)]), settle=False)

    @property
    def dt_s(self) -> float:
        return self.params.dt_s

    @property
    def t_s(self) -> float:
        """Time of the next tick, s (ticks x dt: exact multiples, no accumulated sum)."""
        return self.ticks * self.params.dt_s

    @property
    def true_q_rad(self) -> np.ndarray:
        return self.x[:3].copy()

    @property
    def true_qd_rad_s(self) -> np.ndarray:
        return self.x[3:6].copy()

    def place(self, q_rad, *, settle: bool = True) -> None:
        """Put the leg at rest at ``q_rad`` (3,) and let it settle under a hold there for
        ``params.settle_s`` (not counted in :attr:`t_s`).  The knee's motor side starts
        in contact on the side that gravity loads."""
        q = np.asarray(q_rad, dtype=float).reshape(3)
        g = gravity_forces(self.leg, q, sex=self._chain_sex)
        bl = self.params.backlash
        self.x[:3] = q
        self.x[3:6] = 0.0
        self.x[6] = q[1] + math.copysign(0.5 * bl.gap_rad, g[1]) + g[1] / bl.stiffness_nm_per_rad
        self.x[7] = 0.0
        self.c[:] = 0.0
        n = int(round(self.params.settle_s * self.params.physics_hz)) if settle else 0
        if n:
            hold = np.repeat(q[None, :], n, axis=0)
            z = np.zeros_like(hold)
            saved = self.ticks
            self.run(hold, z, z)
            self.ticks = saved

    def run(self, ref_q, ref_qd, ref_qdd) -> TickBlock:
        """Run one tick per setpoint row ((n, 3) each, rad, rad/s, rad/s^2)."""
        rq, rv, ra = (np.ascontiguousarray(a, dtype=float) for a in (ref_q, ref_qd, ref_qdd))
        n = rq.shape[0]
        if rq.shape != (n, 3) or rv.shape != (n, 3) or ra.shape != (n, 3):
            raise ValueError("setpoints: q, qd, qdd of shape (n, 3)")
        out = np.empty((n, _physics.N_OUT))
        stop = _physics.run_ticks(self.K, self.P, self._tq, self._w0, self._gq0, self._gdq,
                                  self.x, self.c, rq, rv, ra, out, self._flag)
        done = n if stop < 0 else int(stop)
        t = (self.ticks + np.arange(done)) * self.params.dt_s
        self.ticks += done
        refused = None
        if stop >= 0:
            refused = (int(self._flag[0]), JOINT_NAMES[int(self._flag[1])],
                       REFUSAL_KINDS[int(self._flag[2])])
        o = out[:done]
        return TickBlock(t, o[:, 0:3], o[:, 3:6], o[:, 6:9], o[:, 9:12], refused)
