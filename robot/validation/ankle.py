"""The ankle profile in the leg validator: its kernel rows and bounds, the played
foot angle, the whole-span grid, and the ankle at the returned samples."""

from __future__ import annotations

import math

import numpy as np

from ..leg import Leg

_ANKLE_ROWS = ("ankle_q", "ankle_qd", "ankle_qdd")
_SQRT2_UP = 1.4142136  # >= sqrt(2): |h''' + k'''| <= sqrt(2) |q'''|


def _played_foot_angle(motion):
    """The foot_angle profile of a :class:`robot.motion.TrajectoryMotion` inside a warped
    or played motion (a pause, a stop, a speed ramp): a function of the leg's state, it is
    checked there as it is on the plain motion.  (A flexion, a function of the motion's
    own time, is not: such ramps check hip and knee only.)"""
    from ..motion import TrajectoryMotion

    inner = getattr(motion, "motion", None) or getattr(getattr(motion, "played", None), "motion", None)
    if isinstance(motion, TrajectoryMotion):
        inner = motion
    prof = getattr(inner, "ankle", None) if isinstance(inner, TrajectoryMotion) else None
    return prof if prof is not None and prof.follows_leg else None



def _whole_span(src, segs):
    """One span over the whole motion at the finest cell of its own grid, with the jerk
    bound of the whole motion (a time-based ankle profile does not repeat with the leg)."""
    from ..plans.trajectory import _segs

    t0, T = float(getattr(src, "start_s", 0.0)), float(src.total_duration_s)
    j3 = float(src.derivative_bounds()[2])
    h = float(np.min((segs.t1_s - segs.t0_s) / segs.cells)) if segs.cells.size else T / 1024
    n = max(64, math.ceil(T / max(h, 1e-12) - 1e-9))
    return _segs([(t0, t0 + T, n, j3)], segs.steps)


