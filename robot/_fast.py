"""The validator's per-sample numerics in one compiled loop (numba).

For each sample: inverse kinematics of the flexed branch without trigonometric round
trips (as :func:`robot.validation._joint_kinematics` documents), joint rates
``qd = J^-1 v`` and accelerations ``qdd = J^-1 (a + l1 hd^2 u(h) + l2 (hd + kd)^2
u(h + k))``, the joint torques of the closed-form inverse dynamics of
:mod:`robot.model` with the ankle held at 0 (:func:`robot.dynamics.torques_ankle_fixed_s`,
the constants of :func:`robot.dynamics.dynamics_constants`), and the
ESCM screw lengths, levers and knee d2 (the formulas of :mod:`robot.escm.kernels`,
compiled in; :meth:`robot.escm.HipESCM.from_trig` and
:meth:`robot.escm.KneeESCM.from_trig` are their numpy form).  One pass over memory
instead of some sixty numpy temporaries: this is what makes 10^5..10^6 samples cheap.

The continuous-time validator (:mod:`robot.continuous`) uses the same per-point
functions (:func:`_state`, :func:`_slack`, :func:`_value`) in two ways: the detailed
passes (:func:`check_pass` fills every row at every point, :func:`judge_pass` judges
them), and the fused passes (:func:`fused_spans`, :func:`fused_points`), which evaluate
the trajectory (:func:`_eval`: the closed forms of every kind, compiled), compute the
joint state, bound every cell and judge every item point by point, holding only two
points at a time, and give up (status 1) at the first point that fails, so that the
caller reruns that block through the detailed passes for the report.

Tests compare the results with pinocchio's ``rnea``, with finite differences of the
angles and with the numpy ESCM methods; the compiled trajectory evaluation with each
kind's numpy ``evaluate``.  Compiled once per machine (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .dynamics import torques_ankle_fixed_s as _torques
from .escm import kernels as _escm

__all__ = ["joint_pass", "check_pass", "judge_pass", "piecewise_eval", "eval_points",
           "fused_spans", "fused_points", "N_OUT", "OUT", "SLACK", "N_SLACK", "CAP_ROW",
           "EV_CIRCLE", "EV_LINE", "EV_CLOSED", "EV_OPEN", "EV_SAMPLES"]

#: rows of the output array
OUT = ("hip", "knee", "hd", "kd", "hdd", "kdd", "c1", "s1", "ck", "sk",
       "tau_hip", "tau_knee", "tau_ankle",
       "hip_screw", "hip_lever", "knee_screw", "knee_lever", "knee_d2",
       "hip_force", "knee_force", "step")
N_OUT = len(OUT)

#: rows of the per-cell slack array of :func:`check_pass`
SLACK = ("cert", "q_hip", "q_knee", "qd", "qdd", "tau_hip", "tau_knee", "tau_ankle",
         "hip_screw", "knee_screw", "knee_d2", "hip_screw_speed", "knee_screw_speed",
         "cap_vh", "cap_vk", "cap_ah", "cap_ak", "cap_jh")
#: the first row of the cell's a-priori caps (hip and knee speed, acceleration, and the
#: joint-jerk norm bound Jc: :mod:`robot.continuous`), for checks built on top of this pass
#: (:mod:`robot.ankle_profile`'s ankle); inf where the caps do not hold
CAP_ROW = SLACK.index("cap_vh")
N_SLACK = len(SLACK)

#: trajectory kinds of :func:`_eval` (``fp`` layouts in :func:`robot.plans.trajectory.compiled`)
EV_CIRCLE, EV_LINE, EV_CLOSED, EV_OPEN, EV_SAMPLES = 1, 2, 3, 4, 5


# -- the joint state at one point --------------------------------------------------------

# the ESCM formulas (robot.escm.kernels), compiled into the loop
_cos_sin_sum = njit(inline="always")(_escm.cos_sin_sum)
_sin_diff = njit(inline="always")(_escm.sin_diff)
_hip_pivot = njit(inline="always")(_escm.hip_pivot)
_hip_lever = njit(inline="always")(_escm.hip_lever)
_knee_nut_pivot = njit(inline="always")(_escm.knee_nut_pivot)
_knee_screw_vector = njit(inline="always")(_escm.knee_screw_vector)
_knee_lever = njit(inline="always")(_escm.knee_lever)
_knee_d2 = njit(inline="always")(_escm.knee_d2)


@njit(inline="always")
def _dyn_tuple(dyn):  # pragma: no cover - compiled
    return (dyn[0], dyn[1], dyn[2], dyn[3], dyn[4], dyn[5], dyn[6], dyn[7], dyn[8], dyn[9],
            dyn[10], dyn[11], dyn[12], dyn[13], dyn[14])


@njit(inline="always")
def _escm_tuple(escm):  # pragma: no cover - compiled
    return (escm[1], escm[2], escm[3], escm[4], escm[5], escm[6], escm[7], escm[8], escm[9],
            escm[10], escm[11])


@njit(inline="always")
def _geo_tuple(l1, l2, mid):  # pragma: no cover - compiled
    return (l1, l2, mid, math.cos(mid), math.sin(mid), 1.0 / (2.0 * l1 * l2), l1 * l1 + l2 * l2,
            l1 * l1 - l2 * l2, 0.5 / l1)


@njit(inline="always")
def _bound_tuple(l1, l2, dyn):  # pragma: no cover - compiled
    """(jf, |d11|, |d22|, |d33|, |a12|, |a13|, |a23r|, |a23i|, |gb1|, |gb2|, |gb3|)."""
    return (math.sqrt((l1 + l2) * (l1 + l2) + l2 * l2), abs(dyn[0]), abs(dyn[1]), abs(dyn[2]),
            math.hypot(dyn[3], dyn[4]), math.hypot(dyn[5], dyn[6]), abs(dyn[7]), abs(dyn[8]),
            math.hypot(dyn[9], dyn[10]), math.hypot(dyn[11], dyn[12]),
            math.hypot(dyn[13], dyn[14]))


@njit(inline="always")
def _atan_unit(x):  # pragma: no cover - compiled
    """``atan(x)`` for ``0 <= x <= 1``: Cephes ``atan`` (its reduction about 1 above 0.66
    and its rational approximation, relative error ~1e-16)."""
    big = x > 0.66
    xr = (x - 1.0) / (x + 1.0) if big else x
    z = xr * xr
    p = ((((-8.750608600031904122785e-1 * z - 1.615753718733365076637e1) * z
           - 7.500855792314704667340e1) * z - 1.228866684490136173410e2) * z
         - 6.485021904942025371773e1)
    q = (((((z + 2.485846490142306297962e1) * z + 1.650270098316988542046e2) * z
           + 4.328810604912902668951e2) * z + 4.853903996359136964868e2) * z
         + 1.945506571482613964425e2)
    r = xr * (z * p / q) + xr
    if big:
        r = 7.853981633974483096157e-1 + (r + 3.061616997868382943065e-17)
    return r


@njit(inline="always")
def atan2_fast(y, x):  # pragma: no cover - compiled
    """``atan2(y, x)`` within 2 ulp of the exact value (tests: against numpy over 2e6
    points), without the library call: the ratio of the smaller to the larger
    coordinate, :func:`_atan_unit`, then the octant.  ``atan2(0, 0) = 0``."""
    ax = abs(x)
    ay = abs(y)
    swap = ay > ax
    num = ax if swap else ay
    den = ay if swap else ax
    r = _atan_unit(num / den if den > 0.0 else 0.0)
    if swap:
        r = 1.570796326794896619231 - r + 6.123233995736765886130e-17
    if x < 0.0:
        r = 3.141592653589793238463 - r + 1.224646799147353177226e-16
    if y != y or x != x:
        r = np.nan
    return -r if y < 0.0 else r


@njit(inline="always")
def _state(x, y, vx, vy, ax_, ay_, geo, dc, ec, use_escm, fast):  # pragma: no cover
    """``(reach, hip, knee, hd, kd, hdd, kdd, c1, s1, ck, sk, tau_hip, tau_knee, tau_ankle,
    hip_screw, hip_lever, knee_screw, knee_lever, knee_d2, hip_force, knee_force)`` of the
    end point ``(x, y)`` moving at ``(vx, vy)``, ``(ax_, ay_)`` (rows of :data:`OUT`
    but ``step``; the ESCM rows are 0 when ``use_escm`` is false)."""
    nan = np.nan
    l1, l2, mid, cm, sm, inv2, k1, k2, half_l1 = geo
    r2 = x * x + y * y
    c = (r2 - k1) * inv2
    ok = (c <= 1.0 + 1e-12) and (c >= -1.0 - 1e-12)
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
    if ok and fast:  # acos(ck) = atan2(sqrt((1 - ck)(1 + ck)), ck), without library calls
        hip = mid + atan2_fast(s1 * cm - c1 * sm, c1 * cm + s1 * sm)
        knee = -atan2_fast(math.sqrt((1.0 - ck) * (1.0 + ck)), ck)
    elif ok:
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
    if det != 0.0:
        inv = 1.0 / det
        hd = (j11 * vx + j12 * vy) * inv
        kd = (j21 * vx + j22 * vy) * inv
        w12 = hd + kd
        ax = ax_ + l1 * hd * hd * c1 + l2 * w12 * w12 * c12
        ay = ay_ + l1 * hd * hd * s1 + l2 * w12 * w12 * s12
        hdd = (j11 * ax + j12 * ay) * inv
        kdd = (j21 * ax + j22 * ay) * inv
    else:
        hd = nan
        kd = nan
        hdd = nan
        kdd = nan
    # inverse dynamics, ankle held at 0 (robot.dynamics.torques_ankle_fixed_s)
    t_hip, t_knee, t_ankle = _torques(dc, c1, s1, ck, sk, c12, s12, hd, kd, hdd, kdd)
    hs = 0.0
    hl = 0.0
    ks = 0.0
    kl = 0.0
    d2 = 0.0
    hf = 0.0
    kf = 0.0
    if use_escm:
        cb1, sb1, e_a1, e_b1, e_r1, e_a2, e_b2, e_c2, cb2, sb2, lead = ec
        cp, sp = _cos_sin_sum(cb1, sb1, c1, s1)
        xb, yb = _hip_pivot(e_a1, e_b1, e_r1, cp, sp)
        hs = math.sqrt(xb * xb + yb * yb)
        hl = _hip_lever(e_a1, e_b1, xb, yb, hs)
        dx, dy = _knee_nut_pivot(e_a2, e_b2, cb2, sb2)
        ux, uy, ey = _knee_screw_vector(dx, dy, e_c2, ck, sk)
        ks = math.sqrt(ux * ux + uy * uy)
        kl = _knee_lever(e_a2, e_b2, e_c2, sk, _sin_diff(ck, sk, cb2, sb2), ks)
        d2 = _knee_d2(uy, ey, lead, ks)
        hf = t_hip / hl if hl != 0.0 else np.inf
        kf = t_knee / kl if kl != 0.0 else np.inf
    return (ok, hip, knee, hd, kd, hdd, kdd, c1, s1, ck, sk, t_hip, t_knee, t_ankle,
            hs, hl, ks, kl, d2, hf, kf)


@njit(cache=True, nogil=True, fastmath=False)
def joint_pass(p, v, a, l1, l2, mid, dyn, escm, out, reach, i0, i1):  # pragma: no cover
    """Fill columns ``i0:i1`` of ``out`` (N_OUT, N) and ``reach`` (N,) for samples
    ``p, v, a`` (N, 2) (each column reads only its own sample and, for the step, the one
    before it, so disjoint ranges can be filled by threads at once: the pass holds no GIL).

    ``dyn``: (d11, d22, d33, a12r, a12i, a13r, a13i, a23r, a23i, gb1r, gb1i, gb2r, gb2i,
    gb3r, gb3i) of :class:`robot.model._Consts`.  ``escm``: (use, cb1, sb1, a1, b1, r1,
    a2, b2, c2, cb2, sb2, lead) with ``use`` 0 to skip the screws (their rows are 0).
    The angles come from the library's ``atan2`` and ``acos``.
    """
    _joint_rows(p, v, a, l1, l2, mid, dyn, escm, out, reach, False, i0, i1)


@njit(inline="always")
def _joint_rows(p, v, a, l1, l2, mid, dyn, escm, out, reach, fast, i0, i1):  # pragma: no cover
    geo = _geo_tuple(l1, l2, mid)
    dc = _dyn_tuple(dyn)
    ec = _escm_tuple(escm)
    use_escm = escm[0] != 0.0
    for i in range(i0, i1):
        st = _state(p[i, 0], p[i, 1], v[i, 0], v[i, 1], a[i, 0], a[i, 1], geo, dc, ec,
                    use_escm, fast)
        reach[i] = st[0]
        out[0, i] = st[1]
        out[1, i] = st[2]
        out[2, i] = st[3]
        out[3, i] = st[4]
        out[4, i] = st[5]
        out[5, i] = st[6]
        out[6, i] = st[7]
        out[7, i] = st[8]
        out[8, i] = st[9]
        out[9, i] = st[10]
        out[10, i] = st[11]
        out[11, i] = st[12]
        out[12, i] = st[13]
        out[13, i] = st[14]
        out[14, i] = st[15]
        out[15, i] = st[16]
        out[16, i] = st[17]
        out[17, i] = st[18]
        out[18, i] = st[19]
        out[19, i] = st[20]
        if i > 0:
            dx = p[i, 0] - p[i - 1, 0]
            dy = p[i, 1] - p[i - 1, 1]
            out[20, i] = math.sqrt(dx * dx + dy * dy)
        else:
            out[20, i] = 0.0


# -- the bounds on one cell --------------------------------------------------------------

@njit(inline="always")
def _slack(h, j3, ok, hd0, hd1, kd0, kd1, hdd0, hdd1, kdd0, kdd1, sk0, sk1, l1, l2, lim,
           bt, mech, use_escm):  # pragma: no cover - compiled
    """The rows of :data:`SLACK` for one cell of length ``h`` between two points whose
    absolute rates are given (``ok``: both reachable with finite rates), ``j3`` the end
    point's jerk bound over it (:mod:`robot.continuous` states and proves the bounds).
    ``cert`` is 1 where the a-priori caps hold on the cell, else 0 (then the others are
    inf).  Written without branches (selects), so that the block loops vectorise."""
    inf = np.inf
    jf, d11, d22, d33, m12, m13, a23r, a23i, g1, g2, g3 = bt
    # a-priori caps on the cell (proved by continuous induction from t_i)
    # floors (any positive caps make a valid argument; these suit slow, long cells)
    sc = 0.5 * min(sk0, sk1)
    ev_h = 0.05 * lim[0]
    ev_k = 0.05 * lim[1]
    pos = (h > 0.0) & (sc > 0.0)
    ev = min(0.1 * sc, 0.02 * l1 * l2 * sc / (jf * (l1 + l2))) / h
    ev_h = min(ev_h, ev) if pos else ev_h
    ev_k = min(ev_k, ev) if pos else ev_k
    vh = 2.0 * max(hd0, hd1) + ev_h
    vk = 2.0 * max(kd0, kd1) + ev_k
    ah = 2.0 * max(hdd0, hdd1) + (min(0.05 * lim[2], 0.25 * ev_h / h) if h > 0.0 else 0.0)
    ak = 2.0 * max(kdd0, kdd1) + (min(0.05 * lim[3], 0.25 * ev_k / h) if h > 0.0 else 0.0)
    w = vh + vk
    a2 = ah + ak
    jh = jf / (l1 * l2 * sc) * (j3 + l1 * (vh * vh * vh + 3.0 * vh * ah)
                                + l2 * (w * w * w + 3.0 * w * a2))
    ok = ok & (sc > 0.0) & (hd0 + ah * h < vh) & (kd0 + ak * h < vk) & (hdd0 + jh * h < ah) \
        & (kdd0 + jh * h < ak) & (sk0 - vk * h > sc)
    h2 = h * h * 0.125
    hh = 0.5 * h
    ja1 = jh
    ja2 = 1.4142136 * jh
    dq3 = (d33 * ja2 + m13 * (vk * ah + ja1) + m13 * (vk * vh * vh + 2.0 * vh * ah)
           + a23r * ja2 + a23i * 2.0 * w * a2 + g3 * w)
    dq2 = (d22 * ja2 + m12 * (vk * ah + ja1) + m12 * (vk * vh * vh + 2.0 * vh * ah)
           + a23r * ja2 + a23i * 2.0 * w * a2 + g2 * w)
    dq1 = (d11 * ja1 + (m12 + m13) * (vk * a2 + ja2 + vk * w * w + 2.0 * w * a2)
           + g1 * vh)
    s8 = 0.0
    s9 = 0.0
    s10 = 0.0
    s11 = 0.0
    s12 = 0.0
    if use_escm:
        dh = mech[1] * vh * vh + mech[0] * ah
        dk = mech[3] * vk * vk + mech[2] * ak
        s8 = dh * h2
        s9 = dk * h2
        s10 = (mech[5] * vk * vk + mech[4] * ak) * h2
        s11 = dh * hh
        s12 = dk * hh
    # where the caps do not hold: cert 0, the rest inf
    return (1.0 if ok else 0.0, ah * h2 if ok else inf, ak * h2 if ok else inf,
            jh * h2 if ok else inf, jh * hh if ok else inf,
            (dq1 + dq2 + dq3) * hh if ok else inf, (dq2 + dq3) * hh if ok else inf,
            dq3 * hh if ok else inf, s8 if ok else inf, s9 if ok else inf,
            s10 if ok else inf, s11 if ok else inf, s12 if ok else inf, vh if ok else inf,
            vk if ok else inf, ah if ok else inf, ak if ok else inf, jh if ok else inf)


@njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
def check_pass(t, p, v, a, j3, l1, l2, mid, dyn, escm, mech, lim, out, reach,
               slack):  # pragma: no cover - compiled
    """:func:`joint_pass` at the check points ``t`` (M,) (the angles by
    :func:`atan2_fast`, as the fused passes), then for each cell ``[t_i,
    t_{i+1}]`` with ``j3[i]`` not negative (the end point's jerk bound there, m/s^3; < 0:
    no cell starts at i; NaN: a cell that cannot be certified) the slack of every checked
    quantity between the two points (:func:`_slack`).

    ``mech``: (max |hip lever|, max |d hip lever / dh|, max |knee lever|, max |d knee
    lever / dk|, max |d d2 / dk|, max |d^2 d2 / dk^2|).  ``lim``: the speed and
    acceleration limits (hip, knee, hip, knee) that scale the a-priori caps' floor.
    """
    _joint_rows(p, v, a, l1, l2, mid, dyn, escm, out, reach, True, 0, p.shape[0])
    m = t.shape[0]
    inf = np.inf
    use_escm = escm[0] != 0.0
    bt = _bound_tuple(l1, l2, dyn)
    lt = (lim[0], lim[1], lim[2], lim[3])
    mt = (mech[0], mech[1], mech[2], mech[3], mech[4], mech[5])
    for i in range(m):
        if i == m - 1 or j3[i] < 0.0:
            for r in range(N_SLACK):
                slack[r, i] = 0.0
            continue
        hd0, hd1 = abs(out[2, i]), abs(out[2, i + 1])
        kd0, kd1 = abs(out[3, i]), abs(out[3, i + 1])
        hdd0, hdd1 = abs(out[4, i]), abs(out[4, i + 1])
        kdd0, kdd1 = abs(out[5, i]), abs(out[5, i + 1])
        ok = reach[i] and reach[i + 1]
        if ok:
            vals = hd0 + hd1 + kd0 + kd1 + hdd0 + hdd1 + kdd0 + kdd1
            ok = vals == vals and vals < inf
        sl = _slack(t[i + 1] - t[i], j3[i], ok, hd0, hd1, kd0, kd1, hdd0, hdd1, kdd0, kdd1,
                    abs(out[9, i]), abs(out[9, i + 1]), l1, l2, lt, bt, mt, use_escm)
        for r in range(N_SLACK):
            slack[r, i] = sl[r]


# -- judging -----------------------------------------------------------------------------

@njit(inline="always")
def _value(mode, xa, xb, c):  # pragma: no cover - compiled
    """An item's value from its rows (the modes of :class:`robot.continuous.Item`)."""
    if mode == 0:
        return xa - c
    if mode == 1:
        return c - xa
    if mode == 2:
        return abs(xa)
    if mode == 3:
        return abs(xa * xb)
    return -abs(xa)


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
            else:
                g = _value(mode, rows[ra, i], rows[rb, i], c)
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


