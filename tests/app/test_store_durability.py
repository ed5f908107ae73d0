"""Crash durability: SIGKILL the real server again and again while clients save; every
save it acknowledged is there afterwards, intact, and SQLite's integrity check is ok.

Writers create patients and update their notes (each writer owns its patients, one
request at a time).  A request cut off by the kill may or may not have been committed:
such a patient may exist, such an update may have landed; an acknowledged one must.
Where the console stores plans (``POST /api/patients/{id}/plans``), writers save plans
too.  ``REHAB_LONG=1`` runs longer.
"""

from __future__ import annotations

import os
import random
import sqlite3
import ssl
import threading
import time

import httpx
import pytest

from app.store import DB_FILENAME
from tests.conftest import ORTHOSIS_LEG
from tests.store_app import Server

pytestmark = pytest.mark.http

LONG = os.environ.get("REHAB_LONG") == "1"
BUDGET_S = 120.0 if LONG else 35.0   # for the kill cycles; a busy machine gets MIN_KILLS anyway
MIN_KILLS, MAX_KILLS = 5, (40 if LONG else 12)
WRITERS = 8
TLS = ssl.create_default_context()   # shared: each httpx.Client would build one (~0.1 s)
PLAN = {"kind": "circle", "center_mm": [300.0, -420.0], "radius_mm": 40.0, "period_s": 10.0}


class Ledger:
    """What the server acknowledged, and what it may have done without saying so."""

    def __init__(self):
        self.lock = threading.Lock()
        self.created: dict[str, dict] = {}      # code -> acknowledged answer
        self.notes: dict[int, str] = {}         # id -> notes of the last acknowledged update
        self.maybe_notes: dict[int, set] = {}   # id -> notes sent since, unacknowledged
        self.plans: dict[int, tuple[int, str]] = {}   # plan id -> (patient id, name)
        self.acks = 0
        self.errors: list[str] = []


def writer(base: str, plans_path: str | None, wid: int, gen: int, stop: threading.Event,
           ledger: Ledger) -> None:
    rng = random.Random(wid * 1000 + gen)
    mine: list[dict] = [p for p in ledger.created.values() if p["code"].startswith(f"w{wid}-")]
    n = 0
    with httpx.Client(base_url=base, timeout=10.0, verify=TLS) as c:
        while not stop.is_set():
            n += 1
            try:
                if mine and rng.random() < 0.35:
                    p = rng.choice(mine)
                    notes = f"g{gen} n{n} {rng.random():.6f}"
                    with ledger.lock:
                        ledger.maybe_notes.setdefault(p["id"], set()).add(notes)
                    r = c.put(f"/api/patients/{p['id']}",
                              json={"code": p["code"], "leg": p["leg"], "notes": notes})
                    if r.status_code != 200:
                        raise AssertionError(f"PUT answered {r.status_code}: {r.text}")
                    assert r.json()["notes"] == notes
                    with ledger.lock:
                        ledger.notes[p["id"]] = notes
                        ledger.maybe_notes[p["id"]] = set()
                        ledger.acks += 1
                elif plans_path and mine and rng.random() < 0.3:
                    p = rng.choice(mine)
                    name = f"plan g{gen} n{n}"
                    r = c.post(plans_path.format(id=p["id"]), json={"name": name, "trajectory": PLAN})
                    if r.status_code not in (200, 201):
                        raise AssertionError(f"POST plan answered {r.status_code}: {r.text}")
                    with ledger.lock:
                        ledger.plans[r.json()["id"]] = (p["id"], name)
                        ledger.acks += 1
                else:
                    code = f"w{wid}-g{gen}-n{n}"
                    leg = dict(ORTHOSIS_LEG, thigh_mm=round(rng.uniform(305, 395), 3),
                               hip_max_deg=round(rng.uniform(30, 70), 3))
                    r = c.post("/api/patients", json={"code": code, "leg": leg,
                                                      "notes": f"created {code}"})
                    if r.status_code != 201:
                        raise AssertionError(f"POST answered {r.status_code}: {r.text}")
                    p = r.json()
                    assert p["code"] == code and p["leg"] == leg
                    with ledger.lock:
                        ledger.created[code] = p
                        ledger.notes[p["id"]] = p["notes"]
                        ledger.acks += 1
                    mine.append(p)
            except httpx.TransportError:
                return          # the server is gone: this writer's work is over
            except Exception as e:  # a wrong answer: the test fails with it
                with ledger.lock:
                    ledger.errors.append(f"writer {wid}: {e!r}")
                return


