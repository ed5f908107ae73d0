from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from fastapi import APIRouter

from robot import InputError
from robot.bounds import MAX_RETURNED_SAMPLES
from robot.plans.circles import Circle, plan_circles
from robot.plans.fastest import fastest_safe
from robot.plans.fit import fit_into_workspace
from robot.plans.freeform import make_freeform
from robot.plans.lines import Line, RejectedAngle, longest_segment, plan_lines
from robot.plans.timeopt import time_optimal
from robot.plans.trajectory import time_scaled
from robot.validation import _runs, validate_motion
from robot.workspace import Workspace

from ..convert import rest_error, to_request
from ..deps import heavy_work, to_leg
from ..responses import FastJSON
from ..schemas import (
    CirclesOut,
    CirclesRequest,
    FastestOut,
    FastestRequest,
    FitOut,
    FitRequest,
    FreeformOut,
    FreeformRequest,
    LinesOut,
    LinesRequest,
)
from ..services.validation import ankle_of, ankle_rest, limits_of, report_payload, trajectory_of

router = APIRouter(prefix="/api/plans", tags=["plans"])


def _mm(p) -> list[float]:
    return [p[0] * 1e3, p[1] * 1e3]


def circle_payload(c: Circle) -> dict:
    return {"center_mm": _mm(c.center_m), "radius_mm": c.radius_m * 1e3, "touches": list(c.touches)}


def line_payload(ln: Line) -> dict:
    return {"angle_deg": round(math.degrees(ln.angle_rad), 9), "start_mm": _mm(ln.start_m),
            "end_mm": _mm(ln.end_m), "length_mm": ln.length_m * 1e3,
            "exits_through": ln.exits_through}


def rejected_reason(x: RejectedAngle, min_length_m: float) -> str:
    """Why an angle has no line, in the page's units."""
    if x.code == "leaves_at_k":
        return (f"at {math.degrees(x.angle_rad):g} deg the line leaves the workspace at K "
                "(it points across S2 or S3)")
    return (f"at {math.degrees(x.angle_rad):g} deg the line is {x.length_m * 1e3:.1f} mm, "
            f"shorter than the minimum {min_length_m * 1e3:g} mm")


@router.post("/circles", response_model=CirclesOut)
def create_circles(req: CirclesRequest):
    """Circles tangent to two arcs in each domain O12, O13, O24, O34 (seed 001 eq. 5),
    from ``min_radius_mm`` in ``radius_step_mm`` steps, every one wholly inside; and the
    largest circle that fits anywhere, with the arcs it touches."""
    ws = Workspace(to_leg(req.leg, req.device))
    try:
        plan = plan_circles(ws, min_radius_m=req.min_radius_mm * 1e-3,
                            radius_step_m=req.radius_step_mm * 1e-3)
    except InputError as e:
        raise rest_error(e) from None
    largest = circle_payload(plan.largest) | {"domain": plan.largest.domain}
    return FastJSON({
        "domains": {k: [circle_payload(c) for c in v] for k, v in plan.domains.items()},
        "largest": largest,
    })


@router.post("/lines", response_model=LinesOut)
def create_lines(req: LinesRequest):
    """Lines from the corner K (seed 001 eq. 6-7) at each angle to the boundary, kept
    when at least ``min_length_mm``; the longest; and the angles refused, with why."""
    ws = Workspace(to_leg(req.leg, req.device))
    r = math.radians
    min_length_m = req.min_length_mm * 1e-3
    try:
        plan = plan_lines(ws, angle_min_rad=r(req.angle_min_deg),
                          angle_max_rad=r(req.angle_max_deg),
                          angle_step_rad=r(req.angle_step_deg), min_length_m=min_length_m)
    except InputError as e:
        raise rest_error(e) from None
    return FastJSON({
        "start_mm": _mm(plan.start_m),
        "lines": [line_payload(ln) for ln in plan.lines],
        "longest": line_payload(plan.longest) if plan.longest else None,
        "rejected": [{"angle_deg": round(math.degrees(x.angle_rad), 9), "length_mm": x.length_m * 1e3,
                      "reason": rejected_reason(x, min_length_m)} for x in plan.rejected],
        "longest_anywhere": line_payload(longest_segment(ws)) if req.anywhere else None,
    })


