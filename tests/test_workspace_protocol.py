"""The workspace's WebSocket protocol on a real loopback server: every message type, the
token, Host and Origin checks, malformed, oversized and out-of-order messages, roles."""

from __future__ import annotations

import asyncio
import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import aiohttp
import pytest

from vrteach.teach import demonstrate
from vrteach.workspace.protocol import MAX_MESSAGE_BYTES, MESSAGES, SCHEMA, markdown_table
from vrteach.workspace.server import ServerThread, WorkspaceServer
from vrteach.workspace.session import Session, choose_layout

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = {"t": 0.0, "pos": [0.0, 150.0, 200.0], "rot": [1.0, 0.0, 0.0, 0.0], "fingers": [6.0] * 10}


@pytest.fixture
def server(tmp_path: Path) -> Iterator[ServerThread]:
    session = Session(choose_layout("peg-in-hole"), tmp_path)
    thread = ServerThread(WorkspaceServer(session))
    yield thread
    thread.stop()
    session.close()


def _base(server: ServerThread) -> str:
    return f"http://127.0.0.1:{server.server.port}"


def _ws_url(server: ServerThread, token: str | None = None) -> str:
    return f"ws://127.0.0.1:{server.server.port}/ws?token={token or server.server.token}"


def _origin(server: ServerThread) -> dict[str, str]:
    return {"Origin": _base(server)}


class Client:
    """A socket client that keeps every message it got, by type."""

    def __init__(self, ws: aiohttp.ClientWebSocketResponse) -> None:
        self.ws = ws
        self.got: list[dict[str, Any]] = []

    async def send(self, obj: Any) -> None:
        await self.ws.send_str(obj if isinstance(obj, str) else json.dumps(obj))

    async def next(self, kind: str | None = None, timeout: float = 20.0) -> dict[str, Any]:
        while True:
            msg = await self.ws.receive_json(timeout=timeout)
            self.got.append(msg)
            if kind is None or msg["type"] == kind:
                return msg

    async def hello(self, role: str = "control") -> dict[str, Any]:
        await self.send({"type": "hello", "schema": SCHEMA, "role": role})
        return await self.next("welcome")


async def _connect(session: aiohttp.ClientSession, server: ServerThread) -> Client:
    ws = await session.ws_connect(_ws_url(server), headers=_origin(server))
    return Client(ws)


def run(coro: Any) -> Any:
    return asyncio.run(coro)


# --- HTTP: token, Host ---------------------------------------------------------------------


def test_page_needs_the_token_and_this_host(server: ServerThread) -> None:
    async def go() -> None:
        async with aiohttp.ClientSession() as http:
            async with http.get(f"{_base(server)}/") as r:
                assert r.status == 403
                assert "needs its token" in await r.text()
            async with http.get(f"{_base(server)}/?token=wrong") as r:
                assert r.status == 403
            async with http.get(f"{_base(server)}/?token={server.server.token}") as r:
                assert r.status == 200
                assert '<script type="module" src="/static/app.js">' in await r.text()
                assert r.headers["Cache-Control"] == "no-store"
            headers = {"Host": f"evil.example:{server.server.port}"}
            async with http.get(server.url, headers=headers) as r:
                assert r.status == 421
            async with http.get(f"{_base(server)}/static/app.js") as r:
                assert r.status == 200
                assert "javascript" in r.headers["Content-Type"]
            async with http.get(f"{_base(server)}/static/../session.py") as r:
                assert r.status in (403, 404)

    run(go())


def test_url_has_a_long_random_token(tmp_path: Path) -> None:
    a = WorkspaceServer(Session(choose_layout("bridge"), tmp_path))
    b = WorkspaceServer(Session(choose_layout("bridge"), tmp_path))
    assert a.token != b.token
    assert re.fullmatch(r"http://127\.0\.0\.1:0/\?token=[A-Za-z0-9_-]{24}", a.url())


def test_socket_needs_token_and_same_origin(server: ServerThread) -> None:
    async def go() -> None:
        async with aiohttp.ClientSession() as http:
            for url, headers in (
                (_ws_url(server, "nope"), _origin(server)),
                (_ws_url(server), {"Origin": "http://evil.example"}),
                (_ws_url(server), {"Origin": f"http://localhost:{server.server.port + 1}"}),
            ):
                with pytest.raises(aiohttp.WSServerHandshakeError) as err:
                    await http.ws_connect(url, headers=headers)
                assert err.value.status == 403
            # A non-browser client sends no Origin: the token alone admits it.
            ws = await http.ws_connect(_ws_url(server))
            c = Client(ws)
            assert (await c.hello())["role"] == "control"
            await ws.close()

    run(go())


# --- message checks --------------------------------------------------------------------------