# -- trajectory evaluation ---------------------------------------------------------------
#
# Helpers called once per point take scalars and tuples only: numba counts the references
# of every array passed to a function, and that costs more than the evaluation itself.

@njit(inline="always")
def _poly(u, c0, c1, c2, c3, c4, c5):  # pragma: no cover - compiled
    """Value, first and second derivative of ``c0 + c1 u + ... + c5 u^5`` by Horner
    (the order of :func:`piecewise_eval`'s operations, so the same results)."""
    p = c5
    d = 5.0 * c5
    dd = 20.0 * c5
    dd = dd * u + 12.0 * c4
    d = d * u + 4.0 * c4
    p = p * u + c4
    dd = dd * u + 6.0 * c3
    d = d * u + 3.0 * c3
    p = p * u + c3
    dd = dd * u + 2.0 * c2
    d = d * u + 2.0 * c2
    p = p * u + c2
    d = d * u + c1
    p = p * u + c1
    p = p * u + c0
    return p, d, dd


@njit(cache=True, nogil=True, fastmath=False)
def piecewise_eval(coef, idx, tau, p, v, a):  # pragma: no cover - compiled
    """Position, velocity and acceleration (M, 2) of ascending-power polynomial pieces
    ``coef`` (S, K, 2), K <= 6, at local times ``tau`` (M,) of pieces ``idx`` (M,), by
    Horner."""
    kk = coef.shape[1]
    for i in range(idx.shape[0]):
        j = idx[i]
        u = tau[i]
        for ax in range(2):
            q, dq, ddq = _poly(u, coef[j, 0, ax], coef[j, 1, ax] if kk > 1 else 0.0,
                               coef[j, 2, ax] if kk > 2 else 0.0,
                               coef[j, 3, ax] if kk > 3 else 0.0,
                               coef[j, 4, ax] if kk > 4 else 0.0,
                               coef[j, 5, ax] if kk > 5 else 0.0)
            p[i, ax] = q
            v[i, ax] = dq
            a[i, ax] = ddq


