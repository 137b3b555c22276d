"""Step 1: the height field, its base surface, and the feature masks.

Images are read with OpenImageIO (8/16-bit PNG, TIFF, float EXR, anything it reads). Values become
heights in **texture units** with the Blender/Substance convention ``h = (value - mid_level) * scale``
(``--invert``: ``h = (mid_level - value) * scale``, for depth maps where white is deep). Integer images are
normalized to [0, 1]; float images are taken as they are. One channel is used as is; RGB(A) becomes
Rec. 709 luminance; alpha is ignored unless ``alpha="height"`` (the alpha channel is the height) or
``alpha="mask"`` (transparent pixels are set to the base surface, so nothing is found there).

Arrays are ``(H, W) float32`` indexed ``[row, col]``; row 0 is the top of the image (``v = 1``).

The base surface is a ``base_window``² median of the denoised heights (features are the minority of any
window, so the median is the base; it reproduces a plane -- a tilted base -- and keeps a terrace between
two base levels), refined by a normalized convolution of the featureless pixels (which interpolates the
base under grooves and ridges and follows an uneven base). Grooves and ridges are thus measured against
the local base, not a global level. ``base_window`` must exceed the widest feature and stay below the
spacing at which features cover half of the surface. (A flat closing/opening was tried as well: it keeps
terraces exactly, but on a slope it sinks beside every groove by about slope x width.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import OpenImageIO as oiio
from skimage.filters import apply_hysteresis_threshold
from skimage.morphology import remove_small_holes, remove_small_objects

from path_detail.encode.errors import InputError
from path_detail.encode.kernel.images import open_image

#: default height of a full-range value (0 -> 1) in texture units: 5 % of the tile. With mid-level 0.5 the
#: deepest groove an image can hold is 0.025 tile deep (25 px on a 1024² map).
DEFAULT_SCALE = 0.05
#: images larger than this (either side, px) are downsampled, with a warning.
DEFAULT_MAX_SIZE = 4096
#: grooves (ridges) are ignored when their amplitude is below this fraction of the ridges' (grooves').
RELATIVE_FLOOR = 0.25
#: hysteresis thresholds of the feature masks, as fractions of the side's amplitude (and at least 3σ / 6σ)
LOW_FRACTION = 0.1
HIGH_FRACTION = 0.2
#: Rec. 709 luminance weights.
LUMA = (0.2126, 0.7152, 0.0722)


@dataclass
class Image:
    """An image's values in [0,1] (integer formats) or as stored (float), ``(H, W) float32``."""

    values: np.ndarray
    source: str
    downsampled: int = 1  # factor by which the stored image was reduced
    warnings: list[str] = field(default_factory=list)


