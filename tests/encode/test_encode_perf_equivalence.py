"""The encoder's vectorized fast paths agree bit for bit with plain forms written independently of them.

The helpers (flattening, T-junction search, coverage bounds, the one-by-one list ordering) are held to the
scalar helpers kept in the modules or to a copy of the earlier one-by-one code kept here. Whole scenes are held
to a slow encoder written here from docs/format.md: every element tested against every cell of the grid for
coverage, every cell's list ordered and tagged on its own, its crossing found chord pair by chord pair, and
its grid texel (count, max height, flags) and shared run checked — no cell is compared with the fast path's
own output.
"""

from __future__ import annotations

import math
import random
from collections import defaultdict

import numpy as np
import pytest

from path_detail.encode import grid as grid_mod
from path_detail.encode import pack as pack_mod
from path_detail.encode import priorities as prio
from path_detail.encode.decode import decode
from path_detail.encode.elements import CAP, CORNER, TJUNCTION, Relation, _collinear_rows, _side_rows
from path_detail.encode.encoder import encode_scene
from path_detail.encode.grid import rect_segment_distance
from path_detail.encode.kernel.curves import lengths as _arc_lengths
from path_detail.encode.kernel.curves import nearest as _closest_rows
from path_detail.encode.kernel.curves import quad_tangent as _tangent_rows
from path_detail.encode.paths import parse_scene
from path_detail.encode.tolerances import COLLINEAR_EPS, COVERAGE_CHORDS, EL_QUAD, REF_LIMIT, ZERO_LENGTH

from helpers import scene_doc

# --- the curve helpers one element at a time, plain numpy (the kernel's vectorized forms are held to them) ---


def bezier(p: np.ndarray, t: np.ndarray | float) -> np.ndarray:
    t = np.asarray(t, dtype=np.float64)[..., None]
    return (1 - t) ** 2 * p[0] + 2 * (1 - t) * t * p[1] + t**2 * p[2]


def bezier_tangent(p: np.ndarray, t: float) -> np.ndarray:
    d = 2 * (1 - t) * (p[1] - p[0]) + 2 * t * (p[2] - p[1])
    n = float(np.hypot(*d))
    if n <= 1e-14:
        d = p[2] - p[0]
        n = float(np.hypot(*d))
    return d / n


def arc_length(p: np.ndarray, quad: bool) -> float:
    if not quad:
        return float(np.hypot(*(p[2] - p[0])))
    pts = bezier(p, np.linspace(0.0, 1.0, 65))
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))


def closest_on_element(p: np.ndarray, quad: bool, x: np.ndarray) -> tuple[float, float]:
    if not quad:
        d = p[2] - p[0]
        den = float(d @ d)
        t = 0.0 if den <= 0 else float(np.clip((x - p[0]) @ d / den, 0.0, 1.0))
        return t, float(np.hypot(*(p[0] + t * d - x)))
    ts = np.linspace(0.0, 1.0, 33)
    t = float(ts[int(np.argmin(np.hypot(*(bezier(p, ts) - x).T)))])
    for _ in range(8):  # Newton on (B(t) - x) . B'(t) = 0
        b = bezier(p, t)
        d1 = 2 * (1 - t) * (p[1] - p[0]) + 2 * t * (p[2] - p[1])
        d2 = 2 * (p[2] - 2 * p[1] + p[0])
        f = (b - x) @ d1
        fp = d1 @ d1 + (b - x) @ d2
        if abs(fp) < 1e-18:
            break
        t = float(np.clip(t - f / fp, 0.0, 1.0))
    return t, float(np.hypot(*(bezier(p, t) - x)))


def _side_of(els, b: int, x: np.ndarray) -> tuple[float, float, float]:
    t, dist = closest_on_element(els.p[b], bool(els.quad[b]), x)
    pb = els.p[b]
    tan = bezier_tangent(pb, t) if els.quad[b] else (pb[2] - pb[0]) / np.hypot(*(pb[2] - pb[0]))
    pt = bezier(pb, t) if els.quad[b] else pb[0] + t * (pb[2] - pb[0])
    r = x - pt
    return t, dist, float(tan[0] * r[1] - tan[1] * r[0])