@njit(inline="always")
def _sm(u):  # pragma: no cover - compiled
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


@njit(inline="always")
def _sm_d(u):  # pragma: no cover - compiled
    return 30.0 * (u * u) * ((1.0 - u) * (1.0 - u))


@njit(inline="always")
def _sm_int(u):  # pragma: no cover - compiled
    return u * u * u * u * (2.5 + u * (-3.0 + u))


@njit(inline="always")
def _phase(t, Phi, R):  # pragma: no cover - compiled
    """``(phi, phi', phi'')`` of the ramped phase (:mod:`robot.plans.trajectory`)."""
    T = Phi + R
    inside = t >= 0.0 and t <= T
    tc = min(max(t, 0.0), T)
    if R == 0.0:
        return tc, (1.0 if inside else 0.0), 0.0
    u = min(max(tc / R, 0.0), 1.0)
    w = min(max((T - tc) / R, 0.0), 1.0)
    if tc < R:
        phi = R * _sm_int(u)
        d = _sm(u)
        dd = _sm_d(u) / R
    elif tc > T - R:
        phi = Phi - R * _sm_int(w)
        d = _sm(w)
        dd = -_sm_d(w) / R
    else:
        phi = 0.5 * R + (tc - R)
        d = 1.0
        dd = 0.0
    if not inside:
        d = 0.0
        dd = 0.0
    return phi, d, dd


