"""Step 5: materials: one default material, or one per label of a label image.

A label image (any image OpenImageIO reads, any size: it is sampled in UV, so it need not match the
height map's resolution) assigns each path the label found under most of its points (nearest texel).
Labels are the distinct colours (8-bit quantized); a label's material takes the label's colour as its
diffuse colour (sRGB decoded to linear), with paths.json's default specular and shininess. Label ``0``
(black) is "no label": paths there get the default material.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from path_detail.encode.kernel.colour import srgb_to_linear
from path_detail.encode.kernel.images import read_pixels

from .heightfield import InputError

DEFAULT_ID = "default"
DEFAULT = {"diffuse": [0.8, 0.8, 0.8], "specular": [0.2, 0.2, 0.2], "shininess": 32.0}


def read_labels(path: str | Path) -> np.ndarray:
    """A label image as ``(H, W) int64`` codes ``r << 16 | g << 8 | b`` (8-bit quantized; grey: r=g=b)."""
    px, _ = read_pixels(path)
    if not np.isfinite(px).all():
        raise InputError(f"{path}: the label image has NaN or infinite pixels")
    colour = px[:, :, :3] if px.shape[2] >= 3 else np.repeat(px[:, :, :1], 3, axis=2)
    q = np.clip(np.round(colour * 255), 0, 255).astype(np.int64)
    return (q[:, :, 0] << 16) | (q[:, :, 1] << 8) | q[:, :, 2]


def material_for(code: int) -> tuple[str, dict]:
    r, g, b = (code >> 16) & 255, (code >> 8) & 255, code & 255
    ident = f"label-{r:02x}{g:02x}{b:02x}"
    diffuse = [round(float(srgb_to_linear(v / 255.0)), 6) for v in (r, g, b)]  # one at a time, as the scalar
    return ident, {"diffuse": diffuse, "specular": [0.2, 0.2, 0.2], "shininess": 32.0}


def assign(paths_uv: list[np.ndarray], labels: np.ndarray | None) -> tuple[dict[str, dict], list[str]]:
    """Materials and each path's material id. ``paths_uv``: per path ``(n, 2)`` UV samples (v up)."""
    if labels is None:
        return {DEFAULT_ID: DEFAULT}, [DEFAULT_ID] * len(paths_uv)
    h, w = labels.shape
    mats: dict[str, dict] = {}
    ids = []
    for uv in paths_uv:
        col = np.clip((uv[:, 0] * w).astype(int), 0, w - 1)
        row = np.clip(((1.0 - uv[:, 1]) * h).astype(int), 0, h - 1)
        votes = Counter(int(c) for c in labels[row, col] if c != 0)
        if not votes:
            mats.setdefault(DEFAULT_ID, DEFAULT)
            ids.append(DEFAULT_ID)
            continue
        code = votes.most_common(1)[0][0]
        ident, mat = material_for(code)
        mats[ident] = mat
        ids.append(ident)
    return mats, ids
