"""Custom device profiles: their folder, building and checking a device file, saving,
listing and deleting (what :mod:`app.routes.devices_custom` calls).

The folder is ``settings.devices_dir`` when set, else ``settings.data_dir / "devices"``
(created by the first save).  :func:`install_custom_devices` (called by ``create_app``)
adds a middleware that makes it the registry's folder for every request of this app
(:func:`robot.devices.use_devices_dir`, a context variable: several apps in one process
each see their own devices).
"""

from __future__ import annotations

import json
import logging
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from fastapi import FastAPI

from robot.devices import (
    DEFAULT_DEVICE_ID,
    PRESET_DIR,
    Device,
    get_device,
    list_devices,
    load_devices,
    parse_device,
    reload_devices,
    use_devices_dir,
)
from robot.errors import InputError, UnknownDeviceError
from robot.escm import HipESCM, KneeESCM, KneeLimits

from ..api_errors import Conflict, InvalidInput, NotFound, Unavailable
from ..convert_escm import hip_from_mm_deg, knee_from_mm_deg
from ..state import AppState, app_state

__all__ = ["custom_devices_dir", "install_custom_devices", "folder_of", "preset_ids",
           "custom_files", "refuse_preset_id", "build_device", "save_device", "list_custom_devices",
           "delete_device", "patients_using", "Saved"]

log = logging.getLogger("rehab_console.devices")
_LOCK = threading.Lock()


# --------------------------------------------------------------------------------------
# the folder and the registry
# --------------------------------------------------------------------------------------
def custom_devices_dir(settings: Any) -> Path:
    """``settings.devices_dir`` if set, else ``settings.data_dir / "devices"``."""
    d = getattr(settings, "devices_dir", None)
    return Path(d) if d is not None else Path(settings.data_dir) / "devices"


def install_custom_devices(app: FastAPI, settings: Any) -> Path:
    """Make the custom-devices folder this app's device folder (created by the first save).

    Call once from ``create_app`` (before any request).  Adds the middleware that wraps
    every request (and websocket) of the app in :func:`robot.devices.use_devices_dir`.
    A malformed file already in the folder is skipped by the registry and reported by
    ``GET /api/health``; it is logged here at start.
    """
    folder = custom_devices_dir(settings)
    app_state(app).custom_devices_dir = folder
    app.add_middleware(DevicesDirMiddleware, folder=folder)
    problems: list[str] = []
    load_devices(folder, problems)
    for text in problems:
        log.error("%s", text)
    return folder


class DevicesDirMiddleware:
    """Every request of this app sees the device files of its own folder."""

    def __init__(self, app, folder: Path):
        self.app = app
        self.folder = folder

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        with use_devices_dir(self.folder):
            return await self.app(scope, receive, send)


def folder_of(state: AppState) -> Path:
    """The custom-devices folder of the app whose state this is."""
    folder = state.custom_devices_dir
    if folder is None:
        raise RuntimeError("install_custom_devices was not called for this app")
    return folder


def preset_ids() -> set[str]:
    ids = set()
    for path in PRESET_DIR.glob("*.json"):
        try:
            ids.add(json.loads(path.read_text(encoding="utf-8"))["id"])
        except (OSError, ValueError, KeyError, TypeError):  # pragma: no cover - shipped files
            continue
    return ids


def custom_files(folder: Path) -> dict[str, Path]:
    """id -> file of every readable custom device file in the folder."""
    out: dict[str, Path] = {}
    if not folder.is_dir():
        return out
    for path in sorted(folder.glob("*.json")):
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(raw, dict) and isinstance(raw.get("id"), str):
            out[raw["id"]] = path
    return out


def plain(obj: Any) -> Any:
    """A device's frozen ``raw`` back to JSON-able dicts and lists."""
    if hasattr(obj, "items"):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    return obj