@router.post("/freeform", response_model=FreeformOut)
def create_freeform(req: FreeformRequest):
    """Smooth drawn waypoints (seed 001: quartic end segments, cubic inner segments,
    zero end velocity and acceleration; closed: periodic C2), timed by chord length over
    `duration_s`. With a `leg`, also says whether the curve stays inside and where it
    leaves (on the returned samples: at most 100 001, decimated beyond; the safety verdict
    is `/api/validate`'s)."""
    w = np.asarray(req.waypoints_mm, dtype=float) * 1e-3
    try:
        curve = make_freeform(w, req.duration_s, closed=req.closed)
    except InputError as e:
        raise rest_error(e) from None
    n = min(int(math.ceil(req.duration_s * req.sample_hz)) + 1, MAX_RETURNED_SAMPLES)
    t = np.linspace(0.0, curve.duration_s, n)
    p, v, _ = curve.evaluate(t)
    inside = leaves = None
    if req.leg is not None:
        ws = Workspace(to_leg(req.leg, req.device))
        ins = ws.contains(p)
        inside = bool(ins.all())
        leaves = [{"t_s": float(t[a]), "until_s": float(t[b - 1]), "index": int(a),
                   "point_mm": (p[a] * 1e3).tolist()} for a, b in _runs(~ins)][:20]
    return FastJSON({"t_s": t, "points_mm": p * 1e3, "velocity_mm_s": v * 1e3,
                     "knots_s": curve.knots_s, "inside": inside, "leaves": leaves})




@router.post("/fit", response_model=FitOut)
def create_fit(req: FitRequest):
    """Move and scale drawn waypoints about their centroid so the smoothed curve lies
    inside the workspace with `margin_mm` to spare (a suggestion to accept or not)."""
    ws = Workspace(to_leg(req.leg, req.device))
    try:
        fit = fit_into_workspace(ws, np.asarray(req.waypoints_mm, dtype=float) * 1e-3,
                                 closed=req.closed, margin_m=req.margin_mm * 1e-3)
    except InputError as e:
        raise rest_error(e) from None
    return FastJSON({"waypoints_mm": fit.waypoints_m * 1e3, "scale": fit.scale,
                     "shift_mm": [fit.shift_m[0] * 1e3, fit.shift_m[1] * 1e3],
                     "changed": fit.changed, "inside": fit.inside})


@router.post("/fastest", response_model=FastestOut)
def create_fastest(req: FastestRequest):
    """The shortest motion along the path for which every check passes.

    `timing: "uniform"` (default): the shortest period (circle) or duration (line,
    freeform, samples), the given timing scaled as a whole.  `timing: "time-optimal"`:
    the speed along the path varies (toppra under the speed, acceleration, torque and
    lead-screw speed limits less `headroom`, the time law averaged over `jerk_window_s`
    so the jerk stays bounded), returned as a `samples` trajectory that passed the
    continuous-time validator; never longer than uniform scaling (when uniform is as
    short, its answer is returned, `method: "uniform"`)."""
    leg = to_leg(req.leg, req.device)
    lim = limits_of(leg, req.limits)
    traj, ankle = trajectory_of(req.trajectory), ankle_of(req.trajectory)
    with heavy_work():
        if req.timing == "time-optimal":
            return _time_optimal(req, leg, lim, traj, ankle)
        res = fastest_safe(leg, traj, lim, sample_hz=req.sample_hz, max_value_s=req.max_duration_s,
                           ankle=ankle)
    return FastJSON(_uniform_payload(req, res, ankle) | {"timing": "uniform", "method": "uniform"})


def _with_ankle(d: dict | None, ankle) -> dict | None:
    """The answered trajectory (REST) with the request's ankle profile kept: the profile
    is on the trajectory's time base, so it goes with the new timing as it is."""
    if d is None or ankle is None:
        return d
    return {**d, "ankle": ankle_rest(ankle)}


