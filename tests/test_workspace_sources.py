"""A live serial glove feeding a workspace session (pyserial's loop:// as the port)."""

from __future__ import annotations

import asyncio
import json
import time
from pathlib import Path

import aiohttp
import serial

from vrteach.teach import demonstrate
from vrteach.teach.glove import read_glove
from vrteach.teach.live import LiveGlove, format_csv
from vrteach.workspace.protocol import SCHEMA
from vrteach.workspace.server import ServerThread, WorkspaceServer
from vrteach.workspace.session import Session, choose_layout
from vrteach.workspace.sources import GloveFeed


def _wait(predicate: object, seconds: float = 60.0) -> None:
    deadline = time.monotonic() + seconds
    while not predicate():  # type: ignore[operator]
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def test_a_serial_glove_drives_the_session_and_the_pages_watch(tmp_path: Path) -> None:
    stream = demonstrate("peg-in-hole", seed=5)
    port = serial.serial_for_url("loop://", timeout=0.2)
    session = Session(choose_layout("peg-in-hole"), tmp_path)
    server = WorkspaceServer(session)
    thread = ServerThread(server)
    feed = GloveFeed(LiveGlove(port, header=session.header), session, server)
    ws_url = thread.url.replace("http://", "ws://").replace("/?token=", "/ws?token=")

    async def page() -> list[dict[str, object]]:
        got: list[dict[str, object]] = []
        async with aiohttp.ClientSession() as http, http.ws_connect(ws_url) as ws:
            await ws.send_str(json.dumps({"type": "hello", "schema": SCHEMA}))
            welcome = await ws.receive_json(timeout=30)
            assert welcome["source"] == "glove loop://"
            await ws.send_str(
                json.dumps({"type": "sample", "epoch": 0, "sample": stream.sample(0).to_json()})
            )
            err = await ws.receive_json(timeout=30)
            assert err["code"] == "workspace/source"
            assert err["message"] == "sample: this session's samples come from the glove loop://"
            feed.start(thread.loop)
            # Shifted by 100 s: the session's clock starts at 0 whatever the glove's says.
            for s in stream:
                shifted = type(s)(s.t + 100.0, s.pos, s.rot, s.fingers)
                port.write(format_csv(shifted).encode())
            while len([m for m in got if m["type"] == "command"]) < 2:
                got.append(await ws.receive_json(timeout=30))
        return got

    try:
        got = asyncio.run(page())
        _wait(lambda: len(session.samples) == len(stream))
    finally:
        feed.stop()
        thread.stop()
    papers = [m["paper"] for m in got if m["type"] == "command"]
    assert papers == ["pick_up PEG GREEN", "put PEG GREEN into HOLE RED"]
    assert session.samples[0].t == 0.0
    on_disk = read_glove(session.recording.path)
    assert len(on_disk) == len(stream)
    assert [round(s.t - on_disk.sample(0).t, 4) for s in on_disk][:3] == [0.0, 0.0167, 0.0333]
    session.close()


def test_after_an_undo_the_glove_clock_continues_from_the_kept_sample(tmp_path: Path) -> None:
    stream = demonstrate("peg-in-hole", seed=5)
    session = Session(choose_layout("peg-in-hole"), tmp_path)
    feed = GloveFeed(LiveGlove(serial.serial_for_url("loop://", timeout=0.1)), session, None)  # type: ignore[arg-type]
    for s in stream:
        session.push_sample(feed.stamp(s))
    session.undo()
    kept = session.samples[-1].t
    nxt = feed.stamp(stream.sample(len(stream) - 1))
    assert round(nxt.t - kept, 6) == round(1 / 60, 6)
    feed.glove.close()
    session.close()
