"""Workspace benchmark: the live page's latencies and the server's cost per session.

* server latency: a scripted bridge demonstration sent at 120 Hz over a real loopback
  WebSocket; for each sample, the time from its frame arriving at the server to the
  replies (feedback, events, commands) sent, p50 / p99; target p99 ≤ 5 ms;
* the same per sample in the server thread's CPU time (what the machine's load does not
  inflate), p50 / p99;
* server CPU per session at 120 Hz: the server thread's CPU time over the wall time
  of the same run (``time.thread_time`` in the server's loop), in % of one core;
* key press → updated frame in headless Chromium (software rendering, SwiftShader): a
  key goes down in the page, the hand moves, the server answers, the first frame drawn
  with the answer, p50 / p99 over repeated presses; target p99 ≤ 50 ms. Skipped (no
  row) when chromium or Playwright is missing.

    python -m benchmarks.bench_workspace [--quick]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import aiohttp
import numpy as np

from benchmarks.run import table
from vrteach.teach import demonstrate
from vrteach.teach.operator import OperatorParams
from vrteach.workspace.protocol import SCHEMA
from vrteach.workspace.server import ServerThread, WorkspaceServer
from vrteach.workspace.session import Session, choose_layout

ARGS = [  # headless chromium with WebGL 2 on SwiftShader and no calls home (the tests use it too)
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def _row(figure: str, value: float, unit: str, target: str | None = None) -> dict[str, Any]:
    return {
        "benchmark": "workspace",
        "figure": figure,
        "value": float(value),
        "unit": unit,
        "anchor": None,
        "target": target,
    }


async def _drive(url: str, samples: list[dict[str, Any]], rate: float) -> None:
    ws_url = url.replace("http://", "ws://").replace("/?token=", "/ws?token=")
    async with aiohttp.ClientSession() as http, http.ws_connect(ws_url) as ws:
        await ws.send_str(json.dumps({"type": "hello", "schema": SCHEMA}))
        await ws.receive_json()

        async def drain() -> None:
            async for _ in ws:
                pass

        reader = asyncio.create_task(drain())
        start = time.perf_counter()
        for i, s in enumerate(samples):
            delay = start + i / rate - time.perf_counter()
            if delay > 0:
                await asyncio.sleep(delay)
            await ws.send_str(json.dumps({"type": "sample", "epoch": 0, "sample": s}))
        await asyncio.sleep(0.2)
        reader.cancel()


def measure_server(seconds: float, rate: float = 120.0) -> list[dict[str, Any]]:
    """Sample → replies latency and CPU of one session's server at ``rate``."""
    stream = demonstrate("bridge", seed=1, params=OperatorParams(rate_hz=rate))
    samples = [s.to_json() for s in stream][: int(seconds * rate)]
    with tempfile.TemporaryDirectory() as tmp:
        session = Session(choose_layout("bridge"), Path(tmp), rate_hz=rate)
        server = WorkspaceServer(session)
        server.timings = []
        thread = ServerThread(server)

        def cpu() -> float:
            return asyncio.run_coroutine_threadsafe(_thread_time(), thread.loop).result(10)

        cpu0, wall0 = cpu(), time.perf_counter()
        asyncio.run(_drive(thread.url, samples, rate))
        cpu1, wall1 = cpu(), time.perf_counter()
        thread.stop()
        session.close()
    wall = np.array([w for w, _ in server.timings[1:]]) * 1e3  # the first is the hello
    busy = np.array([c for _, c in server.timings[1:]]) * 1e3
    n = len(wall)
    what = f"({n} samples at {rate:g} Hz)"
    return [
        _row(f"server sample → feedback p50 {what}", float(np.percentile(wall, 50)), "ms"),
        _row(
            f"server sample → feedback p99 {what}", float(np.percentile(wall, 99)), "ms", "≤ 5 ms"
        ),
        _row(f"server CPU per sample p50 {what}", float(np.percentile(busy, 50)), "ms"),
        _row(f"server CPU per sample p99 {what}", float(np.percentile(busy, 99)), "ms"),
        _row(
            f"server CPU per session at {rate:g} Hz",
            100 * (cpu1 - cpu0) / (wall1 - wall0),
            "% of a core",
        ),
    ]


async def _thread_time() -> float:
    return time.thread_time()


def measure_page(presses: int) -> list[dict[str, Any]]:
    """Key press → updated frame in headless Chromium, p50 / p99."""
    chromium = shutil.which("chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return []
    if chromium is None:
        return []
    with tempfile.TemporaryDirectory() as tmp:
        session = Session(choose_layout("bridge"), Path(tmp))
        thread = ServerThread(WorkspaceServer(session))
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=ARGS, headless=True)
            page = browser.new_page(viewport={"width": 1100, "height": 700})
            page.goto(thread.url)
            page.wait_for_function("window.vrteach && window.vrteach.ready", timeout=60000)
            page.wait_for_timeout(1000)
            for i in range(presses):
                key = "KeyD" if i % 2 == 0 else "KeyA"
                page.keyboard.down(key)
                page.wait_for_timeout(120)
                page.keyboard.up(key)
                page.wait_for_timeout(250)
            latencies = page.evaluate("window.vrteach.keyLatencies")
            browser.close()
        thread.stop()
        session.close()
    ms = np.array(latencies)
    n = len(ms)
    return [
        _row(
            f"key press → updated frame p50 (headless chromium, {n} presses)",
            float(np.percentile(ms, 50)),
            "ms",
        ),
        _row(
            f"key press → updated frame p99 (headless chromium, {n} presses)",
            float(np.percentile(ms, 99)),
            "ms",
            "≤ 50 ms",
        ),
    ]


def run(quick: bool = False) -> list[dict[str, Any]]:
    """The benchmark rows (see the module documentation)."""
    rows = measure_server(5.0 if quick else 20.0)
    rows += measure_page(10 if quick else 40)
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    args = parser.parse_args(argv)
    sys.stdout.write(table(run(quick=args.quick)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
