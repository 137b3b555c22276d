"""Where ``--aa``'s outline resolve can change a pixel (``render/renderer.py``, ``shaders/resolve.glsl``).

The resolve gives each of a pixel's coverage samples the colour of the pixel centre on its surface and
UV chart. A pixel that no outline edge crosses keeps its own colour and AOVs: all its samples and its
centre lie on one surface, in one chart. The outline edges, per view: the mesh's boundary edges in
index space — open borders, and the UV seams, where a vertex is split because its UV (or normal) differs
between faces — and its silhouette edges, between a face turned towards the eye and one turned away.
So are the lines where the camera's near and far planes cut the mesh (:func:`section_quads`). (Not the
line where a mesh passes through itself: it lies on no edge.) The renderer
marks the pixels within :data:`MARK_RADIUS` of them in a depth buffer (a screen-space quad per edge or
section) and runs the resolve only there: on llvmpipe a depth test that fails for a
whole block of fragments skips its program, and the other pixels are copied.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: pixels (from the edge's line) marked for the resolve: a pixel whose square the edge crosses has its
#: centre within 0.71 px of it, and its samples lie within the square
MARK_RADIUS = 1.5


@dataclass(frozen=True)
class MeshEdges:
    """The unique edges of a triangle mesh in index space: ``pairs`` ``(E, 2)`` vertex indices, ``faces``
    ``(E, 2)`` the faces on either side (``-1`` where only one face has the edge: a boundary), ``many``
    ``(E,)`` whether more than two faces share it (non-manifold: always an outline edge)."""

    pairs: np.ndarray
    faces: np.ndarray
    many: np.ndarray


def mesh_edges(faces: np.ndarray) -> MeshEdges:
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    ends = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(len(f)), 3)
    order = np.lexsort((ends[:, 1], ends[:, 0]))
    ends, owner = ends[order], owner[order]
    if not len(ends):
        empty = np.zeros((0, 2), np.int64)
        return MeshEdges(empty, empty.copy(), np.zeros(0, bool))
    start = np.concatenate([[True], np.any(ends[1:] != ends[:-1], axis=1)])
    first = np.nonzero(start)[0]
    count = np.diff(np.concatenate([first, [len(ends)]]))
    second = np.where(count >= 2, owner[np.minimum(first + 1, len(owner) - 1)], -1)
    return MeshEdges(ends[first], np.stack([owner[first], second], axis=1), count > 2)


def outline_edges(positions: np.ndarray, faces: np.ndarray, edges: MeshEdges, eye: np.ndarray) -> np.ndarray:
    """The vertex pairs ``(K, 2)`` of the outline edges seen from ``eye``: boundary (and non-manifold)
    edges, and silhouette edges (one face towards the eye, the other away)."""
    p = np.asarray(positions, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    normal = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    towards = (normal * (np.asarray(eye, dtype=np.float64) - p[f[:, 0]])).sum(axis=1) > 0.0
    a, b = edges.faces[:, 0], edges.faces[:, 1]
    boundary = (b < 0) | edges.many
    silhouette = ~boundary & (towards[a] != towards[np.maximum(b, 0)])
    return edges.pairs[boundary | silhouette]


def _clip(positions: np.ndarray, view_projection: np.ndarray) -> np.ndarray:
    p = np.asarray(positions, dtype=np.float64)
    return np.c_[p, np.ones(len(p))] @ np.asarray(view_projection, dtype=np.float64).T


def edge_quads(positions: np.ndarray, pairs: np.ndarray, view_projection: np.ndarray, size: tuple[int, int],
               radius: float = MARK_RADIUS) -> np.ndarray:
    """Two triangles per edge, ``(6 K, 2) float32`` normalized device coordinates: the edge's projection
    (clipped at the near plane) widened by ``radius`` pixels on every side."""
    if not len(pairs):
        return np.zeros((0, 2), np.float32)
    clip = _clip(positions, view_projection)
    c0, c1 = clip[pairs[:, 0]], clip[pairs[:, 1]]
    # the near plane (z = -w in clip space): keep the part of each edge in front of it
    d0, d1 = c0[:, 2] + c0[:, 3], c1[:, 2] + c1[:, 3]
    keep = (d0 > 0) | (d1 > 0)
    c0, c1, d0, d1 = c0[keep], c1[keep], d0[keep], d1[keep]
    crossing = d0 * d1 < 0
    t = np.where(crossing, d0 / np.where(crossing, d0 - d1, 1.0), 0.0)
    cut = c0 + t[:, None] * (c1 - c0)
    c0 = np.where((d0 < 0)[:, None], cut, c0)
    c1 = np.where((d1 < 0)[:, None], cut, c1)
    return _segment_quads(c0, c1, size, radius)


def section_quads(positions: np.ndarray, faces: np.ndarray, view_projection: np.ndarray, size: tuple[int, int],
                  radius: float = MARK_RADIUS) -> np.ndarray:
    """The quads (as :func:`edge_quads`) of where the camera's near and far planes cut the mesh: the
    outline a clipping plane draws across its faces (a point on either plane has w = near or far > 0)."""
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if not len(f):
        return np.zeros((0, 2), np.float32)
    clip = _clip(positions, view_projection)
    out = []
    for sign in (1.0, -1.0):  # z + w = 0 (near), w - z = 0 (far)
        g = clip[:, 3] + sign * clip[:, 2]
        ends = []
        for a, b in ((0, 1), (1, 2), (2, 0)):
            ga, gb = g[f[:, a]], g[f[:, b]]
            cross = (ga < 0) != (gb < 0)
            t = np.where(cross, ga / np.where(cross, ga - gb, 1.0), 0.0)
            ends.append((cross, clip[f[:, a]] + t[:, None] * (clip[f[:, b]] - clip[f[:, a]])))
        cut = sum(e[0].astype(int) for e in ends) == 2  # the faces the plane cuts: two edges cross it
        if not cut.any():
            continue
        pts = np.stack([e[1] for e in ends], axis=1)[cut]          # (K, 3, 4)
        which = np.stack([e[0] for e in ends], axis=1)[cut]        # (K, 3): the two crossing edges
        order = np.argsort(~which, axis=1, kind="stable")[:, :2]
        rows = np.arange(len(pts))[:, None]
        seg = pts[rows, order]                                     # (K, 2, 4)
        out.append(_segment_quads(seg[:, 0], seg[:, 1], size, radius))
    return np.concatenate(out) if out else np.zeros((0, 2), np.float32)


def _segment_quads(c0: np.ndarray, c1: np.ndarray, size: tuple[int, int], radius: float) -> np.ndarray:
    """Screen-space quads around clip-space segments whose ends have w > 0."""
    if not len(c0):
        return np.zeros((0, 2), np.float32)
    w = np.maximum(np.stack([c0[:, 3], c1[:, 3]], axis=1), 1e-12)
    half = 0.5 * np.asarray(size, dtype=np.float64)
    s0 = (c0[:, :2] / w[:, :1] + 1.0) * half
    s1 = (c1[:, :2] / w[:, 1:] + 1.0) * half
    along = s1 - s0
    length = np.linalg.norm(along, axis=1, keepdims=True)
    along = np.where(length > 1e-9, along / np.maximum(length, 1e-12), np.array([[1.0, 0.0]]))
    across = np.stack([-along[:, 1], along[:, 0]], axis=1)
    a0, a1 = s0 - radius * along, s1 + radius * along
    corners = [a0 - radius * across, a0 + radius * across, a1 + radius * across, a1 - radius * across]
    tri = np.stack([corners[0], corners[1], corners[2], corners[0], corners[2], corners[3]], axis=1)
    return (tri / half - 1.0).reshape(-1, 2).astype(np.float32)
