"""Rigid-body model of the orthosis carrying the patient's leg: hip, knee and ankle.

Frames and signs
----------------
World frame (the 3D scene, DESIGN.md): metres, x forward, y lateral, z up.  The
sagittal plane of the 2D workspace, ``(x, y_up)``, maps to ``(x, lateral, z)``: a point
``(x, y)`` of :func:`robot.leg.forward_kinematics` is the world point ``(x, y0, y)``, with
``y0`` the leg's lateral offset (``lateral_m``, +y for the left leg, -y for the right
one, since y = z x x points to the patient's left; default 0).

All three joints turn about the world's -y axis, so a positive angle is counter-clockwise
in the sagittal plane (from +x towards +z):

* hip: thigh angle from +x (raising the thigh moves the knee to +z);
* knee: shank relative to thigh, flexion negative;
* ankle: foot relative to the perpendicular of the shank, dorsiflexion positive.  At
  ankle 0 the foot points along the shank direction turned by +90 deg (for a shank
  hanging down, the toes point forward).

Link frames (pinocchio joint frames, also the URDF links ``thigh``, ``shank``,
``foot``): origin at the joint, x along the segment towards its distal end (knee, ankle,
toe tip), y = world y (lateral), z = x turned +90 deg in the sagittal plane.  A planar
offset ``(along, normal)`` in a link is the 3D point ``(along, 0, normal)``.

Frames of :meth:`LegModel.frame_placements` (4x4 homogeneous, world; rotation = the link
frame's axes): ``hip``, ``thigh`` (both the thigh frame at the hip), ``knee``, ``shank``
(shank frame at the knee), ``ankle``, ``foot`` (foot frame at the ankle, x towards the
toes), ``heel``, ``toe`` (foot's ends on its heel-toe axis), ``foot_plate`` (the
orthosis foot plate centre, midway heel-toe) and ``thigh_com``, ``shank_com``,
``foot_com`` (each link's combined centre of mass, patient plus orthosis).

Mass model
----------
Each link carries the patient segment (:mod:`robot.anthropometry`, de Leva 1996 Table 4)
plus the orthosis link mass from ``device.links`` (``thigh_mass_kg``, ``shank_mass_kg``,
``foot_mass_kg``; 0 when a device gives none).  The orthosis link is modelled as a
uniform slender rod over the link (thigh: hip-knee, shank: knee-ankle, foot plate:
heel-toe), so its centre of mass is at mid-link on the link axis and its inertia about
that point is ``m L^2 / 12`` across the link and 0 along it.  Gravity is ``-z`` (``-y``
in sagittal terms) at ``GRAVITY_M_S2`` for both postures: the posture changes the hip
cap (``robot.leg``), not the direction of gravity in the leg's frame.

Two implementations of the same dynamics:

* :class:`LegModel` (pinocchio): frame placements, Jacobian, ``rnea``, URDF export;
* :func:`inverse_dynamics`: a closed-form planar three-link inverse dynamics in pure
  numpy, vectorised over samples (millions of samples per second), checked against
  pinocchio and against a Lagrangian by finite differences in ``tests/robot/test_model.py``.
"""

from __future__ import annotations

import functools
import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .anthropometry import SegmentInertials, segment_inertials
from .errors import InputError
from .leg import Leg

__all__ = [
    "GRAVITY_M_S2",
    "JOINT_NAMES",
    "FRAME_NAMES",
    "LinkInertial",
    "PlanarChain",
    "PlanarJacobian",
    "LegModel",
    "planar_chain",
    "build_model",
    "inverse_dynamics",
    "inverse_dynamics_hip_knee",
    "ankle_jacobian",
    "singularity_margin",
]

GRAVITY_M_S2 = 9.81
JOINT_NAMES: tuple[str, str, str] = ("hip", "knee", "ankle")
LINK_NAMES: tuple[str, str, str] = ("thigh", "shank", "foot")
FRAME_NAMES: tuple[str, ...] = (
    "hip", "thigh", "knee", "shank", "ankle", "foot", "heel", "toe", "foot_plate",
    "thigh_com", "shank_com", "foot_com",
)


# -- mass properties -------------------------------------------------------------------

