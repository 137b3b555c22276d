"""The solid of ``docs/geometry.md`` as a point-membership test — slow, vectorized, obviously right.

This is the CPU reference the shader is held to, and the "exact evaluation of the geometry" that the
vectorizer's synthetic maps and relief mapping's height textures are rasterized from. It works from the
flattened elements and their relations (``encode.elements``), never from the textures, and shares no
intersection code with the shader.

Coordinates: texture space, ``X = (u, v)`` with v up, heights ``h`` in texture units relative to the base
(negative below).

>>> solid = Solid.from_scene(scene)                          # doctest: +SKIP
>>> solid.contains(np.array([[0.5, 0.5]]), np.array([-0.001]))
>>> hm = height_map(scene, 256, 256, supersample=4)          # (256, 256) float32, row 0 = top (v = 1)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .elements import CAP, CORNER, TJUNCTION, Elements, flatten
from .kernel import curves, perturb
from .paths import Scene
from .tolerances import SOLID_MOUTH_EPS as _EPS_H

# --- profile polygons --------------------------------------------------------------------------------


def polygon_inside(poly: np.ndarray, x: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Even-odd membership of points ``(x, h)`` in the profile polygon ``poly`` (n, 2) closed by the base.

    The polygon is the profile polyline plus the segment from its last point back to its first.
    """
    inside = np.zeros(x.shape, dtype=bool)
    n = len(poly)
    for i in range(n):
        x0, h0 = poly[i]
        x1, h1 = poly[(i + 1) % n]
        if h0 == h1:
            continue
        # horizontal ray toward +x from (x, h): crosses the edge if h is within [min, max) of its heights
        cond = (h0 <= h) != (h1 <= h)
        xc = x0 + (h - h0) * (x1 - x0) / (h1 - h0)
        inside ^= cond & (x < xc)
    return inside


