"""Device presets: the adjustment ranges and limits of a rehabilitation robot.

Presets are JSON files in ``robot/data/devices/``; a user adds a device by dropping a
file of the same shape into a directory: the one :func:`use_devices_dir` makes current
(a context variable: each app of the console sets its own for its requests), else the
one named by ``REHAB_CONSOLE_DEVICES_DIR``, or one passed to :func:`load_devices`.
Values that a seed does not publish carry ``"assumed": true`` and a ``basis`` sentence,
and stay marked as assumed all the way to the page.

Inside `robot` every value is SI (metres, radians, N m); the file is in the units its
field names say (mm, deg).

An optional ``ros2`` block says how to reach the device as a ROS 2 robot (DDS domain,
controller name, joint names, topics, DDS settings, timings): the fields, defaults and
ranges are in :mod:`robot.links.ros2.settings`; it is checked when the file is read
(:attr:`Device.ros2` keeps it as given).
"""

from __future__ import annotations

import contextvars
import json
import logging
import math
import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ._checks import finite
from .errors import InputError, UnknownDeviceError

__all__ = [
    "Limit",
    "JointSpec",
    "Device",
    "PostureSpec",
    "DEFAULT_POSTURES_DEG",
    "drive_value",
    "load_devices",
    "device_file_problems",
    "skipped_device_files",
    "SkippedDeviceFile",
    "get_device",
    "list_devices",
    "DEFAULT_DEVICE_ID",
    "PRESET_DIR",
    "reload_devices",
    "use_devices_dir",
]

log = logging.getLogger("rehab_console.devices")

PRESET_DIR = Path(__file__).parent / "data" / "devices"
DEFAULT_DEVICE_ID = "orthosis-2014"
JOINTS = ("hip", "knee", "ankle")


@dataclass(frozen=True)
class Limit:
    """A number with its provenance: published (``assumed=False``) or assumed."""

    value: float
    assumed: bool = False
    basis: str = ""

    @classmethod
    def parse(cls, raw: Any, where: str) -> Limit:
        if isinstance(raw, Mapping):
            value, assumed, basis = raw.get("value"), bool(raw.get("assumed", False)), \
                str(raw.get("basis", ""))
        else:
            value, assumed, basis = raw, False, ""
        return cls(finite(where, value), assumed, basis)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"value": self.value, "assumed": self.assumed}
        if self.basis:
            d["basis"] = self.basis
        return d


@dataclass(frozen=True)
class JointSpec:
    """Range and limits of one joint, SI inside (rad, rad/s, rad/s^2, N m)."""

    name: str
    min_deg: float  # as the file gives it: exact in degrees
    max_deg: float
    max_torque_nm: Limit
    max_speed_rad_s: Limit
    max_accel_rad_s2: Limit

    @property
    def min_rad(self) -> float:
        return math.radians(self.min_deg)

    @property
    def max_rad(self) -> float:
        return math.radians(self.max_deg)


@dataclass(frozen=True)
class PostureSpec:
    """A posture's backrest angle and thigh-trunk safety angle (radians), with provenance:
    hip flexion is capped at ``backrest - safety`` (:mod:`robot.leg`)."""

    backrest_rad: Limit
    safety_angle_rad: Limit

    @property
    def assumed(self) -> bool:
        return self.backrest_rad.assumed or self.safety_angle_rad.assumed


#: Postures of a device file without a ``posture`` block (seed 001 Fig. 7 gives the idea,
#: not the numbers): degrees.
DEFAULT_POSTURES_DEG: dict[str, tuple[float, float]] = {"sitting": (110.0, 40.0),
                                                         "lying": (170.0, 40.0)}
_DEFAULT_POSTURE_BASIS = ("not published: a console default (seed 001 Fig. 7 shows a backrest "
                          "and a safety angle, not their values)")


def _postures(raw: Mapping[str, Any] | None, where: str) -> Mapping[str, PostureSpec]:
    out = {}
    for name, (back, safety) in DEFAULT_POSTURES_DEG.items():
        blk = (raw or {}).get(name) or {}
        b = Limit.parse(blk.get("backrest_deg", {"value": back, "assumed": True,
                                                 "basis": _DEFAULT_POSTURE_BASIS}),
                        f"{where}.posture.{name}.backrest_deg")
        sa = Limit.parse(blk.get("safety_angle_deg", {"value": safety, "assumed": True,
                                                      "basis": _DEFAULT_POSTURE_BASIS}),
                         f"{where}.posture.{name}.safety_angle_deg")
        if not (90.0 <= b.value <= 180.0 and 0.0 <= sa.value <= 90.0):
            raise InputError(f"{where}.posture.{name}", [b.value, sa.value],
                             "backrest 90..180 deg, safety angle 0..90 deg",
                             f"{where}.posture.{name} is out of range")
        out[name] = PostureSpec(Limit(math.radians(b.value), b.assumed, b.basis),
                                Limit(math.radians(sa.value), sa.assumed, sa.basis))
    return MappingProxyType(out)


