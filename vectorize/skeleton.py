"""Step 2a: the skeleton of a feature mask as a graph of ends, junctions and pixel chains.

The mask is thinned (:func:`skimage.morphology.skeletonize`); skeleton pixels with other than two
neighbours are node pixels, and 8-connected node pixels form one node. Pixel chains between nodes are the
edges. The graph is then cleaned, in this order, until nothing changes:

- spurs (an edge from an end to a junction) shorter than ``SPUR_FACTOR`` times the local half-width plus
  2 px are removed -- the medial-axis whiskers at square ends and bends;
- junction clusters are merged: an edge between two junctions shorter than the sum of their half-widths
  is contracted to one node (an X crossing thins into two Y's joined by a short edge);
- nodes left with two edges are dissolved (their edges joined);
- isolated chains shorter than ``min_length`` are dropped (specks of noise).

When the feature's depth is given, the mask's necks are told from strokes first (:func:`cut_necks`): where
the depth along the skeleton falls below ``NECK_FRACTION`` of what it reaches on both sides within a few
half-widths (a cap that touches another groove's flank, two caps that almost meet), the skeleton is cut
into two ends, and a piece left on a junction is then a spur like any other.

Short gaps are bridged: two ends within ``GAP_FACTOR`` half-widths (at least ``GAP_MIN_PX``) whose
directions point at each other (within ``GAP_ANGLE_DEG``) are joined -- unless, when the depth is given,
it falls below ``NECK_FRACTION`` of the ends' depth across the gap (the ends of two strokes, not a stroke
broken by noise).

Coordinates: pixel chains are ``(n, 2) int`` arrays of ``[row, col]``; node positions are ``(x, y)``
floats in pixels with ``x = col + 0.5``, ``y = row + 0.5`` (y down).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree
from skimage.morphology import skeletonize
from skimage.segmentation import watershed

SPUR_FACTOR = 1.6
GAP_FACTOR = 3.0
GAP_MIN_PX = 4.0
GAP_ANGLE_DEG = 35.0
#: where two strokes' regions meet lower than this fraction of their depth near it, they are two strokes
#: (a cap that stops at another groove's edge, two caps that almost meet), and a gap is bridged only where
#: the depth holds up as much. Two V grooves meet at 0 where one's cap tip touches the other's edge and at
#: half depth where its end point does, but blur lifts shallow passes: a cap tip half a pixel into the
#: other's flank meets it at ~0.45 on a clean map (joined: a T), one that stops at the edge below 0.35 (cut).
#: 0.35 keeps handwriting whose ink lightens along a stroke in one piece (scikit-image's text.png; 0.4 cuts
#: a stroke there).
NECK_FRACTION = 0.35

_OFFS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


@dataclass
class Node:
    id: int
    pixels: list[tuple[int, int]]
    #: (x, y) px; for junctions refined later by the centreline step
    xy: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def centroid(self) -> np.ndarray:
        p = np.asarray(self.pixels, dtype=float)
        return np.array([p[:, 1].mean() + 0.5, p[:, 0].mean() + 0.5])


@dataclass
class Edge:
    id: int
    a: int
    b: int
    #: interior pixels from node ``a`` to node ``b`` (``[row, col]``), node pixels excluded
    pixels: np.ndarray

    def length(self) -> float:
        if len(self.pixels) < 2:
            return float(len(self.pixels))
        return float(np.linalg.norm(np.diff(self.pixels, axis=0), axis=1).sum()) + 1.0


@dataclass
class Graph:
    """Nodes and edges of a skeleton; ``half_width`` is the mask's distance transform ``(H, W) float32``."""

    nodes: dict[int, Node]
    edges: dict[int, Edge]
    half_width: np.ndarray
    _next: int = 0
    #: node -> ids of its edges (kept by :meth:`add_edge`, :meth:`remove_edge`, :meth:`reattach`)
    adj: dict[int, set[int]] = field(default_factory=dict)

    def new_id(self) -> int:
        self._next += 1
        return self._next

    def add_edge(self, a: int, b: int, pixels: np.ndarray) -> int:
        eid = self.new_id()
        self.edges[eid] = Edge(eid, a, b, pixels)
        self.adj.setdefault(a, set()).add(eid)
        self.adj.setdefault(b, set()).add(eid)
        return eid

    def remove_edge(self, eid: int) -> None:
        e = self.edges.pop(eid)
        for n in (e.a, e.b):
            self.adj.get(n, set()).discard(eid)

    def reattach(self, eid: int, old: int, new: int) -> None:
        """Move the edge's ends at node ``old`` to node ``new``."""
        e = self.edges[eid]
        if e.a == old:
            e.a = new
        if e.b == old:
            e.b = new
        self.adj.get(old, set()).discard(eid)
        self.adj.setdefault(new, set()).add(eid)

    def remove_node(self, n: int) -> None:
        del self.nodes[n]
        self.adj.pop(n, None)

    def incident(self, n: int) -> list[int]:
        return sorted(self.adj.get(n, ()))

    def degree(self, n: int) -> int:
        return sum((self.edges[e].a == n) + (self.edges[e].b == n) for e in self.adj.get(n, ()))

    def kind(self, n: int) -> str:
        d = self.degree(n)
        return "end" if d == 1 else ("junction" if d >= 3 else ("loop" if d == 2 else "isolated"))

    def node_half_width(self, n: int) -> float:
        hw = self.half_width
        return float(max(hw[r, c] for r, c in self.nodes[n].pixels))

    def edge_chain(self, eid: int, start: int) -> np.ndarray:
        """The edge's interior pixels ordered away from node ``start``."""
        e = self.edges[eid]
        return e.pixels if e.a == start else e.pixels[::-1]


