"""The continuous-time verdict against an independent oracle.

The oracle shares no code with the validator: it evaluates ``trajectory.evaluate`` on a
grid 16 times denser than the validator's check grid (positions only), solves its own
inverse kinematics (``acos``/``atan2``), differentiates the angles by central finite
differences, computes torques with its own planar Newton-Euler sum over the links'
masses, centres of mass and inertias, and the screw lengths and speeds with the numpy
ESCM functions of :mod:`robot.escm`.  Its tolerance comes from its grid: the
Richardson estimate of the finite-difference error (the grid against one twice as
coarse) plus the largest change between two neighbouring oracle points (what can happen
between them).  Thousands of random trajectories of every kind at random requested
rates (1..1000 Hz) and speed factors: none called valid exceeds a limit anywhere.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest

from robot import make_leg
from robot.escm import HipESCM, KneeESCM, KneeLimits
from robot.model import planar_chain
from robot.plans.trajectory import (
    CircleTrajectory,
    FreeformTrajectory,
    LineTrajectory,
    SampledTrajectory,
    time_scaled,
)
from robot.validation import make_limits, validate_motion

G = 9.80665


# -- the oracle ------------------------------------------------------------------------

def oracle_ik(l1, l2, p, mid):
    x, y = p[:, 0], p[:, 1]
    c = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    reach = np.abs(c) <= 1.0
    k = -np.arccos(np.clip(c, -1.0, 1.0))
    h = np.arctan2(y, x) - np.arctan2(l2 * np.sin(k), l1 + l2 * np.cos(k))
    h = mid + (h - mid + np.pi) % (2 * np.pi) - np.pi
    return h, k, reach


def oracle_torques(chain, h, k, hd, kd, hdd, kdd):
    """tau = sum_i J_ci^T m_i (a_ci + g y) + J_wi^T I_i alpha_i, the ankle held at 0
    (complex numbers for the sagittal plane: x + i y)."""
    l1, l2 = chain.thigh_m, chain.shank_m
    th = [h, h + k, h + k + np.pi / 2]
    w = [hd, hd + kd, hd + kd]
    al = [hdd, hdd + kdd, hdd + kdd]
    e = [np.exp(1j * x) for x in th]
    origins = [0.0, l1 * e[0], l1 * e[0] + l2 * e[1]]
    # acceleration of a point r e^{i(th + phi)} turning with the link: r (i alpha - w^2) e^{...}
    acc_origin = [0.0, l1 * (1j * al[0] - w[0] ** 2) * e[0]]
    acc_origin.append(acc_origin[1] + l2 * (1j * al[1] - w[1] ** 2) * e[1])
    tau = np.zeros((h.size, 3))
    for i, link in enumerate(chain.links):
        along, normal = link.com_m
        rel = (along + 1j * normal) * e[i]
        c = origins[i] + rel
        a = acc_origin[i] + rel * (1j * al[i] - w[i] ** 2)
        f = link.mass_kg * (a + 1j * G)
        mom = link.sagittal_inertia_kg_m2 * al[i]
        for j in range(i + 1):
            d = c - origins[j]
            tau[:, j] += np.imag(np.conj(d) * f) + mom  # (z x d) . f
    return tau


def oracle_peaks(leg, traj, t_end, h_grid):
    """Peaks of every checked quantity over [t0, t0 + t_end] and their tolerances."""
    t0 = float(getattr(traj, "start_s", 0.0))
    n = int(math.ceil(t_end / h_grid)) + 1
    t = np.linspace(t0 - 2 * h_grid, t0 + t_end + 2 * h_grid, n + 4)
    p = traj.evaluate(t)[0]
    dev = leg.device
    l1, l2 = leg.thigh_m, leg.shank_m
    mid = 0.5 * (leg.hip_min_rad + leg.hip_max_rad)
    h, k, reach = oracle_ik(l1, l2, p, mid)
    inside = slice(2, -2)

    def diffs(x, step):
        d1 = (x[2 * step:] - x[:-2 * step]) / (2 * step * dt)
        d2 = (x[2 * step:] - 2 * x[step:-step] + x[:-2 * step]) / (step * dt) ** 2
        return d1, d2

    dt = t[1] - t[0]
    out = {"reach": bool(reach[inside].all())}
    if not out["reach"]:
        return out
    hd, hdd = diffs(h, 1)
    kd, kdd = diffs(k, 1)
    hd2, hdd2 = diffs(h, 2)
    kd2, kdd2 = diffs(k, 2)
    # Richardson: error of the fine differences ~ |fine - coarse| / 3
    rich = {"hd": np.abs(hd[1:-1] - hd2).max() / 3, "kd": np.abs(kd[1:-1] - kd2).max() / 3,
            "hdd": np.abs(hdd[1:-1] - hdd2).max() / 3, "kdd": np.abs(kdd[1:-1] - kdd2).max() / 3}
    hh, kk = h[1:-1], k[1:-1]
    chain = planar_chain(leg)
    tau = oracle_torques(chain, hh, kk, hd, kd, hdd, kdd)

    def peak(x, err=0.0):
        x = np.asarray(x)
        between = np.abs(np.diff(x)).max() if x.size > 1 else 0.0
        return float(x.max()), float(err + between)

    out["hip_hi"], out["hip_lo"] = peak(hh[1:-1]), peak(-hh[1:-1])
    out["knee_hi"], out["knee_lo"] = peak(kk[1:-1]), peak(-kk[1:-1])
    out["hip_speed"] = peak(np.abs(hd[1:-1]), rich["hd"])
    out["knee_speed"] = peak(np.abs(kd[1:-1]), rich["kd"])
    out["hip_acc"] = peak(np.abs(hdd[1:-1]), rich["hdd"])
    out["knee_acc"] = peak(np.abs(kdd[1:-1]), rich["kdd"])
    # torque error from the acceleration errors (|d tau / d qdd| <= the mass matrix norm)
    mnorm = sum(link.mass_kg * (l1 + l2 + 0.3) ** 2 + link.sagittal_inertia_kg_m2
                for link in chain.links)
    terr = mnorm * (rich["hdd"] + rich["kdd"]) + 1e-9
    for j, name in enumerate(("hip", "knee", "ankle")):
        out[f"{name}_torque"] = peak(np.abs(tau[1:-1, j]), terr)
    if dev.actuator_kind == "escm":
        hm, km, kl = HipESCM.from_device(dev), KneeESCM.from_device(dev), KneeLimits.from_device(dev)
        hs = hm.screw_length_m(hh)
        ks = km.screw_length_m(kk)
        d2 = km.d2_m(kk)
        rng = hm.screw_range_m(dev.joint("hip").min_rad, dev.joint("hip").max_rad)
        out["hip_screw_hi"] = peak(hs[1:-1] - rng.max)
        out["hip_screw_lo"] = peak(rng.min - hs[1:-1])
        out["knee_screw_hi"] = peak(ks[1:-1] - kl.screw_max_m)
        out["knee_screw_lo"] = peak(kl.screw_min_m - ks[1:-1])
        out["d2_hi"] = peak(d2[1:-1] - kl.d2_max_m)
        out["d2_lo"] = peak(kl.d2_min_m - d2[1:-1])
        hsv = np.abs(np.gradient(hs, dt))[1:-1]
        ksv = np.abs(np.gradient(ks, dt))[1:-1]
        out["hip_screw_speed"] = peak(hsv, 0.2 * hm.screw_range_m(0, 1.4).max * rich["hd"] * 10)
        out["knee_screw_speed"] = peak(ksv, 0.2 * rich["kd"] * 10)
    return out


def limits_table(leg, lim):
    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    m = lim.margin_rad
    tab = {"hip_hi": h1 - m, "hip_lo": -(h0 + m), "knee_hi": k1 - m, "knee_lo": -(k0 + m),
           "hip_speed": lim.max_speed_rad_s["hip"], "knee_speed": lim.max_speed_rad_s["knee"],
           "hip_acc": lim.max_accel_rad_s2["hip"], "knee_acc": lim.max_accel_rad_s2["knee"],
           "hip_torque": lim.max_torque_nm["hip"], "knee_torque": lim.max_torque_nm["knee"],
           "ankle_torque": lim.max_torque_nm["ankle"]}
    if lim.screw_max_speed_m_s is not None:
        tab.update({k: 0.0 for k in ("hip_screw_hi", "hip_screw_lo", "knee_screw_hi",
                                     "knee_screw_lo", "d2_hi", "d2_lo")})
        tab["hip_screw_speed"] = tab["knee_screw_speed"] = lim.screw_max_speed_m_s
    return tab


# -- random trajectories --------------------------------------------------------------

LEGS = [
    make_leg(thigh_m=0.35, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(70),
             knee_min_rad=math.radians(-130),
             knee_max_rad=math.radians(-10)),
    make_leg(thigh_m=0.32, shank_m=0.4, hip_min_rad=math.radians(10), hip_max_rad=math.radians(60),
             knee_min_rad=math.radians(-120),
             knee_max_rad=math.radians(-20), posture="lying"),
    make_leg(thigh_m=0.45, shank_m=0.38, hip_min_rad=0.0, hip_max_rad=math.radians(80),
             knee_min_rad=math.radians(-110),
             knee_max_rad=math.radians(-5), device="llr-ro-2018", posture="lying"),
]


def inside_point(rng, leg, margin=0.15):
    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    h = rng.uniform(h0 + margin * (h1 - h0), h1 - margin * (h1 - h0))
    k = rng.uniform(k0 + margin * (k1 - k0), k1 - margin * (k1 - k0))
    return np.array([leg.thigh_m * math.cos(h) + leg.shank_m * math.cos(h + k),
                     leg.thigh_m * math.sin(h) + leg.shank_m * math.sin(h + k)])


def random_trajectory(rng, leg, kind):
    c = inside_point(rng, leg)
    scale = rng.uniform(0.01, 0.09)
    if kind == "circle":
        return CircleTrajectory(tuple(c), scale, rng.uniform(0.8, 8.0), cycles=int(rng.integers(1, 3)),
                                start_angle_rad=rng.uniform(-3, 3), direction=int(rng.choice([-1, 1])))
    if kind == "line":
        e = c + scale * 2 * np.array([math.cos(a := rng.uniform(0, 6.3)), math.sin(a)])
        return LineTrajectory(tuple(c), tuple(e), rng.uniform(0.6, 6.0), cycles=int(rng.integers(1, 3)))
    n = int(rng.integers(3, 8))
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    rad = scale * rng.uniform(0.5, 1.5, n)
    w = c + np.stack([rad * np.cos(ang), rad * np.sin(ang)], -1)
    if kind == "closed":
        return FreeformTrajectory(w, rng.uniform(1.0, 8.0), closed=True, cycles=int(rng.integers(1, 3)))
    if kind == "open":
        return FreeformTrajectory(w, rng.uniform(0.8, 6.0), cycles=int(rng.integers(1, 3)))
    m = int(rng.integers(4, 80))
    t = np.cumsum(rng.uniform(0.02, 0.12, m))
    t -= t[0] - rng.uniform(-1.0, 1.0)  # given times need not start at 0
    u = (t - t[0]) / (t[-1] - t[0])
    d = rng.normal(0, scale, 2)
    b = rng.normal(0, scale / 3, 2)
    wob = np.sin(np.pi * u) ** 2 * np.sin(2 * np.pi * rng.integers(1, 4) * u)
    pts = c + np.outer(0.5 * (1 - np.cos(np.pi * u)), d) + np.outer(wob, b)
    return SampledTrajectory(t, pts)


KEYS_OF = {
    "workspace": ("hip_hi", "hip_lo", "knee_hi", "knee_lo"),
    "joint_speed": ("hip_speed", "knee_speed"),
    "joint_acceleration": ("hip_acc", "knee_acc"),
    "joint_torque": ("hip_torque", "knee_torque", "ankle_torque"),
    "actuator_stroke": ("hip_screw_hi", "hip_screw_lo", "knee_screw_hi", "knee_screw_lo", "d2_hi",
                        "d2_lo"),
    "actuator_speed": ("hip_screw_speed", "knee_screw_speed"),
}


def compare_with_oracle(rep, orc, leg, lim, what: str) -> tuple[bool, int]:
    """``(valid, comparisons)``: every check the report calls ok is held by the oracle's
    peaks within their tolerance (and a valid report is reachable everywhere)."""
    if rep.valid:
        assert orc["reach"], "valid but the oracle finds an unreachable point"
    if not orc["reach"]:
        return rep.valid, 0
    ok_checks = {c.name for c in rep.checks if c.ok}
    tab = limits_table(leg, lim)
    n = 0
    for check, keys in KEYS_OF.items():
        if check not in ok_checks:
            continue
        for key in keys:
            if key not in orc:
                continue
            value, tol = orc[key]
            limit = tab[key]
            assert value <= limit + abs(limit) * 1e-9 + tol + 1e-9, (
                f"{what} called {check} ok, but the oracle finds "
                f"{key} = {value!r} > {limit!r} (tolerance {tol:.3g})")
            n += 1
    return rep.valid, n


def _check(rng, leg, kind):
    traj = random_trajectory(rng, leg, kind)
    speed = float(rng.choice([1.0, rng.uniform(0.5, 3.0)]))
    motion = time_scaled(traj, speed)
    hz = float(rng.uniform(1.0, 1000.0))
    lim = make_limits(leg.device)
    rep = validate_motion(leg, motion, lim, sample_hz=hz)
    segs = motion.check_segments()
    span = motion.total_duration_s
    h_or = max(min(segs.max_cell_s / 8, span / 8000), span / 30000)
    orc = oracle_peaks(leg, motion, span, h_or)
    return compare_with_oracle(rep, orc, leg, lim, f"{kind} x{speed:.2f} at {hz:.0f} Hz")


@pytest.mark.parametrize("kind", ["circle", "line", "open", "closed", "samples"])
def test_no_trajectory_called_valid_exceeds_a_limit_anywhere_in_continuous_motion(kind):
    # crc32, not hash(): a str hash is salted per process (a different draw every run)
    rng = np.random.default_rng(20261216 + zlib.crc32(kind.encode()) % 1000)
    valid = 0
    checked = 0
    for i in range(400):
        leg = LEGS[i % len(LEGS)]
        v, n = _check(rng, leg, kind)
        valid += v
        checked += n
    # the draw mixes both verdicts, and the passing checks were compared
    assert 20 <= valid <= 380
    assert checked > 1000
