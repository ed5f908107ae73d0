"""Runs on a device link, the unpaced prediction, the built-in demonstrations.

* ``POST /api/runs``: a stored plan (``plan_id``), a built-in demonstration (``demo``)
  or a trajectory (``leg``, ``device``, ``trajectory``, ``limits``), with ``patient_id``,
  ``speed`` and ``link`` (``{"kind": "sim"}`` by default).  Pre-flight: the plan is
  current (not stale) and valid, the trajectory passes validation over continuous time
  at ``speed``, nothing else moves (a playback, another run), the device is ready and
  takes the trajectory; else 409 with the reasons.  201 ``{id, state, session_id,
  link}``.  Bad input: 422 naming the field and its range.
* ``GET /api/runs/current``; ``POST /api/runs/current/pause|resume|stop|estop``.
* ``POST /api/simulate``: the same simulation unpaced: predicted tracking errors and
  efforts before anything moves.
* ``GET /api/demos``: seed 001's experiment, subjects I-III, and seed 000's cycling
  exercise (``seed000-cycling``); ``GET /api/demos/{id}/figures``: seed 000 Figs. 11-12
  (joint angles and rates, lead-screw displacements and velocities over the 8 s).
"""

from __future__ import annotations

import logging
import math
from functools import cache
from typing import Any

import numpy as np
from fastapi import APIRouter, Request
from pydantic import Field

from robot.bounds import MAX_SPEED, MIN_SPEED
from robot.errors import InputError
from robot.plans.trajectory import time_scaled

from ..api_errors import NotFound, Refused
from ..audit import audit_event
from ..convert import to_request
from ..deps import heavy_work, state_of, store_of, to_leg
from ..errors import PLAYBACK_REFUSED
from ..live import live_hub
from ..responses import FastJSON
from ..runs import RunManager, RunStartError, fault_rest, summary_rest
from ..schemas import DEVICE_FIELD, In, LegIn, LimitsIn, TrajectoryIn
from ..services.runs import STALE_RUN_S, console_id, install_runs  # noqa: F401  (re-exported)
from ..services.validation import (
    ankle_of,
    ankle_rest,
    limits_of,
    refusal,
    stored_trajectory,
    trajectory_of,
    validate_trajectory,
)
from ..store_schemas import MAX_ID, ConflictOut

__all__ = ["router", "install_runs", "MAX_RUN_S", "MAX_SIMULATE_S", "DEMO_IDS"]

router = APIRouter(tags=["runs"])

MAX_RUN_S = 3600.0       # the longest run (the trajectory at its speed)
MAX_SIMULATE_S = 600.0   # the longest unpaced simulation of one request (~3 s of work)
DEMO_IDS = ("seed001-subject-1", "seed001-subject-2", "seed001-subject-3", "seed000-cycling")
_REFUSED = PLAYBACK_REFUSED | {404: {"description": "no such plan, patient or demo"}}


class PatientModelIn(In):
    """The simulated patient (robot.sim.PatientModel): spasticity and voluntary effort."""

    spasticity_level: float | None = Field(None, ge=0, le=10, description="0 none; 0..4 "
                                           "modified-Ashworth-like")
    hip_effort_nm: float | None = Field(None, ge=-500, le=500)
    knee_effort_nm: float | None = Field(None, ge=-500, le=500)
    ankle_effort_nm: float | None = Field(None, ge=-500, le=500)


class RunIn(In):
    plan_id: int | None = Field(None, ge=1, le=MAX_ID, description="a stored plan (its "
                                "patient's current profile)")
    demo: str | None = Field(None, min_length=1, max_length=64,
                             description="a built-in demonstration (GET /api/demos)")
    leg: LegIn | None = None
    device: str | None = DEVICE_FIELD
    trajectory: TrajectoryIn | None = None
    limits: LimitsIn | None = None
    patient_id: int | None = Field(None, ge=1, le=MAX_ID)
    speed: float = Field(1.0, ge=MIN_SPEED, le=MAX_SPEED, description="speed factor, validated as run")
    link: dict[str, Any] | None = Field(None, description='{"kind": "sim"} (default) or '
                                        '{"kind": "ros2", ...}')
    path_tolerance_deg: float | None = Field(None, gt=0, le=2.0, description="tighten the "
                                             "runtime guard's path tolerance (device: 2 deg)")