def skeleton_graph(mask: np.ndarray, min_length: float = 6.0, depth: np.ndarray | None = None) -> Graph:
    """Thin ``mask`` ``(H, W) bool`` and build the cleaned graph (see the module docstring). ``depth``
    ``(H, W)``, positive into the features, lets necks be cut and real gaps stay open."""
    mask = np.asarray(mask, dtype=bool)
    half = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    if depth is not None:
        cut = cut_necks(mask, depth, half)
        if (cut != mask).any():
            mask = cut
            half = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    skel = skeletonize(mask)
    g = _trace(skel, half)
    clean(g, min_length)
    bridge_gaps(g, depth)
    clean(g, min_length)
    for n in g.nodes.values():
        n.xy = n.centroid()
    return g


def _trace(skel: np.ndarray, half: np.ndarray) -> Graph:
    h, w = skel.shape
    pad = np.pad(skel, 1)
    nb = sum(pad[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w].astype(np.int8) for dr, dc in _OFFS)
    node_px = skel & (nb != 2)
    lab, n_lab = ndimage.label(node_px, structure=np.ones((3, 3), bool))
    g = Graph({}, {}, half)
    ids = {}
    objs = ndimage.find_objects(lab)
    for k, sl in enumerate(objs, start=1):
        if sl is None:
            continue
        rr, cc = np.nonzero(lab[sl] == k)
        nid = g.new_id()
        ids[k] = nid
        g.nodes[nid] = Node(nid, list(zip((rr + sl[0].start).tolist(), (cc + sl[1].start).tolist(), strict=True)))
    visited = np.zeros_like(skel, dtype=bool)

    def neighbours(r: int, c: int) -> list[tuple[int, int]]:
        return [(r + dr, c + dc) for dr, dc in _OFFS
                if 0 <= r + dr < h and 0 <= c + dc < w and skel[r + dr, c + dc]]

    def walk(start_node: int, first: tuple[int, int], prev: tuple[int, int]) -> None:
        chain = [first]
        visited[first] = True
        cur = first
        end_node = None
        while True:
            cand = [q for q in neighbours(*cur) if q != prev and q not in chain[-3:]]
            hit = [q for q in cand if lab[q]]
            if hit and (len(chain) > 1 or ids[lab[hit[0]]] != start_node or len(hit) > 1):
                # prefer a node other than the one we came from on the very first step
                pick = next((q for q in hit if ids[lab[q]] != start_node), hit[0])
                end_node = ids[lab[pick]]
                break
            free = [q for q in cand if not lab[q] and not visited[q]]
            if not free:
                break
            prev, cur = cur, free[0]
            visited[cur] = True
            chain.append(cur)
        if end_node is None:  # dead end inside a chain (should not happen on a thin skeleton): make an end
            nid = g.new_id()
            last = chain.pop()
            g.nodes[nid] = Node(nid, [last])
            end_node = nid
            if not chain:
                g.add_edge(start_node, end_node, np.zeros((0, 2), int))
                return
        g.add_edge(start_node, end_node, np.asarray(chain, dtype=int).reshape(-1, 2))

    for nid in list(ids.values()):
        for r, c in g.nodes[nid].pixels:
            for q in neighbours(r, c):
                if not lab[q] and not visited[q]:
                    walk(nid, q, (r, c))
    # pure cycles: no node pixel at all
    rest = skel & ~visited & ~node_px
    while rest.any():
        r, c = map(int, np.argwhere(rest)[0])
        nid = g.new_id()
        g.nodes[nid] = Node(nid, [(r, c)])
        visited[r, c] = True
        lab[r, c] = -1
        ids[-1] = nid
        nb2 = [q for q in neighbours(r, c) if not visited[q]]
        if nb2:
            walk(nid, nb2[0], (r, c))
        lab[r, c] = 0
        rest = skel & ~visited & ~node_px
    return g