@dataclass(frozen=True)
class LinkInertial:
    """Mass properties of one moving link (patient segment + orthosis link).

    Attributes:
        name: ``"thigh"``, ``"shank"`` or ``"foot"``.
        mass_kg: total mass, kg.
        com_m: centre of mass ``(along, normal)`` in the link frame, m (3D:
            ``(along, 0, normal)``).
        inertia_kg_m2: 3x3 inertia tensor about the centre of mass in the link axes
            (x along, y lateral, z normal), kg m^2, as nested tuples.
    """

    name: str
    mass_kg: float
    com_m: tuple[float, float]
    inertia_kg_m2: tuple[tuple[float, float, float], ...]

    @property
    def sagittal_inertia_kg_m2(self) -> float:
        """Moment of inertia about the lateral (joint) axis through the COM, kg m^2."""
        return self.inertia_kg_m2[1][1]

    @property
    def com_3d_m(self) -> np.ndarray:
        return np.array([self.com_m[0], 0.0, self.com_m[1]])


@dataclass(frozen=True)
class PlanarChain:
    """Everything the dynamics needs, SI.

    Attributes:
        thigh_m: hip-knee axis distance, m.  ``shank_m``: knee-ankle, m.
        links: (thigh, shank, foot) :class:`LinkInertial`.
        heel_m, toe_m: the foot's ends along the foot axis from the ankle, m (heel < 0).
        gravity_m_s2: gravity magnitude, m/s^2 (direction: world -z).
    """

    thigh_m: float
    shank_m: float
    links: tuple[LinkInertial, LinkInertial, LinkInertial]
    heel_m: float
    toe_m: float
    gravity_m_s2: float = GRAVITY_M_S2

    @property
    def foot_plate_m(self) -> float:
        return 0.5 * (self.heel_m + self.toe_m)

    @property
    def total_mass_kg(self) -> float:
        return sum(link.mass_kg for link in self.links)


def _rod(mass: float, start: float, end: float) -> tuple[float, np.ndarray, np.ndarray]:
    """A uniform slender rod on the link x axis: (mass, com (3,), inertia about com)."""
    length = end - start
    i_across = mass * length * length / 12.0
    return mass, np.array([0.5 * (start + end), 0.0, 0.0]), np.diag([0.0, i_across, i_across])


def _combine(name: str, parts: list[tuple[float, np.ndarray, np.ndarray]]) -> LinkInertial:
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i in parts:
        d = c - com
        inertia += i + m * (d @ d * np.eye(3) - np.outer(d, d))
    return LinkInertial(
        name=name,
        mass_kg=float(mass),
        com_m=(float(com[0]), float(com[2])),
        inertia_kg_m2=tuple(tuple(float(v) for v in row) for row in inertia),
    )


def _orthosis_mass(leg: Leg, key: str) -> float:
    limit = leg.device.links.get(key)
    return 0.0 if limit is None else float(limit.value)


@functools.lru_cache(maxsize=256)
def planar_chain(leg: Leg, *, sex: str = "male") -> PlanarChain:
    """The leg's links: de Leva segments plus the orthosis links of ``leg.device``.

    Cached per ``(leg, sex)``; the leg holds its device's value, so a device file
    overwritten under the same id gives a new leg and a new chain.
    """
    segs = segment_inertials(leg, sex=sex)
    links = []
    for seg in segs:
        patient = (seg.mass_kg, np.array([seg.com_m, 0.0, 0.0]),
                   np.diag([seg.inertia_long_kg_m2, seg.inertia_kg_m2, seg.inertia_trans_kg_m2]))
        orthosis = _rod(_orthosis_mass(leg, f"{seg.name}_mass_kg"), seg.start_m, seg.end_m)
        links.append(_combine(seg.name, [patient, orthosis]))
    return PlanarChain(
        thigh_m=leg.thigh_m, shank_m=leg.shank_m, links=tuple(links),  # type: ignore[arg-type]
        heel_m=segs.foot.start_m, toe_m=segs.foot.end_m,
    )


def _chain(leg_or_chain: Leg | PlanarChain, sex: str) -> PlanarChain:
    if isinstance(leg_or_chain, PlanarChain):
        return leg_or_chain
    return planar_chain(leg_or_chain, sex=sex)


