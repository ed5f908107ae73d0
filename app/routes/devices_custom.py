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

The folder, building, checking, saving and deleting are :mod:`app.services.devices`;
this module parses the requests, calls it, audits and answers.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Request
from fastapi import Path as PathParam
from pydantic import Field

from robot.devices import DEFAULT_DEVICE_ID

from ..convert import device_to_rest
from ..deps import state_of, store_of
from ..responses import FastJSON
from ..schemas import DeviceOut, In, NoteOut, Out
from ..services import devices

__all__ = ["router"]

router = APIRouter(prefix="/api/devices", tags=["devices"])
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


class CustomDeviceItemOut(Out):
    """A custom device (a file in the custom-devices folder) with its ESCM designs."""

    id: str
    name: str
    base: str | None = Field(description="the device it was copied from")
    saved_at: str | None = Field(description="ISO 8601")
    file: str
    #: open: the device file's ESCM block as written (numbers, or {value, assumed, basis}
    #: for an assumed constant; a hand-written file may hold more)
    hip_escm: dict[str, Any] | None = Field(description="the file's hip ESCM block (null: not "
                                            "an ESCM device)")
    knee_escm: dict[str, Any] | None = Field(description="the file's knee ESCM block")


class DeletedDeviceOut(Out):
    deleted: str = Field(description="the deleted device's id")
    patients_using: list[str] = Field(description="the codes of the patient records that use it")


@router.get("/custom", response_model=list[CustomDeviceItemOut])
def read_custom_devices(request: Request):
    """The custom devices (files in the custom-devices folder), with their ESCM designs."""
    return FastJSON(devices.list_custom_devices(devices.folder_of(state_of(request))))


@router.post("", status_code=201, response_model=CustomDeviceOut,
             responses={200: {"model": CustomDeviceOut, "description": "replaced (overwrite=true)"},
                        409: {"description": "the id is taken (send overwrite=true)"}})
def create_custom_device(req: CustomDeviceIn, request: Request):
    """Save a custom device profile (a copy of ``base`` with the given ESCM designs)."""
    folder = devices.folder_of(state_of(request))
    devices.refuse_preset_id(req.id)  # before the base is read, as the id is the first field
    raw = devices.build_device(
        req.base, req.id, name=req.name, notes=req.notes,
        hip_escm=req.hip_escm.model_dump(exclude_none=True) if req.hip_escm else None,
        knee_escm=req.knee_escm.model_dump(exclude_none=True) if req.knee_escm else None)
    saved = devices.save_device(folder, raw, overwrite=req.overwrite)
    _audit_device(request, "device.create" if saved.created else "device.replace", req.id,
                  {"file": saved.file.name, "base": req.base})
    return FastJSON({"device": device_to_rest(saved.device), "custom": True, "file": saved.file.name,
                     "created": saved.created, "mechanism": saved.mechanism,
                     "warnings": [w["message"] for w in saved.warnings],
                     "warning_items": saved.warnings},
                    status_code=201 if saved.created else 200)


@router.delete("/{device_id}", status_code=200, response_model=DeletedDeviceOut,
               responses={404: {"description": "no such device"},
                          409: {"description": "patient records use it (send force=true)"}})
def delete_custom_device(
    request: Request,
    device_id: Annotated[str, PathParam(min_length=1, max_length=64, pattern=ID_PATTERN)],
    force: Annotated[bool, Query(description="delete even if patient records use it")] = False,
):
    """Delete a custom device (presets cannot be deleted)."""
    store = store_of(request)
    users = devices.delete_device(devices.folder_of(state_of(request)), device_id, force=force,
                                  patients_using=lambda d: devices.patients_using(store, d))
    _audit_device(request, "device.delete", device_id, {"patients_using": users, "force": force})
    return FastJSON({"deleted": device_id, "patients_using": users})


def _audit_device(request: Request, action: str, device_id: str, detail: dict) -> None:
    store = store_of(request)
    if store is not None:
        from ..audit import audit_event

        store.record_audit(audit_event(request), action, f"device/{device_id}", detail=detail)