def clean(g: Graph, min_length: float) -> None:
    """Prune spurs, merge junction clusters, dissolve degree-2 nodes, drop short isolated chains."""
    changed = True
    while changed:
        changed = False
        deg = _degrees(g)
        # spurs
        for e in sorted(g.edges.values(), key=lambda e: e.length()):
            if e.id not in g.edges:
                continue
            da, db = deg.get(e.a, 0), deg.get(e.b, 0)
            if {da, db} & {1} and max(da, db) >= 3 and e.a != e.b:
                junction = e.a if da >= 3 else e.b
                if e.length() < SPUR_FACTOR * g.node_half_width(junction) + 2.0:
                    end = e.b if junction == e.a else e.a
                    g.remove_edge(e.id)
                    g.remove_node(end)
                    deg[junction] -= 1
                    changed = True
        # junction clusters
        deg = _degrees(g)
        for e in sorted(g.edges.values(), key=lambda e: e.length()):
            if e.id not in g.edges or e.a == e.b:
                continue
            if deg.get(e.a, 0) >= 3 and deg.get(e.b, 0) >= 3:
                if e.length() < g.node_half_width(e.a) + g.node_half_width(e.b):
                    _contract(g, e)
                    deg = _degrees(g)
                    changed = True
        # degree-2 nodes
        for nid in list(g.nodes):
            inc = g.incident(nid)
            if len(inc) == 2 and g.degree(nid) == 2:
                _dissolve(g, nid, inc)
                changed = True
        # short isolated chains and lone nodes
        deg = _degrees(g)
        for e in list(g.edges.values()):
            if deg.get(e.a, 0) == 1 and deg.get(e.b, 0) == 1 and e.length() < min_length:
                g.remove_edge(e.id)
                changed = True
            elif e.a == e.b and deg.get(e.a, 0) == 2 and e.length() < min_length:
                g.remove_edge(e.id)
                changed = True
        deg = _degrees(g)
        for nid in list(g.nodes):
            if deg.get(nid, 0) == 0:
                g.remove_node(nid)


def _degrees(g: Graph) -> dict[int, int]:
    deg: dict[int, int] = {}
    for e in g.edges.values():
        deg[e.a] = deg.get(e.a, 0) + 1
        deg[e.b] = deg.get(e.b, 0) + 1
    return deg


def _contract(g: Graph, e: Edge) -> None:
    keep, gone = e.a, e.b
    g.nodes[keep].pixels += g.nodes[gone].pixels + [tuple(map(int, p)) for p in e.pixels]
    g.remove_edge(e.id)
    for fid in list(g.adj.get(gone, ())):
        g.reattach(fid, gone, keep)
    g.remove_node(gone)


