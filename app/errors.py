"""Every refusal becomes a 422 whose ``detail`` names the field, the value and the range.

``detail`` is a list (FastAPI's shape, so generic clients keep working); each item has
``loc`` and ``msg`` as FastAPI gives them plus ``field`` (dotted), ``value`` and
``allowed``.  Errors raised by `robot` (:class:`robot.InputError`) take the same shape.
"""

from __future__ import annotations

import logging
import math
import types
import typing
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, Field
from pydantic.fields import FieldInfo
from starlette.exceptions import HTTPException as StarletteHTTPException

from robot.errors import InputError, format_value

from .api_errors import ApiError, ErrorItemOut, install_api_error_handler, pydantic_reason, reason_of_allowed
from .responses import FastJSON
from .security import is_private
from .state import app_state

__all__ = ["install_error_handlers", "input_error_response", "allowed_for",
           "document_error_responses", "FieldErrorOut", "FieldErrorsOut", "ValidationErrorItemOut",
           "ValidationErrorOut", "PlaybackRefusedOut", "STATE_CONFLICT", "PLAYBACK_REFUSED",
           "BODY_PARSE_ERROR"]

log = logging.getLogger("rehab_console")


def _json_safe(value: Any, depth: int = 0) -> Any:
    """A value as it can be echoed back (NaN -> "NaN"; long things shortened)."""
    if isinstance(value, float) and not math.isfinite(value):
        return format_value(value)
    if isinstance(value, (str, bytes)):
        s = value.decode("utf-8", "replace") if isinstance(value, bytes) else value
        return s if len(s) <= 200 else s[:200] + "..."
    if isinstance(value, (list, tuple)):
        if depth > 2 or len(value) > 8:
            return f"<array of {len(value)}>"
        return [_json_safe(v, depth + 1) for v in value]
    if isinstance(value, dict):
        if depth > 1 or len(value) > 16:
            return f"<object with {len(value)} fields>"
        return {str(k): _json_safe(v, depth + 1) for k, v in value.items()}
    if isinstance(value, int) and not isinstance(value, bool) and not -2**53 <= value <= 2**53:
        return str(value)  # JSON numbers beyond 2^53 lose digits (and orjson refuses > 64 bits)
    if value is None or isinstance(value, (bool, int, float)):
        return value
    return str(value)


def _field_info(model: type[BaseModel] | None, loc: tuple) -> Any:
    """The FieldInfo describing the value at ``loc`` inside ``model``, or None."""
    return _resolve(model, loc)[1]


def _resolve(model: type[BaseModel] | None, loc: tuple) -> tuple[tuple, Any]:
    """``loc`` as the client wrote the field (the tags pydantic puts in the location of a
    discriminated union, like ``circle`` in ``trajectory.circle.radius_mm``, dropped),
    and the FieldInfo describing the value there (a list's item for ``[i]``), or None."""
    shown: list = []
    info = None
    ann: Any = model
    parts = list(loc)
    for i, part in enumerate(parts):
        current = _model_of(ann)
        if isinstance(part, int):
            shown.append(part)
            item = _list_item(ann)
            info = FieldInfo.from_annotation(item) if item is not None else None
            ann = info.annotation if info is not None else None
        elif current is not None and part in current.model_fields:
            shown.append(part)
            info = current.model_fields[part]
            ann = info.annotation
        elif (tagged := _union_member(ann, part)) is not None:
            ann = tagged  # the tag is not a field: leave it out
        else:
            return tuple(shown) + tuple(parts[i:]), None
    return tuple(shown), info


def _strip_optional(ann: Any) -> Any:
    if typing.get_origin(ann) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(ann) if a is not type(None)]
        if len(args) == 1:
            return _strip_optional(args[0])
    if typing.get_origin(ann) is typing.Annotated:
        return _strip_optional(typing.get_args(ann)[0])
    return ann


def _model_of(ann: Any) -> type[BaseModel] | None:
    ann = _strip_optional(ann)
    return ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None


def _list_item(ann: Any) -> Any:
    ann = _strip_optional(ann)
    if typing.get_origin(ann) in (list, tuple, set, frozenset):
        args = typing.get_args(ann)
        return args[0] if args else None
    return None