def _ankle_kernel(leg: Leg, base, ankle, t0: float, T: float):
    """The compiled pass with the ankle moving: rows ``ankle_q``, ``ankle_qd``,
    ``ankle_qdd`` appended, the torques replaced by the dynamics with the ankle
    (:func:`robot.model.inverse_dynamics`), and their slacks between check points.

    The bounds use the cell's a-priori caps of the compiled pass (``|hd| <= vh``,
    ``|kd| <= vk``, ``|hdd| <= ah``, ``|kdd| <= ak``, the joint jerk ``|(h, k)'''| <= Jc``,
    valid where the cell is certified) and the ankle's:

    * foot_angle: ``ankle = const - (h + k)``: ``|ankle''| <= ah + ak``, the ankle's jerk
      at most ``sqrt(2) Jc``; the foot's absolute angle is constant;
    * flexion: ``|ankle'| <= A w``, ``|ankle''| <= A w^2``, jerk ``<= A w^3`` (exact,
      :meth:`robot.ankle_profile.AnkleProfile.flexion_bounds`).

    Angle ``+ |ankle''| h^2/8``, speed ``+ jerk h^2/8``, acceleration ``+ jerk h/2``
    (:mod:`robot.continuous`).  Torques ``+ D h/2``: in absolute link angles ``phi``
    (:mod:`robot.model`), ``Q_j = D_jj phi_j'' + sum_l [Re P_jl phi_l'' + Im P_jl
    phi_l'^2] + g Re(B_j z_j)`` with ``|P_jl| = |A_jl|`` turning at ``|(phi_j - phi_l)'|``,
    so ``|Q_j'| <= D_jj J_j + sum_l |A_jl| (r_jl A_l + J_l + r_jl W_l^2 + 2 W_l A_l) +
    g |B_j| W_j`` with ``W, A, J`` the caps of the rate, acceleration and jerk of ``phi``
    and ``r_jl`` of the relative rates; hip ``Q1 + Q2 + Q3``, knee ``Q2 + Q3``, ankle ``Q3``.
    """
    from .._fast import CAP_ROW, OUT, SLACK
    from ..model import _consts, inverse_dynamics, planar_chain

    chain = planar_chain(leg)
    k = _consts(chain)
    d11, d22, d33 = abs(k.d11), abs(k.d22), abs(k.d33)
    m12, m13, m23 = abs(k.a12), abs(k.a13), abs(k.a23)
    g1, g2, g3 = abs(k.gb1), abs(k.gb2), abs(k.gb3)
    F1, F2, F3 = ankle.flexion_bounds(T)
    foot = ankle.follows_leg
    ih, ik, ihd, ikd, ihdd, ikdd = (OUT.index(n) for n in ("hip", "knee", "hd", "kd", "hdd", "kdd"))
    it = OUT.index("tau_hip")
    st = SLACK.index("tau_hip")

    def run(t, p, v, a, j3):
        out, reach, slack = base(t, p, v, a, j3)
        qa, qda, qdda = ankle.state(t, start_s=t0, duration_s=T, hip_rad=out[ih], knee_rad=out[ik],
                                    hip_rate=out[ihd], knee_rate=out[ikd], hip_acc=out[ihdd],
                                    knee_acc=out[ikdd])
        q = np.stack([out[ih], out[ik], qa], axis=-1)
        qd = np.stack([out[ihd], out[ikd], qda], axis=-1)
        qdd = np.stack([out[ihdd], out[ikdd], qdda], axis=-1)
        with np.errstate(invalid="ignore"):
            out[it:it + 3] = inverse_dynamics(chain, q, qd, qdd, threads=1).T
        m = t.shape[0]
        h = np.zeros(m)
        h[:-1] = np.diff(t)
        vh, vk, ah, ak, jh = (slack[CAP_ROW + i] for i in range(5))
        cert = slack[0] == 1.0
        with np.errstate(invalid="ignore", over="ignore"):
            w = vh + vk
            a1, a2, j1, j2 = ah, ah + ak, jh, _SQRT2_UP * jh
            if foot:
                aa, ja = a2, j2
                w3 = a3 = j3_ = 0.0
                r13, r23 = vh, w
            else:
                aa, ja = F2, F3
                w3, a3, j3_ = w + F1, a2 + F2, j2 + F3
                r13, r23 = vk + F1, F1
            r12 = vk
            D1 = (d11 * j1 + m12 * (r12 * a2 + j2 + r12 * w * w + 2.0 * w * a2)
                  + m13 * (r13 * a3 + j3_ + r13 * w3 * w3 + 2.0 * w3 * a3) + g1 * vh)
            D2 = (d22 * j2 + m12 * (r12 * a1 + j1 + r12 * vh * vh + 2.0 * vh * a1)
                  + m23 * (r23 * a3 + j3_ + r23 * w3 * w3 + 2.0 * w3 * a3) + g2 * w)
            D3 = (d33 * j3_ + m13 * (r13 * a1 + j1 + r13 * vh * vh + 2.0 * vh * a1)
                  + m23 * (r23 * a2 + j2 + r23 * w * w + 2.0 * w * a2) + g3 * w3)
            hh, h2 = 0.5 * h, 0.125 * h * h
            extra = np.stack([np.broadcast_to(aa * h2, (m,)), np.broadcast_to(ja * h2, (m,)),
                              np.broadcast_to(ja * hh, (m,))])
            tau_sl = np.stack([(D1 + D2 + D3) * hh, (D2 + D3) * hh, D3 * hh])
        tau_sl = np.where(cert, tau_sl, np.inf)
        extra = np.where(cert, extra, np.inf)
        slack[st:st + 3] = tau_sl
        return (np.vstack([out, qa[None], qda[None], qdda[None]]), reach,
                np.vstack([slack, extra]))

    return run, {"out_names": OUT + _ANKLE_ROWS, "slack_names": SLACK + _ANKLE_ROWS}


def _ankle_samples(leg: Leg, ankle, t, rows, t0: float, T: float) -> dict[str, np.ndarray]:
    """The ankle at the returned samples, and (in ``rows``) the torques and screw forces
    of the moving ankle."""
    from ..model import inverse_dynamics

    qa, qda, qdda = ankle.state(t, start_s=t0, duration_s=T, hip_rad=rows["hip"],
                                knee_rad=rows["knee"], hip_rate=rows["hd"], knee_rate=rows["kd"],
                                hip_acc=rows["hdd"], knee_acc=rows["kdd"])
    q = np.stack([rows["hip"], rows["knee"], qa], axis=-1)
    qd = np.stack([rows["hd"], rows["kd"], qda], axis=-1)
    qdd = np.stack([rows["hdd"], rows["kdd"], qdda], axis=-1)
    with np.errstate(invalid="ignore"):
        tau = inverse_dynamics(leg, q, qd, qdd)
    rows["tau"] = tau
    rows["tau_hip"], rows["tau_knee"], rows["tau_ankle"] = tau[:, 0], tau[:, 1], tau[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        if "hip_lever" in rows and np.any(rows["hip_lever"]):
            rows["hip_force"] = np.where(rows["hip_lever"] != 0, tau[:, 0] / rows["hip_lever"], np.inf)
            rows["knee_force"] = np.where(rows["knee_lever"] != 0, tau[:, 1] / rows["knee_lever"],
                                          np.inf)
    return {"ankle_rad": np.array(qa, dtype=float), "ankle_rate": np.array(qda, dtype=float),
            "ankle_acc": np.array(qdda, dtype=float)}

