"""One error family for everything `robot` refuses.

Every error says how to fix the input: which field, what value was given and what
range is allowed.  The web layer turns :class:`InputError` into a 422 with the same
words, so a therapist in the browser and an engineer with ``curl`` read one message.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["RehabError", "InputError", "UnknownDeviceError", "format_value"]


def format_value(value: Any) -> str:
    """A short human form of a value for an error message (``nan``, ``inf``, ``12.5``)."""
    if isinstance(value, float):
        if math.isnan(value):
            return "NaN"
        if math.isinf(value):
            return "Infinity" if value > 0 else "-Infinity"
        return f"{value:g}"
    return repr(value) if isinstance(value, str) else str(value)


class RehabError(ValueError):
    """Base class of every error raised by the `robot` package."""


class InputError(RehabError):
    """An input value is outside what is allowed.

    Attributes:
        field: dotted path of the offending field as the caller spelled it
            (``"leg.thigh_mm"``, ``"points_mm[3]"``).
        value: the value that was given (may be ``None`` when a whole array is bad).
        allowed: the allowed range or choices, in the caller's units
            (``"305..395 mm"``, ``"one of 'sitting', 'lying'"``).
        reason: a plain sentence saying what is wrong.
        code: optionally, a machine code for what is wrong (``"out_of_range"``); the web
            layer reads one from ``allowed`` when none is given.
        params: the code's numbers (``{"min": 0.3, "max": 0.45}``).
    """

    def __init__(self, field: str, value: Any, allowed: str, reason: str | None = None, *,
                 code: str | None = None, params: dict[str, Any] | None = None):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.code = code
        self.params = dict(params or {})
        self.reason = reason or f"{field} = {format_value(value)} is outside the allowed range"
        super().__init__(f"{self.reason}; allowed: {allowed}")

    def to_dict(self) -> dict[str, Any]:
        value = self.value
        if isinstance(value, float) and not math.isfinite(value):
            value = format_value(value)
        return {
            "field": self.field,
            "value": value,
            "allowed": self.allowed,
            "msg": str(self),
        }

    def prefixed(self, prefix: str) -> InputError:
        """The same error with its field under ``prefix`` (``leg`` -> ``leg.thigh_mm``)."""
        return InputError(f"{prefix}.{self.field}", self.value, self.allowed, self.reason.replace(
            self.field, f"{prefix}.{self.field}", 1), code=self.code, params=self.params)


class UnknownDeviceError(InputError):
    """A device id that no preset or user file defines."""

    def __init__(self, device_id: str, known: list[str]):
        super().__init__(
            "device",
            device_id,
            "one of " + ", ".join(repr(k) for k in known),
            f"unknown device {device_id!r}",
        )
