"""Remote mode over TLS, and the data folder kept to its owner: over real HTTP(S), with
``python -m app serve`` in a subprocess.

- ``--certfile``/``--keyfile`` serve HTTPS (a self-signed certificate made here, for
  127.0.0.1); plain HTTP to that port gets nothing; the 3D view's websocket works over
  wss; the viewer cookie is ``Secure``;
- off loopback without TLS the server says at start that it serves plain HTTP;
- half a TLS setting, or a token file others can read, refuses to start;
- the data folder is 0700, the database, its journals and the device files 0600.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
import socket
import ssl
import stat
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from tests.conftest import ORTHOSIS_LEG, ROOT, free_port

pytestmark = pytest.mark.http

TOKEN = "tls-token-for-the-tests-0123456789"


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("REHAB_CONSOLE_")}
    env.update(extra)
    return env


def _serve(tmp: Path, data: Path, *args: str, env: dict | None = None, port: int | None = None):
    port = port or free_port()
    log = open(tmp / f"server-{port}.log", "w+b")  # noqa: SIM115 - closed with the process
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--port", str(port), "--data-dir", str(data),
         "--log-level", "warning", *args],
        cwd=ROOT, env=env or _env(), stdout=log, stderr=subprocess.STDOUT)
    return proc, port, log


def _output(log) -> str:
    log.flush()
    log.seek(0)
    return log.read().decode("utf-8", "replace")


def _wait(url: str, proc, **client) -> None:
    deadline = time.monotonic() + 180  # ends when the server is up; a loaded machine is slow
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited with {proc.returncode}")
        try:
            if httpx.get(url, timeout=1.0, **client).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    raise TimeoutError(url)


def _stop(proc, log) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    log.close()


def _self_signed(folder: Path) -> tuple[Path, Path]:
    """A key and a self-signed certificate for 127.0.0.1 and localhost (files 0600)."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "rehab-console test")])
    now = datetime.datetime.now(datetime.UTC)
    cert = (x509.CertificateBuilder().subject_name(name).issuer_name(name)
            .public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=1))
            .add_extension(x509.SubjectAlternativeName([
                x509.IPAddress(ipaddress.ip_address("127.0.0.1")), x509.DNSName("localhost")]),
                critical=False)
            .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
            .sign(key, hashes.SHA256()))
    certfile, keyfile = folder / "cert.pem", folder / "key.pem"
    certfile.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    keyfile.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                          serialization.NoEncryption()))
    keyfile.chmod(0o600)
    return certfile, keyfile


@pytest.fixture(scope="module")
def tls_console(tmp_path_factory):
    """Remote mode (0.0.0.0, a token) over HTTPS; reached at 127.0.0.1."""
    tmp = tmp_path_factory.mktemp("tls")
    certfile, keyfile = _self_signed(tmp)
    proc, port, log = _serve(tmp, tmp / "data", "--host", "0.0.0.0", "--certfile", str(certfile),
                             "--keyfile", str(keyfile), env=_env(REHAB_CONSOLE_TOKEN=TOKEN))
    trust = ssl.create_default_context(cafile=str(certfile))
    base = f"https://127.0.0.1:{port}"
    try:
        _wait(base + "/api/health", proc, verify=trust)
        yield base, trust, log
    finally:
        _stop(proc, log)