def drive_value(device: Device, joint: str, key: str) -> Limit | None:
    """An ESCM drive figure of the file (``lead_mm``, ``belt_ratio``, ...) with its
    provenance, in the file's units; None when the device does not give it."""
    raw = device.actuators.get(joint, {}).get(key) if device.actuator_kind == "escm" else None
    return None if raw is None else Limit.parse(raw, f"{device.id}.actuators.{joint}.{key}")


@dataclass(frozen=True)
class Device:
    """One device preset. Lengths in metres, angles in radians."""

    def __repr__(self) -> str:  # its id says which: a Leg's repr stays readable in reports
        return f"Device(id={self.id!r})"

    def _repr_pretty_(self, p, cycle) -> None:  # hypothesis' and IPython's printers
        p.text(repr(self))

    id: str
    name: str
    source: str
    thigh_range_m: tuple[float, float]
    shank_range_m: tuple[float, float]
    joints: Mapping[str, JointSpec]
    actuator_kind: str
    actuators: Mapping[str, Any]
    links: Mapping[str, Limit]
    lengths_assumed: bool = False
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    postures: Mapping[str, PostureSpec] = field(default_factory=lambda: _postures(None, "device"),
                                                compare=False)

    def __hash__(self) -> int:
        # by id and content, consistent with the generated __eq__ (the compared fields):
        # a leg holds its device, so caches keyed on a leg see a device file's new values
        return hash(_canonical(tuple(getattr(self, f.name) for f in fields(self) if f.compare)))

    @property
    def ros2(self) -> Mapping[str, Any] | None:
        """The file's ``ros2`` block (None when it has none)."""
        return self.raw.get("ros2")

    def joint(self, name: str) -> JointSpec:
        return self.joints[name]


def _canonical(obj: Any) -> Any:
    """A hashable form of a value made of mappings, sequences and hashable leaves."""
    if isinstance(obj, Mapping):
        return tuple(sorted((k, _canonical(v)) for k, v in obj.items()))
    if isinstance(obj, (list, tuple)):
        return tuple(_canonical(v) for v in obj)
    return obj


