"""Reading a mesh file and giving it UVs: shared by world-space paths (``encode --mesh``) and the renderer,
so both see the same triangles and, for a mesh without UVs, the same xatlas atlas."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from .paths import InputError


def read_trimesh(path: str | Path) -> trimesh.Trimesh:
    """One triangle mesh from any file trimesh reads (scenes are concatenated). Raises InputError."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such mesh file")
    try:
        mesh = trimesh.load_mesh(path, process=False)
    except Exception as exc:  # trimesh raises many kinds for a broken file
        raise InputError(f"{path}: cannot read mesh ({' '.join(str(exc).split()) or type(exc).__name__})") from exc
    if isinstance(mesh, trimesh.Scene):
        mesh = mesh.to_mesh()
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError(f"{path}: no triangles in the file")
    return mesh


def file_uv(mesh: trimesh.Trimesh) -> np.ndarray | None:
    """The per-vertex UVs of the file, or None when it has none (or they are unusable)."""
    uv = getattr(mesh.visual, "uv", None)
    if uv is None or len(uv) != len(mesh.vertices) or not np.isfinite(uv).all():
        return None
    return np.asarray(uv, dtype=np.float64)


def xatlas_uv(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Parametrize with xatlas: ``(vertex mapping into the input, faces, uv (n, 2), chart count)``."""
    import xatlas

    atlas = xatlas.Atlas()
    atlas.add_mesh(np.asarray(positions, dtype=np.float32), np.asarray(faces, dtype=np.uint32))
    atlas.generate()
    vmapping, indices, uvs = atlas[0]
    return (np.asarray(vmapping, dtype=np.int64), np.asarray(indices, dtype=np.int64),
            np.asarray(uvs, dtype=np.float64), int(atlas.chart_count))
