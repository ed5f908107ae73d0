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

ROOT = Path(__file__).resolve().parent.parent

PROBE = r"""
import json, sys, time
from numba.core.registry import CPUDispatcher
import robot, robot.runs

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
