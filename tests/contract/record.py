"""Record the REST contract's answers into tests/contract/golden.json (see cases.py)."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from tests.contract.cases import CASES

GOLDEN = Path(__file__).with_name("golden.json")


def answers(client) -> dict:
    out = {}
    for name, method, path, body in CASES:
        r = client.request(method, path, json=body)
        try:
            data = r.json()
        except ValueError:
            data = r.text
        out[name] = {"status": r.status_code, "body": data}
    return out


def main() -> None:
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    with tempfile.TemporaryDirectory() as tmp:
        with TestClient(create_app(Settings(data_dir=Path(tmp)))) as client:
            got = answers(client)
    GOLDEN.write_text(json.dumps(got, indent=0, sort_keys=True) + "\n")
    for k, v in got.items():
        print(f"{v['status']}  {k}  {len(json.dumps(v['body'])):,} chars")
    print(f"{GOLDEN}: {GOLDEN.stat().st_size:,} bytes")


if __name__ == "__main__":
    main()