def _uniform_payload(req: FastestRequest, res, ankle=None) -> dict:
    validation = None
    dur = res.trajectory.total_duration_s if res.trajectory is not None else None
    if res.report is not None:
        validation = report_payload(res.report, dur or 0.0, include_samples=req.include_samples)
    jerk = None
    if res.trajectory is not None and hasattr(res.trajectory, "derivative_bounds"):
        jerk = res.trajectory.derivative_bounds()[2] * 1e3
    return {"feasible": res.feasible, "field": res.field, "value_s": res.value_s,
            "trajectory": _with_ankle(None if res.trajectory is None else to_request(res.trajectory),
                                      ankle),
            "reason": res.reason,
            "validation": validation,
            "reason_code": res.reason_code or None, "reason_params": res.reason_params or {},
            "duration_s": dur, "uniform_duration_s": dur, "max_jerk_mm_s3": jerk}


def _time_optimal(req: FastestRequest, leg, lim, traj, ankle=None):
    res = time_optimal(leg, traj, lim, headroom=req.headroom, window_s=req.jerk_window_s,
                       sample_hz=req.sample_hz, max_value_s=req.max_duration_s)
    out = {"timing": "time-optimal", "field": "t_s", "jerk_window_s": res.window_s}
    ankle_why = None
    ankle_failed: list[str] = []
    if res.feasible and ankle is not None:
        # toppra plans hip and knee; the ankle profile goes with the motion it answered,
        # so that motion is validated again with the ankle (and the moving foot's torques)
        rep = validate_motion(leg, res.trajectory, lim, sample_hz=req.sample_hz, ankle=ankle)
        if rep.valid:
            res = replace(res, report=rep)
        else:
            ankle_failed = list(rep.failed)
            ankle_why = (f"the time-optimal timing ({res.duration_s:.2f} s) fails "
                         f"{', '.join(rep.failed)} with the ankle profile")
            optimal_s = res.duration_s
            res = replace(res, feasible=False, reason=ankle_why)
    if res.feasible:
        # Never longer than uniform scaling: validity is monotone in the uniform timing,
        # so uniform is shorter only if it already passes at the time-optimal duration.
        s = traj.total_duration_s / res.duration_s
        if not validate_motion(leg, time_scaled(traj, s), lim, sample_hz=1.0, max_samples=2,
                               ankle=ankle).valid:
            return _time_optimal_payload(req, res, out, ankle)
    uni = fastest_safe(leg, traj, lim, sample_hz=req.sample_hz, max_value_s=req.max_duration_s,
                       ankle=ankle)
    if res.feasible and not (uni.feasible and uni.trajectory.total_duration_s < res.duration_s):
        return _time_optimal_payload(req, res, out, ankle)
    body = _uniform_payload(req, uni, ankle)
    if res.feasible and uni.feasible:
        body["reason"] = (f"uniform scaling is as short ({body['duration_s']:.2f} s) as the "
                          f"time-optimal timing ({res.duration_s:.2f} s): " + uni.reason)
        body["reason_code"] = "uniform_as_short"
        body["reason_params"] = {"duration_s": body["duration_s"], "optimal_s": res.duration_s,
                                 **(uni.reason_params or {})}
    elif not res.feasible:
        body["reason"] = res.reason + ("; uniform scaling: " + uni.reason)
        if ankle_failed and uni.feasible and uni.reason_code == "shortest":
            # the code says that the time-optimal answer failed with the ankle, too
            body["reason_code"] = "optimal_fails_ankle"
            body["reason_params"] = {**(uni.reason_params or {}), "optimal_s": optimal_s,
                                     "optimal_failed": ankle_failed}
    return FastJSON(body | out | {"field": uni.field, "method": "uniform"})


def _time_optimal_payload(req: FastestRequest, res, out: dict, ankle=None):
    dur = res.duration_s
    validation = report_payload(res.report, dur, include_samples=req.include_samples)
    return FastJSON(out | {
        "feasible": True, "value_s": dur, "trajectory": _with_ankle(to_request(res.trajectory), ankle),
        "reason": res.reason, "validation": validation, "method": "time-optimal",
        "reason_code": "time_optimal", "reason_params": {"duration_s": dur},
        "duration_s": dur, "uniform_duration_s": None, "max_jerk_mm_s3": res.max_jerk_m_s3 * 1e3})