class SimulateIn(In):
    leg: LegIn | None = None
    device: str | None = DEVICE_FIELD
    trajectory: TrajectoryIn | None = None
    demo: str | None = Field(None, min_length=1, max_length=64)
    limits: LimitsIn | None = None
    speed: float = Field(1.0, ge=MIN_SPEED, le=MAX_SPEED)
    patient_model: PatientModelIn | None = None
    path_tolerance_deg: float | None = Field(None, gt=0, le=2.0, description="tighten the "
                                             "runtime guard's path tolerance (device: 2 deg)")


def _guard(req):
    from robot.links.guard import GuardConfig

    if req.path_tolerance_deg is None:
        return GuardConfig()
    return GuardConfig(path_tolerance_rad=(math.radians(req.path_tolerance_deg),) * 3)


def _runs(request: Request) -> RunManager:
    return state_of(request).runs


def _refused(reason: str, status: int = 409, **detail) -> Refused:
    """A run that does not start (raise it): ``detail`` ``{message, ...}``; the item's
    reason and params say why in codes (a page says it from its catalogue)."""
    msg = f"not run: {reason}"
    code = detail.pop("code", None)  # a raiser that names its reason (device_not_ready)
    params = {k: detail[k] for k in ("state", "run_id", "failed") if k in detail}
    reason_code = _run_reason(detail, params)
    return Refused(msg, field="run", reason=code or reason_code, params=params,
                   status=status, refusal={"message": msg, **detail})


def _run_reason(detail: dict, params: dict) -> str:
    """The reason code of a refused run from its ``detail`` (adds its numbers to ``params``)."""
    if detail.get("stale"):
        return "stale"
    if "measured_deg" in detail:  # the device is elsewhere and no valid move to the start
        params["measured_deg"] = detail["measured_deg"]
        return "away_from_start"
    if "failed" in detail:
        return "failed_checks"
    if "playback" in detail:
        params |= {"playback": detail["playback"], "state": detail.get("playback_state")}
        return "playback_active"
    if "link" in detail:  # device_state only when the device answered
        params |= {k: detail[k] for k in ("link", "device_state") if k in detail}
        return "device_not_ready"
    if "fault" in detail:
        f = detail["fault"] or {}
        params |= {k: f.get(k) for k in ("joint", "value", "limit", "unit")}
        return "device_refused"
    return "state" if "state" in detail else "conflict"


# -- demonstrations ------------------------------------------------------------------------

@cache
def _demo(demo_id: str):
    from robot.cycling import DEMO_ID, seed000_demo
    from robot.demos import seed001_demo

    if demo_id == DEMO_ID:
        return seed000_demo()
    return seed001_demo(int(demo_id.rsplit("-", 1)[1]))


def _demo_of(demo_id: str, field: str = "demo"):
    if demo_id not in DEMO_IDS:
        raise InputError(field, demo_id, "one of " + ", ".join(DEMO_IDS),
                         f"{field} {demo_id!r} is not a built-in demonstration")
    return _demo(demo_id)


def _leg_rest(leg) -> dict:
    def d(x):
        return round(math.degrees(x), 9)

    return {"thigh_mm": round(leg.thigh_m * 1e3, 9), "shank_mm": round(leg.shank_m * 1e3, 9),
            "hip_min_deg": d(leg.hip_min_rad), "hip_max_deg": d(leg.hip_max_rad),
            "knee_min_deg": d(leg.knee_min_rad), "knee_max_deg": d(leg.knee_max_rad),
            "posture": leg.posture, **leg.end_point_mm()}


