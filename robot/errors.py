"""One error family for everything `robot` refuses.

Every error says how to fix the input: which field, what value was given and what
range is allowed.  The web layer turns :class:`InputError` into a 422 with the same
words, so a therapist in the browser and an engineer with ``curl`` read one message.

Errors of robot's SI values name the SI field and show SI values (``radius_m = 2.5 m``);
a caller with names and units of its own has them written again in those
(:class:`Units`, :meth:`InputError.shown_in`; the REST boundary is :mod:`app.convert`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["RehabError", "InputError", "UnknownDeviceError", "Units", "SI", "format_value"]


def format_value(value: Any) -> str:
    """A short human form of a value for an error message (``nan``, ``inf``, ``12.5``)."""
    if isinstance(value, float):
        if math.isnan(value):
            return "NaN"
        if math.isinf(value):
            return "Infinity" if value > 0 else "-Infinity"
        return f"{value:g}"
    return repr(value) if isinstance(value, str) else str(value)


_NAME = re.compile(r"[A-Za-z_]\w*")


class Units:
    """The field names and units an :class:`InputError` is written in.

    ``robot`` names its SI fields and writes SI values (:data:`SI`, no renaming, every
    factor 1).  A caller with names and units of its own (the REST boundary,
    :mod:`app.convert`) gives ``names`` (SI field -> its field) and ``units`` (SI unit ->
    ``(its unit, factor)``) and gets an error re-written in them by
    :meth:`InputError.shown_in`: the robot code that wrote the message writes it again.
    """

    def __init__(self, names: Mapping[str, str] | None = None,
                 units: Mapping[str, tuple[str, float]] | None = None):
        self.names = dict(names or {})
        self.units = dict(units or {})

    def name(self, field: str) -> str:
        """``field`` with each name in it renamed (``"a.p_m[3]"`` -> ``"a.points_mm[3]"``)."""
        if not self.names:
            return field
        return _NAME.sub(lambda m: self.names.get(m[0], m[0]), field)

    def unit(self, unit: str) -> str:
        return self.units[unit][0] if unit in self.units else unit

    def factor(self, unit: str) -> float:
        return self.units[unit][1] if unit in self.units else 1.0

    def shown(self, value: Any, unit: str) -> Any:
        """A value (a number or a list of them) in these units for a message, without
        399.99999999999994-style noise (12 significant digits when a factor applies)."""
        k = self.factor(unit)
        if isinstance(value, (list, tuple)):
            return [self.shown(v, unit) for v in value]
        if k == 1.0 or not isinstance(value, float):
            return value
        return float(f"{value * k:.12g}")


#: robot's own names and units (SI): nothing renamed or scaled.
SI = Units()


class RehabError(ValueError):
    """Base class of every error raised by the `robot` package."""


class InputError(RehabError):
    """An input value is outside what is allowed.

    Attributes:
        field: dotted path of the offending field as the caller spelled it
            (``"leg.thigh_mm"``, ``"p_m[3]"``; an SI value's field is its SI name).
        value: the value that was given (may be ``None`` when a whole array is bad).
        allowed: the allowed range or choices, in the caller's units
            (``"305..395 mm"``, ``"0 < radius_m <= 2 m"``, ``"one of 'sitting', 'lying'"``).
        reason: a plain sentence saying what is wrong.
        code: optionally, a machine code for what is wrong (``"out_of_range"``); the web
            layer reads one from ``allowed`` when none is given.
        params: the code's numbers (``{"min": 0.3, "max": 0.45}``).
        render: optionally, how the error is written in other names and units
            (:class:`Units` -> the error); see :meth:`shown_in` and :meth:`written`.
    """

    def __init__(self, field: str, value: Any, allowed: str, reason: str | None = None, *,
                 code: str | None = None, params: dict[str, Any] | None = None,
                 render: Callable[[Units], InputError] | None = None):
        self.render = render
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

    @classmethod
    def written(cls, write: Callable[[Units], InputError]) -> InputError:
        """The error ``write(SI)``, which a caller can have written again in its own names
        and units (:meth:`shown_in`): ``write`` builds the error from a :class:`Units`."""
        e = write(SI)
        e.render = write
        return e

    def shown_in(self, units: Units) -> InputError:
        """The same error in ``units``' field names and units: written again by the code
        that wrote it (:meth:`written`), else with its field renamed only."""
        if self.render is not None:
            return self.render(units)
        field = units.name(self.field)
        if field == self.field:
            return self
        return InputError(field, self.value, self.allowed, self.reason, code=self.code,
                          params=self.params)

    def prefixed(self, prefix: str) -> InputError:
        """The same error with its field under ``prefix`` (``leg`` -> ``leg.thigh_mm``)."""
        render = self.render
        return InputError(f"{prefix}.{self.field}", self.value, self.allowed, self.reason.replace(
            self.field, f"{prefix}.{self.field}", 1), code=self.code, params=self.params,
            render=None if render is None else (lambda u: render(u).prefixed(prefix)))


class UnknownDeviceError(InputError):
    """A device id that no preset or user file defines."""

    def __init__(self, device_id: str, known: list[str]):
        super().__init__(
            "device",
            device_id,
            "one of " + ", ".join(repr(k) for k in known),
            f"unknown device {device_id!r}",
        )
