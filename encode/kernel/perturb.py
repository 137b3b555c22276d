"""Perturbations σ(s): the scale a path's profile is multiplied by at arc length ``s`` (docs/format.md).

A perturbation is a paths.json perturbation as a dict (``model_dump()`` of ``encode.paths.Perturbation``):
``{"kind": "taper", "start", "end"}``, ``{"kind": "sine", "amplitude", "period", "phase"}`` or
``{"kind": "sampled", "values"}``; tapers and sampled ones also need ``"length"``, the path's arc length
(``encode.elements.flatten`` adds it). ``None`` is no perturbation (σ = 1). Arc lengths are in the path's
units (texture units for paths.json).
"""

from __future__ import annotations

import math

import numpy as np


def scale(pert: dict | None, s: np.ndarray) -> np.ndarray:
    """``σ(s)`` for arc lengths ``s`` (any shape)."""
    s = np.asarray(s, dtype=np.float64)
    if pert is None:
        return np.ones_like(s)
    if pert["kind"] == "taper":
        L = max(pert["length"], 1e-300)
        return pert["start"] + (pert["end"] - pert["start"]) * np.clip(s / L, 0.0, 1.0)
    if pert["kind"] == "sine":
        return 1.0 + pert["amplitude"] * np.sin(2 * math.pi * s / pert["period"] + pert["phase"])
    vals = np.asarray(pert["values"], dtype=np.float64)
    L = max(pert["length"], 1e-300)
    return np.interp(np.clip(s / L, 0.0, 1.0) * (len(vals) - 1), np.arange(len(vals)), vals)


def max_scale(pert: dict | None) -> float:
    """The largest σ the perturbation reaches (1 without one)."""
    if pert is None:
        return 1.0
    if pert["kind"] == "taper":
        return max(pert["start"], pert["end"])
    if pert["kind"] == "sine":
        return 1.0 + pert["amplitude"]
    return max(pert["values"])


def restrict(pert: dict, s_a: float, s_b: float, total: float, length: float) -> dict:
    """The part ``[s_a, s_b]`` of a perturbation of a path of arc length ``total``, as the perturbation of a
    piece of arc length ``length`` in its own units (a piece of a path cut at a UV seam: ``s`` in world
    units, ``length`` in texture units). ``s_a`` and ``s_b`` may lie past the ends: a taper is extrapolated
    (and kept >= 0), a sampled one is clamped."""
    kind = pert["kind"]
    total = max(total, 1e-300)
    if kind == "taper":
        a, b = (pert["start"] + (pert["end"] - pert["start"]) * s / total for s in (s_a, s_b))
        return {"kind": "taper", "start": max(0.0, a), "end": max(0.0, b)}
    if kind == "sine":
        world = max(s_b - s_a, 1e-300)
        return {"kind": "sine", "amplitude": pert["amplitude"],
                "period": pert["period"] * max(length, 1e-300) / world,
                "phase": pert["phase"] + 2 * math.pi * s_a / pert["period"]}
    vals = np.asarray(pert["values"], dtype=np.float64)
    n = int(np.clip(math.ceil((len(vals) - 1) * (s_b - s_a) / total) + 1, 2, 256))
    at = np.linspace(s_a, s_b, n) / total * (len(vals) - 1)
    return {"kind": "sampled", "values": [float(x) for x in np.interp(at, np.arange(len(vals)), vals)]}
