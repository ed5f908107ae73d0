"""The ESCM design routes (seed 000): PSO of the hip and knee mechanisms,
``POST /api/design/hip`` and ``/api/design/knee``.  The ankle's design studies are
in :mod:`app.routes.ankle`."""

from __future__ import annotations

from fastapi import APIRouter

from robot.design.escm import optimise_hip, optimise_knee

from ..convert_escm import design_to_dict, hip_bounds, knee_bounds
from ..responses import FastJSON
from ..schemas_design import (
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
                     bounds=hip_bounds(bounds))
    return FastJSON(design_to_dict(d))


@router.post("/design/knee", response_model=DesignOut)
def create_knee_design(req: KneeDesignRequest):
    """PSO of the knee ESCM (seed 000 eq. 30-36): minimise the d2 range over knee
    -130..-10 deg within the d2 and d_LS2 limits of eq. 27-28."""
    check_work(req)
    bounds = req.bounds.model_dump(exclude_none=True) if req.bounds else None
    d = optimise_knee(seed=req.seed, particles=req.particles, iterations=req.iterations,
                      bounds=knee_bounds(bounds))
    return FastJSON(design_to_dict(d))
