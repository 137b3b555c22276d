"""The one image reader (OpenImageIO) of the vectorizer's height and label maps and the renderer's images.

Pixels come back as ``(H, W, C)`` float32 with row 0 the top of the image (as files store it); integer
formats are normalized to [0, 1] and not linearized. A missing or unreadable file raises
``encode.errors.InputError`` naming it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from ..errors import InputError


def open_image(path: str | Path) -> oiio.ImageInput:
    """An open ``ImageInput`` for ``path`` (close it when done)."""
    path = str(path)
    if not Path(path).is_file():
        raise InputError.at(path, "no such file")
    inp = oiio.ImageInput.open(path)
    if inp is None:
        reason = oiio.geterror().strip() or "unknown format"
        raise InputError.at(path, f"not an image OpenImageIO can read ({reason})")
    return inp


def read_pixels(path: str | Path) -> tuple[np.ndarray, list[str]]:
    """The whole first image of ``path`` as ``(H, W, C)`` float32, and its channel names."""
    inp = open_image(path)
    try:
        spec = inp.spec()
        pixels = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
        names = list(spec.channelnames)
        if pixels is None:
            raise InputError.at(str(path), f"cannot read pixels ({inp.geterror().strip() or 'read failed'})")
    finally:
        inp.close()
    return np.asarray(pixels, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels), names
