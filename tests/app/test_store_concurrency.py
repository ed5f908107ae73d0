"""32 concurrent clients saving and reading over real HTTP on loopback: 0 errors, 0 lost
writes.  About 5 s by default; ``REHAB_LONG=1`` runs the 30 s of the issue.

Each client creates patients, reads each back, updates it conditionally (``version``),
lists patients and sessions, and (where the console stores plans) saves and lists plans.
Afterwards every acknowledged write is read back as it was acknowledged.
"""

from __future__ import annotations

import os
import random
import ssl
import threading
import time

import httpx
import pytest

from tests.app.test_store_durability import PLAN, find_plans_path
from tests.conftest import ORTHOSIS_LEG
from tests.store_app import Server

pytestmark = pytest.mark.http

CLIENTS = 32
DURATION_S = 30.0 if os.environ.get("REHAB_LONG") == "1" else 5.0


def test_32_concurrent_clients_save_and_read_without_errors_or_lost_writes(tmp_path):
    with Server(tmp_path / "data") as server:
        plans_path = find_plans_path(server.base)
        errors: list[str] = []
        final: dict[int, dict] = {}          # patient id -> last acknowledged state
        plans: dict[int, tuple[int, str]] = {}
        counts = {"writes": 0, "reads": 0}
        lock = threading.Lock()
        deadline: list[float] = []
        start = threading.Barrier(CLIENTS, action=lambda: deadline.append(time.monotonic() + DURATION_S))
        tls = ssl.create_default_context()   # one for all: each costs ~0.1 s of CPU

        def client(i: int) -> None:
            rng = random.Random(i)
            mine: dict[int, dict] = {}
            writes = reads = 0
            with httpx.Client(base_url=server.base, timeout=60.0, verify=tls) as c:
                start.wait()
                n = 0
                try:
                    # at least two rounds each, however slow the machine: the count below
                    # then measures the work done, not the machine's speed
                    while time.monotonic() < deadline[0] or n < 2:
                        n += 1
                        code = f"c{i}-{n}"
                        leg = dict(ORTHOSIS_LEG, shank_mm=round(rng.uniform(325, 420), 3))
                        r = c.post("/api/patients", json={"code": code, "leg": leg})
                        assert r.status_code == 201, (r.status_code, r.text)
                        p = r.json()
                        writes += 1
                        assert (p["code"], p["leg"], p["version"]) == (code, leg, 1)
                        mine[p["id"]] = p
                        r = c.get(f"/api/patients/{p['id']}")
                        reads += 1
                        assert r.status_code == 200 and r.json() == p, r.text
                        q = mine[rng.choice(list(mine))]
                        body = {"code": q["code"], "leg": q["leg"], "notes": f"{code} was here",
                                "version": q["version"]}
                        r = c.put(f"/api/patients/{q['id']}", json=body)
                        assert r.status_code == 200, (r.status_code, r.text)
                        writes += 1
                        u = r.json()
                        assert u["notes"] == body["notes"] and u["version"] == q["version"] + 1
                        mine[q["id"]] = u
                        if plans_path:
                            name = f"{code} plan"
                            r = c.post(plans_path.format(id=q["id"]),
                                       json={"name": name, "trajectory": PLAN})
                            assert r.status_code in (200, 201), (r.status_code, r.text)
                            writes += 1
                            with lock:
                                plans[r.json()["id"]] = (q["id"], name)
                            r = c.get(plans_path.format(id=q["id"]))
                            reads += 1
                            assert r.status_code == 200 and name in {x["name"] for x in r.json()}
                        if n % 4 == 0:
                            r = c.get("/api/patients", params={"limit": 50, "offset": rng.randrange(50)})
                            r2 = c.get("/api/sessions", params={"patient": q["id"]})
                            reads += 2
                            assert r.status_code == 200 and r2.status_code == 200 and r2.json() == []
                except Exception as e:
                    with lock:
                        errors.append(f"client {i}: {e!r}")
            with lock:
                final.update(mine)
                counts["writes"] += writes
                counts["reads"] += reads

        threads = [threading.Thread(target=client, args=(i,)) for i in range(CLIENTS)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=DURATION_S + 120)

        with httpx.Client(base_url=server.base, timeout=60.0) as c:
            stored = {}
            while page := c.get("/api/patients", params={"limit": 10_000,
                                                         "offset": len(stored)}).json():
                stored.update((p["id"], p) for p in page)
            lost = [pid for pid, p in final.items() if stored.get(pid) != p]
            lost_plans = [plan_id for plan_id, (pid, name) in plans.items()
                          if plan_id not in {x["id"] for x in c.get(plans_path.format(id=pid)).json()}]

    print(f"\nconcurrency: {CLIENTS} clients for {DURATION_S:g} s: {counts['writes']} writes, "
          f"{counts['reads']} reads ({len(final)} patients, {len(plans)} plans), "
          f"{len(errors)} errors, {len(lost) + len(lost_plans)} lost")
    assert errors == []
    assert lost == [] and lost_plans == [] and len(stored) == len(final)
    assert counts["writes"] >= CLIENTS * 4
