"""The expansion benchmark's other rulesets, changing worlds and the generated assembly agree.

Every ruleset style, every changing-world runner and CLIPS's changing world must
give the reference's primitives byte for byte on the benchmark's workload; the
shipped rules and the hand-written assembly loop must agree on a generated
assembly (several station counts, so that rings stack on poles and blocks are
put on blocks that moved).
"""

from __future__ import annotations

import hashlib

import pytest

from benchmarks.expansion import reference
from benchmarks.expansion.assembly import STATION, VrteachAssembly, generate
from benchmarks.expansion.assembly_loop import AssemblyLoop
from benchmarks.expansion.changing import ChangingReference
from benchmarks.expansion.styles import STYLES, style_path, style_ruleset
from benchmarks.expansion.vrteach_expand import VrteachChangingWorld, VrteachExpansion
from benchmarks.expansion.workload import workload

M = 60


def _run(runner: object, commands: tuple[str, ...]) -> tuple[list[str], int]:
    runner.load(commands)  # type: ignore[attr-defined]
    return runner.expand()  # type: ignore[attr-defined,no-any-return]


@pytest.fixture(scope="module")
def expected() -> tuple[list[str], int]:
    wl = workload(M)
    return reference.expand(wl.parts, wl.commands)


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("changing", [False, True])
def test_style_gives_the_reference_output(
    expected: tuple[list[str], int], style: str, changing: bool
) -> None:
    wl = workload(M)
    rules = style_ruleset(style)
    runner = (VrteachChangingWorld if changing else VrteachExpansion)(wl.parts, rules)
    assert _run(runner, wl.commands) == expected


def test_each_style_is_written_its_own_way() -> None:
    where = style_ruleset("where")
    for kind in ("part", "peg", "hole", "pole", "ring", "block"):
        assert not where.classes[kind].own_methods  # slots only: the arithmetic is in the rules
    assert "(nth ?Pos 2)" in style_path("where").read_text()
    segments = style_path("segments").read_text()
    assert "(pattern (put $?P on $?Q))" in segments and "part ?P on" not in segments
    deep = style_ruleset("deep")
    assert deep.classes["peg"].depth == 5 and deep.classes["ring"].parent.name == "flat"
    with pytest.raises(ValueError, match="unknown ruleset style 'nope'"):
        style_path("nope")


def test_changing_loop_gives_the_reference_output(expected: tuple[list[str], int]) -> None:
    wl = workload(M)
    runner = ChangingReference(wl.parts)
    assert _run(runner, wl.commands) == expected
    assert runner.version == M - 1  # one change between commands (the last one's effect)
    assert runner.parts == {(p.kind, p.color): p for p in wl.parts}  # its world left as given


def test_clips_changing_world_gives_the_reference_output(
    expected: tuple[list[str], int],
) -> None:
    pytest.importorskip("clips")
    from benchmarks.expansion.clips_expand import ClipsChangingWorld

    wl = workload(M)
    runner = ClipsChangingWorld(wl.parts)
    assert _run(runner, wl.commands) == expected
    versions = {dict(f)["version"] for f in runner.env.facts() if f.template.name == "part"}
    assert max(v for v in versions if v != "nil") == M - 1  # before the last command


ASSEMBLY_SHA256 = "6a05ce821098dcd15a5d3541a59c5d89218a12dcfc7a32fd43d7862b5928f507"
"""sha256 of the command lines of generate(50, 3, seed=7)."""


def test_assembly_is_deterministic() -> None:
    a = generate(50, 3, seed=7)
    assert a == generate(50, 3, seed=7) and generate(50, 3, seed=8) != a
    text = "".join(c + "\n" for c in a.commands)
    assert hashlib.sha256(text.encode()).hexdigest() == ASSEMBLY_SHA256
    assert a.commands[:3] == ("(pick_up peg c1)", "(put peg c1 into hole c1)", "(pick_up ring c2)")
    assert len(a.parts) == 3 * len(STATION) and a.parts[0].yaw == 30.8
    with pytest.raises(ValueError, match="at least one station"):
        generate(5, 0)


@pytest.mark.parametrize(("m", "stations"), [(48, 1), (160, 2), (200, 25)])
def test_assembly_loop_gives_the_shipped_rules_output(m: int, stations: int) -> None:
    a = generate(m, stations)
    lines, firings = _run(VrteachAssembly(a.parts), a.commands)
    assert _run(AssemblyLoop(a.parts), a.commands) == (lines, firings)
    picks = sum(c.startswith("(pick_up") for c in a.commands)
    assert firings == 6 * picks + 3 * (m - picks)
    assert len(lines) == 5 * picks + 4 * (m - picks)


def test_each_row_is_compared_with_its_own_loop_and_clips() -> None:
    from benchmarks import bench_expansion as be
    from benchmarks.expansion.bench import Timing

    names = list(be.placement())
    # Firings 100 each; expand seconds differ per implementation, so every ratio is distinct.
    seconds = {name: 0.01 * (i + 1) for i, name in enumerate(names)}
    timings = [Timing(n, 10, 100, 1.0, s, "", {}, 1, (s,)) for n, s in seconds.items()]
    rows = {r["figure"]: r["value"] for r in be.rows({10_000: timings})}

    def ratio(a: str, b: str) -> object:
        return pytest.approx(seconds[b] / seconds[a], rel=1e-12)  # type: ignore[no-any-return]

    assert rows[f"M=10k (3) {be.CHANGING} / plain loop"] == ratio(be.CHANGING, be.LOOP_CHANGING)
    assert rows[f"M=10k (3) {be.CHANGING} / CLIPS"] == ratio(be.CHANGING, be.CLIPS_CHANGING)
    assert rows["M=10k (2) vrteach, style where / plain loop"] == ratio(
        "vrteach, style where", be.LOOP
    )
    assert rows[f"M=10k (4) {be.ASSEMBLY} / plain loop"] == ratio(be.ASSEMBLY, be.LOOP_ASSEMBLY)
    assert f"M=10k (4) {be.ASSEMBLY} / CLIPS" not in rows  # no CLIPS equivalent
    table = be.table({10_000: timings})
    assert [line.split(" | ")[1] for line in table.splitlines()[2:]] == sorted(
        be.placement()[n].row for n in names
    )


def test_counts_knows_every_runner() -> None:
    from benchmarks import counts

    wl, assembly = workload(20), generate(20, 2)
    outputs = {}
    for name in counts.IMPLEMENTATIONS:
        work = assembly if name in counts.ASSEMBLY else wl
        outputs[name] = _run(counts.factory(name)(work.parts), work.commands)
    expected = reference.expand(wl.parts, wl.commands)
    assert all(outputs[n] == expected for n in counts.IMPLEMENTATIONS if n not in counts.ASSEMBLY)
    assert outputs["assembly"] == outputs["assembly-loop"] and outputs["assembly"][1] == 90