@njit(inline="always")
def _eval_block(kind, fp, coef, knots, t, i0, nb, px, py, vx, vy, ax, ay,
                j):  # pragma: no cover - compiled
    """p, v, a at ``t[i0:nb]`` into ``px..ay[i0:nb]``: the closed forms of each kind's
    ``evaluate`` (:mod:`robot.plans.trajectory`), played ``fp[1]`` times faster about
    ``fp[0]``; ``j`` the piece of the previous point (pieces are found by walking from
    it, as ``searchsorted(knots, x, "right") - 1`` clipped to the pieces).  Returns the
    last piece."""
    s = fp[1]
    ss = s * s
    t0 = fp[0]
    last = knots.shape[0] - 2
    kk = coef.shape[1]
    for i in range(i0, nb):
        tw = t0 + (t[i] - t0) * s
        if kind == 1:  # circle: cx, cy, r, w, start, Phi, R
            phi, dphi, ddphi = _phase(tw, fp[7], fp[8])
            w = fp[5]
            th = fp[6] + w * phi
            dth = w * dphi
            ddth = w * ddphi
            r = fp[4]
            c = math.cos(th)
            sn = math.sin(th)
            rv = r * dth
            rt = r * ddth
            rn = r * (dth * dth)
            qx = fp[2] + r * c
            qy = fp[3] + r * sn
            dx = rv * -sn
            dy = rv * c
            ddx = rt * -sn - rn * c
            ddy = rt * c - rn * sn
        elif kind == 2:  # line: p0x, p0y, dx, dy, D, cycles, T
            D = fp[6]
            half = 0.5 * D
            tc = min(max(tw, 0.0), fp[8])
            w = tc - D * min(np.floor(tc / D), fp[7] - 1.0)
            back = w > half
            u = min(max(((w - half) if back else w) / half, 0.0), 1.0)
            sg = -1.0 if back else 1.0
            sv = (1.0 - _sm(u)) if back else _sm(u)
            ds = sg * _sm_d(u) / half
            dds = sg * 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (half * half)
            qx = fp[2] + sv * fp[4]
            qy = fp[3] + sv * fp[5]
            dx = ds * fp[4]
            dy = ds * fp[5]
            ddx = dds * fp[4]
            ddy = dds * fp[5]
        else:  # piecewise polynomials: closed curve (3), open curve (4), samples (5)
            dphi = 1.0
            ddphi = 0.0
            back = False
            if kind == 3:  # Phi, R, T
                phi, dphi, ddphi = _phase(tw, fp[2], fp[3])
                x = phi % fp[4]
            elif kind == 4:  # total, T, cycles
                T = fp[3]
                tc = min(max(tw, 0.0), fp[2])
                k = min(np.floor(tc / T), fp[4] - 1.0)
                w = tc - k * T
                back = (k % 2.0) == 1.0
                x = min(max((T - w) if back else w, 0.0), T)
            else:
                x = min(max(tw, knots[0]), knots[last + 1])
            # the piece: walk from the previous one
            if j < 0 or j > last:
                j = 0
            n = 0
            if knots[j] <= x:
                while j < last and knots[j + 1] <= x:
                    j += 1
                    n += 1
                    if n == 16:
                        j = min(max(np.searchsorted(knots, x, side="right") - 1, 0), last)
                        break
            else:
                while j > 0 and knots[j] > x:
                    j -= 1
                    n += 1
                    if n == 16:
                        j = min(max(np.searchsorted(knots, x, side="right") - 1, 0), last)
                        break
            u = x - knots[j]
            if kk == 6:
                qx, cdx, cddx = _poly(u, coef[j, 0, 0], coef[j, 1, 0], coef[j, 2, 0],
                                      coef[j, 3, 0], coef[j, 4, 0], coef[j, 5, 0])
                qy, cdy, cddy = _poly(u, coef[j, 0, 1], coef[j, 1, 1], coef[j, 2, 1],
                                      coef[j, 3, 1], coef[j, 4, 1], coef[j, 5, 1])
            else:  # cubic pieces
                qx, cdx, cddx = _poly(u, coef[j, 0, 0], coef[j, 1, 0], coef[j, 2, 0],
                                      coef[j, 3, 0], 0.0, 0.0)
                qy, cdy, cddy = _poly(u, coef[j, 0, 1], coef[j, 1, 1], coef[j, 2, 1],
                                      coef[j, 3, 1], 0.0, 0.0)
            if kind == 3:
                dx = cdx * dphi
                dy = cdy * dphi
                d2 = dphi * dphi
                ddx = cddx * d2 + cdx * ddphi
                ddy = cddy * d2 + cdy * ddphi
            elif kind == 4:
                dx = -cdx if back else cdx
                dy = -cdy if back else cdy
                ddx = cddx
                ddy = cddy
            else:
                outside = tw < knots[0] or tw > knots[last + 1]
                dx = 0.0 if outside else cdx
                dy = 0.0 if outside else cdy
                ddx = 0.0 if outside else cddx
                ddy = 0.0 if outside else cddy
        px[i] = qx
        py[i] = qy
        vx[i] = dx * s
        vy[i] = dy * s
        ax[i] = ddx * ss
        ay[i] = ddy * ss
    return j


@njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
def eval_points(kind, fp, coef, knots, t, p, v, a):  # pragma: no cover - compiled
    """p, v, a (M, 2) of a trajectory (:func:`_eval_block`) at the times ``t`` (M,);
    ``coef`` (S, 4 or 6, 2)."""
    m = t.shape[0]
    px = np.empty(m)
    py = np.empty(m)
    vx = np.empty(m)
    vy = np.empty(m)
    ax = np.empty(m)
    ay = np.empty(m)
    _eval_block(kind, fp, coef, knots, t, 0, m, px, py, vx, vy, ax, ay, 0)
    for i in range(m):
        p[i, 0] = px[i]
        p[i, 1] = py[i]
        v[i, 0] = vx[i]
        v[i, 1] = vy[i]
        a[i, 0] = ax[i]
        a[i, 1] = ay[i]


# -- the fused passes --------------------------------------------------------------------

#: points per block of the fused passes (consecutive blocks share one point)
BLOCK = 256


@njit(inline="always")
def _block_state(nb, i0, px, py, vx, vy, ax, ay, rows, geo, dc, ec, use_escm):  # pragma: no cover
    """The joint state of points ``i0..nb-1`` into ``rows[:, i]``; False if one is
    unreachable or has a non-finite rate (the block then goes to the detailed pass).
    The loop has no early exit, so that the compiler vectorises it (2.5x faster here)."""
    good = True
    for i in range(i0, nb):
        st = _state(px[i], py[i], vx[i], vy[i], ax[i], ay[i], geo, dc, ec, use_escm, True)
        rows[0, i] = st[1]
        rows[1, i] = st[2]
        rows[2, i] = st[3]
        rows[3, i] = st[4]
        rows[4, i] = st[5]
        rows[5, i] = st[6]
        rows[6, i] = st[7]
        rows[7, i] = st[8]
        rows[8, i] = st[9]
        rows[9, i] = st[10]
        rows[10, i] = st[11]
        rows[11, i] = st[12]
        rows[12, i] = st[13]
        rows[13, i] = st[14]
        rows[14, i] = st[15]
        rows[15, i] = st[16]
        rows[16, i] = st[17]
        rows[17, i] = st[18]
        rows[18, i] = st[19]
        rows[19, i] = st[20]
        z = abs(st[3]) + abs(st[4]) + abs(st[5]) + abs(st[6])
        good &= st[0] & (z == z) & (z < np.inf)
    return good


