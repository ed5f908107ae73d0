"""The audit trail (append-only): what a change records, and reading the trail back."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from .db import Database
from .tables import AuditRow
from .values import _cell, _json_dumps, _now, _plain


@dataclass(frozen=True)
class AuditEvent:
    """What a route tells the store to record with a change (in the change's transaction):
    the user, their role, the client (address, credential, user agent) and a reason.  The
    store fills in the action, target and patient."""

    user: str
    role: str | None = None
    client: str | None = None
    reason: str | None = None


def _audit(s: Session, ev: AuditEvent | None, action: str, target: str | None,
           patient_id: int | None, detail: Mapping[str, Any] | None = None) -> None:
    if ev is None:
        return
    s.add(AuditRow(at=_now(), user=ev.user[:64], role=ev.role, client=(ev.client or None) and ev.client[:300],
                   action=action, target=target, patient_id=patient_id,
                   reason=ev.reason or None, detail=_plain(detail)))


def audit_dict(r: AuditRow) -> dict[str, Any]:
    return {"id": r.id, "at": r.at.isoformat(), "user": r.user, "role": r.role,
            "client": r.client, "action": r.action, "target": r.target,
            "patient_id": r.patient_id, "reason": r.reason, "detail": r.detail,
            "imported_at": None if r.imported_at is None else r.imported_at.isoformat(),
            "original_id": r.original_id}




class AuditRepository(Database):
    """The trail: appended by the other repositories in their transactions, or here."""

    def record_audit(self, ev: AuditEvent, action: str, target: str | None = None, *,
                     patient_id: int | None = None,
                     detail: Mapping[str, Any] | None = None) -> None:
        """Append one audit record (for changes made outside this store: device files,
        runs, accounts)."""
        with self._writing() as s:
            _audit(s, ev, action, target, patient_id, detail)

    def list_audit(self, *, patient_id: int | None = None, user: str | None = None,
                   limit: int | None = None, offset: int = 0) -> list[dict[str, Any]]:
        """Audit records, oldest first; ``patient_id`` / ``user`` filter."""
        q = select(AuditRow).order_by(AuditRow.id)
        if patient_id is not None:
            q = q.where(AuditRow.patient_id == patient_id)
        if user is not None:
            q = q.where(AuditRow.user == user)
        with self._reading() as s:
            return [audit_dict(r) for r in s.scalars(q.offset(offset).limit(limit))]

    AUDIT_CSV_COLUMNS = ("id", "at", "user", "role", "client", "action", "target", "patient_id",
                         "reason", "detail")

    def audit_csv(self, *, patient_id: int | None = None) -> str:
        """The audit trail as CSV (RFC 4180; ``detail`` as JSON; cells a spreadsheet would
        evaluate prefixed with ``'``)."""
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\r\n")
        w.writerow(self.AUDIT_CSV_COLUMNS)
        for r in self.list_audit(patient_id=patient_id):
            w.writerow([r["id"], r["at"], _cell(r["user"]), r["role"] or "", _cell(r["client"] or ""),
                        r["action"], _cell(r["target"] or ""),
                        "" if r["patient_id"] is None else r["patient_id"], _cell(r["reason"] or ""),
                        "" if r["detail"] is None else _cell(_json_dumps(r["detail"]))])
        return out.getvalue()