def conflict(field: str, value: Any, allowed: str, reason: str, code: str = "exists",
              **params: Any) -> Conflict:
    return Conflict(f"{reason}; allowed: {allowed}", field=field, value=value, allowed=allowed,
                    reason=code, params=params, loc=["body", *field.split(".")], type="conflict")


def _retag(e: InputError, field: str, value: Any = None) -> InputError:
    return InputError(field, e.value if value is None else value, e.allowed, e.reason)


# --------------------------------------------------------------------------------------
# building and checking a device
# --------------------------------------------------------------------------------------
def _hip_mech(spec: dict[str, Any]) -> HipESCM:
    try:
        return hip_from_mm_deg(a1_mm=spec["a1_mm"], b1_mm=spec["b1_mm"], r1_mm=spec["r1_mm"],
                               beta1_deg=spec["beta1_deg"],
                               bdc_angle_deg=float(spec.get("bdc_angle_deg", 110.0)))
    except InputError as e:
        raise _retag(e, "hip_escm." + e.field) from None


def _knee_mech(spec: dict[str, Any]) -> tuple[KneeESCM, KneeLimits]:
    kw = {k: spec[k] for k in ("c2_mm", "thigh_mm", "screw_length_mm") if k in spec}
    try:
        mech = knee_from_mm_deg(a2_mm=spec["a2_mm"], b2_mm=spec["b2_mm"],
                                beta2_deg=spec["beta2_deg"], **kw)
    except InputError as e:
        raise _retag(e, "knee_escm." + e.field) from None
    lim = {k: float(spec[f"{k}_mm"]) for k in ("d2_min", "d2_max", "screw_min", "screw_max")
           if f"{k}_mm" in spec}
    dflt = KneeLimits().to_mm()
    for lo, hi in (("d2_min", "d2_max"), ("screw_min", "screw_max")):
        a, b = lim.get(lo, dflt[f"{lo}_mm"]), lim.get(hi, dflt[f"{hi}_mm"])
        if not a < b:
            raise InputError(f"knee_escm.{lo}_mm", a, f"< knee_escm.{hi}_mm = {b:g} mm",
                             f"knee_escm.{lo}_mm = {a:g} mm must be below {hi}_mm = {b:g} mm")
    limits = KneeLimits(**{f"{k}_m": v * 1e-3 for k, v in lim.items()})
    return mech, limits


def _require_drivable(mech: HipESCM | KneeESCM, joint: Any, name: str) -> None:
    """422 on ``<name>_escm`` when the design has a dead point over the device's range."""
    try:
        mech.require_drivable(joint.min_rad, joint.max_rad)
    except InputError as e:
        raise InputError(f"{name}_escm", None,
                         f"a design with a positive lever over the device's {name} range "
                         f"{joint.min_deg:g}..{joint.max_deg:g} deg", e.reason) from None