def _cycling_payload(dm) -> dict:
    tr = dm.trajectory
    return {"id": dm.id,
            "title": f"Seed 000, cycling: a {tr.radius_m * 1e3:g} mm circle of the pedal, "
                     f"{tr.period_s:g} s a round, {tr.cycles} rounds",
            "source": "seed 000 (leg orthosis), section 4.1, eq. 49-50, Figs. 9-12",
            "leg": _leg_rest(dm.leg), "device": dm.device_id,
            "trajectory": to_request(tr),
            "circle": {"center_mm": [tr.center_m[0] * 1e3, tr.center_m[1] * 1e3],
                       "radius_mm": tr.radius_m * 1e3, "radius_assumed": True,
                       "max_radius_mm": dm.max_radius_m * 1e3,
                       "omega_rad_s": abs(tr.omega_rad_s), "published_duration_s": 8.0},
            "figures": f"/api/demos/{dm.id}/figures",
            "assumed": dm.assumed}


def demo_payload(demo_id: str) -> dict:
    dm = _demo(demo_id)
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
            "leg": _leg_rest(dm.leg), "device": dm.device_id,
            "trajectory": to_request(dm.trajectory),
            "circle": {"domain": c.domain, "center_mm": [c.center_m[0] * 1e3, c.center_m[1] * 1e3],
                       "radius_mm": c.radius_m * 1e3, "hip_range_deg": list(c.hip_range_deg),
                       "knee_range_deg": list(c.knee_range_deg)},
            "assumed": "body mass 75 kg; the circle's start, direction and 2 s ramps; every "
                       "simulator parameter (robot.sim.SimParams)"}


@router.get("/api/demos", operation_id="list_demos")
def list_demos():
    """Built-in demonstrations: seed 001's subjects I-III on ``llr-ro-2018`` (the leg,
    device and trajectory, ready for ``POST /api/simulate`` or ``POST /api/runs``)."""
    return FastJSON([demo_payload(i) for i in DEMO_IDS])


def _figures_payload() -> dict:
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


@router.get("/api/demos/{demo_id}/figures", operation_id="demo_figures",
            responses={404: {"description": "no such demonstration, or one without figures"}})
def demo_figures(demo_id: str):
    """Seed 000 Figs. 11-12 for ``seed000-cycling``: hip and knee angles and rates, the
    lead-screw displacements (hip d_LS1, knee d_LS2, the knee's d2) and velocities over
    the published 8 s (eq. 49-50 at constant speed, 100 samples a second), with their
    ranges and the limits of the ``orthosis-2014`` device data (seed 000 Table 2 as shipped;
    ``limits_device`` names it).  404 for any other id."""
    if demo_id != "seed000-cycling":
        raise NotFound("figures exist for seed000-cycling only", field="demo_id",
                       value=demo_id[:64], allowed="seed000-cycling",
                       params={"what": "demo figures", "id": demo_id[:64]}, shape="items",
                       message="figures exist for seed000-cycling only")
    return FastJSON(_figures_payload())


@router.get("/api/devices/{device_id}/links", operation_id="device_links",
            responses={404: {"model": ConflictOut, "description": "no such device (``detail``: "
                                                                 "the field, the value, the devices "
                                                                 "there are)"}})
def device_links(device_id: str):
    """The device links a run on this device can use: the simulated orthosis in this
    console (always), and a ROS 2 robot when the device file has a ``ros2`` block (its
    settings: domain, controller, topics, timeouts).  ``POST /api/runs`` takes one as
    ``link`` (``{"kind": "ros2"}`` with optional overrides)."""
    from robot.devices import UnknownDeviceError, get_device, list_devices

    try:
        dev = get_device(device_id)
    except UnknownDeviceError:
        raise NotFound(f"unknown device {device_id!r}", field="device_id", value=device_id,
                       allowed="one of " + ", ".join(d.id for d in list_devices()),
                       params={"what": "device", "id": device_id}, shape="items",
                       message=f"unknown device {device_id!r}") from None
    out = [{"kind": "sim", "label": "Simulated orthosis (in this console)", "settings": None}]
    if dev.raw.get("ros2") is not None:
        from robot.links.ros2.settings import device_ros2_settings

        st = device_ros2_settings(dev)
        from robot.links.factory import TIGHTEN_ONLY
        from robot.links.ros2.settings import ROS2_FIELDS

        # what each setting allows (for a page to show and check before sending), and
        # the timeouts a run may only lower below the device's values
        out.append({"kind": "ros2", "label": f"ROS 2 robot (domain {st.domain_id}, {st.controller})",
                    "settings": st.to_dict(), "allowed": dict(ROS2_FIELDS),
                    "tighten_only": list(TIGHTEN_ONLY)})
    return FastJSON({"device": dev.id, "links": out})


