"""The flood-fill painting of lit light regions equals labelling every region."""

from __future__ import annotations

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.task import segment as _segment


def _by_labels(mask: np.ndarray, solid: np.ndarray, view: np.ndarray, light: int) -> None:
    n, labels = cv2.connectedComponents(mask, connectivity=8)
    lit = np.bincount(labels[solid > 0], minlength=n) > 0
    lit[0] = False
    view[lit[labels]] = light


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.2, 0.7), st.integers(1, 40))
def test_paint_lit_matches_labelling(seed: int, density: float, most: int) -> None:
    rng = np.random.default_rng(seed)
    mask = np.where(rng.random((40, 50)) < density, 255, 0).astype(np.uint8)
    solid = np.where(rng.random((40, 50)) < 0.05, 255, 0).astype(np.uint8)
    base = rng.integers(0, 9, (40, 50)).astype(np.uint8)
    want, got = base.copy(), base.copy()
    _by_labels(mask, solid, want, 7)
    if _segment._paint_lit(mask, solid, got, 7, most):
        assert np.array_equal(got, want)
    else:
        assert np.array_equal(got, base)  # past `most` regions: nothing painted


def test_paint_lit_paints_only_regions_with_a_solid_pixel() -> None:
    mask = np.zeros((5, 7), np.uint8)
    mask[0:2, 0:2] = 255  # lit: holds the solid pixel
    mask[3:5, 4:7] = 255  # not lit
    solid = np.zeros_like(mask)
    solid[1, 1] = 255
    view = np.zeros_like(mask)
    assert _segment._paint_lit(mask, solid, view, 3)
    assert view.tolist() == [[3, 3, 0, 0, 0, 0, 0], [3, 3, 0, 0, 0, 0, 0]] + [[0] * 7] * 3
