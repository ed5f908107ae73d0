"""Forward dynamics of the leg + orthosis: mass matrix, Coriolis and gravity, energy.

The same planar three-link chain as :func:`robot.model.inverse_dynamics` (its constants
``robot.model._consts``: the link masses, centres of mass and inertias of de Leva's
segments plus the orthosis links), written as

    M(q) qdd + b(q, qd) = tau                         (tau: actuator torques, N m)

Derivation.  In the absolute angles ``phi = T q`` (``phi1 = hip``, ``phi2 = hip +
knee``, ``phi3 = phi2 + ankle``; ``T`` lower-triangular ones) the kinetic energy is
``1/2 w' A(phi) w`` with ``A_ii = d_ii`` and ``A_ij = Re(a_ij exp(-i (phi_j - phi_i)))``
(i < j), and the potential energy is ``V = sum_i Im(gb_i exp(i phi_i))`` (world z of
every centre of mass times m g; the hip at z = 0).  Lagrange's equations give the
generalised forces of the absolute angles

    Q_i = sum_j A_ij a_j + sum_{j > i} Im(p_ij) w_j^2 - sum_{j < i} Im(p_ji) w_j^2
          + Re(gb_i exp(i phi_i)),          p_ij = a_ij exp(-i (phi_j - phi_i)),

exactly the terms of ``robot.model._kernel``, and the joint torques are ``tau = T' Q``
(virtual work).  So ``M = T' A T`` and ``b = T' Q(qdd = 0)``: no new constants, and the
tests check ``M qdd + b`` against the closed-form inverse dynamics and pinocchio's RNEA,
``M`` against CRBA, ``qdd`` against ABA, and ``V`` against pinocchio's potential energy.

Integration.  :func:`rk4_step` is the classical fourth-order Runge-Kutta step with the
torque held over the step (a 1 kHz digital controller's zero-order hold).  Its energy
error over a fixed time is O(h^4): with two substeps per 1 ms tick (the simulator's
default) a free, chaotic swing of hip, knee and a light foot drifts by less than 1e-6
of its energy above the hanging rest in 10 s (the test's random states); a single
1 ms step drifts up to about 1e-5 there.  A symplectic (Stoermer-Verlet) step would
bound the drift without secular growth but is only second order and implicit for this
non-separable Hamiltonian (M depends on q); RK4 is explicit, fourth order and, at
1-2 kHz against leg frequencies of a few Hz, far inside its stability region.

Every kernel is compiled with numba (``cache=True``), the pattern of :mod:`robot._fast`,
and works on one state (3,) at a time so the simulator can call it from its own compiled
loop; the numpy functions here loop over (N, 3) states for tests and tools.  The
validator's compiled pass takes its joint torques from here too
(:func:`torques_ankle_fixed_s`): the closed-form dynamics are written in this module
only.  numba's own cache keys a compiled function on its own file; the cache folder is
named after every numba file of ``robot/`` (:mod:`robot._numba_cache`), so a change here
compiles ``_fast``'s and ``_physics``' passes afresh.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .leg import Leg
from .model import PlanarChain, _chain, _consts

__all__ = [
    "dynamics_constants",
    "mass_matrix",
    "bias_forces",
    "gravity_forces",
    "forward_dynamics",
    "kinetic_energy",
    "potential_energy",
    "rk4_step",
    "N_CONSTS",
]

#: Layout of the constants vector (``dynamics_constants``): the same 15 numbers as the
#: validator's compiled pass (``robot._fast.joint_pass``'s ``dyn``).
N_CONSTS = 15


def dynamics_constants(leg: Leg | PlanarChain, *, sex: str = "male") -> np.ndarray:
    """``(15,)`` float: d11, d22, d33, Re/Im a12, a13, a23, Re/Im gb1, gb2, gb3."""
    k = _consts(_chain(leg, sex))
    return np.array([k.d11, k.d22, k.d33, k.a12.real, k.a12.imag, k.a13.real, k.a13.imag,
                     k.a23.real, k.a23.imag, k.gb1.real, k.gb1.imag, k.gb2.real, k.gb2.imag,
                     k.gb3.real, k.gb3.imag])


# -- compiled kernels (one state) --------------------------------------------------------

@njit(inline="always")
def _rot(ar, ai, c, s):  # pragma: no cover - compiled
    """``p = a exp(-i x)`` of ``a = ar + i ai`` and ``x`` given by its cosine and sine:
    ``(Re p, Im p) = (ar c + ai s, ai c - ar s)``."""
    return ar * c + ai * s, ai * c - ar * s


@njit(inline="always")
def torques_ankle_fixed_s(K, c1, s1, ck, sk, c12, s12, hd, kd, hdd, kdd):  # pragma: no cover
    """``(tau_hip, tau_knee, tau_ankle)`` of the inverse dynamics ``M(q) qdd + b(q, qd)``
    with the ankle held at 0 (its angle, rate and acceleration), N m: the terms of
    ``robot.model._kernel`` with ``ankle=False``, in the validator's order
    (:func:`robot._fast.joint_pass` computes every sample's torques here).

    ``K``: the 15 constants (:func:`dynamics_constants`, an array or a tuple); ``c1, s1``
    the cosine and sine of the hip, ``ck, sk`` of the knee, ``c12, s12`` of hip + knee;
    ``hd, kd, hdd, kdd`` the joint rates and accelerations."""
    w1 = hd
    a1 = hdd
    w2 = hd + kd
    a2 = hdd + kdd
    ww1 = w1 * w1
    ww2 = w2 * w2
    p12r, p12i = _rot(K[3], K[4], ck, sk)
    p13r, p13i = _rot(K[5], K[6], ck, sk)  # the ankle at 0: phi3 - phi1 = knee
    q3 = (K[2] * a2 + p13r * a1 - p13i * ww1 + K[7] * a2 - K[8] * ww2
          + K[13] * c12 - K[14] * s12)
    q2 = (K[1] * a2 + p12r * a1 - p12i * ww1 + K[7] * a2 + K[8] * ww2
          + K[11] * c12 - K[12] * s12)
    q1 = (K[0] * a1 + p12r * a2 + p12i * ww2 + p13r * a2 + p13i * ww2
          + K[9] * c1 - K[10] * s1)
    return q1 + q2 + q3, q2 + q3, q3


@njit(cache=True, nogil=True, fastmath=False, inline="always")
def mass_bias_s(K, q0, q1, q2, v0, v1, v2, M, b):  # pragma: no cover - compiled
    """Fill ``M`` (3, 3) and ``b`` (3,) (Coriolis, centrifugal and gravity) at the
    state given as scalars (the simulator's tick calls it without array views)."""
    # six trigonometric calls; the sums of angles by the addition formulas
    c0, s0 = math.cos(q0), math.sin(q0)
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    c12 = c1 * c2 - s1 * s2
    s12 = s1 * c2 + c1 * s2
    # p_ij = a_ij exp(-i x): Re = ar c + ai s, Im = ai c - ar s
    p12r, p12i = _rot(K[3], K[4], c1, s1)
    p13r, p13i = _rot(K[5], K[6], c12, s12)
    p23r, p23i = _rot(K[7], K[8], c2, s2)
    # absolute-angle mass matrix A (symmetric)
    a11 = K[0]
    a22 = K[1]
    a33 = K[2]
    a12 = p12r
    a13 = p13r
    a23 = p23r
    # M = T' A T, T lower-triangular ones: M_ij = sum_{k>=i} sum_{l>=j} A_kl
    # rK_j: row K of A summed from column j on
    r3_1 = a13 + a23 + a33
    r3_2 = a23 + a33
    r3_3 = a33
    r2_1 = a12 + a22 + a23
    r2_2 = a22 + a23
    r1_1 = a11 + a12 + a13
    M[2, 2] = r3_3
    M[2, 1] = r3_2
    M[2, 0] = r3_1
    M[1, 1] = r2_2 + r3_2
    M[1, 0] = r2_1 + r3_1
    M[0, 0] = r1_1 + r2_1 + r3_1
    M[1, 2] = M[2, 1]
    M[0, 2] = M[2, 0]
    M[0, 1] = M[1, 0]
    # bias in absolute angles: phi1 = q0, phi2 = q0 + q1, phi3 = phi2 + q2
    cp2 = c0 * c1 - s0 * s1
    sp2 = s0 * c1 + c0 * s1
    cp3 = cp2 * c2 - sp2 * s2
    sp3 = sp2 * c2 + cp2 * s2
    w1 = v0
    w2 = w1 + v1
    w3 = w2 + v2
    ww1 = w1 * w1
    ww2 = w2 * w2
    ww3 = w3 * w3
    g1 = K[9] * c0 - K[10] * s0
    g2 = K[11] * cp2 - K[12] * sp2
    g3 = K[13] * cp3 - K[14] * sp3
    Q1 = p12i * ww2 + p13i * ww3 + g1
    Q2 = -p12i * ww1 + p23i * ww3 + g2
    Q3 = -p13i * ww1 - p23i * ww2 + g3
    b[2] = Q3
    b[1] = Q2 + Q3
    b[0] = Q1 + Q2 + Q3


@njit(cache=True, nogil=True, fastmath=False)
def mass_bias_one(K, q, qd, M, b):  # pragma: no cover - compiled
    """Fill ``M`` (3, 3) and ``b`` (3,) (Coriolis, centrifugal and gravity) at (q, qd)."""
    mass_bias_s(K, q[0], q[1], q[2], qd[0], qd[1], qd[2], M, b)


@njit(cache=True, nogil=True, fastmath=False)
def gravity_one(K, q, g):  # pragma: no cover - compiled
    """Fill ``g`` (3,): the gravity torques (the bias at qd = 0)."""
    ph1 = q[0]
    ph2 = q[0] + q[1]
    ph3 = ph2 + q[2]
    g3 = K[13] * math.cos(ph3) - K[14] * math.sin(ph3)
    g2 = K[11] * math.cos(ph2) - K[12] * math.sin(ph2)
    g1 = K[9] * math.cos(ph1) - K[10] * math.sin(ph1)
    g[2] = g3
    g[1] = g2 + g3
    g[0] = g1 + g2 + g3


@njit(cache=True, nogil=True, fastmath=False, inline="always")
def solve3(M, r, x):  # pragma: no cover - compiled
    """x = M^-1 r for a symmetric positive definite (3, 3) M (the adjugate over the
    determinant: no square roots, one division)."""
    m00, m01, m02 = M[0, 0], M[0, 1], M[0, 2]
    m11, m12, m22 = M[1, 1], M[1, 2], M[2, 2]
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    inv = 1.0 / (m00 * c00 + m01 * c01 + m02 * c02)
    r0, r1, r2 = r[0], r[1], r[2]
    x[0] = (c00 * r0 + c01 * r1 + c02 * r2) * inv
    x[1] = (c01 * r0 + c11 * r1 + c12 * r2) * inv
    x[2] = (c02 * r0 + c12 * r1 + c22 * r2) * inv


@njit(cache=True, nogil=True, fastmath=False)
def forward_one(K, q, qd, tau, qdd):  # pragma: no cover - compiled
    """Fill ``qdd`` (3,) = M^-1 (tau - b)."""
    M = np.empty((3, 3))
    b = np.empty(3)
    r = np.empty(3)
    mass_bias_one(K, q, qd, M, b)
    for i in range(3):
        r[i] = tau[i] - b[i]
    solve3(M, r, qdd)


@njit(cache=True, nogil=True, fastmath=False)
def energy_one(K, q, qd):  # pragma: no cover - compiled
    """(kinetic, potential) energy, J."""
    M = np.empty((3, 3))
    b = np.empty(3)
    mass_bias_one(K, q, qd, M, b)
    t = 0.0
    for i in range(3):
        for j in range(3):
            t += qd[i] * M[i, j] * qd[j]
    ph1 = q[0]
    ph2 = q[0] + q[1]
    ph3 = ph2 + q[2]
    v = (K[9] * math.sin(ph1) + K[10] * math.cos(ph1) + K[11] * math.sin(ph2)
         + K[12] * math.cos(ph2) + K[13] * math.sin(ph3) + K[14] * math.cos(ph3))
    return 0.5 * t, v


@njit(cache=True, nogil=True, fastmath=False)
def rk4_free(K, q, qd, tau, h, n):  # pragma: no cover - compiled
    """``n`` RK4 steps of the bare chain under constant ``tau`` (in place on q, qd)."""
    M = np.empty((3, 3))
    b = np.empty(3)
    r = np.empty(3)
    kq = np.empty((4, 3))
    kv = np.empty((4, 3))
    qt = np.empty(3)
    vt = np.empty(3)
    for _ in range(n):
        for stage in range(4):
            c = 0.0 if stage == 0 else (0.5 if stage < 3 else 1.0)
            for i in range(3):
                if stage == 0:
                    qt[i] = q[i]
                    vt[i] = qd[i]
                else:
                    qt[i] = q[i] + c * h * kq[stage - 1, i]
                    vt[i] = qd[i] + c * h * kv[stage - 1, i]
                kq[stage, i] = vt[i]
            mass_bias_s(K, qt[0], qt[1], qt[2], vt[0], vt[1], vt[2], M, b)
            for i in range(3):
                r[i] = tau[i] - b[i]
            solve3(M, r, kv[stage])
        for i in range(3):
            q[i] += h / 6.0 * (kq[0, i] + 2.0 * kq[1, i] + 2.0 * kq[2, i] + kq[3, i])
            qd[i] += h / 6.0 * (kv[0, i] + 2.0 * kv[1, i] + 2.0 * kv[2, i] + kv[3, i])


# -- numpy front ends ---------------------------------------------------------------------

def _states(x, name: str) -> tuple[np.ndarray, bool]:
    a = np.asarray(x, dtype=float)
    single = a.ndim == 1
    a = np.atleast_2d(a)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (3,) or (N, 3), got {np.shape(x)}")
    return np.ascontiguousarray(a), single


def mass_matrix(leg: Leg | PlanarChain, q, *, sex: str = "male") -> np.ndarray:
    """Joint-space mass matrix, ``(3, 3)`` for q ``(3,)`` or ``(N, 3, 3)``, kg m^2."""
    K = dynamics_constants(leg, sex=sex)
    qs, single = _states(q, "q")
    out = np.empty((qs.shape[0], 3, 3))
    b = np.empty(3)
    z = np.zeros(3)
    for i in range(qs.shape[0]):
        mass_bias_one(K, qs[i], z, out[i], b)
    return out[0] if single else out


def bias_forces(leg: Leg | PlanarChain, q, qd, *, sex: str = "male") -> np.ndarray:
    """Coriolis, centrifugal and gravity torques ``b(q, qd)``, (3,) or (N, 3), N m."""
    K = dynamics_constants(leg, sex=sex)
    qs, single = _states(q, "q")
    vs, _ = _states(qd, "qd")
    out = np.empty((qs.shape[0], 3))
    M = np.empty((3, 3))
    for i in range(qs.shape[0]):
        mass_bias_one(K, qs[i], vs[i], M, out[i])
    return out[0] if single else out


def gravity_forces(leg: Leg | PlanarChain, q, *, sex: str = "male") -> np.ndarray:
    """Gravity torques ``g(q)`` (the torque that holds the leg still), N m."""
    return bias_forces(leg, q, np.zeros_like(np.asarray(q, dtype=float)), sex=sex)


def forward_dynamics(leg: Leg | PlanarChain, q, qd, tau, *, sex: str = "male") -> np.ndarray:
    """Joint accelerations ``qdd = M^-1 (tau - b)``, (3,) or (N, 3), rad/s^2.

    Args:
        q, qd: joint angles and rates (hip, knee, ankle), rad, rad/s.
        tau: actuator torques on the distal links, N m (the sign of
            :func:`robot.model.inverse_dynamics`).
    """
    K = dynamics_constants(leg, sex=sex)
    qs, single = _states(q, "q")
    vs, _ = _states(qd, "qd")
    ts, _ = _states(tau, "tau")
    out = np.empty((qs.shape[0], 3))
    for i in range(qs.shape[0]):
        forward_one(K, qs[i], vs[i], ts[i], out[i])
    return out[0] if single else out


def kinetic_energy(leg: Leg | PlanarChain, q, qd, *, sex: str = "male") -> float:
    """``1/2 qd' M(q) qd``, J, for one state."""
    K = dynamics_constants(leg, sex=sex)
    return float(energy_one(K, np.asarray(q, dtype=float), np.asarray(qd, dtype=float))[0])


def potential_energy(leg: Leg | PlanarChain, q, *, sex: str = "male") -> float:
    """Gravity potential ``sum m g z_com`` (the hip at z = 0), J, for one state."""
    K = dynamics_constants(leg, sex=sex)
    return float(energy_one(K, np.asarray(q, dtype=float), np.zeros(3))[1])


def rk4_step(leg: Leg | PlanarChain, q, qd, tau, h_s: float, n: int = 1, *,
             sex: str = "male") -> tuple[np.ndarray, np.ndarray]:
    """``n`` RK4 steps of ``h_s`` of the bare chain under constant torques: ``(q, qd)``."""
    K = dynamics_constants(leg, sex=sex)
    q1 = np.array(q, dtype=float)
    v1 = np.array(qd, dtype=float)
    rk4_free(K, q1, v1, np.asarray(tau, dtype=float), float(h_s), int(n))
    return q1, v1
