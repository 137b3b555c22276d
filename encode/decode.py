"""Read the encoded textures back into Python objects (for tests and tools; the shader reads the same).

>>> enc = read_encoded("bricks.exr")            # doctest: +SKIP
>>> scene = decode(enc)
>>> scene.cells[(3, 4)][0].kind, scene.cells[(3, 4)][0].q2
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .exr import Encoded
from .pack import EL_CAP, EL_QUAD, REF_LIMIT
from .priorities import unpack_relation
from .tolerances import EL_PERT_SHIFT, EL_Q1_SHIFT, EL_Q2_SHIFT, PERTURBATION_LIMIT, REL_MASK


@dataclass(frozen=True)
class DecodedElement:
    id: int
    quad: bool
    cap: bool
    points: tuple[tuple[float, float], ...]  # 2 (line) or 3 (quadratic) UV points
    q1: tuple[int, int, int]  # (side, kind, end) toward the previous list element
    q2: tuple[int, int, int]  # toward the next
    profile: tuple[tuple[float, float], ...]  # scaled (offset, height) points
    material: int  # 0 = base material
    perturbation: dict | None
    s0: float
    s1: float


@dataclass
class DecodedCell:
    offset: int
    count: int
    max_height: float
    flags: int
    elements: list[DecodedElement] = field(default_factory=list)


@dataclass
class Decoded:
    nu: int
    nv: int
    cells: dict[tuple[int, int], DecodedCell]
    materials: list[dict]
    h_top: float
    h_min: float
    max_hits: int
    element_count: int

    def elements(self) -> dict[int, DecodedElement]:
        """Every distinct element by id (a record may appear in many cells; the geometry is the same)."""
        out: dict[int, DecodedElement] = {}
        for c in self.cells.values():
            for e in c.elements:
                out.setdefault(e.id, e)
        return out


def _texel(flat: np.ndarray, k: int) -> np.ndarray:
    return flat[k].astype(np.float64)


def _profile(flat: np.ndarray, k: int) -> tuple[tuple[float, float], ...]:
    n = int(flat[k, 0])  # texel 0 the header, texel 1 the extent, then the points
    vals = flat[k + 2 : k + 2 + (2 * n + 3) // 4].reshape(-1)[: 2 * n].astype(np.float64)
    return tuple((float(vals[2 * i]), float(vals[2 * i + 1])) for i in range(n))


def _perturbation(flat: np.ndarray, k: int) -> dict:
    kind, a, b, c = (float(v) for v in flat[k])
    if kind == 1:
        return {"kind": "taper", "length": a, "start": b, "end": c}
    if kind == 2:
        return {"kind": "sine", "amplitude": a, "period": b, "phase": c}
    n = int(b)
    vals = flat[k + 1 : k + 1 + (n + 3) // 4].reshape(-1)[:n]
    return {"kind": "sampled", "length": a, "values": [float(v) for v in vals]}


def decode(enc: Encoded) -> Decoded:
    """Decode every cell list; ``cells`` holds only non-empty cells, keyed ``(i, j)`` (u, v)."""
    flat = enc.data.reshape(-1, 4)
    version, prof0, mat0, pert0 = (int(v) for v in flat[0])
    h_top, h_min, max_hits, n_el = (float(v) for v in flat[1])
    nv, nu = enc.grid.shape[:2]
    mats = []
    for k in range(mat0, pert0, 2):
        d, s = flat[k], flat[k + 1]
        mats.append({"diffuse": tuple(float(x) for x in d[:3]), "specular": tuple(float(x) for x in s[:3]),
                     "shininess": float(d[3])})
    cache: dict[int, DecodedElement] = {}
    cells: dict[tuple[int, int], DecodedCell] = {}
    for j, i in zip(*np.nonzero(enc.grid[..., 1] > 0), strict=True):
        off, count, hmax, flags = enc.grid[j, i]
        cell = DecodedCell(int(off), int(count), float(hmax), int(flags))
        k = int(off)
        for _ in range(int(count)):
            el, k = _element(flat, k, prof0, mat0, pert0, cache)
            cell.elements.append(el)
        cells[(int(i), int(j))] = cell
    return Decoded(nu=nu, nv=nv, cells=cells, materials=mats, h_top=h_top, h_min=h_min,
                   max_hits=int(max_hits), element_count=int(n_el))


def _element(flat, k, prof0, mat0, pert0, cache) -> tuple[DecodedElement, int]:
    attr = _texel(flat, k)
    flags = int(attr[0])
    quad = bool(flags & EL_QUAD)
    n_tex = 3 if quad else 2
    key = k
    if key in cache:
        return cache[key], k + n_tex
    refs = int(attr[1])
    prof_ref, mat_ref = refs % REF_LIMIT, refs // REF_LIMIT
    pert = (flags >> EL_PERT_SHIFT) & PERTURBATION_LIMIT
    g = _texel(flat, k + 1)
    if quad:
        g2 = _texel(flat, k + 2)
        pts = ((g[0], g[1]), (g[2], g[3]), (g2[0], g2[1]))
        s1 = float(g2[2])
    else:
        pts = ((g[0], g[1]), (g[0] + g[2], g[1] + g[3]))
        s1 = float(attr[2]) if flags & EL_CAP else float(attr[2] + np.hypot(g[2], g[3]))
    el = DecodedElement(
        id=int(attr[3]), quad=quad, cap=bool(flags & EL_CAP),
        points=tuple((float(a), float(b)) for a, b in pts),
        q1=unpack_relation((flags >> EL_Q1_SHIFT) & REL_MASK), q2=unpack_relation((flags >> EL_Q2_SHIFT) & REL_MASK),
        profile=_profile(flat, prof0 + prof_ref), material=mat_ref // 2,
        perturbation=_perturbation(flat, pert0 + pert - 1) if pert else None,
        s0=float(attr[2]), s1=s1,
    )
    cache[key] = el
    return el, k + n_tex
