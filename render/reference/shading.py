"""CPU reference renderer: rays traced through the solid of ``docs/geometry.md`` by a fine march and
bisection, with the shading of ``docs/geometry.md`` ("Shading"). Slow and obviously right; the shader is
held to it in tests. It shares no intersection code with the GLSL: it only asks
:class:`path_detail.encode.solid.Solid` whether points are material.

All rays are in **texture space**: a ray starts at ``(u, v, h0)`` and goes along ``(du, dv, dh)``
(tangent space with the height axis up; heights in texture units).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from path_detail.encode.elements import Elements
from path_detail.encode.paths import Scene
from path_detail.encode.solid import Solid, profile_regions

AMBIENT = 0.08  # as RenderOptions.ambient and docs/geometry.md "Shading"


@dataclass
class Hits:
    """Per ray: ``t`` (N,) ray parameter of the hit (inf: none), ``point`` (N, 3) ``(u, v, h)``,
    ``normal`` (N, 3) unit tangent-space normal facing the ray, ``feature`` (N,) element id (-1 base plane),
    ``material`` (N,) material index (0 base)."""

    t: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    feature: np.ndarray
    material: np.ndarray


def _step_for(solid: Solid) -> float:
    els = solid.els
    sizes = [1e-2]
    for e in solid.real:
        prof = els.profiles[els.profile[e]]
        seg = np.hypot(*np.diff(prof, axis=0).T)
        seg = seg[seg > 0]
        if len(seg):
            sizes.append(float(seg.min()))
    return min(sizes) / 8.0


def trace(solid: Solid, origin: np.ndarray, direction: np.ndarray, step: float | None = None,
          bisect: int = 30) -> Hits:
    """First entry of each ray into the solid.

    Parameters
    ----------
    origin : (N, 3) float, ``(u, v, h)``; direction : (N, 3) float (normalized here); a ray going up
        (``dh >= 0``) that starts above the top of the detail never hits.
    step : march step along the ray (texture units); default an eighth of the smallest profile facet.
    """
    o = np.asarray(origin, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(direction, dtype=np.float64).reshape(-1, 3)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    n = len(o)
    step = step or _step_for(solid)
    h_lo = min(solid.h_min, 0.0) - 1e-6
    h_hi = max(solid.h_top, 0.0) + 1e-6
    with np.errstate(divide="ignore"):
        t_end = np.where(d[:, 2] < 0, (o[:, 2] - h_lo) / -d[:, 2],
                         np.where(d[:, 2] > 0, (h_hi - o[:, 2]) / d[:, 2], 0.0))
    t_end = np.maximum(t_end, 0.0)
    t_hit = np.full(n, np.inf)
    t_prev = np.zeros(n)
    t = np.zeros(n)
    active = np.ones(n, dtype=bool)
    inside0 = solid.contains(o[:, :2], o[:, 2])
    t_hit[inside0] = 0.0
    active &= ~inside0
    while active.any():
        idx = np.nonzero(active)[0]
        t_new = np.minimum(t[idx] + step, t_end[idx])
        p = o[idx] + t_new[:, None] * d[idx]
        inside = solid.contains(p[:, :2], p[:, 2])
        t_prev[idx] = t[idx]
        t[idx] = t_new
        hit = idx[inside]
        t_hit[hit] = t_new[inside]
        done = idx[inside | (t_new >= t_end[idx])]
        active[done] = False
    # bisection between the last outside and the first inside parameter
    hit = np.nonzero(np.isfinite(t_hit) & (t_hit > 0))[0]
    lo, hi = t_prev[hit].copy(), t_hit[hit].copy()
    for _ in range(bisect):
        mid = 0.5 * (lo + hi)
        p = o[hit] + mid[:, None] * d[hit]
        inside = solid.contains(p[:, :2], p[:, 2])
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    t_hit[hit] = hi
    point = o + np.where(np.isfinite(t_hit), t_hit, 0.0)[:, None] * d
    normal = np.zeros((n, 3))
    feature = np.full(n, -1, dtype=np.int64)
    material = np.zeros(n, dtype=np.int64)
    ok = np.nonzero(np.isfinite(t_hit))[0]
    if len(ok):
        eps = np.maximum(1e-9, 4.0 * (hi - lo).max() if len(hit) else 1e-9)
        before = o[ok] + np.maximum(t_hit[ok] - eps, 0.0)[:, None] * d[ok]
        after = o[ok] + (t_hit[ok] + eps)[:, None] * d[ok]
        nrm, fid, mat = surface_between(solid, before, after, d[ok])
        normal[ok], feature[ok], material[ok] = nrm, fid, mat
    return Hits(t=t_hit, point=point, normal=normal, feature=feature, material=material)


def surface_between(solid: Solid, before: np.ndarray, after: np.ndarray, d: np.ndarray):
    """Normal (N, 3), feature id (N,) and material (N,) of the facet a ray crosses between the points
    ``before`` and ``after`` (N, 3) ``(u, v, h)``, going along ``d`` (N, 3): the nearest facet of the
    elements whose membership flips there, a cap's facet belonging to the cap element."""
    els: Elements = solid.els
    m = len(before)
    normal = np.tile(np.array([0.0, 0.0, 1.0]), (m, 1))
    feature = np.full(m, -1, dtype=np.int64)
    material = np.zeros(m, dtype=np.int64)
    best = np.full(m, np.inf)
    mid = 0.5 * (before + after)
    for e, idx in solid.near(mid[:, :2]):
        fb = solid.frame(e, before[idx, :2])
        fa = solid.frame(e, after[idx, :2])
        ab, sb, cb = solid.regions(e, fb, before[idx, 2])
        aa, sa, ca = solid.regions(e, fa, after[idx, 2])
        flipped = (aa & ~ab) | (sb & ~sa)
        if not flipped.any():
            continue
        sel = idx[flipped]
        fm = solid.frame(e, mid[sel, :2])
        h = mid[sel, 2]
        prof = els.profiles[els.profile[e]]
        lat, sg = fm["lat"] / fm["sg"], h / fm["sg"]
        # candidate surfaces: profile facets and wedge walls (in the lateral plane), the caps' end profiles
        # (in the longitudinal plane), the clip planes; take the nearest one
        dist_p, n2_p = _nearest_facet(prof, lat, sg)
        tan = fm["tan"]
        lat_dir = np.stack([-tan[:, 1], tan[:, 0]], axis=1)
        n3 = np.concatenate([n2_p[:, :1] * lat_dir, n2_p[:, 1:]], axis=1)
        dist = dist_p * fm["sg"]
        fid = np.full(len(sel), e)
        for (beyond, ell, q), end in zip(fm["caps"], [x for x in solid.ends[e] if x.kind == 3], strict=True):
            dq, n2q = _nearest_facet(q, ell / fm["sg"], sg)
            dq = dq * fm["sg"]
            use = beyond & (dq < dist)
            if use.any():
                out = end.out
                n3[use] = np.concatenate([n2q[use, :1] * out[None, :], n2q[use, 1:]], axis=1)
                dist[use] = dq[use]
                fid[use] = end.cap_id
        for end in solid.ends[e]:
            if end.wall:  # open ends and intersected ends stop on a visible vertical wall
                cp, cn = end.clip_point, end.clip_keep
                dc = np.abs((mid[sel, :2] - cp) @ cn)
                use = dc < dist
                if use.any():
                    n3[use] = np.concatenate([np.tile(cn, (int(use.sum()), 1)), np.zeros((int(use.sum()), 1))],
                                             axis=1)
                    dist[use] = dc[use]
                    fid[use] = e
        closer = dist <= best[sel]  # coinciding facets (duplicate paths): the later element, as the shader
        s2 = sel[closer]
        best[s2] = dist[closer]
        normal[s2] = n3[closer]
        feature[s2] = fid[closer]
        material[s2] = els.material[e]
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    flip = (normal * d).sum(1) > 0
    normal[flip] *= -1
    return normal, feature, material


