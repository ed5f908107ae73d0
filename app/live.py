"""The push channel behind ``/api/live``: what moves, as the server sees it, to every page.

A :class:`LiveHub` (one per app, ``AppState.live``, made by :func:`live_hub`) has
*sources*: named snapshots (``"leg"`` and ``"ankle"``, the two players; a run of a device
link can add ``"run"``), and it carries *events* (a player's transitions, a refused
control) to every subscriber at once.  Messages are JSON objects with a ``type``:

Every message has ``seq``, increasing in the order a client gets them.

``hello``   ``{type, seq, sources, state_hz, heartbeat_s}``: first, on every connection.
``state``   ``{type, seq, state: {<source>: {...}}}``: the snapshots of every source; at
            most ``state_hz`` per second (default 15) while something moves, else on a
            change and every ``heartbeat_s`` (default 5 s).
``event``   ``{type, seq, source, event, ...}``: at once.  ``event`` is a transition
            (``started``, ``pausing``, ``paused``, ``resumed``, ``stopping``,
            ``stopped``, ``finished``, ``seeking``, ``speed``, ``loop``, ``cycle``) with
            the source's ``state``, or ``refused`` with ``control``, ``message`` and the
            ``state`` in force.
``samples`` ``{type, seq, source, ...}``: reserved for live samples of a run (issue 13).

Each subscriber has a bounded queue (``queue_size`` messages); one that falls that far
behind, or whose send does not go out within ``send_timeout_s``, is dropped (its websocket
closed with 1013, "try again later") rather than letting the server hold messages for it;
at most ``max_clients`` subscribe at once (1013 beyond).
:meth:`LiveHub.event` and :meth:`LiveHub.publish` are thread-safe (players tick in their
own threads): they hand the message to each subscriber's event loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import orjson

__all__ = ["LiveHub", "live_hub", "STATE_HZ", "HEARTBEAT_S", "QUEUE_SIZE", "MAX_CLIENTS"]

log = logging.getLogger("rehab_console.live")

STATE_HZ = 15.0
HEARTBEAT_S = 5.0
QUEUE_SIZE = 256
MAX_CLIENTS = 64
SEND_TIMEOUT_S = 10.0
_OPTS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


@dataclass(eq=False)
class _Sub:
    loop: asyncio.AbstractEventLoop
    queue: asyncio.Queue
    overflow: bool = False


class LiveHub:
    """Sources and subscribers of the push channel (module docstring)."""

    def __init__(self, *, state_hz: float = STATE_HZ, heartbeat_s: float = HEARTBEAT_S,
                 queue_size: int = QUEUE_SIZE, max_clients: int = MAX_CLIENTS,
                 send_timeout_s: float = SEND_TIMEOUT_S):
        self.send_timeout_s = float(send_timeout_s)
        self.state_hz = float(state_hz)
        self.heartbeat_s = float(heartbeat_s)
        self.queue_size = int(queue_size)
        self.max_clients = int(max_clients)
        self._sources: dict[str, tuple[Callable[[], dict], Callable[[dict], bool]]] = {}
        self._subs: list[_Sub] = []
        self._lock = threading.Lock()
        self._seq = itertools.count(1)
        self.dropped = 0  # subscribers dropped for falling behind

    # -- sources ---------------------------------------------------------------------------
    def add_source(self, name: str, snapshot: Callable[[], dict],
                   moving: Callable[[dict], bool] = lambda s: bool(s.get("moving"))) -> None:
        """``snapshot()`` gives the source's state (cheap, any thread); ``moving(state)``
        says whether it changes by itself (then it is sent at ``state_hz``)."""
        with self._lock:
            self._sources[name] = (snapshot, moving)

    def snapshot(self) -> dict[str, dict]:
        with self._lock:
            sources = dict(self._sources)
        out = {}
        for name, (fn, _) in sources.items():
            try:
                out[name] = fn()
            except Exception:  # a source must not break the channel
                log.exception("live source %s failed", name)
                out[name] = {"state": "unknown"}
        return out

    def moving(self, snap: dict[str, dict]) -> bool:
        with self._lock:
            sources = dict(self._sources)
        return any(sources[n][1](s) for n, s in snap.items() if n in sources)

    @property
    def clients(self) -> int:
        with self._lock:
            return len(self._subs)

    # -- messages --------------------------------------------------------------------------
    def event(self, source: str, event: str, **data: Any) -> None:
        """Send ``{type: "event", source, event, **data}`` to every subscriber now."""
        self.publish({"type": "event", "source": source, "event": event, **data})

    def publish(self, message: dict) -> None:
        """Send a message (a dict with a ``type``) to every subscriber now; any thread."""
        msg = dict(message)
        with self._lock:
            subs = list(self._subs)
        for sub in subs:
            try:
                sub.loop.call_soon_threadsafe(self._offer, sub, msg)
            except RuntimeError:  # its loop is closed: the connection is gone
                pass

    @staticmethod
    def _offer(sub: _Sub, msg: dict) -> None:
        try:
            sub.queue.put_nowait(msg)
        except asyncio.QueueFull:
            sub.overflow = True

    @staticmethod
    def _state_message(snap: dict) -> dict:
        return {"type": "state", "state": snap}

    # -- one subscriber --------------------------------------------------------------------
    async def serve(self, ws) -> None:
        """Run one websocket subscriber until it goes (a Starlette ``WebSocket``)."""
        await ws.accept()
        sub = _Sub(asyncio.get_running_loop(), asyncio.Queue(self.queue_size))
        with self._lock:
            full = len(self._subs) >= self.max_clients
            if not full:
                self._subs.append(sub)
        if full:
            await ws.close(code=1013, reason=f"at most {self.max_clients} live clients")
            return
        gone = asyncio.Event()
        reader = asyncio.create_task(self._receive(ws, gone))
        try:
            await self._send(ws, {"type": "hello", "sources": sorted(self._sources),
                                  "state_hz": self.state_hz, "heartbeat_s": self.heartbeat_s})
            last = self.snapshot()
            await self._send(ws, self._state_message(last))
            last_sent = time.monotonic()
            period = 1.0 / self.state_hz
            while not gone.is_set():
                # wait for an event, at most until the next state is due (and never more
                # than a period: a change while idle is sent within a period too)
                timeout = max(last_sent + period - time.monotonic(), 0.0) if self.moving(last) \
                    else period
                msg = None
                try:
                    msg = await asyncio.wait_for(sub.queue.get(), timeout)
                except TimeoutError:
                    pass
                if gone.is_set():
                    break
                if sub.overflow:
                    raise _TooSlow()
                if msg is not None:
                    await self._send(ws, msg)
                snap = self.snapshot()
                since = time.monotonic() - last_sent
                if since >= period and (snap != last or self.moving(snap) or since >= self.heartbeat_s):
                    await self._send(ws, self._state_message(snap))
                    last, last_sent = snap, time.monotonic()
        except _TooSlow:  # its queue filled up, or a send did not go out in time
            self.dropped += 1
            with contextlib.suppress(Exception):
                await asyncio.wait_for(ws.close(code=1013, reason="too slow: reconnect"), 1.0)
        except Exception as e:  # the client went away mid-send, or the server stops
            log.debug("live client ended: %s", e)
        finally:
            with self._lock:
                if sub in self._subs:
                    self._subs.remove(sub)
            reader.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await reader

    @staticmethod
    async def _receive(ws, gone: asyncio.Event) -> None:
        """The client sends nothing we need; watch for it leaving (then set ``gone``)."""
        try:
            while True:
                msg = await ws.receive()
                if msg["type"] == "websocket.disconnect":
                    break
        except Exception:
            pass
        gone.set()

    async def _send(self, ws, msg: dict) -> None:
        msg = {**msg, "seq": next(self._seq)}  # in the order this client gets them
        try:
            await asyncio.wait_for(ws.send_text(orjson.dumps(msg, option=_OPTS).decode()),
                                   self.send_timeout_s)
        except TimeoutError:
            raise _TooSlow() from None


class _TooSlow(Exception):
    """A subscriber that does not take its messages (its queue is full, a send hangs)."""


def live_hub(app) -> LiveHub:
    """The app's hub (made on first use)."""
    from .state import app_state

    state = app_state(app)
    if state.live is None:
        state.live = LiveHub()
    return state.live
