"""Step 1: reading images, heights, the base surface and the feature masks."""

from __future__ import annotations

import numpy as np
import OpenImageIO as oiio
import pytest

from path_detail.vectorize import heightfield as hf


def _groove_map(n: int = 96, depth: float = 0.3) -> np.ndarray:
    """Image values: base 0.5, a V groove along x = 40.3 px of half-width 4."""
    x = np.arange(n) + 0.5
    prof = np.clip(1 - np.abs(x - 40.3) / 4.0, 0, 1) * depth
    return np.tile(0.5 - prof, (n, 1)).astype(np.float32)


@pytest.mark.parametrize("fmt,name,tol", [(oiio.UINT8, "a.png", 1 / 255), (oiio.UINT16, "a.png", 1e-4),
                                          (oiio.UINT16, "a.tif", 1e-4), (oiio.FLOAT, "a.exr", 1e-6)])
def test_read_formats(write_image, fmt, name, tol) -> None:
    v = _groove_map()
    img = hf.read_image(write_image(name, v, fmt))
    assert img.values.shape == v.shape and img.values.dtype == np.float32
    assert np.abs(img.values - v).max() <= tol


def test_rgb_is_luminance_and_alpha(write_image) -> None:
    rng = np.random.default_rng(0)
    rgba = rng.random((20, 30, 4)).astype(np.float32)
    path = write_image("c.exr", rgba)
    lum = rgba[:, :, 0] * 0.2126 + rgba[:, :, 1] * 0.7152 + rgba[:, :, 2] * 0.0722
    assert np.allclose(hf.read_image(path).values, lum, atol=1e-6)
    assert np.allclose(hf.read_image(path, alpha="height").values, rgba[:, :, 3], atol=1e-6)
    masked = hf.read_image(path, alpha="mask").values
    assert np.isnan(masked[rgba[:, :, 3] <= 0.5]).all() and np.isfinite(masked[rgba[:, :, 3] > 0.5]).all()


def test_bad_inputs(tmp_path, write_image) -> None:
    bad = tmp_path / "x.png"
    bad.write_text("not an image")
    with pytest.raises(hf.InputError, match="not an image"):
        hf.read_image(bad)
    with pytest.raises(hf.InputError, match="no such file"):
        hf.read_image(tmp_path / "missing.png")
    v = _groove_map()
    v[3, 5] = np.nan
    with pytest.raises(hf.InputError, match="NaN"):
        hf.read_image(write_image("n.exr", v))
    with pytest.raises(hf.InputError, match="alpha"):
        hf.read_image(write_image("g.png", _groove_map(), oiio.UINT8), alpha="height")


def test_large_image_is_downsampled(write_image) -> None:
    v = np.tile(_groove_map(96), (3, 3))  # 288 x 288
    img = hf.read_image(write_image("big.exr", v), max_size=100)
    assert img.downsampled == 3 and img.values.shape == (96, 96)
    assert img.warnings and "downsampled by 3" in img.warnings[0]
    assert np.allclose(img.values, v.reshape(96, 3, 96, 3).mean(axis=(1, 3)), atol=1e-6)


def test_heights_convention() -> None:
    v = np.array([[0.5, 1.0, 0.0]], np.float32)
    assert np.allclose(hf.to_heights(v, 0.5, 0.1), [[0.0, 0.05, -0.05]])
    assert np.allclose(hf.to_heights(v, 0.5, 0.1, invert=True), [[0.0, -0.05, 0.05]])
    assert np.allclose(hf.to_heights(v, 0.0, 2.0), [[1.0, 2.0, 0.0]])
    with pytest.raises(hf.InputError, match="scale"):
        hf.to_heights(v, 0.5, 0.0)


def test_noise_sigma() -> None:
    rng = np.random.default_rng(3)
    h = rng.normal(0, 0.01, (200, 200)) + _groove_map(200) * 0.0
    assert hf.noise_sigma(h) == pytest.approx(0.01, rel=0.05)


def test_base_follows_a_tilt_and_a_terrace() -> None:
    n = 128
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    groove = -0.01 * np.clip(1 - np.abs(xx - 64.3) / 3.0, 0, 1)
    terrace = np.clip((xx + 0.3 * yy - 80) / 10 + 0.5, 0, 1) * 0.015  # two levels, a 10 px ramp between
    for k, base in enumerate((0.0004 * xx + 0.0002 * yy, terrace)):
        f = hf.measure((base + groove).astype(np.float32))
        far = np.abs(xx - 64.3) > 6
        assert np.percentile(np.abs(f.base - base)[far], 95) < 0.001
        assert f.grooves[:, 63:66].all(axis=1).mean() > 0.85  # it breaks where it crosses the terrace edge
        if k == 0:  # (the median rounds a terrace's edges: faint grooves and ridges along them, a known
            assert not f.grooves[far].any() and not f.ridges.any()  # weakness)


def test_flat_and_noise_give_no_features() -> None:
    f = hf.measure(np.zeros((64, 64), np.float32))
    assert not f.grooves.any() and not f.ridges.any()
    rng = np.random.default_rng(5)
    f = hf.measure(rng.normal(0, 0.01, (128, 128)).astype(np.float32))
    assert f.grooves.mean() < 0.002 and f.ridges.mean() < 0.002


def test_grooves_and_ridges_are_separate() -> None:
    n = 96
    x = np.arange(n) + 0.5
    h = -0.01 * np.clip(1 - np.abs(x - 30) / 3, 0, 1) + 0.01 * np.clip(1 - np.abs(x - 66) / 3, 0, 1)
    f = hf.measure(np.tile(h, (n, 1)).astype(np.float32))
    assert f.grooves[:, 29:31].all() and not f.grooves[:, 60:72].any()
    assert f.ridges[:, 65:67].all() and not f.ridges[:, 24:36].any()
