"""The REPL: completion, multi-line entries, :commands, errors that do not end the session."""

from __future__ import annotations

from vrteach.repl import Vocabulary, completions

VOCAB = Vocabulary(
    heads=("pick_up", "put", "move_to", "MP", "MS", "GC", "GO"),
    parts={"peg": ("green",), "pole": ("green", "red"), "ring": ("blue", "yellow")},
    rules=("pick_up_part", "put_ring_to_pole", "move_to_pole"),
    keywords={"put": ("on", "into", "and", "table", "at")},
    messages=("position-get", "grasp-point", "height"),
    meta=(":rules", ":explain", ":world", ":load", ":trace", ":help", ":quit"),
    meta_arguments={":trace": ("on", "off"), ":world": ("reset",)},
)


def test_heads_complete_after_an_open_bracket() -> None:
    assert completions("(", "p", VOCAB) == ["pick_up", "put"]
    assert completions("  (", "m", VOCAB) == ["MP", "MS", "move_to"]
    assert completions("(put ring blue on (", "", VOCAB) == [
        "GC",
        "GO",
        "MP",
        "MS",
        "move_to",
        "pick_up",
        "put",
    ]


def test_colours_complete_after_a_kind() -> None:
    assert completions("(put ring blue on pole ", "", VOCAB) == ["green", "red"]
    assert completions("(pick_up POLE ", "R", VOCAB) == ["RED"]
    assert completions("(pick_up ring ", "b", VOCAB) == ["blue"]


def test_kinds_and_pattern_words_complete_inside_a_command() -> None:
    assert completions("(put ring blue ", "o", VOCAB) == ["on"]
    assert completions("(put ring blue ", "", VOCAB) == [
        "and",
        "at",
        "into",
        "on",
        "peg",
        "pole",
        "ring",
        "table",
    ]
    assert completions("(pick_up ", "P", VOCAB) == ["PEG", "POLE"]
    # pick_up has no pattern words: only kinds
    assert completions("(pick_up ", "o", VOCAB) == []


def test_messages_complete_as_the_second_word_of_a_send() -> None:
    assert completions("(x [?A ", "pos", VOCAB) == ["position-get"]
    assert completions("(x [?A position-get ", "", VOCAB) == []


def test_repl_commands_and_their_arguments() -> None:
    assert completions("", ":", VOCAB) == sorted(VOCAB.meta)
    assert completions("", ":e", VOCAB) == [":explain"]
    assert completions(":trace ", "o", VOCAB) == ["off", "on"]
    assert completions(":explain ", "put", VOCAB) == ["put_ring_to_pole"]
    assert completions(":world ", "", VOCAB) == ["reset"]
    assert completions(":help ", "", VOCAB) == []


def test_load_completes_file_names(tmp_path: object) -> None:
    from pathlib import Path

    base = Path(str(tmp_path))
    (base / "rules.vrl").write_text("")
    (base / "sub").mkdir()
    assert completions(":load ", str(base) + "/r", VOCAB) == [str(base / "rules.vrl")]
    assert completions(":load ", str(base) + "/s", VOCAB) == [str(base / "sub") + "/"]
