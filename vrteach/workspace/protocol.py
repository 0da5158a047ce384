"""The workspace's WebSocket message schema ``vrteach-workspace/1``.

Every message is one JSON object with a ``type``; the registry :data:`MESSAGES`
names each type, its direction (``client`` → server or ``server`` → client),
its fields and what it means. It is the single source of the message table in
docs/workspace.md (a test fails when they drift) and of the validation the
server applies to what arrives: :func:`parse_client` turns a text frame into a
checked :class:`Message` or raises :class:`ProtocolError`, which the server
answers with an ``error`` message while the session goes on.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from vrteach.workspace.errors import ProtocolError

SCHEMA = "vrteach-workspace/1"
"""The protocol's name and version, sent in ``hello`` and ``welcome``."""

MAX_MESSAGE_BYTES = 64 * 1024
"""Longest client message accepted (bytes of the text frame); longer ones get an error."""


@dataclass(frozen=True, slots=True)
class Field:
    """One field of a message: its name, JSON kind, whether required, what it holds."""

    name: str
    kind: str
    """``string``, ``number``, ``integer``, ``boolean``, ``object``, ``array`` or ``any``."""
    doc: str
    required: bool = True


@dataclass(frozen=True, slots=True)
class MessageType:
    """A message type: name, direction, fields and meaning."""

    name: str
    direction: str
    """``client`` (page → server) or ``server`` (server → page)."""
    doc: str
    fields: tuple[Field, ...] = ()
    controlling: bool = False
    """Only the controlling client may send it (watchers get an error)."""


@dataclass(frozen=True, slots=True)
class Message:
    """A validated client message."""

    type: str
    body: Mapping[str, Any]


def _f(name: str, kind: str, doc: str, required: bool = True) -> Field:
    return Field(name, kind, doc, required)


_SAMPLE = "a vrteach-glove/1 sample: {t, pos [mm], rot [w,x,y,z], fingers [10 degrees]}"