def _union_member(ann: Any, tag: Any) -> type[BaseModel] | None:
    """The model of the union ``ann`` whose ``Literal`` field holds ``tag``."""
    ann = _strip_optional(ann)
    if typing.get_origin(ann) not in (typing.Union, types.UnionType):
        return None
    for member in typing.get_args(ann):
        m = _model_of(member)
        if m is None:
            continue
        for f in m.model_fields.values():
            if typing.get_origin(f.annotation) is typing.Literal and tag in typing.get_args(f.annotation):
                return m
    return None


def _union_tags(ann: Any) -> list:
    """The ``Literal`` tags of the members of a discriminated union (``kind`` values)."""
    ann = _strip_optional(ann)
    tags: list = []
    if typing.get_origin(ann) in (typing.Union, types.UnionType):
        for member in typing.get_args(ann):
            m = _model_of(member)
            for f in (m.model_fields.values() if m is not None else ()):
                if typing.get_origin(f.annotation) is typing.Literal:
                    tags += list(typing.get_args(f.annotation))
                    break
    return tags


def _inner_model(annotation: Any) -> Any:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        m = _inner_model(arg)
        if m is not None:
            return m
    return None


def allowed_for(info: Any) -> str | None:
    """A plain statement of what a field allows, from its type and constraints."""
    if info is None:
        return None
    parts = []
    exact = None
    mins = [m.min_length for m in info.metadata if getattr(m, "min_length", None) is not None]
    maxs = [m.max_length for m in info.metadata if getattr(m, "max_length", None) is not None]
    if mins and maxs and mins[0] == maxs[0]:
        exact = mins[0]
        parts.append(f"exactly {exact} items")
    for m in info.metadata:
        for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            v = getattr(m, attr, None)
            if v is not None:
                parts.append(f"{sym} {v:g}" if isinstance(v, (int, float)) else f"{sym} {v}")
        for attr, what in (("min_length", "at least"), ("max_length", "at most")):
            v = getattr(m, attr, None)
            if v is not None and exact is None:
                unit = "characters" if _has(info.annotation, str) else "items"
                parts.append(f"{what} {v} {unit}")
        pat = getattr(m, "pattern", None)
        if pat:
            parts.append(f"matching {pat}")
    kind = _kind_of(info.annotation)
    if kind is not None:
        parts.insert(0, kind)
    return " and ".join(parts) if parts else None


def _kind_of(ann: Any) -> str | None:
    """What a field's type allows, in words (the first part of :func:`allowed_for`)."""
    lits = _literals(ann)
    if lits:
        return "one of " + ", ".join(repr(v) for v in lits)
    elif typing.get_origin(_strip_optional(ann)) is dict:
        return "a JSON object"
    elif typing.get_origin(ann) is list or any(typing.get_origin(a) is list
                                                for a in typing.get_args(ann)):
        return "a list"
    elif _has(ann, float):
        return "a finite number"
    elif _has(ann, bool):
        return "true or false"
    elif _has(ann, int):
        return "an integer"
    elif _has(ann, str):
        return "a string"
    return None


def _literals(ann: Any) -> list:
    if typing.get_origin(ann) is typing.Literal:
        return list(typing.get_args(ann))
    out: list = []
    for a in typing.get_args(ann):
        out += _literals(a)
    return out


def _has(ann: Any, t: type) -> bool:
    return ann is t or any(_has(a, t) for a in typing.get_args(ann))


