"""``rehab-console sim-robot``: parse the command line (mm/deg, JSON) into robot values
and run :class:`robot.links.ros2.sim_robot.SimRobot` until SIGINT or SIGTERM."""

from __future__ import annotations

import json
import math
import signal
import sys

from robot.devices import get_device
from robot.errors import InputError


def _leg(device, text: str | None):
    from .convert import leg_from_rest

    if text is None:
        j = device.joints
        mid = lambda r: round(0.5 * (r[0] + r[1]) * 1e3, 1)  # noqa: E731
        raw = {"thigh_mm": mid(device.thigh_range_m), "shank_mm": mid(device.shank_range_m),
               "hip_min_deg": j["hip"].min_deg, "hip_max_deg": j["hip"].max_deg,
               "knee_min_deg": j["knee"].min_deg, "knee_max_deg": j["knee"].max_deg}
    else:
        raw = json.loads(text)
        if not isinstance(raw, dict):
            raise InputError("leg", raw, "a JSON object", "--leg must be a JSON object")
    return leg_from_rest(**raw, device=device)


def run_sim_robot(args) -> int:
    import robot.links  # noqa: F401 - the links package first (robot.sim imports it)
    from robot.links.ros2.settings import device_ros2_settings

    try:
        device = get_device(args.device)
        leg = _leg(device, args.leg)
        over: dict = {}
        if args.domain is not None:
            over["domain_id"] = args.domain
        if args.controller is not None:
            over["controller"] = args.controller
        if args.dds is not None:
            over["dds"] = json.loads(args.dds)
        if args.watchdog_s is not None:
            over["watchdog_timeout_s"] = args.watchdog_s
            base = device_ros2_settings(device)
            # keep the device's other timings consistent with a longer timeout
            over.setdefault("stream_horizon_s", max(base.stream_horizon_s,
                                                    base.stream_period_s + args.watchdog_s + 0.5))
        settings = device_ros2_settings(device, over)
        q0 = None
        if args.initial_deg is not None:
            q0 = [math.radians(float(x)) for x in args.initial_deg.split(",")]
            if len(q0) != 3:
                raise InputError("initial-deg", args.initial_deg, "hip,knee,ankle in deg",
                                 "--initial-deg needs three angles")
        if not 10.0 <= args.rate_hz <= 1000.0:
            raise InputError("rate-hz", args.rate_hz, "10..1000 Hz", "--rate-hz out of range")
        every = round(1000.0 / args.rate_hz)
    except (InputError, ValueError) as e:
        print(f"rehab-console sim-robot: {e}", file=sys.stderr)
        return 2
    from robot.links.ros2.sim_robot import SimRobot

    try:
        node = SimRobot(leg, settings, initial_q=q0, publish_every=every)
    except ValueError as e:
        print(f"rehab-console sim-robot: {e}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGINT, lambda *_: node.stop())
    signal.signal(signal.SIGTERM, lambda *_: node.stop())
    print(f"sim-robot: {device.id}, thigh {leg.thigh_m * 1e3:g} mm, shank {leg.shank_m * 1e3:g} mm",
          flush=True)
    node.run()
    return 0