def _frozen(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return MappingProxyType({k: _frozen(v) for k, v in obj.items()})
    if isinstance(obj, list):
        return tuple(_frozen(v) for v in obj)
    return obj


def _range_m(raw: Mapping[str, Any], key: str, where: str) -> tuple[float, float]:
    r = raw.get(key)
    if not isinstance(r, Mapping) or "min" not in r or "max" not in r:
        raise InputError(f"{where}.{key}", r, "{min, max} in mm", f"{where}.{key} is missing")
    lo = Limit.parse(r["min"], f"{where}.{key}.min").value
    hi = Limit.parse(r["max"], f"{where}.{key}.max").value
    if not 0 < lo < hi:
        raise InputError(f"{where}.{key}", [lo, hi], "0 < min < max", f"{where}.{key} is not a range")
    return lo * 1e-3, hi * 1e-3


def parse_device(raw: Mapping[str, Any], where: str = "device") -> Device:
    """Build a :class:`Device` from the JSON shape of ``robot/data/devices/*.json``."""
    dev_id = raw.get("id")
    if not isinstance(dev_id, str) or not dev_id:
        raise InputError(f"{where}.id", dev_id, "a non-empty string", "a device needs an id")
    joints = {}
    for name in JOINTS:
        j = raw.get("joints", {}).get(name)
        jw = f"{where}.joints.{name}"
        if not isinstance(j, Mapping):
            raise InputError(jw, j, "an object", f"{jw} is missing")
        lo = Limit.parse(j.get("min_deg"), f"{jw}.min_deg").value
        hi = Limit.parse(j.get("max_deg"), f"{jw}.max_deg").value
        if not lo < hi:
            raise InputError(jw, [lo, hi], "min_deg < max_deg", f"{jw} is not a range")
        speed = Limit.parse(j.get("max_speed_dps"), f"{jw}.max_speed_dps")
        accel = Limit.parse(j.get("max_accel_dps2"), f"{jw}.max_accel_dps2")
        joints[name] = JointSpec(
            name=name,
            min_deg=lo,
            max_deg=hi,
            max_torque_nm=Limit.parse(j.get("max_torque_nm"), f"{jw}.max_torque_nm"),
            max_speed_rad_s=Limit(math.radians(speed.value), speed.assumed, speed.basis),
            max_accel_rad_s2=Limit(math.radians(accel.value), accel.assumed, accel.basis),
        )
    actuators = raw.get("actuators", {"kind": "motor"})
    links = {k: Limit.parse(v, f"{where}.links.{k}") for k, v in raw.get("links", {}).items()}
    if raw.get("ros2") is not None:
        from .links.ros2.settings import parse_ros2_settings

        parse_ros2_settings(raw["ros2"], where=f"{where}.ros2")
    return Device(
        id=dev_id,
        name=str(raw.get("name", dev_id)),
        source=str(raw.get("source", "")),
        thigh_range_m=_range_m(raw, "thigh_mm", where),
        shank_range_m=_range_m(raw, "shank_mm", where),
        joints=MappingProxyType(joints),
        actuator_kind=str(actuators.get("kind", "motor")),
        actuators=_frozen(actuators),
        links=MappingProxyType(links),
        lengths_assumed=bool(raw.get("thigh_mm", {}).get("assumed", False)
                             or raw.get("shank_mm", {}).get("assumed", False)),
        raw=_frozen(dict(raw)),
        postures=_postures(raw.get("posture"), where),
    )


_DIR: contextvars.ContextVar[str | None] = contextvars.ContextVar("rehab_devices_dir", default=None)


def _user_key() -> str | None:
    return _DIR.get() or os.environ.get("REHAB_CONSOLE_DEVICES_DIR") or None


def _user_dir() -> Path | None:
    d = _user_key()
    return Path(d) if d else None


@contextmanager
def use_devices_dir(folder: Path | str | None) -> Iterator[None]:
    """Within this block (and the threads and tasks it starts, which copy the context),
    the user's device files are those in ``folder``: the console's middleware wraps every
    request of an app in its own folder, so two apps in one process never see each
    other's devices."""
    token = _DIR.set(str(folder) if folder is not None else None)
    try:
        yield
    finally:
        _DIR.reset(token)


@dataclass(frozen=True)
class SkippedDeviceFile:
    """A user device file the registry skipped: its ``file`` name, whether it could be
    ``read`` as JSON at all, the ``field`` of the device that is not valid (None when not
    known) and the whole ``text`` (English, as logged)."""

    file: str
    read: bool
    field: str | None
    text: str


def load_devices(extra_dir: Path | str | None = None,
                 problems: list[str] | None = None,
                 skipped: list[SkippedDeviceFile] | None = None) -> dict[str, Device]:
    """All presets plus the user's files (``*.json`` in ``extra_dir``), keyed by id.

    A user file with the id of a preset replaces that preset.  A user file that cannot be
    read or is not a valid device is skipped (logged, and described in ``problems`` and
    ``skipped`` when given): one bad file must not take every other device down.  A bad
    preset raises: it ships with the code.
    """
    devices: dict[str, Device] = {}
    for path in sorted(PRESET_DIR.glob("*.json")):
        with path.open(encoding="utf-8") as f:
            dev = parse_device(json.load(f), where=f"device file {path.name}")
        devices[dev.id] = dev
    user = Path(extra_dir) if extra_dir is not None else _user_dir()
    if user is None or not user.is_dir():
        return devices
    for path in sorted(user.glob("*.json")):
        read, where = False, f"device file {path.name}"
        try:
            with path.open(encoding="utf-8") as f:
                raw = json.load(f)
            read = True
            dev = parse_device(raw, where=where)
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, InputError, TypeError,
                ValueError, KeyError, AttributeError) as e:
            text = f"device file {path} skipped: {e}"
            log.warning(text)
            if problems is not None:
                problems.append(text)
            if skipped is not None:
                skipped.append(SkippedDeviceFile(
                    file=path.name, read=read,
                    field=e.field.removeprefix(where + ".") if isinstance(e, InputError) else None,
                    text=text))
            continue
        devices[dev.id] = dev
    return devices


_CACHE: dict[str | None, dict[str, Device]] = {}
_PROBLEMS: dict[str | None, list[SkippedDeviceFile]] = {}


def _devices() -> dict[str, Device]:
    key = _user_key()
    if key not in _CACHE:
        skipped: list[SkippedDeviceFile] = []
        _CACHE[key] = load_devices(skipped=skipped)
        _PROBLEMS[key] = skipped
    return _CACHE[key]


def device_file_problems() -> list[str]:
    """Why user device files were skipped at the last load (empty when none were)."""
    return [s.text for s in skipped_device_files()]


def skipped_device_files() -> list[SkippedDeviceFile]:
    """The user device files skipped at the last load (empty when none were)."""
    _devices()
    return list(_PROBLEMS.get(_user_key(), []))


def reload_devices() -> None:
    """Forget the cached device files (after a user adds or edits one)."""
    _CACHE.clear()
    _PROBLEMS.clear()


def list_devices() -> list[Device]:
    return list(_devices().values())


def get_device(device_id: str | None = None) -> Device:
    """The device with this id (the default preset when ``None``)."""
    devices = _devices()
    did = DEFAULT_DEVICE_ID if device_id is None else device_id
    try:
        return devices[did]
    except KeyError:
        raise UnknownDeviceError(str(did), sorted(devices)) from None
