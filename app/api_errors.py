"""One error family for every refusal the REST API gives (issue 12 item 6).

Routes and services raise an :class:`ApiError` (or one of its kinds); one handler
(:func:`install_api_error_handler`) renders it.  Every error answer has:

- ``detail``: what it always had (kept for the clients that read it): a list of items
  for a 422 or a state conflict, a sentence for a 404/401/403/503, a refusal object
  ``{message, ...}`` for a play or a run that is refused;
- ``errors``: a list of :data:`ErrorItem` s, the same shape on every answer::

      {"field": "trajectory.radius_mm", "value": 5000, "allowed": "... <= 2000",
       "reason": "out_of_range", "params": {"min": 0, "max": 2000, "min_exclusive": true},
       "msg": "trajectory.radius_mm: ..."}

``reason`` is a machine code (``out_of_range``, ``not_a_number``, ``too_long``,
``not_found``, ``stale``, ``failed_checks`` ...) and ``params`` its numbers and names, so
a page writes the sentence in its own language from the catalogue (``err.<reason>``) and
never has to read ``msg``.
"""

from __future__ import annotations

import math
import re
from typing import Any

from fastapi import FastAPI, Request
from pydantic import BaseModel, Field

from .responses import FastJSON

__all__ = ["ApiError", "NotFound", "Conflict", "Refused", "Unavailable", "InvalidInput",
           "Unauthorized", "Forbidden", "BadGateway", "error_item", "reason_of_allowed",
           "render", "install_api_error_handler", "ErrorItemOut", "REASONS"]

#: every reason code the server gives, with what it means (the pages' catalogue has an
#: ``err.<reason>`` sentence for each; tests check both languages have them all)
REASONS: dict[str, str] = {
    "out_of_range": "a number outside [min, max] (min_exclusive/max_exclusive say if the "
                    "end itself is allowed; unit and device when known)",
    "device_limit": "a patient's limit looser than the device's own (max, unit, device)",
    "must_be_below": "a value that must be below another field (other, limit, unit)",
    "must_be_above": "a value that must be above another field (other, limit, unit)",
    "not_a_number": "not a (finite) number",
    "not_an_integer": "not a whole number",
    "not_a_boolean": "not true or false",
    "not_a_string": "not a string",
    "not_a_list": "not a list",
    "not_an_object": "not a JSON object",
    "too_long": "a string longer than max_length characters",
    "too_short": "a string shorter than min_length characters",
    "too_many_items": "a list longer than max_length items",
    "too_few_items": "a list shorter than min_length items",
    "pattern": "a string holding characters that are not allowed (pattern)",
    "not_one_of": "a value that is none of choices",
    "required": "a required field is missing",
    "unknown_field": "a field the schema does not have",
    "malformed_json": "a body that cannot be read as JSON",
    "duplicate_key": "a key given twice in one JSON object",
    "bad_unicode": "a string holding a lone UTF-16 surrogate escape",
    "too_large": "a body over max_bytes",
    "not_found": "no such resource (what, id)",
    "conflict": "the resource is in a state that does not allow this",
    "exists": "the resource exists already",
    "in_use": "the resource is in use (what, id, patients: how many records, codes: the "
              "first five patient codes)",
    "stale": "the plan must be validated again (the patient's profile changed)",
    "failed_checks": "the motion fails checks (failed)",
    "speed_refused": "the playing motion fails checks at the speed asked (speed, failed); "
                     "the speed in force is kept",
    "state": "not allowed in the player's current state (state)",
    "away_from_start": "a run refused: the device is away from the exercise's start and no "
                       "valid move there was found (measured_deg, failed when a check failed)",
    "playback_active": "a run refused: a playback moves the leg (playback, state): stop it first",
    "device_refused": "a run refused by the device itself (joint, value, limit, unit when "
                      "it names one)",
    "not_taken": "the player cannot take this change within the limits",
    "device_not_ready": "the device (its link) did not answer or is not ready (link, "
                        "device_state when it answered)",
    "unavailable": "a service (database, 3D viewer) is unavailable; try again",
    "unauthorized": "not signed in, or a wrong access token",
    "forbidden": "signed in, but not allowed",
    "cross_site": "refused: a change sent from another site's page, or another host name",
    "locked": "too many wrong passwords: locked for a while",
    "bad_gateway": "the 3D viewer did not answer",
    "invalid": "anything else (msg says what)",
}