@njit(inline="always")
def _block_slack(nb, t, j3c, cm, rows, slack, l1, l2, lt, bt, mt, use_escm):  # pragma: no cover
    """:func:`_slack` of the cells ``i -> i + 1`` (``cm[i]``: a cell starts at i; 0 in
    every row where none does), every cell computed and the rows selected, so that the
    loop vectorises."""
    for i in range(nb - 1):
        c = cm[i]
        sl = _slack(t[i + 1] - t[i], j3c[i], True, abs(rows[2, i]), abs(rows[2, i + 1]),
                    abs(rows[3, i]), abs(rows[3, i + 1]), abs(rows[4, i]), abs(rows[4, i + 1]),
                    abs(rows[5, i]), abs(rows[5, i + 1]), abs(rows[9, i]), abs(rows[9, i + 1]),
                    l1, l2, lt, bt, mt, use_escm)
        slack[0, i] = sl[0] if c else 0.0
        slack[1, i] = sl[1] if c else 0.0
        slack[2, i] = sl[2] if c else 0.0
        slack[3, i] = sl[3] if c else 0.0
        slack[4, i] = sl[4] if c else 0.0
        slack[5, i] = sl[5] if c else 0.0
        slack[6, i] = sl[6] if c else 0.0
        slack[7, i] = sl[7] if c else 0.0
        slack[8, i] = sl[8] if c else 0.0
        slack[9, i] = sl[9] if c else 0.0
        slack[10, i] = sl[10] if c else 0.0
        slack[11, i] = sl[11] if c else 0.0
        slack[12, i] = sl[12] if c else 0.0
        slack[13, i] = sl[13] if c else 0.0
        slack[14, i] = sl[14] if c else 0.0
        slack[15, i] = sl[15] if c else 0.0
        slack[16, i] = sl[16] if c else 0.0
        slack[17, i] = sl[17] if c else 0.0


