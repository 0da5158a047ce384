"""From classified pixels to blobs: trusted bodies, unmixed edges, white cores, bores."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.calibration import Calibration
from vrteach.task.location import Blob, Image
from vrteach.task.palette import Palette
from vrteach.world.layout import Layout

_cv: Any = cv2  # OpenCV's stubs do not admit scalar operands


def join_pieces(
    blobs: list[Blob], wanted: int, classes: Image, pieces: dict[int, int]
) -> list[Blob]:
    """Blobs of one colour with pieces of one part (split by a nearer part) joined."""
    out = sorted(blobs, key=lambda b: -b.area)
    count = {id(b): 1 for b in out}
    while len(out) > wanted:
        best: tuple[float, int, int] | None = None
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                gap = float(
                    np.min(np.linalg.norm(out[i].hull[:, None, :] - out[j].hull[None], axis=2))
                )
                if best is None or gap < best[0]:
                    best = (gap, i, j)
        if best is None or best[0] > 40.0:
            break
        _gap, i, j = best
        a, b = out[i], out[j]
        hull = cv2.convexHull(np.vstack([a.hull, b.hull]).astype(np.float32)).reshape(-1, 2)
        # Only a part in front may split a part: the gap between the pieces must be
        # another colour, not the table (counted in the hull's box: the same pixels as a
        # whole-image mask, at a fraction of its cost).
        pts = np.rint(hull).astype(np.int32)
        bx, by, bw, bh = cv2.boundingRect(pts)
        rows, cols = classes.shape[:2]
        x0, y0 = max(bx, 0), max(by, 0)
        x1, y1 = min(bx + bw, cols), min(by + bh, rows)
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillConvexPoly(mask, pts - (x0, y0), 1)
        inside = classes[y0:y1, x0:x1][mask > 0]
        own = np.count_nonzero(inside == classes[int(a.centroid[1]), int(a.centroid[0])])
        other = np.count_nonzero(inside) - own
        between = max(len(inside) - a.area - b.area, 1)
        if other < 0.5 * between:
            break
        x, y, w, h = cv2.boundingRect(hull.astype(np.float32))
        total = a.area + b.area
        centroid = (
            (a.centroid[0] * a.area + b.centroid[0] * b.area) / total,
            (a.centroid[1] * a.area + b.centroid[1] * b.area) / total,
        )
        joined = Blob(a.color, total, (x, y, w, h), centroid, hull.astype(np.float64))
        count[id(joined)] = count.pop(id(a)) + count.pop(id(b))
        out = [o for k, o in enumerate(out) if k not in (i, j)] + [joined]
        out.sort(key=lambda o: -o.area)
    for o in out:
        if count.get(id(o), 1) > 1:
            pieces[id(o)] = count[id(o)]
    return out


def coloured_darks(
    found: dict[str, list[Blob]],
    palette: Palette,
    src: Image,
    origin: tuple[int, int],
    classes: Image,
) -> list[Blob]:
    """Take out dark blobs whose mean colour is not grey: a dark material's shaded face."""
    out: list[Blob] = []
    for c in palette:
        if c.achromatic != "dark" or c.name not in found:
            continue
        index = palette.index(c.name)
        keep: list[Blob] = []
        for b in found[c.name]:
            x, y, w, h = b.bbox
            # The blob's own pixels, not its hull: the hull of a partly hidden black part
            # takes in the coloured part in front of it.
            mask = np.zeros((h, w), np.uint8)
            hull = np.rint(b.hull - (x, y)).astype(np.int32)
            cv2.fillConvexPoly(mask, hull, 1)
            mask &= (classes[y : y + h, x : x + w] == index).view(np.uint8)
            x, y = x - origin[0], y - origin[1]
            sub = src[y : y + h, x : x + w]
            if sub.shape[:2] != mask.shape:
                keep.append(b)
                continue
            mean = np.asarray(cv2.mean(sub, mask)[:3])
            sat = (mean.max() - mean.min()) / max(float(mean.max()), 1.0)
            if sat > DARK_MAX_SATURATION and b.area >= 12:
                out.append(
                    replace(
                        b, why=f"dark but not grey (mean saturation {sat:.2f}): another material"
                    )
                )
            else:
                keep.append(b)
        found[c.name] = keep
    return out


