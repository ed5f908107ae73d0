"""The plain values the store keeps and writes: aware UTC times, JSON data, CSV cells."""

from __future__ import annotations

import json
from datetime import UTC, datetime
from typing import Any

import orjson


def _now() -> datetime:
    return datetime.now(UTC)


def _plain(value: Any) -> Any:
    """A caller's value as plain JSON data (numpy arrays, tuples, pydantic models ok);
    non-finite floats become null, as in every API answer."""
    if value is None:
        return None

    def default(o):
        dump = getattr(o, "model_dump", None)
        if dump is not None:
            return dump(mode="json", exclude_none=True)
        raise TypeError(f"{type(o).__name__} is not JSON")

    return orjson.loads(orjson.dumps(value, default=default,
                                     option=orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS))




def _json_dumps(value: Any) -> str:
    return json.dumps(value, allow_nan=False, ensure_ascii=False, separators=(",", ":"))



def _cell(text: str) -> str:
    """A CSV cell a spreadsheet will not evaluate (OWASP CSV injection)."""
    return "'" + text if text[:1] in ("=", "+", "-", "@", "\t", "\r") else text