@njit(inline="always")
def _block_judge(nb, t, hp, cm, rows, slack, spec, lims, skip, peak, peak_t, peak_h, g,  # noqa: C901 - compiled
                 undf):  # pragma: no cover - compiled
    """Judge every item on the block's points and cells (loops without branches, which
    the compiler vectorises).  ``-1``: a point fails an item; else the number of cells
    newly marked in ``undf`` (undecided for an item not in ``skip``).  Updates the peaks
    exactly as a point-by-point pass would (the first largest value wins)."""
    n_und = 0
    for k in range(spec.shape[0]):
        mode = spec[k, 0]
        xa = rows[spec[k, 1]]
        xb = rows[spec[k, 2]]
        c = lims[k, 0]
        top = lims[k, 1] + lims[k, 2]
        if mode == 0:
            for i in range(nb):
                g[i] = xa[i] - c
        elif mode == 1:
            for i in range(nb):
                g[i] = c - xa[i]
        elif mode == 2:
            for i in range(nb):
                g[i] = abs(xa[i])
        elif mode == 3:
            for i in range(nb):
                g[i] = abs(xa[i] * xb[i])
        else:
            for i in range(nb):
                g[i] = -abs(xa[i])
        pk = peak[k]
        bad = False
        above = False
        for i in range(nb):
            bad |= not (g[i] <= top)
            above |= g[i] > pk
        if bad:
            return -1
        if above:
            for i in range(nb):
                if g[i] > peak[k]:
                    peak[k] = g[i]
                    peak_t[k] = t[i]
                    peak_h[k] = hp[i]
        rs = spec[k, 3]
        if rs < 0 or skip[k] != 0:
            continue
        s = slack[rs]
        u_any = False
        if spec[k, 4] == 0:
            for i in range(nb - 1):
                u = max(g[i], g[i + 1]) + s[i]
                u_any |= cm[i] & (not (u <= top))
        else:
            for i in range(nb - 1):
                u = 0.5 * (g[i] + g[i + 1]) + s[i]
                u_any |= cm[i] & (not (u <= top))
        if u_any:
            for i in range(nb - 1):
                u = (max(g[i], g[i + 1]) if spec[k, 4] == 0 else 0.5 * (g[i] + g[i + 1])) + s[i]
                if cm[i] and not (u <= top) and not undf[i]:
                    undf[i] = True
                    n_und += 1
    return n_und


@njit(inline="always")
def _carry(nb, rows, t, hp):  # pragma: no cover - compiled
    """The block's last point becomes the next block's first."""
    for r in range(N_OUT):
        rows[r, 0] = rows[r, nb - 1]
    t[0] = t[nb - 1]
    hp[0] = hp[nb - 1]


@njit(inline="always")
def _pass_tuples(l1, l2, mid, dyn, escm, mech, lim):  # pragma: no cover - compiled
    """The fused passes' constants as tuples: ``(geo, dc, ec, use_escm, bt, lt, mt)``."""
    return (_geo_tuple(l1, l2, mid), _dyn_tuple(dyn), _escm_tuple(escm), escm[0] != 0.0,
            _bound_tuple(l1, l2, dyn), (lim[0], lim[1], lim[2], lim[3]),
            (mech[0], mech[1], mech[2], mech[3], mech[4], mech[5]))


@njit(inline="always")
def _block_buffers():  # pragma: no cover - compiled
    """A fused pass's per-block arrays: ``(rows, slack, t, j3c, hp, cm, undf, g, px, py,
    vx, vy, ax, ay)``, :data:`BLOCK` points each."""
    B = BLOCK
    return (np.zeros((N_OUT, B)), np.zeros((N_SLACK, B)), np.zeros(B), np.zeros(B),
            np.zeros(B), np.zeros(B, dtype=np.bool_), np.zeros(B, dtype=np.bool_),
            np.zeros(B), np.zeros(B), np.zeros(B), np.zeros(B), np.zeros(B), np.zeros(B),
            np.zeros(B))


@njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
def fused_spans(kind, fp, coef, knots, t0s, t1s, ns, j3s, l1, l2, mid, dyn, escm, mech, lim,
                spec, lims, skip, peak, peak_t, peak_h, und):  # pragma: no cover - compiled
    """Evaluate, compute, bound and judge the check points of spans ``t0s..t1s`` (S,) in
    ``ns`` equal cells each (jerk bounds ``j3s``), in blocks of :data:`BLOCK` points.

    Returns ``(status, n_und, points)``: status 0 if every point passes every item, then
    ``und[:n_und]`` holds ``(t_i, t_i+1, j3)`` of the cells undecided for an item not in
    ``skip`` (to refine), and the peaks (``peak`` the largest value, at ``peak_t``, its
    span's cell ``peak_h``) are updated; status 1 at the first block where a point fails
    (the caller reruns the spans through :func:`check_pass` / :func:`judge_pass`; peaks
    may be partly updated).  The points of a span are ``t0 + (t1 - t0) * (k / n)``,
    ``k = 0..n``, as :func:`robot.continuous.span_points` makes them.
    """
    geo, dc, ec, use_escm, bt, lt, mt = _pass_tuples(l1, l2, mid, dyn, escm, mech, lim)
    B = BLOCK
    rows, slack, t, j3c, hp, cm, undf, g, px, py, vx, vy, ax, ay = _block_buffers()
    n_spans = t0s.shape[0]
    s = 0
    k = 0
    i0 = 0  # points of the block already computed (the carried one)
    n_und = 0
    points = 0
    piece = 0
    while s < n_spans:
        nb = i0
        while nb < B and s < n_spans:
            n = ns[s]
            span = t1s[s] - t0s[s]
            tt = t0s[s] + span * (k / n)
            t[nb] = tt
            hp[nb] = span / n
            if k < n:
                j3c[nb] = j3s[s]
                cm[nb] = not (j3s[s] < 0.0)
                k += 1
            else:
                j3c[nb] = -1.0
                cm[nb] = False
                s += 1
                k = 0
            nb += 1
        piece = _eval_block(kind, fp, coef, knots, t, i0, nb, px, py, vx, vy, ax, ay, piece)
        if not _block_state(nb, i0, px, py, vx, vy, ax, ay, rows, geo, dc, ec, use_escm):
            return 1, n_und, points
        _block_slack(nb, t, j3c, cm, rows, slack, l1, l2, lt, bt, mt, use_escm)
        for i in range(nb):
            undf[i] = False
        r = _block_judge(nb, t, hp, cm, rows, slack, spec, lims, skip, peak, peak_t, peak_h,
                         g, undf)
        if r < 0:
            return 1, n_und, points
        if r > 0:
            for i in range(nb - 1):
                if undf[i]:
                    und[n_und, 0] = t[i]
                    und[n_und, 1] = t[i + 1]
                    und[n_und, 2] = j3c[i]
                    n_und += 1
        points += nb - i0
        # the last point starts the next block (its cell flag, if any, stays)
        _carry(nb, rows, t, hp)
        j3c[0] = j3c[nb - 1]
        cm[0] = cm[nb - 1]
        i0 = 1
    return 0, n_und, points


@njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
def fused_points(t_all, j3, p, v, a, l1, l2, mid, dyn, escm, mech, lim, spec, lims, skip,
                 final, peak, peak_t, peak_h, und):  # pragma: no cover - compiled
    """:func:`fused_spans` on given points ``t_all`` and their ``p, v, a`` (cells from i
    to i + 1 where ``j3[i]`` is not negative).  Returns ``(status, n_und)``, ``und[:n_und]``
    the undecided cells' first points; with ``final`` an undecided cell is status 1 too
    (it must be reported).  The peak's cell is ``t[i+1] - t[i]`` (the last point: the
    cell before it)."""
    geo, dc, ec, use_escm, bt, lt, mt = _pass_tuples(l1, l2, mid, dyn, escm, mech, lim)
    B = BLOCK
    rows, slack, t, j3c, hp, cm, undf, g, px, py, vx, vy, ax, ay = _block_buffers()
    m = t_all.shape[0]
    n_und = 0
    base = 0  # global index of the block's first point
    i0 = 0
    while True:
        nb = min(B, m - base)
        for i in range(nb):
            q = base + i
            t[i] = t_all[q]
            j3c[i] = j3[q]
            cm[i] = q + 1 < m and not (j3[q] < 0.0)
            if q + 1 < m:
                hp[i] = t_all[q + 1] - t_all[q]
            elif q > 0:
                hp[i] = t_all[q] - t_all[q - 1]
            else:
                hp[i] = 0.0
            px[i] = p[q, 0]
            py[i] = p[q, 1]
            vx[i] = v[q, 0]
            vy[i] = v[q, 1]
            ax[i] = a[q, 0]
            ay[i] = a[q, 1]
        if not _block_state(nb, i0, px, py, vx, vy, ax, ay, rows, geo, dc, ec, use_escm):
            return 1, n_und
        _block_slack(nb, t, j3c, cm, rows, slack, l1, l2, lt, bt, mt, use_escm)
        for i in range(nb):
            undf[i] = False
        r = _block_judge(nb, t, hp, cm, rows, slack, spec, lims, skip, peak, peak_t, peak_h,
                         g, undf)
        if r < 0 or (r > 0 and final):
            return 1, n_und
        if r > 0:
            for i in range(nb - 1):
                if undf[i]:
                    und[n_und] = base + i
                    n_und += 1
        if base + nb >= m:
            break
        _carry(nb, rows, t, hp)
        base += nb - 1
        i0 = 1
    return 0, n_und