def _dissolve(g: Graph, nid: int, inc: list[int]) -> None:
    e1, e2 = g.edges[inc[0]], g.edges[inc[1]]
    p1 = e1.pixels if e1.b == nid else e1.pixels[::-1]  # toward the node
    a = e1.a if e1.b == nid else e1.b
    p2 = e2.pixels if e2.a == nid else e2.pixels[::-1]  # away from the node
    b = e2.b if e2.a == nid else e2.a
    npx = np.asarray(g.nodes[nid].pixels, dtype=int).reshape(-1, 2)
    if len(p1):
        order = np.argsort(np.linalg.norm(npx - p1[-1], axis=1))
        npx = npx[order]
    chain = np.concatenate([p1, npx, p2]) if len(p1) or len(p2) else npx
    g.remove_edge(e1.id)
    g.remove_edge(e2.id)
    g.remove_node(nid)
    g.add_edge(a, b, chain)


def _reach(hw: float) -> float:
    """How far (px) along a stroke of half-width ``hw`` its full depth is looked for on either side of a
    neck: a cap reaches full depth a half-width in, another groove's centre lies a half-width beyond."""
    return 2.5 * max(hw, 1.0) + 3.0


def cut_necks(mask: np.ndarray, depth: np.ndarray, half: np.ndarray | None = None) -> np.ndarray:
    """The mask ``(H, W) bool`` with its necks cut: a one-pixel line wherever two strokes' regions meet
    lower than ``NECK_FRACTION`` of the depth each reaches near the meeting.

    The mask is split by a watershed of the depth from its cores (pixels at least ``NECK_FRACTION`` of the
    deepest point within :func:`_reach`); where two regions meet, the pass between them is the deepest
    pixel of the line that parts them. A pass that holds up (a stroke whose depth varies, a shallow groove
    running into a deep one) joins the regions again; a low one (a cap beside another groove's flank, two
    caps that almost meet) stays cut. ``half``: the mask's distance transform, when at hand."""
    mask = np.asarray(mask, dtype=bool)
    d = np.where(mask, np.asarray(depth, dtype=np.float32), 0.0)
    if mask.sum() < 2:
        return mask
    if half is None:
        half = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    r = _reach(float(half.max()))
    ri = int(math.ceil(r))
    local = ndimage.maximum_filter(d, size=2 * ri + 1, mode="nearest")
    core = mask & (d >= NECK_FRACTION * local) & (d > 0)
    eight = np.ones((3, 3), bool)
    markers, n = ndimage.label(core, structure=eight)
    if n < 2:
        return mask
    # only the mask's pieces that hold two cores or more can have a neck
    pieces, n_pieces = ndimage.label(mask, structure=eight)
    first = ndimage.labeled_comprehension(pieces, markers, np.arange(1, n + 1), lambda v: v[0], int, 0)
    shared = np.bincount(first, minlength=n_pieces + 1) >= 2
    shared[0] = False
    if not shared.any():
        return mask
    ws = watershed(-d, markers, mask=shared[pieces], connectivity=2, watershed_line=True)
    line = shared[pieces] & (ws == 0)
    if not line.any():
        return mask
    # the regions each line pixel parts (its 3x3 neighbourhood's labels)
    rr, cc = np.nonzero(line)
    h, w = mask.shape
    pad = np.pad(ws, 1)
    nb = np.stack([pad[1 + dr + rr, 1 + dc + cc] for dr in (-1, 0, 1) for dc in (-1, 0, 1)], axis=1)
    passes: dict[tuple[int, int], list[int]] = {}
    for k in range(len(rr)):
        labs = sorted(set(nb[k][nb[k] > 0].tolist()))
        for x in range(len(labs)):
            for y in range(x + 1, len(labs)):
                passes.setdefault((labs[x], labs[y]), []).append(k)
    parent = list(range(n + 1))

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for (a, b), ks in passes.items():
        ka = np.asarray(ks)
        top = float(d[rr[ka], cc[ka]].max())
        r0, r1 = max(0, int(rr[ka].min()) - ri), min(h, int(rr[ka].max()) + ri + 1)
        c0, c1 = max(0, int(cc[ka].min()) - ri), min(w, int(cc[ka].max()) + ri + 1)
        win, dw = ws[r0:r1, c0:c1], d[r0:r1, c0:c1]
        near = min(float(dw[win == a].max(initial=0.0)), float(dw[win == b].max(initial=0.0)))
        if top >= NECK_FRACTION * near:
            parent[root(a)] = root(b)
    roots = np.array([root(k) for k in range(n + 1)])
    lab = np.where(nb > 0, roots[nb], 0)
    lo = np.where(lab > 0, lab, n + 1).min(axis=1)
    parts = (lab.max(axis=1) > lo) & (lo <= n)
    out = mask.copy()
    out[rr[parts], cc[parts]] = False
    return out