def mechanism_report(device, raw: dict[str, Any]) -> tuple[dict[str, Any], list[dict]]:
    """Margins of the device's ESCM over its joint ranges, and its warnings as notes
    (``{code, params, message}``); raises 422 for a dead point."""
    from robot.design.escm import evaluate_hip, evaluate_knee

    act = raw.get("actuators", {})
    if act.get("kind") != "escm":
        return {}, []
    report: dict[str, Any] = {}
    warnings: list[dict] = []
    hip_j, knee_j = device.joint("hip"), device.joint("knee")
    hip = _hip_mech(act["hip"])
    _require_drivable(hip, hip_j, "hip")
    obj, margins, metrics = evaluate_hip(hip, hip_min_rad=hip_j.min_rad, hip_max_rad=hip_j.max_rad)
    report["hip"] = {"lever_min_mm": obj * 1e3,
                     "torque_min_nm_at_1000_n": obj * 1e3,  # N m per kN = mm
                     "screw_min_mm": metrics["screw_min"] * 1e3,
                     "screw_max_mm": metrics["screw_max"] * 1e3,
                     "range_deg": [hip_j.min_deg, hip_j.max_deg]}
    knee, limits = _knee_mech(act["knee"])
    _require_drivable(knee, knee_j, "knee")
    krange, kmargins, kmetrics = evaluate_knee(knee, knee_min_rad=knee_j.min_rad,
                                               knee_max_rad=knee_j.max_rad, limits=limits)
    report["knee"] = {"d2_range_mm": krange * 1e3,
                      "margins_mm": {k: v * 1e3 for k, v in kmargins.items()},
                      "metrics_mm": {k: v * 1e3 for k, v in kmetrics.items()},
                      "limits_mm": limits.to_mm(),
                      "range_deg": [knee_j.min_deg, knee_j.max_deg]}
    for k, v in kmargins.items():
        if k != "lever_min" and v < -1e-9:  # the validator's actuator tolerance (1 nm)
            text = (f"knee {k.replace('_', ' ')} limit missed by {-v * 1e3:.2f} mm over "
                    f"the device's knee range {knee_j.min_deg:g}..{knee_j.max_deg:g} deg: "
                    "trajectories that need that stroke will fail actuator_stroke")
            warnings.append({"code": "knee_stroke_short", "message": text,
                             "params": {"limit": k, "missed_mm": -v * 1e3,
                                        "knee_min_deg": knee_j.min_deg,
                                        "knee_max_deg": knee_j.max_deg}})
    return report, warnings


def build_device(base_id: str, dev_id: str, *, name: str | None = None, notes: str | None = None,
                 hip_escm: dict[str, Any] | None = None,
                 knee_escm: dict[str, Any] | None = None) -> dict[str, Any]:
    """The device file of a copy of ``base_id`` saved as ``dev_id``, with the given hip and
    knee ESCM constants (REST units, as the request gives them) over the base's."""
    try:
        base = get_device(base_id)
    except UnknownDeviceError as e:
        raise _retag(e, "base") from None
    raw = plain(base.raw)
    raw["id"] = dev_id
    raw["name"] = name or f"{dev_id} (custom, based on {base.id})"
    raw["default"] = False
    raw["custom"] = True
    raw["base"] = base.id
    raw["source"] = (f"custom device saved from the mechanism studio, based on {base.id} "
                     f"({base.source})")
    raw["saved_at"] = datetime.now(UTC).isoformat(timespec="seconds")
    if notes:
        raw["notes"] = notes
    act = raw.setdefault("actuators", {"kind": "motor"})
    if (hip_escm or knee_escm) and act.get("kind") != "escm":
        raise InputError("base", base_id, "a device with ESCM lead-screw actuators "
                         f"(e.g. {DEFAULT_DEVICE_ID!r})",
                         f"device {base_id!r} has joint motors: an ESCM design needs an ESCM base")
    if hip_escm:
        act["hip"] = {**act.get("hip", {}), **hip_escm}
    if knee_escm:
        act["knee"] = {**act.get("knee", {}), **knee_escm}
    return raw


