"""Quiet messages: asking one has no effect but its answer, so asking it early is unobservable.

The engine may ask a part for an answer before the rule's own expressions
would (see :mod:`vrteach.rules.leafprogram`): that is the same as the rule
asking it only if asking has no effect but the answer. It has none when the
answer is a slot, a method of the root class (the part's geometry and the
world's state, read only),
or a DSL method whose body is made of literals, builtins, the special forms
that only choose (``if``, ``and``, ``or``, ``not``, ``cond``, ``progn``) and
sends to ``self`` of such messages. Everything else — a Python method of a
user's class (it may send to a volatile one), a volatile method, a method
with arguments, a send to another receiver, ``let``, ``setq``, ``while`` — is
not known to be, and is asked only when the rule asks.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, Send, Str, Symbol, Var
from vrteach.lang.registry import CORE

if TYPE_CHECKING:
    from vrteach.world.parts import PartClass

__all__ = ["LOCAL_ROOT", "SHAPE_ROOT", "is_local", "is_quiet"]

_LITERALS = (Int, Float, Str, Bool, Nil, Var, Symbol)
LOCAL_ROOT = frozenset(
    {"kind", "color", "name", "class", "is-a?", "position", "table-position", "center", "size"}
    | {"width", "depth", "height", "yaw", "bottom", "top", "robot-point", "insert-position"}
)
"""The root class's messages whose answer is read from the part's own state alone.

Not ``supports`` and ``inserted-in`` (they answer other parts, whose state a
caller may go on to read), nor the world's relations (``resting``,
``contents``, ``stack-top``, ``rest-position``), ``held?``,
``gripper-part`` or ``distance``."""
SHAPE_ROOT = frozenset(
    {"kind", "color", "name", "class", "is-a?", "size", "width", "depth", "height", "yaw"}
)
"""The root class's messages whose answer does not change when the part moves."""
_CHOOSING = frozenset({"if", "and", "or", "not", "cond", "progn"})


def is_quiet(cls: PartClass, key: str, root: str) -> bool:
    """Whether asking a part of ``cls`` for ``key`` (no arguments) has no effect but the answer.

    ``root`` is the name of the root class, whose Python methods read the
    part's and the world's state and send to nothing.
    """
    return _answers(cls, key, root, set())


def _answers(cls: PartClass, key: str, root: str, seen: set[str]) -> bool:
    method = cls.methods.get(key)
    if method is None:
        return key in cls.slots  # a slot (a layout attribute is not known per class)
    if method.arity != 0 or key in seen:  # arguments, or a method that sends to itself
        return False
    body = getattr(method, "body", None)
    if body is None:  # a Python method
        return method.owner == root and not getattr(method, "volatile", True)
    seen.add(key)
    try:
        return all(_form(form, cls, root, seen) for form in body)
    finally:
        seen.discard(key)


def _form(form: Form, cls: PartClass, root: str, seen: set[str]) -> bool:
    kind = type(form)
    if kind is Send:
        send: Send = form  # type: ignore[assignment]
        return (
            type(send.receiver) is Symbol
            and send.receiver.name.lower() == "self"
            and not send.args
            and type(send.message) is Symbol
            and _answers(cls, send.message.name.lower(), root, seen)
        )
    if kind is List:
        items = form.items  # type: ignore[union-attr]
        if not items or type(items[0]) is not Symbol:
            return False
        head = items[0].name.lower()
        if head == "cond":  # (cond (test form…) …): every clause's forms
            return all(
                type(clause) is List and all(_form(f, cls, root, seen) for f in clause.items)
                for clause in items[1:]
            )
        if head not in CORE.builtins and head not in _CHOOSING:
            return False
        return all(_form(item, cls, root, seen) for item in items[1:])
    return kind in _LITERALS


def is_local(cls: PartClass, key: str, root: str, base: frozenset[str] = LOCAL_ROOT) -> bool:
    """Whether a part of ``cls`` answers ``key`` from its own state alone (and its arguments).

    True for slots, the root's :data:`LOCAL_ROOT` messages, and DSL methods
    whose bodies are literals, their parameters, builtins, the choosing forms,
    ``let``, and sends to ``self`` of such messages. Such an answer stays true
    until this part changes, whatever happens to the others; a Python method
    of a user's class is not known to be local. With ``base`` =
    :data:`SHAPE_ROOT`: whether the answer is one of the part's shape alone,
    which no move changes.
    """
    return _local(cls, key, root, base, set())


def _local(cls: PartClass, key: str, root: str, base: frozenset[str], seen: set[str]) -> bool:
    method = cls.methods.get(key)
    if method is None:
        return key in cls.slots
    if key in seen:
        return False
    body = getattr(method, "body", None)
    if body is None:
        return method.owner == root and key in base
    # A parameter called self hides the part: its sends go to another receiver.
    if any(param.lower() == "self" for param in getattr(method, "params", ())):
        return False
    seen.add(key)
    try:
        return all(_local_form(form, cls, root, base, seen) for form in body)
    finally:
        seen.discard(key)


def _local_form(
    form: Form, cls: PartClass, root: str, base: frozenset[str], seen: set[str]
) -> bool:
    kind = type(form)
    if kind is Send:
        send: Send = form  # type: ignore[assignment]
        return (
            type(send.receiver) is Symbol
            and send.receiver.name.lower() == "self"
            and type(send.message) is Symbol
            and all(_local_form(arg, cls, root, base, seen) for arg in send.args)
            and _local(cls, send.message.name.lower(), root, base, seen)
        )
    if kind is List:
        items = form.items  # type: ignore[union-attr]
        if not items or type(items[0]) is not Symbol:
            return False
        head = items[0].name.lower()
        if head == "cond":
            return all(
                type(clause) is List
                and all(_local_form(f, cls, root, base, seen) for f in clause.items)
                for clause in items[1:]
            )
        if head == "let":  # (let ((?v expr) …) body…): the expressions and the body
            if len(items) < 2 or type(items[1]) is not List:
                return False
            for binding in items[1].items:
                if (
                    type(binding) is not List
                    or len(binding.items) != 2
                    or type(binding.items[0]) not in (Var, Symbol)
                    or binding.items[0].name.lower() == "self"  # type: ignore[union-attr]
                    or not _local_form(binding.items[1], cls, root, base, seen)
                ):
                    return False
            return all(_local_form(item, cls, root, base, seen) for item in items[2:])
        if head not in CORE.builtins and head not in _CHOOSING:
            return False
        return all(_local_form(item, cls, root, base, seen) for item in items[1:])
    return kind in _LITERALS