# -- closed-form inverse dynamics ------------------------------------------------------
#
# Absolute link angles phi1 = q1, phi2 = q1 + q2, phi3 = q1 + q2 + q3 (phi3 is the
# shank-aligned frame turned by the ankle; the foot frame is that turned by a further
# +90 deg, folded into the foot's COM below).  In complex numbers z_k = exp(i phi_k),
# the centre of mass of link k is  sum_{j<k} l_j z_j + c_k z_k  (c_k its COM, complex, in
# its frame), so with w_kj = l_j (j < k), w_kk = c_k:
#
#   T = 1/2 sum_jl D_jl phi'_j phi'_l,   D_jl = Re(A_jl exp(i(phi_j - phi_l))) + I_j [j = l]
#   A_jl = sum_{k >= max(j,l)} m_k w_kj conj(w_kl),   V = g sum_j Im(B_j z_j),
#   B_j = sum_{k >= j} m_k w_kj.
#
# Lagrange's equations in the absolute angles reduce to (P_jl = A_jl exp(i(phi_j-phi_l)))
#
#   Q_j = D_jj phi''_j + sum_{l != j} [Re(P_jl) phi''_l + Im(P_jl) phi'_l^2] + g Re(B_j z_j)
#
# and the joint torques are tau_i = sum_{j >= i} Q_j (phi = S q, tau = S^T Q).

@dataclass(frozen=True)
class _Consts:
    d11: float
    d22: float
    d33: float
    a12: complex
    a13: complex
    a23: complex
    gb1: complex
    gb2: complex
    gb3: complex


@functools.lru_cache(maxsize=256)
def _consts(chain: PlanarChain) -> _Consts:
    l1, l2 = chain.thigh_m, chain.shank_m
    th, sh, ft = chain.links
    m1, m2, m3 = th.mass_kg, sh.mass_kg, ft.mass_kg
    c1 = complex(*th.com_m)
    c2 = complex(*sh.com_m)
    c3 = 1j * complex(*ft.com_m)  # foot frame = phi3 frame turned by +90 deg
    g = chain.gravity_m_s2
    return _Consts(
        d11=th.sagittal_inertia_kg_m2 + m1 * abs(c1) ** 2 + (m2 + m3) * l1 * l1,
        d22=sh.sagittal_inertia_kg_m2 + m2 * abs(c2) ** 2 + m3 * l2 * l2,
        d33=ft.sagittal_inertia_kg_m2 + m3 * abs(c3) ** 2,
        a12=m2 * l1 * c2.conjugate() + m3 * l1 * l2,
        a13=m3 * l1 * c3.conjugate(),
        a23=m3 * l2 * c3.conjugate(),
        gb1=g * (m1 * c1 + (m2 + m3) * l1),
        gb2=g * (m2 * c2 + m3 * l2),
        gb3=g * (m3 * c3),
    )