def _dotted(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _validation_items(exc: RequestValidationError, body_model: type[BaseModel] | None) -> list:
    items = []
    for err in exc.errors():
        loc = tuple(err.get("loc", ()))
        etype = err.get("type", "")
        if etype == "json_invalid":
            pos = loc[1] if len(loc) > 1 else None
            ctx = (err.get("ctx") or {}).get("error", "malformed JSON")
            items.append({"loc": ["body"], "type": etype, "field": "body", "value": None,
                          "allowed": "a JSON object matching the schema in /docs",
                          "reason": "malformed_json",
                          "params": {"position": pos} if pos is not None else {},
                          "msg": f"body: malformed JSON ({ctx}"
                                 + (f" at character {pos})" if pos is not None else ")")})
            continue
        inner = loc[1:] if loc and loc[0] == "body" else loc
        # pydantic's tagged-union parts ('circle' in trajectory.circle.radius_mm) dropped
        shown, info = _resolve(body_model, inner) if body_model is not None else (inner, None)
        field = _dotted(shown) or "body"
        allowed = allowed_for(info)
        if etype in ("union_tag_invalid", "union_tag_not_found"):  # e.g. trajectory.kind
            ctx = err.get("ctx") or {}
            tag = str(ctx.get("discriminator", "kind")).strip("'\"")
            field = f"{field}.{tag}" if field != "body" else tag
            tags = ctx.get("expected_tags") or ", ".join(
                repr(t) for t in _union_tags(info.annotation if info is not None else None))
            allowed = f"one of {tags}" if tags else None
            if etype == "union_tag_invalid":
                err = {**err, "input": ctx.get("tag", err.get("input"))}
        if etype == "missing":
            allowed = allowed or "required"
        elif etype == "model_attributes_type" or (not inner and not etype.startswith("union_tag")):
            allowed = "a JSON object matching the schema in /docs"
        elif etype == "extra_forbidden":
            allowed = "only the fields listed in /docs"
        msg = err.get("msg", "invalid")
        value = err.get("input")
        text = f"{field}: {msg}"
        if etype != "missing":
            text += f" (got {_short(value)})"
        if allowed:
            text += f"; allowed: {allowed}"
        reason, params = pydantic_reason(etype, err.get("ctx"), info, allowed, value)
        items.append({
            "loc": list(loc),
            "msg": text,
            "type": etype,
            "field": field,
            "value": _json_safe(value) if etype != "missing" else None,
            "allowed": allowed,
            "reason": reason,
            "params": _json_safe(params),
        })
    return items


def _short(value: Any) -> str:
    v = _json_safe(value)
    s = str(v)
    return s if len(s) <= 60 else s[:60] + "..."


def input_error_response(err: InputError, prefix: str | None = None) -> FastJSON:
    e = err.prefixed(prefix) if prefix else err
    d = input_error_item(e)
    return FastJSON({"detail": [d], "errors": [d]}, status_code=422)


def input_error_item(e: InputError) -> dict:
    """The error item of a robot :class:`InputError` (its reason read from ``allowed``
    unless it names one)."""
    d = e.to_dict()
    d["value"] = _json_safe(d["value"])
    d["loc"] = ["body", *e.field.replace("[", ".[").split(".")]
    d["type"] = "value_error"
    code = getattr(e, "code", None)
    reason, params = (code, dict(getattr(e, "params", None) or {})) if code else \
        reason_of_allowed(e.allowed)
    if isinstance(e.value, float) and not math.isfinite(e.value) and not code:
        reason, params = "not_a_number", {}
    d["reason"], d["params"] = reason, _json_safe(params)
    return d


def _body_model(request: Request) -> type[BaseModel] | None:
    route = request.scope.get("route")
    dependant = getattr(route, "dependant", None)
    for p in getattr(dependant, "body_params", []) or []:
        ann = getattr(p, "field_info", None)
        t = getattr(ann, "annotation", None) if ann is not None else None
        if isinstance(t, type) and issubclass(t, BaseModel):
            return t
        if _union_tags(t):   # a body that is a tagged union (an assessment's kind)
            return t
    return None


def install_error_handlers(app: FastAPI) -> None:
    """The 422/4xx handlers, and the error answers documented in the OpenAPI schema
    (:func:`document_error_responses`)."""
    document_error_responses(app)
    install_api_error_handler(app)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError):
        items = _validation_items(exc, _body_model(request))
        return FastJSON({"detail": items, "errors": items}, status_code=422)

    @app.exception_handler(InputError)
    async def _input(request: Request, exc: InputError):
        return input_error_response(exc)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        parse = _body_parse_error(exc)
        if parse is not None:
            return FastJSON({"detail": [parse], "errors": [parse]}, status_code=422)
        reason = {404: "not_found", 405: "invalid", 401: "unauthorized", 403: "forbidden",
                  503: "unavailable"}.get(exc.status_code, "invalid")
        err = ApiError(str(exc.detail), field="path", value=request.url.path, reason=reason,
                       status=exc.status_code, shape="text", headers=getattr(exc, "headers", None))
        return FastJSON({"detail": exc.detail, "errors": err.items}, status_code=exc.status_code,
                        headers=getattr(exc, "headers", None))

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception):  # pragma: no cover - safety net
        log.exception("unexpected error on %s %s", request.method, request.url.path)
        item = {"field": "body", "msg": f"internal error: {type(exc).__name__}",
                "value": None, "allowed": None, "reason": "invalid", "params": {}}
        return FastJSON({"detail": [item], "errors": [item]}, status_code=500)


