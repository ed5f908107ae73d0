"""The simulated orthosis's inner loop, compiled (numba, the pattern of robot._fast).

One tick (``dt = 1 / physics_hz``): read the encoders (quantised), filter the velocity,
check the setpoint against the joint limits (defence in depth: a setpoint out of range,
speed or acceleration is refused before it is used), compute the controller's torque
(computed-torque feed-forward + PD), saturate it (torque limit through the transmission,
derated with speed), and integrate the plant over the tick with ``substeps`` RK4 steps,
the torque held (zero-order hold).

Plant state ``x`` (8,): joint angles q (3), rates qd (3), the knee motor's angle
theta_m and rate (reflected to the joint).  Hip and ankle rotors are rigid with their
joints (their inertia adds to M); the knee rotor drives the joint through the gear's
dead band (:class:`robot.sim.params.GearBacklash`).

Controller state ``c`` (8,): last measured angles (3), filtered joint velocities (3), a
flag (0 until the first measurement), the knee motor's filtered speed.

Parameter vector ``P``: see :data:`P_LAYOUT` (built by :func:`robot.sim.orthosis.pack`).
Outputs per tick (``out`` (n, 12)): measured angles (3), filtered velocities (3), joint
efforts (3: hip and ankle motor torque, the knee's torque through the gear), commanded
torques (3).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics import mass_bias_s, solve3

__all__ = ["run_ticks", "gear_torque", "P_LAYOUT", "N_P", "N_OUT"]

P_LAYOUT = {
    "kp": 0, "kd": 3, "vel_alpha": 6, "feedforward": 7,
    "rotor": 8, "motor_viscous": 11,
    "gap": 12, "gear_k": 13, "gear_c": 14,
    "fc": 15, "fv": 18, "v_smooth": 21,
    "enc_res": 22,
    "pk": 23, "pc": 26, "prest": 29, "spas_level": 32, "spas_gain": 33, "spas_thr": 36,
    "peffort": 37,
    "dt": 40, "substeps": 41,
    "lo": 42, "hi": 45, "vmax": 48, "amax": 51, "tol_pos": 54, "tol_rel": 55,
}
N_P = 56
N_OUT = 12


@njit(cache=True, nogil=True, fastmath=False, inline="always")
def gear_torque(P, x):  # pragma: no cover - compiled
    """Torque through the knee gear's dead band, N m (motor side -> joint)."""
    gap2 = 0.5 * P[12]
    d = x[6] - x[1]
    rel = x[7] - x[4]
    if d > gap2:
        return max(P[13] * (d - gap2) + P[14] * rel, 0.0)
    if d < -gap2:
        return min(P[13] * (d + gap2) + P[14] * rel, 0.0)
    return 0.0


@njit(cache=True, nogil=True, fastmath=False, inline="always")
def _deriv(K, P, x, tau, dx, M, b, r, qdd):  # pragma: no cover - compiled
    mass_bias_s(K, x[0], x[1], x[2], x[3], x[4], x[5], M, b)
    M[0, 0] += P[8]
    M[2, 2] += P[10]
    tt = gear_torque(P, x)
    for j in range(3):
        u = tau[j] if j != 1 else tt
        vj = x[3 + j]
        # patient: passive stiffness and damping, spasticity, voluntary effort
        u += -P[23 + j] * (x[j] - P[29 + j]) - P[26 + j] * vj + P[37 + j]
        s = abs(vj) - P[36]
        if s > 0.0 and P[32] > 0.0:
            u -= P[32] * P[33 + j] * s * (1.0 if vj > 0.0 else -1.0)
        # joint friction: smoothed Coulomb (x / sqrt(1 + x^2), x = qd / v_s) + viscous
        xs = vj / P[21]
        u -= P[15 + j] * xs / math.sqrt(1.0 + xs * xs) + P[18 + j] * vj
        r[j] = u - b[j]
    solve3(M, r, qdd)
    for j in range(3):
        dx[j] = x[3 + j]
        dx[3 + j] = qdd[j]
    dx[6] = x[7]
    dx[7] = (tau[1] - tt - P[11] * x[7]) / P[9]


@njit(cache=True, nogil=True, fastmath=False, inline="always")
def _table(grid, q0, dq, j, q):  # pragma: no cover - compiled
    g = grid.shape[1]
    u = (q - q0[j]) / dq[j]
    if u <= 0.0:
        return grid[j, 0]
    if u >= g - 1:
        return grid[j, g - 1]
    i = int(u)
    f = u - i
    return grid[j, i] * (1.0 - f) + grid[j, i + 1] * f


