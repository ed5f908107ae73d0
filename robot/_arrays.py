"""Arrays as the compiled passes take them."""

from __future__ import annotations

import numpy as np

__all__ = ["frozen_copy", "readonly"]


def frozen_copy(a, dtype=float) -> np.ndarray:
    """A read-only copy of ``a`` as ``dtype``: what a frozen value keeps, so that a caller
    changing its own array later changes nothing in the value."""
    out = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def readonly(a, dtype=float) -> np.ndarray:
    """``a`` as a C-contiguous read-only array (a view, no copy, when it is one already).

    Every compiled pass of :mod:`robot._fast` takes its input arrays read-only.  numba
    compiles a function once per combination of writable and read-only arguments, and
    which one a caller passed depended on where its arrays came from (a frozen spline's
    coefficients are read-only, a circle's are not).  The second and third compilations
    then came inside a server's request, where they held numba's compiler lock for a
    minute, and a Stop waited behind it (CI, the four heaviest requests).  Now there is
    one signature per pass, compiled by :func:`robot.validation.warm_up`."""
    a = np.ascontiguousarray(a, dtype=dtype)
    if a.flags.writeable:
        a = a.view()
        a.flags.writeable = False
    return a
