"""The built-in demonstrations as the REST answers give them: seed 001's subjects I-III on
``llr-ro-2018`` and seed 000's cycling exercise (``seed000-cycling``), each with its leg,
device and trajectory; seed 000 Figs. 11-12 with the limits of the device as it is now."""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from robot.errors import InputError

from ..convert import end_point_to_rest, to_request

__all__ = ["DEMO_IDS", "demo", "demo_of", "demo_payload", "figures_payload", "leg_rest"]

DEMO_IDS = ("seed001-subject-1", "seed001-subject-2", "seed001-subject-3", "seed000-cycling")


@cache
def demo(demo_id: str):
    from robot.cycling import DEMO_ID, seed000_demo
    from robot.demos import seed001_demo

    if demo_id == DEMO_ID:
        return seed000_demo()
    return seed001_demo(int(demo_id.rsplit("-", 1)[1]))


def demo_of(demo_id: str, field: str = "demo"):
    if demo_id not in DEMO_IDS:
        raise InputError(field, demo_id, "one of " + ", ".join(DEMO_IDS),
                         f"{field} {demo_id!r} is not a built-in demonstration")
    return demo(demo_id)


def leg_rest(leg) -> dict:
    def d(x):
        return round(math.degrees(x), 9)

    return {"thigh_mm": round(leg.thigh_m * 1e3, 9), "shank_mm": round(leg.shank_m * 1e3, 9),
            "hip_min_deg": d(leg.hip_min_rad), "hip_max_deg": d(leg.hip_max_rad),
            "knee_min_deg": d(leg.knee_min_rad), "knee_max_deg": d(leg.knee_max_rad),
            "posture": leg.posture, **end_point_to_rest(leg)}


def _cycling_payload(dm) -> dict:
    tr = dm.trajectory
    return {"id": dm.id,
            "title": f"Seed 000, cycling: a {tr.radius_m * 1e3:g} mm circle of the pedal, "
                     f"{tr.period_s:g} s a round, {tr.cycles} rounds",
            "source": "seed 000 (leg orthosis), section 4.1, eq. 49-50, Figs. 9-12",
            "leg": leg_rest(dm.leg), "device": dm.device_id,
            "trajectory": to_request(tr),
            "circle": {"center_mm": [tr.center_m[0] * 1e3, tr.center_m[1] * 1e3],
                       "radius_mm": tr.radius_m * 1e3, "radius_assumed": True,
                       "max_radius_mm": dm.max_radius_m * 1e3,
                       "omega_rad_s": abs(tr.omega_rad_s), "published_duration_s": 8.0},
            "figures": f"/api/demos/{dm.id}/figures",
            "assumed": dm.assumed}


def demo_payload(demo_id: str) -> dict:
    dm = demo(demo_id)
    if not hasattr(dm, "subject"):
        return _cycling_payload(dm)
    s, c = dm.subject, dm.circle
    return {"id": dm.id, "title": f"Seed 001, subject {'I' * s.number if s.number < 4 else s.number}: "
            f"a {c.radius_m * 1e3:g} mm circle, {dm.trajectory.period_s:g} s a round",
            "source": "seed 001 (LLR-Ro), Tables 3-4, Figs. 16-19",
            "subject": {"number": s.number, "gender": s.gender, "age": s.age,
                        "height_mm": s.height_mm, "thigh_mm": s.thigh_mm, "calf_mm": s.calf_mm,
                        "reported_hip_deg": list(s.reported_hip_deg),
                        "reported_knee_deg": list(s.reported_knee_deg)},
            "leg": leg_rest(dm.leg), "device": dm.device_id,
            "trajectory": to_request(dm.trajectory),
            "circle": {"domain": c.domain, "center_mm": [c.center_m[0] * 1e3, c.center_m[1] * 1e3],
                       "radius_mm": c.radius_m * 1e3, "hip_range_deg": list(c.hip_range_deg),
                       "knee_range_deg": list(c.knee_range_deg)},
            "assumed": "body mass 75 kg; the circle's start, direction and 2 s ramps; every "
                       "simulator parameter (robot.sim.SimParams)"}


def figures_payload() -> dict:
    """The figures with the limits of the device as it is now (its file may be edited or
    replaced by a user file of the same id: the cache is keyed on the device's value)."""
    from robot.cycling import DEVICE_ID
    from robot.devices import get_device

    return _figures_for(get_device(DEVICE_ID))


@cache
def _figures_for(device) -> dict:
    from robot.cycling import CENTER_M, DURATION_S, OMEGA_RAD_S, RADIUS_M, figures
    from robot.escm import KneeLimits

    f = figures()
    hip_j, knee_j, knee_lim = device.joint("hip"), device.joint("knee"), KneeLimits.from_device(device)
    deg, mm = (lambda a: np.degrees(a).tolist()), (lambda a: (a * 1e3).tolist())

    def rng(a, scale):
        return [float(a.min() * scale), float(a.max() * scale)]

    d, m = 180.0 / math.pi, 1e3

    def mm_of(x_m: float) -> float:  # the file's millimetres back, without 60.00000000000001
        return round(x_m * 1e3, 9)

    return {
        "id": "seed000-cycling",
        "source": "seed 000 eq. 49-50 at 0.5 pi rad/s from t = 0 (as published, no ramps), "
                  "inverse kinematics eq. 46, rates eq. 48, lead screws eq. 38-39 and 42-43 "
                  "(robot.mechanism, eq. 42-43 sign-corrected)",
        "radius_mm": RADIUS_M * 1e3, "radius_assumed": True,
        "center_mm": [CENTER_M[0] * 1e3, CENTER_M[1] * 1e3], "omega_rad_s": OMEGA_RAD_S,
        "duration_s": DURATION_S,
        "t_s": f.t_s.tolist(), "pedal_mm": (f.pedal_m * 1e3).tolist(),
        "hip_deg": deg(f.hip_rad), "knee_deg": deg(f.knee_rad),
        "hip_dps": deg(f.hip_rate_rad_s), "knee_dps": deg(f.knee_rate_rad_s),
        "hip_screw_mm": mm(f.hip_screw_m), "knee_screw_mm": mm(f.knee_screw_m),
        "knee_d2_mm": mm(f.knee_d2_m),
        "hip_screw_mm_s": mm(f.hip_screw_m_s), "knee_screw_mm_s": mm(f.knee_screw_m_s),
        "ranges": {"hip_deg": rng(f.hip_rad, d), "knee_deg": rng(f.knee_rad, d),
                   "hip_dps": rng(f.hip_rate_rad_s, d), "knee_dps": rng(f.knee_rate_rad_s, d),
                   "hip_screw_mm": rng(f.hip_screw_m, m), "knee_screw_mm": rng(f.knee_screw_m, m),
                   "knee_d2_mm": rng(f.knee_d2_m, m),
                   "hip_screw_mm_s": rng(f.hip_screw_m_s, m),
                   "knee_screw_mm_s": rng(f.knee_screw_m_s, m)},
        "limits": {"hip_deg": [float(hip_j.min_deg), float(hip_j.max_deg)],
                   "knee_deg": [float(knee_j.min_deg), float(knee_j.max_deg)],
                   "knee_screw_mm": [mm_of(knee_lim.screw_min_m), mm_of(knee_lim.screw_max_m)],
                   "knee_d2_mm": [mm_of(knee_lim.d2_min_m), mm_of(knee_lim.d2_max_m)]},
        "limits_device": device.id,
    }
