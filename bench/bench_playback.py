"""The player: what a tick costs, how long a transition takes to choose (and check), and how
long the stops it chooses are against the least any stop needs (|v| / a_max; a quintic
smoothstep ramp needs 15/8 of that at best).  Prints figures; asserts nothing.

    .venv/bin/python -m bench playback
"""

from __future__ import annotations

import math
import time

import numpy as np

from bench._util import best_of, table


class _Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def main() -> None:
    from app.convert import leg_from_rest
    from app.services.playback import leg_accel_limits, leg_check
    from app.viewer.player import PAUSED, Player
    from robot.motion import TrajectoryMotion
    from robot.plans.trajectory import CircleTrajectory, LineTrajectory
    from robot.validation import make_limits

    leg = leg_from_rest(thigh_mm=350, shank_mm=380, hip_min_deg=0, hip_max_deg=70,
                        knee_min_deg=-130, knee_max_deg=-10)
    r = math.radians
    tight = {"hip_max_speed_rad_s": r(50.0), "knee_max_speed_rad_s": r(58.0),
             "hip_max_accel_rad_s2": r(185.0), "knee_max_accel_rad_s2": r(195.0)}
    circle = CircleTrajectory((0.45, -0.15), 0.08, 2.0, cycles=3)
    slow = CircleTrajectory((0.45, -0.15), 0.08, 4.0, cycles=3)
    cases = [("circle r 80 mm, 2 s, limits at ~90 %", circle, tight),
             ("circle r 80 mm, 4 s, device limits", slow, None),
             ("line 141 mm, 1.5 s, limits at ~90 %",
              LineTrajectory((0.40, -0.20), (0.50, -0.10), 1.5, cycles=2), tight)]
    rows = []
    for name, traj, raw in cases:
        lim = make_limits(leg.device, raw)
        amax = np.array([lim.max_accel_rad_s2[j] for j in ("hip", "knee")])
        clock = _Clock()
        pl = Player(clock=clock, threaded=False)
        motion = TrajectoryMotion(leg, traj)
        kw = {"accel_limits": leg_accel_limits(lim), "check": leg_check(leg, lim)}
        pl.play(motion, **kw)
        tick = best_of(lambda pl=pl: pl.step(), repeat=200)
        clock.t += 0.6 * traj.total_duration_s  # mid-run, at full speed
        pl.step()
        v = np.abs(np.array(pl.last_frame.qd[:2]))
        t0 = time.perf_counter()
        st = pl.pause()
        choose = time.perf_counter() - t0
        ramp = st["transition"]["ends_in_s"]
        least = float(np.max(v / amax))
        while pl.state()["state"] != PAUSED:
            clock.t += 1e-3
            pl.step()
        t0 = time.perf_counter()
        st = pl.seek(0.25 * traj.total_duration_s)
        seek_choose = time.perf_counter() - t0
        rows.append([name, f"{tick * 1e3:.2f}", f"{choose * 1e3:.0f}", f"{ramp:.3f}", f"{least:.3f}",
                     f"{ramp / least:.2f}" if least > 0 else "-", f"{seek_choose * 1e3:.0f}",
                     f"{st['transition']['ends_in_s']:.2f}"])
        pl.close()
    table("player: a tick, a pause chosen and checked, a seek along the path",
          ["motion", "tick ms", "pause choose ms", "pause s", "|v|/a_max s", "ratio", "seek choose ms",
           "seek s"], rows)


if __name__ == "__main__":
    main()
