"""The CPU reference's camera images (tests only, but real code): per pixel of a :class:`Camera` looking
at ``samples/plane.obj`` (world ``x = 2u − 1``, ``z = 1 − 2v``, ``y`` = height; one texture unit is 2
world units along u, v and h), the ray marched finely through the solid of ``docs/geometry.md`` and
bisected to its surface: the hit height, the hit point and the feature id, the AOVs the shader writes
(``--aov depth,feature``); :func:`shadowed` for §5.6. The shading of a hit is
:func:`path_detail.render.reference.shading.shade`.

Shares no intersection code with the shader: rays come from :class:`path_detail.render.camera.Camera`,
membership from :class:`path_detail.encode.solid.Solid`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from path_detail.encode.solid import Solid

from ..camera import Camera
from .shading import surface_between

PLANE_SCALE = 2.0  # world units per texture unit (u, v and h) on samples/plane.obj
MARCH_DX = 2e-4  # longest horizontal march step (uv) of the reference
CRITICAL_SAMPLES = 24  # samples dt/2, dt/4, ... dt/2**24 either side of a critical height's crossing


@dataclass
class Reference:
    """Per pixel (row 0 top): ``hit`` bool (the ray meets the plane mesh), ``h`` hit height,
    ``uv`` (H, W, 2) hit point, ``feature`` id (−1 base plane, −2 background)."""

    hit: np.ndarray
    h: np.ndarray
    uv: np.ndarray
    feature: np.ndarray


def plane_rays(cam: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pixel centre: entry uv ``(H, W, 2)``, unit texture-space direction ``(H, W, 3)``, mask."""
    w, h = cam.width, cam.height
    uv = np.zeros((h, w, 2))
    d = np.zeros((h, w, 3))
    mask = np.zeros((h, w), dtype=bool)
    for py in range(h):
        for px in range(w):
            o, r = cam.ray(px + 0.5, py + 0.5)
            if r[1] >= 0:
                continue
            t = -o[1] / r[1]
            p = o + t * r
            u, v = (p[0] + 1) / 2, (1 - p[2]) / 2
            if not (0 <= u <= 1 and 0 <= v <= 1):
                continue
            mask[py, px] = True
            uv[py, px] = (u, v)
            dt = np.array([r[0], -r[2], r[1]]) / PLANE_SCALE
            d[py, px] = dt / np.linalg.norm(dt)
    return uv, d, mask


def critical_heights(solid: Solid) -> np.ndarray:
    """Heights where a ray can cross a sliver of solid thinner than any march step: the base plane,
    ``h_top`` and every profile vertex's height (the edges of horizontal facets and of the mouth)."""
    els = solid.els
    hs = [0.0, solid.h_top] + [float(h) for e in solid.real for h in els.profiles[els.profile[e]][:, 1]]
    return np.unique(np.round(hs, 12))


