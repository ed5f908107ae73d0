"""The device's run manager on the app: one run at a time (:class:`app.runs.RunManager`),
the live channel's source ``run``, and the runs a previous life of this console left
open closed as interrupted; what a run or simulate request runs (:func:`what_to_run`) and
its validation at the asked speed (:func:`prepared`)."""

from __future__ import annotations

import os

from robot.errors import InputError
from robot.plans.trajectory import time_scaled

from ..convert import to_request
from ..deps import heavy_work, to_leg
from ..live import live_hub
from ..runs import RunManager, RunStartError
from ..schemas import LimitsIn
from ..state import app_state
from .demos import demo_of, leg_rest
from .validation import (
    ankle_of,
    ankle_rest,
    limits_of,
    refusal,
    stored_trajectory,
    trajectory_of,
    validate_trajectory,
)

__all__ = ["STALE_RUN_S", "console_id", "install_runs", "what_to_run", "prepared"]


#: a run of another console whose last flush or heartbeat is older than this is taken
#: for dead at start-up (its console heartbeats every FLUSH_S = 1 s while it runs)
STALE_RUN_S = 30.0


def console_id(data_dir) -> str | None:
    """This console's id: a random one kept in ``<data_dir>/console-id`` (made once), so
    the same console after a restart knows its own runs and another console sharing the
    database (another data folder) has another.  None without a data folder."""
    import secrets
    from pathlib import Path

    if data_dir is None:
        return None
    path = Path(data_dir) / "console-id"
    try:
        got = path.read_text().strip()
        if got:
            return got
    except FileNotFoundError:
        pass
    new = secrets.token_hex(16)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(new + "\n")
    return new


def install_runs(app) -> RunManager:
    """``AppState.runs``, the live source ``run``, the interrupted sessions closed."""
    state = app_state(app)
    store, st = state.store, state.settings
    runs = RunManager(live_hub(app), store, scene=lambda: state.scene,
                      keep_sim_pose=bool(getattr(st, "sim_keeps_pose", False)),
                      samples_period_s=float(getattr(st, "live_samples_period_s", 0.02)))
    state.runs = runs
    if store is not None:
        runs.console_id = console_id(getattr(st, "data_dir", None))
        ids = store.mark_interrupted(console_id=runs.console_id, stale_after_s=STALE_RUN_S)
        if ids:
            last = store.get_session(max(ids))
            if last.kind == "run":
                runs.interrupted = {"id": last.id, "state": "interrupted", "session_id": last.id,
                                    "t_s": None, "duration_s": None, "link": last.link,
                                    "fault": None}
    app.router.on_shutdown.append(runs.shutdown)
    return runs


# -- what to run ---------------------------------------------------------------------------

def what_to_run(req, store):
    """(leg, trajectory, limits, info, plan, ankle) of a run or simulate request ``req``
    (a stored plan is read from ``store``; ``ankle``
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
        from .plans import profile_leg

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
        dm = demo_of(req.demo)
        leg, traj, limits, ankle = dm.leg, dm.trajectory, None, None
        info = {"source": "demo", "demo": dm.id, "leg": leg_rest(leg), "device": dm.device_id}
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


def prepared(leg, traj, limits, speed: float, cap_s: float, field: str, ankle=None):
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