def read_image(path: str | Path, alpha: str = "ignore", max_size: int = DEFAULT_MAX_SIZE) -> Image:
    """Read ``path`` as one channel of values. Raises :class:`InputError` on anything unreadable or NaN.

    Images with a side above ``max_size`` are read in bands of rows and box-downsampled by the smallest
    integer factor that fits, so memory stays bounded by a band plus the reduced image.
    """
    if alpha not in ("ignore", "mask", "height"):
        raise InputError(f"alpha: expected ignore, mask or height (got {alpha!r})")
    if max_size < 1:
        raise InputError(f"max_size: expected at least 1 px (got {max_size})")
    path = str(path)
    inp = open_image(path)
    try:
        spec = inp.spec()
        w, h, nch = spec.width, spec.height, spec.nchannels
        if w <= 0 or h <= 0 or nch <= 0:
            raise InputError(f"{path}: empty image ({w}x{h}, {nch} channels)")
        factor = max(1, math.ceil(max(w, h) / max_size))
        alpha_ch = spec.alpha_channel if spec.alpha_channel >= 0 else (3 if nch == 4 else (1 if nch == 2 else -1))
        warnings = []
        if factor > 1:
            warnings.append(f"{path}: {w}x{h} is larger than {max_size} px; downsampled by {factor} "
                            f"to {w // factor}x{h // factor}")
        rows = []
        hh, ww = (h // factor) * factor, (w // factor) * factor
        band = factor * max(1, 256 // factor)
        for y0 in range(0, hh, band):
            y1 = min(hh, y0 + band)
            px = inp.read_scanlines(0, 0, y0, y1, 0, 0, nch, oiio.FLOAT)
            if px is None or (isinstance(px, np.ndarray) and px.size == 0):
                raise InputError(f"{path}: cannot read pixels ({inp.geterror().strip() or 'read failed'})")
            px = np.asarray(px, dtype=np.float32).reshape(y1 - y0, w, nch)[:, :ww]
            try:
                one = _one_channel(px, alpha, alpha_ch, path)
            except _NaN as bad:
                ys, xs = np.nonzero(~np.isfinite(bad.band))
                raise InputError(f"{path}: pixels are NaN or infinite (first at x={xs[0]}, y={y0 + ys[0]})") from None
            if factor > 1:
                one = one.reshape((y1 - y0) // factor, factor, ww // factor, factor).mean(axis=(1, 3))
            rows.append(one)
        vals = np.concatenate(rows, axis=0).astype(np.float32)
    finally:
        inp.close()
    return Image(vals, path, factor, warnings)


def _one_channel(px: np.ndarray, alpha: str, alpha_ch: int, path: str) -> np.ndarray:
    nch = px.shape[2]
    if alpha == "height":
        if alpha_ch < 0:
            raise InputError(f"{path}: --alpha height asked, but the image has no alpha channel")
        return px[:, :, alpha_ch]
    colour = [c for c in range(nch) if c != alpha_ch][:3]
    if len(colour) >= 3:
        lum = LUMA[0] * px[:, :, colour[0]] + LUMA[1] * px[:, :, colour[1]] + LUMA[2] * px[:, :, colour[2]]
    else:
        lum = px[:, :, colour[0]]
    if not np.isfinite(lum).all():
        raise _NaN(lum)
    if alpha == "mask":
        if alpha_ch < 0:
            raise InputError(f"{path}: --alpha mask asked, but the image has no alpha channel")
        lum = np.where(px[:, :, alpha_ch] > 0.5, lum, np.nan)
    return lum


class _NaN(Exception):
    def __init__(self, band: np.ndarray) -> None:
        self.band = band


def to_heights(values: np.ndarray, mid_level: float = 0.5, scale: float = DEFAULT_SCALE,
               invert: bool = False) -> np.ndarray:
    """Image values -> heights in texture units, ``(H, W) float32``. NaN (masked by alpha) -> the median
    height, which the base estimate then absorbs."""
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"scale: must be a positive number (got {scale!r})")
    if not math.isfinite(mid_level):
        raise InputError(f"mid-level: must be a number (got {mid_level!r})")
    h = (values.astype(np.float32) - np.float32(mid_level)) * np.float32(scale)
    if invert:
        h = -h
    nan = np.isnan(h)
    if nan.any():
        h[nan] = np.nanmedian(h) if (~nan).any() else 0.0
    return h


def noise_sigma(h: np.ndarray) -> float:
    """Robust estimate of white noise in ``h`` from neighbour differences (MAD)."""
    if h.shape[0] < 2 or h.shape[1] < 2:
        return 0.0
    d = np.concatenate([np.diff(h, axis=1).ravel(), np.diff(h, axis=0).ravel()]) / math.sqrt(2.0)
    if d.size > 400_000:
        d = d[:: d.size // 400_000]
    med = np.median(d)
    return float(1.4826 * np.median(np.abs(d - med)))


def denoise(h: np.ndarray, sigma: float = 0.8) -> np.ndarray:
    """Light Gaussian denoising (``sigma`` px); symmetric, so it moves no centreline."""
    if sigma <= 0:
        return h.astype(np.float32)
    return cv2.GaussianBlur(h.astype(np.float32), (0, 0), sigma, borderType=cv2.BORDER_REFLECT)


def pad_odd(h: np.ndarray, p: int) -> np.ndarray:
    """Pad by ``p`` on every side with the odd reflection ``2 h(edge) - h(mirror)``, which continues a
    plane (a tilted base) exactly, unlike the even reflection or replication."""
    p = int(min(p, h.shape[0] - 1, h.shape[1] - 1))
    if p <= 0:
        return h
    top = 2 * h[:1] - h[p:0:-1]
    bottom = 2 * h[-1:] - h[-2 : -p - 2 : -1]
    v = np.concatenate([top, h, bottom], axis=0)
    left = 2 * v[:, :1] - v[:, p:0:-1]
    right = 2 * v[:, -1:] - v[:, -2 : -p - 2 : -1]
    return np.concatenate([left, v, right], axis=1)


def base_surface(h: np.ndarray, window: int, sigma: float = 0.0) -> np.ndarray:
    """Local base surface of ``h`` ``(H, W) float32`` (see the module docstring): a ``window``² median
    (computed on 256 levels of the value range, which is fast at any window, over the image padded by
    :func:`pad_odd`), refined by :func:`_refine`."""
    lo, hi = float(h.min()), float(h.max())
    if not hi - lo > 1e-20:
        return np.full_like(h, lo)
    k = max(3, int(window) | 1)
    half = k // 2
    hp = pad_odd(h, half)
    pad = (hp.shape[0] - h.shape[0]) // 2
    lo, hi = float(hp.min()), float(hp.max())
    quantum = (hi - lo) / 255.0
    q = np.round((hp - lo) / quantum).astype(np.uint8)
    med = cv2.medianBlur(q, k)[pad : pad + h.shape[0], pad : pad + h.shape[1]]
    base = (lo + med.astype(np.float32) * quantum).astype(np.float32)
    return _refine(h, base, k, sigma, quantum)


def _normalized_blur(r: np.ndarray, w: np.ndarray, sigma: float) -> np.ndarray:
    """``G*(w r) / G*w`` (0 where the weights vanish), zero outside the image so that only data count;
    on a grid coarser by 2 when ``sigma`` is large (the result is smooth), interpolated back."""
    h, wd = r.shape
    f = 2 if sigma >= 4.0 and min(h, wd) >= 64 else 1
    if f > 1:
        size = (wd // f, h // f)
        wr = cv2.resize(r * w, size, interpolation=cv2.INTER_AREA)
        ww = cv2.resize(w, size, interpolation=cv2.INTER_AREA)
    else:
        wr, ww = r * w, w
    num = cv2.GaussianBlur(wr, (0, 0), sigma / f, borderType=cv2.BORDER_CONSTANT)
    den = cv2.GaussianBlur(ww, (0, 0), sigma / f, borderType=cv2.BORDER_CONSTANT)
    out = np.where(den > 0.05, num / np.maximum(den, 1e-6), 0.0).astype(np.float32)
    if f > 1:
        out = cv2.resize(out, (wd, h), interpolation=cv2.INTER_LINEAR)
    return out


def _refine(h: np.ndarray, base: np.ndarray, k: int, sigma: float, quantum: float) -> np.ndarray:
    """Add to ``base`` the smooth part of ``h - base`` over the featureless pixels (normalized
    convolution, Gaussian of ``k/6``), coarse to fine: first only the clearly featureless pixels (robust
    to a large initial error), then all but the features, so that faint features (a crack's thin end)
    stay out of the base. Features are told from the base's error on the high-passed residual: they are
    narrow, the error is smooth."""
    s_nc = max(1.0, k / 6.0)
    base = base.astype(np.float32)
    for frac in (0.15, 0.15, 0.08, 0.03, 0.03):
        r = h - base
        hp = r - _normalized_blur(r, np.ones_like(r), s_nc)
        amp = _percentile(np.abs(hp), 99.9) if hp.size >= 1000 else float(np.abs(hp).max())
        quiet = (np.abs(hp) <= max(4.0 * sigma, frac * amp, 1.5 * quantum)).astype(np.float32)
        quiet = cv2.erode(quiet, np.ones((3, 3), np.uint8))  # keep off the features' shoulders
        base = base + _normalized_blur(r, quiet, s_nc)
    return base


@dataclass
class Field:
    """The measured height field of one image.

    ``height``: raw heights, ``smooth``: denoised, ``base``: the base surface, ``residual``:
    ``height - base`` (raw, for profiles), ``residual_smooth``: ``smooth - base`` (for masks and
    centrelines); all ``(H, W) float32`` in texture units. ``grooves``/``ridges``: ``(H, W) bool`` masks of
    what lies clearly below / above the base. ``sigma``: noise of ``smooth``; ``low``/``high``: the
    hysteresis thresholds used (texture units), per sign.
    """

    height: np.ndarray
    smooth: np.ndarray
    base: np.ndarray
    residual: np.ndarray
    residual_smooth: np.ndarray
    grooves: np.ndarray
    ridges: np.ndarray
    sigma: float
    thresholds: dict[str, tuple[float, float]]

    @property
    def shape(self) -> tuple[int, int]:
        return self.height.shape  # type: ignore[return-value]


def _percentile(a: np.ndarray, q: float) -> float:
    """``np.percentile`` of at most ~1M evenly strided samples (a statistic, not an exact rank)."""
    flat = a.ravel()
    step = max(1, flat.size // 1_000_000)
    return float(np.percentile(flat[::step], q))


def amplitude(depth: np.ndarray) -> float:
    """A feature side's amplitude: the 99.9th percentile of ``depth`` (its maximum on small images)."""
    if depth.size >= 1000:
        return max(0.0, _percentile(depth, 99.9))
    return max(0.0, float(depth.max())) if depth.size else 0.0


def feature_mask(depth: np.ndarray, sigma: float, min_area: int = 12,
                 floor: float = 0.0) -> tuple[np.ndarray, tuple[float, float]]:
    """Mask of what lies clearly on one side of the base: ``depth`` (>0 toward the features, texture
    units). Hysteresis between ``low = max(3σ, LOW_FRACTION A)`` and ``high = max(6σ, HIGH_FRACTION A)``, ``A`` the
    :func:`amplitude`; nothing when ``A < max(8σ, floor)`` (noise only, flat, or negligible)."""
    amp = amplitude(depth)
    if amp <= max(8 * sigma, floor, 1e-12):
        return np.zeros(depth.shape, bool), (0.0, 0.0)
    low, high = max(3 * sigma, LOW_FRACTION * amp), max(6 * sigma, HIGH_FRACTION * amp)
    mask = apply_hysteresis_threshold(depth, low, high)
    mask = remove_small_objects(mask, max_size=min_area)
    mask = remove_small_holes(mask, max_size=min_area)
    return mask, (low, high)


def _masks(smooth: np.ndarray, base: np.ndarray, sig: float) -> tuple:
    res_s = smooth - base
    # a base from a noisy surface sits slightly off it: re-centre on the featureless pixels
    quiet = np.abs(res_s) < 3 * max(sig, 1e-12)
    if quiet.sum() > 0.05 * quiet.size:
        off = float(np.median(res_s[quiet]))
        base = base + off
        res_s = res_s - off
    # a side much weaker than the other is the other's blur and the base estimate's error, not features
    ag, ar = amplitude(-res_s), amplitude(res_s)
    grooves, tg = feature_mask(-res_s, sig, floor=RELATIVE_FLOOR * ar)
    ridges, tr = feature_mask(res_s, sig, floor=RELATIVE_FLOOR * ag)
    ridges &= ~grooves
    return grooves, ridges, res_s, base, tg, tr


def measure(h: np.ndarray, base_window: int = 41, denoise_sigma: float = 0.8) -> Field:
    """Height field -> :class:`Field` (base surface, residuals, groove and ridge masks)."""
    h = np.ascontiguousarray(h, dtype=np.float32)
    smooth = denoise(h, denoise_sigma)
    sig_raw = noise_sigma(h)
    # a Gaussian of sigma s reduces white noise by 1/(2 sqrt(pi) s)
    sig = sig_raw / (2 * math.sqrt(math.pi) * denoise_sigma) if denoise_sigma >= 0.5 else sig_raw
    base = base_surface(smooth, base_window, sig)
    grooves, ridges, res_s, base, tg, tr = _masks(smooth, base, sig)
    return Field(h, smooth, base, h - base, res_s, grooves, ridges, sig, {"grooves": tg, "ridges": tr})
