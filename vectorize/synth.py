"""Synthetic height maps with known truth, for the vectorizer's round-trip tests and benchmark.

A case is a paths.json document (a plain dict, UV with ``v`` up, heights in texture units) plus the truth
the vectorizer should recover: the path centrelines, junctions and ends in **pixel coordinates** (``x``
right, ``y`` down, the centre of pixel ``(col, row)`` at ``(col + 0.5, row + 0.5)`` -- the SVG viewBox
convention), widths and depths, and the number of line and quadratic segments.

:func:`rasterize` evaluates the surface of ``docs/geometry.md``'s solid for the cases built here
(height-field profiles, symmetric V/U/trapezoid shapes, isolated ends with caps, tapers), supersampled.
Its simplifications, none of which matter for the cases below: the distance to a path is measured to the
whole path (an outer corner is a round join, not a miter) and a T junction's ending groove is not clipped
at the through groove's centre line (for two grooves of one profile the cap and the through groove agree).
When ``path_detail.encode.solid.height_map`` exists with a fitting signature it is used instead (see
:func:`height_map`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from path_detail.encode.kernel import curves, perturb

# --- profiles (offsets and heights in pixels; converted to texture units by the case builder) -------


def v_profile(half_width: float, depth: float) -> list[tuple[float, float]]:
    return [(-half_width, 0.0), (0.0, -depth), (half_width, 0.0)]


def u_profile(half_width: float, depth: float) -> list[tuple[float, float]]:
    w = half_width
    return [(-w, 0.0), (-0.6 * w, -0.8 * depth), (-0.2 * w, -depth), (0.2 * w, -depth), (0.6 * w, -0.8 * depth),
            (w, 0.0)]


def ridge_profile(half_width: float, height: float) -> list[tuple[float, float]]:
    """A trapezoidal protrusion (positive heights)."""
    return [(-half_width, 0.0), (-0.4 * half_width, height), (0.4 * half_width, height), (half_width, 0.0)]


@dataclass
class Case:
    """A synthetic map's scene and truth (pixel coordinates, y down)."""

    name: str
    width: int
    height: int
    doc: dict[str, Any]
    junctions: list[tuple[float, float]] = field(default_factory=list)
    ends: list[tuple[float, float]] = field(default_factory=list)
    curved: bool = False
    #: extra height field (texture units) added under the features: a tilted or uneven base.
    base: np.ndarray | None = None

    @property
    def segments(self) -> tuple[int, int]:
        """(lines, quadratics) in the truth."""
        lines = sum(1 for p in self.doc["paths"] for s in p["segments"] if s["kind"] == "line")
        quads = sum(1 for p in self.doc["paths"] for s in p["segments"] if s["kind"] == "quad")
        return lines, quads

    def polylines(self, spacing: float = 0.25) -> list[np.ndarray]:
        """Truth centrelines sampled every ``spacing`` px: a list of ``(n, 2) float`` (x, y) arrays."""
        return [sample_path_px(p, self.width, self.height, spacing)[0] for p in self.doc["paths"]]

    def half_widths(self) -> list[float]:
        """Each path's profile half-extent in pixels."""
        out = []
        for p in self.doc["paths"]:
            xs = [x for x, _ in self.doc["profiles"][p["profile"]]["points"]]
            out.append(0.5 * (max(xs) - min(xs)) * p.get("width", 1.0) * self.width)
        return out

    def depths(self) -> list[float]:
        """Each path's largest |height| in texture units (signed: negative for grooves)."""
        out = []
        for p in self.doc["paths"]:
            hs = [h for _, h in self.doc["profiles"][p["profile"]]["points"]]
            m = min(hs) if abs(min(hs)) >= abs(max(hs)) else max(hs)
            out.append(m * p.get("depth", 1.0))
        return out

    def heights(self, supersample: int = 4, reference: bool = True) -> np.ndarray:
        """The map's heights (texture units): the solid's surface plus :attr:`base`."""
        h = height_map(self.doc, self.width, self.height, supersample, reference)
        if self.base is not None:
            h = h + self.base
        return h


# --- geometry ---------------------------------------------------------------------------------------


def _to_px(uv: Any, w: int, h: int) -> np.ndarray:
    return np.array([uv[0] * w, (1.0 - uv[1]) * h], dtype=float)


def _to_uv(p: Any, w: int, h: int) -> list[float]:
    return [float(p[0]) / w, 1.0 - float(p[1]) / h]


