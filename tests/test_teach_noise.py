"""Estimating a recording's tracker jitter and drift from its still periods."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import indep_glove as g
import numpy as np
import pytest

from vrteach.teach.glove import GloveStream, read_glove_text
from vrteach.teach.noise import MIN_STILL, NoiseEstimate, estimate_noise, still_periods
from vrteach.teach.session import load_case
from vrteach.world.scene import SceneConfig


def _stream(pos: np.ndarray, rate: float = 60.0) -> GloveStream:
    lines = [json.dumps({"format": "vrteach-glove/1", "rate_hz": rate})]
    for i, p in enumerate(pos):
        sample = {"t": round(i / rate, 5), "pos": [round(float(v), 3) for v in p]}
        sample |= {"rot": [1.0, 0.0, 0.0, 0.0], "fingers": [8.0] * 10}
        lines.append(json.dumps(sample))
    return read_glove_text("\n".join(lines) + "\n", "still.glove.jsonl")


def _ou(n: int, sigma: float, tau: float, rate: float, rng: np.random.Generator) -> np.ndarray:
    r = math.exp(-1.0 / (rate * tau))
    out = np.empty((n, 3))
    x = rng.normal(0.0, sigma, 3)
    for i in range(n):
        x = x * r + rng.normal(0.0, sigma * math.sqrt(1 - r * r), 3)
        out[i] = x
    return out


def test_a_still_white_tracker_shows_its_jitter_and_no_drift() -> None:
    rng = np.random.default_rng(5)
    pos = np.array([0.0, 150.0, 200.0]) + rng.normal(0.0, 1.0, (1200, 3))  # 20 s
    est = estimate_noise(_stream(pos))
    assert (est.periods, est.still, est.longest) == (
        1,
        pytest.approx(1199 / 60),
        pytest.approx(1199 / 60),
    )
    assert 0.95 < est.jitter < 1.05
    assert est.drift < 0.2  # the floor of the method: a drift this small is not seen


def test_a_still_drifting_tracker_shows_both() -> None:
    # White 0.5 mm and drift 1 mm (τ 1 s) over 30 s, as with the tracker lying on the table.
    rng = np.random.default_rng(6)
    pos = 100.0 + rng.normal(0.0, 0.5, (1800, 3)) + _ou(1800, 1.0, 1.0, 60.0, rng)
    est = estimate_noise(_stream(pos))
    assert 0.45 < est.jitter < 0.6
    assert 0.85 < est.drift < 1.15
    # The tolerances that follow: √(σ² + 6 d²) as the white σ.
    sigma = math.sqrt(est.jitter**2 + 6 * est.drift**2)
    assert est.config() == SceneConfig.from_tracker_noise(est.jitter, drift=est.drift)
    assert est.config().position_tolerance == pytest.approx(1.5 * sigma)


def test_a_hand_that_never_rests_gives_no_estimate() -> None:
    t = np.arange(600) / 60.0
    pos = np.stack([100.0 * np.sin(t), 300.0 + 100.0 * np.cos(t), 50.0 + 0 * t], 1)
    stream = _stream(pos)
    assert still_periods(stream) == []
    est = estimate_noise(stream)
    assert est == NoiseEstimate(0.0, 0.0, 0.0, 0, 0.0, 0.0)
    assert est.text().startswith(f"tracker noise: no still period of {MIN_STILL:g} s or more")


@pytest.mark.parametrize("rate", [60.0, 120.0])
def test_the_jitter_of_a_demonstration_is_found_between_its_movements(rate: float) -> None:
    # An independent recording: the hand reaches, waits, fidgets and trembles; white 1.2 mm.
    case = load_case("bridge")
    cond = dataclasses.replace(g.REALISTIC, drift_share=0.0, rate_hz=rate)
    rec = g.record(case.layout, case.script.commands, 7, cond)
    est = estimate_noise(rec.stream)
    assert est.periods >= 8
    assert abs(est.jitter - 1.2) < 0.12


def test_recognise_estimate_noise_reports_it(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    pos = np.array([0.0, 150.0, 200.0]) + rng.normal(0.0, 1.0, (600, 3))
    (tmp_path / "still.glove.jsonl").write_text(
        "\n".join(
            [json.dumps({"format": "vrteach-glove/1", "rate_hz": 60.0})]
            + [
                json.dumps(
                    {
                        "t": round(i / 60.0, 5),
                        "pos": [round(float(v), 3) for v in p],
                        "rot": [1.0, 0.0, 0.0, 0.0],
                        "fingers": [8.0] * 10,
                    }
                )
                for i, p in enumerate(pos)
            ]
        )
        + "\n"
    )
    est = estimate_noise(_stream(pos))
    run = [sys.executable, "-m", "vrteach", "recognise", "still.glove.jsonl", "--layout", "bridge"]
    text = subprocess.run(
        [*run, "--estimate-noise"], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert (text.returncode, text.stdout) == (0, "")
    assert text.stderr == f"note: still.glove.jsonl: {est.text()}\n"
    assert "--tracker-noise 1.0" in text.stderr or "--tracker-noise 0.9" in text.stderr
    report = subprocess.run(
        [*run, "--estimate-noise", "--json"], capture_output=True, text=True, cwd=tmp_path,
        timeout=120,
    )  # fmt: skip
    assert json.loads(report.stdout)["noise"] == est.to_json()
