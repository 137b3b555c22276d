"""Pack elements, cell lists, profiles, materials and perturbations into the RGBA float32 grid and data
textures of ``docs/format.md`` (paper §4.2, Figure 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .elements import Elements
from .paths import Scene
from .priorities import CellLists
from .tolerances import CELL_CROSSING as FLAG_CROSSING
from .tolerances import CELL_ISOLATED as FLAG_ISOLATED
from .tolerances import CELL_MULTI as FLAG_MULTI
from .tolerances import CELL_QUAD as FLAG_QUAD
from .tolerances import CELL_SPECIAL as FLAG_SPECIAL
from .tolerances import (
    CROSSING_MIN_SIN,
    EL_CAP,
    EL_PERT_SHIFT,
    EL_Q1_SHIFT,
    EL_Q2_SHIFT,
    EL_QUAD,
    MATERIAL_LIMIT,
    PERTURBATION_LIMIT,
    REF_LIMIT,
    REL_CAP,
    REL_CORNER,
    REL_KIND_SHIFT,
    REL_TJUNCTION,
    SIDE_BOTH,
)

LAYOUT_VERSION = 2  # 2: profile records gained their x extent (texel 1); 1 is no longer read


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
    out = [[float(len(pts)), float(flags), float(hs.min()), float(hs.max())],
           [float(xs.min()), float(xs.max()), 0.0, 0.0]]  # the extent: the shader's reach test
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


_PAIR_BATCH = 1 << 20  # pairs expanded at a time (bounds memory)


def _pairs_within(starts: np.ndarray, counts: np.ndarray, done: np.ndarray | None = None):
    """Yield ``(x, y, g)``: every pair ``x < y`` of positions ``starts[g] … starts[g] + counts[g] - 1`` of each
    group ``g`` (groups with fewer than two members give none), in batches, through ``np.triu_indices`` per
    distinct count. With ``done`` (a bool array over the groups, updated by the caller between batches),
    the remaining pairs of groups marked done are skipped."""
    for k in np.unique(counts[counts > 1]).tolist():
        groups = np.flatnonzero(counts == k)
        ii, jj = np.triu_indices(k, 1)
        step = len(ii) if done is None else min(len(ii), 8)
        s = 0
        while s < len(ii) and len(groups):
            if done is not None:
                groups = groups[~done[groups]]
            ci, cj = ii[s : s + step], jj[s : s + step]
            per = max(1, _PAIR_BATCH // len(ci))
            for b in range(0, len(groups), per):
                g = groups[b : b + per]
                base = starts[g][:, None]
                yield (base + ci).ravel(), (base + cj).ravel(), np.repeat(g, len(ci))
            s += step
            step *= 2


def _any_relation(lists: CellLists, kind: int, side: int | None = None) -> bool:
    """Whether some list entry's q1 or q2 is a relation of ``kind`` (and ``side``, if given): the shader's
    code for that kind runs only on such an entry (``element_span``), so without one it is compiled out."""
    q = np.concatenate([np.asarray(lists.q1, dtype=np.int64), np.asarray(lists.q2, dtype=np.int64)])
    hit = ((q >> REL_KIND_SHIFT) & 3) == kind
    if side is not None:
        hit &= (q & 3) == side
    return bool(hit.any())


def crossing_cells(els: Elements, lists: CellLists, nu: int, nv: int) -> np.ndarray:
    """(c,) bool: the cell holds two elements of different paths that cross inside it (not at an end).

    Every pair of listed elements (in list order) is tested chord against chord (``COVERAGE_CHORDS`` chords
    per quadratic). Only pairs that can meet inside the cell are expanded: both chords' bounding boxes must
    reach the cell and each other (with a slack far above the rounding error of the intersection, which is
    bounded because near-parallel chords, ``|sin| < CROSSING_MIN_SIN``, never count).
    """
    from .grid import chords

    nc = len(lists.cells)
    out = np.zeros(nc, dtype=bool)
    if nc == 0 or int(lists.counts.max()) < 2:
        return out
    a, b, _, owner = chords(els.p, els.quad)
    order = np.argsort(owner, kind="stable")
    a, b, owner = a[order], b[order], owner[order]
    first = np.searchsorted(owner, np.arange(els.n))
    nch = np.bincount(owner, minlength=els.n)
    clo, chi = np.minimum(a, b), np.maximum(a, b)
    # rounding bound of an intersection point (see CROSSING_MIN_SIN) is ~1e-5 of the coordinates' scale
    slack = 1e-4 * max(1.0, float(np.abs(a).max()), float(np.abs(b).max()))

    # candidate entries: real elements of multi-element cells; then the chords of each that reach the cell
    cell_of_entry = np.repeat(np.arange(nc), lists.counts)
    ent = np.flatnonzero((lists.counts[cell_of_entry] > 1) & ~els.cap[lists.elem])
    ci, cj = lists.cells % nu, lists.cells // nu
    rx0, rx1, ry0, ry1 = ci / nu, (ci + 1) / nu, cj / nv, (cj + 1) / nv
    e, c = lists.elem[ent], cell_of_entry[ent]
    # the element's box must reach the cell (its chords lie in it) ...
    has = nch > 0
    elo = np.zeros((els.n, 2))
    ehi = np.zeros((els.n, 2))
    elo[has] = np.minimum.reduceat(clo, first[has])
    ehi[has] = np.maximum.reduceat(chi, first[has])
    near = ((elo[e, 0] <= rx1[c] + slack) & (ehi[e, 0] >= rx0[c] - slack)
            & (elo[e, 1] <= ry1[c] + slack) & (ehi[e, 1] >= ry0[c] - slack))
    sel = np.flatnonzero(near)
    e_all, c_all = e, c
    e, c = e[sel], c[sel]
    # ... and then each of its chords
    rep = np.repeat(np.arange(len(sel)), nch[e])
    ch = first[e][rep] + (np.arange(len(rep)) - np.repeat(np.cumsum(nch[e]) - nch[e], nch[e]))
    cr = c[rep]
    reach = ((clo[ch, 0] <= rx1[cr] + slack) & (chi[ch, 0] >= rx0[cr] - slack)
             & (clo[ch, 1] <= ry1[cr] + slack) & (chi[ch, 1] >= ry0[cr] - slack))
    ch, rep = ch[reach], sel[rep[reach]]  # chords that reach their cell, grouped by entry (list order)
    kcnt = np.bincount(rep, minlength=len(ent))
    live = np.flatnonzero(kcnt > 0)  # entries with a chord in the cell, still in list order
    kstart = (np.cumsum(kcnt) - kcnt)[live]
    kcnt, le, lc = kcnt[live], e_all[live], c_all[live]
    if len(live) < 2:
        return out
    blo = np.minimum.reduceat(clo[ch], kstart)  # box of each entry's chords in its cell
    bhi = np.maximum.reduceat(chi[ch], kstart)
    per_cell = np.bincount(lc, minlength=nc)
    cell_start = np.cumsum(per_cell) - per_cell

    for x, y, _ in _pairs_within(cell_start, per_cell, out):  # a cell found crossing needs no more pairs
        ea, eb, cc = le[x], le[y], lc[x]
        # different paths, and the boxes of their chords in the cell meet inside the cell
        keep = ((els.path[ea] != els.path[eb])
                & (np.maximum(np.maximum(blo[x, 0], blo[y, 0]), rx0[cc])
                   <= np.minimum(np.minimum(bhi[x, 0], bhi[y, 0]), rx1[cc]) + 2 * slack)
                & (np.maximum(np.maximum(blo[x, 1], blo[y, 1]), ry0[cc])
                   <= np.minimum(np.minimum(bhi[x, 1], bhi[y, 1]), ry1[cc]) + 2 * slack))
        x, y, ea, eb, cc = x[keep], y[keep], ea[keep], eb[keep], cc[keep]
        if len(x) == 0:
            continue
        # chord pairs of the two entries' chords in the cell
        na_, nb_ = kcnt[x], kcnt[y]
        m = na_ * nb_
        pair = np.repeat(np.arange(len(x)), m)
        loc = np.arange(len(pair)) - np.repeat(np.cumsum(m) - m, m)
        ca = ch[kstart[x][pair] + loc // nb_[pair]]
        cb = ch[kstart[y][pair] + loc % nb_[pair]]
        cp = cc[pair]
        meet = ((np.maximum(np.maximum(clo[ca, 0], clo[cb, 0]), rx0[cp])
                 <= np.minimum(np.minimum(chi[ca, 0], chi[cb, 0]), rx1[cp]) + 2 * slack)
                & (np.maximum(np.maximum(clo[ca, 1], clo[cb, 1]), ry0[cp])
                   <= np.minimum(np.minimum(chi[ca, 1], chi[cb, 1]), ry1[cp]) + 2 * slack))
        ca, cb, cp, pa, pb = ca[meet], cb[meet], cp[meet], ea[pair[meet]], eb[pair[meet]]
        if len(ca) == 0:
            continue
        p, r = a[ca], b[ca] - a[ca]
        q, t = a[cb], b[cb] - a[cb]
        den = r[:, 0] * t[:, 1] - r[:, 1] * t[:, 0]
        w = q - p
        ok = np.abs(den) > 1e-18
        safe = np.where(ok, den, 1.0)
        tt = (w[:, 0] * t[:, 1] - w[:, 1] * t[:, 0]) / safe
        uu = (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]) / safe
        # chords of the same element meet at their shared ends, so "inside" is strict only at the element's ends
        ta = (ca - first[pa] + tt) / nch[pa]
        ub = (cb - first[pb] + uu) / nch[pb]
        on_chords = ok & (tt >= 0) & (tt <= 1) & (uu >= 0) & (uu <= 1)
        on_chords &= np.abs(den) > CROSSING_MIN_SIN * (np.hypot(r[:, 0], r[:, 1]) * np.hypot(t[:, 0], t[:, 1]))
        hit = on_chords & (ta > 1e-9) & (ta < 1 - 1e-9) & (ub > 1e-9) & (ub < 1 - 1e-9)
        xx = p + tt[:, None] * r
        ii, jj = ci[cp], cj[cp]
        inside = ((xx[:, 0] >= ii / nu) & (xx[:, 0] <= (ii + 1) / nu) & (xx[:, 1] >= jj / nv)
                  & (xx[:, 1] <= (jj + 1) / nv))
        out[cp[hit & inside]] = True
    return out


def _ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``concatenate([arange(s, s + c) for s, c in zip(starts, counts)])``."""
    counts = counts.astype(np.int64)
    total = int(counts.sum())
    return np.repeat(starts.astype(np.int64) - (np.cumsum(counts) - counts), counts) + np.arange(total, dtype=np.int64)


