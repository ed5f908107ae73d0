"""The validator's per-sample numerics in one compiled loop (numba).

For each sample: inverse kinematics of the flexed branch without trigonometric round
trips (as :func:`robot.validation._joint_kinematics` documents), joint rates
``qd = J^-1 v`` and accelerations ``qdd = J^-1 (a + l1 hd^2 u(h) + l2 (hd + kd)^2
u(h + k))``, the joint torques of the closed-form inverse dynamics of
:mod:`robot.model` (its ``_kernel`` with the ankle held at 0, the same constants), and the
ESCM screw lengths, levers and knee d2 (:meth:`robot.mechanism.HipESCM.from_trig`,
:meth:`robot.mechanism.KneeESCM.from_trig`).  One pass over memory instead of some
sixty numpy temporaries: this is what makes 10^5..10^6 samples cheap.

Tests compare the results with pinocchio's ``rnea``, with finite differences of the
angles and with the numpy ESCM methods.  Compiled once per machine (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["joint_pass", "check_pass", "judge_pass", "piecewise_eval", "N_OUT", "OUT", "SLACK", "N_SLACK",
           "CAP_ROW"]

#: rows of the output array
OUT = ("hip", "knee", "hd", "kd", "hdd", "kdd", "c1", "s1", "ck", "sk",
       "tau_hip", "tau_knee", "tau_ankle",
       "hip_screw", "hip_lever", "knee_screw", "knee_lever", "knee_d2",
       "hip_force", "knee_force", "step")
N_OUT = len(OUT)


@njit(cache=True, nogil=True, fastmath=False)
def joint_pass(p, v, a, l1, l2, mid, dyn, escm, out, reach):  # pragma: no cover - compiled
    """Fill ``out`` (N_OUT, N) and ``reach`` (N,) for samples ``p, v, a`` (N, 2).

    ``dyn``: (d11, d22, d33, a12r, a12i, a13r, a13i, a23r, a23i, gb1r, gb1i, gb2r, gb2i,
    gb3r, gb3i) of :class:`robot.model._Consts`.  ``escm``: (use, cb1, sb1, a1, b1, r1,
    a2, b2, c2, cb2, sb2, lead) with ``use`` 0 to skip the screws.
    """
    n = p.shape[0]
    cm = math.cos(mid)
    sm = math.sin(mid)
    inv2 = 1.0 / (2.0 * l1 * l2)
    k1 = l1 * l1 + l2 * l2
    k2 = l1 * l1 - l2 * l2
    half_l1 = 0.5 / l1
    d11, d22, d33 = dyn[0], dyn[1], dyn[2]
    a12r, a12i, a13r, a13i, a23r, a23i = dyn[3], dyn[4], dyn[5], dyn[6], dyn[7], dyn[8]
    gb1r, gb1i, gb2r, gb2i, gb3r, gb3i = dyn[9], dyn[10], dyn[11], dyn[12], dyn[13], dyn[14]
    use_escm = escm[0] != 0.0
    nan = np.nan
    for i in range(n):
        x = p[i, 0]
        y = p[i, 1]
        r2 = x * x + y * y
        c = (r2 - k1) * inv2
        ok = (c <= 1.0 + 1e-12) and (c >= -1.0 - 1e-12)
        reach[i] = ok
        ck = min(max(c, -1.0), 1.0)
        sk = -math.sqrt(1.0 - ck * ck)
        A = (r2 + k2) * half_l1
        B2 = r2 - A * A
        B = math.sqrt(B2) if B2 > 0.0 else 0.0
        if r2 > 0.0:
            c1 = (A * x - B * y) / r2
            s1 = (B * x + A * y) / r2
        else:
            c1 = nan
            s1 = nan
        if ok:
            hip = mid + math.atan2(s1 * cm - c1 * sm, c1 * cm + s1 * sm)
            knee = -math.acos(ck)
        else:
            hip = nan
            knee = nan
        c12 = c1 * ck - s1 * sk
        s12 = s1 * ck + c1 * sk
        det = l1 * l2 * sk
        j11 = l2 * c12
        j12 = l2 * s12
        j21 = -(l1 * c1 + j11)
        j22 = -(l1 * s1 + j12)
        vx = v[i, 0]
        vy = v[i, 1]
        if det != 0.0:
            inv = 1.0 / det
            hd = (j11 * vx + j12 * vy) * inv
            kd = (j21 * vx + j22 * vy) * inv
            w12 = hd + kd
            ax = a[i, 0] + l1 * hd * hd * c1 + l2 * w12 * w12 * c12
            ay = a[i, 1] + l1 * hd * hd * s1 + l2 * w12 * w12 * s12
            hdd = (j11 * ax + j12 * ay) * inv
            kdd = (j21 * ax + j22 * ay) * inv
        else:
            hd = nan
            kd = nan
            hdd = nan
            kdd = nan
        out[0, i] = hip
        out[1, i] = knee
        out[2, i] = hd
        out[3, i] = kd
        out[4, i] = hdd
        out[5, i] = kdd
        out[6, i] = c1
        out[7, i] = s1
        out[8, i] = ck
        out[9, i] = sk
        # inverse dynamics, ankle held at 0 (robot.model._kernel with ankle=False)
        w1 = hd
        a1 = hdd
        w2 = hd + kd
        a2 = hdd + kdd
        ww1 = w1 * w1
        ww2 = w2 * w2
        p12r = a12r * ck + a12i * sk
        p12i = a12i * ck - a12r * sk
        p13r = a13r * ck + a13i * sk
        p13i = a13i * ck - a13r * sk
        q3 = (d33 * a2 + p13r * a1 - p13i * ww1 + a23r * a2 - a23i * ww2
              + gb3r * c12 - gb3i * s12)
        q2 = (d22 * a2 + p12r * a1 - p12i * ww1 + a23r * a2 + a23i * ww2
              + gb2r * c12 - gb2i * s12)
        q1 = (d11 * a1 + p12r * a2 + p12i * ww2 + p13r * a2 + p13i * ww2
              + gb1r * c1 - gb1i * s1)
        out[12, i] = q3
        out[11, i] = q2 + q3
        out[10, i] = q1 + q2 + q3
        if i > 0:
            dx = x - p[i - 1, 0]
            dy = y - p[i - 1, 1]
            out[20, i] = math.sqrt(dx * dx + dy * dy)
        else:
            out[20, i] = 0.0
        if use_escm:
            cb1, sb1, e_a1, e_b1, e_r1 = escm[1], escm[2], escm[3], escm[4], escm[5]
            xb = e_a1 + e_r1 * (cb1 * c1 - sb1 * s1)
            yb = e_b1 + e_r1 * (sb1 * c1 + cb1 * s1)
            hl = math.sqrt(xb * xb + yb * yb)
            out[13, i] = hl
            out[14, i] = (yb * e_a1 - xb * e_b1) / hl
            e_a2, e_b2, e_c2, cb2, sb2, lead = escm[6], escm[7], escm[8], escm[9], escm[10], escm[11]
            ey = e_c2 * sk
            ux = (-e_a2 - e_b2 * cb2) - e_c2 * ck
            uy = -e_b2 * sb2 - ey
            kn = math.sqrt(ux * ux + uy * uy)
            out[15, i] = kn
            out[16, i] = (-e_a2 * e_c2 * sk - e_b2 * e_c2 * (sk * cb2 - ck * sb2)) / kn
            out[17, i] = -(ey + lead * uy / kn)
            hlev = out[14, i]
            klev = out[16, i]
            out[18, i] = (q1 + q2 + q3) / hlev if hlev != 0.0 else np.inf
            out[19, i] = (q2 + q3) / klev if klev != 0.0 else np.inf


#: rows of the per-cell slack array of :func:`check_pass`
SLACK = ("cert", "q_hip", "q_knee", "qd", "qdd", "tau_hip", "tau_knee", "tau_ankle",
         "hip_screw", "knee_screw", "knee_d2", "hip_screw_speed", "knee_screw_speed",
         "cap_vh", "cap_vk", "cap_ah", "cap_ak", "cap_jh")
#: the first row of the cell's a-priori caps (hip and knee speed, acceleration, and the
#: joint-jerk norm bound Jc: :mod:`robot.continuous`), for checks built on top of this pass
#: (:mod:`robot.ankle_profile`'s ankle); inf where the caps do not hold
CAP_ROW = SLACK.index("cap_vh")
N_SLACK = len(SLACK)


@njit(cache=True, nogil=True, fastmath=False)
def check_pass(t, p, v, a, j3, l1, l2, mid, dyn, escm, mech, lim, out, reach,
               slack):  # pragma: no cover - compiled
    """:func:`joint_pass` at the check points ``t`` (M,), then for each cell ``[t_i,
    t_{i+1}]`` with ``j3[i] >= 0`` (the end point's jerk bound there, m/s^3; < 0: no cell
    starts at i) the slack of every checked quantity between the two points
    (:mod:`robot.validation` states and proves the bounds).  ``slack[0, i]`` is 1 where
    the a-priori bounds hold on the cell, else 0 (then the other rows are inf).

    ``mech``: (max |hip lever|, max |d hip lever / dh|, max |knee lever|, max |d knee
    lever / dk|, max |d d2 / dk|, max |d^2 d2 / dk^2|).  ``lim``: the speed and
    acceleration limits (hip, knee, hip, knee) that scale the a-priori caps' floor.
    """
    joint_pass(p, v, a, l1, l2, mid, dyn, escm, out, reach)
    m = t.shape[0]
    inf = np.inf
    jf = math.sqrt((l1 + l2) * (l1 + l2) + l2 * l2)
    d11, d22, d33 = abs(dyn[0]), abs(dyn[1]), abs(dyn[2])
    m12 = math.hypot(dyn[3], dyn[4])
    m13 = math.hypot(dyn[5], dyn[6])
    a23r, a23i = abs(dyn[7]), abs(dyn[8])
    g1 = math.hypot(dyn[9], dyn[10])
    g2 = math.hypot(dyn[11], dyn[12])
    g3 = math.hypot(dyn[13], dyn[14])
    use_escm = escm[0] != 0.0
    for i in range(m):
        if i == m - 1 or j3[i] < 0.0:
            for r in range(N_SLACK):
                slack[r, i] = 0.0
            continue
        h = t[i + 1] - t[i]
        hd0, hd1 = abs(out[2, i]), abs(out[2, i + 1])
        kd0, kd1 = abs(out[3, i]), abs(out[3, i + 1])
        hdd0, hdd1 = abs(out[4, i]), abs(out[4, i + 1])
        kdd0, kdd1 = abs(out[5, i]), abs(out[5, i + 1])
        sk0, sk1 = abs(out[9, i]), abs(out[9, i + 1])
        ok = reach[i] and reach[i + 1]
        if ok:
            vals = hd0 + hd1 + kd0 + kd1 + hdd0 + hdd1 + kdd0 + kdd1
            ok = vals == vals and vals < inf
        # a-priori caps on the cell (proved by continuous induction from t_i)
        # floors (any positive caps make a valid argument; these suit slow, long cells)
        sc = 0.5 * min(sk0, sk1)
        ev_h = 0.05 * lim[0]
        ev_k = 0.05 * lim[1]
        if h > 0.0 and sc > 0.0:
            ev = min(0.1 * sc, 0.02 * l1 * l2 * sc / (jf * (l1 + l2))) / h
            ev_h = min(ev_h, ev)
            ev_k = min(ev_k, ev)
        vh = 2.0 * max(hd0, hd1) + ev_h
        vk = 2.0 * max(kd0, kd1) + ev_k
        ah = 2.0 * max(hdd0, hdd1) + (min(0.05 * lim[2], 0.25 * ev_h / h) if h > 0.0 else 0.0)
        ak = 2.0 * max(kdd0, kdd1) + (min(0.05 * lim[3], 0.25 * ev_k / h) if h > 0.0 else 0.0)
        w = vh + vk
        a2 = ah + ak
        jh = inf
        if ok and sc > 0.0:
            jh = jf / (l1 * l2 * sc) * (j3[i] + l1 * (vh * vh * vh + 3.0 * vh * ah)
                                        + l2 * (w * w * w + 3.0 * w * a2))
            ok = (hd0 + ah * h < vh) and (kd0 + ak * h < vk) and (hdd0 + jh * h < ah) \
                and (kdd0 + jh * h < ak) and (sk0 - vk * h > sc)
        else:
            ok = False
        if not ok:
            slack[0, i] = 0.0
            for r in range(1, N_SLACK):
                slack[r, i] = inf
            continue
        slack[0, i] = 1.0
        h2 = h * h * 0.125
        hh = 0.5 * h
        slack[1, i] = ah * h2
        slack[2, i] = ak * h2
        slack[3, i] = jh * h2
        slack[4, i] = jh * hh
        ja1 = jh
        ja2 = 1.4142136 * jh
        dq3 = (d33 * ja2 + m13 * (vk * ah + ja1) + m13 * (vk * vh * vh + 2.0 * vh * ah)
               + a23r * ja2 + a23i * 2.0 * w * a2 + g3 * w)
        dq2 = (d22 * ja2 + m12 * (vk * ah + ja1) + m12 * (vk * vh * vh + 2.0 * vh * ah)
               + a23r * ja2 + a23i * 2.0 * w * a2 + g2 * w)
        dq1 = (d11 * ja1 + (m12 + m13) * (vk * a2 + ja2 + vk * w * w + 2.0 * w * a2)
               + g1 * vh)
        slack[5, i] = (dq1 + dq2 + dq3) * hh
        slack[6, i] = (dq2 + dq3) * hh
        slack[7, i] = dq3 * hh
        slack[13, i] = vh
        slack[14, i] = vk
        slack[15, i] = ah
        slack[16, i] = ak
        slack[17, i] = jh
        if use_escm:
            dh = mech[1] * vh * vh + mech[0] * ah
            dk = mech[3] * vk * vk + mech[2] * ak
            slack[8, i] = dh * h2
            slack[9, i] = dk * h2
            slack[10, i] = (mech[5] * vk * vk + mech[4] * ak) * h2
            slack[11, i] = dh * hh
            slack[12, i] = dk * hh
        else:
            for r in range(8, 13):
                slack[r, i] = 0.0


@njit(cache=True, nogil=True, fastmath=False)
def judge_pass(rows, reach, slack, cell, spec, lims, flags, peak, arg, counts):  # pragma: no cover
    """Judge every item at every point and cell in one pass.

    ``spec`` (K, 5) int: (mode, row a, row b, slack row or -1, combine 0 max / 1 mean);
    value = ``rows[a] - c`` (mode 0), ``c - rows[a]`` (1), ``|rows[a]|`` (2),
    ``|rows[a] rows[b]|`` (3), ``-|rows[a]|`` (4), NaN where unreachable.  ``lims`` (K, 3):
    (c, limit, tol).  Fills ``flags`` (K, M) uint8 (1: the point fails, 2: the cell from it
    is undecided), ``peak``/``arg`` (K,) the largest value and its point (``peak`` keeps
    its input where no point is larger), ``counts`` (K, 3): unknown points, failing
    points, undecided cells.
    """
    k_items = spec.shape[0]
    m = cell.shape[0]
    for k in range(k_items):
        mode, ra, rb, rs, comb = spec[k, 0], spec[k, 1], spec[k, 2], spec[k, 3], spec[k, 4]
        c, lim, tol = lims[k, 0], lims[k, 1], lims[k, 2]
        top = lim + tol
        best = peak[k]
        besti = -1
        prev = 0.0
        prev_bad = True
        n_nan = 0
        n_bad = 0
        n_und = 0
        for i in range(m):
            if not reach[i]:
                g = np.nan
            elif mode == 0:
                g = rows[ra, i] - c
            elif mode == 1:
                g = c - rows[ra, i]
            elif mode == 2:
                g = abs(rows[ra, i])
            elif mode == 3:
                g = abs(rows[ra, i] * rows[rb, i])
            else:
                g = -abs(rows[ra, i])
            bad = not (g <= top)
            f = np.uint8(1) if bad else np.uint8(0)
            if g != g:
                n_nan += 1
            elif g > best:
                best = g
                besti = i
            if bad:
                n_bad += 1
            flags[k, i] = f
            if i > 0 and rs >= 0 and cell[i - 1] and not bad and not prev_bad:
                if comb == 0:
                    u = max(prev, g)
                else:
                    u = 0.5 * (prev + g)
                u += slack[rs, i - 1]
                if not (u <= top):
                    flags[k, i - 1] |= np.uint8(2)
                    n_und += 1
            prev = g
            prev_bad = bad
        if besti >= 0:
            peak[k] = best
            arg[k] = besti
        else:
            arg[k] = -1
        counts[k, 0] = n_nan
        counts[k, 1] = n_bad
        counts[k, 2] = n_und


@njit(cache=True, nogil=True, fastmath=False)
def piecewise_eval(coef, idx, tau, p, v, a):  # pragma: no cover - compiled
    """Position, velocity and acceleration (M, 2) of ascending-power polynomial pieces
    ``coef`` (S, K, 2) at local times ``tau`` (M,) of pieces ``idx`` (M,), by Horner."""
    m = idx.shape[0]
    kk = coef.shape[1]
    for i in range(m):
        j = idx[i]
        u = tau[i]
        for ax in range(2):
            c0 = 0.0
            c1 = 0.0
            c2 = 0.0
            for k in range(kk - 1, -1, -1):
                ck = coef[j, k, ax]
                if k >= 2:
                    c2 = c2 * u + k * (k - 1) * ck
                if k >= 1:
                    c1 = c1 * u + k * ck
                c0 = c0 * u + ck
            p[i, ax] = c0
            v[i, ax] = c1
            a[i, ax] = c2