# -- what to run ---------------------------------------------------------------------------

def _what(req, request: Request):
    """(leg, trajectory, limits, info, plan, ankle) of a run or simulate request (``ankle``
    the trajectory's ankle profile, or None: the ankle held at 0); raises
    InputError (422) for a missing or contradictory source, RunStartError for a plan that
    may not run."""
    plan_id = getattr(req, "plan_id", None)
    sources = [n for n, v in (("plan_id", plan_id), ("demo", req.demo),
                              ("trajectory", req.trajectory)) if v is not None]
    if len(sources) != 1:
        got = ", ".join(sources) or "none"
        raise InputError(sources[1] if len(sources) > 1 else "trajectory", got,
                         "exactly one of plan_id, demo or trajectory (with leg)",
                         f"give one of plan_id, demo or trajectory (got {got})")
    if req.trajectory is not None and req.leg is None:
        raise InputError("leg", None, "a leg (mm, deg) with the trajectory", "leg is missing")
    if req.trajectory is None and (req.leg is not None or req.device is not None
                                   or req.limits is not None):
        name = "leg" if req.leg is not None else ("device" if req.device is not None else "limits")
        raise InputError(name, "given", f"only with a trajectory (the {sources[0]} has its own)",
                         f"{name} goes with a trajectory, not with {sources[0]}")
    plan = None
    if plan_id is not None:
        from ..services.plans import profile_leg

        store = store_of(request)
        plan = store.get_plan(plan_id, patient_id=getattr(req, "patient_id", None))
        if plan.stale:
            raise RunStartError("the patient's profile changed since this plan was validated: "
                                "revalidate it before it runs", stale=True, failed=["stale"])
        if not plan.valid:
            raise RunStartError("this plan did not pass validation", stale=False,
                                failed=list((plan.validation or {}).get("failed", [])) or ["valid"])
        profile = store.patient_profile(plan.patient_id)
        leg = profile_leg(profile)
        traj, ankle = stored_trajectory(plan.trajectory)
        limits = LimitsIn.model_validate(plan.limits) if plan.limits else None
        info = {"source": "plan", "plan": {"id": plan.id, "name": plan.name},
                "leg": profile["leg"], "device": profile["device"]}
    elif req.demo is not None:
        dm = _demo_of(req.demo)
        leg, traj, limits, ankle = dm.leg, dm.trajectory, None, None
        info = {"source": "demo", "demo": dm.id, "leg": _leg_rest(leg), "device": dm.device_id}
    else:
        leg = to_leg(req.leg, req.device)
        traj, ankle = trajectory_of(req.trajectory), ankle_of(req.trajectory)
        limits = req.limits
        info = {"source": "trajectory", "leg": req.leg.model_dump(exclude_none=True),
                "device": leg.device.id}
    info["trajectory"] = to_request(traj) if traj.kind != "samples" else {"kind": "samples"}
    if ankle is not None:
        info["trajectory"]["ankle"] = ankle_rest(ankle)
    info["limits"] = limits.model_dump(exclude_none=True) if limits is not None else None
    return leg, traj, limits, info, plan, ankle


