"""The large-ruleset benchmark: its generator is seeded and valid, its rows name targets."""

from __future__ import annotations

from pathlib import Path

from benchmarks.bench_ruleset_size import measure, run_one
from benchmarks.ruleset_gen import main, ruleset_text
from vrteach.lang.reader import read
from vrteach.rules import BASE_RULESETS, load_ruleset, shipped_sources


def test_generator_is_deterministic_and_sized() -> None:
    text = ruleset_text(20_000, seed=5)
    assert text == ruleset_text(20_000, seed=5)
    assert text != ruleset_text(20_000, seed=6)
    assert 20_000 <= len(text) < 24_000
    forms = read(text, "gen.vrl")
    heads = [f.head_key for f in forms]  # type: ignore[union-attr]
    assert {"defclass", "defrule"} == set(heads)
    rules = load_ruleset(*shipped_sources(BASE_RULESETS), ("gen.vrl", text))
    # The shared verbs have one rule per class: the checker's pairwise hot spot.
    assert len(rules.rules_for("pick_up")) == heads.count("defclass")


def test_generator_writes_a_file(tmp_path: Path) -> None:
    out = tmp_path / "gen.vrl"
    assert main(["3000", "--seed", "2", "--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == ruleset_text(3000, seed=2)


def test_one_stage_reports_cpu_and_memory(tmp_path: Path) -> None:
    path = tmp_path / "gen.vrl"
    path.write_text(ruleset_text(5_000), encoding="utf-8")
    timed = run_one("check", str(path), traced=False)
    assert set(timed) == {"cpu", "rss_before", "maxrss"}
    assert timed["cpu"] > 0 and timed["maxrss"] >= timed["rss_before"] > 0
    traced = run_one("read", str(path), traced=True)
    assert traced["traced_peak"] > path.stat().st_size


def test_rows_name_the_targets() -> None:
    rows = measure([0.005], ["read"])
    assert [r["figure"] for r in rows] == [
        "read 0.01 MB: speed",
        "read 0.01 MB: peak allocated (tracemalloc) / file size",
        "read 0.01 MB: max RSS growth / file size",
    ]
    speed, peak, _ = rows
    assert speed["unit"] == "MB/s" and speed["target"].startswith("≥ 1 MB/s (")
    assert peak["target"].startswith("≤ 20× (")
