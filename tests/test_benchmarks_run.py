"""The benchmark table writer of ``make bench``."""

from __future__ import annotations

from benchmarks.run import _parse_number, table


def test_anchor_numbers() -> None:
    assert _parse_number("61–66k firings/s") == 63500.0
    assert _parse_number("765–819k/s") == 792000.0
    assert _parse_number("≥ 1 MB/s") == 1.0
    assert _parse_number("870 chars/s") == 870.0
    assert _parse_number("none") is None


def test_table_has_ratio_beside_anchor() -> None:
    rows = [
        {
            "benchmark": "expansion",
            "figure": "vrteach M=10k",
            "value": 127000.0,
            "unit": "firings/s",
            "anchor": "CLIPS 61–66k firings/s",
            "target": "≥ 400k",
        },
        {
            "benchmark": "reader",
            "figure": "read",
            "value": 1.5,
            "unit": "MB/s",
            "anchor": None,
            "target": "≥ 1 MB/s",
        },
    ]
    rows.append(
        {
            "benchmark": "robot",
            "figure": "line time",
            "value": 27.17,
            "unit": "ms",
            "anchor": "872.7 chars/s",
            "target": None,
        }
    )
    assert table(rows) == (
        "| benchmark | figure | measured | unit | anchor | ratio | target |\n"
        "|---|---|---:|---|---|---:|---|\n"
        "| expansion | vrteach M=10k | 127,000 | firings/s | CLIPS 61–66k firings/s "
        "| 2.00× | ≥ 400k |\n"
        "| reader | read | 1.50 | MB/s |  |  | ≥ 1 MB/s |\n"
        "| robot | line time | 27.17 | ms | 872.7 chars/s |  |  |\n"
    )
