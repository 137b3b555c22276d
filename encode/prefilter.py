"""The far-view pyramid: prefiltered statistics of the detail over texels of two or more grid cells
(issue 14; docs/geometry.md "Antialiasing", "Far views"; the channels: docs/format.md "The far part").

Each texel of each level holds the **mean over its UV rectangle** of per-point quantities of the exact
solid's top surface seen straight down (``encode.solid.Solid.top``), so every quantity is linear and a
level is the area-weighted box reduction of the level below (what a GPU's trilinear and anisotropic
filtering then interpolate):

====  ==========  ===================================================================================
 ch    name        mean over the texel of
====  ==========  ===================================================================================
 0     share.1     1 where the top point is on a facet of an element of palette material 1, else 0
 1     share.2     the same for palette material 2 (the scene's two feature materials of largest area;
                   others count as the one of nearer diffuse colour)
 2     shadow45    the share whose top point, on a facet facing the light, is in a cast shadow under a
                   light 45° high, averaged over 4 diagonal azimuths (a light-independent proxy)
 3     n.h         feature indicator × the facet's unit normal's height component (texture space)
 4-5   n.u, n.v    feature indicator × its u and v components
 6-7   m2.u, m2.v  feature indicator × ``n_u² / n_h`` and ``n_v² / n_h``: the second moments that weigh
                   each facet by its area as seen from a view direction (``docs/geometry.md``)
====  ==========  ===================================================================================

Level 0 has about ``nu / √2 × nv / √2`` texels (:func:`base_size`; each about √2 × √2 grid cells); level ``k + 1`` has
``max(1, n_k // 2)`` along each axis, as an OpenGL mipmap chain. Only level 0 is stored (the EXR's
``far`` part, half floats); :func:`levels` builds the rest on load and :func:`gpu_levels` gives what the
renderer uploads: every level as 8-bit unsigned normalized channels, ``(value - GPU_OFFSET) / GPU_SCALE``
(affine, so the GPU's filtering of the stored bytes is still the mean of the values), 8 bytes a texel:
with √2 cells a texel the whole chain takes at most a third of the grid texture's bytes (16 a cell).

>>> far, info = build_far(elements, 42, 42)            # doctest: +SKIP
>>> chain = levels(far)                               # [(28, 28, 8), (14, 14, 8), ..., (1, 1, 8)]
>>> brute = brute_force_level(elements, far.shape[:2], 2)   # level 2 sampled directly, for the tests
"""

from __future__ import annotations

import math

import numpy as np

from .elements import Elements
from .paths import Scene
from .solid import Solid

CHANNELS = ("share.1", "share.2", "shadow45", "n.h", "n.u", "n.v", "m2.u", "m2.v")
#: grid cells per level-0 texel along each axis. Finer texels are what the far colour's accuracy needs most
#: (docs/geometry.md "Far views": at 2 cells a texel the pyramid's own filter was the largest error term);
#: √2 is as fine as the memory target allows with 8-bit channels: (1 / 2) · 8 bytes · 4/3 (the mip chain)
#: = 16/3 bytes a cell, a third of the grid texture's 16.
CELLS_PER_TEXEL = math.sqrt(2.0)
#: samples per level-0 texel along each axis (about 5.7 per grid cell); shadows use every other one
SAMPLES_PER_TEXEL = 8
#: the mean of n_u^2 / n_h (and n_v^2 / n_h) the GPU's 8 bits hold: a texel all of walls 75° steep
M2_MAX = 4.0
#: the GPU's 8-bit channels hold (value - GPU_OFFSET) / GPU_SCALE, clamped to [0, 1]
GPU_OFFSET = np.array([0.0, 0.0, 0.0, 0.0, -1.0, -1.0, 0.0, 0.0])
GPU_SCALE = np.array([1.0, 1.0, 1.0, 1.0, 2.0, 2.0, M2_MAX, M2_MAX])
#: azimuths and ray steps of the 45° shadow rays
SHADOW_AZIMUTHS = 4
SHADOW_STEPS = 6
#: a one-sided difference steeper than this may straddle an edge of the top surface: try the other side
STEEP_SLOPE = 20.0
#: scenes with more elements than this get no pyramid (the exact solid's set-up grows with the relations)
MAX_ELEMENTS = 4000


