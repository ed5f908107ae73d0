"""Sessions: a playback of a plan (or of a patient's exercise) is recorded as a session,
opened when it starts and closed when the player finishes or is stopped."""

from __future__ import annotations

from datetime import UTC, datetime

from ..audit import audit_event
from ..state import app_state

__all__ = ["record_session_start", "install_session_recording"]


def record_session_start(app, plan_id: int, audit=None, played: dict | None = None) -> None:
    """Open a session record now; the player's finish listener closes it.  ``played``:
    the leg, device, trajectory and speed that play (kept with the session)."""
    shared = app_state(app)
    session = shared.store.start_session(plan_id, started_at=datetime.now(UTC), audit=audit,
                                         **(played or {}))
    shared.open_session = session.id


def _played(req) -> dict:
    """What a playback request plays, as the session keeps it (REST dicts)."""
    out = {}
    for name in ("leg", "trajectory"):
        v = getattr(req, name, None)
        if v is not None:
            out[name] = v.model_dump(mode="json", exclude_none=True)
    if getattr(req, "device", None) is not None:
        out["device"] = str(req.device)
    if getattr(req, "speed", None) is not None:
        out["speed"] = float(req.speed)
    return out


def install_session_recording(app) -> None:
    """Close the open session when the player finishes or is stopped."""
    shared = app_state(app)
    player = shared.player

    def finished(cycles_completed: int, stopped_early: bool) -> None:
        sid = shared.open_session
        if sid is None:
            return
        shared.open_session = None
        try:
            shared.store.finish_session(sid, cycles_completed=cycles_completed,
                                        stopped_early=stopped_early, ended_at=datetime.now(UTC))
        except Exception:  # pragma: no cover - never break the player thread
            import logging

            logging.getLogger("rehab_console.store").exception("could not close session %s", sid)

    player.add_finish_listener(finished)

    def on_started(req, state, request=None) -> None:
        """POST /api/playback with a plan_id records a session too (audited as
        ``plan.play``, like POST .../plans/{plan_id}/play); with a patient_id and no plan,
        a session of the patient named by what plays (audited the same way)."""
        what = (state or {}).get("what") or {}
        audit = None if request is None else audit_event(request)
        try:
            if getattr(req, "plan_id", None):
                record_session_start(app, req.plan_id, audit=audit, played=_played(req))
            elif what.get("patient"):
                session = shared.store.start_session(
                    None, patient_id=what["patient"]["id"], name=what.get("description") or what.get("kind"),
                    started_at=datetime.now(UTC), audit=audit, **_played(req))
                shared.open_session = session.id
        except Exception:
            shared.open_session = None

    shared.on_playback_started = on_started
