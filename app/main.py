"""Wiring only: settings -> app with routes, error handlers and middleware."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

from . import __version__, pages
from .docs import install_docs
from .errors import document_error_responses, install_error_handlers
from .json_guard import JSONGuardMiddleware
from .routes import (
    ankle,
    ankle_viewer,
    assessments,
    auth,
    design,
    devices_custom,
    health,
    live,
    mechanism,
    patients,
    plans,
    plans_store,
    playback,
    records,
    runs,
    sessions,
    validation,
    viewer,
    workspace,
)
from .security import BodyLimitMiddleware, SecurityHeadersMiddleware, TokenMiddleware
from .services.accounts import install_accounts
from .services.devices import install_custom_devices
from .services.runs import install_runs
from .services.sessions import install_session_recording
from .services.storage import install_store
from .settings import Settings, is_loopback
from .state import AppState
from .viewer.base import client_script_hashes

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"

__all__ = ["create_app", "STATIC_DIR"]


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    app = FastAPI(
        title="Rehab Console",
        version=__version__,
        description="Planning and checking the exercises of sitting/lying lower-limb "
        "rehabilitation robots. Units are in the field names (mm, deg, s, N, N m).",
        docs_url=None, redoc_url=None,  # app.docs serves /docs without a CDN
    )
    state = app.state = AppState(settings=settings)  # typed (app/state.py); routes reach it via app.deps
    settings.prepare_data_dir()  # the data folder 0700, the console's files in it 0600
    install_custom_devices(app, settings)  # registry -> devices_dir or data_dir/devices
    install_error_handlers(app)
    install_store(app, settings)  # SQLite in data_dir by default (or database_url)
    accounts = install_accounts(app, settings)  # users, sessions, API tokens (app.accounts)
    token = settings.resolved_token()
    state.accounts_required = settings.accounts_required(accounts.count())
    state.auth_mode = ("accounts" if state.accounts_required
                       else "token" if token else "single-user")
    for module in (health, devices_custom, workspace, plans, validation, mechanism, design,
                   ankle, playback, patients, assessments, records, plans_store, live, runs,
                   sessions, auth):
        app.include_router(module.router)
    viewer.install_viewer(app, settings)  # the 3D scene, its proxy and the playback controls
    ankle_viewer.install_ankle_viewer(app, settings)  # the same for the ankle trainer
    app.include_router(ankle.playback_router)  # /api/ankle/playback*: the ankle's player
    install_session_recording(app)
    install_runs(app)  # state.runs: one run at a time; interrupted sessions closed
    install_docs(app)  # Swagger UI from local files
    document_error_responses(app)  # 413/422/401 in the OpenAPI of every operation that can give them

    if (STATIC_DIR / "index.html").is_file():
        @app.get("/", include_in_schema=False)
        def index(request: Request):
            # with a shared token the page asks for it on its first 401, as before; without
            # one, an accounts console's page signs in first
            if state.accounts_required and state.token is None \
                    and getattr(request.state, "principal", None) is None:
                return RedirectResponse("/login", status_code=303)
            return HTMLResponse(pages.index_html(STATIC_DIR))

        @app.get("/static/index.html", include_in_schema=False)
        def index_file():  # the same page at its file's address (bookmarked), before the mount
            return HTMLResponse(pages.index_html(STATIC_DIR))

        @app.get("/login", include_in_schema=False)
        def login_page():
            return FileResponse(STATIC_DIR / "login.html")

        app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    import sys
    import threading

    from robot.runs import warm_up  # the validator's passes and a simulated run's

    # heavy requests compute in threadpool threads: hand the GIL over every 1 ms (not 5)
    # so that health and Stop on the event loop answer promptly meanwhile
    sys.setswitchinterval(min(sys.getswitchinterval(), 0.001))

    threading.Thread(target=warm_up, name="numba-warm-up", daemon=True).start()
    state.token = token
    app.add_middleware(JSONGuardMiddleware)  # innermost: after the size limit and the token
    app.add_middleware(TokenMiddleware, token=state.token, loopback=is_loopback(settings.host),
                       accounts=accounts, accounts_required=state.accounts_required)
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.max_body_bytes)
    # outermost: refusals get the headers too; viser's page is allowed its own loader
    app.add_middleware(SecurityHeadersMiddleware, viewer_script_hashes=client_script_hashes)
    return app
