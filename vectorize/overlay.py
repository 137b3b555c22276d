"""``--overlay out.png``: the fitted paths, junctions and ends drawn over the input, for a quick look.

The input's heights are shown as grey (min to max), grooves' paths (below the mid-level) in orange,
ridges' (above it) in cyan, line segments thinner than quadratics; junctions are red circles, ends green
squares. A legend names the colours with their counts (``groove (12)``, ``ridge (85)``, ...), in the corner
where it hides the fewest drawn paths. Drawn with OpenCV (antialiased, sub-pixel), written with
OpenImageIO (8-bit RGB; the format follows the file's extension).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import OpenImageIO as oiio

from .fit import sample
from .pipeline import Result

_SHIFT = 4  # cv2 sub-pixel bits
GROOVE = (255, 140, 0)
RIDGE = (0, 200, 255)
JUNCTION = (255, 0, 0)
END = (0, 220, 0)


def render(heights: np.ndarray, result: Result, scale: int = 0) -> np.ndarray:
    """The overlay as ``(H*s, W*s, 3) uint8`` (RGB); ``s`` = ``scale`` or 1, 2 or 4 to reach ~1024 px."""
    h, w = heights.shape
    s = scale or int(max(1, min(4, 1024 // max(h, w))))
    lo, hi = float(heights.min()), float(heights.max())
    grey = ((heights - lo) / (hi - lo) * 200 + 30) if hi > lo else np.full(heights.shape, 128.0)
    img = cv2.resize(grey.astype(np.uint8), (w * s, h * s), interpolation=cv2.INTER_NEAREST)
    img = np.ascontiguousarray(np.repeat(img[:, :, None], 3, axis=2))
    base = img.copy()
    f = float(s * (1 << _SHIFT))

    def pt(p: np.ndarray) -> tuple[int, int]:
        return int(round(p[0] * f)), int(round(p[1] * f))

    for fp in result.paths:
        colour = GROOVE if fp.sign < 0 else RIDGE
        for seg in fp.segs:
            q = sample([seg], 0.5)
            pts = np.round(q * f).astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(img, [pts], False, colour, 1 if seg.ctrl is None else 2, cv2.LINE_AA, _SHIFT)
            cv2.circle(img, pt(seg.p1), int(1.5 * (1 << _SHIFT)), (255, 255, 255), -1, cv2.LINE_AA, _SHIFT)
    for j in result.junctions:
        cv2.circle(img, pt(j), int(4 * (1 << _SHIFT)), JUNCTION, 1, cv2.LINE_AA, _SHIFT)
    for e in result.ends:
        x, y = pt(e)
        r = int(3 * (1 << _SHIFT))
        cv2.rectangle(img, (x - r, y - r), (x + r, y + r), END, 1, cv2.LINE_AA, _SHIFT)
    drawn = np.any(img != base, axis=2)
    grooves = sum(fp.sign < 0 for fp in result.paths)
    entries = [("line", GROOVE, f"groove ({grooves})"),
               ("line", RIDGE, f"ridge ({len(result.paths) - grooves})"),
               ("circle", JUNCTION, f"junction ({len(result.junctions)})"),
               ("square", END, f"end ({len(result.ends)})")]
    legend(img, entries, drawn)
    return img


def legend(img: np.ndarray, entries: list[tuple[str, tuple[int, int, int], str]], drawn: np.ndarray) -> None:
    """Draw a legend of ``(marker, rgb, label)`` entries (marker ``line`` / ``circle`` / ``square``) into
    ``img`` ``(H, W, 3) uint8``, one entry a row, in the corner where ``drawn`` ``(H, W) bool`` is least set."""
    h, w = img.shape[:2]
    font, pad = cv2.FONT_HERSHEY_SIMPLEX, 4
    fs = float(np.clip(w / 900.0, 0.3, 0.6))
    thick = 1
    sizes = [cv2.getTextSize(text, font, fs, thick)[0] for _, _, text in entries]
    row = max(sz[1] for sz in sizes) + 2 * pad
    mark = row
    bw = min(w, mark + pad + max(sz[0] for sz in sizes) + 2 * pad)
    bh = min(h, row * len(entries) + pad)
    corners = [(0, 0), (w - bw, 0), (0, h - bh), (w - bw, h - bh)]
    x0, y0 = min(corners, key=lambda c: int(drawn[c[1]: c[1] + bh, c[0]: c[0] + bw].sum()))
    box = img[y0: y0 + bh, x0: x0 + bw]
    box[:] = (box.astype(np.float32) * 0.25 + 12).astype(np.uint8)  # darkened, the map still faintly shows
    for k, ((marker, colour, text), sz) in enumerate(zip(entries, sizes, strict=True)):
        cy = y0 + pad + k * row + row // 2
        cx = x0 + pad + mark // 2
        r = max(2, row // 2 - pad)
        if marker == "line":
            cv2.line(img, (cx - r, cy), (cx + r, cy), colour, 2, cv2.LINE_AA)
        elif marker == "circle":
            cv2.circle(img, (cx, cy), r, colour, 1, cv2.LINE_AA)
        else:
            cv2.rectangle(img, (cx - r, cy - r), (cx + r, cy + r), colour, 1, cv2.LINE_AA)
        cv2.putText(img, text, (x0 + pad + mark + pad, cy + sz[1] // 2), font, fs, (235, 235, 235), thick,
                    cv2.LINE_AA)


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