def sample_path_px(path: dict[str, Any], w: int, h: int, spacing: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Dense samples of a paths.json path in pixel coordinates: ``(points (n,2), arclength (n,), length)``."""
    cur = _to_px(path["start"], w, h)
    pts = [cur[None, :]]
    segs = list(path["segments"])
    if path.get("closed") and np.linalg.norm(_to_px(segs[-1]["to"], w, h) - _to_px(path["start"], w, h)) > 1e-9:
        segs.append({"kind": "line", "to": path["start"]})
    for s in segs:
        to = _to_px(s["to"], w, h)
        if s["kind"] == "line":
            n = max(1, int(math.ceil(np.linalg.norm(to - cur) / spacing)))
            pts.append(curves.line_point(np.stack([cur, cur, to]), np.linspace(0, 1, n + 1)[1:]))
        else:
            c = _to_px(s["ctrl"], w, h)
            approx = np.linalg.norm(c - cur) + np.linalg.norm(to - c)
            n = max(2, int(math.ceil(approx / spacing)))
            pts.append(curves.quad_point(np.stack([cur, c, to]), np.linspace(0, 1, n + 1)[1:]))
        cur = to
    p = np.concatenate(pts)
    ds = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    return p, s, float(s[-1])


def _profile_arrays(doc: dict[str, Any], path: dict[str, Any], w: int) -> tuple[np.ndarray, np.ndarray]:
    pts = np.array(doc["profiles"][path["profile"]]["points"], dtype=float)
    return pts[:, 0] * path.get("width", 1.0) * w, pts[:, 1] * path.get("depth", 1.0)


def _sigma(path: dict[str, Any], s: np.ndarray, length: float, w: int) -> np.ndarray:
    """Perturbation scale at arc lengths ``s`` (px) of a path of ``length`` px (``encode.kernel.perturb``,
    in UV: sine periods are in UV)."""
    pert = path.get("perturbation")
    if not pert:
        return np.ones_like(s)
    pert = {"start": 1.0, "end": 0.0, "phase": 0.0, **pert, "length": length / w}  # the paths.json defaults
    return perturb.scale(pert, s / w)


def _path_surface(doc: dict[str, Any], path: dict[str, Any], w: int, h: int, xy: np.ndarray) -> np.ndarray:
    """Height contribution of one path at points ``xy`` (n,2) px: negative groove, positive addition, 0."""
    px, ph = _profile_arrays(doc, path, w)
    pts, s, length = sample_path_px(path, w, h, 0.05)
    tang = np.gradient(pts, axis=0)
    tang /= np.maximum(np.linalg.norm(tang, axis=1, keepdims=True), 1e-12)
    sig_all = _sigma(path, s, length, w)
    reach = float(np.max(np.abs(px))) * float(max(1.0, sig_all.max())) + 1.0
    out = np.zeros(len(xy))
    lo, hi = pts.min(0) - reach, pts.max(0) + reach
    sel = np.nonzero(np.all((xy >= lo) & (xy <= hi), axis=1))[0]
    if len(sel) == 0:
        return out
    dist, idx = cKDTree(pts).query(xy[sel], distance_upper_bound=reach)
    ok = np.isfinite(dist)
    sel, idx = sel[ok], idx[ok]
    rel = xy[sel] - pts[idx]
    t = tang[idx]
    along = np.einsum("ij,ij->i", rel, t)
    lateral_vec = rel - along[:, None] * t
    # left normal in y-down pixel coordinates is the right normal in v-up UV: the sign does not matter for the
    # symmetric profiles built here, but keep it right: UV left normal (-t_v, t_u) maps to px (t_y, -t_x)
    n_px = np.stack([t[:, 1], -t[:, 0]], axis=1)
    interior = (idx > 0) & (idx < len(pts) - 1)
    d = np.where(interior, np.sign(np.einsum("ij,ij->i", rel, n_px)) * np.linalg.norm(rel, axis=1),
                 np.einsum("ij,ij->i", lateral_vec, n_px))
    over = np.zeros(len(sel))
    caps = path.get("caps", "both")
    closed = path.get("closed", False)
    if not closed:
        at_start = idx == 0
        at_end = idx == len(pts) - 1
        over = np.where(at_start, -along, over)
        over = np.where(at_end, along, over)
        capped = np.where(at_start, caps in ("both", "start"), np.where(at_end, caps in ("both", "end"), True))
    else:
        capped = np.ones(len(sel), bool)
    sg = np.maximum(sig_all[idx], 1e-12)
    val = np.interp(d / sg, px, ph, left=0.0, right=0.0) * sg
    # the end profile Q: the half from the centre outwards (docs/geometry.md), evaluated at the overshoot
    xc = 0.5 * (px.min() + px.max())
    qval = np.interp(xc + over / sg, px, ph, left=0.0, right=0.0) * sg
    beyond = over > 0
    # intersection with the cap: subtractions {h > g} meet at the larger g, additions {0 < h < a} at the
    # smaller a (the profiles built here are all groove or all addition)
    cap_val = np.maximum(val, qval) if ph.min() < 0 else np.minimum(val, qval)
    val = np.where(beyond, np.where(capped, cap_val, 0.0), val)
    out[sel] = val
    return out


def rasterize(doc: dict[str, Any], width: int, height: int, supersample: int = 4) -> np.ndarray:
    """Surface height ``(height, width) float64`` (texture units) of a scene, averaged over
    ``supersample``² samples per pixel. Pixel ``(col, row)`` covers ``[col, col+1] x [row, row+1]`` px.
    Each path is evaluated only over the pixels within its reach."""
    ss = max(1, int(supersample))
    off = (np.arange(ss) + 0.5) / ss
    grooves = np.zeros((ss * ss, height, width), np.float32)
    adds = np.zeros((ss * ss, height, width), np.float32)
    for p in doc["paths"]:
        pts, s, length = sample_path_px(p, width, height, 1.0)
        px, _ = _profile_arrays(doc, p, width)
        reach = float(np.max(np.abs(px))) * float(max(1.0, _sigma(p, s, length, width).max())) + 2.0
        x0, y0 = (int(max(0, np.floor(v))) for v in pts.min(0) - reach)
        x1 = int(min(width, np.ceil(pts[:, 0].max() + reach)))
        y1 = int(min(height, np.ceil(pts[:, 1].max() + reach)))
        if x1 <= x0 or y1 <= y0:
            continue
        ys, xs = np.meshgrid(np.arange(y0, y1), np.arange(x0, x1), indexing="ij")
        k = 0
        for oy in off:
            for ox in off:
                xy = np.stack([xs.ravel() + ox, ys.ravel() + oy], axis=1)
                v = _path_surface(doc, p, width, height, xy).reshape(y1 - y0, x1 - x0)
                g = grooves[k, y0:y1, x0:x1]
                np.minimum(g, v, out=g)
                a = adds[k, y0:y1, x0:x1]
                np.maximum(a, v, out=a)
                k += 1
    return np.where(grooves < 0, grooves, adds).mean(axis=0).astype(np.float64)


def height_map(doc: dict[str, Any], width: int, height: int, supersample: int = 4,
               reference: bool = True) -> np.ndarray:
    """The scene's surface heights: ``path_detail.encode.solid.height_map`` (the CPU reference of
    ``docs/geometry.md``) when it is available and ``reference``, else :func:`rasterize`."""
    if not reference:
        return rasterize(doc, width, height, supersample)
    try:
        from path_detail.encode import solid  # type: ignore[attr-defined]
        from path_detail.encode.paths import parse_scene

        fn = solid.height_map
    except (ImportError, AttributeError):
        return rasterize(doc, width, height, supersample)
    try:
        return np.asarray(fn(parse_scene(doc).scene, width, height, supersample), dtype=float)
    except TypeError:
        return rasterize(doc, width, height, supersample)


def to_image(h: np.ndarray, scale: float, mid_level: float = 0.5, bits: int | None = None) -> np.ndarray:
    """Heights (texture units) -> image values ``mid_level + h/scale``, clipped to [0,1]; quantized to
    ``bits`` when given."""
    v = np.clip(mid_level + h / scale, 0.0, 1.0)
    if bits:
        q = (1 << bits) - 1
        v = np.round(v * q) / q
    return v.astype(np.float32)


# --- case builders -----------------------------------------------------------------------------------


class _Builder:
    def __init__(self, w: int, h: int) -> None:
        self.w, self.h = w, h
        self.doc: dict[str, Any] = {"format": "path-detail/paths", "version": 1, "profiles": {}, "paths": []}

    def profile(self, name: str, pts_px: list[tuple[float, float]]) -> str:
        """Register a profile given in pixels (offsets) and texture units (heights)."""
        self.doc["profiles"][name] = {"points": [[x / self.w, hh] for x, hh in pts_px]}
        return name

    def path(self, start: tuple[float, float], segs: list[tuple], profile: str, **kw: Any) -> None:
        out = []
        for s in segs:
            if len(s) == 1:
                out.append({"kind": "line", "to": _to_uv(s[0], self.w, self.h)})
            else:
                out.append({"kind": "quad", "ctrl": _to_uv(s[0], self.w, self.h), "to": _to_uv(s[1], self.w, self.h)})
        self.doc["paths"].append({"start": _to_uv(start, self.w, self.h), "segments": out, "profile": profile, **kw})


def _depth(px: float, w: int) -> float:
    return px / w


def straight(w: int = 160) -> Case:
    """Parallel and oblique straight grooves at sub-pixel positions, V and U profiles, isolated ends."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(3.0, _depth(2.5, w)))
    u = b.profile("u", u_profile(4.0, _depth(2.0, w)))
    b.path((20.3, 30.7), [((140.6, 30.7),)], v)
    b.path((20.8, 60.2), [((139.1, 75.45),)], u)
    b.path((30.15, 95.35), [((128.7, 140.9),)], v)
    b.path((145.4, 85.6), [((145.4, 140.2),)], v)
    ends = [(20.3, 30.7), (140.6, 30.7), (20.8, 60.2), (139.1, 75.45), (30.15, 95.35), (128.7, 140.9),
            (145.4, 85.6), (145.4, 140.2)]
    return Case("straight", w, w, b.doc, ends=ends)