def _nearest_facet(prof: np.ndarray, x: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from points ``(x, h)`` to the profile's facets and wedge walls, and that facet's normal."""
    best = np.full(len(x), np.inf)
    nrm = np.tile(np.array([0.0, 1.0]), (len(x), 1))
    for (x0, h0), (x1, h1) in zip(prof[:-1], prof[1:], strict=True):
        dx, dh = x1 - x0, h1 - h0
        L2 = dx * dx + dh * dh
        if L2 <= 0:
            continue
        t = np.clip(((x - x0) * dx + (h - h0) * dh) / L2, 0.0, 1.0)
        dist = np.hypot(x - (x0 + t * dx), h - (h0 + t * dh))
        better = dist < best
        best = np.where(better, dist, best)
        L = np.sqrt(L2)
        nrm[better] = (-dh / L, dx / L)
    # wedge walls: vertical lines above the base at the ends of the mouth intervals
    xs = np.unique(prof[np.abs(prof[:, 1]) <= 1e-15, 0])
    for xw in xs:
        mouth_l = profile_regions(prof, np.array([xw - 1e-9]), np.array([-1e-12]))[1][0]
        mouth_r = profile_regions(prof, np.array([xw + 1e-9]), np.array([-1e-12]))[1][0]
        if mouth_l == mouth_r:
            continue
        dist = np.where(h >= 0, np.abs(x - xw), np.inf)
        better = dist < best
        best = np.where(better, dist, best)
        nrm[better] = (1.0, 0.0)
    return best, nrm


def shade(hits: Hits, view_dir: np.ndarray, light_dir: np.ndarray, materials: list[dict],
          lit: np.ndarray | None = None) -> np.ndarray:
    """Blinn-Phong of docs/geometry.md ("Shading"), white light: linear RGB (N, 3).

    ``view_dir`` (N, 3): direction of the viewing ray (toward the surface); ``light_dir`` (3,) toward the
    light; ``materials[k]`` has ``diffuse``, ``specular``, ``shininess``; ``lit`` (N,) bool from
    :func:`shadowed` (all lit when None).
    """
    n = hits.normal
    l_ = np.asarray(light_dir, dtype=np.float64)
    l_ = l_ / np.linalg.norm(l_)
    v = -np.asarray(view_dir, dtype=np.float64)
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    hv = v + l_
    hv /= np.linalg.norm(hv, axis=1, keepdims=True)
    kd = np.array([materials[k]["diffuse"] for k in hits.material])
    ks = np.array([materials[k]["specular"] for k in hits.material])
    sh = np.array([materials[k]["shininess"] for k in hits.material])
    ndl = np.clip(n @ l_, 0.0, None)
    vis = np.ones(len(n)) if lit is None else lit.astype(np.float64)
    spec = np.where(ndl > 0, np.clip((n * hv).sum(1), 0.0, None) ** sh, 0.0)
    return AMBIENT * kd + vis[:, None] * (kd * ndl[:, None] + ks * spec[:, None])


def shadowed(solid: Solid, hits: Hits, light_dir: np.ndarray, offset: float = 1e-6) -> np.ndarray:
    """``lit`` (N,) bool: the visible point traced again toward the light reaches the top unblocked."""
    l_ = np.asarray(light_dir, dtype=np.float64)
    l_ = l_ / np.linalg.norm(l_)
    ok = np.isfinite(hits.t)
    lit = np.ones(len(hits.t), dtype=bool)
    if not ok.any() or l_[2] <= 0:
        return lit if l_[2] > 0 else ~ok
    start = hits.point[ok] + hits.normal[ok] * offset
    res = trace(solid, start, np.tile(l_, (int(ok.sum()), 1)))
    lit[np.nonzero(ok)[0]] = ~np.isfinite(res.t)
    return lit


def reference_solid(scene: Scene | Elements) -> Solid:
    return Solid(scene) if isinstance(scene, Elements) else Solid.from_scene(scene)
