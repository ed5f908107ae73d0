"""The continuous bounds: what :class:`robot.continuous.Engine` checks for each limit
(one :class:`robot.continuous.Item` per joint and side: the row, the bound, the slack
between check points), for the leg and for a moving ankle."""

from __future__ import annotations

from ..devices import Device
from ..leg import Leg
from .kernel import _ANGLE_TOL, _REL, _hip_escm, _hip_stroke
from .limits import JOINTS, Limits


def _items(leg: Leg, dev: Device, lim: Limits) -> list:
    from ..continuous import Item

    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    m = lim.margin_rad
    lo_h, hi_h, lo_k, hi_k = h0 + m, h1 - m, k0 + m, k1 - m
    it = [
        Item("workspace", "hip", 0, "hip", None, hi_h, 0.0, _ANGLE_TOL, "max", "q_hip", "max"),
        Item("workspace", "hip", 1, "hip", None, lo_h, 0.0, _ANGLE_TOL, "max", "q_hip", "min"),
        Item("workspace", "knee", 0, "knee", None, hi_k, 0.0, _ANGLE_TOL, "max", "q_knee", "max"),
        Item("workspace", "knee", 1, "knee", None, lo_k, 0.0, _ANGLE_TOL, "max", "q_knee", "min"),
    ]
    for j, row in (("hip", "hd"), ("knee", "kd")):
        L = lim.max_speed_rad_s[j]
        it.append(Item("joint_speed", j, 2, row, None, 0.0, L, L * _REL, "max", "qd"))
    for j, row in (("hip", "hdd"), ("knee", "kdd")):
        L = lim.max_accel_rad_s2[j]
        it.append(Item("joint_acceleration", j, 2, row, None, 0.0, L, L * _REL, "mean", "qdd"))
    for j in JOINTS:
        L = lim.max_torque_nm[j]
        it.append(Item("joint_torque", j, 2, f"tau_{j}", None, 0.0, L, L * _REL, "mean", f"tau_{j}"))
    if dev.actuator_kind == "escm":
        from ..escm import KneeLimits

        kl = KneeLimits.from_device(dev)
        hs_lo, hs_hi = _hip_stroke(_hip_escm(dev), dev.joint("hip").min_rad, dev.joint("hip").max_rad)
        for label, row, lo, hi, joint in (
                ("hip screw length", "hip_screw", hs_lo, hs_hi, "hip"),
                ("knee screw length d_LS2", "knee_screw", kl.screw_min_m, kl.screw_max_m, "knee"),
                ("knee d2", "knee_d2", kl.d2_min_m, kl.d2_max_m, "knee")):
            sl = "knee_d2" if row == "knee_d2" else row
            it.append(Item("actuator_stroke", joint, 0, row, None, hi, 0.0, 1e-9, "max", sl,
                           f"{label}|{lo}|{hi}"))
            it.append(Item("actuator_stroke", joint, 1, row, None, lo, 0.0, 1e-9, "max", sl,
                           f"{label}|{lo}|{hi}"))
        L = lim.screw_max_speed_m_s
        for j, lev, rate in (("hip", "hip_lever", "hd"), ("knee", "knee_lever", "kd")):
            it.append(Item("actuator_speed", j, 3, lev, rate, 0.0, L, L * _REL, "mean",
                           f"{j}_screw_speed"))
    warn = lim.singularity_warn_rad
    it.append(Item("singularity", "knee", 4, "knee", None, 0.0, -warn, 0.0, "max", None))
    return it



def _ankle_items(leg: Leg, lim: Limits) -> list:
    from ..continuous import Item

    m = lim.margin_rad
    lo, hi = leg.ankle_min_rad + m, leg.ankle_max_rad - m
    L, A = lim.max_speed_rad_s["ankle"], lim.max_accel_rad_s2["ankle"]
    return [
        Item("ankle_range", "ankle", 0, "ankle_q", None, hi, 0.0, _ANGLE_TOL, "max", "ankle_q", "max"),
        Item("ankle_range", "ankle", 1, "ankle_q", None, lo, 0.0, _ANGLE_TOL, "max", "ankle_q", "min"),
        Item("ankle_speed", "ankle", 2, "ankle_qd", None, 0.0, L, L * _REL, "max", "ankle_qd"),
        Item("ankle_acceleration", "ankle", 2, "ankle_qdd", None, 0.0, A, A * _REL, "mean",
             "ankle_qdd"),
    ]

