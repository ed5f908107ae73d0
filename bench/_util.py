"""Small helpers shared by the benchmarks: best-of timing, percentiles, a table printer,
and a real uvicorn server on a free loopback port."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent


def best_of(fn, repeat: int = 5, min_total_s: float = 0.3) -> float:
    """Best wall time of ``fn()`` over ``repeat`` runs (and at least ``min_total_s``)."""
    best = float("inf")
    start = time.perf_counter()
    runs = 0
    while runs < repeat or time.perf_counter() - start < min_total_s:
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
        runs += 1
    return best


def percentile(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q / 100 * (len(s) - 1))))]


def table(title: str, header: list[str], rows: list[list[str]]) -> None:
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows, strict=True)]
    print(f"\n{title}")
    print("  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)))
    print("  ".join("-" * w for w in widths))
    for r in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)))


@contextlib.contextmanager
def live_server(tmp: Path, env: dict | None = None, root: Path = ROOT):
    """A console server on a free port with its data in ``tmp``; ``root``: another
    checkout whose code it runs (its cwd and PYTHONPATH), this one by default."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    extra = dict(env or {})
    base_env = dict(os.environ)
    if Path(root).resolve() != Path(ROOT).resolve():
        extra["PYTHONPATH"] = str(root)
        # this checkout's numba cache folder (robot._numba_cache) is not the other's: an
        # older checkout would compile into it afresh instead of using its own cache
        for k in ("NUMBA_CACHE_DIR", "REHAB_CONSOLE_NUMBA_PARENT"):
            base_env.pop(k, None)
    proc = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port),
                             "--data-dir", str(tmp), "--log-level", "warning"], cwd=root,
                            env={**base_env, **extra} if extra else None)
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(600):
            try:
                if httpx.get(base + "/api/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        yield base
    finally:
        proc.terminate()
        proc.wait(timeout=10)
