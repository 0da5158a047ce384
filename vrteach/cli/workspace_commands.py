"""``vrteach workspace``, ``vrteach workspace-run`` and ``vrteach view``: the live page."""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
from pathlib import Path
from typing import Any

from vrteach.teach.automaton import automaton_names
from vrteach.teach.glove import read_glove
from vrteach.teach.recogniser import recogniser_names
from vrteach.teach.session import CASES
from vrteach.workspace.errors import WorkspaceError


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``vrteach workspace``, ``vrteach workspace-run`` and ``vrteach view``."""
    ws = sub.add_parser(
        "workspace",
        help="teach in a live 3-D page: demonstrate with mouse and keyboard, see it recognised",
        description="Start the local teaching workspace over a layout and print its address "
        "(with the session's token); open it in a browser. The session's recording (glove "
        "stream, commands) is written to a new folder under --out as it goes.",
    )
    ws.add_argument(
        "--layout",
        required=True,
        metavar="NAME|FILE",
        help=f"the teaching layout: a shipped case ({', '.join(CASES)}) or a .vrl file",
    )
    ws.add_argument(
        "--cell", metavar="NAME|FILE", help="the task cell Run uses (default: the case's)"
    )
    ws.add_argument("--out", default="workspace-output", metavar="DIR", help="recordings folder")
    ws.add_argument("--host", default="127.0.0.1", help="address to bind")
    ws.add_argument("--port", type=int, default=8765, help="port (0: any free)")
    ws.add_argument(
        "--automaton",
        default="pick-and-place",
        metavar="NAME",
        help=f"task automaton: {', '.join(automaton_names())} or a .vrl file",
    )
    ws.add_argument(
        "--recogniser",
        default="threshold",
        choices=recogniser_names(),
        help="hand-shape recogniser",
    )
    ws.add_argument("--rate", type=float, default=60.0, metavar="HZ", help="sample rate")
    ws.add_argument(
        "--glove",
        metavar="PORT",
        help="take the hand from a live serial glove (a port or pyserial URL) instead of the "
        "page's keyboard",
    )
    ws.add_argument(
        "--glove-format",
        default="csv",
        metavar="FMT",
        help="the glove's line format: jsonl, csv or csv:FIELDS (docs/teaching.md)",
    )
    ws.add_argument(
        "--glove-baud", type=int, default=115200, metavar="N", help="the glove's baud rate"
    )
    ws.set_defaults(handler=_workspace)

    run = sub.add_parser(
        "workspace-run",
        help="run a workspace session's demonstration on the arm twin (what Run does)",
        description="Take a session folder's recorded stream through the pipeline for the "
        "task cell and execute it on the simulated controller; print the stages and write "
        "run.json (which `vrteach view` replays).",
    )
    run.add_argument("session", metavar="DIR", help="a session folder (with demo.glove.jsonl)")
    run.add_argument("--layout", required=True, metavar="NAME|FILE", help="its teaching layout")
    run.add_argument("--cell", metavar="NAME|FILE", help="the task cell (default: the case's)")
    run.add_argument("--json", action="store_true", help="print the run_result message")
    run.set_defaults(handler=_workspace_run)

    view = sub.add_parser(
        "view",
        help="replay what `vrteach demo` / `teach` / a workspace session wrote, in the page",
        description="Serve the workspace page over a finished run's folder (e.g. "
        "demo-output/bridge or a workspace session): the demonstration and the arm's "
        "execution, animated, with a time slider.",
    )
    view.add_argument("folder", metavar="DIR|FILE", help="a run's folder or a .glove.jsonl file")
    view.add_argument("--layout", metavar="NAME|FILE", help="teaching layout (default: guessed)")
    view.add_argument("--host", default="127.0.0.1", help="address to bind")
    view.add_argument("--port", type=int, default=8765, help="port (0: any free)")
    view.set_defaults(handler=_view)


def _serve(
    backend: object,
    host: str,
    port: int,
    what: str,
    glove: Any = None,
) -> int:
    from vrteach.workspace.server import WorkspaceServer, serve_forever

    if host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"warning: serving on {host}: anyone who can reach it and has the link can "
            "drive the session",
            file=sys.stderr,
        )
    server = WorkspaceServer(backend, host=host, port=port)  # type: ignore[arg-type]
    feed = None
    if glove is not None:
        from vrteach.workspace.sources import GloveFeed

        feed = GloveFeed(glove, backend, server)  # type: ignore[arg-type]

    def ready(url: str) -> None:
        print(f"{what}\nopen {url}\n(Ctrl-C to stop)", flush=True)

    try:
        asyncio.run(serve_forever(server, ready, feed.start if feed is not None else None))
    except OSError as exc:
        raise WorkspaceError(
            f"cannot listen on {host}:{port}: {exc.strerror}",
            code="workspace/listen",
            hint="choose another --port (0 takes any free one)",
        ) from None
    except KeyboardInterrupt:
        pass
    finally:
        if feed is not None:
            feed.stop()
    return 0


def _workspace(args: argparse.Namespace) -> int:
    from vrteach.workspace.session import Session, choose_layout

    choice = choose_layout(args.layout, args.cell)
    session = Session(
        choice,
        Path(args.out),
        automaton=args.automaton,
        recogniser=args.recogniser,
        rate_hz=args.rate,
    )
    cell = choice.cell.name if choice.cell is not None else "none (give --cell to Run)"
    what = f"workspace over {choice.layout.name} (task cell: {cell}); recording to {session.folder}"
    glove = None
    if args.glove:
        from vrteach.teach.live import LiveGlove

        glove = LiveGlove(
            args.glove,
            baudrate=args.glove_baud,
            line_format=args.glove_format,
            header=session.header,
        )
        what += f"; hand from the glove at {args.glove}"
    try:
        return _serve(session, args.host, args.port, what, glove)
    finally:
        session.close()


def _workspace_run(args: argparse.Namespace) -> int:
    from vrteach.workspace.recording import STREAM
    from vrteach.workspace.session import choose_layout
    from vrteach.workspace.twin import run_task, write_run

    folder = Path(args.session)
    choice = choose_layout(args.layout, args.cell)
    if choice.cell is None:
        raise WorkspaceError(
            f"{args.layout} is not a shipped case: which task cell?",
            code="workspace/no-cell",
            hint="give --cell FILE",
        )
    stream = read_glove(folder / STREAM)

    def stage(msg: dict[str, object]) -> None:
        if not args.json:
            print(f"-- {msg['stage']} ({msg['seconds']} s){'' if msg['ok'] else ' FAILED'}")
            print("   " + str(msg["text"]).replace("\n", "\n   "))

    done = run_task(stream, choice.layout, choice.cell, on_stage=stage)
    path = write_run(folder, done)
    result = done.result
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"twin: {len(result['frames'])} frames; wrote {path}")
    if result["failure"] is not None:
        raise WorkspaceError(
            f"the run stopped at {result['failure']['stage']}", code="workspace/run-failed"
        )
    return 0


def _view(args: argparse.Namespace) -> int:
    from vrteach.workspace.replay import Replay

    replay = Replay.load(Path(args.folder), args.layout)
    return _serve(replay, args.host, args.port, f"replay of {args.folder}")
