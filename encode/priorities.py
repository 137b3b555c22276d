"""Order each cell's list and assign the priority tags ``q1``/``q2`` of paper §5.4.

``q1`` of an element relates it to the previous element of its cell's list and ``q2`` to the next; the
list is cyclic. Related elements (a corner, an intersected end, a cap: :class:`~.elements.Relation`) are
placed next to each other. A relation is packed as ``side | kind << 2 | end << 4`` (docs/format.md).

An element can carry two relations per cell (one each way). Where a cell asks for more — three paths' ends
meeting in one cell on the same element, or a cycle of relations that is not the whole list — the extra
relations are dropped and counted in ``unresolved``.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from .elements import CAP, TJUNCTION, Elements, Relation


def pack_relation(side: int, kind: int, end: int) -> int:
    return side | (kind << 2) | (end << 4)


def unpack_relation(q: int) -> tuple[int, int, int]:
    """``(side, kind, end)`` of a packed 5-bit relation."""
    return q & 3, (q >> 2) & 3, (q >> 4) & 1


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
    for r in rels:
        if r.kind == CAP:
            key[r.b] = 3 * r.a + (1 if r.a_end == 1 else -1)
    order = np.lexsort((key[elem_of], cell_of))
    cell, elem = cell_of[order], elem_of[order]
    bounds = np.flatnonzero(np.diff(cell)) + 1
    starts = np.concatenate([[0], bounds]).astype(np.int64)
    counts = np.diff(np.concatenate([starts, [len(cell)]])).astype(np.int64)
    cells = cell[starts]

    # relation lookup by unordered pair
    pair_key = np.array([min(r.a, r.b) * n + max(r.a, r.b) for r in rels], dtype=np.int64)
    tag_a = np.array([pack_relation(r.a_side, r.kind, r.a_end) for r in rels], dtype=np.int64)
    tag_b = np.array([pack_relation(r.b_side, r.kind, r.b_end) for r in rels], dtype=np.int64)
    rel_a = np.array([r.a for r in rels], dtype=np.int64)
    uniq, first_idx, cnt = np.unique(pair_key, return_index=True, return_counts=True)
    sequential = np.array([abs(int(key[r.a]) - int(key[r.b])) in (1, 2, 3) and r.kind != TJUNCTION
                           for r in rels], dtype=bool)
    complex_rel = [i for i, r in enumerate(rels) if not sequential[i] or cnt[np.searchsorted(uniq, pair_key[i])] > 1]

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
    if complex_rel:
        by_elem = np.argsort(elem, kind="stable")
        se = elem[by_elem]
        cell_index = np.repeat(np.arange(len(starts)), counts)

        def cells_of(x: int) -> np.ndarray:
            lo, hi = np.searchsorted(se, x), np.searchsorted(se, x, side="right")
            return cell_index[by_elem[lo:hi]]

        todo = set()
        for i in complex_rel:
            r = rels[i]
            todo.update(np.intersect1d(cells_of(r.a), cells_of(r.b)).tolist())
        by_pair: dict[tuple[int, int], list[Relation]] = defaultdict(list)
        for r in rels:
            by_pair[(min(r.a, r.b), max(r.a, r.b))].append(r)
        for c in sorted(todo):
            s, k = int(starts[c]), int(counts[c])
            lst, lost = _order_one(elem[s : s + k].tolist(), by_pair)
            unresolved += lost
            elem[s : s + k] = [x for x, _, _ in lst]
            q1[s : s + k] = [a for _, a, _ in lst]
            q2[s : s + k] = [b for _, _, b in lst]
    return CellLists(cells, starts, counts, elem, q1, q2, unresolved)


def _order_one(members: list[int], by_pair: dict[tuple[int, int], list[Relation]]) -> tuple[list, int]:
    mset = set(members)
    edges: list[tuple[int, int, Relation]] = []
    for i, x in enumerate(members):
        for y in members[i + 1 :]:
            for r in by_pair.get((min(x, y), max(x, y)), ()):
                edges.append((x, y, r))
    del mset
    parent = {x: x for x in members}

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    nbrs: dict[int, list[tuple[int, Relation]]] = {x: [] for x in members}
    lost = 0
    cycle_edge: tuple[int, int, Relation] | None = None
    # a pair related twice (a closed path of two elements) is one edge for ordering, both kept as tags
    seen_pairs: dict[tuple[int, int], Relation] = {}
    extra: dict[tuple[int, int], Relation] = {}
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
    # linearize components (each is a chain: degrees <= 2 and no cycle), by smallest member
    order: list[int] = []
    done: set[int] = set()
    for x in sorted(members):
        if x in done:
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
            nxt = [y for y, _ in nbrs[node] if y not in done]
            node = nxt[0] if nxt else None
    rel_between: dict[tuple[int, int], list[Relation]] = defaultdict(list)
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
    n = len(order)
    out = []
    for i, x in enumerate(order):
        p, q = order[i - 1], order[(i + 1) % n]
        q1 = q2 = 0
        if n == 2:
            rels = rel_between.get((min(x, p), max(x, p)), [])
            # first element: its first relation goes toward "next", second toward "previous"
            if i == 0:
                q2 = _tag(rels[0], x) if rels else 0
                q1 = _tag(rels[1], x) if len(rels) > 1 else 0
            else:
                q1 = _tag(rels[0], x) if rels else 0
                q2 = _tag(rels[1], x) if len(rels) > 1 else 0
        elif n > 2:
            rp = rel_between.get((min(x, p), max(x, p)), [])
            rq = rel_between.get((min(x, q), max(x, q)), [])
            q1 = _tag(rp[0], x) if rp and (i > 0 or _wraps(order, rel_between)) else 0
            q2 = _tag(rq[0], x) if rq and (i < n - 1 or _wraps(order, rel_between)) else 0
        out.append((x, q1, q2))
    return out, lost


def _wraps(order: list[int], rel_between: dict) -> bool:
    a, b = order[0], order[-1]
    return bool(rel_between.get((min(a, b), max(a, b))))
