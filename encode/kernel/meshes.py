"""Mesh helpers shared by the renderer (``render/mesh.py``) and world-space paths (``encode/worldpaths.py``).

Arrays: ``positions`` ``(n, 3)`` float64, ``faces`` ``(m, 3)`` int, ``uvs`` ``(n, 2)`` (OpenGL texture
coordinates, ``v`` up). Reading a file is ``encode/meshfile.py``'s (one reader for both).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def weld(positions: np.ndarray, radius: float) -> np.ndarray:
    """Representative vertex ``(n,)`` of each vertex: the lowest index among those joined to it by chains
    of vertices within ``radius`` of each other (the copies of a position that UV seams make)."""
    n = len(positions)
    pairs = cKDTree(positions).query_pairs(max(radius, 1e-300), output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n)
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(g, directed=False)
    first = np.full(label.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n))
    return first[label]


def face_uv_derivatives(positions: np.ndarray, faces: np.ndarray,
                        uvs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(dP/du, dP/dv, ok)`` per face: ``(m, 3)``, ``(m, 3)``, ``(m,)`` bool. They solve
    ``[e1 e2] = [dP/du dP/dv] [[du1 du2], [dv1 dv2]]`` for the face's edges from its first corner; ``ok``
    is False where the UV triangle is degenerate (|det| <= 1e-14), and both are zero there."""
    p, t = positions[faces], uvs[faces]
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    d1, d2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-14
    r = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)[:, None]
    dpdu = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r
    dpdv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r
    return dpdu, dpdv, ok


def face_uv_scale(positions: np.ndarray, faces: np.ndarray, uvs: np.ndarray) -> np.ndarray:
    """World length per texture unit of each face, ``sqrt(|dP/du| |dP/dv|)`` ``(m,)`` (NaN: degenerate UVs)."""
    dpdu, dpdv, ok = face_uv_derivatives(positions, faces, uvs)
    s = np.sqrt(np.linalg.norm(dpdu, axis=1) * np.linalg.norm(dpdv, axis=1))
    return np.where(ok & (s > 0), s, np.nan)


def xatlas_uv(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Parametrize with xatlas: ``(vertex mapping into the input, faces, uv (n, 2), chart count)``."""
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(np.asarray(positions, dtype=np.float32), np.asarray(faces, dtype=np.uint32))
    atlas.generate()
    vmapping, indices, uvs = atlas[0]
    return (np.asarray(vmapping, dtype=np.int64), np.asarray(indices, dtype=np.int64),
            np.asarray(uvs, dtype=np.float64), int(atlas.chart_count))