def reference(solid: Solid, cam: Camera, steps: int = 600, bisect: int = 40, max_dx: float = MARCH_DX) -> Reference:
    """March every pixel's ray from ``h_top`` down to below ``h_min``; bisect the first solid step.

    Each ray takes at least ``steps`` uniform steps, more where its horizontal run is long (grazing
    views) so that no step is longer than ``max_dx`` in uv. Where a ray crosses one of the
    :func:`critical_heights` it is also sampled at geometrically shrinking distances either side of the
    crossing, so a sliver of solid thinner than a step (a ray entering the base a hair outside a groove's
    mouth, or clipping the corner of a letter's top) is not stepped over.
    """
    uv, d, mask = plane_rays(cam)
    H, W = mask.shape
    idx = np.nonzero(mask.ravel())[0]
    o = uv.reshape(-1, 2)[idx]
    dd = d.reshape(-1, 3)[idx]
    h_top, h_min = solid.h_top, solid.h_min
    t_end = (h_top - h_min + 1e-4) / np.maximum(-dd[:, 2], 1e-9)
    n = np.maximum(steps, np.ceil(t_end * np.hypot(dd[:, 0], dd[:, 1]) / max_dx)).astype(np.int64)
    dt = t_end / n
    # per ray, the parameters of the extra samples around the critical heights (N, C * 2 * CRITICAL_SAMPLES)
    t_crit = (h_top - critical_heights(solid))[None, :] / np.maximum(-dd[:, 2:3], 1e-9)
    offsets = np.concatenate([-(0.5 ** np.arange(CRITICAL_SAMPLES, 0, -1)), 0.5 ** np.arange(CRITICAL_SAMPLES, 0, -1)])
    extra = (t_crit[:, :, None] + dt[:, None, None] * offsets[None, None, :]).reshape(len(idx), -1)
    extra = np.where((extra > 0) & (extra < t_end[:, None]), extra, np.inf)
    found = np.full(len(idx), np.nan)
    prev = np.zeros(len(idx))
    for k in range(1, int(n.max()) + 1):
        todo = np.nonzero(np.isnan(found) & (k <= n))[0]
        if not len(todo):
            break
        # this step's samples, in order along the ray: the extra ones in ((k-1) dt, k dt), then k dt
        lo_t, hi_t = dt[todo] * (k - 1), dt[todo] * k
        ex = extra[todo]
        ex = np.where((ex > lo_t[:, None]) & (ex < hi_t[:, None]), ex, np.inf)
        ts = np.sort(np.concatenate([ex, hi_t[:, None]], axis=1), axis=1)
        ts = ts[:, : max(1, int(np.isfinite(ts).sum(1).max()))]
        rows, cols = np.nonzero(np.isfinite(ts))
        tt = ts[rows, cols]
        r = todo[rows]
        inside = np.zeros(ts.shape, dtype=bool)
        inside[rows, cols] = solid.contains(o[r] + tt[:, None] * dd[r, :2], h_top + tt * dd[r, 2])
        hit = inside.any(1)
        first = np.argmax(inside, axis=1)
        found[todo[hit]] = ts[hit, first[hit]]
        # the last sample outside before the first inside one (or the step's last sample)
        last_out = np.where(hit, first - 1, np.isfinite(ts).sum(1) - 1)
        has_out = last_out >= 0
        prev[todo[has_out]] = ts[has_out, last_out[has_out]]
    found = np.where(np.isnan(found), t_end, found)
    lo, hi = prev.copy(), found.copy()
    for _ in range(bisect):
        mid = 0.5 * (lo + hi)
        inside = solid.contains(o + mid[:, None] * dd[:, :2], h_top + mid * dd[:, 2])
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    t_hit = hi
    eps = 1e-7
    d3 = dd.copy()
    before = np.concatenate([o + (t_hit - eps)[:, None] * dd[:, :2], (h_top + (t_hit - eps) * dd[:, 2])[:, None]], 1)
    after = np.concatenate([o + (t_hit + eps)[:, None] * dd[:, :2], (h_top + (t_hit + eps) * dd[:, 2])[:, None]], 1)
    _, feat, _ = surface_between(solid, before, after, d3)
    out_h = np.zeros(H * W)
    out_uv = np.zeros((H * W, 2))
    out_f = np.full(H * W, -2, dtype=np.int64)
    out_h[idx] = h_top + t_hit * dd[:, 2]
    out_uv[idx] = o + t_hit[:, None] * dd[:, :2]
    out_f[idx] = feat
    return Reference(mask, out_h.reshape(H, W), out_uv.reshape(H, W, 2), out_f.reshape(H, W))


def shadowed(solid: Solid, X: np.ndarray, h: np.ndarray, light: np.ndarray, steps: int = 400) -> np.ndarray:
    """Whether each point ``X`` (N, 2), ``h`` (N,) sees solid between itself and ``h_top`` towards the
    unit texture-space ``light`` direction (pointing up, to the light)."""
    if light[2] <= 0:
        return np.ones(len(X), dtype=bool)
    t_end = (solid.h_top - h + 1e-6) / light[2]
    out = np.zeros(len(X), dtype=bool)
    start = 4e-6  # leave the surface the point lies on
    for k in range(steps + 1):
        t = start + (t_end - start) * k / steps
        out |= solid.contains(X + t[:, None] * light[None, :2], h + t * light[2])
    return out
