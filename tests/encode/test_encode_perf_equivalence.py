"""The encoder's vectorized fast paths agree bit for bit with the plain forms they replace.

Each fast path (flattening, T-junction search, coverage, list ordering, list sharing, crossing detection) is
held to a straightforward reference: the scalar helpers kept in the modules, or a copy of the earlier
one-by-one code kept here.
"""

from __future__ import annotations

import random
from collections import defaultdict

import numpy as np
import pytest

from path_detail.encode import grid as grid_mod
from path_detail.encode import pack as pack_mod
from path_detail.encode import priorities as prio
from path_detail.encode.elements import (
    CAP,
    CORNER,
    TJUNCTION,
    Relation,
    _arc_lengths,
    _closest_rows,
    _collinear_inside,
    _collinear_rows,
    _side_of,
    _side_rows,
    _tangent_rows,
    arc_length,
    bezier_tangent,
    closest_on_element,
)
from path_detail.encode.encoder import encode_scene
from path_detail.encode.grid import chords, rect_segment_distance
from path_detail.encode.paths import parse_scene

from helpers import scene_doc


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
                q2 = prio._tag(rels[0], x) if rels else 0
                q1 = prio._tag(rels[1], x) if len(rels) > 1 else 0
            else:
                q1 = prio._tag(rels[0], x) if rels else 0
                q2 = prio._tag(rels[1], x) if len(rels) > 1 else 0
        elif n > 2:
            rp = rel_between.get((min(x, p), max(x, p)), [])
            rq = rel_between.get((min(x, q), max(x, q)), [])
            q1 = prio._tag(rp[0], x) if rp and (i > 0 or wraps()) else 0
            q2 = prio._tag(rq[0], x) if rq and (i < n - 1 or wraps()) else 0
        out.append((x, q1, q2))
    return out, lost


def _rand_relations(rng: random.Random, n: int, count: int) -> list[Relation]:
    rels = []
    for _ in range(count):
        a = rng.randrange(n)
        b = min(n - 1, a + rng.choice([1, 1, 2, -1])) if rng.random() < 0.3 else rng.randrange(n)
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


def _order_cells_reference(cell_of, elem_of, els):
    """order_cells with every cell holding a complex relation ordered by the reference, one by one."""
    lists = prio.order_cells(cell_of, elem_of, els)
    # undo: recompute the complex cells from the plain sorted lists
    n = els.n
    key = 3 * np.arange(n, dtype=np.int64)
    for r in els.relations:
        if r.kind == CAP:
            key[r.b] = 3 * r.a + (1 if r.a_end == 1 else -1)
    order = np.lexsort((key[elem_of], cell_of))
    elem = elem_of[order]
    by_pair = defaultdict(list)
    for r in els.relations:
        by_pair[(min(r.a, r.b), max(r.a, r.b))].append(r)
    pk = [min(r.a, r.b) * n + max(r.a, r.b) for r in els.relations]
    complex_rel = [r for i, r in enumerate(els.relations)
                   if not (abs(int(key[r.a]) - int(key[r.b])) in (1, 2, 3) and r.kind != TJUNCTION)
                   or pk.count(pk[i]) > 1]
    out_elem, out_q1, out_q2 = lists.elem.copy(), lists.q1.copy(), lists.q2.copy()
    unresolved = 0
    for c, (s, k) in enumerate(zip(lists.starts.tolist(), lists.counts.tolist(), strict=True)):
        members = elem[s : s + k].tolist()
        if not any(r.a in members and r.b in members for r in complex_rel):
            continue
        lst, lost = _order_one_reference(members, by_pair)
        unresolved += lost
        out_elem[s : s + k] = [x for x, _, _ in lst]
        out_q1[s : s + k] = [a for _, a, _ in lst]
        out_q2[s : s + k] = [b for _, _, b in lst]
        del c
    return lists, (out_elem, out_q1, out_q2, unresolved)


def test_order_cells_fast_paths_match_the_reference():
    rng = random.Random(3)
    for _ in range(400):
        n = rng.randint(2, 40)
        els = _RelsOnly(n, _rand_relations(rng, n, rng.randint(0, 25)))
        ncell = rng.randint(1, 6)
        pairs = sorted({(rng.randrange(ncell), rng.randrange(n)) for _ in range(rng.randint(1, 60))})
        cell_of = np.array([c for c, _ in pairs], dtype=np.int64)
        elem_of = np.array([e for _, e in pairs], dtype=np.int64)
        lists, (elem, q1, q2, unresolved) = _order_cells_reference(cell_of, elem_of, els)
        assert np.array_equal(lists.elem, elem) and np.array_equal(lists.q1, q1) and np.array_equal(lists.q2, q2)
        assert lists.unresolved == unresolved


