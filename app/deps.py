"""What routes depend on: the app's typed state and its parts (FastAPI dependencies), and
the one conversion from request schemas to `robot` values.

Routes reach the state with ``Depends`` (:data:`StoreDep`, :data:`StateDep`) or, inside
helpers that have the request, :func:`state_of` / :func:`store_of` / :func:`leg_view` /
:func:`ankle_view`: never ``getattr(app.state, "<name>")``."""

from __future__ import annotations

import contextlib
import threading
from typing import Annotated, Any

from fastapi import Depends, Request

from robot import InputError, Leg
from robot.bounds import MAX_HEAVY_REQUESTS
from robot.errors import UnknownDeviceError

from .convert import leg_from_rest
from .schemas import LegIn
from .state import AppState, View, app_state
from .store import Store

__all__ = ["to_leg", "heavy_work", "state_of", "get_store", "store_of", "leg_view", "ankle_view",
           "StateDep", "StoreDep"]


def state_of(request: Any) -> AppState:
    """The app's :class:`app.state.AppState` (a request or a websocket)."""
    return app_state(request.app)


def get_store(request: Request) -> Store:
    """The app's store (a FastAPI dependency)."""
    return state_of(request).store


def store_of(request: Any) -> Store | None:
    """The app's store, or None on an app without one (a test app of a few routes)."""
    return state_of(request).store


def leg_view(request: Any) -> View:
    """The leg's 3D view and player (:func:`app.routes.viewer.install_viewer`)."""
    return state_of(request).leg_view


def ankle_view(request: Any) -> View:
    """The ankle trainer's 3D view and player (:func:`app.routes.ankle_viewer.install_ankle_viewer`)."""
    return state_of(request).ankle_view


def _state(request: Request) -> AppState:
    return state_of(request)


StateDep = Annotated[AppState, Depends(_state)]
StoreDep = Annotated[Store, Depends(get_store)]


def to_leg(leg: LegIn, device: str | None, *, prefix: str = "leg") -> Leg:
    """Check a leg against its device; errors name ``leg.<field>`` (or ``device``)."""
    try:
        return leg_from_rest(**leg.model_dump(), device=device)
    except UnknownDeviceError:
        raise
    except InputError as e:
        raise e.prefixed(prefix) from None


_HEAVY = threading.BoundedSemaphore(MAX_HEAVY_REQUESTS)


@contextlib.contextmanager
def heavy_work():
    """At most :data:`robot.bounds.MAX_HEAVY_REQUESTS` heavy computations (validations,
    fastest searches) at once in this process; the others wait their turn.  Sync routes
    run in the threadpool, so waiting here never blocks the event loop (health, Stop)."""
    with _HEAVY:
        yield