MESSAGES: dict[str, MessageType] = {
    m.name: m
    for m in (
        MessageType(
            "hello",
            "client",
            "First message of a connection: the schema it speaks and the role it asks for "
            "(`control` is granted when no other client controls the session, else `watch`).",
            (
                _f("schema", "string", f"must be `{SCHEMA}`"),
                _f("role", "string", "`control` or `watch`", required=False),
            ),
        ),
        MessageType(
            "sample",
            "client",
            "One glove sample from the page's operator (mouse/keyboard or any source). "
            "Samples of an older `epoch` (sent before an undo took effect) are dropped; "
            "`t` must increase within an epoch.",
            (
                _f("epoch", "integer", "the epoch of the last `welcome`/`undone`"),
                _f("sample", "object", _SAMPLE),
            ),
            controlling=True,
        ),
        MessageType(
            "xr_hand",
            "client",
            "One WebXR hand frame, mapped on the server to a glove sample "
            "(`vrteach.workspace.handjoints.sample_from_joints`).",
            (
                _f("epoch", "integer", "as for `sample`"),
                _f(
                    "hand",
                    "object",
                    "{t, handedness, joints: {name: {p: [x,y,z] m, q: [x,y,z,w]}}}",
                ),
            ),
            controlling=True,
        ),
        MessageType(
            "undo",
            "client",
            "Take back the last recognised command: the recording is cut back to the sample "
            "before the event that produced it and the scene and automaton return to that moment. "
            "What one step emitted goes together: a `pick_up` waits until the part has moved "
            "(docs/teaching.md, re-grips), and one emitted with its put is taken back with it, "
            "to before the grasp.",
            controlling=True,
        ),
        MessageType(
            "save",
            "client",
            "Write the session's files (the stream is already on disk): commands, recognition "
            "report and storyboard.",
            controlling=True,
        ),
        MessageType(
            "run",
            "client",
            "Send the recognised commands through the pipeline for the task cell "
            "(render, locate, bind, plan, expand) and execute them on the simulated controller.",
            controlling=True,
        ),
        MessageType(
            "ping",
            "client",
            "Liveness check; answered by `pong`.",
            (_f("n", "any", "echoed", False),),
        ),
        MessageType(
            "welcome",
            "server",
            "Answer to `hello`: the granted role, the layout to draw, the automaton, the "
            "commands so far and the epoch to stamp samples with.",
            (
                _f("schema", "string", f"`{SCHEMA}`"),
                _f("role", "string", "`control` or `watch`"),
                _f("epoch", "integer", "stamp samples with it"),
                _f(
                    "layout",
                    "object",
                    "table size, robot base, gripper, parts (kind, colour, size, bore, inner)",
                ),
                _f("rate_hz", "number", "the sample rate the page should send at"),
                _f("automaton", "object", "name, states, initial and final states"),
                _f("scene", "object", "the scene now (as in `feedback`)"),
                _f("state", "string", "the automaton's current state"),
                _f("commands", "array", "the commands recognised so far (see `command`)"),
                _f("hand", "object", "the last recorded sample, or null", False),
                _f("mode", "string", "`teach` (live) or `view` (replay of a finished run)"),
                _f(
                    "source",
                    "string",
                    "`keyboard` (the page sends samples) or the server's glove",
                    False,
                ),
                _f(
                    "xr_frame",
                    "object",
                    "where the table lies in WebXR space: {origin, yaw}",
                    False,
                ),
                _f("replay", "object", "for `view`: demonstration frames and the run", False),
                _f("cell", "string", "the task cell `run` will use, or null", False),
            ),
        ),
        MessageType(
            "feedback",
            "server",
            "After each accepted sample: the gripper and every part as the server's scene has "
            "them, the collision colours, the automaton's state and the hand's closure.",
            (
                _f("t", "number", "the sample's time"),
                _f("state", "string", "the automaton's current state"),
                _f(
                    "scene",
                    "object",
                    "{gripper, parts, colours: {solid: white or grey}}",
                ),
                _f("closure", "number", "0 open … 1 fist (the recogniser's measure)"),
            ),
        ),
        MessageType(
            "event",
            "server",
            "A Σ event the recogniser made final, and the automaton step it caused.",
            (
                _f("symbol", "string", "close, open or moving"),
                _f("paper", "string", "a1, a2 or a3"),
                _f("detail", "string", "start/stop for moving"),
                _f("t", "number", "onset time"),
                _f("from", "string", "state before"),
                _f("to", "string", "state after"),
            ),
        ),
        MessageType(
            "command",
            "server",
            "A task-level command recognised the moment the automaton emitted it (a `pick_up` "
            "once the part has moved; its `t` is the grasp's).",
            (
                _f("index", "integer", "0-based position in the command list"),
                _f("text", "string", "the command form, e.g. `(pick_up PEG GREEN)`"),
                _f("paper", "string", "the paper's notation, e.g. `pick_up PEG GREEN`"),
                _f("t", "number", "time of the event that emitted it"),
            ),
        ),
        MessageType(
            "undone",
            "server",
            "The last command was taken back: the remaining commands, the new epoch, the hand "
            "to resume from and the scene.",
            (
                _f("removed", "string", "the command taken back (paper notation)"),
                _f("commands", "array", "the commands left"),
                _f("epoch", "integer", "stamp further samples with it"),
                _f(
                    "hand",
                    "object",
                    "the last kept sample (resume the operator there), or null",
                    False,
                ),
                _f("state", "string", "the automaton's state"),
                _f("scene", "object", "the scene now"),
            ),
        ),
        MessageType(
            "saved",
            "server",
            "The session's files, written.",
            (_f("dir", "string", "the session folder"), _f("files", "array", "file names written")),
        ),
        MessageType(
            "run_stage",
            "server",
            "One pipeline stage finished (while `run` works).",
            (
                _f("stage", "string", "recognise, locate, bind, plan, expand or run"),
                _f("ok", "boolean", "whether it succeeded"),
                _f("text", "string", "what it produced, as `vrteach teach` prints it"),
                _f("seconds", "number", "how long it took"),
            ),
        ),
        MessageType(
            "run_result",
            "server",
            "The run: the replanned order with reasons, the constraint network, the program and "
            "the arm twin's frames; `failure` says where it stopped, if it did.",
            (
                _f("ok", "boolean", "whether every stage succeeded"),
                _f("order", "array", "the planned commands, paper notation"),
                _f("reasons", "array", "why the order differs from the taught one"),
                _f("network", "array", "precedence constraints {before, after, why}"),
                _f("program", "string", "the RV-M1 program text"),
                _f("arm", "object", "link lengths (mm) and the base pose in the table frame"),
                _f("cell", "object", "the task cell's layout (drawn while the twin runs)"),
                _f("frames", "array", "{i, command, joints [5], hand_closed, tip, parts}"),
                _f("failure", "object", "{stage, message, frame} or null", False),
            ),
        ),
        MessageType(
            "role",
            "server",
            "The client's role changed (a watcher becomes controller when the controller leaves).",
            (_f("role", "string", "`control` or `watch`"),),
        ),
        MessageType(
            "error",
            "server",
            "A message could not be taken (malformed, oversized, out of order, not allowed) or "
            "what it asked failed; the session goes on.",
            (
                _f("code", "string", "stable identifier, e.g. `protocol/bad-json`"),
                _f("message", "string", "what went wrong"),
                _f("hint", "string", "what to do", False),
                _f("in_reply_to", "string", "the message type it answers, if known", False),
            ),
        ),
        MessageType(
            "pong", "server", "Answer to `ping`.", (_f("n", "any", "the ping's `n`", False),)
        ),
    )
}
"""Every message type of the schema, client messages first."""

