"""Every computing route of the 2R1T ankle (seed 003), ``/api/ankle/*``: the mechanism's
``mean-index`` (eq. 25, with its r reading), ``sensitivity`` (Fig. 7), ``ik``, ``index``
and ``map``; and the ankle trainer (the mechanism as a console device), whose exercises in
(theta, psi) are checked sample by sample, its k map at any lift and range, and its player.
The ankle's 3D view (``/ankle-viewer``) is in :mod:`app.routes.ankle_viewer`.

``POST /api/ankle/validate`` answers ``valid``, ``checks`` (``rom``, ``ik``, ``k_min``),
``violations`` (stretches of failing samples: ``check``, ``index``, ``end_index``,
``t_s``, ``value``, ``limit``, ``message``) and ``samples`` (per sample: ``t_s``,
``theta_deg``, ``psi_deg``, ``k``, ``case``, ``ok``, ``reason``, the actuated joints, null
where a pose does not assemble), and with ``include_geometry`` the joint centres for
drawing the mechanism.  ``POST /api/ankle/trainer-map`` is ``/api/ankle/map`` at a chosen
lift r over a chosen (psi, theta) box.

The ankle's player, on :data:`playback_router` (included once the ankle's view and player
are installed, :func:`app.routes.ankle_viewer.install_ankle_viewer`, as the leg's controls
come with its view):

* ``POST /api/ankle/playback``: the body of ``POST /api/ankle/validate`` plus ``speed``
  and ``loop``; validates (ROM, inverse kinematics, k >= k_min) and plays the exercise's
  continuous motion (:class:`robot.ankle.motion.AnkleMotion`) in the 3D view, every
  transition checked as played (:func:`robot.played.check_played_ankle`).  A path that
  fails a check never plays: 409 with the failed checks and the violations.
* ``GET /api/ankle/playback`` and ``POST /api/ankle/playback/pause|resume|seek|speed|loop|stop``:
  the same controls as the leg's player, on the ankle's player.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from fastapi import APIRouter, Request

from robot import InputError, ankle
from robot.ankle import exercises as ax
from robot.ankle import lift as al
from robot.ankle.kinematics import mechanism_points
from robot.design import ankle as ankle_study

from ..deps import ankle_view, heavy_work
from ..errors import PLAYBACK_REFUSED
from ..playback_controls import PlaybackStateOut, add_playback_controls
from ..responses import FastJSON
from ..schemas_ankle import (
    AnklePlaybackRequest,
    AnkleTrainerMapOut,
    AnkleTrainerMapRequest,
    AnkleValidateOut,
    AnkleValidateRequest,
)
from ..schemas_design import (
    MAX_INDEX_CELLS,
    MAX_SENSITIVITY_CELLS,
    AnkleIkOut,
    AnkleIndexOut,
    AnkleMapOut,
    AnkleMapRequest,
    AnkleMeanOut,
    AnkleMeanRequest,
    AnklePoseRequest,
    AnkleSensitivityOut,
    AnkleSensitivityRequest,
)
from ..services.ankle import at_pose, play_ankle, shows_mm, validate_request
from ..services.playback import state_answer

__all__ = ["router", "playback_router"]

router = APIRouter(prefix="/api/ankle", tags=["ankle"])

def _deg_or_null(a: np.ndarray) -> np.ndarray:
    return np.degrees(a)  # NaN -> null in FastJSON


@router.post("/validate", response_model=AnkleValidateOut)
def create_ankle_validation(req: AnkleValidateRequest):
    """Check an ankle exercise at every sample: inside the patient's ROM, reachable by the
    inverse kinematics (eq. 1-8) at the lift r, k (eq. 21-22) never below ``k_min``, and
    the plate's angular speed and acceleration within ``max_speed_dps`` and
    ``max_accel_dps2``.  Each failing sample has a ``reason``; ``violations`` group them
    into stretches."""
    with heavy_work():
        design, path, rep = validate_request(req)
    rom = rep.rom
    j = rep.joints
    samples = {
        "t_s": path.t_s, "theta_deg": np.degrees(path.theta_rad), "psi_deg": np.degrees(path.psi_rad),
        "k": rep.k, "case": rep.case, "ok": rep.ok, "rom_ok": rep.rom_ok,
        "reachable": rep.reachable, "k_ok": rep.k_ok, "reason": list(rep.reasons),
        "alpha1_deg": _deg_or_null(j[:, 0]), "q2": j[:, 1], "alpha3_deg": _deg_or_null(j[:, 2]),
        "q4": j[:, 3],
        "alpha1_dps": np.degrees(rep.joint_rates[:, 0]), "q2_per_s": rep.joint_rates[:, 1],
        "alpha3_dps": np.degrees(rep.joint_rates[:, 2]), "q4_per_s": rep.joint_rates[:, 3],
        "r_reachable_min": np.where(rep.r_lo < rep.r_hi, rep.r_lo, np.nan),
        "r_reachable_max": np.where(rep.r_lo < rep.r_hi, rep.r_hi, np.nan),
    }
    out: dict[str, Any] = {
        "valid": rep.valid, "r": rep.r, "r_range": list(rep.r_range), "k_min": rep.k_min,
        "rom": rom.to_dict(), "checks": [c.to_dict() for c in rep.checks],
        "violations": [v.to_dict() for v in rep.violations],
        "failing": rep.failing_indices, "samples": samples, "trajectory": path.spec,
        "units": {"r": "a1 (the RRR limbs' platform radius, eq. 23)", "q2": "a1", "q4": "a1"},
    }
    if shows_mm(req):
        a1 = rep.a1_mm
        lo, hi = rep.r_range
        rv = np.asarray(rep.r_a1)
        out["a1_mm"] = a1
        assumed = a1 == al.DEFAULT_A1_MM  # the assumed value, whoever sends it
        out["size"] = {"a1_mm": a1, "assumed": assumed,
                       "basis": al.A1_MM_BASIS if assumed else "given in the request"}
        out["r_mm"] = rep.r * a1
        out["r_range_mm"] = [lo * a1, hi * a1]
        out["units"] = {**out["units"], "r_mm": "mm", "q2_mm": "mm", "q4_mm": "mm"}
        samples["r"] = rv
        samples["r_mm"] = rv * a1
        samples["q2_mm"] = j[:, 1] * a1
        samples["q4_mm"] = j[:, 3] * a1
        samples["q2_mm_s"] = rep.joint_rates[:, 1] * a1
        samples["q4_mm_s"] = rep.joint_rates[:, 3] * a1
        samples["r_reachable_min_mm"] = samples["r_reachable_min"] * a1
        samples["r_reachable_max_mm"] = samples["r_reachable_max"] * a1
        if rep.lifted:
            lr, la = path.lift_rates()
            samples["r_mm_s"] = lr * a1
            samples["r_mm_s2"] = la * a1
            vmax, amax = rep.lift_limits
            out["lift"] = dict(path.lift.spec) if path.lift is not None else {"kind": "samples"}
            out["lift_limits"] = {
                "max_lift_speed_mm_s": vmax, "max_lift_accel_mm_s2": amax,
                "assumed": not ({"max_lift_speed_mm_s", "max_lift_accel_mm_s2"}
                                & req.model_fields_set),
                "basis": "assumed console limits (seed 003 gives none; a request may only "
                         "tighten them)"}
    if req.include_geometry:
        m = mechanism_points(design, rep.r_a1, path.psi_rad, path.theta_rad)
        out["geometry"] = {"B": m["B"], "P": m["P"], "A": m["A"], "O": m["O"],
                           "axes": m["axes"], "lambdas": list(design.lambdas)}
    return FastJSON(out)


@router.post("/trainer-map", response_model=AnkleTrainerMapOut)
def create_ankle_trainer_map(req: AnkleTrainerMapRequest):
    """k (eq. 22) over a (psi, theta) box at lift r (default the middle of eq. 9's range);
    null where the pose does not assemble.  ``/api/ankle/map`` is the task workspace at
    the middle r."""
    design = ankle.make_design(req.lambdas)
    # the box is checked as a ROM is (min below max), under the same names
    ax.AnkleROM(req.psi_min_deg, req.psi_max_deg, req.theta_min_deg, req.theta_max_deg)
    rr = ankle.mid_r(design) if req.r is None else float(req.r)
    psi = np.linspace(req.psi_min_deg, req.psi_max_deg, req.n_psi)
    theta = np.linspace(req.theta_min_deg, req.theta_max_deg, req.n_theta)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = ankle.index_map(design, np.radians(psi), np.radians(theta), r=rr)
    finite = k[np.isfinite(k)]
    lo, hi = ankle.feasible_r_range(design)
    return FastJSON({
        "r": rr, "r_range": [lo, hi], "psi_deg": psi, "theta_deg": theta, "k": k,
        "k_min": float(finite.min()) if finite.size else None,
        "k_max": float(finite.max()) if finite.size else None,
        "unreachable": int((~np.isfinite(k)).sum()),
    })


# ---------------------------------------------------------------- the mechanism (seed 003)
def _design(lambdas):
    return ankle.make_design(lambdas)


def _r_choice(r):
    """REST r choice -> (robot argument, reading name)."""
    if r == "middle":
        return "mid", "middle"
    if r == "average":
        return "range", "average"
    return float(r), "fixed"


def _check_cells(field: str, value: int, cells: int, limit: int) -> None:
    if cells > limit:
        raise InputError(field, value, f"a smaller grid: at most {limit} cells per request",
                         f"this asks for {cells} cells, more than one request may evaluate ({limit})")


@router.post("/mean-index", response_model=AnkleMeanOut)
def create_ankle_mean_index(req: AnkleMeanRequest):
    """Seed 003 eq. 25: the mean transmission index over psi in [-20, 20] deg and theta
    in [-40, 40] deg, with the r choice explicit (the paper does not say): `r: "middle"`
    (default) at the middle of eq. 9's range of the translation r, `"average"` also
    averaged over that range (`n_r` cells), or a number (a fixed r, units of a1)."""
    d = _design(req.lambdas)
    rr, reading = _r_choice(req.r)
    n_r = req.n_r if reading == "average" else 1
    _check_cells("n_r" if reading == "average" else "n_theta", n_r if reading == "average"
                 else req.n_theta, req.n_psi * req.n_theta * n_r, MAX_INDEX_CELLS)
    with heavy_work():
        k = ankle.mean_index(d, r=rr, n_psi=req.n_psi, n_theta=req.n_theta, n_r=req.n_r)
    lo, hi = ankle.feasible_r_range(d)
    mid = ankle.mid_r(d)
    if reading == "average":
        r_values = (lo + (hi - lo) * (np.arange(req.n_r) + 0.5) / req.n_r).tolist()
    else:
        r_values = [mid if reading == "middle" else rr]
    gap = k - ankle.TABLE2_MEAN_INDEX
    return FastJSON({"mean_index": k, "table2_mean_index": ankle.TABLE2_MEAN_INDEX,
                     "r": mid if reading != "fixed" else rr, "r_range": [lo, hi],
                     "r_reading": reading, "r_values": r_values, "gap_to_table2": gap,
                     "gap_to_table2_percent": 100.0 * gap / ankle.TABLE2_MEAN_INDEX})


@router.post("/sensitivity", response_model=AnkleSensitivityOut)
def create_ankle_sensitivity(req: AnkleSensitivityRequest):
    """Seed 003 Fig. 7: the mean index against each lambda over its eq. 24 bounds, the
    others at the given design (default Table 2), with the trend each curve shows beside
    the one the paper states (`holds`)."""
    base = list(req.lambdas) if req.lambdas is not None else list(ankle.TABLE2_LAMBDAS)
    _design(base)
    rr, reading = _r_choice(req.r)
    idx = [req.lambda_index] if req.lambda_index else list(range(1, 7))
    n_r = req.n_r if reading == "average" else 1
    _check_cells("n_points", req.n_points, len(idx) * req.n_points * req.n_psi * req.n_theta * n_r,
                 MAX_SENSITIVITY_CELLS)
    curves = []
    with heavy_work():
        for i in idx:
            c = ankle_study.sensitivity(i, n=req.n_points, base=base, r=rr, n_psi=req.n_psi,
                                  n_theta=req.n_theta)
            k = [None if math.isnan(x) else x for x in c.mean_index]
            curves.append({"lambda_index": i, "name": ankle.LAMBDA_NAMES[i - 1],
                           "values": list(c.values), "mean_index": k,
                           "f": [None if x is None else 1.0 - x for x in k], "trend": c.trend,
                           "paper_trend": c.paper_trend, "holds": c.holds,
                           "little_effect_claimed": i in ankle_study.FIG7_LITTLE_EFFECT,
                           "span": None if math.isnan(c.span) else c.span})
    return FastJSON({"base_lambdas": base, "r_reading": reading, "curves": curves})


@router.post("/ik", response_model=AnkleIkOut)
def create_ankle_ik(req: AnklePoseRequest):
    """Inverse kinematics (seed 003 eq. 1-7): the actuated alpha1, q2, alpha3, q4."""
    r, j = at_pose(req, ankle.inverse_kinematics)
    return FastJSON({"r": r, "alpha1_deg": math.degrees(float(j.alpha1_rad)), "q2": float(j.q2),
                     "alpha3_deg": math.degrees(float(j.alpha3_rad)), "q4": float(j.q4)})


@router.post("/index", response_model=AnkleIndexOut)
def create_ankle_index(req: AnklePoseRequest):
    """The local transmission index k (eq. 21-22) and its parts at one pose."""
    r, li = at_pose(req, ankle.local_index)
    return FastJSON({"r": r, "k": float(li.k), "case": int(li.case), "k_cases": li.k_cases,
                     "iti": li.iti, "oti": li.oti, "cti": li.cti})


@router.post("/map", response_model=AnkleMapOut)
def create_ankle_map(req: AnkleMapRequest):
    """k over the (psi, theta) task workspace (null where a pose does not assemble)."""
    d = _design(req.lambdas)
    psi = np.linspace(-20.0, 20.0, req.n_psi)
    theta = np.linspace(-40.0, 40.0, req.n_theta)
    k = ankle.index_map(d, np.radians(psi), np.radians(theta))
    return FastJSON({"psi_deg": psi, "theta_deg": theta, "k": k})


# ---------------------------------------------------------------- the ankle's player
playback_router = APIRouter()


@playback_router.post("/api/ankle/playback", response_model=PlaybackStateOut, tags=["ankle"],
                      responses=PLAYBACK_REFUSED)
def create_ankle_playback(req: AnklePlaybackRequest, request: Request):
    """Validate an ankle exercise, then play it in the 3D view of the ankle trainer
    (``/ankle-viewer/``).  A path that fails a check never plays: 409 with the failed
    checks and the violations (422 for malformed input)."""
    return state_answer(request, play_ankle(request, req), "ankle")


add_playback_controls(playback_router, "/api/ankle/playback", ankle_view, "ankle trainer",
                      "ankle playback", "ankle")