def _cos_sin(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin by the half-angle tangent: t = tan(x/2), cos = 2/(1+t^2) - 1,
    sin = 2t/(1+t^2).  numpy's float64 tan is vectorised (SIMD) on x86 where sin and
    cos are not, so this is about 4x faster than np.cos + np.sin, within a few ulp."""
    t = np.multiply(x, 0.5)
    np.tan(t, out=t)
    u = np.multiply(t, t)
    u += 1.0
    np.divide(2.0, u, out=u)
    t *= u
    u -= 1.0
    return u, t


def _lin(*terms) -> np.ndarray | float:
    """Sum of ``a * b`` (or ``-a * b`` for a term ``(a, b, -1)``) over the terms, skipping
    terms whose ``a`` is an exact float zero (most COM offsets across a link are 0)."""
    acc = None
    for term in terms:
        a, b = term[0], term[1]
        neg = len(term) == 3
        if isinstance(a, float) and a == 0.0:
            continue
        prod = a * b
        if acc is None:
            acc = np.asarray(prod, dtype=float)
            if neg:
                acc = np.negative(acc, out=acc) if acc.ndim else -acc
        elif neg:
            acc -= prod
        else:
            acc += prod
    return 0.0 if acc is None else acc


def _p(a: complex, c, s) -> tuple:
    """P = a * exp(-i x) with (c, s) = (cos x, sin x): (Re P, Im P)."""
    ar, ai = a.real, a.imag
    return _lin((ar, c), (ai, s)), _lin((ai, c), (ar, s, -1))


def _kernel(k: _Consts, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, out: np.ndarray,
            ankle: bool) -> None:
    c1, s1 = _cos_sin(q[:, 0])
    c2, s2 = _cos_sin(q[:, 1])
    cc2 = c1 * c2 - s1 * s2  # cos(phi2), sin(phi2)
    ss2 = s1 * c2 + c1 * s2
    w1 = qd[:, 0]
    a1 = qdd[:, 0]
    w2 = w1 + qd[:, 1]
    a2 = a1 + qdd[:, 1]
    if ankle:
        c3, s3 = _cos_sin(q[:, 2])
        cc3 = cc2 * c3 - ss2 * s3
        ss3 = ss2 * c3 + cc2 * s3
        c23 = c2 * c3 - s2 * s3
        s23 = s2 * c3 + c2 * s3
        w3 = w2 + qd[:, 2]
        a3 = a2 + qdd[:, 2]
        p23r, p23i = _p(k.a23, c3, s3)
    else:
        cc3, ss3, c23, s23 = cc2, ss2, c2, s2
        w3, a3 = w2, a2
        p23r, p23i = k.a23.real, k.a23.imag
    ww1 = w1 * w1
    ww2 = w2 * w2
    ww3 = ww2 if not ankle else w3 * w3
    p12r, p12i = _p(k.a12, c2, s2)
    p13r, p13i = _p(k.a13, c23, s23)
    q3 = _lin((k.d33, a3), (p13r, a1), (p13i, ww1, -1), (p23r, a2), (p23i, ww2, -1),
              (k.gb3.real, cc3), (k.gb3.imag, ss3, -1))
    q2 = _lin((k.d22, a2), (p12r, a1), (p12i, ww1, -1), (p23r, a3), (p23i, ww3),
              (k.gb2.real, cc2), (k.gb2.imag, ss2, -1))
    q1 = _lin((k.d11, a1), (p12r, a2), (p12i, ww2), (p13r, a3), (p13i, ww3),
              (k.gb1.real, c1), (k.gb1.imag, s1, -1))
    out[:, 2] = q3
    q2 += q3
    out[:, 1] = q2
    q1 += q2
    out[:, 0] = q1


_CHUNK = 8192  # samples per kernel call: the temporaries stay in cache
_PARALLEL_MIN = 8 * _CHUNK  # fewer samples than this run in the calling thread
_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def _pool() -> ThreadPoolExecutor:
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max_workers=_max_threads(),
                                       thread_name_prefix="rehab-dynamics")
        return _POOL


def _max_threads() -> int:
    return max(1, min(4, os.cpu_count() or 1))


def _block(k: _Consts, q, qd, qdd, out, lo: int, hi: int, ankle: bool) -> None:
    for start in range(lo, hi, _CHUNK):
        sl = slice(start, min(start + _CHUNK, hi))
        _kernel(k, q[sl], qd[sl], qdd[sl], out[sl], ankle)


def _as_samples(name: str, x, width: int) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 1 and a.shape[0] == width:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != width:
        raise InputError(name, list(np.shape(x)), f"shape (N, {width})",
                         f"{name} must have shape (N, {width}), got {np.shape(x)}")
    return a


def _run(chain: PlanarChain, q, qd, qdd, width: int, out, threads: int | None) -> np.ndarray:
    single = np.ndim(q) == 1
    q = _as_samples("q", q, width)
    qd = _as_samples("qd", qd, width)
    qdd = _as_samples("qdd", qdd, width)
    n = q.shape[0]
    if qd.shape[0] != n or qdd.shape[0] != n:
        raise InputError("qd", [q.shape[0], qd.shape[0], qdd.shape[0]], "the same N for q, qd, qdd",
                         "q, qd and qdd must hold the same number of samples")
    if out is None:
        out = np.empty((n, 3))
    elif out.shape != (n, 3):
        raise InputError("out", list(out.shape), f"shape ({n}, 3)",
                         f"out must have shape ({n}, 3), got {out.shape}")
    k = _consts(chain)
    ankle = width == 3
    workers = _max_threads() if threads is None else max(1, int(threads))
    nchunks = -(-n // _CHUNK)
    workers = min(workers, nchunks)
    if workers <= 1 or (threads is None and n < _PARALLEL_MIN):
        _block(k, q, qd, qdd, out, 0, n, ankle)
    else:
        # numpy releases the GIL inside each ufunc: blocks of chunks run in parallel
        edges = [min(n, (nchunks * i // workers) * _CHUNK) for i in range(workers + 1)]
        blocks = [(lo, hi) for lo, hi in zip(edges[:-1], edges[1:], strict=True) if hi > lo]
        futures = [_pool().submit(_block, k, q, qd, qdd, out, lo, hi, ankle)
                   for lo, hi in blocks[1:]]
        _block(k, q, qd, qdd, out, *blocks[0], ankle)  # the caller takes the first block
        for f in futures:
            f.result()
    return out[0] if single else out


def inverse_dynamics(leg: Leg | PlanarChain, q, qd, qdd, *, sex: str = "male",
                     out: np.ndarray | None = None, threads: int | None = None) -> np.ndarray:
    """Joint torques of the hip, knee and ankle, closed form, vectorised.

    Args:
        leg: the patient profile (its :func:`planar_chain` is cached) or a chain.
        q: joint angles ``(hip, knee, ankle)``, shape ``(N, 3)`` (or ``(3,)``), rad.
        qd: joint rates, same shape, rad/s.  qdd: accelerations, rad/s^2.
        sex: de Leva column when ``leg`` is a :class:`~robot.leg.Leg`.
        out: optional ``(N, 3)`` float array to write into.
        threads: worker threads; ``None`` (default) uses up to 4 (the CPU count) from
            8 chunks of 8192 samples on and the calling thread below that; 1 never
            leaves the calling thread.  Results do not depend on it.

    Returns:
        ``tau``, shape ``(N, 3)`` (or ``(3,)``), N m: the torque each joint's actuator
        applies to its distal link about the joint axis (counter-clockwise positive in
        the sagittal plane, like the angles), including gravity (world -z).
    """
    return _run(_chain(leg, sex), q, qd, qdd, 3, out, threads)


def inverse_dynamics_hip_knee(leg: Leg | PlanarChain, q, qd, qdd, *, sex: str = "male",
                              out: np.ndarray | None = None,
                              threads: int | None = None) -> np.ndarray:
    """:func:`inverse_dynamics` with the ankle held at 0 (q, qd, qdd of the ankle zero).

    Args:
        q, qd, qdd: ``(hip, knee)``, shape ``(N, 2)`` (or ``(2,)``), rad, rad/s, rad/s^2.
        sex, out, threads: as for :func:`inverse_dynamics`.

    Returns:
        ``tau``, shape ``(N, 3)`` (or ``(3,)``), N m: hip, knee and the ankle torque that
        holds the foot at 0.
    """
    return _run(_chain(leg, sex), q, qd, qdd, 2, out, threads)


# -- planar kinematics helpers -----------------------------------------------------------

def ankle_jacobian(leg: Leg, hip_rad, knee_rad) -> np.ndarray:
    """d(ankle point)/d(hip, knee) in the sagittal plane, shape ``broadcast + (2, 2)``, m/rad.

    Rows (x, y_up), columns (hip, knee).  ``det = l1 l2 sin(knee)``.
    """
    h = np.asarray(hip_rad, dtype=float)
    hk = h + np.asarray(knee_rad, dtype=float)
    l1, l2 = leg.thigh_m, leg.shank_m
    s1, c1, s12, c12 = np.sin(h), np.cos(h), np.sin(hk), np.cos(hk)
    s1, c1, s12, c12 = np.broadcast_arrays(s1, c1, s12, c12)
    j = np.empty(s1.shape + (2, 2))
    j[..., 0, 0] = -l1 * s1 - l2 * s12
    j[..., 0, 1] = -l2 * s12
    j[..., 1, 0] = l1 * c1 + l2 * c12
    j[..., 1, 1] = l2 * c12
    return j


def singularity_margin(knee_rad) -> np.ndarray:
    """``|det J| / (l1 l2) = |sin knee|``: 0 at the straight (or folded) knee, 1 at 90 deg."""
    return np.abs(np.sin(np.asarray(knee_rad, dtype=float)))


@dataclass(frozen=True)
class PlanarJacobian:
    """The ankle point's Jacobian in the sagittal plane at one configuration.

    Attributes:
        matrix: ``(2, 2)``, rows (x, y_up), columns (hip, knee), m/rad.
        det_m2: its determinant, m^2 (``l1 l2 sin knee``).
        margin: singularity margin ``|det| / (l1 l2) = |sin knee|`` in [0, 1].
    """

    matrix: np.ndarray
    det_m2: float
    margin: float


# -- pinocchio model ---------------------------------------------------------------------

_AXIS = np.array([0.0, -1.0, 0.0])  # counter-clockwise in the sagittal (x, z) plane
_R_ANKLE = pin.rpy.rpyToMatrix(0.0, -math.pi / 2.0, 0.0)  # foot = shank turned +90 deg


def _f(x: float) -> str:
    return repr(float(x))


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


class LegModel:
    """The pinocchio model of orthosis plus leg (see the module docstring for frames).

    Build it with :func:`build_model`.  Configurations are ``q = (hip, knee, ankle)`` in
    rad, shape ``(3,)``; ``(2,)`` means the ankle at 0.  Methods that take ``(N, 3)``
    say so.  Thread-safe: each thread gets its own ``pinocchio.Data``.

    Attributes:
        leg, sex, lateral_m: what it was built from.
        chain: the :class:`PlanarChain` (mass properties) shared with
            :func:`inverse_dynamics`.
        segments: the patient's de Leva segments alone.
        model: the ``pinocchio.Model`` (joints ``hip``, ``knee``, ``ankle``; do not mutate).
    """

    def __init__(self, leg: Leg, *, sex: str = "male", lateral_m: float = 0.0):
        self.leg = leg
        self.sex = sex
        self.lateral_m = float(lateral_m)
        self.segments: SegmentInertials = segment_inertials(leg, sex=sex)
        self.chain: PlanarChain = planar_chain(leg, sex=sex)
        self.model: pin.Model = self._build()
        self._frame_ids = {name: self.model.getFrameId(name) for name in FRAME_NAMES}
        self._local = threading.local()

    # -- construction -----------------------------------------------------------------
    @property
    def hip_y_m(self) -> float:
        """World y of the leg's sagittal plane: +lateral_m (left) or -lateral_m (right)."""
        return self.lateral_m if self.leg.side == "left" else -self.lateral_m

    def _joint_placements(self) -> list[pin.SE3]:
        c = self.chain
        return [
            pin.SE3(np.eye(3), np.array([0.0, self.hip_y_m, 0.0])),
            pin.SE3(np.eye(3), np.array([c.thigh_m, 0.0, 0.0])),
            pin.SE3(_R_ANKLE.copy(), np.array([c.shank_m, 0.0, 0.0])),
        ]

    def _limits(self) -> list[tuple[float, float, float, float]]:
        """(lower rad, upper rad, effort N m, velocity rad/s) per joint."""
        leg, dev = self.leg, self.leg.device
        ranges = [leg.hip_range_rad, leg.knee_range_rad, (leg.ankle_min_rad, leg.ankle_max_rad)]
        out = []
        for name, (lo, hi) in zip(JOINT_NAMES, ranges, strict=True):
            spec = dev.joint(name)
            out.append((lo, hi, spec.max_torque_nm.value, spec.max_speed_rad_s.value))
        return out

    def _extra_frames(self) -> list[tuple[str, int, np.ndarray]]:
        """(name, joint index 1..3, position in the link frame) of the operational frames."""
        c = self.chain
        th, sh, ft = c.links
        return [
            ("heel", 3, np.array([c.heel_m, 0.0, 0.0])),
            ("toe", 3, np.array([c.toe_m, 0.0, 0.0])),
            ("foot_plate", 3, np.array([c.foot_plate_m, 0.0, 0.0])),
            ("thigh_com", 1, th.com_3d_m),
            ("shank_com", 2, sh.com_3d_m),
            ("foot_com", 3, ft.com_3d_m),
        ]

    def _build(self) -> pin.Model:
        model = pin.Model()
        model.name = f"rehab_leg_{self.leg.side}"
        model.gravity = pin.Motion(np.array([0.0, 0.0, -self.chain.gravity_m_s2]), np.zeros(3))
        parent = 0
        for name, link, placement, link_i, (lo, hi, effort, vel) in zip(
                JOINT_NAMES, LINK_NAMES, self._joint_placements(), self.chain.links,
                self._limits(), strict=True):
            jid = model.addJoint(parent, pin.JointModelRevoluteUnaligned(_AXIS), placement, name,
                                 np.array([effort]), np.array([vel]), np.array([lo]),
                                 np.array([hi]))
            model.appendBodyToJoint(jid, pin.Inertia(link_i.mass_kg, link_i.com_3d_m,
                                                     np.array(link_i.inertia_kg_m2)), pin.SE3.Identity())
            fid = model.addJointFrame(jid)
            model.addBodyFrame(link, jid, pin.SE3.Identity(), fid)
            parent = jid
        for name, jid, pos in self._extra_frames():
            model.addFrame(pin.Frame(name, jid, pin.SE3(np.eye(3), pos), pin.FrameType.OP_FRAME))
        return model

    def _data(self) -> pin.Data:
        data = getattr(self._local, "data", None)
        if data is None:
            data = self._local.data = self.model.createData()
        return data

    # -- kinematics -----------------------------------------------------------------
    @staticmethod
    def _q(q) -> np.ndarray:
        a = np.asarray(q, dtype=float).reshape(-1)
        if a.shape == (2,):
            a = np.append(a, 0.0)
        if a.shape != (3,):
            raise InputError("q", list(np.shape(q)), "shape (3,) (hip, knee, ankle) or (2,)",
                             f"a configuration has 3 angles (or 2, ankle 0), got {np.shape(q)}")
        return a

    def frame_placements(self, q) -> dict[str, np.ndarray]:
        """World placements of :data:`FRAME_NAMES` at ``q`` (rad), each a ``(4, 4)``
        homogeneous matrix (rotation = link axes, translation in m)."""
        data = self._data()
        pin.framesForwardKinematics(self.model, data, self._q(q))
        return {name: data.oMf[fid].homogeneous.copy() for name, fid in self._frame_ids.items()}

    def ankle_position(self, q) -> np.ndarray:
        """World position of the ankle centre, m: ``(3,)`` for ``q`` of shape ``(3,)``,
        ``(N, 3)`` for ``(N, 3)``.  Its (x, z) is :func:`robot.leg.forward_kinematics`."""
        data = self._data()
        fid = self._frame_ids["ankle"]
        qs = np.asarray(q, dtype=float)
        if qs.ndim == 2:
            out = np.empty((qs.shape[0], 3))
            for i, qi in enumerate(qs):
                pin.framesForwardKinematics(self.model, data, self._q(qi))
                out[i] = data.oMf[fid].translation
            return out
        pin.framesForwardKinematics(self.model, data, self._q(qs))
        return data.oMf[fid].translation.copy()

    def jacobian(self, q) -> PlanarJacobian:
        """Planar Jacobian of the ankle point w.r.t. (hip, knee) at ``q`` (pinocchio).

        Rows (x, y_up) of the sagittal plane (world x, z), columns (hip, knee), m/rad.
        """
        data = self._data()
        j6 = pin.computeFrameJacobian(self.model, data, self._q(q), self._frame_ids["ankle"],
                                      pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        mat = j6[np.ix_([0, 2], [0, 1])].copy()
        det = float(mat[0, 0] * mat[1, 1] - mat[0, 1] * mat[1, 0])
        return PlanarJacobian(mat, det, abs(det) / (self.chain.thigh_m * self.chain.shank_m))

    # -- dynamics -------------------------------------------------------------------
    def rnea(self, q, qd, qdd) -> np.ndarray:
        """Inverse dynamics by pinocchio's RNEA: torques ``(3,)`` N m for one state
        ``(3,)`` each (rad, rad/s, rad/s^2), or ``(N, 3)`` for ``(N, 3)`` (a loop)."""
        data = self._data()
        qa, va, aa = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
        if qa.ndim == 2:
            out = np.empty((qa.shape[0], 3))
            for i in range(qa.shape[0]):
                out[i] = pin.rnea(self.model, data, qa[i], va[i], aa[i])
            return out
        return pin.rnea(self.model, data, self._q(qa), self._q(va), self._q(aa)).copy()

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """The closed form :func:`inverse_dynamics` of this model's chain, ``(N, 3)`` N m."""
        return inverse_dynamics(self.chain, q, qd, qdd)

    # -- export ---------------------------------------------------------------------
    def to_urdf(self, *, visuals: bool = True) -> str:
        """URDF XML of this model (same joints, limits, inertias and frames).

        Links ``base`` (fixed to the world), ``thigh``, ``shank``, ``foot``; revolute
        joints ``hip``, ``knee``, ``ankle`` about ``0 -1 0``; massless links ``heel``,
        ``toe``, ``foot_plate``, ``thigh_com``, ``shank_com``, ``foot_com`` on fixed
        joints ``<name>_joint``.  With ``visuals``, simple cylinders and a foot box
        (pinocchio's model parser ignores them).  Floats are written exactly (repr).
        """
        c = self.chain
        lines = [f'<robot name="{self.model.name}">', '  <link name="base"/>']
        parent = "base"
        rpys = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, -math.pi / 2.0, 0.0)]
        for name, link, placement, rpy, link_i, (lo, hi, effort, vel) in zip(
                JOINT_NAMES, LINK_NAMES, self._joint_placements(), rpys, c.links,
                self._limits(), strict=True):
            i = link_i.inertia_kg_m2
            lines += [
                f'  <link name="{link}">',
                '    <inertial>',
                f'      <origin xyz="{_v(*link_i.com_3d_m)}" rpy="0 0 0"/>',
                f'      <mass value="{_f(link_i.mass_kg)}"/>',
                f'      <inertia ixx="{_f(i[0][0])}" ixy="{_f(i[0][1])}" ixz="{_f(i[0][2])}"'
                f' iyy="{_f(i[1][1])}" iyz="{_f(i[1][2])}" izz="{_f(i[2][2])}"/>',
                '    </inertial>',
            ]
            if visuals:
                lines += self._visual(link)
            lines += [
                '  </link>',
                f'  <joint name="{name}" type="revolute">',
                f'    <parent link="{parent}"/>',
                f'    <child link="{link}"/>',
                f'    <origin xyz="{_v(*placement.translation)}" rpy="{_v(*rpy)}"/>',
                '    <axis xyz="0 -1 0"/>',
                f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}"'
                f' velocity="{_f(vel)}"/>',
                '  </joint>',
            ]
            parent = link
        for name, jid, pos in self._extra_frames():
            lines += [
                f'  <link name="{name}"/>',
                f'  <joint name="{name}_joint" type="fixed">',
                f'    <parent link="{LINK_NAMES[jid - 1]}"/>',
                f'    <child link="{name}"/>',
                f'    <origin xyz="{_v(*pos)}" rpy="0 0 0"/>',
                '  </joint>',
            ]
        lines.append('</robot>')
        return "\n".join(lines) + "\n"

    def _visual(self, link: str) -> list[str]:
        c = self.chain
        if link == "foot":
            length = c.toe_m - c.heel_m
            geom = f'<box size="{_v(length, 0.09, 0.02)}"/>'
            xyz, rpy, colour = (c.foot_plate_m, 0.0, 0.0), (0.0, 0.0, 0.0), "0.55 0.6 0.65 1"
        else:
            length = c.thigh_m if link == "thigh" else c.shank_m
            radius = 0.055 if link == "thigh" else 0.04
            geom = f'<cylinder radius="{_f(radius)}" length="{_f(length)}"/>'
            # URDF cylinders lie along their z: turn z onto the link's x
            xyz, rpy, colour = (0.5 * length, 0.0, 0.0), (0.0, math.pi / 2.0, 0.0), "0.85 0.7 0.6 1"
        return [
            '    <visual>',
            f'      <origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>',
            f'      <geometry>{geom}</geometry>',
            f'      <material name="{link}_material"><color rgba="{colour}"/></material>',
            '    </visual>',
        ]


@functools.lru_cache(maxsize=64)
def build_model(leg: Leg, *, sex: str = "male", lateral_m: float = 0.0) -> LegModel:
    """The :class:`LegModel` of ``leg`` (cached per ``(leg, sex, lateral_m)``).

    Args:
        leg: the checked patient profile (SI).
        sex: de Leva column, ``"male"`` (default), ``"female"`` or ``"mean"``.
        lateral_m: distance of the leg's sagittal plane from the world x-z plane, m; the
            hip sits at y = +lateral_m for the left leg and -lateral_m for the right.
    """
    return LegModel(leg, sex=sex, lateral_m=lateral_m)