BAD = [
    (
        "{not json",
        "protocol/bad-json",
        "not JSON (Expecting property name enclosed in double quotes)",
    ),
    ("[1, 2]", "protocol/not-object", "a message is a JSON object with a 'type'"),
    ('{"type": "dance"}', "protocol/unknown-type", "unknown message type 'dance'"),
    ('{"type": "welcome"}', "protocol/unknown-type", "unknown message type 'welcome'"),
    ('{"kind": "ping"}', "protocol/unknown-type", "unknown message type None"),
    ('{"type": "sample", "epoch": 0}', "protocol/missing-field", "sample: missing field 'sample'"),
    (
        '{"type": "sample", "epoch": "0", "sample": {}}',
        "protocol/bad-field",
        "sample: field 'epoch' must be an integer, not \"0\"",
    ),
    (
        '{"type": "sample", "epoch": true, "sample": {}}',
        "protocol/bad-field",
        "sample: field 'epoch' must be an integer, not true",
    ),
    ('{"type": "undo", "all": true}', "protocol/bad-field", "undo: unknown field 'all'"),
]


def test_malformed_messages_get_errors_and_the_session_goes_on(server: ServerThread) -> None:
    async def go() -> None:
        async with aiohttp.ClientSession() as http:
            c = await _connect(http, server)
            await c.hello()
            for text, code, message in BAD:
                await c.send(text)
                err = await c.next("error")
                assert (err["code"], err["message"]) == (code, message), text
            await c.send({"type": "ping", "n": 7})
            assert await c.next("pong") == {"type": "pong", "n": 7}

    run(go())


def test_oversized_message_is_refused_with_an_error(server: ServerThread) -> None:
    async def go() -> None:
        async with aiohttp.ClientSession() as http:
            c = await _connect(http, server)
            await c.hello()
            big = json.dumps({"type": "ping", "n": "x" * MAX_MESSAGE_BYTES})
            await c.send(big)
            err = await c.next("error")
            assert err["code"] == "protocol/too-large"
            assert err["message"] == (
                f"message of {len(big)} bytes is longer than the limit of {MAX_MESSAGE_BYTES}"
            )
            await c.send({"type": "ping"})
            assert (await c.next("pong"))["type"] == "pong"

    run(go())


def test_out_of_order_messages(server: ServerThread) -> None:
    async def go() -> None:
        async with aiohttp.ClientSession() as http:
            c = await _connect(http, server)
            await c.send({"type": "sample", "epoch": 0, "sample": SAMPLE})
            err = await c.next("error")
            assert (err["code"], err["message"]) == ("protocol/order", "sample before hello")
            await c.send({"type": "hello", "schema": "vrteach-workspace/0"})
            err = await c.next("error")
            assert err["code"] == "protocol/schema"
            assert (
                err["message"]
                == "this server speaks vrteach-workspace/1, the page 'vrteach-workspace/0'"
            )
            welcome = await c.hello()
            assert welcome["state"] == "q0" and welcome["commands"] == [] and welcome["epoch"] == 0
            await c.send({"type": "hello", "schema": SCHEMA})
            assert (await c.next("error"))["message"] == "hello sent twice"
            # Time must increase; a sample of a later epoch than the session's is refused.
            await c.send({"type": "sample", "epoch": 0, "sample": {**SAMPLE, "t": 1.0}})
            assert (await c.next("feedback"))["t"] == 1.0
            await c.send({"type": "sample", "epoch": 0, "sample": {**SAMPLE, "t": 0.5}})
            err = await c.next("error")
            assert err["code"] == "protocol/time-order"
            assert err["message"] == "sample 2: time goes backwards: t = 0.5 after t = 1"
            await c.send({"type": "sample", "epoch": 3, "sample": {**SAMPLE, "t": 2.0}})
            err = await c.next("error")
            assert err["message"] == "sample of epoch 3, the session is at epoch 0"
            bad = {**SAMPLE, "t": 1.1, "fingers": [6.0] * 9}
            await c.send({"type": "sample", "epoch": 0, "sample": bad})
            err = await c.next("error")
            assert (err["code"], err["message"]) == (
                "protocol/finger-count",
                "sample 2: 'fingers' has 9 finger angles, expected 10",
            )
            await c.send({"type": "undo"})
            assert (await c.next("error"))["code"] == "workspace/undo-empty"
            session = server.server.backend
            assert isinstance(session, Session) and len(session.samples) == 1

    run(go())


