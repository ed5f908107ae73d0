"""Hypothesis strategies for legs within a device's ranges."""

from __future__ import annotations

import math

from hypothesis import strategies as st

from robot import get_device, make_leg


@st.composite
def legs(draw, device_id: str | None = None, posture: str = "lying"):
    """A random valid leg on a random (or given) device; posture 'lying' by default so
    the hip range is the one drawn."""
    dev = get_device(draw(st.sampled_from(["orthosis-2014", "llr-ro-2018"]))
                     if device_id is None else device_id)
    hip, knee = dev.joint("hip"), dev.joint("knee")
    h = sorted(draw(st.lists(st.floats(hip.min_deg, hip.max_deg), min_size=2, max_size=2,
                             unique=True)))
    k = sorted(draw(st.lists(st.floats(knee.min_deg, min(knee.max_deg, 0.0)), min_size=2,
                             max_size=2, unique=True)))
    if h[1] - h[0] < 5:
        h = [max(hip.min_deg, h[0] - 5), min(hip.max_deg, h[1] + 5)]
    if k[1] - k[0] < 5:
        k = [max(knee.min_deg, k[0] - 5), min(knee.max_deg, k[1] + 5)]
    r = math.radians
    return make_leg(
        thigh_m=draw(st.floats(*dev.thigh_range_m)), shank_m=draw(st.floats(*dev.shank_range_m)),
        hip_min_rad=r(h[0]), hip_max_rad=r(h[1]), knee_min_rad=r(k[0]), knee_max_rad=r(k[1]),
        posture=posture, device=dev,
    )
