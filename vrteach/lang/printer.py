"""The printer: forms to text that reads back to equal forms.

``to_text`` writes one line; ``pretty`` breaks long lists over lines with a
Lisp-style hanging indent (head and first argument on the first line).
Floats are printed with ``repr`` (the shortest text that reads back to the
same double), so ``read(to_text(f)) == f`` holds for every finite float.
"""

from __future__ import annotations

import math
import re

from vrteach.lang.errors import PrintError
from vrteach.lang.forms import (
    Bool,
    Float,
    Form,
    Int,
    List,
    Nil,
    SegVar,
    Send,
    Str,
    Symbol,
    Var,
)

_SYMBOL = re.compile(r"[A-Za-z_+\-*/<>=!%&^~.|][A-Za-z0-9_+\-*/<>=!%&^~.|:?]*\Z")
_NUMBERISH = re.compile(r"[+-]?\.?[0-9]")
_VAR_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*\Z")
_RESERVED = frozenset({"true", "false", "nil"})
_STRING_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\r": "\\r"}


def format_float(value: float) -> str:
    """The shortest text that reads back to ``value`` as a float."""
    if not math.isfinite(value):
        raise PrintError(f"{value!r} has no readable text", code="print/not-finite")
    # repr is the shortest round-tripping text, and every form it takes
    # (1.5, 1e-05, 1e+16) reads back as a float.
    return repr(float(value))


def _atom(form: Form) -> str:
    if isinstance(form, Symbol):
        name = form.name
        if not _SYMBOL.match(name) or _NUMBERISH.match(name) or name in _RESERVED:
            raise PrintError(
                f"symbol {name!r} has no readable text", form.span, code="print/symbol"
            )
        return name
    if isinstance(form, Var):
        if not _VAR_NAME.match(form.name):
            raise PrintError(
                f"variable name {form.name!r} is not readable", form.span, code="print/var"
            )
        return "?" + form.name
    if isinstance(form, SegVar):
        if not _VAR_NAME.match(form.name):
            raise PrintError(
                f"variable name {form.name!r} is not readable", form.span, code="print/var"
            )
        return "$?" + form.name
    if isinstance(form, Bool):
        return "true" if form.value else "false"
    if isinstance(form, Nil):
        return "nil"
    if isinstance(form, Int):
        return str(form.value)
    if isinstance(form, Float):
        return format_float(form.value)
    if isinstance(form, Str):
        return '"' + "".join(_STRING_ESCAPES.get(c, c) for c in form.value) + '"'
    raise PrintError(f"not a form: {form!r}", code="print/not-a-form")


def to_text(form: Form) -> str:
    """The form on one line (without recursion: any depth the reader reads prints)."""
    if not isinstance(form, (List, Send)):
        return _atom(form)
    out: list[str] = []
    # Work items: a form to write, or (as a one-element list) literal text.
    work: list[Form | list[str]] = [form]
    while work:
        item = work.pop()
        if isinstance(item, list):
            out.append(item[0])
            continue
        if isinstance(item, List):
            parts: tuple[Form, ...] = item.items
            out.append("(")
            work.append([")"])
        elif isinstance(item, Send):
            parts = (item.receiver, item.message, *item.args)
            out.append("[")
            work.append(["]"])
        else:
            out.append(_atom(item))
            continue
        for index in range(len(parts) - 1, -1, -1):
            work.append(parts[index])
            if index:
                work.append([" "])
    return "".join(out)


def pretty(form: Form, width: int = 80, indent: int = 0) -> str:
    """The form broken over lines so that no line is longer than ``width`` where possible."""
    return _pretty(form, width, indent, 0)


# Deeper than this, a subform is written flat: its indentation would pass any
# sensible width anyway, and the layout recursion stays bounded.
_PRETTY_DEPTH = 100