# -- a body that is not JSON at all --------------------------------------------------------

BODY_PARSE_ERROR = "There was an error parsing the body"  # FastAPI's 400 for an unreadable body


def _body_parse_error(exc: StarletteHTTPException) -> dict | None:
    """FastAPI answers 400 when a JSON body cannot even be decoded (invalid UTF-8, a number
    with more digits than Python parses, nesting deeper than the parser's recursion): the
    contract says 422 naming ``body``.  None for any other HTTP error."""
    cause = exc.__cause__
    if exc.status_code != 400 or not (
            exc.detail == BODY_PARSE_ERROR or isinstance(cause, (ValueError, RecursionError))):
        return None
    if isinstance(cause, UnicodeDecodeError):
        bad = cause.object[cause.start:cause.start + 1]
        what = (f"not valid {cause.encoding.upper()}"
                + (f" (byte 0x{bad[0]:02x} at offset {cause.start})" if bad else ""))
    elif isinstance(cause, RecursionError):
        what = "nested too deeply to read"
    elif isinstance(cause, ValueError) and "digits" in str(cause):
        what = "holds a number with too many digits"
    else:
        what = "could not be read as JSON"
    return {"loc": ["body"], "type": "json_invalid", "field": "body", "value": None,
            "allowed": "a JSON object (UTF-8) matching the schema in /docs",
            "reason": "malformed_json", "params": {},
            "msg": f"body: malformed JSON ({what})"}


# -- the error answers in the OpenAPI schema -------------------------------------------------

class FieldErrorOut(BaseModel):
    """One refusal: the field, the value it had and what is allowed."""

    loc: list[str | int] | None = Field(None, description="where, as FastAPI gives it")
    msg: str = Field(description="a plain sentence naming the field, the value and the range")
    type: str | None = None
    field: str = Field(description="the field, dotted (leg.thigh_mm, waypoints_mm[3])")
    value: Any = Field(None, description="the value received (shortened; NaN as a string)")
    allowed: str | None = Field(None, description="what the field allows")
    reason: str | None = Field(None, description="a machine code (app.api_errors.REASONS)")
    params: dict[str, Any] | None = Field(None, description="the reason's numbers and names")


_ERRORS = Field(None, description="the error family's items: the same shape on every error "
                                  "answer ({field, value, allowed, reason, params, msg})")


class FieldErrorsOut(BaseModel):
    detail: list[FieldErrorOut]
    errors: list[ErrorItemOut] | None = _ERRORS


class ValidationErrorItemOut(FieldErrorOut):
    loc: list[str | int] = Field(description="where, as FastAPI gives it")
    type: str


class ValidationErrorOut(BaseModel):
    """422: the request is malformed or outside a range (every item names its field)."""

    detail: list[ValidationErrorItemOut]
    errors: list[ErrorItemOut] | None = _ERRORS


class UnauthorizedOut(BaseModel):
    detail: str
    errors: list[ErrorItemOut] | None = _ERRORS


class PlaybackRefusalOut(BaseModel):
    """409 of a playback: why the trajectory or plan does not play."""

    message: str
    failed: list[str] | None = Field(None, description="the failed checks")
    stale: bool | None = Field(None, description="the plan must be revalidated first")
    checks: list[dict[str, Any]] | None = None
    violations: list[dict[str, Any]] | None = None


class PlaybackRefusedOut(BaseModel):
    detail: PlaybackRefusalOut
    errors: list[ErrorItemOut] | None = _ERRORS