def _dedupe_lists_slow(lists: CellLists) -> tuple[np.ndarray, np.ndarray]:
    nc = len(lists.cells)
    packed_entries = np.stack([lists.elem, lists.q1, lists.q2], axis=1).astype(np.int64)
    seen: dict[bytes, int] = {}
    unique_of = np.empty(nc, dtype=np.int64)
    uniq_cells: list[int] = []
    for c in range(nc):
        s0 = int(lists.starts[c])
        kb = packed_entries[s0 : s0 + int(lists.counts[c])].tobytes()
        u = seen.get(kb)
        if u is None:
            u = len(uniq_cells)
            seen[kb] = u
            uniq_cells.append(c)
        unique_of[c] = u
    return unique_of, np.array(uniq_cells, dtype=np.int64)


def _dedupe_lists(lists: CellLists) -> tuple[np.ndarray, np.ndarray]:
    """Cells with identical lists (element, q1, q2 per position) share one run: ``(unique_of, uc)``, the run
    of each cell (numbered in order of first appearance) and the first cell of each run."""
    nc = len(lists.cells)
    if nc == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if int(lists.elem.max(initial=0)) >= 1 << 40:
        return _dedupe_lists_slow(lists)
    v = (lists.elem.astype(np.int64) << 10) | (lists.q1.astype(np.int64) << 5) | lists.q2.astype(np.int64)
    cell_of = np.repeat(np.arange(nc), lists.counts)
    pos = np.arange(len(v)) - lists.starts[cell_of]
    hv = v.astype(np.uint64)
    with np.errstate(over="ignore"):
        h = []
        for mult, add in ((0x9E3779B97F4A7C15, 0x632BE59BD9B4E019), (0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9)):
            x = (hv + np.uint64(add)) * np.uint64(mult)
            x ^= x >> np.uint64(29)
            x *= (pos.astype(np.uint64) + np.uint64(1)) * np.uint64(0xFF51AFD7ED558CCD) | np.uint64(1)
            h.append(np.add.reduceat(x, lists.starts) if len(x) else np.zeros(nc, dtype=np.uint64))
    with np.errstate(over="ignore"):
        keys = h[0] ^ (h[1] * np.uint64(0x94D049BB133111EB)) ^ (lists.counts.astype(np.uint64) << np.uint64(40))
    _, first, inv = np.unique(keys, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    unique_of = rank[inv]
    uc = np.sort(first).astype(np.int64)
    # verify (a hash collision would merge different lists): every cell equals its run's first cell
    rep = uc[unique_of]
    if not np.array_equal(v, v[lists.starts[rep][cell_of] + pos]):
        return _dedupe_lists_slow(lists)
    return unique_of, uc


def pack(scene: Scene, els: Elements, lists: CellLists, nu: int, nv: int) -> Packed:
    """Lay out the textures. Raises ValueError if a section outgrows its references."""
    prof_off: list[int] = []
    prof_tex: list[list[float]] = []
    prof_flags: list[int] = []
    for pts in els.profiles:
        prof_off.append(len(prof_tex))
        tex = _profile_texels(pts)
        prof_flags.append(int(tex[0][1]))
        prof_tex += tex
    mats = [scene.base_material] + [scene.materials[m] for m in els.material_ids]
    mat_tex = []
    for m in mats:
        mat_tex += [[*m.diffuse, m.shininess], [*m.specular, 0.0]]
    pert_off: list[int] = []
    pert_tex: list[list[float]] = []
    for p in els.perturbations:
        pert_off.append(len(pert_tex))
        pert_tex += _perturbation_texels(p)
    for what, used, limit in (("profile", len(prof_tex), REF_LIMIT), ("material", len(mat_tex), MATERIAL_LIMIT),
                              ("perturbation", len(pert_tex), PERTURBATION_LIMIT)):
        if used > limit:
            raise ValueError(f"too many distinct {what}s for the texture layout ({used} texels; the section "
                             f"holds {limit}, docs/format.md)")

    # deduplicate identical lists (element, q1, q2 per position)
    nc = len(lists.cells)
    unique_of, uc = _dedupe_lists(lists)
    ent = _ranges(lists.starts[uc], lists.counts[uc])
    E = lists.elem[ent]
    L = np.where(els.quad[E], 3, 2) if len(E) else np.zeros(0, dtype=np.int64)
    rec_off = 2 + np.concatenate([[0], np.cumsum(L)[:-1]]) if len(E) else np.zeros(0, dtype=np.int64)
    list_first = np.concatenate([[0], np.cumsum(lists.counts[uc])[:-1]]) if len(uc) else np.zeros(0, dtype=np.int64)
    list_off = rec_off[list_first] if len(E) else np.zeros(0, dtype=np.int64)
    n_list_tex = int(L.sum()) if len(E) else 0

    profiles_start = 2 + n_list_tex
    materials_start = profiles_start + len(prof_tex)
    perturbations_start = materials_start + len(mat_tex)
    total = perturbations_start + len(pert_tex)
    flat = np.zeros((total, 4), dtype=np.float64)
    h_top = float(els.max_h.max()) if els.n else 0.0
    h_min = float(els.min_h.min()) if els.n else 0.0
    max_points = max((len(p) for p in els.profiles), default=0)
    max_hits = max_points + 1 if max_points else 0
    flat[0] = (LAYOUT_VERSION, profiles_start, materials_start, perturbations_start)
    flat[1] = (h_top, h_min, max_hits, els.n)
    if len(E):
        po = np.array(prof_off, dtype=np.int64)
        pe = np.array([0] + [o + 1 for o in pert_off], dtype=np.int64)  # index k + 1: perturbation k
        pk = els.perturbation[E]
        flags = (np.where(els.quad[E], EL_QUAD, 0) | np.where(els.cap[E], EL_CAP, 0)
                 | (lists.q1[ent] << EL_Q1_SHIFT) | (lists.q2[ent] << EL_Q2_SHIFT) | (pe[pk + 1] << EL_PERT_SHIFT))
        refs = po[els.profile[E]] + REF_LIMIT * (2 * els.material[E])
        flat[rec_off] = np.stack([flags, refs, els.s0[E], E], axis=1)
        P = els.p[E]
        q = els.quad[E]
        g1 = np.where(q[:, None], np.concatenate([P[:, 0], P[:, 1]], axis=1),
                      np.concatenate([P[:, 0], P[:, 2] - P[:, 0]], axis=1))
        flat[rec_off + 1] = g1
        qi = np.nonzero(q)[0]
        flat[rec_off[qi] + 2] = np.stack([P[qi, 2, 0], P[qi, 2, 1], els.s1[E[qi]], np.zeros(len(qi))], axis=1)
    if prof_tex:
        flat[profiles_start:materials_start] = prof_tex
    flat[materials_start:perturbations_start] = mat_tex
    if pert_tex:
        flat[perturbations_start:] = pert_tex

    # per-cell grid texels
    grid = np.zeros((nv, nu, 4), dtype=np.float32)
    special_cells = crossing_n = max_list = 0
    if nc:
        cell_of_entry = np.repeat(np.arange(nc), lists.counts)
        el = lists.elem
        special = np.zeros(nc, dtype=bool)
        np.logical_or.at(special, cell_of_entry, (lists.q1 != 0) | (lists.q2 != 0) | els.cap[el])
        has_q = np.zeros(nc, dtype=bool)
        np.logical_or.at(has_q, cell_of_entry, els.quad[el])
        hmax = np.full(nc, -np.inf)
        np.maximum.at(hmax, cell_of_entry, els.max_h[el])
        cross = crossing_cells(els, lists, nu, nv)
        flags = (np.where((lists.counts == 1) & ~special, FLAG_ISOLATED, 0)
                 | np.where(lists.counts > 1, FLAG_MULTI, 0) | np.where(special, FLAG_SPECIAL, 0)
                 | np.where(cross, FLAG_CROSSING, 0) | np.where(has_q, FLAG_QUAD, 0))
        j, i = np.divmod(lists.cells, nu)
        grid[j, i] = np.stack([list_off[unique_of], lists.counts, hmax, flags], axis=1)
        special_cells = int(special.sum())
        crossing_n = int(cross.sum())
        max_list = int(lists.counts.max())

    w = max(1, math.ceil(math.sqrt(total)))
    h = math.ceil(total / w)
    data = np.zeros((w * h, 4), dtype=np.float32)
    data[:total] = flat
    data = data.reshape(h, w, 4)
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
        "has_curved_perturbation": int(any(p["kind"] == "sine" for p in els.perturbations)),
        "has_crossing": int(crossing_n > 0),
        "has_non_height_field": int(any(f & 2 for f in prof_flags)),
        # what a cell's relations call for (docs/format.md): each absent kind is compiled out of the shader
        "has_caps": int(_any_relation(lists, REL_CAP, SIDE_BOTH)),
        "has_corner": int(_any_relation(lists, REL_CORNER)),
        "has_intersected_end": int(_any_relation(lists, REL_TJUNCTION, SIDE_BOTH)),
        "max_list": max_list,
        "max_profile_points": max_points,
        "max_hits": max_hits,
        "elements": els.n,
    }
    stats = {
        "cells_nonempty": nc,
        "special_cells": special_cells,
        "crossing_cells": crossing_n,
        "shared_lists": nc - len(uc),
        "unresolved_relations": lists.unresolved,
        "relations": len(els.relations),
        "data_texels_used": total,
    }
    return Packed(grid=grid, data=data, meta=meta, stats=stats)