def _pretty(form: Form, width: int, indent: int, depth: int) -> str:
    flat = to_text(form)
    if len(flat) + indent <= width or not isinstance(form, (List, Send)) or depth > _PRETTY_DEPTH:
        return flat
    if isinstance(form, List):
        items: list[Form] = list(form.items)
        open_, close = "(", ")"
    else:
        return _pretty_send(form, width, indent, depth)
    if not items:
        return flat
    head = _pretty(items[0], width, indent + 1, depth + 1)
    rest = items[1:]
    if not rest:
        return open_ + head + close
    # A short symbol head keeps its first argument on its line; the rest
    # line up under that argument, except in definitions ((defrule name …),
    # (defclass …)), whose body is indented by two as Lisp does.
    if isinstance(items[0], Symbol) and "\n" not in head and len(head) <= 12:
        first = _pretty(rest[0], width, indent + len(head) + 2, depth + 1)
        lines = [open_ + head + " " + first]
        body = items[0].key.startswith("def")
        pad = indent + 2 if body else indent + len(head) + 2
        for item in rest[1:]:
            lines.append(" " * pad + _pretty(item, width, pad, depth + 1))
    else:
        lines = [open_ + head]
        pad = indent + 1
        for item in rest:
            lines.append(" " * pad + _pretty(item, width, pad, depth + 1))
    return "\n".join(lines) + close


def _pretty_send(form: Send, width: int, indent: int, depth: int) -> str:
    """``[receiver message`` stay together; the arguments line up after them."""
    receiver = _pretty(form.receiver, width, indent + 1, depth + 1)
    if "\n" in receiver:
        head = receiver
        message_at = indent + 1
        message = _pretty(form.message, width, message_at, depth + 1)
        lines = ["[" + head, " " * message_at + message]
    else:
        message_at = indent + 1 + len(receiver) + 1
        message = _pretty(form.message, width, message_at, depth + 1)
        lines = ["[" + receiver + " " + message]
    if form.args:
        if "\n" in lines[-1]:
            pad = indent + 1
        else:
            pad = message_at + len(message) + 1
            if pad + max(len(to_text(arg)) for arg in form.args) > width:
                pad = indent + 2
            else:
                lines[-1] += " " + _pretty(form.args[0], width, pad, depth + 1)
                for arg in form.args[1:]:
                    lines.append(" " * pad + _pretty(arg, width, pad, depth + 1))
                return "\n".join(lines) + "]"
        for arg in form.args:
            lines.append(" " * pad + _pretty(arg, width, pad, depth + 1))
    return "\n".join(lines) + "]"


def to_texts(forms: list[Form], *, pretty_width: int | None = 80) -> str:
    """Several forms, one (or one pretty block) per line, ending in a newline."""
    if pretty_width is None:
        return "".join(to_text(f) + "\n" for f in forms)
    return "".join(pretty(f, pretty_width) + "\n" for f in forms)


def to_json(form: Form) -> dict[str, object]:
    """The form as a JSON-ready mapping with its span (``vrteach read --json``).

    Every node has ``type`` and ``span`` (``null`` for forms built in code);
    atoms add ``name`` or ``value``, lists ``items``, sends ``receiver``,
    ``message`` and ``args``.
    """
    span = form.span.to_json() if form.span is not None else None
    if isinstance(form, List):
        return {"type": "list", "span": span, "items": [to_json(item) for item in form.items]}
    if isinstance(form, Send):
        return {
            "type": "send",
            "span": span,
            "receiver": to_json(form.receiver),
            "message": to_json(form.message),
            "args": [to_json(arg) for arg in form.args],
        }
    if isinstance(form, Symbol):
        return {"type": "symbol", "span": span, "name": form.name}
    if isinstance(form, Var):
        return {"type": "variable", "span": span, "name": form.name}
    if isinstance(form, SegVar):
        return {"type": "segment-variable", "span": span, "name": form.name}
    if isinstance(form, Nil):
        return {"type": "nil", "span": span}
    if isinstance(form, Bool):
        return {"type": "boolean", "span": span, "value": form.value}
    if isinstance(form, Int):
        return {"type": "integer", "span": span, "value": form.value}
    if isinstance(form, Float):
        return {"type": "float", "span": span, "value": form.value}
    if isinstance(form, Str):
        return {"type": "string", "span": span, "value": form.value}
    raise PrintError(f"not a form: {form!r}", code="print/not-a-form")