def arcs(w: int = 192) -> Case:
    """A quadratic arc and an S-curve of two quadratics (smooth joint), U and V profiles."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(3.5, _depth(2.5, w)))
    b.path((25.3, 70.2), [((95.7, -10.0), (166.4, 70.6))], v)
    b.path((20.5, 150.5), [((55.0, 100.0), (95.5, 130.3)), ((136.0, 160.6), (171.2, 110.4))], v)
    ends = [(25.3, 70.2), (166.4, 70.6), (20.5, 150.5), (171.2, 110.4)]
    return Case("arcs", w, w, b.doc, ends=ends, curved=True)


def bricks(w: int = 192) -> Case:
    """Running-bond brick joints: horizontal through lines with vertical joints ending on them (T)."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(3.0, _depth(2.5, w)))
    rows = [30.4, 78.6, 126.2, 170.7]
    x0, x1 = 14.5, 177.3
    junctions: list[tuple[float, float]] = []
    ends: list[tuple[float, float]] = []
    for y in rows:
        b.path((x0, y), [((x1, y),)], v)
        ends += [(x0, y), (x1, y)]
    for k, (ya, yb) in enumerate(zip(rows, rows[1:], strict=False)):
        xs = [55.3, 130.6] if k % 2 == 0 else [92.8, 160.1]
        for x in xs:
            b.path((x, ya), [((x, yb),)], v)
            junctions += [(x, ya), (x, yb)]
    return Case("bricks", w, w, b.doc, junctions=junctions, ends=ends)


