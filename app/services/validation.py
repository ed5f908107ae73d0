"""Validating a request's or a stored plan's trajectory (the service behind
``POST /api/validate``, playback, plans and runs): the request's trajectory, ankle profile
and limits in SI, the continuous-time validation, its REST payload and the 409s of a
playback that does not pass."""

from __future__ import annotations

import math

import numpy as np
from pydantic import TypeAdapter

from robot.ankle_profile import AnkleProfile
from robot.errors import InputError
from robot.leg import Leg
from robot.plans.trajectory import Trajectory, time_scaled
from robot.validation import Report, validate_motion

from ..api_errors import Refused
from ..convert import from_request, limits_from_request, limits_to_rest
from ..deps import heavy_work, to_leg
from ..rest_params import rest_params
from ..schemas import AnkleIn, LimitsIn, ValidateRequest

__all__ = ["trajectory_of", "ankle_of", "ankle_rest", "stored_trajectory", "limits_of",
           "violation_codes", "report_payload", "validate_trajectory", "run_validation",
           "refusal", "speed_refusal"]

_ANKLE_ADAPTER = TypeAdapter(AnkleIn)


def _r(x):
    return None if x is None else (round(x, 9) if math.isfinite(x) else None)


def trajectory_of(req_traj) -> Trajectory:
    """The SI trajectory of a request's ``trajectory``, its ``ankle`` profile apart
    (:func:`ankle_of`: every call that takes a trajectory takes its profile too)."""
    return from_request(req_traj.model_dump(exclude_none=True, exclude={"ankle"}))


def ankle_of(req_traj) -> AnkleProfile | None:
    """The request's ankle profile in SI (degrees become radians here), or None.
    ``req_traj`` is a request's trajectory model or a stored trajectory dict (a plan's:
    its ``ankle`` is checked as a request's would be, 422 naming ``trajectory.ankle...``)."""
    if isinstance(req_traj, dict):
        a = req_traj.get("ankle")
        if a is None:
            return None
        a = _ANKLE_ADAPTER.validate_python(a)
    else:
        a = getattr(req_traj, "ankle", None)
    if a is None:
        return None
    try:
        if a.mode == "foot_angle":
            return AnkleProfile("foot_angle", foot_rad=math.radians(a.foot_deg))
        return AnkleProfile("flexion", amplitude_rad=math.radians(a.amplitude_deg),
                            center_rad=math.radians(a.center_deg), cycles=a.cycles)
    except InputError as e:
        raise e.prefixed("trajectory.ankle") from None


def ankle_rest(ankle: AnkleProfile) -> dict:
    """An ankle profile back in REST units (the ``trajectory.ankle`` a request gives)."""
    d = math.degrees
    if ankle.mode == "foot_angle":
        return {"mode": "foot_angle", "foot_deg": round(d(ankle.foot_rad), 9)}
    return {"mode": "flexion", "amplitude_deg": round(d(ankle.amplitude_rad), 9),
            "center_deg": round(d(ankle.center_rad), 9), "cycles": ankle.cycles}


def stored_trajectory(d: dict) -> tuple[Trajectory, AnkleProfile | None]:
    """A stored trajectory dict (a plan's, REST units) -> (SI trajectory, ankle profile):
    a plan keeps its ``ankle`` in its trajectory (absent in plans stored before it)."""
    d = dict(d)
    ankle = ankle_of(d)
    d.pop("ankle", None)
    return from_request(d), ankle


def limits_of(leg: Leg, limits: LimitsIn | None):
    return limits_from_request(leg.device, limits.model_dump(exclude_none=True) if limits else None)


def violation_codes(d: dict, v) -> dict:
    """A violation's REST dict with its ``code`` and ``params`` (REST units); a violation
    robot gave no code has ``code`` ``""`` and the page shows its ``message``."""
    d["code"] = getattr(v, "code", "") or ""
    d["params"] = rest_params(getattr(v, "params", None) or {})
    return d