def find_plans_path(base: str) -> str | None:
    paths = httpx.get(base + "/openapi.json", timeout=120).json()["paths"]  # built on first use
    for path, ops in paths.items():
        if path.startswith("/api/patients/{") and path.endswith("}/plans") and "post" in ops:
            return path[: path.index("{")] + "{id}/plans"
    return None


def test_every_acknowledged_save_survives_repeated_sigkills(tmp_path):
    data = tmp_path / "data"
    ledger = Ledger()
    kills = 0
    t0 = time.monotonic()
    rng = random.Random(5)
    plans_path = None
    while kills < MIN_KILLS or (kills < MAX_KILLS and time.monotonic() - t0 < BUDGET_S):
        server = Server(data).start()
        if kills == 0:
            plans_path = find_plans_path(server.base)
        stop = threading.Event()
        threads = [threading.Thread(target=writer, args=(server.base, plans_path, w, kills, stop, ledger))
                   for w in range(WRITERS)]
        for t in threads:
            t.start()
        # kill at a random moment once this server has taken some saves: a fixed sleep on a
        # loaded machine could kill it before anything happened ("too little happened")
        created = len(ledger.created)
        deadline = time.monotonic() + 120
        while len(ledger.created) - created < 6 and time.monotonic() < deadline and not ledger.errors:
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 0.9))
        server.kill()
        kills += 1
        stop.set()
        for t in threads:
            t.join(timeout=30)
            assert not t.is_alive()

    with Server(data) as server, httpx.Client(base_url=server.base, timeout=30) as c:
        stored = {p["code"]: p for p in c.get("/api/patients", params={"limit": 10_000}).json()}
        lost = [code for code in ledger.created if code not in stored]
        changed = []
        for code, ack in ledger.created.items():
            got = stored.get(code)
            if got is None:
                continue
            ok_notes = {ledger.notes[ack["id"]]} | ledger.maybe_notes.get(ack["id"], set())
            if (got["id"], got["leg"], got["device"]) != (ack["id"], ack["leg"], ack["device"]) \
                    or got["notes"] not in ok_notes:
                changed.append((code, got, ok_notes))
        lost_plans = []
        for plan_id, (pid, name) in ledger.plans.items():
            listed = {pl["id"]: pl["name"] for pl in c.get(plans_path.format(id=pid)).json()}
            if listed.get(plan_id) != name:
                lost_plans.append(plan_id)
    db = sqlite3.connect(data / DB_FILENAME)
    try:
        integrity = [r[0] for r in db.execute("PRAGMA integrity_check")]
        fk = db.execute("PRAGMA foreign_key_check").fetchall()
        rows = db.execute("SELECT count(*) FROM patients").fetchone()[0]
    finally:
        db.close()

    print(f"\ndurability: {kills} kills, {ledger.acks} acknowledged saves "
          f"({len(ledger.created)} patients created, {len(ledger.plans)} plans), "
          f"{len(lost) + len(lost_plans)} lost, {len(changed)} changed; {rows} patients stored; "
          f"integrity_check {integrity}; {time.monotonic() - t0:.1f} s")
    assert ledger.errors == []
    assert len(ledger.created) >= 5 * kills, "too little happened to mean anything"
    assert lost == [] and lost_plans == [] and changed == []
    assert integrity == ["ok"] and fk == []
