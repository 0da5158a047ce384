"""The workspace's local server (aiohttp): the page, its static files, one WebSocket.

aiohttp serves HTTP, WebSocket and static files from one asyncio server and is
well kept; nothing else is needed. Security, in order of the checks:

- it binds ``127.0.0.1`` unless told otherwise;
- the page (``/``) and the socket (``/ws``) need the session's random token
  (``?token=…``, compared in constant time); static files are the package's own
  and carry nothing of the session;
- the ``Host`` header must name this server (against DNS rebinding) and a
  browser's ``Origin`` must be this server's;
- a message longer than :data:`~vrteach.workspace.protocol.MAX_MESSAGE_BYTES`,
  malformed, out of order or not allowed is answered with an ``error`` message
  and the session goes on;
- one client controls the session; the others watch (they get every broadcast
  and may only ``ping``); when the controller leaves, the oldest watcher controls.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import logging
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Protocol

from aiohttp import WSMsgType, web

from vrteach.lang.errors import UserError
from vrteach.workspace.errors import ProtocolError
from vrteach.workspace.protocol import (
    MAX_MESSAGE_BYTES,
    SCHEMA,
    Message,
    error_message,
    message,
    parse_client,
)

log = logging.getLogger("vrteach.workspace")

STATIC = Path(str(resources.files("vrteach.workspace") / "static"))
"""The page's files inside the installed package."""

Reply = dict[str, Any]


class Backend(Protocol):
    """What the server serves: a live :class:`~vrteach.workspace.session.Session` or a
    replay (:class:`~vrteach.workspace.replay.Replay`); the server routes messages to it."""

    def welcome(self, role: str) -> Reply:
        """The ``welcome`` message for a client granted ``role``."""

    def handle(self, msg: Message) -> list[Reply]:
        """Replies (broadcast to every client) to a controlling client's message."""

    def prepare_run(self) -> Callable[[Callable[[Reply], None]], list[Reply]]:
        """For ``run``: a job (run in a worker thread, on a snapshot of the session) that
        reports each ``run_stage`` to its hook and returns the closing messages."""


@dataclass(eq=False)
class _Client:
    ws: web.WebSocketResponse
    role: str = "watch"
    greeted: bool = False