def grid(w: int = 160) -> Case:
    """A crossing grid: X junctions."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(3.0, _depth(2.5, w)))
    xs = [40.3, 80.6, 120.2]
    lo, hi = 15.5, 145.2
    junctions = []
    ends = []
    for x in xs:
        b.path((x, lo), [((x, hi),)], v)
        ends += [(x, lo), (x, hi)]
    for y in xs:
        b.path((lo, y + 0.3), [((hi, y + 0.3),)], v)
        ends += [(lo, y + 0.3), (hi, y + 0.3)]
    for x in xs:
        for y in xs:
            junctions.append((x, y + 0.3))
    return Case("grid", w, w, b.doc, junctions=junctions, ends=ends)


def cracks(w: int = 192) -> Case:
    """Cracks that taper linearly to nothing (a taper perturbation from 1 to 0)."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(4.0, _depth(3.0, w)))
    b.path((20.4, 40.3), [((170.2, 55.7),)], v, perturbation={"kind": "taper", "start": 1.0, "end": 0.0})
    b.path((30.6, 120.2), [((100.0, 180.0), (175.5, 140.5))], v,
           perturbation={"kind": "taper", "start": 1.0, "end": 0.0})
    ends = [(20.4, 40.3), (170.2, 55.7), (30.6, 120.2), (175.5, 140.5)]
    return Case("cracks", w, w, b.doc, ends=ends, curved=True)


