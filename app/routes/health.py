from __future__ import annotations

from fastapi import APIRouter, Request, Response

from robot import list_devices
from robot.devices import skipped_device_files

from .. import __version__
from ..convert import device_to_rest
from ..deps import state_of
from ..responses import FastJSON
from ..schemas import DeviceOut, HealthOut, ViewerAccessOut
from ..security import VIEWER_COOKIE, viewer_cookie_value

router = APIRouter(prefix="/api", tags=["system"])


def _token(request: Request) -> str | None:
    return state_of(request).token


@router.get("/health", response_model=HealthOut)
def read_health(request: Request):
    """``token_required``: whether changes need ``Authorization: Bearer <token>`` (remote
    mode); the pages ask for the token once when it is.  ``warnings``: what the console
    works around (a user device file it skipped, and why), in English; ``warning_items``
    the same as codes with their params."""
    skipped = skipped_device_files()
    return FastJSON({"status": "ok", "version": __version__,
                     "token_required": _token(request) is not None,
                     "warnings": [s.text for s in skipped],
                     "warning_items": [_skipped_note(s) for s in skipped]})


def _skipped_note(s) -> dict:
    """A skipped device file as a note: ``device_file_unreadable`` (not JSON),
    ``device_file_invalid`` (with the device ``field`` at fault) or
    ``device_file_not_a_device`` (not a device, no one field to name)."""
    if not s.read:
        return {"code": "device_file_unreadable", "params": {"file": s.file}, "message": s.text}
    if not s.field:
        return {"code": "device_file_not_a_device", "params": {"file": s.file}, "message": s.text}
    return {"code": "device_file_invalid", "params": {"file": s.file, "field": s.field},
            "message": s.text}


@router.post("/viewer-access", response_model=ViewerAccessOut)
def create_viewer_access(request: Request):
    """Let this browser's 3D views open their websockets.

    Browsers cannot send ``Authorization`` on a websocket, so in remote mode the page calls
    this (with the header) and gets the viewer cookie: HttpOnly, SameSite=Strict, a
    session cookie, holding an HMAC derived from the token (not the token).  On a console
    without a token no cookie is needed and none is set."""
    token = _token(request)
    resp = FastJSON({"token_required": token is not None, "cookie_set": token is not None})
    if token is not None:
        resp.set_cookie(VIEWER_COOKIE, viewer_cookie_value(token), httponly=True, samesite="strict",
                        path="/", secure=request.url.scheme == "https")
    return resp


@router.delete("/viewer-access", status_code=204, response_class=Response)
def delete_viewer_access(request: Request):
    """Forget this browser's viewer cookie (the 3D views stop reconnecting)."""
    resp = Response(status_code=204)
    resp.delete_cookie(VIEWER_COOKIE, path="/", httponly=True, samesite="strict")
    return resp


@router.get("/devices", response_model=list[DeviceOut])
def read_devices():
    """Device presets with their adjustment ranges and limits (assumed values marked)."""
    return FastJSON([device_to_rest(d) for d in list_devices()])