def _end_depth(g: Graph, nid: int, depth: np.ndarray) -> float:
    """The deepest point of an end node's chain within :func:`_reach` of it."""
    chain = g.edge_chain(g.incident(nid)[0], nid)
    px = np.concatenate([np.asarray(g.nodes[nid].pixels, int).reshape(-1, 2), chain.reshape(-1, 2)])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(px, axis=0), axis=1))])
    px = px[s <= _reach(g.node_half_width(nid))]
    return float(depth[px[:, 0], px[:, 1]].max())


def end_direction(g: Graph, nid: int, reach: float = 6.0) -> np.ndarray:
    """Unit (x, y) direction in which an end node's chain leaves the feature (outward)."""
    eid = g.incident(nid)[0]
    chain = g.edge_chain(eid, nid)
    node = np.asarray(g.nodes[nid].pixels, float).mean(axis=0)
    k = min(len(chain) - 1, max(1, int(reach)))
    if k < 0:
        return np.zeros(2)
    inner = chain[k].astype(float)
    d = node - inner  # (row, col)
    v = np.array([d[1], d[0]])
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def bridge_gaps(g: Graph, depth: np.ndarray | None = None) -> int:
    """Join pairs of ends that face each other across a short gap, where the ``depth`` (when given) holds
    up across it; returns how many were joined."""
    deg = _degrees(g)
    ends = [n for n in g.nodes if deg.get(n, 0) == 1]
    if len(ends) < 2:
        return 0
    pos = {n: g.nodes[n].centroid() for n in ends}
    dirs = {n: end_direction(g, n) for n in ends}
    cos_max = math.cos(math.radians(GAP_ANGLE_DEG))
    pairs = []
    hw_max = max(float(g.half_width.max()), 1.0)
    tree = cKDTree(np.array([pos[n] for n in ends]))
    for i, j in sorted(tree.query_pairs(max(GAP_MIN_PX, GAP_FACTOR * hw_max))):
        a, b = ends[i], ends[j]
        if g.incident(a)[0] == g.incident(b)[0]:
            continue
        d = pos[b] - pos[a]
        dist = float(np.linalg.norm(d))
        lim = max(GAP_MIN_PX, GAP_FACTOR * max(g.node_half_width(a), g.node_half_width(b), 1.0))
        if dist == 0 or dist > lim:
            continue
        u = d / dist
        if dirs[a] @ u >= cos_max and dirs[b] @ (-u) >= cos_max:
            if depth is not None:
                t = np.linspace(0.0, 1.0, int(math.ceil(dist * 2)) + 1)
                xy = pos[a] + t[:, None] * d
                rc = np.clip(np.floor(xy[:, ::-1]).astype(int), 0, np.array(depth.shape) - 1)
                ref = min(_end_depth(g, a, depth), _end_depth(g, b, depth))
                if depth[rc[:, 0], rc[:, 1]].min() < NECK_FRACTION * ref:
                    continue
            pairs.append((dist, a, b))
    used: set[int] = set()
    joined = 0
    for _, a, b in sorted(pairs):
        if a in used or b in used:
            continue
        used |= {a, b}
        pa = np.asarray(g.nodes[a].pixels, float).mean(axis=0)
        pb = np.asarray(g.nodes[b].pixels, float).mean(axis=0)
        n = int(max(abs(pb - pa))) + 1
        line = np.round(pa + np.linspace(0, 1, n + 1)[1:-1, None] * (pb - pa)).astype(int)
        g.add_edge(a, b, line.reshape(-1, 2))
        joined += 1
    return joined
