"""The one image reader and writer core (OpenImageIO): the vectorizer's height and label maps, the renderer's
images and the baked maps.

Pixels come back as ``(H, W, C)`` float32 with row 0 the top of the image (as files store it); integer
formats are normalized to [0, 1] and not linearized. A missing or unreadable file raises
``encode.errors.InputError`` naming it; a write that fails raises ``OSError`` naming the file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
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


def write_pixels(path: str | Path, pixels: np.ndarray, fmt: str, channel_names: Sequence[str] | None = None,
                 attributes: Mapping[str, object] | None = None, format_name: str | None = None) -> None:
    """Write ``pixels`` ``(H, W, C)``, already converted to ``fmt`` (``"uint8"``, ``"uint16"``, ``"half"``,
    ``"float"``), to ``path`` in the format ``format_name`` names (else ``path``'s suffix)."""
    h, w, c = pixels.shape
    out = oiio.ImageOutput.create(format_name or str(path))
    if out is None:
        raise OSError(f"{path}: OpenImageIO cannot write this format ({oiio.geterror()})")
    spec = oiio.ImageSpec(w, h, c, fmt)
    if channel_names is not None:
        spec.channelnames = tuple(channel_names)
    for key, value in (attributes or {}).items():
        spec.attribute(key, value)
    if not out.open(str(path), spec):
        raise OSError(f"{path}: cannot write ({out.geterror()})")
    ok = out.write_image(np.ascontiguousarray(pixels))
    out.close()
    if not ok:
        raise OSError(f"{path}: write failed ({out.geterror()})")
