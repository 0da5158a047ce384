"""vrteach: teach an assembly robot by demonstration in a virtual workspace.

The public surface is small and explicit; everything else lives in the
sub-packages (``vrteach.lang``, ``vrteach.rules``, ``vrteach.world``,
``vrteach.teach``, ``vrteach.task``, ``vrteach.robot``).
"""

from vrteach.lang.errors import EvalError, InternalError, ReadError, UserError, VrteachError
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
from vrteach.lang.printer import pretty, to_text
from vrteach.lang.reader import read, read_file, read_one
from vrteach.lang.span import Source, Span

__version__ = "0.1.0"

__all__ = [
    "Bool",
    "EvalError",
    "Float",
    "Form",
    "Int",
    "InternalError",
    "List",
    "Nil",
    "ReadError",
    "SegVar",
    "Send",
    "Source",
    "Span",
    "Str",
    "Symbol",
    "UserError",
    "Var",
    "VrteachError",
    "__version__",
    "pretty",
    "read",
    "read_file",
    "read_one",
    "to_text",
]
