"""What a recording's tracker does: its white jitter and slow drift, from the still periods.

The scene's tolerances follow the tracker's noise
(:meth:`vrteach.world.scene.SceneConfig.from_tracker_noise`), so a user needs to know it.
A hand at rest still trembles and sways, but slowly and smoothly compared with a sample
period, so within the periods where the hand is still:

* **jitter** — the white part of one sample's error, per axis — comes from second
  differences of successive samples (white noise of σ gives 6 σ² of variance; a smooth
  motion almost none), robustly (median absolute deviation). Tremor (8–12 Hz) counts as
  jitter: like it, it mostly averages out over a pose window;
* **drift** — the slow part, which no 0.1 s mean removes — from how far pose means
  (0.1 s) at least :data:`MIN_LAG` s apart in one still period differ, less what the
  jitter explains. Hand sway counts too, and periods shorter than the drift's time
  scale see only part of it: for a real figure, record the tracker lying still for
  10 s or more (the whole recording is then one still period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vrteach.teach.glove import GloveStream
from vrteach.world.scene import SceneConfig

Array = NDArray[np.float64]

STILL_SPEED = 25.0
"""mm/s: a hand slower than this (between pose means 0.1 s apart) is still."""
MIN_STILL = 0.3
"""s: the shortest still period used."""
MIN_LAG = 0.3
"""s: pose means this far apart (or further) measure drift."""
POSE_WINDOW = 0.1
"""s a pose mean covers (as the recogniser's events)."""


@dataclass(frozen=True, slots=True)
class NoiseEstimate:
    """A recording's tracker noise as its still periods show it (mm, σ per axis)."""

    jitter: float
    """White jitter of one sample (tracker noise and tremor)."""
    drift: float
    """Slow drift (and hand sway) seen over the still periods; 0 when none were long enough."""
    still: float
    """Seconds of still samples the estimate is from."""
    periods: int
    """Still periods used."""
    longest: float
    """The longest still period (s): drift slower than this is seen only in part."""
    lag: float
    """Mean lag (s) of the pose-mean pairs behind ``drift`` (0: none)."""

    def config(self) -> SceneConfig:
        """The scene tolerances for this noise (:meth:`SceneConfig.from_tracker_noise`)."""
        return SceneConfig.from_tracker_noise(self.jitter, drift=self.drift)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping (mm and s, rounded)."""
        return {
            "jitter_mm": round(self.jitter, 2),
            "drift_mm": round(self.drift, 2),
            "still_s": round(self.still, 2),
            "periods": self.periods,
            "longest_s": round(self.longest, 2),
            "drift_lag_s": round(self.lag, 2),
        }

    def text(self) -> str:
        """One line for people, with the options that use it."""
        if self.periods == 0:
            return (
                f"tracker noise: no still period of {MIN_STILL:g} s or more to estimate it "
                "from (record the tracker lying still for 10 s)"
            )
        drift = (
            f"slow wander {self.drift:.2f} mm over {self.lag:.1f} s (drift, or the hand's sway)"
            if self.lag
            else f"drift not seen (no still period of {2 * MIN_LAG:g} s)"
        )
        return (
            f"tracker noise: jitter {self.jitter:.2f} mm, {drift}; σ per axis, from "
            f"{self.still:.1f} s still in {self.periods} period(s), the longest "
            f"{self.longest:.1f} s. For an open-loop recording: --tracker-noise "
            f"{self.jitter:.2f} --tracker-drift {self.drift:.2f}"
        )


def still_periods(stream: GloveStream) -> list[tuple[int, int]]:
    """``(first, end)`` sample ranges where the hand is still (see :data:`STILL_SPEED`) for
    at least :data:`MIN_STILL` s, without a gap of three sample periods."""
    t, pos = stream.t, stream.pos
    n = len(stream)
    k = max(2, round(POSE_WINDOW * stream.header.rate_hz))
    if n < 2 * k:
        return []
    means = _window_means(pos, k)
    times = _window_means(t[:, None], k)[:, 0]
    # Speed of the hand between the pose mean ending at i and the one k samples earlier.
    speed = np.full(n, np.inf)
    d = np.linalg.norm(means[k:] - means[:-k], axis=1) / np.maximum(times[k:] - times[:-k], 1e-9)
    speed[2 * k - 1 :] = d[k - 1 :]
    still = speed < STILL_SPEED
    # Both windows behind a still reading are still samples.
    mask = np.zeros(n, dtype=bool)
    for i in np.flatnonzero(still).tolist():
        mask[i - 2 * k + 1 : i + 1] = True
    gap = 3.0 / stream.header.rate_hz
    broken = np.concatenate(([False], np.diff(t) > gap))
    out = []
    i = 0
    while i < n:
        if not mask[i]:
            i += 1
            continue
        j = i + 1
        while j < n and mask[j] and not broken[j]:
            j += 1
        if t[j - 1] - t[i] >= MIN_STILL:
            out.append((i, j))
        i = j
    return out


def _window_means(a: Array, k: int) -> Array:
    """Row i: the mean of rows i-k+1 … i (rows before k-1 are partial sums' means: unused)."""
    c = np.cumsum(np.vstack([np.zeros((1, a.shape[1])), a]), axis=0)
    out = np.empty_like(a, dtype=np.float64)
    out[k - 1 :] = (c[k:] - c[:-k]) / k
    out[: k - 1] = a[: k - 1]
    return out


def estimate_noise(stream: GloveStream) -> NoiseEstimate:
    """Jitter and drift of the tracker of ``stream``, from its still periods."""
    periods = still_periods(stream)
    if not periods:
        return NoiseEstimate(0.0, 0.0, 0.0, 0, 0.0, 0.0)
    t, pos = stream.t, stream.pos
    k = max(2, round(POSE_WINDOW * stream.header.rate_hz))
    period = 1.0 / stream.header.rate_hz
    second: list[Array] = []
    pairs: list[Array] = []
    lags: list[Array] = []
    for lo, hi in periods:
        tt, pp = t[lo:hi], pos[lo:hi]
        dt = np.diff(tt)
        even = (dt[1:] < 1.5 * period) & (dt[:-1] < 1.5 * period)
        second.append((pp[2:] - 2 * pp[1:-1] + pp[:-2])[even])
        # Non-overlapping pose means, and every pair of them far enough apart.
        m = (hi - lo) // k
        if m < 2:
            continue
        means = pp[: m * k].reshape(m, k, 3).mean(axis=1)
        mt = tt[: m * k].reshape(m, k).mean(axis=1)
        a, b = np.triu_indices(m, 1)
        far = mt[b] - mt[a] >= MIN_LAG
        pairs.append(means[b[far]] - means[a[far]])
        lags.append(mt[b[far]] - mt[a[far]])
    d2 = np.concatenate(second)
    jitter = 0.0
    if d2.shape[0]:
        mad = np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0)
        jitter = float(np.sqrt(np.mean((1.4826 * mad) ** 2 / 6.0)))
    drift = lag = 0.0
    if pairs and sum(p.shape[0] for p in pairs):
        diff = np.concatenate(pairs)
        # Half the mean square difference of two means: drift² + jitter²/k.
        gamma = 0.5 * float(np.mean(diff * diff))
        drift = math.sqrt(max(0.0, gamma - jitter * jitter / k))
        lag = float(np.mean(np.concatenate(lags)))
    still = float(sum(t[hi - 1] - t[lo] for lo, hi in periods))
    longest = float(max(t[hi - 1] - t[lo] for lo, hi in periods))
    return NoiseEstimate(jitter, drift, still, len(periods), longest, lag)