# ready-made ``responses=`` for route decorators
STATE_CONFLICT = {409: {"model": FieldErrorsOut,
                        "description": "not allowed in the player's current state"}}
PLAYBACK_REFUSED = {409: {"model": PlaybackRefusedOut,
                          "description": "not played: the trajectory or plan fails a check "
                                         "(or the plan is stale)"}}


_MUTATING_METHODS = ("post", "put", "patch", "delete")


def _component(schema: dict, model: type[BaseModel]) -> dict:
    """``model`` (and the models it uses) in ``components.schemas``; returns its $ref."""
    comps = schema.setdefault("components", {}).setdefault("schemas", {})
    js = model.model_json_schema(ref_template="#/components/schemas/{model}")
    for name, sub in js.pop("$defs", {}).items():
        comps.setdefault(name, sub)
    comps.setdefault(model.__name__, js)
    return {"$ref": f"#/components/schemas/{model.__name__}"}


def _json_response(description: str, ref: dict) -> dict:
    return {"description": description, "content": {"application/json": {"schema": ref}}}


def add_error_responses(schema: dict, *, max_body_bytes: int | None = None,
                        token: bool = False) -> dict:
    """Document, in an OpenAPI document, the refusals every operation can give:

    - 413 on every operation that takes a body (BodyLimitMiddleware);
    - 422 in this app's shape (``field``, ``value``, ``allowed``) wherever FastAPI put its
      own, and on every operation that takes a body or parameters;
    - 403 on every operation: a change a browser sends from another site's page
      (:func:`app.security.cross_site`), or any browser request to a loopback console
      through a host name that is not loopback (:func:`app.security.foreign_host`);
    - with ``token``: a bearer security scheme and 401 on every mutating operation and on
      every read of patient data (:func:`app.security.is_private`; TokenMiddleware).

    Idempotent; returns ``schema``.
    """
    limit = f"{max_body_bytes} bytes" if max_body_bytes else "the server's limit"
    r413 = _json_response(f"the request body is over {limit} (with or without "
                          "Content-Length)", _component(schema, FieldErrorsOut))
    r422 = _json_response("the request is malformed or outside a range; each item names "
                          "the field, the value and what is allowed",
                          _component(schema, ValidationErrorOut))
    r403 = _json_response("refused: a browser sent a change from another site's page, or "
                          "reached a loopback console through another host name (DNS "
                          "rebinding)", _component(schema, FieldErrorsOut))
    r401 = None
    if token:
        r401 = _json_response("missing or wrong access token (remote mode): send "
                              "'Authorization: Bearer <token>'", _component(schema, UnauthorizedOut))
        schema["components"].setdefault("securitySchemes", {})["bearer"] = {
            "type": "http", "scheme": "bearer",
            "description": "the access token of a console served on a non-loopback address"}
    for path, item in schema.get("paths", {}).items():
        for method, op in item.items():
            if method not in ("get", "put", "post", "delete", "options", "head", "patch", "trace"):
                continue
            responses = op.setdefault("responses", {})
            if "requestBody" in op:
                responses.setdefault("413", r413)
            if "requestBody" in op or op.get("parameters") or "422" in responses:
                responses["422"] = r422
            responses.setdefault("403", r403)  # cross-site (mutating) or DNS rebinding (any)
            if r401 is not None and (method in _MUTATING_METHODS or is_private(path)):
                responses.setdefault("401", r401)
                op.setdefault("security", [{"bearer": []}])
    return schema


def document_error_responses(app: FastAPI) -> None:
    """Make ``app.openapi()`` document 413, 422, 403 (and 401 with a token) on every operation
    that can give them (:func:`add_error_responses`).  Call once per app, any time before
    the schema is first served; calling again does nothing."""
    state = app_state(app)
    if state.error_responses_documented:
        return
    state.error_responses_documented = True
    build = app.openapi

    def openapi() -> dict:
        if app.openapi_schema is None:
            settings = state.settings
            try:
                token = bool(settings.resolved_token()) if settings is not None else False
            except ValueError:  # the token file went away: the middleware still has the token
                token = True
            token = token or state.accounts_required
            limit = getattr(settings, "max_body_bytes", None)
            app.openapi_schema = add_error_responses(build(), max_body_bytes=limit, token=token)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