class ErrorItemOut(BaseModel):
    """One error item: the field, the value, what is allowed, and why (a code)."""

    field: str = Field(description="the field, dotted (leg.thigh_mm, waypoints_mm[3]); the "
                                   "resource for a 404")
    value: Any = Field(None, description="the value received (shortened)")
    allowed: str | None = Field(None, description="what the field allows, in words")
    reason: str = Field(description="a machine code: " + ", ".join(REASONS))
    params: dict[str, Any] = Field(default_factory=dict,
                                   description="the reason's numbers and names (min, max, "
                                               "unit, choices, max_length, ...)")
    msg: str = Field(description="an English sentence (for logs and curl users)")


def error_item(field: str, msg: str, *, value: Any = None, allowed: str | None = None,
               reason: str = "invalid", params: dict | None = None, **extra: Any) -> dict:
    """One item of ``errors`` (and of a list ``detail``); ``extra`` keeps old keys such as
    ``loc`` and ``type``."""
    if reason not in REASONS:
        raise ValueError(f"unknown error reason {reason!r}")
    return {**extra, "field": field, "value": value, "allowed": allowed, "reason": reason,
            "params": dict(params or {}), "msg": msg}


class ApiError(Exception):
    """A refusal: ``status`` and one or more error items.

    ``shape`` keeps the ``detail`` each answer always had: ``"items"`` (the items),
    ``"text"`` (the first item's ``msg``), ``"refusal"`` (the ``refusal`` object).
    """

    status = 422
    shape = "items"
    default_reason = "invalid"

    def __init__(self, msg: str, *, field: str = "body", value: Any = None,
                 allowed: str | None = None, reason: str | None = None,
                 params: dict | None = None, items: list[dict] | None = None,
                 refusal: dict | None = None, status: int | None = None,
                 headers: dict | None = None, shape: str | None = None, **extra: Any):
        super().__init__(msg)
        if status is not None:
            self.status = status
        if shape is not None:
            self.shape = shape
        self.items = items if items is not None else [error_item(
            field, msg, value=value, allowed=allowed, reason=reason or self.default_reason,
            params=params, **extra)]
        self.refusal = refusal
        self.headers = headers

    @property
    def msg(self) -> str:
        return str(self.args[0])

    def body(self) -> dict:
        if self.shape == "text":
            detail: Any = self.msg
        elif self.shape == "refusal":
            detail = self.refusal if self.refusal is not None else {"message": self.msg}
        else:
            detail = self.items
        return {"detail": detail, "errors": self.items}

    def response(self) -> FastJSON:
        return render(self)


class InvalidInput(ApiError):
    """422: a field outside what is allowed."""


class NotFound(ApiError):
    """404: no such resource; ``detail`` is the sentence."""

    status, shape, default_reason = 404, "text", "not_found"


class Conflict(ApiError):
    """409: the resource's state does not allow it; ``detail`` is the list of items."""

    status, default_reason = 409, "conflict"


class Refused(ApiError):
    """409 (or another status): a play or a run that does not start; ``detail`` is the
    refusal object ``{message, failed?, checks?, violations?, stale?, ...}``."""

    status, shape, default_reason = 409, "refusal", "failed_checks"


class Unavailable(ApiError):
    """503: the database or the 3D viewer is unavailable; try again."""

    status, shape, default_reason = 503, "text", "unavailable"


class Unauthorized(ApiError):
    status, shape, default_reason = 401, "text", "unauthorized"


class Forbidden(ApiError):
    status, shape, default_reason = 403, "text", "forbidden"


class BadGateway(ApiError):
    status, shape, default_reason = 502, "text", "bad_gateway"


def render(err: ApiError) -> FastJSON:
    return FastJSON(err.body(), status_code=err.status, headers=err.headers)


def install_api_error_handler(app: FastAPI) -> None:
    """The one handler that renders every :class:`ApiError`."""

    @app.exception_handler(ApiError)
    async def _api_error(request: Request, exc: ApiError):
        return render(exc)


# -- a reason from an ``allowed`` text ----------------------------------------------------
# robot's InputError says what is allowed in words ("305..395 mm", "one of 'a', 'b'");
# this is the one place those words become a reason and its numbers.

_NUM = r"(-?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)"
_DEVICE_LIMIT = re.compile(r"<\s*[\w.\[\]]+\s*<=\s*" + _NUM + r"\s*([^\s(]*)\s*\(device '([^']+)'\)")
_RANGE = re.compile(_NUM + r"\s*\.\.\s*" + _NUM + r"\s*([^\s(;,]*)")
_BELOW = re.compile(r"^(below|above)\s+([\w.]+)\s*=\s*" + _NUM + r"\s*([^\s(;,]*)")
_CHOICES = re.compile(r"^one of (.+)$")