def _prepared(leg, traj, limits, speed: float, cap_s: float, field: str, ankle=None):
    """Validate at ``speed`` over continuous time (with the ``ankle`` profile: it is then
    one of the joint trajectory's three joints, driven along the profile); the joint
    trajectory, or the 409."""
    from robot.links.trajectory import make_joint_trajectory, repetition_ends
    from robot.motion import TrajectoryMotion

    d = traj.total_duration_s / speed
    if d > cap_s:
        raise InputError(field, round(d, 3), f"at most {cap_s:g} s (the trajectory at its speed)",
                         f"the motion lasts {d:g} s, longer than {cap_s:g} s")
    lim = limits_of(leg, limits)
    rep = validate_trajectory(leg, traj, lim, speed=speed, sample_hz=1.0, ankle=ankle)
    if not rep.valid:
        return None, lim, refusal(rep, d, speed, "the trajectory")
    played = time_scaled(traj, speed)
    ends = tuple(e / speed for e in repetition_ends(traj))
    with heavy_work():
        jt = make_joint_trajectory(TrajectoryMotion(leg, played, ankle), repetition_ends_s=ends)
    return jt, lim, None


# -- runs ----------------------------------------------------------------------------------

@router.post("/api/runs", status_code=201, operation_id="create_run", responses=_REFUSED)
def create_run(req: RunIn, request: Request):
    """Start a run on the device (one at a time; the server owns it).  409 with the
    reasons when it may not run now."""
    from robot.links.factory import check_link_spec
    from robot.links.limits import joint_limits

    link_spec = check_link_spec(req.link)
    try:
        leg, traj, limits, info, plan, ankle = _what(req, request)
    except RunStartError as e:
        raise _refused(e.reason, **e.detail) from None
    runs = _runs(request)
    if runs.active():  # before the validation's work: it would be refused anyway
        st = runs.snapshot()
        raise _refused("another run is on the device: stop it first", state=st["state"],
                       run_id=st["id"])
    jt, lim, refused = _prepared(leg, traj, limits, req.speed, MAX_RUN_S, "speed", ankle)
    if refused is not None:
        raise refused
    patient_id = plan.patient_id if plan is not None else req.patient_id
    store = store_of(request)
    if patient_id is not None and store is not None:
        p = store.get_patient(patient_id)   # 404 for an unknown patient
        info["patient"] = {"id": p.id, "code": p.code}
    info["speed"] = req.speed
    from ..services.playback import describe

    name = plan.name if plan is not None else (req.demo or describe(traj))
    session = {"patient_id": patient_id, "plan_id": None if plan is None else plan.id,
               "name": name, "leg": info["leg"], "device": info["device"], "link": link_spec,
               "trajectory": info["trajectory"], "speed": req.speed,
               "repetitions": len(jt.repetition_ends_s)}
    player = state_of(request).player  # the leg's: never with a run
    players = [("leg", player)] if player is not None else []
    try:
        run = runs.start(leg=leg, trajectory=jt, link_spec=link_spec,
                         limits=joint_limits(leg, lim), info=info, session=session,
                         players=players, guard=_guard(req), validation_limits=lim)
    except RunStartError as e:
        raise _refused(e.reason, **e.detail) from None
    st = run.snapshot()
    _audit_run(request, "run.start", st, {"name": name, "plan_id": session["plan_id"],
                                          "speed": req.speed, "link": link_spec.get("kind")})
    return FastJSON({**st, "link": {**st["link"], "spec": link_spec}}, status_code=201)


def _audit_run(request: Request, action: str, st: dict, detail: dict | None = None) -> None:
    """One audit record of a run's start or control, after it happened: never in the way
    of a stop (a store that fails is logged, the stop has been done already)."""
    store = store_of(request)
    if store is None:
        return
    what = st.get("what") or {}
    patient = (what.get("patient") or {}).get("id")
    target = f"session/{st['session_id']}" if st.get("session_id") is not None else None
    try:
        store.record_audit(audit_event(request), action, target, patient_id=patient,
                           detail={"run_id": st.get("id"), "state": st.get("state"), **(detail or {})})
    except Exception:  # noqa: BLE001 - the run's control must answer whatever the store does
        logging.getLogger("rehab_console.audit").exception("could not audit %s", action)


