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

from .elements import Elements, Relation


def pack_relation(side: int, kind: int, end: int) -> int:
    return side | (kind << 2) | (end << 4)


def unpack_relation(q: int) -> tuple[int, int, int]:
    """``(side, kind, end)`` of a packed 5-bit relation."""
    return q & 3, (q >> 2) & 3, (q >> 4) & 1


@dataclass
class CellLists:
    """Per non-empty cell: the ordered ``(element, q1, q2)`` list and the cell's flags."""

    cells: np.ndarray  # (c,) flat cell indices with a list, ascending
    lists: list[list[tuple[int, int, int]]]
    unresolved: int


def _tag(rel: Relation, x: int) -> int:
    if x == rel.a:
        return pack_relation(rel.a_side, rel.kind, rel.a_end)
    return pack_relation(rel.b_side, rel.kind, rel.b_end)


def order_cells(cell_of: np.ndarray, elem_of: np.ndarray, els: Elements) -> CellLists:
    """Build each cell's ordered list from ``(cell, element)`` pairs sorted by cell."""
    by_pair: dict[tuple[int, int], list[Relation]] = defaultdict(list)
    involved: set[int] = set()
    for r in els.relations:
        by_pair[(min(r.a, r.b), max(r.a, r.b))].append(r)
        involved.update((r.a, r.b))
    if len(cell_of) == 0:
        return CellLists(np.zeros(0, dtype=np.int64), [], 0)
    bounds = np.flatnonzero(np.diff(cell_of)) + 1
    starts = np.concatenate([[0], bounds])
    ends = np.concatenate([bounds, [len(cell_of)]])
    lists: list[list[tuple[int, int, int]]] = []
    unresolved = 0
    for s, e in zip(starts, ends, strict=True):
        members = [int(x) for x in elem_of[s:e]]
        if len(members) == 1 or not involved.intersection(members):
            lists.append([(x, 0, 0) for x in members])
            continue
        lst, lost = _order_one(members, by_pair)
        unresolved += lost
        lists.append(lst)
    return CellLists(cell_of[starts], lists, unresolved)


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
