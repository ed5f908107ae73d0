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
from typing import Any

from fastapi import APIRouter, Request
from pydantic import Field

from robot.bounds import MAX_SPEED, MIN_SPEED

from ..api_errors import NotFound, Refused
from ..audit import audit_event
from ..deps import heavy_work, state_of, store_of
from ..errors import PLAYBACK_REFUSED
from ..live import live_hub
from ..responses import FastJSON
from ..runs import RunManager, RunStartError, fault_rest, summary_rest
from ..schemas import DEVICE_FIELD, In, LegIn, LimitsIn, TrajectoryIn
from ..schemas_runs import DemoFiguresOut, DemoOut, DeviceLinksOut, RunStateOut, SimulateOut
from ..services import demos
from ..services.demos import DEMO_IDS
from ..services.runs import prepared, what_to_run
from ..store_schemas import MAX_ID, ConflictOut

__all__ = ["router", "MAX_RUN_S", "MAX_SIMULATE_S"]

router = APIRouter(tags=["runs"])

MAX_RUN_S = 3600.0       # the longest run (the trajectory at its speed)
MAX_SIMULATE_S = 600.0   # the longest unpaced simulation of one request (~3 s of work)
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

@router.get("/api/demos", response_model=list[DemoOut], operation_id="list_demos")
def list_demos():
    """Built-in demonstrations: seed 001's subjects I-III on ``llr-ro-2018`` (the leg,
    device and trajectory, ready for ``POST /api/simulate`` or ``POST /api/runs``)."""
    return FastJSON([demos.demo_payload(i) for i in DEMO_IDS])


@router.get("/api/demos/{demo_id}/figures", response_model=DemoFiguresOut, operation_id="demo_figures",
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
    return FastJSON(demos.figures_payload())


@router.get("/api/devices/{device_id}/links", response_model=DeviceLinksOut, operation_id="device_links",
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


# -- runs ----------------------------------------------------------------------------------

@router.post("/api/runs", status_code=201, response_model=RunStateOut, operation_id="create_run",
             responses=_REFUSED)
def create_run(req: RunIn, request: Request):
    """Start a run on the device (one at a time; the server owns it).  409 with the
    reasons when it may not run now."""
    from robot.links.factory import check_link_spec
    from robot.links.limits import joint_limits

    link_spec = check_link_spec(req.link)
    try:
        leg, traj, limits, info, plan, ankle = what_to_run(req, store_of(request))
    except RunStartError as e:
        raise _refused(e.reason, **e.detail) from None
    runs = _runs(request)
    if runs.active():  # before the validation's work: it would be refused anyway
        st = runs.snapshot()
        raise _refused("another run is on the device: stop it first", state=st["state"],
                       run_id=st["id"])
    jt, lim, refused = prepared(leg, traj, limits, req.speed, MAX_RUN_S, "speed", ankle)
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


@router.get("/api/runs/current", response_model=RunStateOut, operation_id="read_current_run")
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
                         response_model=RunStateOut, operation_id=f"{_action}_run", name=f"{_action}_run",
                         responses={409: {"description": "not in this state"}})


# -- the prediction ------------------------------------------------------------------------

@router.post("/api/simulate", response_model=SimulateOut, operation_id="simulate", responses=_REFUSED)
def simulate(req: SimulateIn, request: Request):
    """Run the trajectory on the simulated orthosis, unpaced, with the runtime guard:
    the predicted tracking errors (deg), end-point errors (mm) and efforts (N m), and
    whether it completes (else the guard's ``fault``).  The same code a run takes."""
    from robot.runs import simulate as run_sim
    from robot.sim import SimParams

    try:
        leg, traj, limits, info, _, ankle = what_to_run(req, store_of(request))
    except RunStartError as e:
        raise _refused(e.reason, **e.detail) from None
    jt, lim, refused = prepared(leg, traj, limits, req.speed, MAX_SIMULATE_S, "speed", ankle)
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