def report_payload(rep: Report, duration_s: float, *, include_samples: bool = True) -> dict:
    checks = []
    for c in rep.checks:
        d = c.to_dict()
        d["worst"], d["limit"] = _r(c.worst), _r(c.limit)
        checks.append(d)
    violations = []
    for v in rep.violations:
        d = v.to_dict()
        d["value"] = _r(v.value)
        if "limit" in d:
            d["limit"] = _r(d["limit"])
        violations.append(violation_codes(d, v))
    samples = None
    if include_samples:
        deg = np.degrees
        tau = rep.torque_nm
        samples = {
            "t_s": rep.t_s,
            "points_mm": rep.p_m * 1e3,
            "hip_deg": deg(rep.hip_rad), "knee_deg": deg(rep.knee_rad),
            "hip_dps": deg(rep.hip_rate), "knee_dps": deg(rep.knee_rate),
            "hip_dps2": deg(rep.hip_acc), "knee_dps2": deg(rep.knee_acc),
            "hip_torque_nm": tau[:, 0], "knee_torque_nm": tau[:, 1], "ankle_torque_nm": tau[:, 2],
            "violating": np.logical_or.reduce(
                [rep.bad[c.name] for c in rep.checks if c.severity == "error"]),
        }
        if rep.ankle:
            samples.update({"ankle_deg": deg(rep.ankle["ankle_rad"]),
                            "ankle_dps": deg(rep.ankle["ankle_rate"]),
                            "ankle_dps2": deg(rep.ankle["ankle_acc"])})
        a = rep.actuators
        if a:
            samples.update({
                "hip_screw_mm": a["hip_screw_m"] * 1e3, "knee_screw_mm": a["knee_screw_m"] * 1e3,
                "knee_d2_mm": a["knee_d2_m"] * 1e3,
                "hip_screw_mm_s": a["hip_screw_m_s"] * 1e3, "knee_screw_mm_s": a["knee_screw_m_s"] * 1e3,
                "hip_screw_force_n": a["hip_screw_force_n"], "knee_screw_force_n": a["knee_screw_force_n"],
            })
    return {
        "valid": rep.valid,
        "duration_s": duration_s,
        "n_samples": int(rep.t_s.shape[0]),
        "checked": dict(rep.checked),
        "checks": checks,
        "violations": violations,
        "limits": {k: _r(v) for k, v in limits_to_rest(rep.limits).items()},
        "samples": samples,
    }


def validate_trajectory(leg: Leg, traj: Trajectory, lim, *, speed: float = 1.0,
                        sample_hz: float = 100.0, ankle: AnkleProfile | None = None) -> Report:
    """The continuous-time validation of ``traj`` played at ``speed`` (joint speeds x
    speed, accelerations x speed^2; the report's times are the played ones), with its
    ``ankle`` profile if any.  Heavy work: at most :data:`robot.bounds.MAX_HEAVY_REQUESTS`
    run at once (the others wait)."""
    with heavy_work():
        return validate_motion(leg, time_scaled(traj, speed), lim, sample_hz=sample_hz,
                               ankle=ankle)


def run_validation(req: ValidateRequest, speed: float = 1.0) -> tuple[Leg, Trajectory, Report]:
    """Validate a request's trajectory over continuous time; ``speed`` checks it played
    that many times faster (a playback speed factor)."""
    leg = to_leg(req.leg, req.device)
    traj = trajectory_of(req.trajectory)
    lim = limits_of(leg, req.limits)
    return leg, traj, validate_trajectory(leg, traj, lim, speed=speed, sample_hz=req.sample_hz,
                                          ankle=ankle_of(req.trajectory))


def refusal(rep: Report, duration_s: float, speed: float = 1.0, what: str = "the trajectory") -> Refused:
    """The 409 of a playback that does not pass (raise it): the failed checks and the
    violations."""
    payload = report_payload(rep, duration_s, include_samples=False)
    at_speed = f" at speed x{speed:g}" if speed != 1.0 else ""
    msg = f"not played: {what} fails {', '.join(rep.failed)}{at_speed}"
    return Refused(msg, field="trajectory", reason="failed_checks",
                   params={"failed": rep.failed, "speed": speed},
                   refusal={"message": msg, "failed": rep.failed, "checks": payload["checks"],
                            "violations": payload["violations"][:20]})


def speed_refusal(rep: Report, duration_s: float, speed: float,
                  what: str = "the trajectory") -> Refused:
    """The 409 of a speed change the playing motion fails (``POST .../speed``; raise it):
    reason ``speed_refused`` on the field ``speed``, with the speed asked and the failed
    checks as params; ``detail`` keeps the refusal object (failed, checks, violations)."""
    payload = report_payload(rep, duration_s, include_samples=False)
    msg = f"speed x{speed:g} refused: {what} fails {', '.join(rep.failed)}"
    return Refused(msg, field="speed", value=speed, reason="speed_refused",
                   allowed="a speed the motion passes every check at",
                   params={"speed": speed, "failed": rep.failed},
                   refusal={"message": msg, "failed": rep.failed, "checks": payload["checks"],
                            "violations": payload["violations"][:20]})
