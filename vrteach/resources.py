"""Locating the files shipped with vrteach, and the one resolver for their names.

In a wheel they live in ``vrteach/_data``; in a source checkout (editable
install, tests) they are the top-level ``grammar/`` and ``rulesets/``.

Every command that takes a layout, a rule file, a script or an automaton
accepts either a path or a shipped name (:func:`resolve`)::

    resolve("bridge", "layout")          # …/rulesets/layouts/bridge-teach.vrl (a case)
    resolve("bridge-task", "layout")     # …/rulesets/layouts/bridge-task.vrl
    resolve("assembly", "rules")         # …/rulesets/assembly.vrl
    resolve("my-cell.vrl", "layout")     # my-cell.vrl, as given (it exists)

``vrteach list`` prints every shipped name and where it lives (:func:`catalogue`).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Literal

from vrteach.lang.errors import InternalError, UserError

_PACKAGE = Path(__file__).resolve().parent

Kind = Literal["layout", "rules", "script", "automaton"]
"""What a name stands for: a layout, a rule file, a script (a case's file) or an automaton."""

KINDS: tuple[Kind, ...] = ("layout", "rules", "script", "automaton")


class ResourceError(UserError):
    """A file argument that is neither an existing path nor a shipped name."""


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


def shipped_layouts() -> list[Path]:
    """Every shipped layout file (``layouts/*.vrl``), sorted by name."""
    return sorted((data_dir("rulesets") / "layouts").glob("*.vrl"))


def shipped_cases() -> list[str]:
    """The shipped demonstration cases: every ``layouts/<case>-teach.vrl``."""
    return [p.name.removesuffix("-teach.vrl") for p in shipped_layouts() if _is_teach(p)]


def _is_teach(path: Path) -> bool:
    return path.name.endswith("-teach.vrl")


@dataclass(frozen=True, slots=True)
class Shipped:
    """One shipped file: the name commands accept, what it is, where it lives."""

    name: str
    kind: Kind
    path: Path
    about: str

    def to_json(self) -> dict[str, str]:
        """The entry as a JSON-ready mapping."""
        return {"name": self.name, "kind": self.kind, "path": str(self.path), "about": self.about}


_ABOUT = {
    "parts.vrl": "the part classes (part, peg, hole, ring, pole, block)",
    "movemaster.vrl": "the RV-M1 primitives (MP, MO, GO, GC, SP, …)",
    "assembly.vrl": "the task-level rules (pick_up, put … on/into …)",
    "pick-and-place.vrl": "the task automaton pick-and-place",
}


def catalogue() -> list[Shipped]:
    """Every shipped name :func:`resolve` knows: cases, layouts, rule files, automata."""
    out: list[Shipped] = []
    for path in shipped_layouts():
        stem = path.name.removesuffix(".vrl")
        if _is_teach(path):
            case = stem.removesuffix("-teach")
            about = f"{path.name}: layout {stem} and script {case}"
            out.append(Shipped(case, "script", path, about))
            out.append(Shipped(stem, "layout", path, f"teaching layout of case {case}"))
        else:
            case = stem.removesuffix("-task")
            out.append(Shipped(stem, "layout", path, f"task cell of case {case}"))
    for path in shipped_rulesets():
        stem = path.name.removesuffix(".vrl")
        kind: Kind = "automaton" if stem == "pick-and-place" else "rules"
        out.append(Shipped(stem, kind, path, _ABOUT.get(path.name, "rule file")))
    return out


def _candidates(spec: str, kind: Kind) -> list[Path]:
    root = data_dir("rulesets")
    name = spec.strip()
    # A path written as in a checkout (rulesets/layouts/x.vrl) names the shipped copy.
    name = name.removeprefix("rulesets/")
    stem = name.removesuffix(".vrl")
    if kind in ("layout", "script"):
        stem = stem.removeprefix("layouts/")
        names = [f"{stem}.vrl", f"{stem.lower()}-teach.vrl"]
        return [root / "layouts" / n for n in names]
    return [root / f"{stem}.vrl"]


def resolve(spec: str | Path, kind: Kind) -> Path:
    """The file ``spec`` names: an existing path as given, else a shipped file by name.

    Layout names are a shipped file's stem (``bridge-task``) or a case name
    (``bridge``: its teaching layout); a script is a case name; rule files and
    automata are a shipped file's stem (``assembly``, ``pick-and-place``), with
    or without ``.vrl``. A path written as in a checkout (``rulesets/…``) names
    the shipped copy when it does not exist where it is run. Raises
    :class:`ResourceError` when nothing matches (listing the shipped names when
    ``spec`` is a bare name rather than a path).
    """
    path = Path(spec)
    if path.is_file():
        return path
    for candidate in _candidates(str(spec), kind):
        if candidate.is_file():
            return candidate
    if os.sep in str(spec) or "/" in str(spec) or path.suffix:
        raise ResourceError(f"{spec}: no such file", code="cli/no-file")
    names = [s.name for s in catalogue() if s.kind == kind]
    if kind == "layout":
        names = [*shipped_cases(), *names]
    raise ResourceError(
        f"{spec}: no such file, and no shipped {_WORDS[kind]} of that name",
        code="cli/no-file",
        hint=f"shipped {_WORDS[kind]}s: {', '.join(names)} (`vrteach list` shows where they are)",
    )


_WORDS: dict[Kind, str] = {
    "layout": "layout",
    "rules": "rule file",
    "script": "script",
    "automaton": "automaton",
}


def resolve_all(specs: list[str] | None, kind: Kind) -> list[Path]:
    """:func:`resolve` for each of ``specs`` (``None``: none)."""
    return [resolve(s, kind) for s in specs or ()]


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` all at once, with the user's umask.

    The bytes go to a temporary file in the same folder, which then replaces
    ``path``: a reader sees the old file or the new one, never half of one. The
    file's mode is what ``open()`` would have given it (0666 less the umask),
    not the 0600 of a temporary file. Raises :class:`ResourceError` when the
    folder cannot be written.
    """
    target = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(payload)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as exc:
        raise ResourceError(
            f"{target}: cannot write: {exc.strerror or exc}", code="cli/write"
        ) from None
    return target


def _umask() -> int:
    # The only portable way to read the umask is to set it and put it back.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
