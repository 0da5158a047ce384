"""docs/language.md cannot go stale: its tables come from the registry, its error examples
are run, and every error code the language core raises is documented.

After changing the registry or an error text, regenerate the generated parts with
``VRTEACH_UPDATE_DOCS=1 pytest tests/test_lang_docs.py`` and review the diff.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Limits, evaluate_text
from vrteach.lang.registry import reference_markdown

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "language.md"
SOURCES = [*sorted((ROOT / "vrteach" / "lang").glob("*.py")), ROOT / "vrteach/cli/lang_commands.py"]
UPDATE = os.environ.get("VRTEACH_UPDATE_DOCS") == "1"

_REFERENCE = re.compile(r"(<!-- reference:start -->\n)(.*?)(<!-- reference:end -->)", re.DOTALL)
_EXAMPLE = re.compile(
    r"#### `(?P<code>[a-z]+/[a-z-]+)`\n\n(?P<why>.*?)\n\n```vrteach\n(?P<input>.*?)```\n\n"
    r"```text\n(?P<output>.*?)```",
    re.DOTALL,
)
_HEADING = re.compile(r"^#### `([a-z]+/[a-z-]+)`$", re.MULTILINE)
_CODE = re.compile(r'code="([a-z]+/[a-z-]+)"')


def _outcome(text: str) -> tuple[str, str]:
    """The code and rendered error of an example (read, then evaluated)."""
    try:
        evaluate_text(text, "example.vrl", limits=Limits(max_depth=20, max_steps=1000))
    except UserError as error:
        return error.code, error.render() + "\n"
    return "no error", ""


def _regenerated(doc: str) -> str:
    doc = _REFERENCE.sub(lambda m: m.group(1) + reference_markdown() + m.group(3), doc)

    def example(match: re.Match[str]) -> str:
        _, output = _outcome(match.group("input"))
        start, end = match.span("output")
        whole = match.group(0)
        offset = match.start()
        return whole[: start - offset] + output + whole[end - offset :]

    return _EXAMPLE.sub(example, doc)


def test_generated_parts_are_current() -> None:
    doc = DOC.read_text(encoding="utf-8")
    fresh = _regenerated(doc)
    if UPDATE and fresh != doc:
        DOC.write_text(fresh, encoding="utf-8")
        pytest.skip("docs/language.md regenerated")
    assert fresh == doc, "docs/language.md is stale: run VRTEACH_UPDATE_DOCS=1 pytest " + __file__


def test_reference_block_is_there() -> None:
    match = _REFERENCE.search(DOC.read_text(encoding="utf-8"))
    assert match is not None and "| `setq` |" in match.group(2)


EXAMPLES = [m.groupdict() for m in _EXAMPLE.finditer(DOC.read_text(encoding="utf-8"))]


@pytest.mark.parametrize("example", EXAMPLES, ids=[e["code"] for e in EXAMPLES])
def test_each_example_raises_its_own_code(example: dict[str, str]) -> None:
    code, rendered = _outcome(example["input"])
    assert code == example["code"]
    assert rendered == example["output"]


def test_examples_cover_the_common_errors() -> None:
    assert len(EXAMPLES) >= 20


def test_every_error_code_is_documented_once() -> None:
    raised = set()
    for path in SOURCES:
        raised.update(_CODE.findall(path.read_text(encoding="utf-8")))
    headings = _HEADING.findall(DOC.read_text(encoding="utf-8"))
    assert len(headings) == len(set(headings))
    assert sorted(raised - set(headings)) == []
    assert sorted(set(headings) - raised) == []
