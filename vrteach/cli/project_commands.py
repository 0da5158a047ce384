"""``vrteach list`` (the shipped files by name) and ``vrteach init`` (a starting project)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vrteach.lang.errors import UserError
from vrteach.resources import KINDS, atomic_write, catalogue, data_dir

STARTER = ("teach.vrl", "task.vrl", "rules.vrl", "README.md")
"""The files ``vrteach init`` copies (from the shipped ``starter/`` folder)."""


class InitError(UserError):
    """A folder ``vrteach init`` cannot fill."""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``vrteach list`` and ``vrteach init``."""
    listing = sub.add_parser(
        "list",
        help="list the shipped cases, layouts, rule files and automata, and where they are",
        description="Every name that commands accept in place of a file: a case (its teaching "
        "layout and script), a layout, a rule file, an automaton; with the file it stands for. "
        "A path that exists is always taken as the path.",
    )
    listing.add_argument("--kind", choices=KINDS, help="only names of this kind (default: all)")
    listing.add_argument("--json", action="store_true", help="print the list as JSON")
    listing.set_defaults(handler=_list)

    init = sub.add_parser(
        "init",
        help="create a starting project: layouts, a script and a rules file to edit",
        description="Copy a starting project into DIR: teach.vrl (a teaching layout and the "
        "operator's script), task.vrl (the task cell), rules.vrl (a rule of your own) and a "
        "README.md with the commands that demonstrate and teach it. It works as it is; edit it "
        "into your task. DIR is created; existing files are never overwritten.",
    )
    init.add_argument("dir", metavar="DIR", help="the project folder (created if missing)")
    init.set_defaults(handler=_init)


_TITLES = {
    "script": "cases (a teaching layout and the operator's script)",
    "layout": "layouts",
    "rules": "rule files",
    "automaton": "automata",
}


def _list(args: argparse.Namespace) -> int:
    entries = [e for e in catalogue() if args.kind is None or e.kind == args.kind]
    if args.json:
        print(json.dumps([e.to_json() for e in entries], indent=2))
        return 0
    width = max(len(e.name) for e in entries)
    for kind, title in _TITLES.items():
        group = [e for e in entries if e.kind == kind]
        if not group:
            continue
        print(f"{title}:")
        for e in group:
            print(f"  {e.name:<{width}}  {e.about}")
    print(f"in {data_dir('rulesets')}")
    return 0


def _init(args: argparse.Namespace) -> int:
    folder = Path(args.dir)
    if folder.exists() and not folder.is_dir():
        raise InitError(f"{folder}: exists and is not a folder", code="cli/init")
    clash = [name for name in STARTER if (folder / name).exists()]
    if clash:
        raise InitError(
            f"{folder}: already has {', '.join(clash)}; nothing was written",
            code="cli/init",
            hint="choose a new folder, or move those files away",
        )
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InitError(f"{folder}: cannot create: {exc.strerror}", code="cli/init") from None
    source = data_dir("rulesets") / "starter"
    for name in STARTER:
        atomic_write(folder / name, (source / name).read_bytes())
    print(f"wrote {', '.join(STARTER)} to {folder}/; next:")
    print(f"  cd {folder}")
    print("  vrteach simulate-demo teach.vrl -o demo.glove.jsonl --seed 1")
    print(
        "  vrteach teach --demo demo.glove.jsonl --layout teach.vrl --task-layout task.vrl "
        "--rules rules.vrl --out taught"
    )
    return 0
