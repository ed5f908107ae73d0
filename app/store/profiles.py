"""A plan's profile (the patient's leg and device it was validated against) and its hash."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any

from .values import _plain


def _canonical(value: Any) -> Any:
    """The form a profile is hashed in: numbers as floats (no -0.0), no None in objects."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int | float):
        return float(value) + 0.0
    if isinstance(value, Mapping):
        return {str(k): _canonical(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    raise TypeError(f"profile value of type {type(value).__name__} is not JSON")


def make_profile(leg: Mapping[str, Any], device: str) -> dict[str, Any]:
    """The profile a plan is validated against: the leg (mm/deg, as entered) and the device."""
    return {"leg": _canonical(leg), "device": device}


def profile_hash(profile: Mapping[str, Any]) -> str:
    """sha256 of the canonical JSON of a profile (64 hex digits)."""
    text = json.dumps(_canonical(profile), sort_keys=True, separators=(",", ":"),
                      ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def _leg(leg: Mapping[str, Any]) -> dict[str, Any]:
    """A leg as stored: plain JSON, numbers as floats, no None fields."""
    return _canonical(_plain(dict(leg)))
