"""``--overlay out.png``: the fitted paths, junctions and ends drawn over the input, for a quick look.

The input's heights are shown as grey (min to max), grooves' paths in orange, ridges' in cyan, line
segments thinner than quadratics; junctions are red circles, ends green squares. Drawn with OpenCV
(antialiased, sub-pixel), written with OpenImageIO (8-bit RGB; the format follows the file's extension).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import OpenImageIO as oiio

from .fit import sample
from .pipeline import Result

_SHIFT = 4  # cv2 sub-pixel bits


def render(heights: np.ndarray, result: Result, scale: int = 0) -> np.ndarray:
    """The overlay as ``(H*s, W*s, 3) uint8`` (RGB); ``s`` = ``scale`` or 1, 2 or 4 to reach ~1024 px."""
    h, w = heights.shape
    s = scale or int(max(1, min(4, 1024 // max(h, w))))
    lo, hi = float(heights.min()), float(heights.max())
    grey = ((heights - lo) / (hi - lo) * 200 + 30) if hi > lo else np.full(heights.shape, 128.0)
    img = cv2.resize(grey.astype(np.uint8), (w * s, h * s), interpolation=cv2.INTER_NEAREST)
    img = np.ascontiguousarray(np.repeat(img[:, :, None], 3, axis=2))
    f = float(s * (1 << _SHIFT))

    def pt(p: np.ndarray) -> tuple[int, int]:
        return int(round(p[0] * f)), int(round(p[1] * f))

    for fp in result.paths:
        colour = (255, 140, 0) if fp.sign < 0 else (0, 200, 255)
        for seg in fp.segs:
            q = sample([seg], 0.5)
            pts = np.round(q * f).astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(img, [pts], False, colour, 1 if seg.ctrl is None else 2, cv2.LINE_AA, _SHIFT)
            cv2.circle(img, pt(seg.p1), int(1.5 * (1 << _SHIFT)), (255, 255, 255), -1, cv2.LINE_AA, _SHIFT)
    for j in result.junctions:
        cv2.circle(img, pt(j), int(4 * (1 << _SHIFT)), (255, 0, 0), 1, cv2.LINE_AA, _SHIFT)
    for e in result.ends:
        x, y = pt(e)
        r = int(3 * (1 << _SHIFT))
        cv2.rectangle(img, (x - r, y - r), (x + r, y + r), (0, 220, 0), 1, cv2.LINE_AA, _SHIFT)
    return img


def write(path: str | Path, heights: np.ndarray, result: Result, scale: int = 0) -> None:
    """Render and write the overlay to ``path`` (any format OpenImageIO writes)."""
    img = render(heights, result, scale)
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise OSError(f"{path}: cannot write an image here ({oiio.geterror().strip()})")
    try:
        if not out.open(str(path), oiio.ImageSpec(img.shape[1], img.shape[0], 3, oiio.UINT8)):
            raise OSError(f"{path}: {out.geterror().strip()}")
        if not out.write_image(img):
            raise OSError(f"{path}: {out.geterror().strip()}")
    finally:
        out.close()