DARK_MAX_SATURATION = 0.3
"""A dark blob whose mean colour is more saturated than this is not a black part."""


def trusted_bodies(core: Image, hsv: Image, loose: Image, palette: Palette) -> Image:
    """The core mask without the bodies beside a look-alike that no pixel vouches for.

    A part's shaded face is dark, so its saturation is noisy, but it joins the part's lit
    face. A look-alike's shaded face (an olive box beside a yellow part) may read as
    saturated as a part, and so may the dark, two-pixel strip of a box's side seen edge
    on (JPEG's coarse chroma overshoots there); but no pixel of them is both
    trustworthy (:meth:`Palette.trusted_core`) and 2 px inside a body. Such a body is
    dropped when it lies beside a look-alike's own body (coloured, not saturated, and
    more than a rim); elsewhere (a small part far off) it stays.
    """
    grey = np.asarray(palette.achromatic_mask(loose), np.uint8)
    # Achromatic bodies are judged by value, not saturation, and kept whole; they must
    # not vouch for a chromatic one.
    chromatic = cv2.bitwise_and(core, cv2.bitwise_not(grey))
    if cv2.countNonZero(chromatic) == 0:
        return core
    # Only the chromatic bodies' box matters, with the reach of the 5×5 open and dilate
    # below (6 px) around it: the same masks there as over the whole image, for less.
    x, y, w, h = cv2.boundingRect(chromatic)
    x0, y0 = max(x - _REACH, 0), max(y - _REACH, 0)
    x1, y1 = min(x + w + _REACH, core.shape[1]), min(y + h + _REACH, core.shape[0])
    box = (slice(y0, y1), slice(x0, x1))
    chromatic, loose_b, core_b, grey = chromatic[box], loose[box], core[box], grey[box]
    n, found = cv2.connectedComponents(chromatic, connectivity=8)
    # A look-alike's own body beside a component: pale pixels more than a rim (a 5×5
    # opening removes a part's anti-aliased edge), within 2 px.
    pale = cv2.bitwise_and(_cv.compare(loose_b, 0, cv2.CMP_GT), cv2.bitwise_not(core_b))
    pale = cv2.bitwise_and(pale, cv2.bitwise_not(grey))
    near = cv2.dilate(cv2.morphologyEx(pale, cv2.MORPH_OPEN, KERNEL5), KERNEL5)
    if not cv2.countNonZero(cv2.bitwise_and(near, chromatic)):
        return core  # no look-alike beside any body: nothing to vouch for
    if n <= 256:
        # Few components (the usual case): 8-bit labels, so that OpenCV's histograms
        # and look-up tables do the counting.
        lab8 = np.asarray(found, np.int32).astype(np.uint8)

        def hist(mask: Any) -> npt.NDArray[np.float64]:
            h = cv2.calcHist([lab8], [0], mask, [256], [0, 256])
            return np.asarray(h, np.float64).ravel()[:n]

        size, beside = hist(chromatic), hist(cv2.bitwise_and(near, chromatic))
        drop = beside >= 0.3 * np.maximum(size, 1.0)
        drop[0] = False
        if not drop.any():
            return core
        # Trust is asked only of the bodies beside a look-alike, in their box (with the
        # 5×5 erosion's reach): the rest of the image cannot vouch for them.
        table = np.zeros(256, np.uint8)
        table[:n][drop] = 255
        bx, by, bw, bh = cv2.boundingRect(cv2.LUT(lab8, table))
        bx0, by0 = max(bx - 2, 0), max(by - 2, 0)
        bx1, by1 = min(bx + bw + 2, chromatic.shape[1]), min(by + bh + 2, chromatic.shape[0])
        sub = (slice(by0 + y0, by1 + y0), slice(bx0 + x0, bx1 + x0))
        inner = (slice(by0, by1), slice(bx0, bx1))
        trusted = cv2.erode(palette.trusted_core(hsv[sub], loose[sub], core[sub]), KERNEL5)
        h_t = cv2.calcHist([np.ascontiguousarray(lab8[inner])], [0], trusted, [256], [0, 256])
        drop &= ~(np.asarray(h_t, np.float64).ravel()[:n] > 0)
        if not drop.any():
            return core
        table[:n][~drop] = 0
        out = np.array(core, np.uint8)
        out[box] = cv2.bitwise_and(core_b, cv2.bitwise_not(cv2.LUT(lab8, table)))
        return out
    trusted = cv2.erode(palette.trusted_core(hsv[box], loose_b, core_b), KERNEL5)
    labels = np.asarray(found, np.int32)
    vouched = np.zeros(n, bool)
    vouched[labels[np.asarray(trusted) > 0]] = True
    counts = np.bincount(labels.ravel(), minlength=n)
    close = np.bincount(labels[np.asarray(cv2.bitwise_and(near, chromatic)) > 0], minlength=n)
    drop = ~vouched & (close >= 0.3 * np.maximum(counts, 1))
    drop[0] = False
    out = np.array(core, np.uint8)
    out[box] = np.where(drop[labels], 0, core_b)
    return out