@njit(cache=True, nogil=True, fastmath=False)
def run_ticks(K, P, tq, w0, g_q0, g_dq, x, c, ref_q, ref_qd, ref_qdd, out, flag):  # noqa: C901  # pragma: no cover
    """Run ``ref_q.shape[0]`` ticks in place on ``x`` and ``c``; fill ``out``.

    ``flag`` (3,) int: on a refused setpoint ``(tick, joint, kind)`` with kind 1
    position, 2 speed, 3 acceleration, and the function returns that tick (the ticks
    before it ran); otherwise it returns -1.
    """
    n = ref_q.shape[0]
    dt = P[40]
    ns = int(P[41])
    h = dt / ns
    res = P[22]
    alpha = P[6]
    M = np.empty((3, 3))
    b = np.empty(3)
    r = np.empty(3)
    qdd = np.empty(3)
    qm = np.empty(3)
    tau = np.empty(3)
    k1 = np.empty(8)
    k2 = np.empty(8)
    k3 = np.empty(8)
    k4 = np.empty(8)
    xt = np.empty(8)
    for i in range(n):
        # -- encoders and the velocity filter ---------------------------------------
        for j in range(3):
            qm[j] = round(x[j] / res) * res
        if c[6] == 0.0:
            for j in range(3):
                c[j] = qm[j]
                c[3 + j] = 0.0
            c[6] = 1.0
        for j in range(3):
            vraw = (qm[j] - c[j]) / dt
            v = alpha * c[3 + j] + (1.0 - alpha) * vraw
            c[3 + j] = v if abs(v) > 1e-12 else 0.0  # no subnormal tails
            c[j] = qm[j]
        # -- defence in depth: the setpoint itself -----------------------------------
        for j in range(3):
            qr = ref_q[i, j]
            kind = 0
            if not (P[42 + j] - P[54] <= qr <= P[45 + j] + P[54]):
                kind = 1
            elif not (abs(ref_qd[i, j]) <= P[48 + j] * (1.0 + P[55])):
                kind = 2
            elif not (abs(ref_qdd[i, j]) <= P[51 + j] * (1.0 + P[55])):
                kind = 3
            if kind != 0:
                flag[0] = i
                flag[1] = j
                flag[2] = kind
                return i
        # -- controller --------------------------------------------------------------
        if P[7] != 0.0:
            mass_bias_s(K, ref_q[i, 0], ref_q[i, 1], ref_q[i, 2], ref_qd[i, 0], ref_qd[i, 1],
                        ref_qd[i, 2], M, b)
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += M[j, k] * ref_qdd[i, k]
                tau[j] = acc + b[j] + P[8 + j] * ref_qdd[i, j]
        else:
            for j in range(3):
                tau[j] = 0.0
        # the knee's damping acts on its motor's speed (collocated with the torque, as
        # a drive's speed loop): the joint's own rate would see the gear's dead band
        c[7] = alpha * c[7] + (1.0 - alpha) * x[7]
        for j in range(3):
            vfb = c[7] if j == 1 else c[3 + j]
            tau[j] += P[0 + j] * (ref_q[i, j] - qm[j]) + P[3 + j] * (ref_qd[i, j] - vfb)
        # -- saturation through the transmission, derated with speed -----------------
        for j in range(3):
            speed = x[7] if j == 1 else x[3 + j]
            tmax = _table(tq, g_q0, g_dq, j, x[j])
            wn = _table(w0, g_q0, g_dq, j, x[j])
            avail = tmax
            if tau[j] * speed > 0.0:
                avail = tmax * max(0.0, 1.0 - abs(speed) / wn)
            if tau[j] > avail:
                tau[j] = avail
            elif tau[j] < -avail:
                tau[j] = -avail
        # -- plant: RK4 substeps, torque held ------------------------------------------
        for _ in range(ns):
            _deriv(K, P, x, tau, k1, M, b, r, qdd)
            for m in range(8):
                xt[m] = x[m] + 0.5 * h * k1[m]
            _deriv(K, P, xt, tau, k2, M, b, r, qdd)
            for m in range(8):
                xt[m] = x[m] + 0.5 * h * k2[m]
            _deriv(K, P, xt, tau, k3, M, b, r, qdd)
            for m in range(8):
                xt[m] = x[m] + h * k3[m]
            _deriv(K, P, xt, tau, k4, M, b, r, qdd)
            for m in range(8):
                x[m] += h / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
        for j in range(3):
            out[i, j] = qm[j]
            out[i, 3 + j] = c[3 + j]
            out[i, 9 + j] = tau[j]
        out[i, 6] = tau[0]
        out[i, 7] = gear_torque(P, x)
        out[i, 8] = tau[2]
    return -1
