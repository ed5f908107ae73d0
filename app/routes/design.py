from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter

from robot.design import ankle
from robot.design.escm import optimise_hip, optimise_knee

from ..responses import FastJSON
from ..schemas_design import (
    AnkleIkOut,
    AnkleIndexOut,
    AnkleMapOut,
    AnkleMapRequest,
    AnkleMeanOut,
    AnkleMeanRequest,
    AnklePoseRequest,
    DesignOut,
    HipDesignRequest,
    KneeDesignRequest,
    check_work,
)

router = APIRouter(prefix="/api", tags=["design"])


@router.post("/design/hip", response_model=DesignOut)
def create_hip_design(req: HipDesignRequest):
    """PSO of the hip ESCM (seed 000 eq. 9-18): maximise the minimum lever d1 over hip
    0..70 deg. 20 particles x 1000 iterations take well under a second."""
    check_work(req)
    bounds = req.bounds.model_dump(exclude_none=True) if req.bounds else None
    d = optimise_hip(seed=req.seed, particles=req.particles, iterations=req.iterations,
                     bounds=bounds)
    return FastJSON(d.to_dict())


@router.post("/design/knee", response_model=DesignOut)
def create_knee_design(req: KneeDesignRequest):
    """PSO of the knee ESCM (seed 000 eq. 30-36): minimise the d2 range over knee
    -130..-10 deg within the d2 and d_LS2 limits of eq. 27-28."""
    check_work(req)
    bounds = req.bounds.model_dump(exclude_none=True) if req.bounds else None
    d = optimise_knee(seed=req.seed, particles=req.particles, iterations=req.iterations,
                      bounds=bounds)
    return FastJSON(d.to_dict())


def _design(lambdas):
    return ankle.make_design(lambdas)


def _r(design, r):
    return ankle.mid_r(design) if r is None else r


@router.post("/ankle/mean-index", response_model=AnkleMeanOut)
def create_ankle_mean_index(req: AnkleMeanRequest):
    """Seed 003 eq. 25: the mean transmission index over psi in [-20, 20] deg and theta
    in [-40, 40] deg, at the middle of eq. 9's range of the translation r."""
    d = _design(req.lambdas)
    k = ankle.mean_index(d, n_psi=req.n_psi, n_theta=req.n_theta)
    lo, hi = ankle.feasible_r_range(d)
    return FastJSON({"mean_index": k, "table2_mean_index": ankle.TABLE2_MEAN_INDEX,
                     "r": ankle.mid_r(d), "r_range": [lo, hi]})


@router.post("/ankle/ik", response_model=AnkleIkOut)
def create_ankle_ik(req: AnklePoseRequest):
    """Inverse kinematics (seed 003 eq. 1-7): the actuated alpha1, q2, alpha3, q4."""
    d = _design(req.lambdas)
    r = _r(d, req.r)
    j = ankle.inverse_kinematics(d, r, math.radians(req.psi_deg), math.radians(req.theta_deg))
    return FastJSON({"r": r, "alpha1_deg": math.degrees(float(j.alpha1_rad)), "q2": float(j.q2),
                     "alpha3_deg": math.degrees(float(j.alpha3_rad)), "q4": float(j.q4)})


@router.post("/ankle/index", response_model=AnkleIndexOut)
def create_ankle_index(req: AnklePoseRequest):
    """The local transmission index k (eq. 21-22) and its parts at one pose."""
    d = _design(req.lambdas)
    r = _r(d, req.r)
    li = ankle.local_index(d, r, math.radians(req.psi_deg), math.radians(req.theta_deg))
    return FastJSON({"r": r, "k": float(li.k), "case": int(li.case), "k_cases": li.k_cases,
                     "iti": li.iti, "oti": li.oti, "cti": li.cti})


@router.post("/ankle/map", response_model=AnkleMapOut)
def create_ankle_map(req: AnkleMapRequest):
    """k over the (psi, theta) task workspace (null where a pose does not assemble)."""
    d = _design(req.lambdas)
    psi = np.linspace(-20.0, 20.0, req.n_psi)
    theta = np.linspace(-40.0, 40.0, req.n_theta)
    k = ankle.index_map(d, np.radians(psi), np.radians(theta))
    return FastJSON({"psi_deg": psi, "theta_deg": theta, "k": k})