@router.get("/api/runs/current", operation_id="read_current_run")
def read_current_run(request: Request):
    """The run on the device, or the last one: ``state`` (idle, ready, running, paused,
    stopping, completed, stopped, faulted, interrupted), ``t_s`` along the trajectory,
    ``duration_s``, ``link``, ``fault`` (degrees), and at the end the ``summary``."""
    return FastJSON(_runs(request).snapshot())


def _control(action: str, doc: str):
    def control(request: Request):
        try:
            st = _runs(request).control(action)
        except RunStartError as e:
            err = Refused(e.reason, field="run", reason="state",
                          params={k: v for k, v in e.detail.items() if k == "state"},
                          refusal={"message": e.reason, **e.detail})
            live_hub(request.app).event("run", "refused", control=action, message=e.reason,
                                        error=err.items[0], state=_runs(request).snapshot())
            raise err from None
        _audit_run(request, f"run.{action}", st)
        return FastJSON(st)

    control.__doc__ = doc
    return control


for _action, _doc in (
        ("pause", "Decelerate along the path to rest within the limits, then hold."),
        ("resume", "Accelerate back to the trajectory's own timing."),
        ("stop", "Controlled stop: decelerate along the path within the limits and hold "
                 "(fine when nothing runs)."),
        ("estop", "Emergency stop: hold the measured position at once (fine when nothing "
                  "runs).")):
    router.add_api_route(f"/api/runs/current/{_action}", _control(_action, _doc), methods=["POST"],
                         operation_id=f"{_action}_run", name=f"{_action}_run",
                         responses={409: {"description": "not in this state"}})


# -- the prediction ------------------------------------------------------------------------

@router.post("/api/simulate", operation_id="simulate", responses=_REFUSED)
def simulate(req: SimulateIn, request: Request):
    """Run the trajectory on the simulated orthosis, unpaced, with the runtime guard:
    the predicted tracking errors (deg), end-point errors (mm) and efforts (N m), and
    whether it completes (else the guard's ``fault``).  The same code a run takes."""
    from robot.runs import simulate as run_sim
    from robot.sim import SimParams

    try:
        leg, traj, limits, info, _, ankle = _what(req, request)
    except RunStartError as e:
        raise _refused(e.reason, **e.detail) from None
    jt, lim, refused = _prepared(leg, traj, limits, req.speed, MAX_SIMULATE_S, "speed", ankle)
    if refused is not None:
        raise refused
    params = SimParams()
    pm = req.patient_model
    if pm is not None:
        from dataclasses import replace

        p = params.patient
        eff = list(p.effort_nm)
        for j, name in enumerate(("hip", "knee", "ankle")):
            v = getattr(pm, f"{name}_effort_nm")
            if v is not None:
                eff[j] = v
        kw: dict[str, Any] = {"effort_nm": tuple(eff)}
        if pm.spasticity_level is not None:
            kw["spasticity_level"] = pm.spasticity_level
        params = replace(params, patient=replace(p, **kw))
    from robot.links.base import TrajectoryRefused

    guard = _guard(req)
    try:
        with heavy_work():
            res = run_sim(leg, jt, params=params, limits=lim, guard=guard)
    except TrajectoryRefused as e:  # the simulated device cannot even hold the start
        return FastJSON({"completed": False, "ended": "refused", "fault": fault_rest(e.fault),
                         "tracking": None, "endpoint_error_mm": None, "effort_nm": None,
                         "what": info, "duration_s": jt.duration_s})
    out = summary_rest(res.summary, res.trace, tolerance_rad=guard.path_tolerance_rad)
    return FastJSON({**out, "completed": res.outcome.ended == "completed",
                     "fault": fault_rest(res.outcome.fault), "what": info,
                     "duration_s": jt.duration_s})