def _collinear_inside(a: np.ndarray, c: np.ndarray, b: np.ndarray) -> bool:
    d = b - a
    L = float(np.hypot(*d))
    if L <= ZERO_LENGTH:
        return False
    off = abs(float(d[0] * (c - a)[1] - d[1] * (c - a)[0])) / L
    t = float((c - a) @ d) / (L * L)
    return off <= COLLINEAR_EPS and 0.0 <= t <= 1.0


def _rand_elements(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    p = rng.uniform(-0.2, 1.2, (n, 3, 2))
    quad = rng.random(n) < 0.6
    # degenerate quadratics: control point on an end, or on the chord
    k = rng.integers(0, 4, n)
    p[k == 1, 1] = p[k == 1, 0]
    p[k == 2, 1] = p[k == 2, 2]
    p[k == 3, 1] = 0.5 * (p[k == 3, 0] + p[k == 3, 2])
    lines = ~quad
    p[lines, 1] = 0.5 * (p[lines, 0] + p[lines, 2])
    return p, quad


def test_vectorized_curve_helpers_match_the_scalar_ones():
    rng = np.random.default_rng(7)
    p, quad = _rand_elements(rng, 400)
    x = rng.uniform(-0.3, 1.3, (400, 2))
    lengths = _arc_lengths(p, quad)
    t, dist = _closest_rows(p, quad, x)
    side = _side_rows(_ElsView(p, quad), np.arange(400), x)
    flat = _collinear_rows(p[:, 0], p[:, 1], p[:, 2])
    ts = rng.choice([0.0, 1.0, 0.3], 400)
    tan = _tangent_rows(p, ts)
    for i in range(400):
        assert lengths[i] == arc_length(p[i], bool(quad[i]))
        ti, di = closest_on_element(p[i], bool(quad[i]), x[i])
        assert (t[i], dist[i]) == (ti, di)
        assert np.array_equal(tan[i], bezier_tangent(p[i], float(ts[i])))
        assert side[i] == _side_of(_ElsView(p, quad), i, x[i])[2]
        assert flat[i] == _collinear_inside(p[i, 0], p[i, 1], p[i, 2])


class _ElsView:
    def __init__(self, p: np.ndarray, quad: np.ndarray) -> None:
        self.p, self.quad = p, quad


def test_cover_bounds_agree_with_the_exact_distance():
    rng = np.random.default_rng(3)
    m = 20000
    a = rng.uniform(-0.1, 1.1, (m, 2))
    b = a + rng.normal(0, 0.02, (m, 2)) * (rng.random((m, 1)) < 0.9)  # some zero-length (disks)
    cu = cv = 1 / 64
    x0 = np.floor(a[:, 0] / cu + rng.integers(-3, 4, m)) * cu
    y0 = np.floor(a[:, 1] / cv + rng.integers(-3, 4, m)) * cv
    r = rng.uniform(0.0, 0.04, m)
    rep = np.arange(m)
    dxy = b - a
    piece = (a[:, 0].copy(), a[:, 1].copy(), dxy[:, 0].copy(), dxy[:, 1].copy(), (dxy * dxy).sum(1))
    got = grid_mod._within(x0, y0, cu, cv, rep, piece, a, b, r)
    want = rect_segment_distance(x0, y0, x0 + cu, y0 + cv, a, b) <= r
    assert np.array_equal(got, want)


# --- list ordering: the one-by-one ordering as it was written first -----------------------------------


def _order_one_reference(members, by_pair):
    edges = []
    for i, x in enumerate(members):
        for y in members[i + 1 :]:
            for r in by_pair.get((min(x, y), max(x, y)), ()):
                edges.append((x, y, r))
    parent = {x: x for x in members}

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    nbrs = {x: [] for x in members}
    lost = 0
    cycle_edge = None
    seen_pairs, extra = {}, {}
    for x, y, r in edges:
        key = (min(x, y), max(x, y))
        if key in seen_pairs:
            extra[key] = r
            continue
        if len(nbrs[x]) >= 2 or len(nbrs[y]) >= 2:
            lost += 1
            continue
        if find(x) == find(y):
            if cycle_edge is None:
                cycle_edge = (x, y, r)
            else:
                lost += 1
            continue
        parent[find(x)] = find(y)
        nbrs[x].append((y, r))
        nbrs[y].append((x, r))
        seen_pairs[key] = r
    order, done = [], set()
    for x in sorted(members):
        if x in done:
            continue
        comp, stack = {x}, [x]
        while stack:
            for y, _ in nbrs[stack.pop()]:
                if y not in comp:
                    comp.add(y)
                    stack.append(y)
        node = min(c for c in comp if len(nbrs[c]) <= 1)
        while node is not None:
            order.append(node)
            done.add(node)
            nxt = [y for y, _ in nbrs[node] if y not in done]
            node = nxt[0] if nxt else None
    rel_between = defaultdict(list)
    for key, r in seen_pairs.items():
        rel_between[key].append(r)
    for key, r in extra.items():
        rel_between[key].append(r)
    if cycle_edge is not None:
        x, y, r = cycle_edge
        if {order[0], order[-1]} == {x, y} and len(order) == len(members):
            rel_between[(min(x, y), max(x, y))].append(r)
        else:
            lost += 1

    def wraps():
        a, b = order[0], order[-1]
        return bool(rel_between.get((min(a, b), max(a, b))))

    n = len(order)
    out = []
    for i, x in enumerate(order):
        p, q = order[i - 1], order[(i + 1) % n]
        q1 = q2 = 0
        if n == 2:
            rels = rel_between.get((min(x, p), max(x, p)), [])
            if i == 0:
                q2 = _tag(rels[0], x) if rels else 0
                q1 = _tag(rels[1], x) if len(rels) > 1 else 0
            else:
                q1 = _tag(rels[0], x) if rels else 0
                q2 = _tag(rels[1], x) if len(rels) > 1 else 0
        elif n > 2:
            rp = rel_between.get((min(x, p), max(x, p)), [])
            rq = rel_between.get((min(x, q), max(x, q)), [])
            q1 = _tag(rp[0], x) if rp and (i > 0 or wraps()) else 0
            q2 = _tag(rq[0], x) if rq and (i < n - 1 or wraps()) else 0
        out.append((x, q1, q2))
    return out, lost


def _rand_relations(rng: random.Random, n: int, count: int) -> list[Relation]:
    rels = []
    for _ in range(count):
        a = rng.randrange(n)
        b = max(0, min(n - 1, a + rng.choice([1, 1, 2, -1]))) if rng.random() < 0.3 else rng.randrange(n)
        if a == b:
            continue
        rels.append(Relation(rng.choice([CORNER, CORNER, TJUNCTION, CAP]), a, rng.randint(0, 1), rng.randint(0, 3),
                             b, rng.randint(0, 1), rng.randint(0, 3), (0.0, 0.0), 1.0))
    return rels


def test_order_one_matches_the_reference():
    rng = random.Random(5)
    for _ in range(3000):
        members = rng.sample(range(30), rng.randint(2, 9))
        rels = _rand_relations(rng, 30, rng.randint(0, 12))
        rels = [r for r in rels if r.a in members or rng.random() < 0.2]
        by_pair = defaultdict(list)
        for r in rels:
            by_pair[(min(r.a, r.b), max(r.a, r.b))].append(r)
        assert prio._order_one(list(members), by_pair) == _order_one_reference(list(members), by_pair)


class _RelsOnly:
    def __init__(self, n: int, relations: list[Relation]) -> None:
        self.n, self.relations = n, relations


# --- the slow encoder: every cell on its own, from the contract of docs/format.md -------------------------------
#
# Nothing below calls the encoder's coverage, ordering or packing: the element model (``flatten``'s output) is
# the input, and every cell of the grid is decided one by one.


def _tag(rel: Relation, x: int) -> int:
    """Relation ``rel`` as seen from element ``x``, packed ``side | kind << 2 | end << 4`` (docs/format.md)."""
    side, end = (rel.a_side, rel.a_end) if x == rel.a else (rel.b_side, rel.b_end)
    return side | rel.kind << 2 | end << 4


def _lists_reference(cell_of, elem_of, els) -> tuple[dict[int, list[tuple[int, int, int]]], int]:
    """``({cell: [(element, q1, q2), ...]}, relations lost)``, every cell's list built on its own.

    A list follows the path order with each cap beside the element it closes (a cap of an element's start just
    before it, a cap of its end just after it). A cell that holds both elements of a relation this order does not
    make neighbours of — an intersected end, a closed path's closing corner, a pair related twice — is ordered by
    the one-by-one reference; in every other cell each element is tagged toward the related list neighbours, and
    nothing across the list's ends.
    """
    key = {x: 3 * x for x in range(els.n)}
    for r in els.relations:
        if r.kind == CAP:
            key[r.b] = 3 * r.a + (1 if r.a_end == 1 else -1)
    by_pair: dict[tuple[int, int], list[Relation]] = defaultdict(list)
    for r in els.relations:
        by_pair[(min(r.a, r.b), max(r.a, r.b))].append(r)
    apart = [pair for pair, rels in by_pair.items()
             if len(rels) > 1 or rels[0].kind == TJUNCTION or not 1 <= abs(key[pair[0]] - key[pair[1]]) <= 3]

    def toward(x: int, y: int) -> int:
        rels = by_pair.get((min(x, y), max(x, y)))
        return _tag(rels[0], x) if rels else 0

    members: dict[int, set[int]] = defaultdict(set)
    for c, e in zip(cell_of.tolist(), elem_of.tolist(), strict=True):
        members[c].add(e)
    out, lost = {}, 0
    for c in sorted(members):
        lst = sorted(members[c], key=lambda x: (key[x], x))
        inside = members[c]
        if any(x in inside and y in inside for x, y in apart):
            out[c], k = _order_one_reference(lst, by_pair)
            lost += k
            continue
        out[c] = [(x, toward(x, lst[i - 1]) if i > 0 else 0, toward(x, lst[i + 1]) if i < len(lst) - 1 else 0)
                  for i, x in enumerate(lst)]
    return out, lost


def test_order_cells_matches_the_reference_on_every_cell():
    rng = random.Random(3)
    complex_seen = 0
    for _ in range(400):
        n = rng.randint(2, 40)
        els = _RelsOnly(n, _rand_relations(rng, n, rng.randint(0, 25)))
        ncell = rng.randint(1, 6)
        pairs = sorted({(rng.randrange(ncell), rng.randrange(n)) for _ in range(rng.randint(1, 60))})
        cell_of = np.array([c for c, _ in pairs], dtype=np.int64)
        elem_of = np.array([e for _, e in pairs], dtype=np.int64)
        lists = prio.order_cells(cell_of, elem_of, els)
        want, lost = _lists_reference(cell_of, elem_of, els)
        assert lists.cells.tolist() == sorted(want)
        assert lists.lists() == [want[c] for c in lists.cells.tolist()]
        assert lists.unresolved == lost
        complex_seen += lost > 0
    assert complex_seen > 20  # the one-by-one ordering, and relations it must drop, are exercised


def _chords_reference(p: np.ndarray, quad: bool, max_err: float) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """``[(a, b, err)]``: the chords an element's footprint is measured from and the most the curve strays from
    each. A line is its own chord. A quadratic ``B`` is cut at even steps of its parameter into ``k`` chords,
    at least ``COVERAGE_CHORDS`` and as many more (up to 1024) as keep ``|B''| / (8 k²)``, the chord error,
    within ``max_err``."""
    if not quad:
        return [(p[0], p[2], 0.0)]
    bend = math.hypot(*(p[0] - 2 * p[1] + p[2])) * 2 / 8  # |B''| / 8, B'' = 2 (p0 - 2 p1 + p2)
    k = COVERAGE_CHORDS
    if not math.isinf(max_err):
        k = min(1024, max(COVERAGE_CHORDS, math.ceil(math.sqrt(bend / max_err))))
    t = (np.arange(k + 1) / k)[:, None]
    pts = (1 - t) ** 2 * p[0] + (2 * (1 - t) * t) * p[1] + t**2 * p[2]
    return [(pts[i], pts[i + 1], bend / k**2) for i in range(k)]


def _cell_distance(x0, y0, x1, y1, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each rectangle ``[x0, x1] × [y0, y1]`` to the segment ``a → b`` (a point where ``a == b``):
    0 where the segment enters the rectangle (Liang–Barsky clipping), else the least of its ends' distances to
    the rectangle and the rectangle's corners' distances to it."""
    d = b - a
    lo, hi = np.zeros(len(x0)), np.ones(len(x0))
    for r0, r1, s, ds in ((x0, x1, a[0], d[0]), (y0, y1, a[1], d[1])):
        if ds == 0:
            hi = np.where((s < r0) | (s > r1), -1.0, hi)
        else:
            t0, t1 = (r0 - s) / ds, (r1 - s) / ds
            lo, hi = np.maximum(lo, np.minimum(t0, t1)), np.minimum(hi, np.maximum(t0, t1))

    def to_rect(px: float, py: float) -> np.ndarray:
        return np.hypot(np.maximum(np.maximum(x0 - px, px - x1), 0.0), np.maximum(np.maximum(y0 - py, py - y1), 0.0))

    dist = np.minimum(to_rect(*a), to_rect(*b))
    length2 = float(d @ d)
    for cx, cy in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
        t = np.clip(((cx - a[0]) * d[0] + (cy - a[1]) * d[1]) / length2, 0.0, 1.0) if length2 > 0 else 0.0
        dist = np.minimum(dist, np.hypot(a[0] + t * d[0] - cx, a[1] + t * d[1] - cy))
    return np.where(lo <= hi, 0.0, dist)


def _cover_reference(els, nu: int, nv: int, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Every ``(cell, element)`` pair, every element against every cell: the cell lies within ``extent +
    chord error + margin`` of one of the element's chords (quadratics cut so a chord strays at most 5% of a
    cell), or within ``max(reach, extent) + margin`` of the joint of a relation of the element (docs/format.md,
    "Coverage")."""
    i, j = (g.ravel() for g in np.meshgrid(np.arange(nu), np.arange(nv)))
    x0, x1, y0, y1 = i / nu, (i + 1) / nu, j / nv, (j + 1) / nv
    joints: dict[int, list[Relation]] = defaultdict(list)
    for r in els.relations:
        joints[r.a].append(r)
        joints[r.b].append(r)
    cell_of, elem_of = [], []
    for e in range(els.n):
        near = np.zeros(len(i), dtype=bool)
        for a, b, err in _chords_reference(els.p[e], bool(els.quad[e]), 0.05 * min(1 / nu, 1 / nv)):
            near |= _cell_distance(x0, y0, x1, y1, a, b) <= els.extent[e] + err + margin
        for r in joints[e]:
            at = np.array(r.at, dtype=np.float64)
            near |= _cell_distance(x0, y0, x1, y1, at, at) <= max(r.reach, els.extent[e]) + margin + 1e-9
        cell_of += (j * nu + i)[near].tolist()
        elem_of += [e] * int(near.sum())
    return np.array(cell_of, dtype=np.int64), np.array(elem_of, dtype=np.int64)


def _crossing_reference(els, lists: dict[int, list[tuple[int, int, int]]], nu: int, nv: int) -> set[int]:
    """The cells where two listed elements of different paths (caps aside) cross: every chord pair of every
    listed pair (``COVERAGE_CHORDS`` chords per quadratic), meeting inside the cell and strictly inside both
    elements, near-parallel chords aside."""
    ch = {e: _chords_reference(els.p[e], bool(els.quad[e]), math.inf) for e in range(els.n) if not els.cap[e]}
    out = set()
    for c, lst in lists.items():
        ci, cj = c % nu, c // nu
        real = [e for e, _, _ in lst if not els.cap[e]]
        for k, ea in enumerate(real):
            for eb in real[k + 1 :]:
                if els.path[ea] == els.path[eb]:
                    continue
                for ia, (p, pa_end, _) in enumerate(ch[ea]):
                    for ib, (q, qb_end, _) in enumerate(ch[eb]):
                        r, s = pa_end - p, qb_end - q
                        den = r[0] * s[1] - r[1] * s[0]
                        if abs(den) <= 1e-18 or abs(den) <= pack_mod.CROSSING_MIN_SIN * math.hypot(*r) * math.hypot(*s):
                            continue
                        w = q - p
                        tt = (w[0] * s[1] - w[1] * s[0]) / den
                        uu = (w[0] * r[1] - w[1] * r[0]) / den
                        ta, ub = (ia + tt) / len(ch[ea]), (ib + uu) / len(ch[eb])
                        x = p + tt * r
                        if (0 <= tt <= 1 and 0 <= uu <= 1 and 1e-9 < ta < 1 - 1e-9 and 1e-9 < ub < 1 - 1e-9
                                and ci / nu <= x[0] <= (ci + 1) / nu and cj / nv <= x[1] <= (cj + 1) / nv):
                            out.add(c)
    return out


def _random_doc(seed: int, n: int) -> dict:
    """Lines and quadratics, open and closed, capped and open-ended, grooves, ridges and a groove with raised
    rims, some perturbed, some starting on an earlier path's line (an intersected end)."""
    rng = np.random.default_rng(seed)
    paths, lines = [], []
    for _ in range(n):
        pts = rng.uniform(0.05, 0.95, (int(rng.integers(2, 5)), 2))
        if lines and rng.random() < 0.35:
            a, b = lines[int(rng.integers(len(lines)))]
            pts[0] = a + rng.uniform(0.2, 0.8) * (b - a)
        segs = []
        for k in range(1, len(pts)):
            if rng.random() < 0.4:
                segs.append({"kind": "quad", "ctrl": (0.5 * (pts[k - 1] + pts[k]) + rng.normal(0, 0.1, 2)).tolist(),
                             "to": pts[k].tolist()})
            else:
                segs.append({"kind": "line", "to": pts[k].tolist()})
        if segs[0]["kind"] == "line":
            lines.append((pts[0], pts[1]))
        path = {"start": pts[0].tolist(), "segments": segs, "profile": str(rng.choice(["v", "v", "ridge", "rim"])),
                "width": float(rng.uniform(0.5, 2.0)), "caps": str(rng.choice(["both", "none", "start"])),
                "closed": bool(rng.random() < 0.2)}
        kind = rng.random()
        if kind < 0.15:
            path["perturbation"] = {"kind": "sine", "amplitude": 0.3, "period": 0.07}
        elif kind < 0.3:
            path["perturbation"] = {"kind": "taper", "start": 1.0, "end": 0.3}
        paths.append(path)
    profiles = {"v": {"points": [[-0.02, 0.0], [0.0, -0.015], [0.02, 0.0]]},
                "ridge": {"points": [[-0.012, 0.0], [0.0, 0.008], [0.012, 0.0]]},
                "rim": {"points": [[-0.02, 0.0], [-0.012, 0.004], [0.0, -0.012], [0.012, 0.004], [0.02, 0.0]]}}
    return scene_doc(paths, profiles=profiles)


@pytest.mark.parametrize("seed,grid,margin", [(1, 6, 0.5), (2, (11, 7), 0.0), (3, 16, 1.0), (4, 23, 0.5),
                                              (5, (5, 19), 0.5), (6, 64, 0.0)])
def test_encoded_textures_match_the_slow_encoder_on_every_cell(seed, grid, margin):
    res = encode_scene(parse_scene(_random_doc(seed, 14)).scene, grid=grid, margin_cells=margin)
    els = res.elements
    nu, nv = (grid, grid) if isinstance(grid, int) else grid
    cell_of, elem_of = _cover_reference(els, nu, nv, margin * max(1 / nu, 1 / nv))
    want, lost = _lists_reference(cell_of, elem_of, els)
    crossing = _crossing_reference(els, want, nu, nv)
    dec = decode(res.encoded)
    texels = res.encoded.grid
    offsets: dict[tuple, int] = {}
    for j in range(nv):
        for i in range(nu):
            lst = want.get(j * nu + i)
            if lst is None:  # an empty cell
                assert (i, j) not in dec.cells and not texels[j, i].any(), (i, j)
                continue
            assert (i, j) in dec.cells, f"cell {(i, j)} lists nothing, the reference lists {lst}"
            cell = dec.cells[(i, j)]
            got = [(e.id, e.q1[0] | e.q1[1] << 2 | e.q1[2] << 4, e.q2[0] | e.q2[1] << 2 | e.q2[2] << 4)
                   for e in cell.elements]
            assert got == lst, (i, j)
            assert [(e.quad, e.cap) for e in cell.elements] == [(els.quad[x], els.cap[x]) for x, _, _ in lst]
            special = any(q1 or q2 or els.cap[x] for x, q1, q2 in lst)
            flags = ((len(lst) == 1 and not special) * pack_mod.FLAG_ISOLATED | (len(lst) > 1) * pack_mod.FLAG_MULTI
                     | special * pack_mod.FLAG_SPECIAL | ((j * nu + i) in crossing) * pack_mod.FLAG_CROSSING
                     | any(els.quad[x] for x, _, _ in lst) * pack_mod.FLAG_QUAD)
            assert (cell.count, cell.flags) == (len(lst), flags), (i, j)
            assert cell.max_height == np.float32(max(0.0, *(els.max_h[x] for x, _, _ in lst))), (i, j)
            # cells with identical lists share one run, and only those
            assert offsets.setdefault(tuple(lst), cell.offset) == cell.offset, (i, j)
    assert len(set(offsets.values())) == len(offsets)
    st = res.stats
    assert (st["cells_nonempty"], st["shared_lists"], st["crossing_cells"], st["unresolved_relations"]) == (
        len(want), len(want) - len(offsets), len(crossing), lost)
    meta = res.encoded.meta
    assert (meta["max_list"], meta["has_crossing"]) == (max(map(len, want.values())), int(bool(crossing)))
    assert crossing and any(len(lst) > 2 for lst in want.values())  # the case has crossings and busy cells


def _profile_record_reference(points: np.ndarray) -> np.ndarray:
    """docs/format.md "Profile record", written here: the header, the offsets' extent, the points two per texel."""
    xs, hs = points[:, 0], points[:, 1]
    steps = np.diff(xs)
    flags = (1 * bool(xs.min() >= 0 or xs.max() <= 0) | 2 * bool(not (np.all(steps >= 0) or np.all(steps <= 0)))
             | 4 * bool(hs.max() > 0) | 8 * bool(hs.min() < 0))
    body = np.zeros(-(-2 * len(points) // 4) * 4)
    body[: 2 * len(points)] = points.reshape(-1)
    return np.vstack([[len(points), flags, hs.min(), hs.max()], [xs.min(), xs.max(), 0.0, 0.0],
                      body.reshape(-1, 4)]).astype(np.float32)


@pytest.mark.parametrize("seed", [1, 4])
def test_profile_records_match_the_format(seed):
    """Every listed path element's profile record, read from the data texture through its element record,
    is the path's profile scaled by its width and depth, laid out as docs/format.md says."""
    doc = _random_doc(seed, 14)
    res = encode_scene(parse_scene(doc).scene, grid=16)
    flat = res.encoded.data.reshape(-1, 4)
    prof0 = int(flat[0, 1])
    els = res.elements
    checked = set()
    for j, i in zip(*np.nonzero(res.encoded.grid[..., 1] > 0), strict=True):
        k = int(res.encoded.grid[j, i, 0])
        for _ in range(int(res.encoded.grid[j, i, 1])):
            flags, refs, _, el_id = (int(v) for v in flat[k])
            k += 3 if flags & EL_QUAD else 2
            if els.cap[el_id] or el_id in checked:
                continue
            checked.add(el_id)
            path = doc["paths"][int(els.path[el_id])]
            scale = [path.get("width", 1.0), path.get("depth", 1.0)]
            pts = np.array(doc["profiles"][path["profile"]]["points"]) * scale
            want = _profile_record_reference(pts)
            start = prof0 + refs % REF_LIMIT
            np.testing.assert_array_equal(flat[start : start + len(want)], want, err_msg=f"element {el_id}")
    assert len(checked) == int((~els.cap).sum())  # every path element is listed somewhere


def test_collinear_pieces_of_two_paths_are_not_a_crossing():
    """Two disjoint pieces of one straight line (a dashed stroke) used to be flagged at random: the
    intersection of near-parallel chords is rounding noise."""
    a = np.array([0.3816465454655654, 0.2616190507133882])
    d = np.array([0.6514399341672138, 0.3539917329556588]) - a
    pts = [a, a + d, np.array([0.6883925004928508, 0.366643665175574]),
           np.array([0.9488058830469892, 0.45580479234059])]
    paths = [{"start": pts[0].tolist(), "segments": [{"kind": "line", "to": pts[1].tolist()}], "profile": "v",
              "caps": "none"},
             {"start": pts[2].tolist(), "segments": [{"kind": "line", "to": pts[3].tolist()}], "profile": "v",
              "caps": "none"}]
    res = encode_scene(parse_scene(scene_doc(paths)).scene, grid=1)
    assert res.encoded.meta["has_crossing"] == 0
