"""WebXR hands in a workspace session: `xr_hand` frames over the socket become the
session's glove samples (``handjoints.sample_from_joints``), recognised live."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path
from typing import Any

import aiohttp
import pytest
from test_workspace_handjoints import PEG_COMMANDS, PEG_IN_HOLE, demonstration

from vrteach.teach import recognise
from vrteach.teach.glove import read_glove
from vrteach.teach.session import load_case
from vrteach.workspace.errors import ProtocolError
from vrteach.workspace.protocol import SCHEMA, Message
from vrteach.workspace.server import ServerThread, WorkspaceServer
from vrteach.workspace.session import Session, choose_layout


def _frames(t0: float = 1000.0) -> list[dict[str, Any]]:
    # A headset's clock: seconds since the page loaded, not 0.
    return [
        {"t": t0 + t, "handedness": "right", "joints": hand.payload()}
        # The operator aims the palm point the session reads (``point="grip"``).
        for t, hand in demonstration(PEG_IN_HOLE, point="grip")
    ]


def _xr(session: Session, hand: dict[str, Any]) -> list[dict[str, Any]]:
    return session.handle(
        Message("xr_hand", {"type": "xr_hand", "epoch": session.epoch, "hand": hand})
    )


def test_tracked_hand_over_the_socket_is_recognised_live(tmp_path: Path) -> None:
    session = Session(choose_layout("peg-in-hole"), tmp_path)
    thread = ServerThread(WorkspaceServer(session))
    ws_url = thread.url.replace("http://", "ws://").replace("/?token=", "/ws?token=")
    frames = _frames()

    async def go() -> list[dict[str, Any]]:
        got: list[dict[str, Any]] = []
        async with aiohttp.ClientSession() as http, http.ws_connect(ws_url) as ws:
            await ws.send_str(json.dumps({"type": "hello", "schema": SCHEMA}))
            welcome = await ws.receive_json(timeout=30)
            assert welcome["xr_frame"] == {"origin": [0.0, 0.75, -0.2], "yaw": 0.0}
            for f in frames:
                await ws.send_str(json.dumps({"type": "xr_hand", "epoch": 0, "hand": f}))
            while sum(m["type"] == "feedback" for m in got) < len(frames):
                got.append(await ws.receive_json(timeout=30))
        return got

    try:
        got = asyncio.run(go())
    finally:
        thread.stop()
    assert [m["text"] for m in got if m["type"] == "command"] == PEG_COMMANDS
    assert not [m for m in got if m["type"] == "error"]
    # The recording starts at 0 and re-reads to the same commands.
    on_disk = read_glove(session.recording.path)
    assert on_disk.sample(0).t == 0.0 and len(on_disk) == len(frames)
    assert recognise(on_disk, load_case("peg-in-hole").layout).texts() == PEG_COMMANDS
    session.close()


def test_one_hand_teaches_frames_are_thinned_and_glitches_skipped(tmp_path: Path) -> None:
    session = Session(choose_layout("peg-in-hole"), tmp_path)
    frames = _frames()
    assert len(_xr(session, frames[0])) == 1  # the right hand teaches from now on
    left = {**frames[1], "handedness": "left"}
    assert _xr(session, left) == []
    assert _xr(session, {**frames[1], "t": frames[0]["t"] + 0.001}) == []  # thinned
    broken = {**frames[1], "joints": dict(frames[1]["joints"])}
    del broken["joints"]["index-finger-tip"]
    assert _xr(session, broken) == []  # a joint lost this frame: skipped
    assert [m["type"] for m in _xr(session, frames[1])] == ["feedback"]
    assert len(session.samples) == 2
    with pytest.raises(ProtocolError) as err:
        _xr(session, {**frames[2], "joints": {"wirst": frames[2]["joints"]["wrist"]}})
    assert err.value.code == "xr/unknown-joint"
    assert err.value.message == "xr_hand: unknown hand joint 'wirst'"
    with pytest.raises(ProtocolError) as err:
        _xr(session, {**frames[2], "t": "soon"})
    assert err.value.message == "xr_hand: 't' must be a number"
    session.close()


def test_after_an_undo_the_headset_clock_continues_from_the_kept_sample(tmp_path: Path) -> None:
    session = Session(choose_layout("peg-in-hole"), tmp_path)
    frames = _frames()
    for f in frames:
        _xr(session, f)
    assert len(session.live.commands) == 2
    session.undo()
    kept = session.samples[-1].t
    late = {**frames[-1], "t": frames[-1]["t"] + 30.0}  # the operator took a break
    assert [m["type"] for m in _xr(session, late)][-1] == "feedback"
    assert round(session.samples[-1].t - kept, 4) == 0.0167  # one tick at 60 Hz
    session.close()
