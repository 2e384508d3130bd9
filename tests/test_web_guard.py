"""Who may talk to the web app (:mod:`app.web.guard`): the page's own origin only; share and
upload requests refused; ``--port`` checked; user-folder symlinks that leave it not listed."""

from __future__ import annotations

import asyncio
import logging
import socket
import urllib.error
import urllib.request

import pytest
import websockets

from app.commands.benches.ws_client import ViserClient
from app.commands.cli import main
from app.web.guard import OriginPolicy, check_origin
from app.web.inputs import scene_catalogue
from app.web.serve import start_app

PORT = 8080


def _refusal(bind: str, host: str | None, origin: str | None = None, allow=()) -> str | None:
    headers = {} if host is None else {"Host": host}
    if origin is not None:
        headers["Origin"] = origin
    return OriginPolicy(bind, tuple(allow)).refusal(headers, PORT)


@pytest.mark.parametrize(
    ("host", "origin"),
    [
        ("127.0.0.1:8080", None),
        ("127.0.0.1:8080", "http://127.0.0.1:8080"),
        ("localhost:8080", "http://localhost:8080"),
        ("[::1]:8080", "http://[::1]:8080"),
    ],
)
def test_loopback_accepts_its_own_page_and_local_scripts(host, origin):
    assert _refusal("127.0.0.1", host, origin) is None


@pytest.mark.parametrize(
    ("host", "origin", "why"),
    [
        (
            "127.0.0.1:8080",
            "https://evil.example",
            "cross-origin connection from 'https://evil.example' refused",
        ),
        ("127.0.0.1:8080", "null", "cross-origin connection from 'null' refused"),
        (
            "127.0.0.1:8080",
            "http://localhost:8080",
            "cross-origin connection from 'http://localhost:8080' refused",
        ),
        ("evil.example:8080", None, "Host 'evil.example:8080' does not name this server"),
        (
            "evil.example:8080",
            "http://evil.example:8080",
            "Host 'evil.example:8080' does not name this server",
        ),
        ("127.0.0.1:9999", None, "Host '127.0.0.1:9999' does not name this server"),
        ("127.0.0.1", None, "Host '127.0.0.1' does not name this server"),
        ("127.0.0.1:x", None, "Host '127.0.0.1:x' is malformed"),
        (None, None, "no Host header"),
    ],
)
def test_loopback_refuses_foreign_origins_and_hosts(host, origin, why):
    assert _refusal("127.0.0.1", host, origin) == why


def test_allow_origin_and_other_bindings():
    assert (
        _refusal("127.0.0.1", "127.0.0.1:8080", "https://ok.example", ["https://ok.example"])
        is None
    )
    # Bound to all interfaces, any name reaches it, but only its own page may connect.
    assert _refusal("0.0.0.0", "robot-lab:8080", "http://robot-lab:8080") is None
    assert _refusal("0.0.0.0", "robot-lab:8080", "http://evil.example") is not None
    # Bound to one address: that address or loopback.
    assert _refusal("192.168.1.5", "192.168.1.5:8080", "http://192.168.1.5:8080") is None
    assert _refusal("192.168.1.5", "10.0.0.1:8080") is not None


@pytest.mark.parametrize("bad", ["evil.example", "ftp://x", "http://x/path", "http://x:99999"])
def test_allow_origin_values_are_checked(bad):
    with pytest.raises(ValueError, match=r"--allow-origin = .*: expected scheme://host\[:port\]"):
        check_origin(bad)
    assert check_origin("https://ok.example:8443/") == "https://ok.example:8443"


@pytest.fixture(scope="module")
def served():
    app = start_app(port=0, playing=False, preview=2)
    yield app
    app.stop()


def _get(port: int, host: str | None = None) -> int:
    req = urllib.request.Request(f"http://127.0.0.1:{port}/")
    if host is not None:
        req.add_header("Host", host)
    try:
        return urllib.request.urlopen(req, timeout=10).status
    except urllib.error.HTTPError as exc:
        return exc.code


def test_page_served_only_under_its_own_name(served):
    assert _get(served.port) == 200
    assert _get(served.port, f"localhost:{served.port}") == 200
    assert _get(served.port, f"evil.example:{served.port}") == 403  # DNS rebinding


def test_cross_origin_websocket_refused_own_origin_accepted(served):
    url = f"ws://127.0.0.1:{served.port}"

    async def connect(origin):
        c = ViserClient(url, origin=origin)
        await c.connect()
        got = await c.receive(10.0)
        await c.close()
        return got

    with pytest.raises(websockets.exceptions.InvalidStatus, match="403"):
        asyncio.run(connect("https://evil.example"))
    assert asyncio.run(connect(f"http://127.0.0.1:{served.port}"))
    assert asyncio.run(connect(None))  # a local script, as the bench's tabs


def test_share_and_upload_requests_are_refused(served, monkeypatch, caplog):
    shared = []
    monkeypatch.setattr(served.server, "request_share_url", lambda *a, **k: shared.append(a))
    fields = []

    async def hostile():
        c = ViserClient(f"ws://127.0.0.1:{served.port}")
        await c.connect()
        await c.receive_for(1.0)
        tab = served.web.tabs[max(served.web.tabs)]  # this client's panel, built on connect
        gamma = tab.ui.fields["gamma"]
        fields.append((gamma, gamma.value))
        await c.send({"type": "ShareUrlRequest"})
        await c.send(
            {
                "type": "FileTransferStartUpload",
                "source_component_uuid": gamma._impl.uuid,
                "transfer_uuid": "t1",
                "filename": "x.bin",
                "mime_type": "application/octet-stream",
                "part_count": 0,
                "size_bytes": 0,
            }
        )
        await c.receive_for(1.0)
        await c.close()

    with caplog.at_level(logging.WARNING, logger="stepsafe.web"):
        asyncio.run(hostile())
    assert shared == []
    ((gamma, before),) = fields
    assert gamma.value == before
    text = caplog.text
    assert "refused a share request" in text and "refused a upload request" in text
    served.live.apply_pending()
    assert served.live.frame() is not None


@pytest.mark.parametrize("port", ["99999", "-5", "http"])
def test_bad_port_is_one_line_exit_2(port, capsys):
    assert main(["serve", "--port", port]) == 2
    err = capsys.readouterr().err
    assert err == f"stepsafe: error: --port = {port}: expected 0..65535 (0: any free port)\n"


def test_port_in_use_is_exit_2_unless_any_port(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["serve", "--port", str(port), "--paused"]) == 2
    err = capsys.readouterr().err
    assert err.endswith(
        f"stepsafe: error: --port = {port}: in use (--port 0 takes any free port)\n"
    )


def test_bad_allow_origin_is_exit_2(capsys):
    assert main(["serve", "--allow-origin", "evil.example"]) == 2
    assert capsys.readouterr().err == (
        "stepsafe: error: --allow-origin = 'evil.example': expected scheme://host[:port]\n"
    )


def test_symlink_leaving_the_user_folder_is_not_listed(tmp_path):
    outside = tmp_path / "outside.toml"
    outside.write_text("x = 1\n")
    user = tmp_path / "scenes"
    user.mkdir()
    (user / "mine.toml").write_text("x = 1\n")
    (user / "escape.toml").symlink_to(outside)
    labels = set(scene_catalogue(user))
    assert "user: mine.toml" in labels and "user: escape.toml" not in labels
