"""Order each cell's list and assign the priority tags ``q1``/``q2`` of paper §5.4.

``q1`` of an element relates it to the previous element of its cell's list and ``q2`` to the next; the
list is cyclic. Related elements (a corner, an intersected end, a cap: :class:`~.elements.Relation`) are
placed next to each other. A relation is packed as ``side | kind << 2 | end << 4`` (docs/format.md).

An element can carry two relations per cell (one each way). Where a cell asks for more — three paths' ends
meeting in one cell on the same element, or a cycle of relations that is not the whole list — the extra
relations are dropped and counted in ``unresolved``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .elements import CAP, TJUNCTION, Elements, Relation
from .tolerances import REL_END_SHIFT, REL_KIND_SHIFT


def pack_relation(side: int, kind: int, end: int) -> int:
    return side | (kind << REL_KIND_SHIFT) | (end << REL_END_SHIFT)


def unpack_relation(q: int) -> tuple[int, int, int]:
    """``(side, kind, end)`` of a packed 5-bit relation."""
    return q & 3, (q >> REL_KIND_SHIFT) & 3, (q >> REL_END_SHIFT) & 1


@dataclass
class CellLists:
    """The ordered cell lists, flattened: entries ``starts[c] : starts[c] + counts[c]`` belong to cell
    ``cells[c]`` (flat index, ascending); ``elem``, ``q1``, ``q2`` are per entry, in list order."""

    cells: np.ndarray
    starts: np.ndarray
    counts: np.ndarray
    elem: np.ndarray
    q1: np.ndarray
    q2: np.ndarray
    unresolved: int

    def lists(self) -> list[list[tuple[int, int, int]]]:
        """Per cell, ``[(element, q1, q2), ...]`` (for tests and tools)."""
        return [list(zip(self.elem[s : s + c].tolist(), self.q1[s : s + c].tolist(), self.q2[s : s + c].tolist(),
                         strict=True)) for s, c in zip(self.starts, self.counts, strict=True)]


def _tag(rel: Relation, x: int) -> int:
    if x == rel.a:
        return pack_relation(rel.a_side, rel.kind, rel.a_end)
    return pack_relation(rel.b_side, rel.kind, rel.b_end)


def order_cells(cell_of: np.ndarray, elem_of: np.ndarray, els: Elements) -> CellLists:
    """Order every cell's list and assign ``q1``/``q2`` from ``(cell, element)`` pairs.

    Lists follow the elements' path order with each cap beside the element it closes, which already
    puts a path's corners and caps next to each other. Cells that hold both elements of any other
    relation (an intersected end, a closed path's closing corner, a pair related twice) are ordered one by
    one so the related elements become neighbours.
    """
    n = els.n
    empty = np.zeros(0, dtype=np.int64)
    if len(cell_of) == 0:
        return CellLists(empty, empty, empty, empty, empty, empty, 0)
    key = 3 * np.arange(n, dtype=np.int64)
    rels = els.relations
    R = np.array([(r.kind, r.a, r.a_end, r.a_side, r.b, r.b_end, r.b_side) for r in rels],
                 dtype=np.int64).reshape(len(rels), 7)
    kind, rel_a, a_end, a_side, rel_b, b_end, b_side = R.T
    is_cap = kind == CAP
    key[rel_b[is_cap]] = 3 * rel_a[is_cap] + np.where(a_end[is_cap] == 1, 1, -1)
    order = np.lexsort((key[elem_of], cell_of))
    cell, elem = cell_of[order], elem_of[order]
    bounds = np.flatnonzero(np.diff(cell)) + 1
    starts = np.concatenate([[0], bounds]).astype(np.int64)
    counts = np.diff(np.concatenate([starts, [len(cell)]])).astype(np.int64)
    cells = cell[starts]

    # relation lookup by unordered pair
    pair_key = np.minimum(rel_a, rel_b) * n + np.maximum(rel_a, rel_b)
    tag_a = a_side | (kind << REL_KIND_SHIFT) | (a_end << REL_END_SHIFT)
    tag_b = b_side | (kind << REL_KIND_SHIFT) | (b_end << REL_END_SHIFT)
    uniq, first_idx, inv, cnt = np.unique(pair_key, return_index=True, return_inverse=True, return_counts=True)
    sequential = np.isin(np.abs(key[rel_a] - key[rel_b]), (1, 2, 3)) & (kind != TJUNCTION)
    complex_rel = np.flatnonzero(~sequential | (cnt[inv.reshape(-1)] > 1))

    q1 = np.zeros(len(elem), dtype=np.int64)
    q2 = np.zeros(len(elem), dtype=np.int64)
    if len(rels):
        cell_index = np.repeat(np.arange(len(starts)), counts)
        pos = np.arange(len(elem))
        first = pos == starts[cell_index]
        last = pos == starts[cell_index] + counts[cell_index] - 1

        def lookup(x: np.ndarray, y: np.ndarray) -> np.ndarray:
            k = np.minimum(x, y) * n + np.maximum(x, y)
            i = np.clip(np.searchsorted(uniq, k), 0, len(uniq) - 1)
            hit = uniq[i] == k
            j = first_idx[i]
            return np.where(hit, np.where(rel_a[j] == x, tag_a[j], tag_b[j]), 0)

        nxt = np.minimum(pos + 1, len(elem) - 1)
        prv = np.maximum(pos - 1, 0)
        q2 = np.where(last, 0, lookup(elem, elem[nxt]))
        q1 = np.where(first, 0, lookup(elem, elem[prv]))

    unresolved = 0
    if len(complex_rel):
        todo, edges = _complex_cells(complex_rel, rel_a, rel_b, cells, starts, counts, elem)
        ra = rel_a.tolist()
        ta_l, tb_l = tag_a.tolist(), tag_b.tolist()

        def tag(r: int, x: int) -> int:
            return ta_l[r] if x == ra[r] else tb_l[r]

        ec, ex, ey, er, nx, ny = edges
        simple = _order_simple(todo, edges, starts, counts, elem, q1, q2, tag_a, tag_b, rel_a)
        bounds_e = np.searchsorted(ec, todo).tolist() + [len(ec)]
        ex, ey, er = ex.tolist(), ey.tolist(), er.tolist()
        for t_i, c in enumerate(todo.tolist()):
            if simple[t_i]:
                continue
            s, k = int(starts[c]), int(counts[c])
            lo, hi = bounds_e[t_i], bounds_e[t_i + 1]
            cell_edges = list(zip(ex[lo:hi], ey[lo:hi], er[lo:hi], strict=True))
            lst, lost = _order_edges(elem[s : s + k].tolist(), cell_edges, tag)
            unresolved += lost
            elem[s : s + k] = [x for x, _, _ in lst]
            q1[s : s + k] = [a for _, a, _ in lst]
            q2[s : s + k] = [b for _, _, b in lst]
    return CellLists(cells, starts, counts, elem, q1, q2, unresolved)


def _order_simple(
    todo: np.ndarray, edges: tuple[np.ndarray, ...], starts: np.ndarray, counts: np.ndarray, elem: np.ndarray,
    q1: np.ndarray, q2: np.ndarray, tag_a: np.ndarray, tag_b: np.ndarray, rel_a: np.ndarray,
) -> np.ndarray:
    """``_order_edges`` of every todo cell whose relations form simple chains, at once, written into
    ``elem``/``q1``/``q2``; returns which todo cells it did (the others need the general, one-by-one path).

    Simple: no pair related twice, no element with more than two relations in the cell, no cycle. Then
    nothing is lost and the result is: components ordered by their smallest member, each chain walked from
    its smaller end, and every element tagged toward the list neighbours it is related to (no wrap-around:
    with more than two elements the list's ends are never related, with two the rule is the same).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components, dijkstra

    ec, _, _, er, nx, ny = edges
    nt = len(todo)
    t_of_edge = np.searchsorted(todo, ec)
    n_ent = len(elem)
    bad = np.zeros(nt, dtype=bool)
    # a pair related twice
    pk = nx * n_ent + ny
    srt = np.sort(pk)
    dup = srt[1:][srt[1:] == srt[:-1]]
    bad[t_of_edge[np.isin(pk, dup)]] = True
    # more than two relations on one element
    deg = np.bincount(np.concatenate([nx, ny]), minlength=n_ent)
    bad[t_of_edge[(deg[nx] > 2) | (deg[ny] > 2)]] = True
    # a cycle: a component with as many edges as nodes
    g = coo_matrix((np.ones(len(nx)), (nx, ny)), shape=(n_ent, n_ent)).tocsr()
    _, label = connected_components(g, directed=False)
    touched = deg > 0
    v_comp = np.bincount(label[touched], minlength=label.max() + 1)
    e_comp = np.bincount(label[nx], minlength=label.max() + 1)
    bad[t_of_edge[e_comp[label[nx]] >= v_comp[label[nx]]]] = True
    ok = ~bad
    if not ok.any():
        return ok
    cells_ok = todo[ok]
    k = counts[cells_ok]
    ent = np.repeat(starts[cells_ok], k) + (np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k))
    ecell = np.repeat(np.arange(len(cells_ok)), k)
    lab = label[ent]
    el = elem[ent]
    big = 1 << 62
    # per component: smallest member, and the smaller end of its chain (degree <= 1) as the walk's start
    comp_min = np.full(label.max() + 1, big, dtype=np.int64)
    np.minimum.at(comp_min, lab, el)
    end_min = np.full(label.max() + 1, big, dtype=np.int64)
    is_end = deg[ent] <= 1
    np.minimum.at(end_min, lab[is_end], el[is_end])
    src = ent[is_end & (el == end_min[lab]) & (deg[ent] > 0)]
    keep_e = ok[t_of_edge]
    if len(src) and keep_e.any():
        gk = coo_matrix((np.ones(int(keep_e.sum())), (nx[keep_e], ny[keep_e])), shape=(n_ent, n_ent)).tocsr()
        dist = dijkstra(gk, directed=False, indices=src, min_only=True)[ent]
    else:
        dist = np.zeros(len(ent))
    dist = np.where(deg[ent] > 0, dist, 0.0)
    order = np.lexsort((dist, comp_min[lab], ecell))
    new_ent = ent[order]  # the entries in their new order, cell by cell (ent is cell by cell too)
    new_el = elem[new_ent]
    # tags toward the related neighbours
    first = np.concatenate([[True], ecell[1:] != ecell[:-1]])
    last = np.concatenate([ecell[1:] != ecell[:-1], [True]])
    ekey = np.minimum(nx, ny) * n_ent + np.maximum(nx, ny)
    ekey, erel = ekey[keep_e], er[keep_e]
    srt_i = np.argsort(ekey)
    ekey, erel = ekey[srt_i], erel[srt_i]

    def rel_tag(u: np.ndarray, v: np.ndarray, x_el: np.ndarray) -> np.ndarray:
        kk = np.minimum(u, v) * n_ent + np.maximum(u, v)
        j = np.clip(np.searchsorted(ekey, kk), 0, max(len(ekey) - 1, 0))
        hit = (ekey[j] == kk) if len(ekey) else np.zeros(len(kk), dtype=bool)
        r = erel[j] if len(ekey) else np.zeros(len(kk), dtype=np.int64)
        return np.where(hit, np.where(rel_a[r] == x_el, tag_a[r], tag_b[r]), 0)

    prv = np.roll(new_ent, 1)
    nxt = np.roll(new_ent, -1)
    t1 = np.where(first, 0, rel_tag(new_ent, prv, new_el))
    t2 = np.where(last, 0, rel_tag(new_ent, nxt, new_el))
    elem[ent] = new_el
    q1[ent] = t1
    q2[ent] = t2
    return ok


def _complex_cells(
    complex_rel: np.ndarray, ra: np.ndarray, rb: np.ndarray, cells: np.ndarray, starts: np.ndarray,
    counts: np.ndarray, elem: np.ndarray,
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """The cells (indices into ``cells``, ascending) that hold both elements of a complex relation, and
    every relation edge inside them as ``(cell, x, y, relation)`` arrays, sorted by cell, then by the list
    positions of ``x`` (the earlier) and ``y``, then by relation index — the order in which ``_order_one``
    enumerates them."""
    nc = len(cells)
    cell_index = np.repeat(np.arange(nc, dtype=np.int64), counts)
    key = elem * nc + cell_index  # (element, cell) of every entry
    by_key = np.argsort(key, kind="stable")
    skey = key[by_key]

    def both(ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(relation, cell index) for every cell that lists both elements of relation ``ids``."""
        lo = np.searchsorted(skey, ra[ids] * nc)
        hi = np.searchsorted(skey, ra[ids] * nc + nc)
        m = hi - lo
        rel = np.repeat(ids, m)
        at = np.repeat(lo, m) + (np.arange(int(m.sum())) - np.repeat(np.cumsum(m) - m, m))
        c = cell_index[by_key[at]]
        want = rb[rel] * nc + c
        j = np.clip(np.searchsorted(skey, want), 0, len(skey) - 1)
        ok = skey[j] == want
        return rel[ok], c[ok]

    _, tc = both(complex_rel)
    todo = np.unique(tc)
    rel, c = both(np.arange(len(ra), dtype=np.int64))
    keep = np.isin(c, todo)
    rel, c = rel[keep], c[keep]
    # list positions of both ends
    pa = by_key[np.searchsorted(skey, ra[rel] * nc + c)] - starts[c]
    pb = by_key[np.searchsorted(skey, rb[rel] * nc + c)] - starts[c]
    lo_p, hi_p = np.minimum(pa, pb), np.maximum(pa, pb)
    order = np.lexsort((rel, hi_p, lo_p, c))
    rel, c, lo_p, hi_p = rel[order], c[order], lo_p[order], hi_p[order]
    x = elem[starts[c] + lo_p]
    y = elem[starts[c] + hi_p]
    return todo, (c, x, y, rel, starts[c] + lo_p, starts[c] + hi_p)


def _order_one(members: list[int], by_pair: dict[tuple[int, int], list[Relation]]) -> tuple[list, int]:
    edges: list[tuple[int, int, Relation]] = []
    for i, x in enumerate(members):
        for y in members[i + 1 :]:
            for r in by_pair.get((min(x, y), max(x, y)), ()):
                edges.append((x, y, r))
    return _order_edges(members, edges, _tag)


def _order_edges(members: list[int], edges: list[tuple[int, int, object]], tag) -> tuple[list, int]:
    """Order one cell's list: ``edges`` are its relations ``(x, y, r)`` (``x`` before ``y`` in ``members``)
    in ``_order_one``'s order; ``tag(r, x)`` packs relation ``r`` as seen from element ``x``.

    Related elements are chained (each element takes at most two relations; one that would close a cycle
    is kept only if it joins the two ends of the whole list), chains are laid out from their smallest end,
    components by their smallest member; relations that do not fit are counted as lost.
    """
    parent: dict[int, int] = {}

    def find(x: int) -> int:
        root = x
        while root in parent:
            root = parent[root]
        while x != root:  # path compression
            parent[x], x = root, parent[x]
        return root

    nbrs: dict[int, list[tuple[int, object]]] = {}
    lost = 0
    cycle_edge: tuple[int, int, object] | None = None
    # a pair related twice (a closed path of two elements) is one edge for ordering, both kept as tags
    seen_pairs: dict[tuple[int, int], object] = {}
    extra: dict[tuple[int, int], object] = {}
    for x, y, r in edges:
        key = (x, y) if x < y else (y, x)
        if key in seen_pairs:
            extra[key] = r
            continue
        nx, ny = nbrs.get(x), nbrs.get(y)
        if (nx is not None and len(nx) >= 2) or (ny is not None and len(ny) >= 2):
            lost += 1
            continue
        rx, ry = find(x), find(y)
        if rx == ry:
            if cycle_edge is None:
                cycle_edge = (x, y, r)
            else:
                lost += 1
            continue
        parent[rx] = ry
        if nx is None:
            nbrs[x] = [(y, r)]
        else:
            nx.append((y, r))
        if ny is None:
            nbrs[y] = [(x, r)]
        else:
            ny.append((x, r))
        seen_pairs[key] = r
    # linearize components (each is a chain: degrees <= 2 and no cycle), by smallest member
    order: list[int] = []
    done: set[int] = set()
    for x in sorted(members):
        if x in done:
            continue
        if x not in nbrs:
            order.append(x)
            continue
        comp, stack = {x}, [x]
        while stack:
            for y, _ in nbrs[stack.pop()]:
                if y not in comp:
                    comp.add(y)
                    stack.append(y)
        node: int | None = min(c for c in comp if len(nbrs[c]) <= 1)
        while node is not None:
            order.append(node)
            done.add(node)
            nxt = None
            for y, _ in nbrs[node]:
                if y not in done:
                    nxt = y
                    break
            node = nxt
    rel_between: dict[tuple[int, int], list] = {key: [r] for key, r in seen_pairs.items()}
    for key, r in extra.items():
        rel_between[key].append(r)
    if cycle_edge is not None:
        x, y, r = cycle_edge
        if {order[0], order[-1]} == {x, y} and len(order) == len(members):
            rel_between.setdefault((x, y) if x < y else (y, x), []).append(r)
        else:
            lost += 1
    n = len(order)
    if n == 1:
        return [(order[0], 0, 0)], lost
    if n == 2:
        a, b = order
        rels = rel_between.get((a, b) if a < b else (b, a), [])
        # first element: its first relation goes toward "next", second toward "previous"
        return [(a, tag(rels[1], a) if len(rels) > 1 else 0, tag(rels[0], a) if rels else 0),
                (b, tag(rels[0], b) if rels else 0, tag(rels[1], b) if len(rels) > 1 else 0)], lost
    if n == 0:
        return [], lost
    a, b = order[0], order[-1]
    wraps = bool(rel_between.get((a, b) if a < b else (b, a)))
    out = []
    get = rel_between.get
    for i, x in enumerate(order):
        q1 = q2 = 0
        if i > 0 or wraps:
            p = order[i - 1]
            rp = get((x, p) if x < p else (p, x))
            if rp:
                q1 = tag(rp[0], x)
        if i < n - 1 or wraps:
            q = order[(i + 1) % n]
            rq = get((x, q) if x < q else (q, x))
            if rq:
                q2 = tag(rq[0], x)
        out.append((x, q1, q2))
    return out, lost


def _wraps(order: list[int], rel_between: dict) -> bool:
    a, b = order[0], order[-1]
    return bool(rel_between.get((min(a, b), max(a, b))))
