"""The CPU reference's camera images (tests only, but real code): per pixel of a :class:`Camera` looking
at ``samples/plane.obj`` (world ``x = 2u − 1``, ``z = 1 − 2v``, ``y`` = height; one texture unit is 2
world units along u, v and h), the ray marched finely through the solid of ``docs/geometry.md`` and
bisected to its surface: the hit height, the hit point and the feature id, the AOVs the shader writes
(``--aov depth,feature``); :func:`shadowed` for §5.6. The shading of a hit is
:func:`path_detail.render.reference.shade`.

Shares no intersection code with the shader: rays come from :class:`path_detail.render.camera.Camera`,
membership from :class:`path_detail.encode.solid.Solid`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from path_detail.encode.solid import Solid

from .camera import Camera

PLANE_SCALE = 2.0  # world units per texture unit (u, v and h) on samples/plane.obj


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


def _feature_at(solid: Solid, X: np.ndarray, h_before: np.ndarray, h_after: np.ndarray,
                X_before: np.ndarray) -> np.ndarray:
    """The element whose facet the ray enters through between ``before`` and ``after`` points."""
    out = np.full(len(X), -1, dtype=np.int64)
    found = np.zeros(len(X), dtype=bool)
    for e in solid.real:
        a1, s1, c1 = solid.element_regions(e, X, h_after)
        a0, s0, c0 = solid.element_regions(e, X_before, h_before)
        exited = s0 & ~s1
        entered = a1 & ~a0
        m = (exited | entered) & ~found
        if m.any():
            ids = np.full(len(X), e)
            # through an isolated end's cap: the facet belongs to the cap element
            for end in solid.ends[e]:
                if end.cap_id >= 0:
                    ids = np.where(c1 | c0, end.cap_id, ids)
            out[m] = ids[m]
            found |= m
    return out


def reference(solid: Solid, cam: Camera, steps: int = 600, bisect: int = 40) -> Reference:
    """March every pixel's ray from ``h_top`` down to below ``h_min``; bisect the first solid step."""
    uv, d, mask = plane_rays(cam)
    H, W = mask.shape
    idx = np.nonzero(mask.ravel())[0]
    o = uv.reshape(-1, 2)[idx]
    dd = d.reshape(-1, 3)[idx]
    h_top, h_min = solid.h_top, solid.h_min
    t_end = (h_top - h_min + 1e-4) / np.maximum(-dd[:, 2], 1e-9)
    found = np.full(len(idx), np.nan)
    prev = np.zeros(len(idx))
    for k in range(1, steps + 1):
        todo = np.isnan(found)
        if not todo.any():
            break
        t = t_end * k / steps
        X = o + t[:, None] * dd[:, :2]
        hh = h_top + t * dd[:, 2]
        inside = solid.contains(X, hh, active=todo)
        found[todo & inside] = t[todo & inside]
        prev[todo & ~inside] = t[todo & ~inside]
    found = np.where(np.isnan(found), t_end, found)
    lo, hi = prev.copy(), found.copy()
    for _ in range(bisect):
        mid = 0.5 * (lo + hi)
        inside = solid.contains(o + mid[:, None] * dd[:, :2], h_top + mid * dd[:, 2])
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    t_hit = hi
    eps = 1e-7
    Xa = o + (t_hit + eps)[:, None] * dd[:, :2]
    Xb = o + (t_hit - eps)[:, None] * dd[:, :2]
    feat = _feature_at(solid, Xa, h_top + (t_hit - eps) * dd[:, 2], h_top + (t_hit + eps) * dd[:, 2], Xb)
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
