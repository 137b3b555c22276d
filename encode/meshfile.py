"""Reading a mesh file: shared by world-space paths (``encode --mesh``) and the renderer, so both see the same
triangles (and, for a mesh without UVs, the same xatlas atlas: ``encode.kernel.meshes.xatlas_uv``).

Files whose format trimesh reads (OBJ, PLY, STL, OFF, glTF/GLB, ...) are read with trimesh; every other
one with pyvista (VTK's readers: legacy ``.vtk``, ``.vtp``, ``.vtu``, ``.vts``, ``.vtm``, ...). Both give
one triangle mesh with the file's texture coordinates where it has them (for VTK data: the active texture
coordinates, else a two-component point array named like ``Texture Coordinates``, ``TCoords`` or ``UV``)
and its point normals where it has them. Surfaces only: a file holding a volume (cells of dimension 3),
only a point cloud or only lines is refused with one line saying so; polygons, triangle strips and the
2D cells of other VTK datasets are triangulated. Reading VTK files does not disturb the renderer's
OpenGL context (only a VTK *render* does; ``tests/render/test_render_mesh.py`` holds that).
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import numpy as np
import trimesh

from .paths import InputError

#: point-array names taken as texture coordinates (lower case, spaces/underscores/dashes removed)
UV_ARRAY_NAMES = ("texturecoordinates", "texturecoords", "tcoords", "texcoords", "texcoord", "uv", "uvs", "st")


def _oneline(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _suffix(path: Path) -> str:
    return path.suffix.lower().lstrip(".")


def trimesh_formats() -> set[str]:
    """Suffixes (lower case, no dot) that trimesh reads; every other suffix goes to pyvista."""
    return {f for f in trimesh.available_formats() if "." not in f} - {"xyz"}


def read_trimesh(path: str | Path) -> trimesh.Trimesh:
    """One triangle mesh from any surface file trimesh or pyvista reads (scenes and blocks are
    concatenated). Raises InputError (one line) for unreadable files, volumes, point clouds and lines."""
    path = Path(path)
    if not path.is_file():
        raise InputError.at(path, "no such mesh file")
    if _suffix(path) in trimesh_formats():
        return _read_with_trimesh(path)
    return _read_with_pyvista(path)


def _read_with_trimesh(path: Path) -> trimesh.Trimesh:
    try:
        scene = trimesh.load_scene(path, process=False)
        geometry = _placed(scene)
    except Exception as exc:  # trimesh raises many kinds for a broken file
        raise InputError.at(path, f"cannot read mesh ({_oneline(exc)})") from exc
    meshes = [g for g in geometry if isinstance(g, trimesh.Trimesh) and len(g.faces) > 0]
    if not meshes:
        points = sum(len(getattr(g, "vertices", ())) for g in geometry)
        if any(isinstance(g, trimesh.path.path.Path) for g in geometry):
            raise InputError.at(path, "only lines, no surface to render on (a mesh needs faces)")
        if points:
            raise InputError(f"{path}: {points} points and no faces (a point cloud or lines): no surface "
                             "to render on", location=path)
        raise InputError.at(path, "no triangles in the file")
    return meshes[0] if len(meshes) == 1 else trimesh.util.concatenate(meshes)


def _placed(scene: trimesh.Scene) -> list:
    """Every geometry of ``scene`` moved to where its nodes place it, as ``Scene.dump`` does, but keeping
    the file's vertex normals (turned with the node's transform): ``dump`` copies each mesh without its
    cache, so it recomputes them from the faces, split along every UV seam, which creases the shading of
    a smooth mesh there (the sample sphere showed a step of 5% in brightness down its seam)."""
    placed = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        g = scene.geometry.get(name)
        if g is None:
            continue
        moved = g.copy(include_cache=True) if isinstance(g, trimesh.Trimesh) else g.copy()
        moved.apply_transform(transform)
        placed.append(moved)
    return placed


@contextlib.contextmanager
def _quiet_vtk():
    """VTK prints its readers' errors to stderr: keep them in (pyvista raises on a failed read)."""
    import pyvista as pv
    from vtkmodules.vtkCommonCore import vtkObject

    shown = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()
    try:
        with pv.vtk_verbosity("off"), pv.VtkErrorCatcher(raise_errors=False, send_to_logging=False):
            yield pv
    finally:
        vtkObject.SetGlobalWarningDisplay(shown)


