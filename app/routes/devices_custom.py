"""Custom device profiles: a preset with the user's own ESCM mechanism designs.

``POST /api/devices`` ``{id, name?, base="orthosis-2014", hip_escm?, knee_escm?, notes?,
overwrite=false}`` copies the device ``base``, puts the given hip/knee ESCM constants
into its ``actuators``, checks the result as every device file is checked (the device
parser, the mechanisms' own checks and "no dead point over the device's joint range"),
writes it as ``<id>.json`` into the custom-devices folder and reloads the device
registry, so ``POST /api/workspace``, ``/api/validate``, ``/api/playback`` and the
patients' records accept ``"device": "<id>"`` at once.  Answers 201 with the device,
its mechanism margins and warnings (a knee design outside the d2 / screw limits is
saved, and said so: the validator's ``actuator_stroke`` check will refuse trajectories
that need the missing stroke).

Refusals: 422 naming the field (malformed input, an ``id`` that is a preset's, a
``base`` that is unknown or has no ESCM actuators, a mechanism that cannot be built or
has a dead point); 409 when ``id`` is taken by a custom device and ``overwrite`` is not
true.  ``DELETE /api/devices/{id}`` removes a custom device (422 for a preset, 404 for
an unknown id, 409 while patient records use it unless ``?force=true``).
``GET /api/devices/custom`` lists the custom ones.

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
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, FastAPI, Query, Request
from fastapi import Path as PathParam
from pydantic import Field

from robot.devices import (
    DEFAULT_DEVICE_ID,
    PRESET_DIR,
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
from ..deps import state_of, store_of
from ..responses import FastJSON
from ..schemas import DeviceOut, In, NoteOut, Out
from ..state import app_state

__all__ = ["router", "install_custom_devices", "custom_devices_dir", "preset_ids"]

log = logging.getLogger("rehab_console.devices")
router = APIRouter(prefix="/api/devices", tags=["devices"])
_LOCK = threading.Lock()
ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"

DeviceId = Annotated[str, Field(min_length=1, max_length=64, pattern=ID_PATTERN,
                                description="letters, digits, '_', '.', '-'; not a preset's id")]


class HipEscmIn(In):
    """Hip ESCM constants (seed 000 Fig. 2b), mm and deg; as POST /api/mechanism/hip."""

    a1_mm: float = Field(gt=0, le=1000)
    b1_mm: float = Field(gt=0, le=1000)
    r1_mm: float = Field(gt=0, le=1000)
    beta1_deg: float = Field(ge=0, le=180, description="at least the B1D1-D1C1 angle (110 deg)")


class KneeEscmIn(In):
    """Knee ESCM constants (seed 000 Fig. 4b), mm and deg; the rest is the base's."""

    a2_mm: float = Field(gt=0, le=1000)
    b2_mm: float = Field(gt=0, le=1000)
    beta2_deg: float = Field(gt=0, lt=180)
    c2_mm: float | None = Field(None, gt=0, le=1000)
    thigh_mm: float | None = Field(None, gt=0, le=2000)
    screw_length_mm: float | None = Field(None, gt=0, le=2000)
    d2_min_mm: float | None = Field(None, ge=-1000, le=1000)
    d2_max_mm: float | None = Field(None, ge=-1000, le=1000)
    screw_min_mm: float | None = Field(None, ge=0, le=2000)
    screw_max_mm: float | None = Field(None, ge=0, le=2000)


class CustomDeviceIn(In):
    id: DeviceId
    name: str | None = Field(None, min_length=1, max_length=200)
    base: str = Field(DEFAULT_DEVICE_ID, min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$",
                      description="the device to copy (a preset or a custom device)")
    hip_escm: HipEscmIn | None = None
    knee_escm: KneeEscmIn | None = None
    notes: str | None = Field(None, max_length=2000)
    overwrite: bool = False


class HipReportOut(Out):
    """The hip ESCM over the device's hip range."""

    lever_min_mm: float = Field(description="shortest lever arm, mm")
    torque_min_nm_at_1000_n: float = Field(description="lowest joint torque for 1000 N along "
                                           "the screw, N m")
    screw_min_mm: float = Field(description="mm")
    screw_max_mm: float = Field(description="mm")
    range_deg: list[float] = Field(description="the hip range [min, max], deg")


class KneeReportOut(Out):
    """The knee ESCM over the device's knee range (seed 000 eq. 27-28)."""

    d2_range_mm: float = Field(description="the range of d2 travelled, mm")
    margins_mm: dict[str, float] = Field(description="each limit's margin (d2_min, d2_max, "
                                         "screw_min, screw_max, lever_min), mm; >= 0: met")
    metrics_mm: dict[str, float] = Field(description="the extremes met (d2_min, d2_max, "
                                         "screw_min, screw_max, ...), mm")
    limits_mm: dict[str, float] = Field(description="d2_min_mm, d2_max_mm, screw_min_mm, "
                                        "screw_max_mm: the stroke limits, mm")
    range_deg: list[float] = Field(description="the knee range [min, max], deg")


