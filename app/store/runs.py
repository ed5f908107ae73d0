"""Runs on a device link: sessions with a trace appended as they go, closed when a
server was killed meanwhile."""

from __future__ import annotations

from collections.abc import Mapping
from datetime import datetime
from typing import Any

from sqlalchemy import func, select

from .db import Database
from .errors import NotFoundError
from .patients import patient_row
from .plans import plan_row
from .records import SessionRecord, _session_record
from .sessions import _checked_cycles, _checked_end
from .tables import PlaySession, TraceChunk
from .values import _now, _plain


class RunRepository(Database):
    """Runs on a device link: started, traced piece by piece, finished or interrupted."""

    def start_run(self, *, patient_id: int | None, plan_id: int | None, name: str,
                  leg: Mapping[str, Any], device: str, link: Mapping[str, Any],
                  trajectory: Mapping[str, Any], speed: float, repetitions: int,
                  started_at: datetime | None = None) -> SessionRecord:
        """A run's session, ``ended`` "running" until :meth:`finish_run` (a server killed
        meanwhile leaves it so: :meth:`mark_interrupted` at the next start).  With
        ``plan_id`` the patient is the plan's."""
        with self._writing() as s:
            if plan_id is not None:
                pl = plan_row(s, plan_id, patient_id)
                patient_id = pl.patient_id
            elif patient_id is not None:
                patient_row(s, patient_id)
            ps = PlaySession(plan_id=plan_id, patient_id=patient_id, plan_name=name[:200],
                             started_at=started_at or _now(), ended_at=None, cycles_completed=0,
                             stopped_early=False, kind="run", ended="running", leg=_plain(dict(leg)),
                             device=device, link=_plain(dict(link)),
                             trajectory=_plain(dict(trajectory)), speed=float(speed),
                             repetitions=int(repetitions), trace_samples=0)
            s.add(ps)
            s.flush()
            return _session_record(ps)

    def append_trace(self, session_id: int, data: bytes, samples: int, *,
                     cycles_completed: int | None = None) -> int:
        """Append an encoded piece of a run's trace (one transaction, on disk when it
        returns); the samples stored so far."""
        with self._writing() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            seq = s.scalar(select(func.count()).select_from(TraceChunk)
                           .where(TraceChunk.session_id == session_id)) or 0
            s.add(TraceChunk(session_id=session_id, seq=int(seq), samples=int(samples),
                             data=bytes(data)))
            ps.trace_samples = int(ps.trace_samples or 0) + int(samples)
            ps.flushed_at = _now()
            if cycles_completed is not None:
                ps.cycles_completed = _checked_cycles(cycles_completed)
            s.flush()
            return ps.trace_samples

    def finish_run(self, session_id: int, *, ended: str, tracking: Mapping[str, Any] | None,
                   fault: Mapping[str, Any] | None, cycles_completed: int,
                   ended_at: datetime | None = None) -> SessionRecord:
        if ended not in ("completed", "stopped", "guard"):
            raise ValueError(f"ended must be completed, stopped or guard, got {ended!r}")
        with self._writing() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            ps.ended = ended
            ps.ended_at = _checked_end(ps.started_at, ended_at or _now())
            ps.tracking, ps.fault = _plain(tracking), _plain(fault)
            ps.cycles_completed = _checked_cycles(cycles_completed)
            ps.stopped_early = ended != "completed"
            s.flush()
            return _session_record(ps)

    def heartbeat(self, session_id: int) -> None:
        """A running run's sign of life without new samples (a move to its start, a
        stall): its ``flushed_at`` (the trace is complete up to now) moves on."""
        with self._writing() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            if ps.ended == "running":
                ps.flushed_at = _now()
                s.flush()

    def mark_interrupted(self, console_id: str | None = None,
                         stale_after_s: float | None = None) -> list[int]:
        """Sessions a killed server left open: a run ``running`` becomes ``interrupted``
        (ended at its last flush, its trace kept up to there); a playback without an end
        is ``interrupted`` too.  The ids.

        ``console_id`` (a console's own id, kept in each run's ``link`` as
        ``console_id``): only this console's runs, runs that name no console (older
        rows), and runs whose last sign of life (flush or :meth:`heartbeat`, else their
        start) is older than ``stale_after_s`` are closed, so consoles sharing one
        database do not close each other's running runs.  None: every open session."""
        with self._writing() as s:
            q = select(PlaySession).where(
                (PlaySession.ended == "running")
                | (PlaySession.ended.is_(None) & PlaySession.ended_at.is_(None)))
            now = _now()
            ids = []
            for ps in s.scalars(q):
                if console_id is not None and ps.kind == "run":
                    owner = (ps.link or {}).get("console_id")
                    seen = ps.flushed_at or ps.started_at
                    if seen is not None and seen.tzinfo is None:
                        seen = seen.replace(tzinfo=now.tzinfo)
                    stale = stale_after_s is not None and seen is not None and \
                        (now - seen).total_seconds() > stale_after_s
                    if owner is not None and owner != console_id and not stale:
                        continue  # another console's live run
                ps.ended = "interrupted"
                if ps.kind == "run":
                    ps.ended_at = ps.flushed_at or ps.started_at
                    ps.stopped_early = True
                ids.append(ps.id)
            s.flush()
            return ids


    def session_trace(self, session_id: int) -> list[bytes]:
        """The encoded pieces of a session's trace, in order (NotFoundError if no such
        session; empty for a playback)."""
        with self._reading() as s:
            if s.get(PlaySession, session_id) is None:
                raise NotFoundError("session", session_id)
            q = (select(TraceChunk.data).where(TraceChunk.session_id == session_id)
                 .order_by(TraceChunk.seq))
            return [bytes(d) for d in s.scalars(q)]