def letters(w: int = 192) -> Case:
    """Engraved letter-like strokes: an 'L' (corner), an 'S' of quadratics, a 'T' (T junction)."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(2.5, _depth(2.0, w)))
    b.path((25.4, 30.3), [((25.4, 160.6),), ((75.2, 160.6),)], v)
    b.path((140.5, 40.5), [((90.0, 30.0), (100.0, 75.0)), ((110.0, 120.0), (150.0, 110.5))], v)
    b.path((95.3, 140.2), [((175.6, 140.2),)], v)
    b.path((135.45, 140.2), [((135.45, 180.4),)], v)
    ends = [(25.4, 30.3), (75.2, 160.6), (140.5, 40.5), (150.0, 110.5), (95.3, 140.2), (175.6, 140.2),
            (135.45, 180.4)]
    return Case("letters", w, w, b.doc, junctions=[(135.45, 140.2)], ends=ends, curved=True)


def ridges(w: int = 160) -> Case:
    """Protruding ridges (trapezoid profile, positive heights), straight and curved."""
    b = _Builder(w, w)
    r = b.profile("ridge", ridge_profile(3.5, _depth(2.0, w)))
    b.path((20.3, 40.6), [((140.4, 40.6),)], r)
    b.path((25.2, 130.4), [((80.0, 60.0), (135.6, 130.1))], r)
    ends = [(20.3, 40.6), (140.4, 40.6), (25.2, 130.4), (135.6, 130.1)]
    return Case("ridges", w, w, b.doc, ends=ends, curved=True)


# --- hard junctions (issue 16): ends and junctions closer together than a groove's width -----------------


def cross_end(w: int = 160) -> Case:
    """Curve ends beside an X crossing, within a groove's width of both arms: one curve's cap tip stops at
    an arm's edge, its side a fraction of a pixel from the other arm's edge; another points at the crossing
    and stops a pixel short of the arms. Their masks merge with the crossing's; neither curve meets it: the
    truth has the X and two isolated ends."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(3.0, _depth(2.5, w)))
    cx, cy = 80.6, 80.3
    b.path((15.5, cy), [((145.2, cy),)], v)
    b.path((cx, 15.5), [((cx, 145.2),)], v)
    b.path((20.4, 140.6), [((40.0, 95.0), (74.4, 86.8))], v)
    b.path((140.3, 25.5), [((110.0, 30.0), (87.4, 73.6))], v)
    ends = [(15.5, cy), (145.2, cy), (cx, 15.5), (cx, 145.2), (20.4, 140.6), (74.4, 86.8), (140.3, 25.5),
            (87.4, 73.6)]
    return Case("cross_end", w, w, b.doc, junctions=[(cx, cy)], ends=ends, curved=True)


def cross_t(w: int = 160) -> Case:
    """A T whose stem starts inside an X crossing (five branches at one point), the stem a curve that
    starts a pixel off the crossing point."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(3.0, _depth(2.5, w)))
    b.path((15.5, 40.2), [((145.3, 120.7),)], v)
    b.path((15.5, 120.4), [((145.3, 40.9),)], v)
    cx, cy = _cross((15.5, 40.2), (145.3, 120.7), (15.5, 120.4), (145.3, 40.9))
    b.path((cx + 0.7, cy + 0.9), [((84.0, 120.0), (110.3, 148.6))], v)
    ends = [(15.5, 40.2), (145.3, 120.7), (15.5, 120.4), (145.3, 40.9), (110.3, 148.6)]
    return Case("cross_t", w, w, b.doc, junctions=[(cx, cy)], ends=ends, curved=True)


def near_ends(w: int = 160) -> Case:
    """Ends that almost meet: two collinear grooves whose caps stop half a pixel apart, two perpendicular
    ones (an open corner) with a pixel between the caps, and a groove ending a pixel short of another's
    side. Six ends' worth of near misses, no junction."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(3.0, _depth(2.5, w)))
    b.path((15.4, 30.3), [((76.8, 30.3),)], v)
    b.path((83.3, 30.3), [((145.1, 30.3),)], v)  # cap tips 0.5 px apart (end to end 6.5 px)
    b.path((20.2, 60.5), [((70.6, 60.5),)], v)
    b.path((75.6, 65.5), [((75.6, 120.4),)], v)  # the caps a pixel apart (ends 7.1 px apart)
    b.path((100.5, 60.2), [((100.5, 145.3),)], v)
    b.path((144.6, 100.7), [((107.5, 100.7),)], v)  # cap tip 1 px from the vertical groove's edge
    ends = [(15.4, 30.3), (76.8, 30.3), (83.3, 30.3), (145.1, 30.3), (20.2, 60.5), (70.6, 60.5), (75.6, 65.5),
            (75.6, 120.4), (100.5, 60.2), (100.5, 145.3), (144.6, 100.7), (107.5, 100.7)]
    return Case("near_ends", w, w, b.doc, ends=ends)