_REACH = 8
"""Pixels around the chromatic bodies' box that :func:`trusted_bodies` looks at (≥ 6)."""


def unmix_edges(cls: Image, core: Image, src: Image, palette: Palette, passes: int = 2) -> None:
    """Unclass (in place) a chromatic part's outline pixels less than half covered by it.

    An outline pixel mixes the part with what lies beyond (the table, a shadow, a
    look-alike box): its colour is ``a P + (1 - a) B`` for the body's colour ``P`` and
    the background's ``B`` nearby (means over 7×7 of the body and of the unclassed
    pixels). The part covers the pixel when ``a ≥ 1/2``. Keeping every coloured pixel
    down to ``min_saturation`` (about a third covered, and less beside a saturated
    look-alike) grew outlines by a pixel or more on some sides only, which an oblique
    view turns into millimetres. Two passes peel the two pixels blur and JPEG mix.
    """
    grey = np.asarray(palette.achromatic_mask(cls), np.uint8)
    coloured = cv2.bitwise_and(_cv.compare(cls, 0, cv2.CMP_GT), cv2.bitwise_not(grey))
    if cv2.countNonZero(coloured) == 0:
        return
    x, y, w, h = cv2.boundingRect(coloured)
    x0, y0 = max(x - 4, 0), max(y - 4, 0)
    x1, y1 = min(x + w + 4, cls.shape[1]), min(y + h + 4, cls.shape[0])
    view = cls[y0:y1, x0:x1]
    img = src[y0:y1, x0:x1]
    g = grey[y0:y1, x0:x1]
    body = cv2.bitwise_and(core[y0:y1, x0:x1], cv2.bitwise_not(g))
    other = cv2.bitwise_or(_cv.compare(view, 0, cv2.CMP_EQ), g)
    # Sums over 7×7 (exact in 16 bits), divided only at the outline pixels below.
    k = (7, 7)

    def sums(mask: Any) -> tuple[Any, Any]:
        colour = cv2.boxFilter(cv2.bitwise_and(img, img, mask=mask), cv2.CV_16U, k, normalize=False)
        count = cv2.boxFilter((mask > 0).view(np.uint8), cv2.CV_16U, k, normalize=False)
        return colour, count

    pb, wb = sums(body)
    po, wo = sums(other)
    # Which pixels' mixtures can be measured does not change between passes.
    measurable = cv2.bitwise_and(_cv.compare(wb, 3, cv2.CMP_GE), _cv.compare(wo, 3, cv2.CMP_GE))
    measurable = cv2.bitwise_and(measurable, cv2.bitwise_not(g))
    # Flat views of the sums (new, contiguous arrays) gather faster than 2-D indexing.
    pbf, pof, wbf, wof = pb.reshape(-1, 3), po.reshape(-1, 3), wb.ravel(), wo.ravel()
    cols = view.shape[1]
    for _ in range(passes):
        # The outline: coloured pixels with a pixel of another class beside them.
        edge = _cv.compare(cv2.erode(view, KERNEL), cv2.dilate(view, KERNEL), cv2.CMP_NE)
        edge = cv2.bitwise_and(cv2.bitwise_and(edge, measurable), _cv.compare(view, 0, cv2.CMP_GT))
        at = np.flatnonzero(edge)
        if not len(at):
            return
        part = pbf[at] / wbf[at][:, None].astype(np.float64)
        back = pof[at] / wof[at][:, None].astype(np.float64)
        d = part - back
        dd = (d * d).sum(axis=1)
        ys, xs = np.divmod(at, cols)
        a = ((img[ys, xs] - back) * d).sum(axis=1) / np.maximum(dd, 1e-6)
        # Only where the part and what lies beyond differ clearly (20 levels) is the
        # mixture measurable.
        drop = (dd > 400.0) & (a < 0.5)
        view[ys[drop], xs[drop]] = 0


