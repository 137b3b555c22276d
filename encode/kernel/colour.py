"""sRGB and linear RGB (IEC 61966-2-1), written once for every stage.

Values are in [0, 1], any shape (a Python float gives a NumPy float back). Materials, textures and the
renderer work in linear RGB; image files, SVG colours and label images are sRGB.
"""

from __future__ import annotations

import numpy as np


def srgb_to_linear(x: np.ndarray | float) -> np.ndarray:
    """The sRGB decoding curve (no clipping)."""
    x = np.asarray(x, dtype=np.float64)
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(x: np.ndarray | float) -> np.ndarray:
    """The sRGB encoding curve, input clipped to [0, 1]."""
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
