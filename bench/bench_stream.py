"""Pose updates per client per second through the console's /viewer websocket proxy.

    python bench/bench_stream.py [--clients 1 4 16] [--seconds 5] [--rate-hz 60]

Starts the console (FastAPI + viser + the playback loop) in a subprocess on a free
loopback port, plays a looped circle inside the workspace of the demonstration leg, and
for each client count connects that many websocket clients to ``ws://127.0.0.1:PORT/viewer``
(with viser's subprotocol and an offer of permessage-deflate, like a browser).  Each
client decodes viser's frames (16-byte header, zstd-compressed msgpack) and counts the
frames that carry a pose update
of the leg (a position or orientation message for a node under ``/right/``).  After a
warm-up (the scene backlog), it counts for ``--seconds`` and prints, per client count,
the minimum, mean and maximum updates per second over the clients.

Targets (issue 4): at least 55 per client with 4 clients, at least 30 with 16.
``--server-deflate`` serves with uvicorn's default ``ws_per_message_deflate=True``: the
server then deflates every (already zstd-compressed) frame for every client, which costs
a fifth of the rate on a 2-CPU machine; ``rehab-console serve`` should pass
``ws_per_message_deflate=False``.
Figures, not assertions: nothing here fails on a slow machine.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import platform
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

POSE_TYPES = {"SetPositionMessage", "SetOrientationMessage"}


def decode_frame(data: bytes) -> list[dict]:
    """The messages of one viser websocket frame (see viser.infra._infra._message_producer)."""
    import msgspec
    import zstandard

    raw_len = int.from_bytes(data[:8], "little")
    comp_len = int.from_bytes(data[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(data[16:16 + comp_len], max_output_size=raw_len)
    return list(msgspec.msgpack.decode(inner).get("messages", ()))


def is_pose_frame(data: bytes, prefix: str = "/right/") -> bool:
    if not isinstance(data, bytes | bytearray) or len(data) < 16:
        return False
    return any(m.get("type") in POSE_TYPES and str(m.get("name", "")).startswith(prefix)
               for m in decode_frame(data))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def demo_motion(period_s: float = 4.0):
    """A circle inside the demonstration leg's workspace, as the leg's continuous motion."""
    import numpy as np

    from app.convert import leg_from_rest
    from app.viewer.leg import DEMO_LEG
    from robot.motion import TrajectoryMotion
    from robot.plans.trajectory import CircleTrajectory
    from robot.workspace import Workspace

    leg = leg_from_rest(**DEMO_LEG)
    traj = CircleTrajectory(center_m=(0.45, -0.15), radius_m=0.08, period_s=period_s)
    p, _, _ = traj.evaluate(np.linspace(0.0, traj.total_duration_s, 401))
    assert Workspace(leg).contains(p).all(), "demo circle left the workspace"
    return leg, TrajectoryMotion(leg, traj)


def serve(port: int, rate_hz: float, deflate: bool) -> None:
    """Server mode: the console with a looped circle playing."""
    import uvicorn

    from app.main import create_app
    from app.routes.viewer import install_viewer
    from app.services.playback import start_playback
    from app.settings import Settings

    settings = Settings()
    app = create_app(settings)
    if getattr(app.state, "player", None) is None:
        install_viewer(app, settings)
    if abs(app.state.player.rate_hz - rate_hz) > 1e-9:
        from app.viewer.player import Player

        app.state.player.close()
        app.state.player = Player(rate_hz=rate_hz)
        if app.state.scene is not None:
            app.state.player.on_frame = app.state.scene.show_frame
    leg, motion = demo_motion()
    start_playback(app.state, motion, speed=1.0, loop=True, leg=leg)
    uvicorn.run(app, host="127.0.0.1", port=port, log_level="warning",
                ws_per_message_deflate=deflate)


async def _client(url: str, proto: str, warmup_s: float, seconds: float, ready: asyncio.Event,
                  start_at: list[float]) -> float:
    from websockets.asyncio.client import connect

    # offer permessage-deflate like a browser; the server decides
    async with connect(url, subprotocols=[proto], compression="deflate", max_size=None, proxy=None,
                       open_timeout=30, ping_interval=None) as ws:
        await ready.wait()
        t_start = start_at[0] + warmup_s
        t_end = t_start + seconds
        count = 0
        while True:
            now = time.monotonic()
            if now >= t_end:
                break
            try:
                data = await asyncio.wait_for(ws.recv(), timeout=t_end - now)
            except TimeoutError:
                break
            if time.monotonic() >= t_start and is_pose_frame(data):
                count += 1
        return count / seconds


async def measure(port: int, n_clients: int, seconds: float, warmup_s: float) -> list[float]:
    import viser

    url = f"ws://127.0.0.1:{port}/viewer"
    proto = f"viser-v{viser.__version__}"
    ready = asyncio.Event()
    start_at = [0.0]
    tasks = [asyncio.create_task(_client(url, proto, warmup_s, seconds, ready, start_at))
             for _ in range(n_clients)]
    await asyncio.sleep(0.05)
    start_at[0] = time.monotonic()
    ready.set()
    return list(await asyncio.gather(*tasks))


def wait_ready(base: str, proc: subprocess.Popen, timeout_s: float = 60.0) -> None:
    import httpx

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"server exited with {proc.returncode}")
        try:
            if httpx.get(base + "/api/playback", timeout=1.0).json().get("state") == "playing":
                return
        except Exception:
            pass
        time.sleep(0.2)
    raise SystemExit("server did not start")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, nargs="+", default=[1, 4, 16])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--warmup", type=float, default=1.5)
    ap.add_argument("--rate-hz", type=float, default=60.0)
    ap.add_argument("--server-deflate", action="store_true",
                    help="serve with uvicorn's default ws_per_message_deflate=True (the server "
                         "then deflates every frame for every client); default off, as "
                         "`rehab-console serve` should run")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--port", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.serve:
        serve(args.port, args.rate_hz, args.server_deflate)
        return 0

    port = free_port()
    proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--serve", "--port",
                             str(port), "--rate-hz", str(args.rate_hz)]
                            + (["--server-deflate"] if args.server_deflate else []), cwd=ROOT)
    try:
        wait_ready(f"http://127.0.0.1:{port}", proc)
        print(f"pose updates per client per second through /viewer "
              f"(playback {args.rate_hz:g} Hz, {args.seconds:g} s each, "
              f"server permessage-deflate {'on' if args.server_deflate else 'off'}; "
              f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs)")
        print(f"{'clients':>8} {'min':>8} {'mean':>8} {'max':>8}  target")
        targets = {4: 55.0, 16: 30.0}
        for n in args.clients:
            rates = asyncio.run(measure(port, n, args.seconds, args.warmup))
            lo, mean, hi = min(rates), sum(rates) / len(rates), max(rates)
            tgt = targets.get(n)
            verdict = "" if tgt is None else f">= {tgt:g}: {'met' if lo >= tgt else 'NOT met'}"
            print(f"{n:>8} {lo:>8.1f} {mean:>8.1f} {hi:>8.1f}  {verdict}")
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
