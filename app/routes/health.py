from __future__ import annotations

from fastapi import APIRouter, Request, Response

from robot import list_devices
from robot.devices import device_file_problems

from .. import __version__
from ..responses import FastJSON
from ..schemas import DeviceOut, HealthOut, ViewerAccessOut
from ..security import VIEWER_COOKIE, viewer_cookie_value

router = APIRouter(prefix="/api", tags=["system"])


def _token(request: Request) -> str | None:
    return getattr(request.app.state, "token", None)


@router.get("/health", response_model=HealthOut)
def read_health(request: Request):
    """``token_required``: whether changes need ``Authorization: Bearer <token>`` (remote
    mode); the pages ask for the token once when it is.  ``warnings``: what the console
    works around (a user device file it skipped, and why)."""
    return FastJSON({"status": "ok", "version": __version__,
                     "token_required": _token(request) is not None,
                     "warnings": device_file_problems()})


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
    return FastJSON([d.to_dict() for d in list_devices()])
