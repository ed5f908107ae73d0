"""One check of every JSON request body, before any route sees it (pure ASGI middleware).

Python's ``json`` module, which FastAPI uses, accepts two things that RFC 8259 leaves
undefined and that this console must refuse:

- a lone UTF-16 surrogate escape (``"\\ud800"``, or a high surrogate not followed by a
  low one): it decodes to a Python string that no UTF-8 encoder takes, so the request
  would fail later (echoing the field, storing it) as a 500;
- the same key twice in an object (``{"speed": 1, "speed": 9}``): json keeps the last
  one silently, while another parser (a proxy, an audit log) may keep the first.

Both are answered with a 422 in the app's error shape (``detail: [{field, value,
allowed, msg, loc, type}]``) naming the field by its JSON path (``leg.code``,
``waypoints_mm[2]``).  Everything else (well-formed bodies, and bodies that are not JSON
at all, which FastAPI refuses with its own 422) goes through unchanged.
"""

from __future__ import annotations

import json
import re
from typing import Any

from .api_errors import ApiError

__all__ = ["JSONGuardMiddleware", "check_json", "JSONBodyError"]

#: A JSON escape of a UTF-16 surrogate (``\\uD800`` .. ``\\uDFFF``).  A body without one
#: cannot decode to a string holding a surrogate (UTF-8 bytes cannot encode one), so the
#: strings are only walked when this matches.
_SURROGATE_ESCAPE = re.compile(rb"\\u[dD][89a-fA-F]")
_SURROGATE = re.compile("[\ud800-\udfff]")


class JSONBodyError(ValueError):
    """A JSON body that parses but is refused: ``field`` (dotted path), ``value``,
    ``allowed``, ``msg``, ``loc`` and ``type`` as in the app's 422 items."""

    def __init__(self, loc: list, type_: str, value: Any, allowed: str, why: str):
        self.loc = ["body", *loc]
        self.type = type_
        self.field = _dotted(loc) or "body"
        self.value = value
        self.allowed = allowed
        self.msg = f"{self.field}: {why}; allowed: {allowed}"
        super().__init__(self.msg)

    def to_item(self) -> dict:
        return {"loc": self.loc, "type": self.type, "field": self.field, "value": self.value,
                "allowed": self.allowed,
                "reason": "duplicate_key" if self.type == "json_duplicate_key" else "bad_unicode",
                "params": {}, "msg": self.msg}


class _Dup(dict):
    """An object in which a key came twice (found after the parse, with its path)."""

    duplicate: str
    values: list


def _hook(seen_duplicate: list):
    def pairs_to_dict(pairs: list[tuple[str, Any]]) -> dict:
        out = dict(pairs)
        if len(out) == len(pairs):
            return out
        keys: set[str] = set()
        for k, _ in pairs:
            if k in keys:
                dup = _Dup(out)
                dup.duplicate = k
                dup.values = [v for key, v in pairs if key == k]
                seen_duplicate.append(k)
                return dup
            keys.add(k)
        return out  # pragma: no cover - unreachable
    return pairs_to_dict


def _dotted(loc: list) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else ("." if out else "") + part
    return out


def _shown(value: Any) -> Any:
    """A value as it can be echoed in an error: surrogates as ``\\udxxx`` text, long or
    nested things shortened."""
    if isinstance(value, str):
        s = value.encode("utf-8", "backslashreplace").decode("ascii", "replace") \
            if _SURROGATE.search(value) else value
        return s if len(s) <= 200 else s[:200] + "..."
    if isinstance(value, (list, dict)):
        return f"<{'array' if isinstance(value, list) else 'object'} of {len(value)}>"
    return value if value is None or isinstance(value, (bool, int, float)) else str(value)


def check_json(body: bytes) -> Any:
    """Parse ``body`` as JSON and return it; raise :class:`JSONBodyError` for a duplicate
    key or a lone surrogate anywhere in it (the first one, in document order for
    duplicates' objects).  Other parse errors (``ValueError``, ``RecursionError``) are
    raised as ``json`` raises them."""
    duplicates: list[str] = []
    parsed = json.loads(body, object_pairs_hook=_hook(duplicates))
    surrogates = _SURROGATE_ESCAPE.search(body) is not None
    if not surrogates and not duplicates:
        return parsed
    # walk (iteratively: the parse accepted nesting as deep as the recursion limit)
    stack: list[tuple[list, Any]] = [([], parsed)]
    while stack:
        loc, node = stack.pop()
        if isinstance(node, dict):
            if isinstance(node, _Dup):
                shown = [_shown(v) for v in node.values]
                raise JSONBodyError(
                    [*loc, node.duplicate], "json_duplicate_key", shown,
                    "each key at most once in an object",
                    f"given {len(node.values)} times in one object "
                    f"({', '.join(json.dumps(v) for v in shown)})")
            items = list(node.items())
            for k, v in reversed(items):
                if surrogates and _SURROGATE.search(k):
                    raise JSONBodyError([*loc, _shown(k)], "string_unicode", _shown(k),
                                        "keys of Unicode characters (a surrogate escape only "
                                        "as half of a pair)",
                                        "the key holds a lone UTF-16 surrogate escape")
                stack.append(([*loc, k], v))
        elif isinstance(node, list):
            for i in range(len(node) - 1, -1, -1):
                stack.append(([*loc, i], node[i]))
        elif surrogates and isinstance(node, str) and (m := _SURROGATE.search(node)):
            raise JSONBodyError(
                loc, "string_unicode", _shown(node),
                "a string of Unicode characters (a \\uD800-\\uDFFF escape only as half of a "
                "surrogate pair)",
                f"holds a lone UTF-16 surrogate escape (\\u{ord(m.group()):04x} at character "
                f"{m.start()})")
    return parsed


def _is_json(scope) -> bool:
    for name, value in scope.get("headers", []):
        if name == b"content-type":
            ctype = value.split(b";", 1)[0].strip().lower()
            return ctype.startswith(b"application/") and (
                ctype == b"application/json" or ctype.endswith(b"+json"))
    return False


class JSONGuardMiddleware:
    """Refuse, with a 422 naming the field, a JSON body (``application/json`` or
    ``application/*+json``, as FastAPI reads them) that holds a duplicate key or a lone
    surrogate escape (see the module docstring).  The body is read here and replayed to
    the app unchanged; put this inside the body-size limit, so that it never buffers
    more than the limit."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or not _is_json(scope):
            return await self.app(scope, receive, send)
        chunks: list[bytes] = []
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        if body:
            try:
                check_json(body)
            except JSONBodyError as e:
                item = e.to_item()
                return await ApiError(e.msg, items=[item]).response()(scope, receive, send)
            except (ValueError, RecursionError):
                pass  # not JSON: FastAPI gives its own 422 (app.errors)
        replayed = False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)
