"""A real console process over a data folder (``python -m app serve``), for the durability
and concurrency tests, and :func:`with_store` for an in-process app on another database."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path


def with_store(app, settings, url: str):
    """Put the app's store on ``url`` (a database of the test's choosing): the store
    ``create_app`` wired on the data folder is closed and replaced."""
    from app.services.storage import install_store

    app.state.store.close()
    return install_store(app, settings, url=url)


def server_command(port: int, data_dir: Path) -> list[str]:
    return [sys.executable, "-m", "app", "serve", "--host", "127.0.0.1", "--port", str(port),
            "--data-dir", str(data_dir), "--log-level", "warning"]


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