def write_device_file(folder: Path, dev_id: str, raw: dict[str, Any], existing: Path | None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    target = existing or folder / f"{dev_id}.json"
    tmp = target.with_name(f".{target.name}.tmp")
    text = json.dumps(raw, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    with tmp.open("w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, target)
    return target


# --------------------------------------------------------------------------------------
# saving, listing and deleting
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Saved:
    """A device saved: the device as the registry now reads it, its file, whether it is new
    (not a replacement), its mechanism margins and its warnings (notes)."""

    device: Device
    file: Path
    created: bool
    mechanism: dict[str, Any]
    warnings: list[dict]


def refuse_preset_id(dev_id: str) -> None:
    """422 (InputError on ``id``) when ``dev_id`` is a preset's: a custom device never
    shadows one."""
    presets = preset_ids()
    if dev_id in presets:
        raise InputError("id", dev_id, "an id that is not a preset's (" + ", ".join(sorted(presets)) + ")",
                         f"{dev_id!r} is a preset device: choose another id")


def save_device(folder: Path, raw: dict[str, Any], *, overwrite: bool) -> Saved:
    """Check the device file ``raw`` as every device file is checked (the parser, the
    mechanisms' own checks, no dead point over the device's joint range), write it into
    ``folder`` and reload the registry.  422 (InputError) for a preset's id or a device that
    does not check; 409 when the id is taken and ``overwrite`` is false; 503 when the file
    cannot be written."""
    dev_id = raw["id"]
    refuse_preset_id(dev_id)
    try:
        device = parse_device(raw, where="device")
    except InputError as e:
        raise _retag(e, e.field) from None
    mechanism, warnings = mechanism_report(device, raw)
    with _LOCK:
        existing = custom_files(folder).get(dev_id)
        if existing is None:
            # another device (a hand-written file) may use the id under another name
            if any(d.id == dev_id for d in list_devices()):
                raise conflict("id", dev_id, "a free id, or overwrite=true", f"a device {dev_id!r} exists")
        elif not overwrite:
            raise conflict("id", dev_id, "a free id, or overwrite=true",
                           f"the custom device {dev_id!r} exists")
        try:
            path = write_device_file(folder, dev_id, raw, existing)
        except OSError as e:
            raise Unavailable(f"cannot write the device file: {e.strerror}", field="id",
                              value=dev_id, shape="items") from None
        reload_devices()
        saved = get_device(dev_id)
    return Saved(saved, path, existing is None, mechanism, warnings)


def list_custom_devices(folder: Path) -> list[dict[str, Any]]:
    """The custom devices (files in ``folder`` the registry reads), with their ESCM designs."""
    out = []
    by_id = {d.id: d for d in list_devices()}
    for dev_id, path in custom_files(folder).items():
        dev = by_id.get(dev_id)
        if dev is None:
            continue
        raw = plain(dev.raw)
        act = raw.get("actuators", {})
        escm = act.get("kind") == "escm"
        out.append({"id": dev_id, "name": dev.name, "base": raw.get("base"),
                    "saved_at": raw.get("saved_at"), "file": path.name,
                    "hip_escm": act.get("hip") if escm else None,
                    "knee_escm": act.get("knee") if escm else None})
    return out


def delete_device(folder: Path, device_id: str, *, force: bool,
                  patients_using: Callable[[str], list[str]]) -> list[str]:
    """Delete the custom device ``device_id`` and reload the registry; the codes of the
    patient records that use it.  422 for a preset, 404 for an unknown id, 409 while
    patient records use it unless ``force``."""
    if device_id in preset_ids():
        msg = f"{device_id!r} is a preset device and cannot be deleted"
        raise InvalidInput(f"{msg}; allowed: the id of a custom device", field="device_id",
                           value=device_id, allowed="the id of a custom device",
                           reason="not_one_of", params={"choices": sorted(custom_files(folder))},
                           loc=["path", "device_id"], type="value_error")
    with _LOCK:
        path = custom_files(folder).get(device_id)
        if path is None:
            raise NotFound(f"custom device {device_id!r} not found", field="device_id",
                           value=device_id, params={"what": "device", "id": device_id})
        users = patients_using(device_id)
        if users and not force:
            raise conflict("device_id", device_id, "a device no patient record uses, or force=true",
                           f"{len(users)} patient record(s) use {device_id!r} "
                           f"({', '.join(users[:5])}{'...' if len(users) > 5 else ''})",
                           code="in_use", what="device", id=device_id, patients=len(users),
                           codes=users[:5])
        try:
            path.unlink()
        except FileNotFoundError:
            pass
        reload_devices()
    return users


def patients_using(store: Any, device_id: str) -> list[str]:
    """The codes of the patients whose records use ``device_id`` (none without a store)."""
    if store is None:
        return []
    try:
        return [p.code for p in store.list_patients() if p.device == device_id]
    except Exception:  # noqa: BLE001 - the store is optional here; never block a delete on it
        log.warning("could not list the patients using %s", device_id, exc_info=True)
        return []
