"""Sessions played (a plan or an exercise in the 3D player): start, finish, list, CSV."""

from __future__ import annotations

import csv
import io
from datetime import datetime

from sqlalchemy import select

from .audit import AuditEvent, _audit
from .db import Database
from .errors import NotFoundError
from .patients import patient_row
from .plans import plan_row
from .records import SessionRecord, _session_record
from .tables import Patient, PlaySession
from .values import _cell, _now


class SessionRepository(Database):
    """Sessions of the 3D player, and every session read back (list, one, CSV)."""

    def start_session(self, plan_id: int | None, *, started_at: datetime | None = None,
                      patient_id: int | None = None, name: str | None = None,
                      audit: AuditEvent | None = None, leg: dict | None = None,
                      device: str | None = None, trajectory: dict | None = None,
                      speed: float | None = None) -> SessionRecord:
        """A session that has begun (``ended_at`` null until :meth:`finish_session`): a
        crash in the middle still leaves it in the history.  Without a plan
        (``plan_id`` None), an exercise played for ``patient_id``, called ``name``.
        ``leg``, ``device``, ``trajectory`` (REST dicts) and ``speed``: what plays, kept
        with the session (its report draws the planned path from them)."""
        with self._writing() as s:
            if plan_id is None:
                if patient_id is None or not name:
                    raise ValueError("a session without a plan needs patient_id and name")
                p = patient_row(s, patient_id)
                pid, pname = None, name[:200]
            else:
                pl = plan_row(s, plan_id, None)
                p, pid, pname = None, pl.id, pl.name
            ps = PlaySession(plan_id=pid, patient_id=p.id if p else pl.patient_id, plan_name=pname,
                             started_at=started_at or _now(), ended_at=None,
                             cycles_completed=0, stopped_early=False, kind="playback",
                             leg=leg, device=device, trajectory=trajectory, speed=speed)
            s.add(ps)
            s.flush()
            _audit(s, audit, "plan.play", f"session/{ps.id}", ps.patient_id,
                   {"plan_id": pid, "plan": pname})
            return _session_record(ps)

    def finish_session(self, session_id: int, *, cycles_completed: int, stopped_early: bool,
                       ended_at: datetime | None = None) -> SessionRecord:
        with self._writing() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            ps.ended_at = _checked_end(ps.started_at, ended_at or _now())
            ps.cycles_completed = _checked_cycles(cycles_completed)
            ps.stopped_early = bool(stopped_early)
            ps.ended = "stopped" if stopped_early else "completed"
            s.flush()
            return _session_record(ps)

    def record_session(self, plan_id: int, *, started_at: datetime, ended_at: datetime | None,
                       cycles_completed: int, stopped_early: bool) -> SessionRecord:
        """One playback of a plan, recorded whole."""
        with self._writing() as s:
            pl = plan_row(s, plan_id, None)
            ps = PlaySession(plan_id=pl.id, patient_id=pl.patient_id, plan_name=pl.name,
                             started_at=started_at,
                             ended_at=None if ended_at is None else _checked_end(started_at, ended_at),
                             cycles_completed=_checked_cycles(cycles_completed),
                             stopped_early=bool(stopped_early), kind="playback",
                             ended=None if ended_at is None else
                             ("stopped" if stopped_early else "completed"))
            s.add(ps)
            s.flush()
            return _session_record(ps)

    def get_session(self, session_id: int) -> SessionRecord:
        with self._reading() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            return _session_record(ps)


    def list_sessions(self, patient: int | None = None, *, plan: int | None = None,
                      limit: int | None = None, offset: int = 0) -> list[SessionRecord]:
        """Sessions, oldest first; ``patient``/``plan`` filter (NotFoundError if the
        patient does not exist)."""
        q = select(PlaySession).order_by(PlaySession.started_at, PlaySession.id)
        if patient is not None:
            q = q.where(PlaySession.patient_id == patient)
        if plan is not None:
            q = q.where(PlaySession.plan_id == plan)
        with self._reading() as s:
            if patient is not None:
                patient_row(s, patient)
            return [_session_record(x) for x in s.scalars(q.offset(offset).limit(limit))]

    CSV_COLUMNS = ("session_id", "patient_id", "patient_code", "plan_id", "plan_name",
                   "started_at", "ended_at", "duration_s", "cycles_completed", "stopped_early")

    def sessions_csv(self, patient: int | None = None) -> str:
        """Sessions as CSV (RFC 4180, header row, UTC ISO 8601 times; a cell that a
        spreadsheet would run as a formula is prefixed with ``'``)."""
        q = (select(PlaySession, Patient.code).outerjoin(Patient, Patient.id == PlaySession.patient_id)
             .order_by(PlaySession.started_at, PlaySession.id))
        if patient is not None:
            q = q.where(PlaySession.patient_id == patient)
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\r\n")
        w.writerow(self.CSV_COLUMNS)
        with self._reading() as s:
            if patient is not None:
                patient_row(s, patient)
            for ps, code in s.execute(q):
                r = _session_record(ps)
                w.writerow([r.id, "" if r.patient_id is None else r.patient_id, _cell(code or ""),
                            "" if r.plan_id is None else r.plan_id,
                            _cell(r.plan_name), r.started_at.isoformat(),
                            "" if r.ended_at is None else r.ended_at.isoformat(),
                            "" if r.duration_s is None else f"{r.duration_s:.3f}",
                            r.cycles_completed, "true" if r.stopped_early else "false"])
        return out.getvalue()


def _checked_end(start: datetime, end: datetime) -> datetime:
    if end < start:
        raise ValueError(f"ended_at {end.isoformat()} is before started_at {start.isoformat()}")
    return end


def _checked_cycles(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"cycles_completed must be a whole number >= 0, got {n!r}")
    return n