def with_cores(loose: Image, core: Image, palette: Palette) -> Image:
    """The colour classes of part bodies and the edges next to them.

    A part's body is saturated (``core``); its anti-aliased edges and shaded faces may
    be less so and, mixed with the table, take a neighbouring hue (a red part's edge
    reads orange). Every coloured pixel within 2 px of a body keeps its class when that
    body has it, takes the body's class when only one body is near and the two hues are
    neighbours, and is dropped otherwise: what is coloured but far from any body is a
    look-alike. A white part's shaded faces are far from its lit top: they count when
    connected to it.
    """
    solid = cv2.morphologyEx(core, cv2.MORPH_OPEN, KERNEL)
    core_cls = cv2.bitwise_and(loose, loose, mask=solid)
    hi = cv2.dilate(core_cls, KERNEL5)
    lo = cv2.erode(cv2.bitwise_or(core_cls, cv2.bitwise_not(solid)), KERNEL5)
    coloured = _cv.compare(loose, 0, cv2.CMP_GT)
    same = cv2.bitwise_or(_cv.compare(loose, hi, cv2.CMP_EQ), _cv.compare(loose, lo, cv2.CMP_EQ))
    same = cv2.bitwise_and(same, coloured)
    cls = cv2.bitwise_and(loose, loose, mask=same)
    retake = cv2.bitwise_and(coloured, cv2.bitwise_not(same))
    retake = cv2.bitwise_and(retake, _cv.compare(hi, lo, cv2.CMP_EQ))
    retake = cv2.bitwise_and(retake, _cv.compare(hi, 0, cv2.CMP_GT))
    out = np.asarray(cls, np.uint8)
    found = cv2.findNonZero(retake)
    if found is not None:
        xs, ys = found.reshape(-1, 2).T
        hi_u8 = np.asarray(hi, np.uint8)
        near = palette.adjacent[loose[ys, xs], hi_u8[ys, xs]]
        out[ys[near], xs[near]] = hi_u8[ys[near], xs[near]]
    light = palette.light_index()
    if light:
        mask = _cv.compare(loose, light, cv2.CMP_EQ)
        if cv2.countNonZero(mask):
            x, y, w, h = cv2.boundingRect(mask)
            sub = mask[y : y + h, x : x + w]
            view = out[y : y + h, x : x + w]
            if _paint_lit(sub, solid[y : y + h, x : x + w], view, light):
                return out
            n, labels = cv2.connectedComponents(sub, connectivity=8, ltype=cv2.CV_16U)
            if 1 < n <= 256:
                # Few regions (the usual case): which are lit by a histogram, painted by a
                # look-up table; the same as the general path below, five times faster.
                small = labels.astype(np.uint8)
                hist = cv2.calcHist([small], [0], solid[y : y + h, x : x + w], [256], [0, 256])
                lut = np.where(hist.ravel() > 0, 255, 0).astype(np.uint8)
                lut[0] = 0
                np.copyto(view, np.uint8(light), where=cv2.LUT(small, lut) > 0)
            elif n > 256:
                lit = np.bincount(labels[solid[y : y + h, x : x + w] > 0], minlength=n) > 0
                lit[0] = False
                view[lit[labels]] = light
    return out


