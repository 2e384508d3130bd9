"""``stepsafe serve [SCENE]``: the web app, a viser server for live scenario editing.

Opens ``SCENE`` (a scene file or a shipped scene's name; default: the playground scene, a path
with a static and a moving obstacle), walks it with the MuJoCo biped in real time and prints
the URL to open. It binds to loopback unless ``--host`` says otherwise (and warns when bound
to all interfaces). Ctrl-C stops it cleanly: the loop and render threads are joined and the
port is freed.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controllers.errors import StepsafeError

_ALL_INTERFACES = ("0.0.0.0", "::", "")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scene", metavar="SCENE", nargs="?", help="scene file or shipped name")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback)")
    parser.add_argument("--port", default="8080", help="port (0: any free one)")
    parser.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="ORIGIN",
        help="also accept websocket connections from this origin (scheme://host[:port]); "
        "by default only the page's own origin may connect",
    )
    parser.add_argument(
        "--user-dir",
        type=Path,
        default=Path("scenes"),
        help="folder of your own *.toml scenes offered by the picker (default ./scenes)",
    )
    parser.add_argument("--paused", action="store_true", help="start paused")
    parser.add_argument("--speed", type=float, default=1.0, help="simulation speed factor")


def parse_port(text: str) -> int:
    """``--port``'s value: a TCP port number, or 0 for any free one."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise StepsafeError(f"--port = {text}: expected 0..65535 (0: any free port)")
    return value


@dataclass
class ServedApp:
    """A running web app: the viser server, the live session and the GUI on top."""

    server: Any
    live: Any
    web: Any
    intake: Any = None
    """the :mod:`app.web.intake` door (its ``refused`` counts refused client messages)"""

    @property
    def port(self) -> int:
        return int(self.server.get_port())

    def url(self, host: str) -> str:
        shown = "127.0.0.1" if host in _ALL_INTERFACES else host
        return f"http://{shown}:{self.port}"

    def stop(self) -> None:
        """Stop the render thread, the simulation loop and the server (frees the port)."""
        self.web.stop()
        self.live.stop()
        self.server.stop()


def start_app(
    scene=None,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    user_dir: Path | None = None,
    playing: bool = True,
    speed: float = 1.0,
    preview: int = 10,
    allow_origins: tuple[str, ...] = (),
) -> ServedApp:
    """Start the server, the session loop and the render thread; :meth:`ServedApp.stop` ends
    them all.

    Only the page's own origin (and ``allow_origins``) may connect, and share and upload
    requests are refused (:mod:`app.web.guard`). A ``port`` other than 0 that is in use is a
    :class:`~controllers.errors.StepsafeError` (viser would silently take the next one).
    """
    import viser

    from app.web import intake
    from app.web.guard import OriginPolicy, guarded_server, refuse_share_and_uploads
    from app.web.gui import WebApp
    from app.web.inputs import default_scene
    from app.web.live import LiveSession

    live = LiveSession(scene or default_scene(), speed=speed, preview=preview)
    with guarded_server(OriginPolicy(host, tuple(allow_origins))):
        server = viser.ViserServer(host=host, port=port, verbose=False)
    try:
        if port != 0 and server.get_port() != port:
            raise StepsafeError(f"--port = {port}: in use (--port 0 takes any free port)")
        refuse_share_and_uploads(server)
        door = intake.install(server, live.report)
        web = WebApp(server, live, user_dir=user_dir, door=door)
        if playing:
            from app.web.edits import Play

            live.submit(Play())
        live.start()
        web.start()
    except BaseException:
        live.stop()
        server.stop()
        raise
    return ServedApp(server, live, web, door)


def run(args: argparse.Namespace) -> int:
    from app.scenes.scene import load_scene
    from app.web.guard import check_origin

    port = parse_port(str(args.port))
    try:
        origins = tuple(check_origin(o) for o in args.allow_origin)
    except ValueError as exc:
        raise StepsafeError(str(exc)) from None

    scene = load_scene(args.scene) if args.scene else None
    if args.host in _ALL_INTERFACES:
        print(
            f"stepsafe: warning: bound to all interfaces ({args.host or '*'}): anyone on the "
            "network can open and edit this session",
            file=sys.stderr,
        )
    stop = threading.Event()
    # SIGTERM (a service manager, `kill`) stops as cleanly as Ctrl-C does. Both are handled
    # from before the server starts, so a signal during start-up cannot leave a traceback.
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    app = None
    try:
        app = start_app(
            scene,
            host=args.host,
            port=port,
            user_dir=args.user_dir,
            playing=not args.paused,
            speed=args.speed,
            allow_origins=origins,
        )
        print(f"stepsafe serve: open {app.url(args.host)}  (Ctrl-C to stop)", flush=True)
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        if app is not None:
            app.stop()
    print("stepsafe serve: stopped", flush=True)
    return 0
