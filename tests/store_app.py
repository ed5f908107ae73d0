"""A real server with the patient store, for the durability and concurrency tests.

``make()`` is a uvicorn app factory (``python -m uvicorn --factory tests.store_app:make``):
``create_app`` plus the store (``REHAB_CONSOLE_DATA_DIR``), for as long as ``create_app``
does not wire the store itself.  :func:`server_command` prefers the real console
(``python -m app serve``) once it does.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from functools import cache
from pathlib import Path


def make():
    from app.main import create_app
    from app.settings import Settings

    settings = Settings()
    app = create_app(settings)
    with_store(app, settings)
    return app


def with_store(app, settings, url: str | None = None):
    """The app's store, on ``url`` if given; installs the store and the patient routes
    when ``create_app`` does not (yet)."""
    from app.routes import patients

    wired = getattr(app.state, "store", None)
    if wired is not None and url is None:
        return wired
    store = patients.install_store(app, settings, url=url)
    if wired is None:
        app.include_router(patients.router)
    else:
        wired.close()
    return store


@cache
def console_has_store() -> bool:
    """Whether ``create_app`` wires the store (then ``python -m app serve`` serves it)."""
    import tempfile

    from app.main import create_app
    from app.settings import Settings

    with tempfile.TemporaryDirectory() as d:
        app = create_app(Settings(data_dir=Path(d)))
        store = getattr(app.state, "store", None)
        if store is not None:
            store.close()
        return store is not None


def server_command(port: int, data_dir: Path) -> list[str]:
    if console_has_store():
        return [sys.executable, "-m", "app", "serve", "--host", "127.0.0.1", "--port", str(port),
                "--data-dir", str(data_dir), "--log-level", "warning"]
    return [sys.executable, "-m", "uvicorn", "--factory", "tests.store_app:make",
            "--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"]


class Server:
    """One server process on a free loopback port over ``data_dir``."""

    def __init__(self, data_dir: Path):
        from tests.conftest import free_port

        self.data_dir = data_dir
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen | None = None

    def start(self, timeout_s: float = 180.0) -> Server:
        from tests.conftest import ROOT, wait_for

        env = dict(os.environ, REHAB_CONSOLE_DATA_DIR=str(self.data_dir))
        env.pop("REHAB_CONSOLE_DATABASE_URL", None)
        self.proc = subprocess.Popen(server_command(self.port, self.data_dir), cwd=ROOT, env=env,
                                     stdout=subprocess.DEVNULL)
        wait_for(self.base + "/api/health", self.proc, timeout_s)
        return self

    def kill(self) -> None:
        """SIGKILL: no shutdown, no flush, no goodbye."""
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=30)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.kill()

    def __enter__(self) -> Server:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
