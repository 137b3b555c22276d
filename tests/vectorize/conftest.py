"""Shared synthetic maps for the vectorizer's tests: rasterized once per session (fixed seeds)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from path_detail.vectorize import heightfield, synth

#: supersampling of the synthetic maps (the reference rasterizer is slow; 3² samples per pixel suffice)
SUPERSAMPLE = 3
#: image scale used to store noisy maps as 8-bit images (a full-range value is 0.1 texture units)
IMAGE_SCALE = 0.1


@functools.cache
def clean(name: str) -> tuple[synth.Case, np.ndarray]:
    case = synth.CASES[name]()
    return case, case.heights(SUPERSAMPLE)


@functools.cache
def noisy(name: str, base: str, seed: int = 7) -> tuple[synth.Case, np.ndarray]:
    """The case on a ``tilt``/``uneven``/``levels`` base, Gaussian noise of 5 % of its depth, stored as an
    8-bit image and read back as heights."""
    case, h = clean(name)
    cb = synth.with_base(case, base)
    depth = max(abs(d) for d in case.depths())
    rng = np.random.default_rng(seed)
    hn = h + cb.base + rng.normal(0.0, 0.05 * depth, h.shape)
    img = synth.to_image(hn, IMAGE_SCALE, 0.5, bits=8)
    assert 0.0 < img.min() and img.max() < 1.0  # nothing clipped
    return cb, heightfield.to_heights(img, 0.5, IMAGE_SCALE)


@pytest.fixture
def write_image(tmp_path):
    """``write_image(name, array, dtype)`` -> path: write an image with OpenImageIO."""
    import OpenImageIO as oiio

    def _write(name: str, arr: np.ndarray, fmt=oiio.FLOAT) -> str:
        path = str(tmp_path / name)
        a = np.asarray(arr)
        if a.ndim == 2:  # OpenImageIO wants (H, W, C)
            a = a[:, :, None]
        a = np.ascontiguousarray(a)
        nch = a.shape[2]
        out = oiio.ImageOutput.create(path)
        assert out is not None, oiio.geterror()
        assert out.open(path, oiio.ImageSpec(a.shape[1], a.shape[0], nch, fmt))
        assert out.write_image(a)
        out.close()
        return path

    return _write
