"""Bake the exact solid of ``docs/geometry.md`` into height, normal and material maps for other engines.

The height of a texel is the **box filter** of the solid's top surface (:meth:`.solid.Solid.top`, the
first solid point met coming down each vertical line) over the texel: the mean of ``k × k`` stratified
samples at ``((i + ½)/k, (j + ½)/k)`` of the texel, as :func:`.solid.height_map` takes them, computed in
tiles so that memory stays bounded by a tile at any output size. The material of a texel is the
majority of its samples' materials (ties to the lower index); the normal map is the gradient of the baked
heights (central differences, one-sided at the borders), so an engine's parallax and its lighting see the
same surface.

Conventions (as everywhere in the project): texture space ``X = (u, v)``, ``v`` up, one tile ``[0,1]²``;
an output of ``W × H`` texels stores texel ``(row y, col x)`` over ``u ∈ [x/W, (x+1)/W)``,
``v ∈ [1-(y+1)/H, 1-y/H)`` (row 0 at the top, as images are stored). Heights are in texture units
relative to the base surface (negative below). Images store ``value = mid_level + h / scale`` (the
Blender/Substance convention the vectorizer reads: ``h = (value - mid_level) * scale``). Normals are
tangent space, ``+X = +u``, ``+Y = +v`` (OpenGL, green up), ``+Z`` out of the surface, with heights and
``u, v`` in the same unit. Material indices are those of :class:`.elements.Elements`: 0 the scene's base
material, ``k`` the ``k``-th entry of the document's ``materials``.

>>> baked = bake(scene, 1024, 1024, supersample=4)            # doctest: +SKIP
>>> baked.height.shape, baked.material.dtype                  # ((1024, 1024), dtype('uint16'))
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .elements import Elements, flatten
from .errors import InputError
from .kernel import curves, images
from .paths import Scene
from .solid import Solid
from .tolerances import BASE_EPS

#: samples per texel along each axis (k² per texel) unless asked otherwise.
DEFAULT_SUPERSAMPLE = 4
#: texels per side of a tile: k² · TILE² samples are evaluated at once (≈ 262k at k = 4).
TILE = 128
#: bisection steps of :meth:`Solid.top` after its march: the march's step (the height range / 48) halved
#: this often puts the top within 8e-8 of the height range, far below a 16-bit level and below the
#: material test's offset :data:`FLIP_REL`.
BISECT = 18
#: the material of a sample is found by looking at ``top ± FLIP_REL · (h_top - h_min)``.
FLIP_REL = 1e-6
#: image formats by suffix.
HEIGHT_SUFFIXES = (".png", ".exr")
NORMAL_SUFFIXES = (".png", ".exr")
MATERIAL_SUFFIXES = (".png",)


@dataclass
class Baked:
    """A baked scene: ``height`` ``(H, W) float32`` texture units; ``material`` ``(H, W) uint16`` indices
    (None when not asked); the figures the maps were made with."""

    height: np.ndarray
    material: np.ndarray | None
    supersample: int
    h_min: float
    h_top: float
    material_ids: list[str]
    tiles: int
    tiles_empty: int


class TightSolid(Solid):
    """:class:`Solid` with a tighter :meth:`near` and its frames remembered, for many points at once.

    A point is near an element when it lies within the element's reach (the margin :class:`Solid` pads
    its bounding box with) of the convex hull of the element's curve — for a quadratic, of the hulls of
    its four quarters — not merely in the padded box. Membership is unchanged: :class:`Solid` claims a
    point for an element only within that reach of the curve (profile offsets and caps within its
    extent, miters within the corner's allowance), so the points left out would only add ``False``.
    :meth:`frame` depends on the points alone, so within a tile of sample points (:meth:`on_tile`) each
    element's frame at a point is computed once, for the base test, :meth:`top` and the material alike.
    """

    def __init__(self, els: Elements) -> None:
        super().__init__(els)
        self._reach = [float(els.p[e][:, 0].min() - self.lo[i][0]) for i, e in enumerate(self.real)]
        self._frames: dict[int, tuple[np.ndarray, dict]] = {}
        self._lattice: tuple[int, int, int, int, int, int] | None = None

    def near(self, X: np.ndarray) -> list[tuple[int, np.ndarray]]:
        out = []
        if len(X) == 0:
            return out
        xlo, xhi = X.min(0), X.max(0)
        hit = np.all((self.lo <= xhi) & (self.hi >= xlo), axis=1) if len(self.real) else []
        for i in np.nonzero(hit)[0]:
            e = self.real[i]
            lo, hi = self.lo[i], self.hi[i]
            idx = np.nonzero((X[:, 0] >= lo[0]) & (X[:, 0] <= hi[0]) & (X[:, 1] >= lo[1]) & (X[:, 1] <= hi[1]))[0]
            if len(idx):
                idx = idx[_within(self.els.p[e], bool(self.els.quad[e]), X[idx], self._reach[i])]
            if len(idx):
                out.append((e, idx))
        return out

    def frame(self, e: int, X: np.ndarray) -> dict:
        flat = self._on_lattice(X)
        if flat is None:
            return super().frame(e, X)
        known = self._frames.get(e)
        if known is not None and len(known[0]):
            keys, fr = known
            pos = np.minimum(np.searchsorted(keys, flat), len(keys) - 1)
            if np.array_equal(keys[pos], flat):
                return _take(fr, pos)
        fr = super().frame(e, X)
        if known is None or len(flat) > len(known[0]):
            order = np.argsort(flat)
            self._frames[e] = (flat[order], _take(fr, order))
        return fr

    def on_tile(self, i0: int, j0: int, ni: int, nj: int, ni_all: int, nj_all: int) -> None:
        """Samples ``(i0 + a, j0 + b)``, ``a < ni``, ``b < nj``, of the lattice ``u = (i + ½)/ni_all``,
        ``v = 1 - (j + ½)/nj_all`` come next: frames are remembered by lattice index until the next tile."""
        self._frames.clear()
        self._lattice = (i0, j0, ni, nj, ni_all, nj_all)

    def _on_lattice(self, X: np.ndarray) -> np.ndarray | None:
        """Lattice indices (N,) of points ``X`` of the current tile, None when any is off it."""
        if self._lattice is None or len(X) == 0:
            return None
        i0, j0, ni, nj, ni_all, nj_all = self._lattice
        i = np.rint(X[:, 0] * ni_all - 0.5) - i0
        j = np.rint((1.0 - X[:, 1]) * nj_all - 0.5) - j0
        ok = (i >= 0) & (i < ni) & (j >= 0) & (j < nj)
        if not ok.all() or np.abs((i + i0 + 0.5) / ni_all - X[:, 0]).max() > 1e-12:
            return None
        return (j * ni + i).astype(np.int64)


def _take(fr: dict, idx: np.ndarray) -> dict:
    """The frame ``fr`` of :meth:`Solid.frame` at the points ``idx`` of its points."""
    out = {}
    for key, value in fr.items():
        if key == "caps":
            out[key] = [(beyond[idx], ell[idx], *rest) for beyond, ell, *rest in value]
        elif isinstance(value, np.ndarray):
            out[key] = value[idx]
        else:
            out[key] = value
    return out


def _within(p: np.ndarray, quad: bool, X: np.ndarray, r: float) -> np.ndarray:
    """Points of ``X`` (N, 2) within ``r`` of the convex hull of line or quadratic ``p`` (3, 2) — of each
    of its quarters' hulls (control triangles) for a quadratic."""
    if not quad:
        return curves.segment_distance(X, p[0], p[2]) <= r
    out = np.zeros(len(X), dtype=bool)
    for half in curves.quad_split(p, 0.5):
        for q in curves.quad_split(half, 0.5):
            edges = [(q[0], q[1]), (q[1], q[2]), (q[2], q[0])]
            near = np.min([curves.segment_distance(X, a, b) for a, b in edges], axis=0) <= r
            c = [(b[0] - a[0]) * (X[:, 1] - a[1]) - (b[1] - a[1]) * (X[:, 0] - a[0]) for a, b in edges]
            inside = ((c[0] >= 0) & (c[1] >= 0) & (c[2] >= 0)) | ((c[0] <= 0) & (c[1] <= 0) & (c[2] <= 0))
            out |= near | inside
    return out


def texel_samples(x0: int, y0: int, tw: int, th: int, width: int, height: int, k: int) -> np.ndarray:
    """UV points ``(th·k·tw·k, 2)`` of the ``k × k`` samples of texels ``[x0, x0+tw) × [y0, y0+th)``,
    ordered so that ``values.reshape(th, k, tw, k)`` puts texel ``(y0 + r, x0 + c)``'s samples at
    ``[r, :, c, :]``."""
    offs = (np.arange(k) + 0.5) / k
    us = ((x0 + np.arange(tw))[:, None] + offs[None, :]).reshape(-1) / width
    vs = 1.0 - ((y0 + np.arange(th))[:, None] + offs[None, :]).reshape(-1) / height
    U, V = np.meshgrid(us, vs)
    return np.stack([U.ravel(), V.ravel()], axis=1)


def surface(solid: Solid, X: np.ndarray, materials: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Top height ``(N,)`` (texture units) and material index ``(N,) int64`` of the solid at points ``X``.

    Heights are :meth:`Solid.top`'s, but a column with no addition's bounding box over it that is solid
    just below the base (``-BASE_EPS``, the height :meth:`Solid.top` rounds to 0) has its top at the base,
    and is not marched. The material is that of the element whose membership flips across the top (an
    addition ending above it, a subtraction beginning), the later one in the scene's order where facets
    coincide, as ``docs/geometry.md`` assigns facets; the base material (0) where none flips.
    """
    X = np.asarray(X, dtype=np.float64).reshape(-1, 2)
    n = len(X)
    h = np.zeros(n)
    mat = np.zeros(n, dtype=np.int64)
    els = solid.els
    if els.n == 0 or n == 0:
        return h, mat
    under_add = np.zeros(n, dtype=bool)
    for i, e in enumerate(solid.real):
        if els.max_h[e] > 0:
            under_add |= np.all((X >= solid.lo[i]) & (X <= solid.hi[i]), axis=1)
    at_base = ~under_add & solid.contains(X, np.full(n, -BASE_EPS))
    rest = np.nonzero(~at_base)[0]
    if len(rest) == 0:
        return h, mat
    h[rest] = solid.top(X[rest], bisect=BISECT)
    if materials:
        mat[rest] = _material(solid, X[rest], h[rest])
    return h, mat


def _material(solid: Solid, X: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Material index (N,) of the facet under the top points ``(X, h)``: see :func:`surface`."""
    els = solid.els
    delta = FLIP_REL * max(solid.h_top - solid.h_min, 1e-6)
    mat = np.zeros(len(X), dtype=np.int64)
    for e, idx in solid.near(X):  # in element order: a later element's flip overrides
        fr = solid.frame(e, X[idx])
        add_hi, sub_hi, _ = solid.regions(e, fr, h[idx] + delta)
        add_lo, sub_lo, _ = solid.regions(e, fr, h[idx] - delta)
        flip = (add_lo & ~add_hi) | (sub_hi & ~sub_lo)
        mat[idx[flip]] = els.material[e]
    return mat


def _majority(m: np.ndarray) -> np.ndarray:
    """Per texel the most frequent index of ``m`` ``(th, tw, s)``, ties to the lower index."""
    values = np.unique(m)
    if len(values) == 1:
        return np.full(m.shape[:2], values[0], dtype=np.uint16)
    counts = np.stack([(m == v).sum(axis=2) for v in values], axis=0)
    return values[np.argmax(counts, axis=0)].astype(np.uint16)


def bake(scene: Scene | Elements, width: int, height: int, supersample: int = DEFAULT_SUPERSAMPLE,
         materials: bool = True, tile: int = TILE, on_tile: Callable[[int, int], None] | None = None) -> Baked:
    """Rasterize the solid's top surface into a ``(height, width)`` map, box filtered over ``supersample²``
    samples per texel, and the material map when ``materials``.

    ``on_tile(done, total)`` is called after each tile (for progress). Tiles that no element's bounding
    box reaches are the base plane (height 0, material 0) without evaluation.
    """
    if width < 1 or height < 1:
        raise InputError(f"size: expected at least 1x1 texels (got {width}x{height})")
    k = int(supersample)
    if k < 1:
        raise InputError(f"supersample: expected at least 1 (got {supersample})")
    els = scene if isinstance(scene, Elements) else flatten(scene)
    solid = TightSolid(els)
    hm = np.zeros((height, width), dtype=np.float32)
    mm = np.zeros((height, width), dtype=np.uint16) if materials else None
    tiles = [(x0, y0) for y0 in range(0, height, tile) for x0 in range(0, width, tile)]
    empty = 0
    for i, (x0, y0) in enumerate(tiles):
        tw, th = min(tile, width - x0), min(tile, height - y0)
        # the tile's UV rectangle against every element's bounding box
        lo = np.array([x0 / width, 1.0 - (y0 + th) / height])
        hi = np.array([(x0 + tw) / width, 1.0 - y0 / height])
        if not (len(solid.real) and np.any(np.all((solid.lo <= hi) & (solid.hi >= lo), axis=1))):
            empty += 1
        else:
            X = texel_samples(x0, y0, tw, th, width, height, k)
            solid.on_tile(x0 * k, y0 * k, tw * k, th * k, width * k, height * k)
            h, m = surface(solid, X, materials)
            hm[y0 : y0 + th, x0 : x0 + tw] = h.reshape(th, k, tw, k).mean(axis=(1, 3))
            if mm is not None:
                mm[y0 : y0 + th, x0 : x0 + tw] = _majority(
                    m.reshape(th, k, tw, k).transpose(0, 2, 1, 3).reshape(th, tw, k * k))
        if on_tile is not None:
            on_tile(i + 1, len(tiles))
    return Baked(hm, mm, k, solid.h_min, solid.h_top, list(els.material_ids), len(tiles), empty)


def normal_map(height: np.ndarray, band: int = 256) -> np.ndarray:
    """Unit tangent-space normals ``(H, W, 3) float32`` of a height map ``(H, W)`` (texture units, row 0 at
    ``v = 1``): ``normalize(-∂h/∂u, -∂h/∂v, 1)`` by central differences (one-sided at the borders),
    ``band`` rows at a time so that the temporaries stay small beside the result."""
    out = np.empty((*np.shape(height), 3), dtype=np.float32)
    for r0, r1, n in _normal_bands(height, band):
        out[r0:r1] = n
    return out


def _normal_bands(height: np.ndarray, band: int):
    """``(r0, r1, normals of rows r0..r1 (r1 - r0, W, 3) float32)`` over the map, ``band`` rows each."""
    hm = np.asarray(height, dtype=np.float32)
    rows, cols = hm.shape
    for r0 in range(0, rows, band):
        r1 = min(rows, r0 + band)
        a, b = max(0, r0 - 1), min(rows, r1 + 1)  # a row of context each side: central differences inside
        part = hm[a:b]
        dh_du = np.gradient(part, 1.0 / cols, axis=1) if cols > 1 else np.zeros_like(part)
        dh_dv = -np.gradient(part, 1.0 / rows, axis=0) if b - a > 1 else np.zeros_like(part)  # rows go down in v
        n = np.stack([-dh_du, -dh_dv, np.ones_like(part)], axis=2)[r0 - a : r0 - a + (r1 - r0)]
        n /= np.linalg.norm(n, axis=2, keepdims=True)
        yield r0, r1, n


# --- the height encoding ------------------------------------------------------------------------------


def fitting_scale(h_min: float, h_top: float, mid_level: float, scale: float) -> float:
    """``scale`` if heights in ``[h_min, h_top]`` stored as ``mid_level + h / scale`` stay within [0, 1],
    else the smallest scale (rounded up to 2 significant digits) for which they do."""
    need = 0.0
    if h_top > 0:
        need = max(need, h_top / max(1.0 - mid_level, 1e-12))
    if h_min < 0:
        need = max(need, -h_min / max(mid_level, 1e-12))
    if need <= scale * (1 + 1e-12):
        return scale
    digits = 10.0 ** (math.floor(math.log10(need)) - 1)
    return math.ceil(need / digits * (1 - 1e-12)) * digits


def check_fits(h_min: float, h_top: float, mid_level: float, scale: float) -> None:
    """Raise :class:`InputError` unless the heights fit an integer image with this mid-level and scale."""
    lo, hi = mid_level + h_min / scale, mid_level + h_top / scale
    if lo < -1e-9 or hi > 1 + 1e-9:
        raise InputError(
            f"heights {h_min:g} .. {h_top:g} stored as {mid_level:g} + h / {scale:g} span {lo:.3g} .. {hi:.3g}, "
            f"outside the PNG's [0, 1]: use --scale {fitting_scale(h_min, h_top, mid_level, scale):g} or more "
            "(or an .exr output)")


def height_values(height: np.ndarray, mid_level: float, scale: float) -> np.ndarray:
    """Stored values ``mid_level + h / scale`` ``(H, W) float32``."""
    return (np.float64(mid_level) + np.asarray(height, dtype=np.float64) / scale).astype(np.float32)


# --- files ----------------------------------------------------------------------------------------------


def write_height(path: str | Path, height: np.ndarray, mid_level: float, scale: float,
                 attributes: dict[str, str] | None = None, suffix: str | None = None) -> None:
    """The height map: 16-bit PNG (values clipped to [0, 1]) or float EXR, by ``suffix`` (default: the
    path's), one channel ``Y``, with ``pathdetail:mid_level``, ``pathdetail:scale`` and
    ``pathdetail:units`` in its metadata (strings: PNG text chunks keep no numbers)."""
    values = height_values(height, mid_level, scale)
    attrs = {"pathdetail:mid_level": repr(float(mid_level)), "pathdetail:scale": repr(float(scale)),
             "pathdetail:units": "texture units (1 = the tile)",
             "ImageDescription": f"height h = (value - {mid_level:g}) * {scale:g} texture units",
             **(attributes or {})}
    _write(path, values[:, :, None], attrs, suffix, ("Y",))


def write_normal(path: str | Path, height: np.ndarray, attributes: dict[str, str] | None = None,
                 suffix: str | None = None, band: int = 256) -> None:
    """The normals of the height map ``height`` (:func:`normal_map`) as 16-bit PNG ``rgb = (n + 1) / 2`` or
    float EXR ``rgb = n`` (tangent space, OpenGL +Y), computed and quantized ``band`` rows at a time."""
    sfx = (suffix or Path(path).suffix).lower()
    exr = sfx == ".exr"
    pix = np.empty((*np.shape(height), 3), dtype=np.float32 if exr else np.uint16)
    for r0, r1, n in _normal_bands(height, band):
        pix[r0:r1] = n if exr else np.round((n + 1.0) * (0.5 * 65535.0))
    attrs = {"pathdetail:normal": "tangent space, +X = +u, +Y = +v (OpenGL), +Z out"
             + ("" if exr else "; rgb = (n + 1) / 2"), **(attributes or {})}
    _write(path, pix, attrs, suffix, ("R", "G", "B"), bits=None if exr else 16)


def write_material(path: str | Path, material: np.ndarray, count: int, attributes: dict[str, str] | None = None,
                   suffix: str | None = None) -> None:
    """Material indices as a grey PNG: 8-bit when ``count`` (indices in use, base included) fits, else 16-bit.
    The value is the index itself (not normalized)."""
    bits = 8 if count <= 256 else 16
    attrs = {"pathdetail:material": f"index per texel ({bits}-bit): 0 base, k the k-th material",
             **(attributes or {})}
    _write(path, np.asarray(material)[:, :, None], attrs, suffix, ("Y",), bits=bits)


def _write(path: str | Path, pix: np.ndarray, attrs: dict[str, str], suffix: str | None,
           names: tuple[str, ...], bits: int | None = None) -> None:
    path = Path(path)
    sfx = (suffix or path.suffix).lower()
    h, w, c = pix.shape
    if bits is not None:  # integer data, written as is
        fmt = "uint8" if bits == 8 else "uint16"
        data = pix.astype(np.uint8 if bits == 8 else np.uint16, copy=False)
    elif sfx == ".exr":
        fmt, data = "float", pix.astype(np.float32, copy=False)
    else:
        fmt, data = "uint16", np.round(np.clip(pix, 0.0, 1.0) * 65535.0).astype(np.uint16)
    # data, not colour: "Raw" keeps OpenImageIO from tagging a PNG as sRGB (no sRGB/gAMA/cHRM chunks), so an
    # engine reads the values as they are
    images.write_pixels(path, data, fmt, names, {"oiio:ColorSpace": "Raw", **attrs}, sfx.lstrip("."))
    # OpenImageIO's PNG writer reports a failed write (a full disk) only in geterror(): read it back, in bands
    try:
        inp = images.open_image(path)
    except InputError:
        inp = None
    ok = inp is not None
    if inp is not None:
        try:
            spec = inp.spec()
            ok = (spec.width, spec.height, spec.nchannels) == (w, h, c)
            for y0 in range(0, h, 256) if ok else ():
                if inp.read_scanlines(0, 0, y0, min(h, y0 + 256), 0, 0, c, spec.format) is None:
                    ok = False
                    break
        finally:
            inp.close()
    if not ok:
        raise OSError(f"{path}: write failed (the file does not read back)")
