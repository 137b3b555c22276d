"""Pack elements, cell lists, profiles, materials and perturbations into the RGBA float32 grid and data
textures of ``docs/format.md`` (paper §4.2, Figure 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .elements import Elements
from .paths import Scene
from .priorities import CellLists

LAYOUT_VERSION = 1
REF_LIMIT = 4096

FLAG_ISOLATED, FLAG_MULTI, FLAG_SPECIAL, FLAG_CROSSING, FLAG_QUAD = 1, 2, 4, 8, 16
EL_QUAD, EL_CAP = 1, 2


@dataclass
class Packed:
    grid: np.ndarray  # (nv, nu, 4) float32, row j = v cell j
    data: np.ndarray  # (H, W, 4) float32, texel k at (k // W, k % W)
    meta: dict[str, int | float | str]
    stats: dict[str, int | float] = field(default_factory=dict)


def _profile_texels(pts: np.ndarray) -> list[list[float]]:
    xs, hs = pts[:, 0], pts[:, 1]
    flags = 0
    if xs.min() >= 0 or xs.max() <= 0:
        flags |= 1
    d = np.diff(xs)
    if not (np.all(d >= 0) or np.all(d <= 0)):
        flags |= 2
    if hs.max() > 0:
        flags |= 4
    if hs.min() < 0:
        flags |= 8
    out = [[float(len(pts)), float(flags), float(hs.min()), float(hs.max())]]
    flat = list(pts.reshape(-1))
    flat += [0.0] * ((-len(flat)) % 4)
    out += [flat[i : i + 4] for i in range(0, len(flat), 4)]
    return out


def _perturbation_texels(p: dict) -> list[list[float]]:
    if p["kind"] == "taper":
        return [[1.0, p["length"], p["start"], p["end"]]]
    if p["kind"] == "sine":
        return [[2.0, p["amplitude"], p["period"], p["phase"]]]
    vals = list(p["values"])
    head = [[3.0, p["length"], float(len(vals)), 0.0]]
    vals += [0.0] * ((-len(vals)) % 4)
    return head + [vals[i : i + 4] for i in range(0, len(vals), 4)]


def _crosses_in_cell(els: Elements, x: int, y: int, rect: tuple[float, float, float, float]) -> bool:
    from .grid import chords

    sel = np.array([x, y])
    a, b, _, owner = chords(els.p[sel], els.quad[sel])
    pa, pb = a[owner == 0], b[owner == 0]
    qa, qb = a[owner == 1], b[owner == 1]
    for i in range(len(pa)):
        r = pb[i] - pa[i]
        for j in range(len(qa)):
            s = qb[j] - qa[j]
            den = r[0] * s[1] - r[1] * s[0]
            if abs(den) < 1e-18:
                continue
            w = qa[j] - pa[i]
            t = (w[0] * s[1] - w[1] * s[0]) / den
            u = (w[0] * r[1] - w[1] * r[0]) / den
            if 1e-9 < t < 1 - 1e-9 and 1e-9 < u < 1 - 1e-9:  # touching at an end is a junction
                px, py = pa[i] + t * r
                if rect[0] <= px <= rect[2] and rect[1] <= py <= rect[3]:
                    return True
    return False


def pack(scene: Scene, els: Elements, lists: CellLists, nu: int, nv: int) -> Packed:
    """Lay out the textures. Raises ValueError if a section outgrows its 12-bit references."""
    # sections that records refer to
    prof_off: list[int] = []
    prof_tex: list[list[float]] = []
    for pts in els.profiles:
        prof_off.append(len(prof_tex))
        prof_tex += _profile_texels(pts)
    mats = [scene.base_material] + [scene.materials[m] for m in els.material_ids]
    mat_tex = []
    for m in mats:
        mat_tex += [[*m.diffuse, m.shininess], [*m.specular, 0.0]]
    pert_off: list[int] = []
    pert_tex: list[list[float]] = []
    for p in els.perturbations:
        pert_off.append(len(pert_tex))
        pert_tex += _perturbation_texels(p)
    if len(prof_tex) > REF_LIMIT or len(mat_tex) > REF_LIMIT or len(pert_tex) >= REF_LIMIT:
        raise ValueError(
            f"too many distinct profiles/materials/perturbations for the texture layout "
            f"({len(prof_tex)}, {len(mat_tex)}, {len(pert_tex)} texels; each section holds {REF_LIMIT})"
        )

    grid = np.zeros((nv, nu, 4), dtype=np.float32)
    texels: list[list[float]] = [[0.0] * 4, [0.0] * 4]  # header, filled below
    seen: dict[tuple, int] = {}
    shared = 0
    special_cells = 0
    crossing_cells = 0
    max_list = 0
    cu, cv = 1.0 / nu, 1.0 / nv
    for cell, lst in zip(lists.cells, lists.lists, strict=True):
        key = tuple(lst)
        off = seen.get(key)
        if off is None:
            off = len(texels)
            seen[key] = off
            for e, q1, q2 in lst:
                texels += _record(els, e, q1, q2, prof_off, pert_off)
        else:
            shared += 1
        j, i = divmod(int(cell), nu)
        flags = 0
        special = any(q1 or q2 for _, q1, q2 in lst) or bool(np.any(els.cap[[e for e, _, _ in lst]]))
        if len(lst) == 1 and not special:
            flags |= FLAG_ISOLATED
        if len(lst) > 1:
            flags |= FLAG_MULTI
        if special:
            flags |= FLAG_SPECIAL
            special_cells += 1
        if any(els.quad[e] for e, _, _ in lst):
            flags |= FLAG_QUAD
        if len(lst) > 1:
            rect = (i * cu, j * cv, (i + 1) * cu, (j + 1) * cv)
            real = [e for e, _, _ in lst if not els.cap[e]]
            hit = False
            for a_i, a in enumerate(real):
                for b in real[a_i + 1 :]:
                    if els.path[a] != els.path[b] and _crosses_in_cell(els, a, b, rect):
                        hit = True
                        break
                if hit:
                    break
            if hit:
                flags |= FLAG_CROSSING
                crossing_cells += 1
        max_list = max(max_list, len(lst))
        hmax = max(float(els.max_h[e]) for e, _, _ in lst)
        grid[j, i] = (off, len(lst), hmax, flags)

    profiles_start = len(texels)
    texels += prof_tex
    materials_start = len(texels)
    texels += mat_tex
    perturbations_start = len(texels)
    texels += pert_tex
    h_top = float(els.max_h.max()) if els.n else 0.0
    h_min = float(els.min_h.min()) if els.n else 0.0
    max_points = max((len(p) for p in els.profiles), default=0)
    max_hits = max_points + 1 if max_points else 0
    texels[0] = [float(LAYOUT_VERSION), float(profiles_start), float(materials_start), float(perturbations_start)]
    texels[1] = [h_top, h_min, float(max_hits), float(els.n)]
    total = len(texels)
    w = max(1, math.ceil(math.sqrt(total)))
    h = math.ceil(total / w)
    flat = np.zeros((w * h, 4), dtype=np.float64)
    flat[:total] = np.asarray(texels, dtype=np.float64)
    data = flat.astype(np.float32).reshape(h, w, 4)

    meta: dict[str, int | float | str] = {
        "format": "path-detail/textures",
        "version": LAYOUT_VERSION,
        "grid": f"{nu}x{nv}",
        "scale": 1.0 / nu,
        "h_top": h_top,
        "h_min": h_min,
        "has_quadratic": int(bool(els.quad.any())),
        "has_multi": int(max_list > 1),
        "has_special": int(special_cells > 0),
        "has_protrusion": int(h_top > 0),
        "has_perturbation": int(bool(els.perturbations)),
        "has_crossing": int(crossing_cells > 0),
        "has_non_height_field": int(any(int(_profile_texels(p)[0][1]) & 2 for p in els.profiles)),
        "max_list": max_list,
        "max_profile_points": max_points,
        "max_hits": max_hits,
        "elements": els.n,
    }
    stats = {
        "cells_nonempty": len(lists.cells),
        "special_cells": special_cells,
        "crossing_cells": crossing_cells,
        "shared_lists": shared,
        "unresolved_relations": lists.unresolved,
        "relations": len(els.relations),
        "data_texels_used": total,
    }
    return Packed(grid=grid, data=data, meta=meta, stats=stats)


def _record(els: Elements, e: int, q1: int, q2: int, prof_off: list[int], pert_off: list[int]) -> list[list[float]]:
    k = int(els.perturbation[e])
    flags = (EL_QUAD if els.quad[e] else 0) | (EL_CAP if els.cap[e] else 0) | (q1 << 2) | (q2 << 7)
    flags |= (pert_off[k] + 1 if k >= 0 else 0) << 12
    refs = prof_off[int(els.profile[e])] + REF_LIMIT * (2 * int(els.material[e]))
    attr = [float(flags), float(refs), float(els.s0[e]), float(e)]
    p = els.p[e]
    if els.quad[e]:
        return [attr, [*p[0], *p[1]], [p[2][0], p[2][1], float(els.s1[e]), 0.0]]
    return [attr, [p[0][0], p[0][1], p[2][0] - p[0][0], p[2][1] - p[0][1]]]
