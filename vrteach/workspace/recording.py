"""A session's recording, written as it goes: a page crash loses nothing recorded.

The glove stream ``demo.glove.jsonl`` is appended one sample line at a time and
flushed after each; an undo cuts it back (``truncate``) to the kept samples.
``commands.txt`` is rewritten atomically whenever the command list changes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import IO

from vrteach.teach.glove import GloveHeader
from vrteach.workspace.errors import WorkspaceError

STREAM = "demo.glove.jsonl"
COMMANDS = "commands.txt"


def session_dir(root: Path, name: str) -> Path:
    """A new folder ``root/<name>-NNN`` (the next free number) for one session."""
    try:
        root.mkdir(parents=True, exist_ok=True)
        taken = {p.name for p in root.iterdir()}
    except OSError as exc:
        raise WorkspaceError(
            f"{root}: cannot create the recording folder: {exc.strerror}", code="workspace/out"
        ) from None
    n = 1
    while f"{name}-{n:03d}" in taken:
        n += 1
    folder = root / f"{name}-{n:03d}"
    folder.mkdir()
    return folder


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file (never half-written)."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
    except OSError as exc:
        raise WorkspaceError(
            f"{path}: cannot write: {exc.strerror}", code="workspace/write"
        ) from None


class Recording:
    """The on-disk recording of one session (see the module documentation)."""

    def __init__(self, folder: Path, header: GloveHeader) -> None:
        self.folder = folder
        self.path = folder / STREAM
        try:
            self._file: IO[str] = self.path.open("w", encoding="utf-8")
        except OSError as exc:
            raise WorkspaceError(
                f"{self.path}: cannot write: {exc.strerror}", code="workspace/write"
            ) from None
        self._file.write(json.dumps(header.to_json()) + "\n")
        self._file.flush()
        self._ends: list[int] = [self._file.tell()]
        """File offset after the header (index 0) and after each sample line."""

    def append(self, line: str) -> None:
        """Append one sample line (without its newline) and flush it to the file."""
        self._file.write(line + "\n")
        self._file.flush()
        self._ends.append(self._file.tell())

    def truncate(self, samples: int) -> None:
        """Keep the header and the first ``samples`` sample lines."""
        end = self._ends[samples]
        self._file.seek(end)
        self._file.truncate(end)
        self._file.flush()
        os.fsync(self._file.fileno())
        del self._ends[samples + 1 :]

    def commands(self, lines: Iterable[str]) -> None:
        """Rewrite ``commands.txt`` (one command a line, the paper's notation)."""
        write_atomic(self.folder / COMMANDS, "".join(f"{line}\n" for line in lines))

    def close(self) -> None:
        """Close the stream file."""
        self._file.close()