def _num(s: str) -> float | int:
    x = float(s)
    return int(x) if x.is_integer() and abs(x) < 2**53 else x


def reason_of_allowed(allowed: str | None) -> tuple[str, dict]:
    """``(reason, params)`` for an ``allowed`` text of robot or the app."""
    a = str(allowed or "")
    if m := _DEVICE_LIMIT.search(a):
        return "device_limit", {"max": _num(m[1]), "unit": m[2], "device": m[3]}
    if m := _BELOW.match(a):
        return f"must_be_{m[1]}", {"other": m[2], "limit": _num(m[3]), "unit": m[4]}
    if m := _RANGE.search(a):
        return "out_of_range", {"min": _num(m[1]), "max": _num(m[2]), "unit": m[3]}
    if m := _CHOICES.match(a):
        choices = re.findall(r"'([^']*)'", m[1])
        if choices:
            return "not_one_of", {"choices": choices}
    return "invalid", {}


# -- a reason for a pydantic error --------------------------------------------------------

_BY_TYPE = {
    "float_parsing": "not_a_number", "float_type": "not_a_number", "finite_number": "not_a_number",
    "int_parsing": "not_an_integer", "int_type": "not_an_integer",
    "int_from_float": "not_an_integer", "int_parsing_size": "not_an_integer",
    "bool_parsing": "not_a_boolean", "bool_type": "not_a_boolean",
    "string_type": "not_a_string", "string_pattern_mismatch": "pattern",
    "list_type": "not_a_list", "tuple_type": "not_a_list",
    "dict_type": "not_an_object", "model_type": "not_an_object",
    "model_attributes_type": "not_an_object",
    "missing": "required", "extra_forbidden": "unknown_field", "json_invalid": "malformed_json",
    "literal_error": "not_one_of", "enum": "not_one_of", "union_tag_invalid": "not_one_of",
    "union_tag_not_found": "required",
    "greater_than": "out_of_range", "greater_than_equal": "out_of_range",
    "less_than": "out_of_range", "less_than_equal": "out_of_range",
}


def _bounds(info: Any) -> dict:
    out: dict = {}
    for m in getattr(info, "metadata", ()) or ():
        for attr, key, excl in (("gt", "min", True), ("ge", "min", False), ("lt", "max", True),
                                ("le", "max", False)):
            v = getattr(m, attr, None)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                out[key] = v
                out[f"{key}_exclusive"] = excl
    return out


def _lengths(info: Any) -> dict:
    out: dict = {}
    for m in getattr(info, "metadata", ()) or ():
        for attr in ("min_length", "max_length"):
            v = getattr(m, attr, None)
            if v is not None:
                out[attr] = v
    return out


def pydantic_reason(etype: str, ctx: dict | None, info: Any, allowed: str | None,
                    value: Any = None) -> tuple[str, dict]:
    """``(reason, params)`` for one pydantic error (its ``type`` and ``ctx``, the field's
    FieldInfo and the ``allowed`` text)."""
    ctx = ctx or {}
    if etype in ("string_too_long", "string_too_short", "too_long", "too_short"):
        text = etype.startswith("string")
        reason = ("too_long" if text else "too_many_items") if etype.endswith("long") else \
            ("too_short" if text else "too_few_items")
        params = _lengths(info)
        for k in ("max_length", "min_length"):
            if k in ctx:
                params[k] = ctx[k]
        return reason, params
    if etype == "value_error" or etype not in _BY_TYPE:
        if isinstance(value, float) and not math.isfinite(value):
            return "not_a_number", {}
        return reason_of_allowed(allowed)
    reason = _BY_TYPE[etype]
    params: dict = {}
    if reason == "out_of_range":
        params = _bounds(info)
        for attr, key, excl in (("gt", "min", True), ("ge", "min", False), ("lt", "max", True),
                                ("le", "max", False)):
            if isinstance(ctx.get(attr), (int, float)):
                params[key], params[f"{key}_exclusive"] = ctx[attr], excl
    elif reason == "pattern":
        params = {"pattern": ctx.get("pattern")} | _lengths(info)
    elif reason == "not_one_of":
        params = {"choices": re.findall(r"'([^']*)'", str(allowed or ""))}
    return reason, params