@dataclass
class WorkspaceServer:
    """One backend behind a token on a local port."""

    backend: Backend
    host: str = "127.0.0.1"
    port: int = 0
    token: str = field(default_factory=lambda: secrets.token_urlsafe(18))
    clients: list[_Client] = field(default_factory=list)
    running: bool = False
    _runner: web.AppRunner | None = None
    _task: asyncio.Task[None] | None = None
    timings: list[tuple[float, float]] | None = None
    """When a list, each handled message's (wall, thread CPU) seconds from its arrival to
    its replies sent (benchmarks)."""

    # --- the application -------------------------------------------------------------------

    def app(self) -> web.Application:
        """The aiohttp application (also what tests drive with a test client)."""
        app = web.Application(client_max_size=MAX_MESSAGE_BYTES)
        app.router.add_get("/", self._page)
        app.router.add_get("/ws", self._socket)
        app.router.add_static("/static/", STATIC, follow_symlinks=False)
        return app

    def url(self) -> str:
        """The page's address with the token."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/?token={self.token}"

    async def start(self) -> str:
        """Listen; the page's URL (the real port when ``port`` was 0)."""
        self._runner = web.AppRunner(self.app(), access_log=None)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        server = site._server
        if self.port == 0 and server is not None:
            sockets = getattr(server, "sockets", None) or []
            self.port = int(sockets[0].getsockname()[1])
        return self.url()

    async def stop(self) -> None:
        """Close every socket and stop listening."""
        for c in list(self.clients):
            await c.ws.close()
        if self._runner is not None:
            await self._runner.cleanup()

    # --- checks -----------------------------------------------------------------------------

    def _token_ok(self, request: web.Request) -> bool:
        given = request.query.get("token", "")
        return hmac.compare_digest(given.encode(), self.token.encode())

    def _host_ok(self, request: web.Request) -> bool:
        host = request.headers.get("Host", "")
        names = {self.host, "127.0.0.1", "localhost", "[::1]"}
        return any(host == f"{n}:{self.port}" for n in names) or self.port == 0

    def _origin_ok(self, request: web.Request) -> bool:
        origin = request.headers.get("Origin")
        if origin is None:
            return True  # not a browser: the token is the check
        return origin == f"http://{request.headers.get('Host', '')}"

    async def _page(self, request: web.Request) -> web.StreamResponse:
        if not self._host_ok(request):
            return web.Response(status=421, text="wrong Host for this workspace\n")
        if not self._token_ok(request):
            return web.Response(
                status=403,
                text="This workspace needs its token: open the address `vrteach workspace` "
                "printed (…/?token=…).\n",
            )
        page = (STATIC / "index.html").read_text("utf-8")
        return web.Response(
            text=page, content_type="text/html", headers={"Cache-Control": "no-store"}
        )

    # --- the socket -------------------------------------------------------------------------

    async def _socket(self, request: web.Request) -> web.StreamResponse:
        if not self._host_ok(request):
            return web.Response(status=421, text="wrong Host\n")
        if not self._token_ok(request):
            return web.Response(status=403, text="bad or missing token\n")
        if not self._origin_ok(request):
            return web.Response(status=403, text="cross-origin socket refused\n")
        # aiohttp closes on frames past max_msg_size; ours answers up to this with an error.
        ws = web.WebSocketResponse(max_msg_size=16 * MAX_MESSAGE_BYTES, heartbeat=20.0)
        await ws.prepare(request)
        client = _Client(ws)
        self.clients.append(client)
        try:
            async for frame in ws:
                if frame.type in (WSMsgType.TEXT, WSMsgType.BINARY):
                    await self._receive(client, frame.data)
                elif frame.type == WSMsgType.ERROR:
                    break
        finally:
            self.clients.remove(client)
            if client.role == "control":
                await self._promote()
        return ws

    async def _promote(self) -> None:
        for c in self.clients:
            if c.greeted:
                c.role = "control"
                await self._send(c, message("role", role="control"))
                return

    async def _send(self, client: _Client, reply: Reply) -> None:
        if not client.ws.closed:
            with contextlib.suppress(ConnectionResetError):
                await client.ws.send_str(json.dumps(reply))

    async def broadcast(self, reply: Reply) -> None:
        """Send a message to every greeted client."""
        text = json.dumps(reply)
        for c in list(self.clients):
            if c.greeted and not c.ws.closed:
                with contextlib.suppress(ConnectionResetError):
                    await c.ws.send_str(text)

    async def _receive(self, client: _Client, data: str | bytes) -> None:
        started, cpu = time.perf_counter(), time.thread_time()
        msg_type: str | None = None
        try:
            msg = parse_client(data)
            msg_type = msg.type
            await self._route(client, msg)
        except ProtocolError as exc:
            await self._send(client, error_message(exc))
        except UserError as exc:
            err = ProtocolError(exc.message, code=exc.code, hint=exc.hint, in_reply_to=msg_type)
            await self._send(client, error_message(err))
        if self.timings is not None:
            self.timings.append((time.perf_counter() - started, time.thread_time() - cpu))

    async def _route(self, client: _Client, msg: Message) -> None:
        if msg.type == "hello":
            if client.greeted:
                raise ProtocolError("hello sent twice", code="protocol/order", in_reply_to="hello")
            if msg.body["schema"] != SCHEMA:
                raise ProtocolError(
                    f"this server speaks {SCHEMA}, the page {msg.body['schema']!r}",
                    code="protocol/schema",
                    hint="reload the page (it may be from another vrteach version)",
                    in_reply_to="hello",
                )
            wants = msg.body.get("role", "control")
            if wants not in ("control", "watch"):
                raise ProtocolError(
                    f"role must be control or watch, not {wants!r}",
                    code="protocol/bad-field",
                    in_reply_to="hello",
                )
            taken = any(c.role == "control" for c in self.clients if c is not client)
            client.role = "control" if wants == "control" and not taken else "watch"
            client.greeted = True
            await self._send(client, self.backend.welcome(client.role))
            return
        if not client.greeted:
            raise ProtocolError(
                f"{msg.type} before hello", code="protocol/order", in_reply_to=msg.type
            )
        if msg.type == "ping":
            await self._send(client, message("pong", n=msg.body.get("n")))
            return
        if client.role != "control":
            raise ProtocolError(
                f"{msg.type}: this client watches; another one controls the session",
                code="protocol/not-controlling",
                in_reply_to=msg.type,
            )
        if msg.type == "run":
            if self.running:
                raise ProtocolError(
                    "a run is already going", code="workspace/busy", in_reply_to="run"
                )
            job = self.backend.prepare_run()
            self.running = True
            self._task = asyncio.create_task(self._run(job))
            return
        for reply in self.backend.handle(msg):
            await self.broadcast(reply)

    async def _run(self, job: Callable[[Callable[[Reply], None]], list[Reply]]) -> None:
        loop = asyncio.get_running_loop()

        def hook(reply: Reply) -> None:
            asyncio.run_coroutine_threadsafe(self.broadcast(reply), loop)

        try:
            for reply in await asyncio.to_thread(job, hook):
                await self.broadcast(reply)
        except Exception:  # a bug in the run: say so in the page, keep serving
            log.exception("run failed")
            await self.broadcast(
                message(
                    "error",
                    code="internal",
                    message="the run failed: this is a bug (see the console)",
                    in_reply_to="run",
                )
            )
        finally:
            self.running = False


async def serve_forever(
    server: WorkspaceServer,
    ready: Callable[[str], None],
    started: Callable[[asyncio.AbstractEventLoop], None] | None = None,
) -> None:
    """Start ``server``, call ``ready(url)`` (and ``started(loop)``), run until cancelled."""
    url = await server.start()
    ready(url)
    if started is not None:
        started(asyncio.get_running_loop())
    try:
        await asyncio.Event().wait()
    finally:
        await server.stop()


class ServerThread:
    """A server on its own event loop in a background thread (tests, benchmarks,
    ``vrteach view``'s caller): ``url`` once started, :meth:`stop` to end it."""

    def __init__(self, server: WorkspaceServer) -> None:
        import threading

        self.server = server
        self.loop = asyncio.new_event_loop()
        self._started = threading.Event()
        self.url = ""
        self.thread = threading.Thread(target=self._main, name="vrteach-workspace", daemon=True)
        self.thread.start()
        self._started.wait(30)
        if not self.url:
            raise RuntimeError("the workspace server did not start")

    def _main(self) -> None:
        asyncio.set_event_loop(self.loop)
        self.url = self.loop.run_until_complete(self.server.start())
        self._started.set()
        self.loop.run_forever()

    def stop(self) -> None:
        """Stop the server and its thread."""
        fut = asyncio.run_coroutine_threadsafe(self.server.stop(), self.loop)
        fut.result(10)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(10)