def profile_regions(poly: np.ndarray, x: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(add, sub)`` membership in a profile's additions ``A`` and subtractions ``S`` (docs/geometry.md)."""
    inside = polygon_inside(poly, x, h)
    mouth = polygon_inside(poly, x, np.full_like(h, -_EPS_H))
    add = inside & (h > 0)
    sub = (inside & (h < 0)) | ((h >= 0) & mouth)
    return add, sub


# --- element frames ---------------------------------------------------------------------------------


def _curve(p: np.ndarray, quad: bool, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 2) and unit tangents (N, 2) of one element at parameters ``t``."""
    if not quad:
        return curves.line_point(p, t), np.broadcast_to(curves.line_direction(p), (len(t), 2))
    return curves.quad_point(p, t), curves.quad_tangent(p, t)


def _closest(p: np.ndarray, quad: bool, X: np.ndarray) -> np.ndarray:
    """Clamped parameter (N,) of the point of one element closest to each of ``X`` (N, 2)."""
    if quad:
        return curves.quad_nearest(p, X, steps=12)[0]
    return curves.line_nearest(p, X)[0]


def _arc_length_to(p: np.ndarray, quad: bool, t: np.ndarray) -> np.ndarray:
    """Arc length from the element's start to parameter ``t``."""
    if not quad:
        return t * float(np.hypot(*(p[2] - p[0])))
    return curves.quad_length_to(p, t)


# --- the solid ---------------------------------------------------------------------------------------


@dataclass
class _End:
    kind: int  # 0 normal-line clip, CORNER, TJUNCTION, CAP
    point: np.ndarray  # the end point
    out: np.ndarray  # outward tangent at the end (away from the element)
    clip_point: np.ndarray  # a point on the clip line
    clip_keep: np.ndarray  # normal of the clip half-plane: keep dot(X - clip_point, clip_keep) <= 0
    cap_profile: np.ndarray | None = None
    cap_id: int = -1
    wall: bool = False  # the clip is a visible wall (an open end, an intersected end), not a joint


class Solid:
    """Membership in the solid of a flattened scene (``encode.elements.Elements``)."""

    def __init__(self, els: Elements, materials: list[int] | None = None) -> None:
        self.els = els
        self.real = [e for e in range(els.n) if not els.cap[e]]
        self._joints: set[tuple[int, int]] = set()
        starts: dict[tuple[int, tuple[float, float]], int] = {}
        for e in self.real:
            starts[(int(els.path[e]), tuple(np.round(els.p[e][0], 12)))] = e
        for e in self.real:
            f = starts.get((int(els.path[e]), tuple(np.round(els.p[e][2], 12))))
            if f is not None and f != e:
                self._joints.update({(e, 1), (f, 0)})
        self.ends = {e: [self._end(e, 0), self._end(e, 1)] for e in self.real}
        self.h_top = float(els.max_h.max()) if els.n else 0.0
        self.h_min = float(els.min_h.min()) if els.n else 0.0
        lo, hi = [], []
        for e in self.real:
            r = els.extent[e] * 2.0 + 1e-9  # generous: covers caps and miters up to the limit below
            for end in self.ends[e]:
                if end.kind == CORNER:
                    r = max(r, float(np.hypot(*(end.clip_point - end.point))) + els.extent[e] * 4.0)
            lo.append(els.p[e].min(0) - r)
            hi.append(els.p[e].max(0) + r)
        self.lo = np.array(lo).reshape(-1, 2)
        self.hi = np.array(hi).reshape(-1, 2)

    @classmethod
    def from_scene(cls, scene: Scene) -> Solid:
        return cls(flatten(scene))

    def _end(self, e: int, which: int) -> _End:
        els = self.els
        p, quad = els.p[e], bool(els.quad[e])
        t = np.array([float(which)])
        pt, tan = _curve(p, quad, t)
        pt, tan = pt[0], tan[0]
        out = tan if which == 1 else -tan
        end = _End(0, pt, out, pt, out, wall=(e, which) not in self._joints)
        for r in els.relations:
            mine = (r.a == e and r.a_end == which) or (r.kind == CORNER and r.b == e and r.b_end == which)
            if not mine:
                continue
            if r.kind == CORNER:
                other = r.b if r.a == e else r.a
                o_end = r.b_end if r.a == e else r.a_end
                _, o_tan = _curve(els.p[other], bool(els.quad[other]), np.array([float(o_end)]))
                o_out = o_tan[0] if o_end == 1 else -o_tan[0]
                # miter: the bisecting line; keep the side of this element (normal = out - o_out)
                n = out - o_out
                end = _End(CORNER, pt, out, pt, n / np.hypot(*n))
            elif r.kind == TJUNCTION:
                b = r.b
                bq = bool(els.quad[b])
                cb, btan = _curve(els.p[b], bq, _closest(els.p[b], bq, pt[None]))
                nb = np.array([-btan[0][1], btan[0][0]])
                inner = pt - out * max(float(els.extent[e]), 1e-6)
                keep = nb if (inner - cb[0]) @ nb < 0 else -nb
                end = _End(TJUNCTION, pt, out, cb[0], keep, wall=True)
            elif r.kind == CAP:
                end = _End(CAP, pt, out, pt, out, cap_profile=els.profiles[els.profile[r.b]], cap_id=r.b)
        return end

    def frame(self, e: int, X: np.ndarray) -> dict:
        """Everything about points ``X`` (N, 2) relative to element ``e`` that does not depend on height."""
        els = self.els
        p, quad = els.p[e], bool(els.quad[e])
        t = _closest(p, quad, X)
        c, tan = _curve(p, quad, t)
        rel = X - c
        lat = rel[:, 0] * -tan[:, 1] + rel[:, 1] * tan[:, 0]
        s = els.s0[e] + _arc_length_to(p, quad, t)
        k = int(els.perturbation[e])
        sigma = perturb.scale(els.perturbations[k] if k >= 0 else None, s)
        ok = sigma > 1e-12
        keep = ok.copy()
        caps = []
        for end in self.ends[e]:
            beyond = (X - end.point) @ end.out > 0
            if end.kind == CAP:
                caps.append((beyond, (X - end.point) @ end.out, end.cap_profile))
            elif end.kind in (CORNER, TJUNCTION):
                keep &= (X - end.clip_point) @ end.clip_keep <= 0
            else:
                keep &= ~beyond
        return {"lat": lat, "sg": np.where(ok, sigma, 1.0), "keep": keep, "caps": caps, "tan": tan}

    def regions(self, e: int, fr: dict, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(add, sub, beyond_cap)`` of element ``e`` at heights ``h`` for points described by ``fr``.

        ``beyond_cap`` marks points claimed through an isolated end's cap (their facet belongs to the
        cap element).
        """
        sg = fr["sg"]
        add, sub = profile_regions(self.els.profiles[self.els.profile[e]], fr["lat"] / sg, h / sg)
        beyond_cap = np.zeros(len(h), dtype=bool)
        for beyond, ell, q in fr["caps"]:
            qa, qs = profile_regions(q, ell / sg, h / sg)
            add = np.where(beyond, add & qa, add)
            sub = np.where(beyond, sub & qs, sub)
            beyond_cap |= beyond
        keep = fr["keep"]
        return add & keep, sub & keep, beyond_cap & keep

    def element_regions(self, e: int, X: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(add, sub, beyond_cap)`` of element ``e`` at points ``X`` (N, 2), heights ``h`` (N,)."""
        return self.regions(e, self.frame(e, X), h)

    def near(self, X: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """``[(element, indices of the points of X inside its bounding box)]``."""
        out = []
        for i, e in enumerate(self.real):
            m = np.all((X >= self.lo[i]) & (X <= self.hi[i]), axis=1)
            if m.any():
                out.append((e, np.nonzero(m)[0]))
        return out

    def contains(self, X: np.ndarray, h: np.ndarray, near: list | None = None,
                 active: np.ndarray | None = None) -> np.ndarray:
        """Membership (N,) bool of points ``X`` (N, 2) at heights ``h`` (N,).

        ``near`` (from :meth:`near`) may be passed when the same points are queried repeatedly;
        ``active`` (N,) bool restricts the work to some points (the others are reported as not solid).
        """
        X = np.asarray(X, dtype=np.float64).reshape(-1, 2)
        h = np.asarray(h, dtype=np.float64).reshape(-1)
        any_add = np.zeros(len(X), dtype=bool)
        any_sub = np.zeros(len(X), dtype=bool)
        for entry in near if near is not None else self.near(X):
            e, idx = entry[0], entry[1]
            fr = entry[2] if len(entry) > 2 else self.frame(e, X[idx])
            if active is not None:
                m = active[idx]
                if not m.any():
                    continue
                idx = idx[m]
                fr = _subset(fr, m)
            a, s, _ = self.regions(e, fr, h[idx])
            any_add[idx] |= a
            any_sub[idx] |= s
        out = ((h < 0) | any_add) & ~any_sub
        return out if active is None else out & active

    def top(self, X: np.ndarray, steps: int = 48, bisect: int = 24) -> np.ndarray:
        """Height (N,) of the first solid point met coming down each vertical line from ``h_top``."""
        X = np.asarray(X, dtype=np.float64).reshape(-1, 2)
        out = np.zeros(len(X))
        close = np.zeros(len(X), dtype=bool)
        for _, idx in self.near(X):
            close[idx] = True
        idx = np.nonzero(close)[0]
        if len(idx) == 0 or self.els.n == 0:
            return out
        Xn = X[idx]
        near = [(e, ix, self.frame(e, Xn[ix])) for e, ix in self.near(Xn)]
        hi_h = self.h_top + 1e-9
        lo_h = self.h_min - 1e-9
        levels = np.linspace(hi_h, lo_h, steps + 1)
        found = np.full(len(idx), np.nan)
        above = np.full(len(idx), hi_h)
        for lv in levels[1:]:
            todo = np.isnan(found)
            if not todo.any():
                break
            inside = self.contains(Xn, np.full(len(Xn), lv), near, active=todo)
            found[todo & inside] = lv
            above[todo & ~inside] = lv
        found = np.where(np.isnan(found), lo_h, found)
        lo_b, hi_b = found.copy(), above.copy()
        for _ in range(bisect):
            mid = 0.5 * (lo_b + hi_b)
            inside = self.contains(Xn, mid, near)
            lo_b = np.where(inside, mid, lo_b)
            hi_b = np.where(inside, hi_b, mid)
        out[idx] = np.where(np.abs(lo_b) < 1e-9, 0.0, lo_b)
        return out


def _subset(fr: dict, m: np.ndarray) -> dict:
    return {"lat": fr["lat"][m], "sg": fr["sg"][m], "keep": fr["keep"][m], "tan": fr["tan"][m],
            "caps": [(b[m], ell[m], q) for b, ell, q in fr["caps"]]}


def height_map(scene: Scene | Elements, width: int, height: int, supersample: int = 4) -> np.ndarray:
    """Rasterize the top surface of the solid: ``(height, width)`` float32 in texture units.

    Pixel ``(row y, col x)`` covers UV ``u ∈ [x/W, (x+1)/W)``, ``v ∈ [1-(y+1)/H, 1-y/H)`` (row 0 at the
    top, v up, as images are stored); each value is the mean of ``supersample²`` stratified samples.
    Non-height-field profiles give the first solid point from above.
    """
    els = scene if isinstance(scene, Elements) else flatten(scene)
    solid = Solid(els)
    k = max(1, int(supersample))
    offs = (np.arange(k) + 0.5) / k
    xs = (np.arange(width)[:, None] + offs[None, :]).reshape(-1) / width
    ys = (np.arange(height)[:, None] + offs[None, :]).reshape(-1) / height
    U, Y = np.meshgrid(xs, ys)
    X = np.stack([U.ravel(), 1.0 - Y.ravel()], axis=1)
    hm = np.zeros(len(X))
    chunk = 1 << 18
    for i in range(0, len(X), chunk):
        hm[i : i + chunk] = solid.top(X[i : i + chunk])
    return hm.reshape(height, k, width, k).mean(axis=(1, 3)).astype(np.float32)