def base_size(nu: int, nv: int) -> tuple[int, int]:
    """Level 0's ``(width, height)`` in texels for a ``nu × nv`` grid: ``n / CELLS_PER_TEXEL`` rounded down to a
    multiple of 4 (of 2 below 8 texels), so that the first two reductions halve texels exactly (an odd size
    would spread each split texel's content over both halves; 29 → 14 missed the brute force by 0.035)."""
    def side(n: int) -> int:
        t = max(1, math.floor(n / CELLS_PER_TEXEL + 1e-9))
        step = 4 if t >= 8 else 2 if t >= 2 else 1
        return t - t % step

    return side(nu), side(nv)


def level_sizes(width: int, height: int) -> list[tuple[int, int]]:
    """``[(w, h)]`` of every level from level 0 down to 1×1 (OpenGL's mipmap sizes)."""
    out = [(width, height)]
    while out[-1] != (1, 1):
        w, h = out[-1]
        out.append((max(1, w // 2), max(1, h // 2)))
    return out


# --- per-point quantities -----------------------------------------------------------------------------


def _diffuse(scene: Scene, els: Elements) -> np.ndarray:
    """Diffuse colours (m, 3) of material index 0 (base) … as ``Elements.material`` counts them."""
    mats = [scene.base_material] + [scene.materials[m] for m in els.material_ids]
    return np.array([m.diffuse for m in mats], dtype=np.float64).reshape(-1, 3)


def _owner(solid: Solid, X: np.ndarray, h: np.ndarray, delta: float) -> np.ndarray:
    """The element (N,) whose facet the top point ``(X, h)`` lies on, -1 for the base plane.

    Below the base the point just above the top is removed by the element whose subtraction claims it;
    above the base the point just below is the addition of the element that claims it. Where facets of
    several elements coincide, the last in the scene's order (as ``docs/geometry.md``).
    """
    owner = np.full(len(X), -1, dtype=np.int64)
    below = h < -delta
    above = h > delta
    probe = np.where(below, h + delta, h - delta)
    cand = below | above
    if not cand.any():
        return owner
    idx = np.nonzero(cand)[0]
    for e, ix in solid.near(X[idx]):
        pts = idx[ix]
        add, sub, _ = solid.element_regions(e, X[pts], probe[pts])
        claim = np.where(below[pts], sub, add & ~below[pts])
        owner[pts[claim]] = e
    return owner


def _normals(solid: Solid, X: np.ndarray, h: np.ndarray, feat: np.ndarray, eps: float) -> np.ndarray:
    """Unit facet normals (N, 3) of the top surface at feature points (the base's elsewhere): one-sided
    differences of ``Solid.top``, on the side that stays on the facet (the smaller slope)."""
    n = np.zeros((len(X), 3))
    n[:, 2] = 1.0
    idx = np.nonzero(feat)[0]
    if len(idx) == 0:
        return n
    Xf, hf = X[idx], h[idx]
    grads = []
    for axis in (0, 1):
        off = np.zeros(2)
        off[axis] = eps
        g = (solid.top(Xf + off) - hf) / eps
        steep = np.abs(g) > STEEP_SLOPE  # maybe across an edge: the other side too
        if steep.any():
            bwd = (hf[steep] - solid.top(Xf[steep] - off)) / eps
            g[steep] = np.where(np.abs(bwd) < np.abs(g[steep]), bwd, g[steep])
        grads.append(g)
    g = np.stack([-grads[0], -grads[1], np.ones(len(idx))], axis=1)
    n[idx] = g / np.linalg.norm(g, axis=1, keepdims=True)
    return n


def _shadow45(solid: Solid, X: np.ndarray, h: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(N,) the share of :data:`SHADOW_AZIMUTHS` lights 45° high under which the top point is on a
    facet facing the light and in a cast shadow (its light ray enters the solid below ``h_top``)."""
    out = np.zeros(len(X))
    gap = solid.h_top - h
    idx = np.nonzero(gap > 1e-9)[0]
    if len(idx) == 0:
        return out
    Xs, hs, ns, gs = X[idx], h[idx], n[idx], gap[idx]
    for k in range(SHADOW_AZIMUTHS):
        phi = 2.0 * math.pi * (k + 0.5) / SHADOW_AZIMUTHS  # the diagonals: u and v alike
        d = np.array([math.cos(phi), math.sin(phi)])
        faces = ns[:, :2] @ d + ns[:, 2] > 0.0  # n · (d, 1) / sqrt 2 > 0
        hit = np.zeros(len(idx), dtype=bool)
        for j in range(SHADOW_STEPS):
            t = (j + 0.5) / SHADOW_STEPS * gs  # horizontal travel = rise at 45°
            live = faces & ~hit
            if not live.any():
                break
            hit |= solid.contains(Xs + t[:, None] * d, hs + t, active=live)
        out[idx] += (faces & hit) / SHADOW_AZIMUTHS
    return out


def point_quantities(solid: Solid, slot: np.ndarray, X: np.ndarray,
                     shadow_mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The per-point values (N, 8) of :data:`CHANNELS` at UV points ``X`` (N, 2) (premultiplied by the
    feature indicator), and the owner element of each top point (-1 the base). ``slot`` gives the palette
    slot (0 or 1) of each material index (:func:`palette`). With ``shadow_mask``
    (N,) bool, shadows are traced for those points only, NaN for the others (the caller averages what
    it traced)."""
    X = np.asarray(X, dtype=np.float64).reshape(-1, 2)
    span = max(solid.h_top - solid.h_min, 1e-12)
    delta = 8.0 * span / 2**24 + 1e-12  # above Solid.top's bisection precision
    h = solid.top(X)
    owner = _owner(solid, X, h, delta)
    feat = owner >= 0
    n = _normals(solid, X, h, feat, eps=max(1e-6, 200.0 * delta))
    out = np.zeros((len(X), len(CHANNELS)))
    sl = slot[solid.els.material[np.maximum(owner, 0)]]
    out[:, 0] = feat & (sl == 0)
    out[:, 1] = feat & (sl == 1)
    nz = np.maximum(n[:, 2], 1e-3)
    out[:, 3] = np.where(feat, n[:, 2], 0.0)
    out[:, 4:6] = np.where(feat[:, None], n[:, :2], 0.0)
    out[:, 6:8] = np.where(feat[:, None], n[:, :2] ** 2 / nz[:, None], 0.0)
    sel = np.ones(len(X), dtype=bool) if shadow_mask is None else shadow_mask
    out[:, 2] = np.nan
    out[sel, 2] = _shadow45(solid, X[sel], h[sel], n[sel])
    return out, owner


# --- the pyramid -------------------------------------------------------------------------------------


def _texel_samples(width: int, height: int, s: int, seed: int = 0) -> np.ndarray:
    """UV points ((height·s)·(width·s), 2): s×s jittered strata in every texel (a regular grid would alias
    with periodic detail such as bricks), rows of v upward; reproducible from ``seed``."""
    rng = np.random.default_rng(seed)
    J, I = np.meshgrid(np.arange(height * s), np.arange(width * s), indexing="ij")
    U = (I + rng.random(I.shape)) / (width * s)
    V = (J + rng.random(J.shape)) / (height * s)
    return np.stack([U.ravel(), V.ravel()], axis=1)


def _texel_means(values: np.ndarray, width: int, height: int, s: int) -> np.ndarray:
    """Per-texel means (height, width, C) of values sampled by :func:`_texel_samples` (NaN skipped)."""
    v = values.reshape(height, s, width, s, -1)
    return np.nanmean(v, axis=(1, 3))


def palette(kd: np.ndarray, area: np.ndarray) -> tuple[list[int], np.ndarray]:
    """The two palette materials (indices) for material areas ``area`` (m,), and the slot (m,) of every
    material: its own, else the palette entry of nearer diffuse colour."""
    order = [int(i) for i in np.argsort(-area, kind="stable") if area[i] > 0][:2]
    pal = (order + order[:1] + [0, 0])[:2]
    return pal, _slots(kd, pal)


def _slots(kd: np.ndarray, pal: list[int]) -> np.ndarray:
    dist = np.stack([np.linalg.norm(kd - kd[p], axis=1) for p in pal], axis=1)
    slot = np.argmin(dist, axis=1)
    for k, p in enumerate(pal):
        slot[p] = k
    return slot


def build_far(scene: Scene, els: Elements, nu: int, nv: int,
              samples: int = SAMPLES_PER_TEXEL) -> tuple[np.ndarray, dict[str, float | str]]:
    """Level 0 ``(height, width, 8) float32`` (row ``j`` is ``v`` texel ``j``) for a ``nu × nv`` grid, and
    the metadata the shader needs: the two palette materials (``far_materials``, indices into the data
    texture's materials)."""
    solid = Solid(els)
    kd = _diffuse(scene, els)
    width, height = base_size(nu, nv)
    X = _texel_samples(width, height, samples)
    area = np.bincount(els.material[~els.cap], weights=np.hypot(*(els.p[~els.cap, 2] - els.p[~els.cap, 0]).T)
                       * els.extent[~els.cap], minlength=len(kd)) if els.n else np.zeros(len(kd))
    pal, slot = palette(kd, area)
    # shadows from every other sample along each axis (a quarter of the rays)
    sub = np.zeros((height * samples, width * samples), dtype=bool)
    sub[::2, ::2] = True
    vals, _ = point_quantities(solid, slot, X, sub.ravel())
    level0 = _texel_means(vals, width, height, samples).astype(np.float32)
    meta: dict[str, float | str] = {"far_size": f"{width}x{height}", "far_materials": f"{pal[0]},{pal[1]}"}
    return level0, meta


def far_palette_slots(scene: Scene, els: Elements, meta: dict) -> np.ndarray:
    """The slot of every material index for a pyramid built with ``meta``'s palette."""
    kd = _diffuse(scene, els)
    return _slots(kd, [int(x) for x in str(meta["far_materials"]).split(",")])


def reduction_matrix(n_old: int, n_new: int) -> np.ndarray:
    """(n_new, n_old): texel ``j`` of ``n_new`` equal texels over [0, 1] as the area-weighted mean of the
    ``n_old`` texels it overlaps."""
    a = np.arange(n_old + 1) / n_old
    b = np.arange(n_new + 1) / n_new
    lo = np.maximum(b[:-1, None], a[None, :-1])
    hi = np.minimum(b[1:, None], a[None, 1:])
    return np.clip(hi - lo, 0.0, None) * n_new


def reduce_level(level: np.ndarray) -> np.ndarray:
    """The next level (OpenGL's mipmap size) of ``level`` (h, w, C): area-weighted box reduction."""
    h, w = level.shape[:2]
    (nw, nh) = (max(1, w // 2), max(1, h // 2))
    Wv, Wu = reduction_matrix(h, nh), reduction_matrix(w, nw)
    return np.einsum("ja,abc,ib->jic", Wv, level.astype(np.float64), Wu).astype(np.float32)


def levels(level0: np.ndarray) -> list[np.ndarray]:
    """Every level, level 0 first, down to 1×1."""
    out = [np.asarray(level0, dtype=np.float32)]
    while out[-1].shape[:2] != (1, 1):
        out.append(reduce_level(out[-1]))
    return out


def to_gpu(level: np.ndarray) -> np.ndarray:
    """``level`` (h, w, 8) as the GPU stores it: uint8, ``(value - GPU_OFFSET) / GPU_SCALE`` rounded."""
    q = (np.asarray(level, dtype=np.float64) - GPU_OFFSET) / GPU_SCALE
    return np.round(np.clip(q, 0.0, 1.0) * 255.0).astype(np.uint8)


def from_gpu(stored: np.ndarray) -> np.ndarray:
    """The values (float32) that the stored bytes of :func:`to_gpu` stand for (what the shader decodes)."""
    return (GPU_OFFSET + GPU_SCALE * (np.asarray(stored, dtype=np.float64) / 255.0)).astype(np.float32)


def gpu_levels(level0: np.ndarray) -> list[np.ndarray]:
    """What the renderer uploads: every level of :func:`levels` (reduced in float, then stored) as uint8."""
    return [to_gpu(level) for level in levels(level0)]


def gpu_nbytes(width: int, height: int) -> int:
    """GPU bytes of the pyramid whose level 0 is ``width × height``: every level, 8 bytes a texel."""
    return sum(w * h * len(CHANNELS) for w, h in level_sizes(width, height))


def brute_force_level(scene: Scene, els: Elements, meta: dict, base: tuple[int, int], level: int,
                      samples: int | None = None) -> np.ndarray:
    """Level ``level`` of the pyramid whose level 0 is ``base`` = (height, width) texels and whose palette
    is ``meta``'s, sampled directly (``samples``² points per texel of that level, at other positions than
    the pyramid's own; by default 1.5 times as dense as level 0's): no box reduction involved.
    ``(h, w, 8)``."""
    solid = Solid(els)
    samples = samples or 12 * 2**level
    slot = far_palette_slots(scene, els, meta)
    w, h = level_sizes(base[1], base[0])[level]
    X = _texel_samples(w, h, samples, seed=1 + level)
    vals, _ = point_quantities(solid, slot, X)
    return _texel_means(vals, w, h, samples)
