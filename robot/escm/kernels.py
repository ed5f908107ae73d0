"""The ESCM formulas of seed 000, written once (hip eq. 4-6, 38; knee eq. 20-29, 43).

Plain functions of scalars (``+ - * /`` and :func:`numpy.sqrt`, no Python objects), so that
the same text serves two callers:

* the numpy methods of :class:`robot.escm.HipESCM` / :class:`robot.escm.KneeESCM`
  and the design problems of :mod:`robot.design.escm` call them with arrays (every
  operation is elementwise);
* the compiled validator pass compiles them into its loop
  (``robot._fast``: ``njit(inline="always")(kernels.hip_pivot)`` ...).

Each caller supplies the trigonometry of the joint angle it already has: the numpy
methods ``cos``/``sin`` of the angle, the compiled pass the cosines and sines of its
inverse kinematics combined by the sum formulas (:func:`cos_sin_sum`,
:func:`sin_diff`).  The norm of a vector is the caller's too: ``hypot`` in the angle
methods, ``sqrt(x^2 + y^2)`` in the compiled pass and in ``from_trig``.  The pieces do
not call each other (a compiled inline function may only call compiled ones), and the
order of every operation is the one the compiled pass has always had: the passes'
results are bit for bit those of before this module (the tests compare them).

numba's own cache (``cache=True``) keys a compiled pass on its own file only; the cache
folder is named after every numba file of ``robot/`` (:mod:`robot._numba_cache`), so a
change here compiles the passes afresh instead of the old pass answering.

Frames and signs as :mod:`robot.escm` states them.  SI: metres, radians.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cos_sin_sum", "sin_diff", "hip_pivot", "hip_lever", "hip_lever_psi",
           "knee_nut_pivot", "knee_screw_vector", "knee_lever", "knee_lever_cross", "knee_d2",
           "knee_screw_cos_law", "knee_screw_eq42"]


# -- trigonometry of sums ---------------------------------------------------------------

def cos_sin_sum(ca, sa, cb, sb):
    """``(cos(a + b), sin(a + b))`` from the cosines and sines of ``a`` and ``b``."""
    return ca * cb - sa * sb, sa * cb + ca * sb


def sin_diff(ca, sa, cb, sb):
    """``sin(a - b)`` from the cosines and sines of ``a`` and ``b``."""
    return sa * cb - ca * sb


# -- hip (seed 000 Fig. 2b, frame of eq. 4: A1 at the origin, C1 at (a1, b1)) -----------

def hip_pivot(a1, b1, r1, c_phi, s_phi):
    """The screw pivot ``B1 = (a1 + r1 cos phi, b1 + r1 sin phi)``, ``phi = beta1 + hip``
    (eq. 4); ``|B1|`` is the screw length ``d_LS1`` (eq. 38)."""
    return a1 + r1 * c_phi, b1 + r1 * s_phi


def hip_lever(a1, b1, xb, yb, length):
    """The lever ``d1 = (yB1 a1 - xB1 b1) / |A1B1|`` (eq. 6): the signed distance from the
    hip C1 to the screw line A1B1, positive on the design branch (eq. 7); ``length`` is
    ``|A1B1|``.  Equals ``-d d_LS1 / d hip`` (eq. 39)."""
    return (yb * a1 - xb * b1) / length


def hip_lever_psi(r1, rho, c_psi, s_psi):
    """The same lever in ``psi = beta1 + hip - alpha`` (``rho = |A1C1|``, ``alpha`` the
    direction of A1 -> C1): ``r1 rho sin psi / sqrt(r1^2 + rho^2 + 2 r1 rho cos psi)``."""
    return r1 * rho * s_psi / np.sqrt(r1 ** 2 + rho ** 2 + 2 * r1 * rho * c_psi)


# -- knee (seed 000 Fig. 4b, thigh frame: C2 at the origin, x along C1C2) ----------------

def knee_nut_pivot(a2, b2, cb2, sb2):
    """The screw-nut pivot ``D2 - C2 = (-a2 - b2 cos beta2, -b2 sin beta2)`` in the thigh
    frame (B2D2 points at beta2 - 180 deg); ``cb2, sb2`` the cosine and sine of beta2.
    Its norm is ``R = |C2D2|``, its opposite's direction ``gamma``."""
    return -a2 - b2 * cb2, -b2 * sb2


def knee_screw_vector(dx, dy, c2, cq, sq):
    """``(ux, uy, ey)``: the vector E2 -> D2 (its norm is the screw working length
    ``d_LS2``, eq. 29) and the ``y`` of E2, in the thigh frame: ``(dx, dy)`` = D2 - C2 of
    :func:`knee_nut_pivot`, E2 - C2 = ``c2 (cos q, sin q)``, ``cq, sq`` the cosine and
    sine of the knee angle."""
    ey = c2 * sq
    return dx - c2 * cq, dy - ey, ey


def knee_lever(a2, b2, c2, sq, s_qb, length):
    """The knee lever ``d d_LS2 / d knee = (-a2 c2 sin q - b2 c2 sin(q - beta2)) / d_LS2``
    (corrected eq. 43; ``s_qb = sin(q - beta2)``, ``length = d_LS2``): the moment arm of
    the screw about the knee, positive on the design branch."""
    return (-a2 * c2 * sq - b2 * c2 * s_qb) / length


def knee_lever_cross(c2, ux, uy, cq, sq, length):
    """The same lever as the cross product ``(E2 - C2) x u / |u| = c2 (ux sin q - uy cos q)
    / d_LS2`` (``u`` of :func:`knee_screw_vector`).  The design problem's swarm
    (:class:`robot.design.escm.KneeProblem`) has always used this form; :func:`knee_lever`
    gives another last bit in about half the samples, so each keeps its own."""
    return c2 * (ux * sq - uy * cq) / length


def knee_d2(uy, ey, lead, length):
    """``d2 = -(y_E2 + l_LS2 u_y / d_LS2)``: the signed distance of the screw end F2 below
    the thigh line (eq. 26 with eq. 25 corrected); ``uy``, ``ey`` of
    :func:`knee_screw_vector`, ``lead`` = ``l_LS2``, ``length`` = ``d_LS2``."""
    return -(ey + lead * uy / length)


def knee_screw_cos_law(R, c2, c_qg):
    """``d_LS2 = sqrt(R^2 + c2^2 + 2 c2 R cos(q - gamma))`` (``R = |C2D2|``, ``gamma`` the
    direction of D2 -> C2; ``c_qg = cos(q - gamma)``)."""
    return np.sqrt(R ** 2 + c2 * c2 + 2 * c2 * R * c_qg)


def knee_screw_eq42(a2, b2, c2, cq, cb2, c_qb):
    """``d_LS2`` by the closed form of seed 000 eq. 42 with its sign errors corrected: eq.
    41 expands to ``a2^2 + b2^2 + c2^2 + 2 a2 c2 cos q + 2 a2 b2 cos beta2 + 2 b2 c2
    cos(q - beta2)`` (eq. 42 prints ``-`` before the last two terms)."""
    return np.sqrt(a2**2 + b2**2 + c2**2 + 2 * a2 * c2 * cq + 2 * a2 * b2 * cb2
                   + 2 * b2 * c2 * c_qb)