def _read_with_pyvista(path: Path) -> trimesh.Trimesh:
    try:
        with _quiet_vtk() as pv:
            try:
                data = pv.read(path)
            except Exception as exc:
                raise InputError.at(path, f"cannot read mesh ({_oneline(exc)})") from exc
            return _surface_of(pv, data, path)
    except ImportError as exc:
        raise InputError.at(path, f"reading .{_suffix(path)} needs pyvista ({_oneline(exc)})") from exc


def _surface_of(pv, data, path: Path) -> trimesh.Trimesh:
    """The triangles of a pyvista dataset, with its texture coordinates and normals (module notes)."""
    if isinstance(data, pv.MultiBlock):
        data = data.combine() if data.n_blocks else None
    if data is None or not isinstance(data, pv.DataSet) or data.n_points == 0:
        raise InputError.at(path, "no triangles in the file")
    if not isinstance(data, pv.PolyData):
        try:
            from vtkmodules.vtkCommonDataModel import vtkCellTypeUtilities as cell_types  # VTK >= 9.6
        except ImportError:
            from vtkmodules.vtkCommonDataModel import vtkCellTypes as cell_types

        volume = [int(t) for t in data.distinct_cell_types if cell_types.GetDimension(int(t)) == 3]
        if volume:
            types = np.asarray(getattr(data, "celltypes", []))
            cells = f"{int(np.isin(types, volume).sum())} 3D cells" if types.size else "3D cells"
            raise InputError(f"{path}: a volume mesh ({cells} of {data.n_cells}): render its surface "
                             "instead (e.g. pyvista's extract_surface(), saved as .vtp)", location=path)
        from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter

        surface = vtkDataSetSurfaceFilter()
        surface.SetInputData(data)
        surface.Update()
        data = pv.wrap(surface.GetOutput())
    if np.asarray(data.faces).size + np.asarray(data.strips).size == 0:
        if data.n_lines:
            n = int(data.n_lines)
            raise InputError.at(path, f"only lines ({n} polyline{'s' if n != 1 else ''}), no surface to render on")
        raise InputError.at(path, f"a point cloud ({data.n_points} points, no faces): no surface to render on")
    tri = data.triangulate(pass_lines=False, pass_verts=False)
    corners = np.asarray(tri.regular_faces, dtype=np.int64).reshape(-1)
    used, inverse = np.unique(corners, return_inverse=True)
    faces = inverse.reshape(-1, 3)
    points = np.asarray(tri.points, dtype=np.float64)[used]
    normals = _point_array(tri, tri.point_data.active_normals, 3)
    uv = _texture_coordinates(tri)
    mesh = trimesh.Trimesh(points, faces, vertex_normals=normals[used] if normals is not None else None,
                           process=False)
    if uv is not None:
        mesh.visual = trimesh.visual.TextureVisuals(uv=uv[used])
    mesh.metadata["reader"] = "pyvista"  # the file carries no material
    return mesh


def _point_array(data, array, components: int) -> np.ndarray | None:
    if array is None:
        return None
    a = np.asarray(array, dtype=np.float64)
    if a.ndim != 2 or a.shape != (data.n_points, components) or not np.isfinite(a).all():
        return None
    return a


def _texture_coordinates(data) -> np.ndarray | None:
    """``(n, 2)`` texture coordinates of a pyvista dataset, or None (module notes)."""
    uv = _point_array(data, data.active_texture_coordinates, 2)
    if uv is not None:
        return uv
    for name in data.point_data.keys():
        if re.sub(r"[\s_\-]", "", name.lower()) in UV_ARRAY_NAMES:
            uv = _point_array(data, data.point_data[name], 2)
            if uv is not None:
                return uv
    return None


def file_uv(mesh: trimesh.Trimesh) -> np.ndarray | None:
    """The per-vertex UVs of the file, or None when it has none (or they are unusable)."""
    uv = getattr(mesh.visual, "uv", None)
    if uv is None or len(uv) != len(mesh.vertices) or not np.isfinite(uv).all():
        return None
    return np.asarray(uv, dtype=np.float64)
