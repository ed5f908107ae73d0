"""Make a device link from a link spec: ``{"kind": "sim"}`` or ``{"kind": "ros2", ...}``.

:func:`make_link` is what a run calls (``POST /api/runs`` takes ``link``): the spec is
checked once here, the ROS 2 settings merged over the device's ``ros2`` block
(:func:`robot.links.ros2.settings.device_ros2_settings`), and every bad value raises
:class:`~robot.errors.InputError` naming ``link.<field>``, the value and what is
allowed.  :data:`LINK_KINDS` says which kinds exist and what each takes (for a page to
offer them); a link's health is in its :class:`~robot.links.base.LinkStatus`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import InputError
from ..leg import Leg
from .base import DeviceLink
from .limits import JointLimits

__all__ = ["LINK_KINDS", "make_link", "check_link_spec", "link_settings", "TIGHTEN_ONLY"]

#: The ROS 2 settings a run's link spec may only lower (tighten): the console's
#: feedback freshness, the robot's watchdog timeout (how long it moves on without the
#: console), how long after the call a stop acts, and how far ahead each message reaches
#: (what a robot without a watchdog of its own plays out when the console vanishes).
TIGHTEN_ONLY = ("feedback_timeout_s", "watchdog_timeout_s", "command_lead_s", "stream_horizon_s")

LINK_KINDS: dict[str, dict[str, Any]] = {
    "sim": {"description": "the simulated orthosis, in the console's process", "settings": {}},
    "ros2": {"description": "a ros2_control robot (joint trajectory controller) over DDS",
             "settings": None},  # filled below from robot.links.ros2.settings.ROS2_FIELDS
}


def _ros2_fields() -> dict[str, str]:
    from .ros2.settings import ROS2_FIELDS

    return dict(ROS2_FIELDS)


LINK_KINDS["ros2"]["settings"] = _ros2_fields()


def check_link_spec(spec: Mapping[str, Any] | None) -> dict[str, Any]:
    """The spec as a plain dict with its ``kind`` (default ``sim``); raises
    :class:`InputError` for an unknown kind or a non-object."""
    if spec is None:
        return {"kind": "sim"}
    if not isinstance(spec, Mapping):
        raise InputError("link", spec, '{"kind": "sim"} or {"kind": "ros2", ...}',
                         "link must be an object")
    kind = spec.get("kind", "sim")
    if kind not in LINK_KINDS:
        raise InputError("link.kind", kind, "one of " + ", ".join(repr(k) for k in LINK_KINDS),
                         f"link.kind {kind!r} is not a link kind")
    if kind == "sim" and set(spec) - {"kind"}:
        extra = sorted(set(spec) - {"kind"})[0]
        raise InputError(f"link.{extra}", spec[extra], "no settings", "a sim link takes no settings")
    return {**spec, "kind": kind}


def link_settings(spec: Mapping[str, Any] | None, leg: Leg):
    """The checked settings of a spec for this leg's device: None for ``sim``, the
    :class:`~robot.links.ros2.settings.Ros2Settings` for ``ros2``."""
    spec = check_link_spec(spec)
    if spec["kind"] == "sim":
        return None
    from .ros2.settings import _TIMES, device_ros2_settings

    over = {k: v for k, v in spec.items() if k != "kind"}
    # a request may tighten the timeouts and horizons that bound what the robot does
    # unwatched (the runtime guard's stale timeout follows feedback_timeout_s), never
    # loosen them past the device file's values: a site sets looser ones in its file
    dev = device_ros2_settings(leg.device)
    for key in TIGHTEN_ONLY:
        v, have = over.get(key), getattr(dev, key)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v > have + 1e-12:
            lo = _TIMES[key][0]
            raise InputError(f"link.{key}", v, f"{lo:g}..{have:g} s",
                             f"link.{key} may only tighten the device's {have:g} s "
                             "(a request never loosens a limit)")
    settings = device_ros2_settings(leg.device, over)
    return settings


def make_link(spec: Mapping[str, Any] | None, leg: Leg, *, limits: JointLimits | None = None,
              **sim_options) -> DeviceLink:
    """A new, unconnected link of ``spec`` for ``leg``; ``sim_options`` go to
    :class:`~robot.links.sim.SimLink` (``params``, ``pacing``, ``initial_q``, ...)."""
    settings = link_settings(spec, leg)
    if settings is None:
        from .sim import SimLink

        return SimLink(leg, limits=limits, **sim_options)
    from .ros2.link import Ros2Link

    return Ros2Link(leg, settings=settings, limits=limits)
