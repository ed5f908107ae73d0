"""The app's state: one typed object for what the routes share (``app.state``).

:func:`app.main.create_app` makes one :class:`AppState` and puts it on ``app.state``; the
``install_*`` functions fill its fields, and routes reach it through :mod:`app.deps`
(:func:`app.deps.app_state`, :func:`app.deps.get_store`, ...), never through a string
attribute.  The object has slots: setting a field it does not declare raises
``AttributeError``, so the state cannot grow keys nobody declared.

The two 3D views (the leg's and the ankle trainer's) are each a :class:`View`: its scene
(None with the viewer disabled), its player, and the speed check of what plays on it.
``scene``/``player`` and ``ankle_scene``/``ankle_player`` read (and ``player`` replaces)
those of the two views, under the names the REST helpers and the tests use.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    from .accounts import Accounts
    from .live import LiveHub
    from .runs import RunManager
    from .settings import Settings
    from .store import Store
    from .viewer.player import Player

__all__ = ["AppState", "View", "app_state", "AuthMode"]

AuthMode = Literal["accounts", "token", "single-user"]


@dataclass(eq=False, slots=True)
class View:
    """One 3D view: its scene (``None`` when the viewer is disabled), its player, and the
    check ``POST .../speed`` asks before changing the speed of what plays (``speed ->
    None`` if it passes at that speed, else the 409 to raise; None: any speed in range)."""

    scene: Any | None
    player: Player
    speed_check: Callable[[float], Any] | None = None


@dataclass(eq=False, slots=True)
class AppState:
    """What one app shares between its routes (see the module docstring)."""

    settings: Settings | None = None
    store: Store | None = None
    accounts: Accounts | None = None
    #: whether requests must sign in (an accounts console); how the console authenticates
    accounts_required: bool = False
    auth_mode: AuthMode = "single-user"
    #: the shared API token (None: none set)
    token: str | None = None
    runs: RunManager | None = None
    live: LiveHub | None = None
    #: where custom device files are kept (app.routes.devices_custom)
    custom_devices_dir: Path | None = None
    leg_view: View | None = None
    ankle_view: View | None = None
    #: viser's page and assets, per scene and path (app.viewer.proxy.proxy_get)
    viewer_page_cache: dict = field(default_factory=dict)
    #: the session a playback of a plan keeps open until the leg's player finishes
    open_session: int | None = None
    #: called after POST /api/playback started, ``(req, state, request)`` (records a session)
    on_playback_started: Callable[..., None] | None = None
    #: app.errors.document_error_responses ran (once per app)
    error_responses_documented: bool = False

    # -- the views under the names the routes and tests use ---------------------------------
    @property
    def scene(self) -> Any | None:
        return None if self.leg_view is None else self.leg_view.scene

    @property
    def player(self) -> Player | None:
        return None if self.leg_view is None else self.leg_view.player

    @player.setter
    def player(self, player: Player) -> None:
        """Replace the leg's player (bench/bench_stream.py does, for another rate)."""
        if self.leg_view is None:
            raise AttributeError("no leg view installed (app.routes.viewer.install_viewer)")
        self.leg_view.player = player

    @property
    def ankle_scene(self) -> Any | None:
        return None if self.ankle_view is None else self.ankle_view.scene

    @property
    def ankle_player(self) -> Player | None:
        return None if self.ankle_view is None else self.ankle_view.player


def app_state(app: Any) -> AppState:
    """The :class:`AppState` of ``app`` (a FastAPI app); one is put on an app that has none
    yet (a bare ``FastAPI()`` in a test that installs a few routes)."""
    st = app.state
    if isinstance(st, AppState):
        return st
    known = dict(getattr(st, "_state", {}))   # a starlette State: nothing set on it, normally
    new = AppState(**known)
    app.state = new
    return new
