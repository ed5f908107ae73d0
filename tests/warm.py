"""Fill numba's on-disk cache before the suite: ``python -m tests.warm`` (``make test`` runs it).

Every compiled kernel has ``cache=True``, so the first process that uses one compiles it
(tens of seconds on a loaded 2-core machine) and every later process loads it.
:func:`robot.validation.warm_up` compiles the validator's passes; a run on the simulated
orthosis needs more (the simulator's tick loop, the joint trajectory's evaluation, the
dynamics), and those were compiled by whichever test first started a run -- inside its
``POST /api/runs``.  In a fresh-clone CI that was test_browser_runs' console (a server of
its own, ``python -m app serve``): its Start waited minutes for the compiler and the page's
60 s wait for the run ran out.  So a short run on the simulated orthosis is started here,
through the same route, before any test runs.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path


def warm(timeout_s: float = 900.0) -> float:
    """Compile (or load) every kernel a validation and a simulated run use; seconds taken."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings
    from robot.validation import warm_up

    t0 = time.monotonic()
    warm_up()
    with tempfile.TemporaryDirectory(prefix="rehab-warm-") as d, \
            TestClient(create_app(Settings(data_dir=Path(d), enable_viewer=False))) as c:
        r = c.post("/api/runs", json={"demo": "seed001-subject-1", "link": {"kind": "sim"}})
        if r.status_code != 201:
            raise RuntimeError(f"warm-up run refused: {r.status_code} {r.text[:300]}")
        deadline = time.monotonic() + timeout_s
        while c.get("/api/runs/current").json()["t_s"] < 0.5:  # ticks ran (and were recorded)
            if time.monotonic() > deadline:
                raise TimeoutError("warm-up run did not move")
            time.sleep(0.1)
        c.post("/api/runs/current/stop")
        while c.get("/api/runs/current").json()["state"] in ("ready", "running", "paused", "stopping"):
            if time.monotonic() > deadline:
                raise TimeoutError("warm-up run did not stop")
            time.sleep(0.1)
    return time.monotonic() - t0


if __name__ == "__main__":
    print(f"numba cache warm ({warm():.1f} s)")
