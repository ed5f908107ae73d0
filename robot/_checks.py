"""The one input toolkit: the checks robot constructors run on the numbers they are given.

Every check raises :class:`~robot.errors.InputError` naming the field *as the caller
spells it* (the caller passes it in: robot knows no REST names), the value given and the
allowed range.  A check given the value's SI ``unit`` writes the error so that a caller
can have it written again in its own names and units
(:meth:`~robot.errors.InputError.shown_in`: metres shown in mm, radians in degrees).
The wording is one family:

- not a number:  ``"<field> must be a number, got <value!r>"``
- not finite:    ``"<field> must be finite, got NaN"``
- out of range:  ``"<field> = <value><unit> is out of range"``
- not a whole count: ``"<field> = <value> is not <allowed>"``

``bool`` is refused everywhere (``True`` is an ``int`` to Python, never a number to a
clinician); numpy integer and floating scalars are accepted.

The ``allowed`` text is what pages and 422 answers show; by default it is written from the
bounds (``"0 < sample_hz <= 10000 Hz"``, ``"a finite number >= 1"``), and a caller whose
answer is fixed by the REST contract passes its own (see :func:`span`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .errors import InputError, Units, format_value

__all__ = [
    "NUMBER_TYPES",
    "is_number",
    "span",
    "bounds_text",
    "finite",
    "number",
    "in_span",
    "count",
    "interval",
    "float_array",
    "finite_array",
    "finite_vector",
    "points",
]

#: The scalar types a number may have (``bool`` is excluded by :func:`is_number`).
NUMBER_TYPES = (int, float, np.integer, np.floating)


def is_number(value: Any) -> bool:
    """True for an int, float or numpy integer/floating scalar; False for bool and the rest."""
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, NUMBER_TYPES)


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def span(lo: float, hi: float, unit: str = "", note: str = "") -> str:
    """``"lo..hi unit (note)"``: a closed range written the short way."""
    text = f"{lo:g}..{hi:g}{_unit(unit)}"
    return f"{text} ({note})" if note else text


def bounds_text(field: str, lo: float | None = None, hi: float | None = None, *,
                lo_open: bool = False, hi_open: bool = False, unit: str = "",
                scale: float = 1.0) -> str:
    """The allowed range written from its bounds (``lo`` and ``hi`` times ``scale``).

    Both bounds: ``"0 < field <= 10000 Hz"``; one: ``"a finite number >= 1 s"``; none:
    ``"a finite number"``.
    """
    lo_op, hi_op = ("<" if lo_open else "<="), ("<" if hi_open else "<=")
    if lo is not None and hi is not None:
        return f"{lo * scale:.6g} {lo_op} {field} {hi_op} {hi * scale:.6g}{_unit(unit)}"
    if lo is not None:
        return f"a finite number {'>' if lo_open else '>='} {lo * scale:g}{_unit(unit)}"
    if hi is not None:
        return f"a finite number {hi_op} {hi * scale:g}{_unit(unit)}"
    return "a finite number"


def finite(field: str, value: Any, allowed: str | Callable[[Units], str] = "a finite number"
           ) -> float:
    """``value`` as a float, refused unless it is a finite number (``allowed``: the text,
    or how it is written in a caller's :class:`~robot.errors.Units`)."""
    text = allowed if callable(allowed) else (lambda u: allowed)
    if not is_number(value):
        raise InputError.written(lambda u: InputError(
            u.name(field), value, text(u), f"{u.name(field)} must be a number, got {value!r}"))
    v = float(value)
    if not math.isfinite(v):
        raise InputError.written(lambda u: InputError(
            u.name(field), v, text(u), f"{u.name(field)} must be finite, got {format_value(v)}"))
    return v


def _inside(v: float, lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> bool:
    if lo is not None and not ((lo < v) if lo_open else (lo <= v)):
        return False
    return hi is None or ((v < hi) if hi_open else (v <= hi))


def number(field: str, value: Any, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, hi_open: bool = False, unit: str = "",
           allowed: str | Callable[[Units], str] | None = None) -> float:
    """A finite number within the bounds given (closed ends unless ``lo_open``/``hi_open``).

    ``unit`` is the value's (SI) unit; a caller shows the error in its own units with
    :meth:`~robot.errors.InputError.shown_in` (the bounds and the value scaled, e.g.
    metres -> mm).  ``allowed`` replaces the text written from the bounds (or writes it
    from a :class:`~robot.errors.Units`).
    """
    def text(u: Units) -> str:
        if allowed is not None:
            return allowed(u) if callable(allowed) else allowed
        return bounds_text(u.name(field), lo, hi, lo_open=lo_open, hi_open=hi_open,
                           unit=u.unit(unit), scale=u.factor(unit))

    v = finite(field, value, text)
    if not _inside(v, lo, hi, lo_open, hi_open):
        raise InputError.written(lambda u: InputError(
            u.name(field), u.shown(v, unit), text(u),
            f"{u.name(field)} = {u.shown(v, unit):g}{_unit(u.unit(unit))} is out of range"))
    return v


def in_span(field: str, value: Any, lo: float, hi: float, unit: str = "",
            note: str = "") -> float:
    """A finite number in the closed range ``lo..hi``, allowed written ``"lo..hi unit (note)"``
    (in a caller's units when it has the error written in them)."""
    return number(field, value, lo=lo, hi=hi, unit=unit, allowed=lambda u: span(
        u.shown(lo, unit), u.shown(hi, unit), u.unit(unit), note))


def count(field: str, value: Any, *, lo: int, hi: int | None = None,
          integral_floats: bool = False, allowed: str | None = None) -> int:
    """A whole number in ``lo..hi`` (``>= lo`` without ``hi``) as an int.

    A float with an integral value (``3.0``) is accepted only with ``integral_floats``.
    """
    if allowed is None:
        allowed = f"an integer {lo}..{hi}" if hi is not None else f"an integer >= {lo}"
    kinds = NUMBER_TYPES if integral_floats else (int, np.integer)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, kinds):
        raise InputError(field, value, allowed, f"{field} must be an integer, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v != int(v) or v < lo or (hi is not None and v > hi):
        shown = v if integral_floats else value
        raise InputError(field, shown, allowed, f"{field} = {format_value(shown)} is not {allowed}")
    return int(value)


def interval(field: str, lo: float, hi: float) -> tuple[float, float]:
    """``(lo, hi)`` as floats, refused unless both are finite and ``lo < hi``."""
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InputError(field, [lo, hi], "finite low < high",
                         f"{field} = ({lo:g}, {hi:g}) is not an interval")
    return lo, hi


def float_array(value: Any) -> np.ndarray | None:
    """A new float64 array of numbers (ints or floats only; no strings, bools), or None."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):  # ragged
        return None
    if raw.dtype.kind not in "iuf":
        return None
    return np.array(raw, dtype=float, copy=True)


def finite_array(field: str, value: Any) -> np.ndarray:
    """``value`` as a float64 array of finite numbers, of any shape."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, None, "numbers", f"{field} must be numbers") from None
    if not np.all(np.isfinite(a)):
        bad = a[~np.isfinite(a)].ravel()[0]
        raise InputError(field, float(bad), "finite numbers", f"{field} holds a non-finite value")
    return a


def finite_vector(field: str, value: Any, *, length: int, lo: float = -math.inf,
                  allowed: str | None = None) -> tuple[float, ...]:
    """A tuple of ``length`` finite numbers, each ``>= lo``."""
    if allowed is None:
        allowed = f"{length} finite numbers" + (f" >= {lo:g}" if lo > -math.inf else "")
    arr = float_array(value) if not isinstance(value, (str, bytes)) else None
    if arr is None or arr.shape != (length,):
        raise InputError(field, None, allowed, f"{field} must be {allowed}, got {value!r}")
    if not (np.isfinite(arr) & (arr >= lo)).all():
        raise InputError(field, arr.tolist(), allowed, f"{field} must be {allowed}, got {value!r}")
    return tuple(arr.tolist())


def _shown(row: np.ndarray, u: Units, unit: str) -> list:
    """A point for a message, in the caller's units, without 399.99999999999994-style noise."""
    return [u.shown(c, unit) if math.isfinite(c) else format_value(c) for c in row.tolist()]


def points(field: str, value: Any, *, min_count: int, max_count: int, max_abs: float,
           unit: str = "", beyond: str = "from the origin") -> np.ndarray:
    """An ``(N, 2)`` array of finite points with ``|x|, |y| <= max_abs``, as a new float64
    array; ``unit`` is theirs (SI), messages are written in a caller's units on demand
    (:meth:`~robot.errors.InputError.shown_in`)."""
    def lim(u: Units) -> str:
        return f"{max_abs * u.factor(unit):g}{_unit(u.unit(unit))}"

    allowed_shape = f"{min_count}..{max_count} [x, y] pairs"

    def refuse(value: Any, reason: str) -> InputError:
        return InputError.written(lambda u: InputError(
            u.name(field), value, allowed_shape, u.name(field) + reason))

    arr = float_array(value)
    if arr is None:
        raise refuse(None, " must be a list of [x, y] number pairs")
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise refuse(None, f" must have shape (N, 2), got {arr.shape}")
    n = arr.shape[0]
    if not min_count <= n <= max_count:
        raise refuse(n, f" has {n} points; {allowed_shape} are needed")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError.written(lambda u: InputError(
            f"{u.name(field)}[{i}]", _shown(arr[i], u, unit),
            f"finite numbers, |x|, |y| <= {lim(u)}", f"{u.name(field)}[{i}] is not finite"))
    big = (np.abs(arr) > max_abs).any(axis=1)
    if big.any():
        i = int(np.flatnonzero(big)[0])
        raise InputError.written(lambda u: InputError(
            f"{u.name(field)}[{i}]", _shown(arr[i], u, unit), f"|x|, |y| <= {lim(u)}",
            f"{u.name(field)}[{i}] lies more than {lim(u)} {beyond}"))
    return arr
