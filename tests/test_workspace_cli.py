"""``vrteach workspace``, ``workspace-run`` and ``view`` as a user runs them."""

from __future__ import annotations

import asyncio
import json
import re
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path
from typing import Any

import aiohttp

from vrteach.teach import demonstrate, recognise
from vrteach.teach.glove import read_glove
from vrteach.teach.session import load_case
from vrteach.workspace.protocol import SCHEMA


def _vrteach(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vrteach", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
        check=False,
    )


def _serve(args: list[str], cwd: Path) -> tuple[subprocess.Popen[str], str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "vrteach", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
    )
    assert proc.stdout is not None
    head = [proc.stdout.readline() for _ in range(3)]
    found = re.search(r"open (http://\S+)", "".join(head))
    assert found, head
    return proc, found.group(1)


def _stop(proc: subprocess.Popen[str]) -> tuple[int, str]:
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    return proc.returncode, err


async def _welcome(url: str) -> dict[str, Any]:
    ws_url = url.replace("http://", "ws://").replace("/?token=", "/ws?token=")
    async with aiohttp.ClientSession() as http, http.ws_connect(ws_url) as ws:
        await ws.send_str(json.dumps({"type": "hello", "schema": SCHEMA}))
        msg: dict[str, Any] = await ws.receive_json(timeout=120)
        return msg


def test_workspace_prints_its_url_serves_the_page_and_stops(tmp_path: Path) -> None:
    args = ["workspace", "--layout", "peg-in-hole", "--port", "0", "--out", "rec"]
    proc, url = _serve([*args, "--host", "127.0.0.2"], tmp_path)
    assert re.fullmatch(r"http://127\.0\.0\.2:\d+/\?token=[A-Za-z0-9_-]{24}", url)
    with urllib.request.urlopen(url, timeout=30) as r:
        assert r.status == 200
    welcome = asyncio.run(_welcome(url))
    assert (
        welcome["layout"]["name"] == "peg-in-hole-teach" and welcome["cell"] == "peg-in-hole-task"
    )
    code, err = _stop(proc)
    assert code == 0
    assert "warning: serving on 127.0.0.2: anyone who can reach it" in err
    assert (tmp_path / "rec" / "peg-in-hole-teach-001" / "demo.glove.jsonl").exists()


def test_workspace_on_a_bad_layout_says_so(tmp_path: Path) -> None:
    done = _vrteach("workspace", "--layout", "brdige", cwd=tmp_path)
    assert done.returncode == 1
    assert "no layout 'brdige': neither a shipped case nor a file" in done.stderr
    assert "Traceback" not in done.stderr


def test_workspace_run_and_view_replay_a_session(tmp_path: Path) -> None:
    folder = tmp_path / "bridge-teach-001"
    folder.mkdir()
    demonstrate("bridge", seed=1).write(folder / "demo.glove.jsonl")
    done = _vrteach("workspace-run", str(folder), "--layout", "bridge", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "planned order:  op1-op2-op4-op3" in done.stdout
    assert re.search(r"twin: \d+ frames; wrote .*run\.json", done.stdout)
    saved = json.loads((folder / "run.json").read_text())
    assert saved["result"]["ok"]
    proc, url = _serve(["view", str(folder), "--port", "0"], tmp_path)
    welcome = asyncio.run(_welcome(url))
    _stop(proc)
    assert welcome["mode"] == "view" and welcome["role"] == "watch"
    replay = welcome["replay"]
    assert replay["run"] == saved["result"]
    taught = recognise(read_glove(folder / "demo.glove.jsonl"), load_case("bridge").layout)
    assert [c["text"] for c in replay["demo"]["commands"]] == taught.texts()
    assert taught.texts()[-1].startswith("(put BLOCK YELLOW on TABLE at ")
    times = [f["t"] for f in replay["demo"]["frames"]]
    assert times == sorted(times) and len(times) > 100


def test_view_takes_a_glove_file_and_finds_its_layout(tmp_path: Path) -> None:
    demonstrate("rings-on-pole", seed=2).write(tmp_path / "rings.glove.jsonl")
    proc, url = _serve(["view", "rings.glove.jsonl", "--port", "0"], tmp_path)
    welcome = asyncio.run(_welcome(url))
    _stop(proc)
    assert welcome["layout"]["name"] == "rings-on-pole-teach"
    commands = [c["paper"] for c in welcome["replay"]["demo"]["commands"]]
    assert commands[-1] == "put RING RED on POLE GREEN"
    assert welcome["replay"]["run"]["ok"]
