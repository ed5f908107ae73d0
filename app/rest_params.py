"""The numbers of a code (a violation's, a note's) from robot's SI into the REST units.

robot gives ``params`` in SI with the unit in the key (``angle_rad``, ``limit_rad_s``,
``by_m``, ``worst_m_s``); the REST answer gives the same numbers in the units of the
REST names (``angle_deg``, ``limit_dps``, ``by_mm``, ``worst_mm_s``), so a page says
them without converting.  Keys without a unit (``joint``, ``t_s``, ``check``) pass.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = ["rest_params"]

#: SI suffix -> (REST suffix, factor); the longest suffix that matches wins
_UNITS = (("_rad_s2", "_dps2", math.degrees(1.0)), ("_rad_s", "_dps", math.degrees(1.0)),
          ("_rad", "_deg", math.degrees(1.0)), ("_m_s", "_mm_s", 1e3), ("_m", "_mm", 1e3))


def _value(x: Any) -> Any:
    if isinstance(x, float):
        return round(x, 9) if math.isfinite(x) else None
    return x


def rest_params(params: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, x in params.items():
        for si, rest, factor in _UNITS:
            if key.endswith(si) and isinstance(x, (int, float)) and not isinstance(x, bool):
                out[key.removesuffix(si) + rest] = _value(float(x) * factor)
                break
        else:
            out[key] = _value(float(x)) if isinstance(x, float) else x
    return out
