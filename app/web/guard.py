"""Who may talk to the web app: its own page only, no share tunnel, no stray uploads.

A websocket is not covered by the browser's same-origin policy: any page open in the same
browser may connect to ``ws://127.0.0.1:8080`` and drive the session, and a DNS-rebinding page
may even load it under its own name. So every HTTP request and websocket handshake passes
:class:`OriginPolicy` first:

- ``Host`` must name the server: when bound to loopback, a loopback name (``127.0.0.1``,
  ``localhost``, ``[::1]``) with the bound port; when bound to one address, that address or a
  loopback name; when bound to all interfaces, any name (the CLI warns about that binding).
- ``Origin``, which browsers send on every websocket handshake, must be the page's own
  (``http://`` + the request's ``Host``) or one the user allowed (``--allow-origin``). A request
  without ``Origin`` is not from a web page (a script on this machine) and passes.

viser 1.1 (pinned) offers no hook for this: :func:`guarded_server` wraps the
``websockets.asyncio.server.serve`` call that ``viser.ViserServer`` makes while it starts (it
binds before its constructor returns), adding the check in front of viser's own HTTP handler.
:func:`refuse_share_and_uploads` then removes viser's share-tunnel handler (a client's
``ShareUrlRequest`` would open a public tunnel to this session) and its upload handler (the app
has no upload input, yet viser would set any input's value to an upload object).
A test pins both against viser's internals, so a viser upgrade that moves them fails loudly.
"""

from __future__ import annotations

import contextlib
import http
import inspect
import ipaddress
import logging
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

log = logging.getLogger("stepsafe.web")

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1")
"""Host names that reach a loopback-bound server."""

_ALL_INTERFACES = ("0.0.0.0", "::", "")


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or ``localhost``) is a loopback address."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _split_host(value: str) -> tuple[str, int | None] | None:
    """``"name:port"`` / ``"[v6]:port"`` -> (name, port); ``None`` when malformed."""
    try:
        parts = urlsplit(f"//{value}")
        return (parts.hostname or "").lower(), parts.port
    except ValueError:
        return None


@dataclass(frozen=True)
class OriginPolicy:
    """Which ``Host`` and ``Origin`` headers the server answers.

    Args:
        bind_host: the address the server is bound to.
        allow_origins: further origins allowed to connect (``scheme://host[:port]``), for a
            deliberate exception such as a reverse proxy.
    """

    bind_host: str
    allow_origins: tuple[str, ...] = ()

    def refusal(self, headers: Any, port: int) -> str | None:
        """Why a request with these headers to ``port`` is refused, or ``None`` to accept it."""
        host = headers.get("Host")
        if host is None:
            return "no Host header"
        split = _split_host(host)
        if split is None or not split[0]:
            return f"Host {host!r} is malformed"
        name, host_port = split
        if self.bind_host not in _ALL_INTERFACES:
            names = set(LOOPBACK_NAMES)
            if not is_loopback(self.bind_host):
                names.add(self.bind_host.lower().strip("[]"))
            if name not in names or (host_port or 80) != port:
                return f"Host {host!r} does not name this server"
        origin = headers.get("Origin")
        if origin is None:
            return None  # not a browser page: a local script
        if origin.rstrip("/") in {o.rstrip("/") for o in self.allow_origins}:
            return None
        if origin.rstrip("/").lower() != f"http://{host}".lower():
            return f"cross-origin connection from {origin!r} refused"
        return None


def check_origin(value: str) -> str:
    """An ``--allow-origin`` value, checked: ``scheme://host[:port]`` and nothing else."""
    try:
        parts = urlsplit(value)
        parts.port  # noqa: B018 (raises on a bad port)
    except ValueError:
        parts = None
    if (
        parts is None
        or parts.scheme not in ("http", "https")
        or not parts.hostname
        or parts.path not in ("", "/")
        or parts.query
        or parts.fragment
    ):
        raise ValueError(f"--allow-origin = {value!r}: expected scheme://host[:port]")
    return value.rstrip("/")


@contextlib.contextmanager
def guarded_server(policy: OriginPolicy) -> Iterator[None]:
    """While active, websocket servers started in this process answer only what ``policy``
    accepts. Wrap the construction of ``viser.ViserServer`` in it."""
    import websockets.asyncio.server as ws_server

    original = ws_server.serve

    def serve(handler: Any, *args: Any, process_request: Any = None, **kwargs: Any) -> Any:
        async def guard(connection: Any, request: Any) -> Any:
            port = int(connection.local_address[1])
            why = policy.refusal(request.headers, port)
            if why is not None:
                log.warning("refused a request to %s: %s", request.path, why)
                return connection.respond(http.HTTPStatus.FORBIDDEN, f"{why}\n")
            if process_request is None:
                return None
            answer = process_request(connection, request)
            return await answer if inspect.isawaitable(answer) else answer

        return original(handler, *args, process_request=guard, **kwargs)

    ws_server.serve = serve
    try:
        yield
    finally:
        ws_server.serve = original


def refuse_share_and_uploads(server: Any) -> None:
    """Remove viser's share-tunnel and upload handlers from ``server`` (a ``ViserServer``) and
    log each such request once as refused."""
    from viser import _messages

    interface = server._websock_server  # noqa: SLF001 (viser 1.1: no public accessor; pinned)
    _refuse(
        interface,
        (
            (_messages.ShareUrlRequest, "share"),
            (_messages.ShareUrlDisconnect, "share"),
            (_messages.FileTransferStartUpload, "upload"),
            (_messages.FileTransferPart, "upload"),
        ),
    )


def refuse_client_uploads(client: Any) -> None:
    """The same for uploads aimed at a client's own GUI (``client.gui`` registers its upload
    handlers on the client's connection, not the server's): call once the client's GUI exists."""
    from viser import _messages

    connection = client._websock_connection  # noqa: SLF001 (viser 1.1: no public accessor)
    _refuse(
        connection,
        ((_messages.FileTransferStartUpload, "upload"), (_messages.FileTransferPart, "upload")),
    )


def _refuse(interface: Any, kinds: tuple) -> None:
    refused: set[str] = set()

    def refuse(kind: str):
        def handler(client_id: int, message: Any) -> None:
            if kind not in refused:
                refused.add(kind)
                log.warning("refused a %s request from client %s", kind, client_id)

        return handler

    for cls, kind in kinds:
        with contextlib.suppress(AssertionError, KeyError):  # none registered: none to remove
            interface.unregister_handler(cls)
        interface.register_handler(cls, refuse(kind))
