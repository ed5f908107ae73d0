"""The device's run manager on the app: one run at a time (:class:`app.runs.RunManager`),
the live channel's source ``run``, and the runs a previous life of this console left
open closed as interrupted."""

from __future__ import annotations

import os

from ..live import live_hub
from ..runs import RunManager
from ..state import app_state

__all__ = ["STALE_RUN_S", "console_id", "install_runs"]


#: a run of another console whose last flush or heartbeat is older than this is taken
#: for dead at start-up (its console heartbeats every FLUSH_S = 1 s while it runs)
STALE_RUN_S = 30.0


def console_id(data_dir) -> str | None:
    """This console's id: a random one kept in ``<data_dir>/console-id`` (made once), so
    the same console after a restart knows its own runs and another console sharing the
    database (another data folder) has another.  None without a data folder."""
    import secrets
    from pathlib import Path

    if data_dir is None:
        return None
    path = Path(data_dir) / "console-id"
    try:
        got = path.read_text().strip()
        if got:
            return got
    except FileNotFoundError:
        pass
    new = secrets.token_hex(16)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(new + "\n")
    return new


def install_runs(app) -> RunManager:
    """``AppState.runs``, the live source ``run``, the interrupted sessions closed."""
    state = app_state(app)
    store, st = state.store, state.settings
    runs = RunManager(live_hub(app), store, scene=lambda: state.scene,
                      keep_sim_pose=bool(getattr(st, "sim_keeps_pose", False)),
                      samples_period_s=float(getattr(st, "live_samples_period_s", 0.02)))
    state.runs = runs
    if store is not None:
        runs.console_id = console_id(getattr(st, "data_dir", None))
        ids = store.mark_interrupted(console_id=runs.console_id, stale_after_s=STALE_RUN_S)
        if ids:
            last = store.get_session(max(ids))
            if last.kind == "run":
                runs.interrupted = {"id": last.id, "state": "interrupted", "session_id": last.id,
                                    "t_s": None, "duration_s": None, "link": last.link,
                                    "fault": None}
    app.router.on_shutdown.append(runs.shutdown)
    return runs
