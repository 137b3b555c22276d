"""Meshes for the renderer: loading (trimesh or pyvista), UVs (file or xatlas), tangent frames, UV scale, curvature.

Conventions
-----------
- UVs are OpenGL texture coordinates: ``u`` right, ``v`` up (``t = v``), one tile is ``[0,1]^2``.
- Tangent frames follow MikkTSpace: per-triangle tangent ``T = dP/du`` and bitangent ``B = dP/dv`` from
  the UV derivatives, accumulated per vertex (weighted by the triangle's angle at the vertex),
  Gram-Schmidt orthogonalized against the vertex normal; ``tangents[:, 3]`` is the handedness sign so
  that ``B = w · cross(N, T)`` (OpenGL green-up: ``B`` points along increasing ``v``).
- ``uv_scale[:, 0]`` / ``uv_scale[:, 1]`` are the world lengths of one texture unit along ``u`` / ``v``
  (``|dP/du|``, ``|dP/dv|``). The renderer maps one texture unit of height to
  ``sqrt(uv_scale[0] * uv_scale[1])`` world units, so a groove keeps its proportions on any mesh.
- ``curvature[:, 0]`` / ``curvature[:, 1]`` are the normal curvatures along ``T`` / ``B`` (1 / world
  length), positive where the surface bends away from its normal (a sphere with outward normals has
  ``+1/R``). They come from a per-vertex least-squares fit of the shape operator ``dN = S dP`` over the
  vertex's edges (Rusinkiewicz-style), computed on the position-welded mesh so UV seams do not matter.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from path_detail.encode.errors import InputError as PathsInputError
from path_detail.encode.kernel.meshes import face_uv_derivatives, weld, xatlas_uv
from path_detail.encode.meshfile import file_uv, read_trimesh

# bad mesh files raise the same one-line error as the encoder's inputs (exit 2 from the CLI)
InputError = PathsInputError


@dataclass
class Material:
    """Blinn-Phong material: linear RGB ``diffuse`` / ``specular`` in [0,1], ``shininess`` > 0."""

    diffuse: tuple[float, float, float] = (0.7, 0.7, 0.7)
    specular: tuple[float, float, float] = (0.1, 0.1, 0.1)
    shininess: float = 24.0


@dataclass
class MeshData:
    """A triangle mesh ready for the GPU. Arrays are per vertex unless noted.

    positions ``(n, 3) float32`` world; normals ``(n, 3) float32`` unit; uvs ``(n, 2) float32``;
    tangents ``(n, 4) float32`` (unit ``T``, handedness ``w = ±1``); uv_scale ``(n, 2) float32``;
    curvature ``(n, 2) float32``; faces ``(m, 3) uint32`` (counter-clockwise seen from the normal side).
    """

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    tangents: np.ndarray
    uv_scale: np.ndarray
    curvature: np.ndarray
    faces: np.ndarray
    uv_source: str = "file"  # "file" or "xatlas"
    charts: int | None = None  # xatlas chart count when uv_source == "xatlas"
    material: Material | None = None  # from the file's material, if any
    source: str = ""
    notes: list[str] = field(default_factory=list)

    @property
    def bounds(self) -> np.ndarray:
        """``(2, 3)`` axis-aligned bounding box."""
        return np.stack([self.positions.min(0), self.positions.max(0)])

    @property
    def centre(self) -> np.ndarray:
        b = self.bounds
        return (b[0] + b[1]) / 2

    @property
    def radius(self) -> float:
        """Bounding radius: half the bounding-box diagonal."""
        b = self.bounds
        return float(np.linalg.norm(b[1] - b[0]) / 2) or 1.0

    def interleaved(self) -> np.ndarray:
        """``(n, 15) float32``: position, normal, uv, tangent, uv_scale, curvature (the vertex layout)."""
        return np.hstack(
            [self.positions, self.normals, self.uvs, self.tangents, self.uv_scale, self.curvature]
        ).astype(np.float32)


#: the vertex layout of :meth:`MeshData.interleaved`, as moderngl attribute formats and names.
VERTEX_FORMAT = "3f 3f 2f 4f 2f 2f"
VERTEX_ATTRIBUTES = ("in_position", "in_normal", "in_uv", "in_tangent", "in_uv_scale", "in_curvature")


def load_mesh(path: str | Path) -> MeshData:
    """Load any surface mesh trimesh or pyvista reads (OBJ, PLY, STL, glTF / GLB, VTK's .vtk / .vtp, ...)
    as one triangle mesh (``path_detail.encode.meshfile.read_trimesh``).

    Scenes and blocks are concatenated into a single mesh. UVs come from the file (VTK data: its texture
    coordinates); a mesh without UVs is parametrized with xatlas (``uv_source == "xatlas"``, ``charts``
    set). Volumes, point clouds and lines raise :class:`InputError` (one line).
    """
    mesh = read_trimesh(path)
    uv = file_uv(mesh)
    data = from_trimesh(mesh, uv=uv)
    data.source = str(path)
    data.material = _material_of(mesh)
    return data


def from_trimesh(mesh: trimesh.Trimesh, uv: np.ndarray | None = None) -> MeshData:
    """Build :class:`MeshData` from a trimesh and optional per-vertex ``uv`` ``(n, 2)``."""
    positions = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    finite = np.isfinite(positions).all(1)
    if not finite.all():
        raise InputError("mesh has non-finite vertex positions")
    normals = np.asarray(mesh.vertex_normals, dtype=np.float64)  # the file's, or trimesh's
    uv_source, charts = "file", None
    if uv is None or not np.isfinite(uv).all():
        positions, faces, uv, normals, charts = _xatlas(positions, faces, normals)
        uv_source = "xatlas"
    uv = np.asarray(uv, dtype=np.float64)
    if normals is None or len(normals) != len(positions):
        normals = vertex_normals(positions, faces)
    # a file's normal that is not finite or of no length: the faces' own there
    bad = ~np.isfinite(normals).all(1) | (np.linalg.norm(np.nan_to_num(normals), axis=1) < 1e-12)
    normals = _normalize(np.where(bad[:, None], vertex_normals(positions, faces), normals) if bad.any()
                         else normals)
    tangents, uv_scale = tangent_frames(positions, normals, uv, faces)
    curvature = vertex_curvature(positions, normals, tangents, faces)
    return MeshData(
        positions=positions.astype(np.float32),
        normals=normals.astype(np.float32),
        uvs=uv.astype(np.float32),
        tangents=tangents.astype(np.float32),
        uv_scale=uv_scale.astype(np.float32),
        curvature=curvature.astype(np.float32),
        faces=faces.astype(np.uint32),
        uv_source=uv_source,
        charts=charts,
    )


def _xatlas(positions: np.ndarray, faces: np.ndarray, normals: np.ndarray | None):
    vmapping, indices, uvs, charts = xatlas_uv(positions, faces)
    new_normals = normals[vmapping] if normals is not None and len(normals) == len(positions) else None
    return positions[vmapping], indices, uvs, new_normals, charts


def _normalize(v: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = n[..., 0] > 1e-20
    out = np.where(ok[..., None], v / np.where(n > 1e-20, n, 1.0), 0.0)
    if fallback is not None:
        out[~ok] = fallback[~ok]
    elif (~ok).any():
        out[~ok] = (0.0, 0.0, 1.0)
    return out


def _face_angles(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(m, 3)`` interior angle of each triangle at each of its corners."""
    p = positions[faces]
    angles = np.zeros(faces.shape, dtype=np.float64)
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        cos = np.einsum("ij,ij->i", _normalize(a), _normalize(b))
        angles[:, k] = np.arccos(np.clip(cos, -1.0, 1.0))
    return angles


def vertex_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Angle-weighted vertex normals ``(n, 3)`` (for meshes whose file has none)."""
    p = positions[faces]
    fn = _normalize(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
    w = _face_angles(positions, faces)
    acc = np.zeros_like(positions)
    for k in range(3):
        np.add.at(acc, faces[:, k], fn * w[:, k : k + 1])
    return _normalize(acc)


def tangent_frames(
    positions: np.ndarray, normals: np.ndarray, uv: np.ndarray, faces: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """MikkTSpace-style tangents ``(n, 4)`` (unit ``T``, sign ``w``) and UV scale ``(n, 2)``.

    Per triangle, ``T = dP/du`` and ``B = dP/dv`` solve ``[e1 e2] = [T B] [[du1 du2], [dv1 dv2]]``;
    their directions are accumulated per vertex with the corner angle as weight, their lengths (world
    length per texture unit) averaged with the triangle area as weight. Triangles with a degenerate UV
    mapping are skipped; a vertex without any valid triangle gets an arbitrary frame and scale 1.
    """
    p = positions[faces]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    tan, bit, ok = face_uv_derivatives(positions, faces, uv)
    valid = ok & (area > 1e-20)
    tan, bit = np.where(valid[:, None], tan, 0.0), np.where(valid[:, None], bit, 0.0)
    tan_len, bit_len = np.linalg.norm(tan, axis=1), np.linalg.norm(bit, axis=1)
    w = _face_angles(positions, faces) * valid[:, None]
    acc_t = np.zeros_like(positions)
    acc_b = np.zeros_like(positions)
    acc_s = np.zeros((len(positions), 2))
    acc_a = np.zeros(len(positions))
    tn, bn = _normalize(tan), _normalize(bit)
    for k in range(3):
        np.add.at(acc_t, faces[:, k], tn * w[:, k : k + 1])
        np.add.at(acc_b, faces[:, k], bn * w[:, k : k + 1])
        np.add.at(acc_s, faces[:, k], np.stack([tan_len, bit_len], 1) * (area * valid)[:, None])
        np.add.at(acc_a, faces[:, k], area * valid)
    n = normals
    # Gram-Schmidt against the normal; fall back to the bitangent's frame, then to any perpendicular
    t_ortho = acc_t - n * np.einsum("ij,ij->i", n, acc_t)[:, None]
    b_ortho = acc_b - n * np.einsum("ij,ij->i", n, acc_b)[:, None]
    any_perp = np.cross(n, np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
    from_b = np.cross(b_ortho, n)
    fallback = np.where((np.linalg.norm(from_b, axis=1) > 1e-12)[:, None], from_b, any_perp)
    t_unit = _normalize(t_ortho, _normalize(fallback))
    sign = np.where(np.einsum("ij,ij->i", np.cross(n, t_unit), acc_b) < 0.0, -1.0, 1.0)
    scale = np.where(acc_a[:, None] > 0, acc_s / np.where(acc_a > 0, acc_a, 1.0)[:, None], 1.0)
    scale = np.where(scale > 1e-12, scale, 1.0)
    return np.hstack([t_unit, sign[:, None]]), scale


def vertex_curvature(
    positions: np.ndarray, normals: np.ndarray, tangents: np.ndarray, faces: np.ndarray
) -> np.ndarray:
    """Normal curvature along ``T`` and ``B`` per vertex, ``(n, 2)``, 1 / world length (see module notes)."""
    # one position for the copies a UV seam makes (within 1e-7 of the mesh's extent)
    rep = weld(positions, (float(np.ptp(positions, axis=0).max()) or 1.0) * 1e-7)
    f = rep[faces]
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    edges = edges[edges[:, 0] != edges[:, 1]]
    # welded normal: the average over the copies of a position
    n_acc = np.zeros_like(normals)
    np.add.at(n_acc, rep, normals)
    n_w = _normalize(n_acc)
    curvature = np.zeros((len(positions), 2))
    # fit per welded position, then read in each copy's own frame (copies may differ in frame)
    t = tangents[:, :3]
    b = np.cross(normals, t) * tangents[:, 3:4]
    both = np.concatenate([edges, edges[:, ::-1]])
    src, dst = both[:, 0], both[:, 1]
    e = positions[dst] - positions[src]
    dn = n_w[dst] - n_w[src]
    # accumulate outer products in world space (3x3), project into each vertex's frame afterwards
    ee = np.zeros((len(positions), 3, 3))
    ne = np.zeros((len(positions), 3, 3))
    np.add.at(ee, src, e[:, :, None] * e[:, None, :])
    np.add.at(ne, src, dn[:, :, None] * e[:, None, :])
    ee, ne = ee[rep], ne[rep]
    frame = np.stack([t, b], axis=1)  # (n, 2, 3)
    a = frame @ ee @ frame.transpose(0, 2, 1)  # (n, 2, 2): sum e e^T in the tangent plane
    c = frame @ ne @ frame.transpose(0, 2, 1)  # sum dn e^T
    det = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    ok = np.abs(det) > 1e-18 * np.maximum(1.0, np.abs(a).sum((1, 2))) ** 2
    inv = np.zeros_like(a)
    inv[:, 0, 0], inv[:, 1, 1] = a[:, 1, 1], a[:, 0, 0]
    inv[:, 0, 1], inv[:, 1, 0] = -a[:, 0, 1], -a[:, 1, 0]
    inv /= np.where(ok, det, 1.0)[:, None, None]
    s = c @ inv
    s = 0.5 * (s + s.transpose(0, 2, 1))
    curvature[:, 0] = np.where(ok, s[:, 0, 0], 0.0)
    curvature[:, 1] = np.where(ok, s[:, 1, 1], 0.0)
    return np.nan_to_num(curvature)


def _material_of(mesh: trimesh.Trimesh) -> Material | None:
    """The file's material as Blinn-Phong (MTL ``Kd``/``Ks``/``Ns`` exactly; glTF PBR approximated); None for
    files read through pyvista (VTK data carries no material)."""
    mat = getattr(mesh.visual, "material", None)
    if mat is None or mesh.metadata.get("reader") == "pyvista":
        return None

    def rgb(value, default):
        if value is None:
            return default
        arr = np.asarray(value, dtype=np.float64).reshape(-1)[:3]
        if arr.size < 3 or not np.isfinite(arr).all():
            return default
        if arr.max() > 1.0:
            arr = arr / 255.0
        return tuple(float(x) for x in np.clip(arr, 0.0, 1.0))

    kwargs = getattr(mat, "kwargs", None) or {}
    if "kd" in kwargs or getattr(mat, "diffuse", None) is not None:
        kd = rgb(kwargs.get("kd", getattr(mat, "diffuse", None)), Material.diffuse)
        ks = rgb(kwargs.get("ks", getattr(mat, "specular", None)), Material.specular)
        ns = kwargs.get("ns", getattr(mat, "glossiness", None))
        ns = float(np.asarray(ns).reshape(-1)[0]) if ns is not None else Material.shininess
        return Material(kd, ks, max(ns, 1.0))
    if getattr(mat, "baseColorFactor", None) is not None:
        kd = rgb(mat.baseColorFactor, Material.diffuse)
        rough = float(mat.roughnessFactor) if getattr(mat, "roughnessFactor", None) is not None else 0.5
        return Material(kd, (0.04, 0.04, 0.04), max(2.0 / max(rough, 0.05) ** 4 - 2.0, 1.0))
    return None
