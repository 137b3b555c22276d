"""Image output with OpenImageIO: ``.png`` / ``.tif`` / ``.jpg`` as 8-bit sRGB, ``.exr`` as linear float.

Arrays are ``(H, W, C) float32``, row 0 the **top** of the image (as files store it), linear RGB.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from path_detail.encode.kernel.colour import linear_to_srgb
from path_detail.encode.kernel.images import read_pixels, write_pixels

LINEAR_SUFFIXES = (".exr", ".hdr")
DISPLAY_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg")


def _check_complete(path: Path) -> None:
    """Raise ``OSError`` unless ``path`` decodes to the end: OpenImageIO's PNG writer reports a failed
    write (a full disk) only in ``geterror()``, which the TIFF writer fills on success too."""
    import warnings

    from PIL import Image

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Pillow warns of what it then fails on
            with Image.open(path) as im:
                im.load()
    except OSError as exc:
        raise OSError(f"{path}: write failed (the file does not read back: {exc})") from None


def write_image(path: str | Path, rgb: np.ndarray, format_suffix: str | None = None,
                attributes: dict[str, object] | None = None) -> None:
    """Write ``rgb`` ``(H, W, 3|4) float32`` linear: sRGB 8-bit for display formats, float for EXR.

    ``format_suffix`` overrides the format chosen from ``path``'s suffix (for temporary names).
    """
    path = Path(path)
    suffix = (format_suffix or path.suffix).lower()
    if suffix in LINEAR_SUFFIXES:
        write_pixels(path, rgb.astype(np.float32), "float", None, attributes, suffix.lstrip("."))
    elif suffix in DISPLAY_SUFFIXES:
        pix = rgb.astype(np.float64)
        pix[..., :3] = linear_to_srgb(pix[..., :3])
        pix = np.clip(pix, 0.0, 1.0)
        write_pixels(path, np.round(pix * 255.0).astype(np.uint8), "uint8", None, attributes, suffix.lstrip("."))
        _check_complete(path)
    else:
        raise OSError(f"{path}: unknown image format (use .png, .tif, .jpg or .exr)")


def write_channels(path: str | Path, pixels: np.ndarray, channel_names: Sequence[str],
                   attributes: dict[str, object] | None = None) -> None:
    """Write an AOV buffer ``(H, W, C) float32`` as EXR with the given channel names."""
    write_pixels(Path(path), pixels.astype(np.float32), "float", channel_names, attributes, "exr")


def read_image(path: str | Path) -> tuple[np.ndarray, list[str]]:
    """Read any image as ``(H, W, C) float32`` and its channel names (8-bit becomes [0, 1], not linearized;
    ``encode.kernel.images.read_pixels``)."""
    return read_pixels(path)
