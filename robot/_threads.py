"""Threads for the validator's compiled passes.

The passes of :mod:`robot._fast` are compiled with ``nogil=True``: while one runs, it holds
no interpreter lock, so two of them on disjoint data run on two cores at once.  The
validator splits a long motion into pieces whose results it then combines in order, so a
verdict and its report do not depend on how many threads computed them (the tests check
one thread against several).

``REHAB_VALIDATION_THREADS`` sets the number of threads (default: the CPUs this process
may run on, at most 8; ``1`` computes everything in the calling thread).
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import Future, ThreadPoolExecutor

__all__ = ["threads", "set_threads", "submit", "ranges"]

_MAX = 8
_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None
_n: int | None = None


def _default() -> int:
    raw = os.environ.get("REHAB_VALIDATION_THREADS", "").strip()
    if raw:
        try:
            n = int(raw)
        except ValueError:
            raise ValueError(f"REHAB_VALIDATION_THREADS must be a whole number from 1 to {_MAX}, "
                             f"not {raw!r}") from None
        if not 1 <= n <= _MAX:
            raise ValueError(f"REHAB_VALIDATION_THREADS must be from 1 to {_MAX}, not {n}")
        return n
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    return max(1, min(_MAX, cpus))


def threads() -> int:
    """How many threads the passes use."""
    global _n
    if _n is None:
        _n = _default()
    return _n


def set_threads(n: int) -> None:
    """Use ``n`` threads from now on (1 to 8)."""
    global _n, _pool
    if not 1 <= int(n) <= _MAX:
        raise ValueError(f"threads must be from 1 to {_MAX}, not {n}")
    with _lock:
        _n = int(n)
        old, _pool = _pool, None
    if old is not None:
        old.shutdown(wait=False)


def submit(fn, *args) -> Future:
    """Run ``fn(*args)`` on the shared pool of :func:`threads` workers."""
    global _pool
    with _lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=threads(),
                                       thread_name_prefix="rehab-validate")
        pool = _pool
    return pool.submit(fn, *args)


def ranges(n: int, min_piece: int) -> list[tuple[int, int]]:
    """``[0, n)`` cut into at most :func:`threads` pieces of at least ``min_piece``."""
    k = max(1, min(threads(), n // max(1, min_piece)))
    cuts = [n * i // k for i in range(k + 1)]
    return [(cuts[i], cuts[i + 1]) for i in range(k)]