def test_one_controller_others_watch_and_take_over(server: ServerThread) -> None:
    async def go() -> None:
        async with aiohttp.ClientSession() as http:
            a = await _connect(http, server)
            b = await _connect(http, server)
            assert (await a.hello())["role"] == "control"
            assert (await b.hello())["role"] == "watch"
            await b.send({"type": "sample", "epoch": 0, "sample": SAMPLE})
            err = await b.next("error")
            assert err["code"] == "protocol/not-controlling"
            assert err["message"] == "sample: this client watches; another one controls the session"
            await a.send({"type": "sample", "epoch": 0, "sample": SAMPLE})
            assert (await a.next("feedback"))["t"] == 0.0
            assert (await b.next("feedback"))["t"] == 0.0  # watchers see everything
            await a.ws.close()
            assert await b.next("role") == {"type": "role", "role": "control"}
            await b.send({"type": "sample", "epoch": 0, "sample": {**SAMPLE, "t": 0.1}})
            assert (await b.next("feedback"))["t"] == 0.1

    run(go())


# --- the whole vocabulary ---------------------------------------------------------------------


def test_every_message_type_in_one_session(server: ServerThread) -> None:
    """A demonstration over the socket: each client type sent, each server type received."""
    stream = demonstrate("peg-in-hole", seed=2)

    async def go() -> tuple[set[str], set[str], Client]:
        async with aiohttp.ClientSession() as http:
            c = await _connect(http, server)
            await c.hello()
            await c.send({"type": "run"})
            err = await c.next("error")
            assert (err["code"], err["message"]) == (
                "workspace/run-empty",
                "nothing to run: demonstrate first",
            )
            await c.ws.close()
        sent: set[str] = set()
        async with aiohttp.ClientSession() as http:
            c = await _connect(http, server)
            w = await _connect(http, server)
            await c.hello()
            sent.add("hello")
            await w.hello("watch")
            await w.send({"type": "ping"})
            sent.add("ping")
            await w.next("pong")
            for s in stream:
                await c.send({"type": "sample", "epoch": 0, "sample": s.to_json()})
            sent.add("sample")
            hand = {"t": 99.0, "handedness": "right", "joints": {"palm": {}}}
            await c.send({"type": "xr_hand", "epoch": 0, "hand": hand})
            sent.add("xr_hand")
            err = await c.next("error")
            assert (err["code"], err["message"]) == (
                "xr/unknown-joint",
                "xr_hand: unknown hand joint 'palm'",
            )
            await c.send({"type": "undo"})
            sent.add("undo")
            undone = await c.next("undone")
            assert undone["removed"] == "put PEG GREEN into HOLE RED"
            assert [x["paper"] for x in undone["commands"]] == ["pick_up PEG GREEN"]
            assert undone["epoch"] == 1
            await c.send({"type": "save"})
            sent.add("save")
            saved = await c.next("saved")
            assert saved["files"][:4] == [
                "demo.glove.jsonl",
                "commands.txt",
                "recognition.json",
                "storyboard.png",
            ]
            await c.send({"type": "run"})
            sent.add("run")
            result = await c.next("run_result", timeout=120)
            assert result["failure"]["stage"] == "recognise"  # the undo left the peg in the hand
            await c.ws.close()
            await w.next("role")
            return sent, {m["type"] for m in c.got + w.got}, c

    sent, received, c = run(go())
    commands = [m["paper"] for m in c.got if m["type"] == "command"]
    assert commands == ["pick_up PEG GREEN", "put PEG GREEN into HOLE RED"]
    events = [m for m in c.got if m["type"] == "event"]
    assert {e["symbol"] for e in events} == {"close", "open", "moving"}
    assert all(set(e) == {"type", "symbol", "paper", "detail", "t", "from", "to"} for e in events)
    assert sent | received == set(MESSAGES)


def test_feedback_carries_the_servers_scene(tmp_path: Path) -> None:
    session = Session(choose_layout("peg-in-hole"), tmp_path)
    replies = session.push(SAMPLE, 0)
    assert [r["type"] for r in replies] == ["feedback"]
    fb = replies[0]
    assert fb["state"] == "q0" and fb["closure"] == -0.03
    assert fb["scene"]["gripper"] == {
        "position": [0.0, 150.0, 200.0],
        "yaw": 0.0,
        "opening": 60.0,
        "holding": None,
    }
    assert [p["name"] for p in fb["scene"]["parts"]] == ["peg green", "hole red"]
    assert fb["scene"]["colours"] == {}
    session.close()


# --- the registry is the documentation --------------------------------------------------------


def test_docs_message_table_matches_the_registry() -> None:
    text = (ROOT / "docs" / "workspace.md").read_text("utf-8")
    start = text.index("<!-- messages:start -->") + len("<!-- messages:start -->\n")
    end = text.index("<!-- messages:end -->")
    assert text[start:end] == markdown_table(), "regenerate: python -m vrteach.workspace.protocol"


def test_registry_directions_and_fields_are_documented() -> None:
    for m in MESSAGES.values():
        assert m.direction in ("client", "server")
        assert m.doc.endswith((".", ")")), m.name
        for f in m.fields:
            assert f.kind in ("string", "number", "integer", "boolean", "object", "array", "any")
            assert f.doc, (m.name, f.name)