# --- whole scenes: list sharing and crossing detection ----------------------------------------------------


def _crossing_reference(els, lists, nu, nv):
    """Every chord pair of every listed pair, as first written (plus the near-parallel rule)."""
    out = np.zeros(len(lists.cells), dtype=bool)
    a, b, _, owner = chords(els.p, els.quad)
    order = np.argsort(owner, kind="stable")
    a, b, owner = a[order], b[order], owner[order]
    first = np.searchsorted(owner, np.arange(els.n))
    nch = np.bincount(owner, minlength=els.n)
    for c, (s, k) in enumerate(zip(lists.starts.tolist(), lists.counts.tolist(), strict=True)):
        lst = lists.elem[s : s + k].tolist()
        ci, cj = int(lists.cells[c]) % nu, int(lists.cells[c]) // nu
        for i in range(k):
            for j in range(i + 1, k):
                ea, eb = lst[i], lst[j]
                if els.path[ea] == els.path[eb] or els.cap[ea] or els.cap[eb]:
                    continue
                ca = np.repeat(np.arange(first[ea], first[ea] + nch[ea]), nch[eb])
                cb = np.tile(np.arange(first[eb], first[eb] + nch[eb]), nch[ea])
                p, r = a[ca], b[ca] - a[ca]
                q, t = a[cb], b[cb] - a[cb]
                den = r[:, 0] * t[:, 1] - r[:, 1] * t[:, 0]
                w = q - p
                ok = (np.abs(den) > 1e-18) & (np.abs(den) > pack_mod.CROSSING_MIN_SIN * (
                    np.hypot(r[:, 0], r[:, 1]) * np.hypot(t[:, 0], t[:, 1])))
                safe = np.where(ok, den, 1.0)
                tt = (w[:, 0] * t[:, 1] - w[:, 1] * t[:, 0]) / safe
                uu = (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]) / safe
                ta = (ca - first[ea] + tt) / nch[ea]
                ub = (cb - first[eb] + uu) / nch[eb]
                hit = (ok & (tt >= 0) & (tt <= 1) & (uu >= 0) & (uu <= 1) & (ta > 1e-9) & (ta < 1 - 1e-9)
                       & (ub > 1e-9) & (ub < 1 - 1e-9))
                x = p + tt[:, None] * r
                inside = ((x[:, 0] >= ci / nu) & (x[:, 0] <= (ci + 1) / nu) & (x[:, 1] >= cj / nv)
                          & (x[:, 1] <= (cj + 1) / nv))
                if (hit & inside).any():
                    out[c] = True
    return out


def _random_doc(seed: int, n: int) -> dict:
    rng = np.random.default_rng(seed)
    paths = []
    for _ in range(n):
        pts = rng.uniform(0.05, 0.95, (int(rng.integers(2, 5)), 2))
        segs = []
        for k in range(1, len(pts)):
            if rng.random() < 0.4:
                segs.append({"kind": "quad", "ctrl": (0.5 * (pts[k - 1] + pts[k]) + rng.normal(0, 0.1, 2)).tolist(),
                             "to": pts[k].tolist()})
            else:
                segs.append({"kind": "line", "to": pts[k].tolist()})
        paths.append({"start": pts[0].tolist(), "segments": segs, "profile": "v",
                      "caps": str(rng.choice(["both", "none"])), "closed": bool(rng.random() < 0.2)})
    return scene_doc(paths)


@pytest.mark.parametrize("seed,grid", [(1, 6), (2, 11), (3, 16), (4, 23)])
def test_crossing_and_shared_lists_match_the_reference(seed, grid):
    res = encode_scene(parse_scene(_random_doc(seed, 14)).scene, grid=grid)
    els = res.elements
    cells, elems = _cover_of(res, grid)
    lists = prio.order_cells(cells, elems, els)
    assert np.array_equal(pack_mod.crossing_cells(els, lists, grid, grid), _crossing_reference(els, lists, grid, grid))
    fast = pack_mod._dedupe_lists(lists)
    slow = pack_mod._dedupe_lists_slow(lists)
    assert np.array_equal(fast[0], slow[0]) and np.array_equal(fast[1], slow[1])


def _cover_of(res, grid):
    """The (cell, element) pairs of an encoded result, from its decoded lists."""
    from path_detail.encode.decode import decode

    dec = decode(res.encoded)
    pairs = sorted((j * grid + i, e.id) for (i, j), cell in dec.cells.items() for e in cell.elements)
    return (np.array([c for c, _ in pairs], dtype=np.int64), np.array([e for _, e in pairs], dtype=np.int64))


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
