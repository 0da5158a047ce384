"""Locating the files shipped with vrteach: the grammar and the rulesets.

In a wheel they live in ``vrteach/_data``; in a source checkout (editable
install, tests) they are the top-level ``grammar/`` and ``rulesets/``.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from vrteach.lang.errors import InternalError

_PACKAGE = Path(__file__).resolve().parent


@cache
def data_dir(name: str) -> Path:
    """The folder of shipped data ``name`` (``"grammar"`` or ``"rulesets"``)."""
    for candidate in (_PACKAGE / "_data" / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise InternalError(f"vrteach's {name}/ folder is missing from the installation")


def grammar_path() -> Path:
    """The path of ``vrteach.lark``."""
    return data_dir("grammar") / "vrteach.lark"


def ruleset_path(name: str) -> Path:
    """The path of a shipped ruleset file, e.g. ``ruleset_path("assembly.vrl")``."""
    path = data_dir("rulesets") / name
    if not path.is_file():
        raise InternalError(f"shipped ruleset {name!r} is missing from the installation")
    return path


def shipped_rulesets() -> list[Path]:
    """Every shipped ``.vrl`` file, sorted by name."""
    return sorted(data_dir("rulesets").glob("*.vrl"))
