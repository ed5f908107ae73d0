from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter

from robot import InputError
from robot.devices import DEFAULT_DEVICE_ID, drive_value, get_device

from ..convert_escm import hip_from_mm_deg, knee_from_mm_deg
from ..responses import FastJSON
from ..schemas import HipMechanismOut, HipMechanismRequest, KneeMechanismOut, KneeMechanismRequest

router = APIRouter(prefix="/api/mechanism", tags=["mechanism"])


def _grid_deg(lo: float, hi: float, step: float, lo_field: str) -> np.ndarray:
    if not lo < hi:
        raise InputError(lo_field, lo, f"below {lo_field.replace('min', 'max')} = {hi:g} deg",
                         f"{lo_field} = {lo:g} deg must be below the maximum {hi:g} deg")
    n = int(math.floor((hi - lo) / step + 1e-9))
    g = lo + step * np.arange(n + 1)
    return g if abs(g[-1] - hi) < 1e-9 else np.append(g, hi)


def _drivable(check, lo: float, hi: float, field: str) -> None:
    try:
        check(math.radians(lo), math.radians(hi))
    except InputError as e:
        raise InputError(field, e.value if not isinstance(e.value, float) else math.degrees(e.value),
                         e.allowed, e.reason) from None


@router.post("/hip", response_model=HipMechanismOut)
def create_hip_characteristic(req: HipMechanismRequest):
    """Hip ESCM (seed 000 eq. 2-6, 38): lever d1, lead-screw length, transmission ratio
    (orthosis-2014's belt 2 and lead 5 mm: seed 000's "for example" values, assumed; the
    answer's ``drive`` says so) and joint torque for a screw force, over the hip range sampled
    every ``step_deg`` (the paper's figures use 1 deg)."""
    mech = hip_from_mm_deg(a1_mm=req.a1_mm, b1_mm=req.b1_mm, r1_mm=req.r1_mm,
                           beta1_deg=req.beta1_deg)
    deg = _grid_deg(req.hip_min_deg, req.hip_max_deg, req.step_deg, "hip_min_deg")
    _drivable(mech.require_drivable, req.hip_min_deg, req.hip_max_deg, "a1_mm, b1_mm, r1_mm, beta1_deg")
    q = np.radians(deg)
    lever = mech.lever_m(q)
    torque = mech.torque_nm(q, req.force_n)
    screw = mech.screw_length_m(q)
    exact = mech.torque_range_nm(math.radians(req.hip_min_deg), math.radians(req.hip_max_deg),
                                 req.force_n)
    belt = drive_value(get_device(DEFAULT_DEVICE_ID), "hip", "belt_ratio")
    lead = drive_value(get_device(DEFAULT_DEVICE_ID), "hip", "lead_mm")
    return FastJSON({
        "hip_deg": deg, "lever_mm": lever * 1e3, "torque_nm": torque, "screw_mm": screw * 1e3,
        "transmission_ratio": mech.transmission_ratio(q, belt.value, lead.value * 1e-3),
        "drive": {"belt_ratio": belt.to_dict(), "lead_mm": lead.to_dict()},
        "torque_min_nm": float(torque.min()), "torque_max_nm": float(torque.max()),
        "lever_min_mm": float(lever.min() * 1e3),
        "screw_min_mm": float(screw.min() * 1e3), "screw_max_mm": float(screw.max() * 1e3),
        "exact": {"torque_min_nm": exact.min, "torque_min_at_deg": math.degrees(exact.argmin_rad),
                  "torque_max_nm": exact.max, "torque_max_at_deg": math.degrees(exact.argmax_rad)},
    })


@router.post("/knee", response_model=KneeMechanismOut)
def create_knee_characteristic(req: KneeMechanismRequest):
    """Knee ESCM (seed 000 eq. 20-29): d2 (the screw end's distance from the thigh
    line), lead-screw length d_LS2 and joint torque for a screw force, over the knee
    range sampled every ``step_deg``; the exact extremes too."""
    mech = knee_from_mm_deg(a2_mm=req.a2_mm, b2_mm=req.b2_mm, beta2_deg=req.beta2_deg,
                            c2_mm=req.c2_mm, thigh_mm=req.thigh_mm,
                            screw_length_mm=req.screw_length_mm)
    deg = _grid_deg(req.knee_min_deg, req.knee_max_deg, req.step_deg, "knee_min_deg")
    _drivable(mech.require_drivable, req.knee_min_deg, req.knee_max_deg, "a2_mm, b2_mm, beta2_deg")
    q = np.radians(deg)
    d2 = mech.d2_m(q)
    screw = mech.screw_length_m(q)
    torque = mech.torque_nm(q, req.force_n)
    lo, hi = math.radians(req.knee_min_deg), math.radians(req.knee_max_deg)
    d2x, sx = mech.d2_range_m(lo, hi), mech.screw_range_m(lo, hi)
    return FastJSON({
        "knee_deg": deg, "d2_mm": d2 * 1e3, "screw_mm": screw * 1e3, "torque_nm": torque,
        "d2_min_mm": float(d2.min() * 1e3), "d2_max_mm": float(d2.max() * 1e3),
        "screw_min_mm": float(screw.min() * 1e3), "screw_max_mm": float(screw.max() * 1e3),
        "torque_min_nm": float(torque.min()), "torque_max_nm": float(torque.max()),
        "exact": {"d2_min_mm": d2x.min * 1e3, "d2_min_at_deg": math.degrees(d2x.argmin_rad),
                  "d2_max_mm": d2x.max * 1e3, "d2_max_at_deg": math.degrees(d2x.argmax_rad),
                  "screw_min_mm": sx.min * 1e3, "screw_max_mm": sx.max * 1e3},
    })
