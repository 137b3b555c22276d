"""Writing a :class:`~path_detail.render.renderer.Frame`: the colour image and the AOV buffers (EXR).

AOV files, beside the colour output ``OUT.ext``:

- ``OUT.depth.exr``: ``h`` the hit height (texture units, negative below the base surface), ``Z`` the eye
  distance of the hit (world units), ``A`` coverage (0 background);
- ``OUT.normal.exr``: ``N.X N.Y N.Z`` world shading normal, ``Nt.X Nt.Y Nt.Z`` texture-space
  ``(u, v, h)`` facet normal;
- ``OUT.feature.exr``: ``id`` the feature id (element index; −1 the base surface, −2 background).

OpenEXR stores channels sorted by name: read them by name, not by position.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .image import write_channels, write_image
from .renderer import Frame


def aov_arrays(frame: Frame, name: str) -> tuple[np.ndarray, tuple[str, ...]]:
    """The ``(H, W, C) float32`` array and channel names of AOV ``name``."""
    if name == "depth":
        return np.stack([frame.hit[..., 0], frame.hit[..., 1], frame.hit[..., 3]], -1), ("h", "Z", "A")
    if name == "normal":
        return np.concatenate([frame.normal[..., :3], frame.tnormal[..., :3]], -1), (
            "N.X", "N.Y", "N.Z", "Nt.X", "Nt.Y", "Nt.Z")
    if name == "feature":
        return frame.hit[..., 2:3], ("id",)
    raise ValueError(f"unknown AOV {name!r}")


def aov_path(output: Path, name: str) -> Path:
    return output.with_name(f"{output.stem}.{name}.exr")


def write_color(path: Path, frame: Frame, suffix: str | None = None) -> None:
    """The colour buffer: RGBA for EXR (alpha = coverage), RGB for display formats."""
    suffix = (suffix or path.suffix).lower()
    pixels = frame.color if suffix == ".exr" else frame.color[..., :3]
    write_image(path, pixels, format_suffix=suffix)


def write_aov(path: Path, frame: Frame, name: str) -> None:
    """Write AOV ``name`` of ``frame`` to ``path`` (EXR)."""
    pixels, channels = aov_arrays(frame, name)
    write_channels(path, pixels, channels)