def three_way(w: int = 192) -> Case:
    """Three grooves meeting at one point, twice: a Y (three ends at one point, no straight pair) and a
    star (three straight grooves crossing at one point: six branches)."""
    b = _Builder(w, w)
    v = b.profile("v", v_profile(3.0, _depth(2.5, w)))
    y0 = (60.3, 62.6)
    ends = []
    for ang, length in ((90.0, 45.0), (205.0, 48.0), (330.0, 45.0)):
        a = math.radians(ang)
        e = (y0[0] + length * math.cos(a), y0[1] - length * math.sin(a))
        b.path(y0, [(e,)], v)
        ends.append(e)
    s0 = (132.7, 134.4)
    for ang in (10.0, 70.0, 130.0):
        a = math.radians(ang)
        d = (45.0 * math.cos(a), -45.0 * math.sin(a))
        p, q = (s0[0] - d[0], s0[1] - d[1]), (s0[0] + d[0], s0[1] + d[1])
        b.path(p, [(q,)], v)
        ends += [p, q]
    return Case("three_way", w, w, b.doc, junctions=[y0, s0], ends=ends)


def _cross(a0: tuple[float, float], a1: tuple[float, float], b0: tuple[float, float],
           b1: tuple[float, float]) -> tuple[float, float]:
    """Where the lines through ``a0 a1`` and ``b0 b1`` cross."""
    p, r = np.asarray(a0, float), np.subtract(a1, a0)
    q, s = np.asarray(b0, float), np.subtract(b1, b0)

    def cross(u: np.ndarray, v: np.ndarray) -> float:
        return float(u[0] * v[1] - u[1] * v[0])

    x = p + cross(q - p, s) / cross(r, s) * r
    return float(x[0]), float(x[1])


def with_base(case: Case, kind: str = "tilt", amount: float = 1.0, ramp: float = 12.0) -> Case:
    """The same case on a tilted (``tilt``), uneven (``uneven``) or two-level (``levels``) base;
    ``amount`` scales the height difference relative to the deepest feature (1: about two to four
    feature depths across the map)."""
    d = max(abs(x) for x in case.depths())
    yy, xx = np.mgrid[0 : case.height, 0 : case.width] + 0.5
    if kind == "tilt":
        base = (0.6 * xx / case.width + 0.4 * yy / case.height - 0.5) * 4 * d * amount
    elif kind == "levels":  # two base levels: a terrace, its edge a ramp of ``ramp`` px along a diagonal
        t = np.clip((xx + 0.35 * yy - 0.62 * case.width) / ramp + 0.5, 0.0, 1.0)
        base = (t - 0.5) * 2.0 * d * amount
    else:
        base = (np.sin(2 * np.pi * xx / case.width * 1.1) * np.cos(2 * np.pi * yy / case.height * 0.8)) * d * amount
    return Case(case.name + "-" + kind, case.width, case.height, case.doc, case.junctions, case.ends, case.curved,
                base=base)


def dense_engraving(w: int = 2048, seed: int = 0) -> Case:
    """A dense engraving for the benchmark: many curved and straight strokes of a few widths."""
    rng = np.random.default_rng(seed)
    b = _Builder(w, w)
    profs = [b.profile(f"v{k}", v_profile(hw, _depth(hw * 0.8, w))) for k, hw in enumerate((2.0, 3.0, 4.5))]
    n = max(8, (w // 64) ** 2)
    cell = w / math.sqrt(n)
    k = 0
    for gy in range(int(math.sqrt(n))):
        for gx in range(int(math.sqrt(n))):
            c = np.array([(gx + 0.5) * cell, (gy + 0.5) * cell])
            a = rng.uniform(0, np.pi)
            dvec = np.array([math.cos(a), math.sin(a)]) * cell * 0.38
            p0, p2 = c - dvec, c + dvec
            bend = np.array([-dvec[1], dvec[0]]) * rng.uniform(-0.8, 0.8)
            seg = [((c + bend).tolist(), p2.tolist())] if k % 3 else [(p2.tolist(),)]
            b.path(tuple(p0), seg, profs[k % 3])
            k += 1
    return Case("dense", w, w, b.doc)


CASES = {f.__name__: f for f in (straight, arcs, bricks, grid, cracks, letters, ridges, cross_end, cross_t, near_ends,
                                 three_way)}