def test_remote_mode_serves_https_with_the_given_certificate(tls_console):
    base, trust, log = tls_console
    with httpx.Client(base_url=base, verify=trust, timeout=60) as c:
        r = c.get("/api/health")
        assert r.status_code == 200 and r.json()["token_required"] is True
        assert r.extensions["network_stream"].get_extra_info("ssl_object").version().startswith("TLSv1.")
        assert c.post("/api/workspace", json={"leg": ORTHOSIS_LEG}).status_code == 401
        r = c.post("/api/workspace", json={"leg": ORTHOSIS_LEG}, headers={"Authorization": f"Bearer {TOKEN}"})
        assert r.status_code == 200 and r.json()["area_mm2"] > 0
        # the viewer cookie is sent back over HTTPS only
        r = c.post("/api/viewer-access", headers={"Authorization": f"Bearer {TOKEN}"})
        assert "secure" in [a.strip().lower() for a in r.headers["set-cookie"].split(";")]
    # the certificate is the one given (a client that does not trust it is refused)
    with pytest.raises(httpx.ConnectError):
        httpx.get(base + "/api/health", timeout=10)
    # plain HTTP to the same port gets no answer
    port = int(base.rsplit(":", 1)[1])
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(f"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
        answer = b""
        try:
            while chunk := s.recv(4096):
                answer += chunk
        except (ConnectionResetError, TimeoutError):
            pass
    assert b"200 OK" not in answer and b"token_required" not in answer
    out = _output(log)
    assert f"Rehab Console on https://0.0.0.0:{port}/" in out, out
    assert "plain HTTP" not in out, out


def test_the_3d_view_websocket_works_over_wss(tls_console):
    import viser
    from websockets.sync.client import connect

    base, trust, _ = tls_console
    url = base.replace("https://", "wss://") + "/viewer"
    with connect(url, ssl=trust, subprotocols=[f"viser-v{viser.__version__}"], open_timeout=30,
                 additional_headers={"Authorization": f"Bearer {TOKEN}"}, max_size=None) as ws:
        assert isinstance(ws.recv(timeout=30), bytes)  # the scene


def test_plain_http_off_loopback_is_said_at_start(tmp_path):
    proc, port, log = _serve(tmp_path, tmp_path / "data", "--host", "0.0.0.0",
                             env=_env(REHAB_CONSOLE_TOKEN=TOKEN))
    try:
        _wait(f"http://127.0.0.1:{port}/api/health", proc)
        out = _output(log)
    finally:
        _stop(proc, log)
    assert "warning: serving plain HTTP on 0.0.0.0" in out and "--certfile" in out, out


def test_plain_http_on_loopback_is_not_warned_about(tmp_path):
    proc, port, log = _serve(tmp_path, tmp_path / "data", "--host", "127.0.0.1")
    try:
        _wait(f"http://127.0.0.1:{port}/api/health", proc)
        out = _output(log)
    finally:
        _stop(proc, log)
    assert "plain HTTP" not in out and f"on http://127.0.0.1:{port}/" in out, out


@pytest.mark.parametrize("case", ["cert-only", "key-only", "unreadable-cert"])
def test_half_a_tls_setting_refuses_to_start(tmp_path, case):
    certfile, keyfile = _self_signed(tmp_path)
    args = {"cert-only": ["--certfile", str(certfile)], "key-only": ["--keyfile", str(keyfile)],
            "unreadable-cert": ["--certfile", str(tmp_path / "nope.pem"), "--keyfile", str(keyfile)]}[case]
    expect = {"cert-only": "--certfile needs --keyfile", "key-only": "--keyfile needs --certfile",
              "unreadable-cert": "cannot read --certfile"}[case]
    proc, _, log = _serve(tmp_path, tmp_path / "data", "--host", "127.0.0.1", *args)
    try:
        code = proc.wait(timeout=60)
        out = _output(log)
    finally:
        _stop(proc, log)
    assert code != 0 and expect in out and "Traceback" not in out, out


@pytest.mark.skipif(os.name != "posix", reason="file modes")
@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o660])
def test_a_token_file_other_users_can_read_refuses_to_start(tmp_path, mode):
    token_file = tmp_path / "token"
    token_file.write_text(TOKEN + "\n", encoding="utf-8")
    token_file.chmod(mode)
    proc, port, log = _serve(tmp_path, tmp_path / "data", "--host", "0.0.0.0",
                             env=_env(REHAB_CONSOLE_TOKEN_FILE=str(token_file)))
    try:
        code = proc.wait(timeout=60)
        out = _output(log)
    finally:
        _stop(proc, log)
    assert code != 0, out
    assert f"mode {mode:04o}" in out and f"chmod 600 {token_file}" in out and "Traceback" not in out, out
    assert "Rehab Console on" not in out and not (tmp_path / "data").exists()


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.skipif(os.name != "posix", reason="file modes")
def test_the_data_folder_and_its_files_are_the_owners_only(tmp_path):
    """A new data folder is 0700; the SQLite database (and its journals) and the custom
    device files the console writes are 0600; the token file (0600) is accepted.  Then an
    old folder (0755, a 0644 database, from before) is tightened at the next start."""
    token_file = tmp_path / "token"
    token_file.write_text(TOKEN + "\n", encoding="utf-8")
    token_file.chmod(0o600)
    data = tmp_path / "nested" / "data"
    auth = {"Authorization": f"Bearer {TOKEN}"}
    proc, port, log = _serve(tmp_path, data, "--host", "127.0.0.1",
                             env=_env(REHAB_CONSOLE_TOKEN_FILE=str(token_file)))
    try:
        base = f"http://127.0.0.1:{port}"
        _wait(base + "/api/health", proc)
        with httpx.Client(base_url=base, timeout=60, headers=auth) as c:
            assert c.post("/api/patients", json={"code": "MODE-1", "leg": ORTHOSIS_LEG}).status_code == 201
            r = c.post("/api/devices", json={"id": "mode-test", "base": "orthosis-2014",
                                                     "name": "a device file"})
            assert r.status_code in (200, 201), r.text
        files = sorted(p for p in data.rglob("*"))
        assert any(p.name == "rehab.sqlite3" for p in files), files
        assert any(p.suffix == ".json" for p in files), files
        assert _mode(data) == 0o700
        for p in files:
            assert _mode(p) == (0o700 if p.is_dir() else 0o600), (p, oct(_mode(p)))
    finally:
        _stop(proc, log)
    # an older folder, readable by all, with a readable database: tightened at start
    data.chmod(0o755)
    (data / "rehab.sqlite3").chmod(0o644)
    proc, port, log = _serve(tmp_path, data, "--host", "127.0.0.1")
    try:
        _wait(f"http://127.0.0.1:{port}/api/health", proc)
        out = _output(log)
    finally:
        _stop(proc, log)
    assert _mode(data) == 0o700 and _mode(data / "rehab.sqlite3") == 0o600
    assert "was readable by others (mode 0755): now 0700" in out, out