class MechanismReportOut(Out):
    """Margins of the device's ESCM over its joint ranges; empty without ESCM actuators."""

    hip: HipReportOut | None = None
    knee: KneeReportOut | None = None


class CustomDeviceOut(Out):
    device: DeviceOut
    custom: bool
    file: str
    created: bool
    mechanism: MechanismReportOut
    warnings: list[str] = Field(description="the warnings in English (for logs and curl users)")
    warning_items: list[NoteOut] = Field(default_factory=list, description=(
        "the warnings as codes (knee_stroke_short: limit, missed_mm, knee_min_deg, "
        "knee_max_deg): a page says them from its catalogue's note.<code>"))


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


def _folder(request: Request) -> Path:
    folder = state_of(request).custom_devices_dir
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


def _custom_files(folder: Path) -> dict[str, Path]:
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


def _plain(obj: Any) -> Any:
    """A device's frozen ``raw`` back to JSON-able dicts and lists."""
    if hasattr(obj, "items"):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def _conflict(field: str, value: Any, allowed: str, reason: str, code: str = "exists",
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


def _mechanism_report(device, raw: dict[str, Any]) -> tuple[dict[str, Any], list[dict]]:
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
    try:
        hip.require_drivable(hip_j.min_rad, hip_j.max_rad)
    except InputError as e:
        raise InputError("hip_escm", None,
                         f"a design with a positive lever over the device's hip range "
                         f"{hip_j.min_deg:g}..{hip_j.max_deg:g} deg", e.reason) from None
    obj, margins, metrics = evaluate_hip(hip, hip_min_rad=hip_j.min_rad, hip_max_rad=hip_j.max_rad)
    report["hip"] = {"lever_min_mm": obj * 1e3,
                     "torque_min_nm_at_1000_n": obj * 1e3,  # N m per kN = mm
                     "screw_min_mm": metrics["screw_min"] * 1e3,
                     "screw_max_mm": metrics["screw_max"] * 1e3,
                     "range_deg": [hip_j.min_deg, hip_j.max_deg]}
    knee, limits = _knee_mech(act["knee"])
    try:
        knee.require_drivable(knee_j.min_rad, knee_j.max_rad)
    except InputError as e:
        raise InputError("knee_escm", None,
                         f"a design with a positive lever over the device's knee range "
                         f"{knee_j.min_deg:g}..{knee_j.max_deg:g} deg", e.reason) from None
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


def _build(req: CustomDeviceIn) -> dict[str, Any]:
    try:
        base = get_device(req.base)
    except UnknownDeviceError as e:
        raise _retag(e, "base") from None
    raw = _plain(base.raw)
    raw["id"] = req.id
    raw["name"] = req.name or f"{req.id} (custom, based on {base.id})"
    raw["default"] = False
    raw["custom"] = True
    raw["base"] = base.id
    raw["source"] = (f"custom device saved from the mechanism studio, based on {base.id} "
                     f"({base.source})")
    raw["saved_at"] = datetime.now(UTC).isoformat(timespec="seconds")
    if req.notes:
        raw["notes"] = req.notes
    act = raw.setdefault("actuators", {"kind": "motor"})
    if (req.hip_escm or req.knee_escm) and act.get("kind") != "escm":
        raise InputError("base", req.base, "a device with ESCM lead-screw actuators "
                         f"(e.g. {DEFAULT_DEVICE_ID!r})",
                         f"device {req.base!r} has joint motors: an ESCM design needs an ESCM base")
    if req.hip_escm:
        act["hip"] = {**act.get("hip", {}), **req.hip_escm.model_dump(exclude_none=True)}
    if req.knee_escm:
        act["knee"] = {**act.get("knee", {}), **req.knee_escm.model_dump(exclude_none=True)}
    return raw


def _write(folder: Path, dev_id: str, raw: dict[str, Any], existing: Path | None) -> Path:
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
# routes
# --------------------------------------------------------------------------------------
@router.get("/custom")
def read_custom_devices(request: Request):
    """The custom devices (files in the custom-devices folder), with their ESCM designs."""
    folder = _folder(request)
    files = _custom_files(folder)
    out = []
    by_id = {d.id: d for d in list_devices()}
    for dev_id, path in files.items():
        dev = by_id.get(dev_id)
        if dev is None:
            continue
        raw = _plain(dev.raw)
        act = raw.get("actuators", {})
        out.append({"id": dev_id, "name": dev.name, "base": raw.get("base"),
                    "saved_at": raw.get("saved_at"), "file": path.name,
                    "hip_escm": act.get("hip") if act.get("kind") == "escm" else None,
                    "knee_escm": act.get("knee") if act.get("kind") == "escm" else None})
    return FastJSON(out)


@router.post("", status_code=201, response_model=CustomDeviceOut,
             responses={200: {"model": CustomDeviceOut, "description": "replaced (overwrite=true)"},
                        409: {"description": "the id is taken (send overwrite=true)"}})
def create_custom_device(req: CustomDeviceIn, request: Request):
    """Save a custom device profile (a copy of ``base`` with the given ESCM designs)."""
    folder = _folder(request)
    if req.id in preset_ids():
        raise InputError("id", req.id, "an id that is not a preset's ("
                         + ", ".join(sorted(preset_ids())) + ")",
                         f"{req.id!r} is a preset device: choose another id")
    raw = _build(req)
    try:
        device = parse_device(raw, where="device")
    except InputError as e:
        raise _retag(e, e.field) from None
    mechanism, warnings = _mechanism_report(device, raw)
    with _LOCK:
        files = _custom_files(folder)
        existing = files.get(req.id)
        if existing is None:
            # another device (a hand-written file) may use the id under another name
            if any(d.id == req.id for d in list_devices()):
                raise _conflict("id", req.id, "a free id, or overwrite=true",
                                f"a device {req.id!r} exists")
        elif not req.overwrite:
            raise _conflict("id", req.id, "a free id, or overwrite=true",
                            f"the custom device {req.id!r} exists")
        try:
            path = _write(folder, req.id, raw, existing)
        except OSError as e:
            raise Unavailable(f"cannot write the device file: {e.strerror}", field="id",
                              value=req.id, shape="items") from None
        reload_devices()
        saved = get_device(req.id)
    _audit_device(request, "device.create" if existing is None else "device.replace", req.id,
                  {"file": path.name, "base": req.base})
    return FastJSON({"device": saved.to_dict(), "custom": True, "file": path.name,
                     "created": existing is None, "mechanism": mechanism,
                     "warnings": [w["message"] for w in warnings], "warning_items": warnings},
                    status_code=201 if existing is None else 200)


@router.delete("/{device_id}", status_code=200,
               responses={404: {"description": "no such device"},
                          409: {"description": "patient records use it (send force=true)"}})
def delete_custom_device(
    request: Request,
    device_id: Annotated[str, PathParam(min_length=1, max_length=64, pattern=ID_PATTERN)],
    force: Annotated[bool, Query(description="delete even if patient records use it")] = False,
):
    """Delete a custom device (presets cannot be deleted)."""
    folder = _folder(request)
    if device_id in preset_ids():
        msg = f"{device_id!r} is a preset device and cannot be deleted"
        raise InvalidInput(f"{msg}; allowed: the id of a custom device", field="device_id",
                           value=device_id, allowed="the id of a custom device",
                           reason="not_one_of", params={"choices": sorted(_custom_files(folder))},
                           loc=["path", "device_id"], type="value_error")
    with _LOCK:
        path = _custom_files(folder).get(device_id)
        if path is None:
            raise NotFound(f"custom device {device_id!r} not found", field="device_id",
                           value=device_id, params={"what": "device", "id": device_id})
        users = _patients_using(request, device_id)
        if users and not force:
            raise _conflict("device_id", device_id, "a device no patient record uses, or force=true",
                            f"{len(users)} patient record(s) use {device_id!r} "
                            f"({', '.join(users[:5])}{'...' if len(users) > 5 else ''})",
                            code="in_use", what="device", id=device_id, patients=len(users),
                            codes=users[:5])
        try:
            path.unlink()
        except FileNotFoundError:
            pass
        reload_devices()
    _audit_device(request, "device.delete", device_id, {"patients_using": users, "force": force})
    return FastJSON({"deleted": device_id, "patients_using": users})


def _audit_device(request: Request, action: str, device_id: str, detail: dict) -> None:
    store = store_of(request)
    if store is not None:
        from ..audit import audit_event

        store.record_audit(audit_event(request), action, f"device/{device_id}", detail=detail)


def _patients_using(request: Request, device_id: str) -> list[str]:
    store = store_of(request)
    if store is None:
        return []
    try:
        return [p.code for p in store.list_patients() if p.device == device_id]
    except Exception:  # noqa: BLE001 - the store is optional here; never block a delete on it
        log.warning("could not list the patients using %s", device_id, exc_info=True)
        return []
