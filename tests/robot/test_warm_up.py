"""The start-up warm-up covers a run: after :func:`robot.runs.warm_up`, a run on the
simulated orthosis (paced, as ``POST /api/runs`` starts it), a validation and the
validation of a move to the start need no
compiled kernel, and no kernel signature, that the warm-up did not already compile or
load from numba's cache -- so a new console's first run does not wait for the compiler
inside its request (a minute and more on a loaded machine).

It runs in a fresh process: the kernels this test process already used would hide a
gap."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: the probes' prelude: every compiled kernel signature the process holds
LOADED = r"""
import json, math, sys, time
from numba.core.registry import CPUDispatcher

def loaded():
    out = set()
    for name, mod in list(sys.modules.items()):
        if not (name == "robot" or name.startswith("robot.")):
            continue
        for attr, obj in list(vars(mod).items()):
            if isinstance(obj, CPUDispatcher):
                for sig in obj.signatures:
                    out.add(f"{obj.py_func.__module__}.{obj.py_func.__qualname__}{sig}")
    return out
"""

PROBE = LOADED + r"""
import robot, robot.runs

robot.runs.warm_up()
warm = loaded()
from robot.demos import seed001_demo
from robot.links.limits import joint_limits
from robot.links.sim import SimLink
from robot.runs import prepare
from robot.validation import validate_motion
d = seed001_demo(1)
validate_motion(d.leg, d.trajectory, sample_hz=100)
jt = prepare(d.leg, d.trajectory)
# a device resting away from the start: the move there is validated first (app/runs.py)
import numpy as np
from robot.links.move import MinimumJerkMove, move_to_start
away = jt.start_rad + np.radians([15.0, 20.0, 0.0])
mv = move_to_start(away, jt.start_rad, joint_limits(d.leg, None))
assert validate_motion(d.leg, MinimumJerkMove(away, jt.start_rad, mv.duration_s), sample_hz=1.0).valid
link = SimLink(d.leg, limits=joint_limits(d.leg, None), pacing="realtime", initial_q=jt.start_rad)
link.connect()
rid = link.execute(jt)
deadline = time.monotonic() + 120
while link.status().motion_t_s is None or link.status().motion_t_s < 0.5:
    if time.monotonic() > deadline:
        raise SystemExit("the run did not move")
    time.sleep(0.05)
link.stop()
link.disconnect()
print(json.dumps({"warm": sorted(warm), "after": sorted(loaded())}))
"""


def test_after_the_warm_up_a_run_and_a_validation_need_no_new_compiled_kernel():
    r = subprocess.run([sys.executable, "-c", PROBE], cwd=ROOT, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    warm, after = set(got["warm"]), set(got["after"])
    # the warm-up reaches the simulator, the joint trajectory and the dynamics
    for kernel in ("robot.sim._physics.run_ticks", "robot.links.trajectory._evaluate",
                   "robot.dynamics.mass_bias_one"):
        assert any(k.startswith(kernel + "(") for k in warm), (kernel, sorted(warm))
    assert after - warm == set(), sorted(after - warm)


VALIDATION_PROBE = LOADED + r"""
import robot, robot.validation

robot.validation.warm_up()
warm = loaded()
from robot.leg import make_leg
from app.convert import from_request
from robot.plans.trajectory import time_scaled
from robot.validation import validate_motion, validate_samples
leg = make_leg(thigh_m=0.36, shank_m=0.39, hip_min_rad=0.0, hip_max_rad=math.radians(70),
               knee_min_rad=math.radians(-130),
               knee_max_rad=math.radians(-10))
ring = [[450 + 40 * math.cos(a), -250 + 30 * math.sin(a)]
        for a in (2 * math.pi * i / 300 for i in range(300))]
t = [0.01 * i for i in range(3000)]
given = [[450 + 50 * math.sin(x), -250 + 30 * math.cos(x)] for x in t]
specs = [
    {"kind": "circle", "center_mm": [450, -250], "radius_mm": 40, "period_s": 8, "cycles": 3,
     "ramp_s": 2},
    {"kind": "circle", "center_mm": [450, -250], "radius_mm": 40, "period_s": 0.4},
    {"kind": "line", "start_mm": [420, -250], "end_mm": [490, -320], "duration_s": 3, "cycles": 2},
    {"kind": "freeform", "waypoints_mm": ring[::30], "duration_s": 5},
    {"kind": "freeform", "waypoints_mm": ring, "duration_s": 0.5, "closed": True, "cycles": 20,
     "ramp_s": 5},
    {"kind": "freeform", "waypoints_mm": ring, "duration_s": 0.1, "closed": True},
    {"kind": "samples", "t_s": t, "points_mm": given},
    {"kind": "samples", "t_s": t[:50], "points_mm": [[450 + 200 * x, -250] for x in t[:50]]},
]
verdicts = []
for spec in specs:
    traj = from_request(spec)
    for speed in (1.0, 1.5):
        verdicts.append(validate_motion(leg, time_scaled(traj, speed), sample_hz=50).valid)
    validate_samples(leg, traj.sample(50))
print(json.dumps({"warm": sorted(warm), "after": sorted(loaded()), "verdicts": verdicts}))
"""


def test_after_the_validation_warm_up_every_kind_validates_with_no_new_compiled_kernel():
    """Every kind a request sends, valid and failing, at two speeds (a speed factor is a
    time-scaled motion): after :func:`robot.validation.warm_up`, no pass is compiled or
    loaded for a new signature.  Inside a server such a compile holds numba's compiler
    lock, and every request that needs a pass not yet loaded waits for it: in CI a Stop
    waited more than 30 s behind the four heaviest validations."""
    r = subprocess.run([sys.executable, "-c", VALIDATION_PROBE], cwd=ROOT, capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2500:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    warm, after = set(got["warm"]), set(got["after"])
    assert after - warm == set(), sorted(after - warm)
    # the probe covers passing and failing motions (the detailed passes report those)
    assert True in got["verdicts"] and False in got["verdicts"], got["verdicts"]
    for kernel in ("joint_pass", "fused_spans", "fused_points", "check_pass", "judge_pass",
                   "eval_points", "piecewise_eval"):
        assert sum(k.startswith(f"robot._fast.{kernel}(") for k in warm) == 1, (kernel, sorted(warm))