_KINDS: dict[str, tuple[type, ...]] = {
    "string": (str,),
    "number": (int, float),
    "integer": (int,),
    "boolean": (bool,),
    "object": (dict,),
    "array": (list,),
}


def _check_field(msg: str, field: Field, value: Any) -> None:
    if field.kind == "any":
        return
    kinds = _KINDS[field.kind]
    ok = isinstance(value, kinds) and not (isinstance(value, bool) and field.kind != "boolean")
    if ok and field.kind == "number" and not math.isfinite(value):
        ok = False
    if not ok:
        raise ProtocolError(
            f"{msg}: field {field.name!r} must be {'an' if field.kind[0] in 'aeio' else 'a'} "
            f"{field.kind}, not {json.dumps(value)[:40]}",
            code="protocol/bad-field",
            in_reply_to=msg,
        )


def parse_client(text: str | bytes) -> Message:
    """A client text frame as a validated :class:`Message`; :class:`ProtocolError` says why
    it is not one (too long, not JSON, not an object, unknown or server-only type, a
    missing, unknown or mistyped field)."""
    size = len(text.encode("utf-8") if isinstance(text, str) else text)
    if size > MAX_MESSAGE_BYTES:
        raise ProtocolError(
            f"message of {size} bytes is longer than the limit of {MAX_MESSAGE_BYTES}",
            code="protocol/too-large",
        )
    try:
        obj = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        msg = getattr(exc, "msg", str(exc))
        raise ProtocolError(f"not JSON ({msg})", code="protocol/bad-json") from None
    if not isinstance(obj, dict):
        raise ProtocolError("a message is a JSON object with a 'type'", code="protocol/not-object")
    kind = obj.get("type")
    spec = MESSAGES.get(kind) if isinstance(kind, str) else None
    if spec is None or spec.direction != "client":
        known = ", ".join(m.name for m in MESSAGES.values() if m.direction == "client")
        raise ProtocolError(
            f"unknown message type {kind!r}",
            code="protocol/unknown-type",
            hint=f"client messages: {known}",
        )
    names = {f.name for f in spec.fields}
    extra = sorted(set(obj) - names - {"type"})
    if extra:
        raise ProtocolError(
            f"{spec.name}: unknown field {extra[0]!r}",
            code="protocol/bad-field",
            in_reply_to=spec.name,
        )
    for field in spec.fields:
        if field.name not in obj:
            if field.required:
                raise ProtocolError(
                    f"{spec.name}: missing field {field.name!r}",
                    code="protocol/missing-field",
                    in_reply_to=spec.name,
                )
            continue
        _check_field(spec.name, field, obj[field.name])
    return Message(spec.name, obj)


def message(kind: str, **body: Any) -> dict[str, Any]:
    """A server message of ``kind`` (checked against the registry: a wrong field is a bug)."""
    spec = MESSAGES[kind]
    if spec.direction != "server":
        raise AssertionError(f"{kind} is not a server message")  # a bug, not user input
    required = {f.name for f in spec.fields if f.required}
    allowed = {f.name for f in spec.fields}
    missing, extra = required - set(body), set(body) - allowed
    if missing or extra:
        raise AssertionError(f"{kind}: missing {sorted(missing)}, unknown {sorted(extra)}")
    return {"type": kind, **body}


def error_message(exc: ProtocolError | Any) -> dict[str, Any]:
    """An ``error`` message for a :class:`~vrteach.lang.errors.UserError`."""
    body: dict[str, Any] = {"code": exc.code, "message": exc.message}
    if getattr(exc, "hint", None):
        body["hint"] = exc.hint
    reply = getattr(exc, "in_reply_to", None)
    if reply:
        body["in_reply_to"] = reply
    return message("error", **body)


def markdown_table() -> str:
    """The message table of docs/workspace.md, generated from :data:`MESSAGES`."""
    lines = ["| type | direction | fields | meaning |", "|---|---|---|---|"]
    for m in MESSAGES.values():
        fields = ", ".join(f"`{f.name}`" + ("" if f.required else "?") for f in m.fields) or "—"
        arrow = "page → server" if m.direction == "client" else "server → page"
        who = " (controlling client only)" if m.controlling else ""
        lines.append(f"| `{m.name}` | {arrow} | {fields} | {m.doc}{who} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # pragma: no cover - regenerates the table of docs/workspace.md
    print(markdown_table(), end="")