def _paint_lit(mask: Any, solid: Any, view: Image, light: int, most: int = 16) -> bool:
    """Paint (in place) ``light`` on the regions of ``mask`` that hold a ``solid`` pixel.

    A flood fill from each lit region's first solid pixel: the same regions as
    labelling every region of ``mask``, without labelling the thousands of lone bright
    specks a hostile frame has. False (nothing painted) past ``most`` lit regions.
    """
    seeds: Any = cv2.findNonZero(cv2.bitwise_and(mask, solid))
    if seeds is None:
        return True
    pts = np.asarray(seeds, np.intp).reshape(-1, 2)
    fill = np.array(mask, np.uint8)
    for _ in range(most):
        cv2.floodFill(fill, None, (int(pts[0, 0]), int(pts[0, 1])), 128, 0, 0, 8)
        pts = pts[fill[pts[:, 1], pts[:, 0]] == 255]
        if not len(pts):
            np.copyto(view, np.uint8(light), where=fill == 128)
            return True
    return False


def find_blobs(
    classes: Image,
    window: tuple[int, int, int, int],
    names: Sequence[str],
    noise: int,
    seed: npt.NDArray[np.uint8] | None = None,
) -> dict[str, list[Blob]]:
    """Every colour's blobs: one connected region of one colour each, each traced once."""
    wx0, wy0, wx1, wy1 = window
    view = classes[wy0:wy1, wx0:wx1]
    coloured = cv2.threshold(view, 0, 255, cv2.THRESH_BINARY)[1]
    # Regions of "any colour" first: outer contours never nest, so each pixel belongs to
    # exactly one filled region and a part reaching into a neighbour's box is never traced
    # again, clipped, there.
    regions, _ = cv2.findContours(coloured, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    out: dict[str, list[Blob]] = {}
    shift = np.array([wx0, wy0], np.int32)
    for region in regions:
        x, y, w, h = cv2.boundingRect(region)
        if w * h < noise or cv2.contourArea(region) + cv2.arcLength(region, True) < noise:
            continue
        own = np.zeros((h, w), np.uint8)
        cv2.drawContours(own, [region], -1, 1, -1, offset=(-x, -y))
        grounded = seed is None or bool(
            cv2.countNonZero(cv2.bitwise_and(seed[y : y + h, x : x + w], own))
        )
        roi = cv2.bitwise_and(view[y : y + h, x : x + w], view[y : y + h, x : x + w], mask=own)
        counts = np.bincount(roi.ravel(), minlength=len(names) + 1)
        colours = counts[1:].nonzero()[0]
        if len(colours) == 1:
            # One colour only (most regions): its outer contour is the region's own, the
            # same points as tracing it again (what lies in the region's holes is inside).
            if counts[colours[0] + 1] >= noise:
                contour = np.asarray(region + shift, np.int32)
                blob = _blob(names[int(colours[0])], contour, noise, grounded)
                if blob is not None:
                    out.setdefault(blob.color, []).append(blob)
            continue
        for idx in np.nonzero(counts[1:] >= noise)[0]:
            mask = (roi == idx + 1).view(np.uint8)
            contours, _ = cv2.findContours(
                mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(x + wx0, y + wy0)
            )
            for c in contours:
                blob = _blob(names[int(idx)], c, noise, grounded)
                if blob is not None:
                    out.setdefault(blob.color, []).append(blob)
    for blobs in out.values():
        blobs.sort(key=lambda b: -b.area)
    return out


def _blob(
    color: str, contour: npt.NDArray[np.int32], noise: int, grounded: bool = True
) -> Blob | None:
    # A blob's pixel count is its contour's area plus half its perimeter (the contour
    # runs through the boundary pixels' centres).
    area = round(cv2.contourArea(contour) + cv2.arcLength(contour, True) / 2.0 + 1.0)
    if area < noise:
        return None
    x, y, w, h = cv2.boundingRect(contour)
    m = cv2.moments(contour)
    if m["m00"] > 0:
        centroid = (m["m10"] / m["m00"], m["m01"] / m["m00"])
    else:
        centroid = (x + (w - 1) / 2.0, y + (h - 1) / 2.0)
    hull = cv2.convexHull(contour).reshape(-1, 2).astype(np.float64)
    return Blob(color, area, (x, y, w, h), centroid, hull, grounded=grounded)


def drop_bores(found: dict[str, list[Blob]], palette: Palette, classes: Image) -> list[Blob]:
    """Take out dark blobs ringed by another colour's blob: bores and rings' holes."""
    dark = [(c.name, palette.index(c.name)) for c in palette if c.achromatic == "dark"]
    dropped: list[Blob] = []
    rows, cols = classes.shape[:2]
    for name, index in dark:
        keep: list[Blob] = []
        for b in found.get(name, []):
            x, y, w, h = b.bbox
            x0, y0, x1, y1 = (
                max(x - 3, 0),
                max(y - 3, 0),
                min(x + w + 3, cols),
                min(y + h + 3, rows),
            )
            mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
            cv2.fillConvexPoly(mask, np.rint(b.hull - (x0, y0)).astype(np.int32), 1)
            ring = (cv2.dilate(mask, KERNEL5) > 0) & (mask == 0)
            around = classes[y0:y1, x0:x1][ring]
            around = around[around != index]
            counts = np.bincount(around, minlength=len(palette) + 1)
            counts[0] = 0
            inside = ring.sum() > 0 and counts.max() >= 0.6 * ring.sum()
            (dropped if inside else keep).append(b)
        if name in found:
            found[name] = keep
    return dropped


def _table_polygon(
    calibration: Calibration, layout: Layout, window: tuple[int, int, int, int], inset: float
) -> npt.NDArray[np.uint8] | None:
    """Window mask of the table top, shrunk by ``inset`` mm (grown when negative)."""
    x0, y0, x1, y1 = window
    w, d = layout.table_size
    t = np.linspace(0.0, 1.0, 12)
    xa, xb, ya, yb = -w / 2 + inset, w / 2 - inset, inset, d - inset
    edge = np.concatenate(
        [
            np.column_stack([xa + (xb - xa) * t, np.full_like(t, ya)]),
            np.column_stack([np.full_like(t, xb), ya + (yb - ya) * t]),
            np.column_stack([xb - (xb - xa) * t, np.full_like(t, yb)]),
            np.column_stack([np.full_like(t, xa), yb - (yb - ya) * t]),
        ]
    )
    pts = np.column_stack([edge, np.zeros(len(edge))])
    cam = pts @ calibration.rotation.T + calibration.translation
    if np.any(cam[:, 2] <= 1.0):
        return None
    uv = calibration.project(pts) - (x0, y0)
    table = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.fillPoly(table, [np.rint(uv).astype(np.int32).reshape(-1, 1, 2)], 255)
    return table


def table_masks(
    calibration: Calibration, layout: Layout, window: tuple[int, int, int, int]
) -> tuple[npt.NDArray[np.uint8] | None, npt.NDArray[np.uint8] | None]:
    """Window masks of the table top (off the fiducials) and of the fiducials."""
    x0, y0, _x1, _y1 = window
    table = _table_polygon(calibration, layout, window, 4.0)
    if table is None:
        return None, None
    if not calibration.fiducials:
        return table, None
    fid = np.zeros_like(table)
    for f in calibration.fiducials:
        # The black square and its white border (a quarter of the side all round), and a
        # little more for blur.
        grown = type(f)(f.id, f.center, f.size * 1.7, f.yaw)
        quad = calibration.project(grown.corners()) - (x0, y0)
        cv2.fillConvexPoly(fid, np.rint(quad).astype(np.int32).reshape(-1, 1, 2), 255)
    table[fid > 0] = 0
    return table, fid


KERNEL = np.ones((3, 3), np.uint8)


KERNEL5 = np.ones((5, 5), np.uint8)
