"""The geometry baseline: the relief height map tessellated into a displaced mesh, rendered with VTK.

Intended CLI: ``path-detail render model.obj --compare geometry512`` (see ``render/compare.py``).

VTK (pyvista) and moderngl in one process disturb each other's EGL state (``DESIGN.md``), so the VTK
render runs in its own process: ``python -m path_detail.render.geometry_baseline IN.npz OUT.npz``.
:func:`render_geometry` builds the mesh here (numpy + trimesh, no GL), hands it over in an ``.npz``, and
reads back the image and the median ms/frame. When VTK cannot render off-screen on the machine, it raises
:class:`GeometryUnavailable` with one line saying why (the bench then skips the method).

The mesh: every triangle of the base mesh subdivided (midpoints; UVs, normals and UV scales interpolated)
until its UV edges are at most ``1 / density``, each vertex moved along its normal by
``(h(uv) − h_top) · sqrt(su · sv)`` (``h`` bilinear in the height map, the path renderer's height scale),
coloured by the diffuse colour of its material, flat normals recomputed by VTK (smooth shading off).
VTK lights it with one directional light of the same direction (Phong, no shadows), so it is the
"real geometry" reference of memory and time, and of silhouettes, not of shading.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .camera import Camera, direction, look_at
from .mesh import MeshData
from .relief import ReliefMaps

#: seconds the VTK subprocess may take
TIMEOUT = 300
#: most triangles the baseline builds
MAX_TRIANGLES = 8_000_000


class GeometryUnavailable(RuntimeError):
    """VTK cannot render off-screen here (one line)."""


@dataclass
class GeometryResult:
    """``color`` ``(H, W, 3) float32`` linear; ``ms`` median ms/frame in VTK; ``triangles``; ``nbytes`` of
    the vertex (position + normal + colour, float32) and index (uint32) buffers."""

    color: np.ndarray
    ms: float
    triangles: int
    nbytes: int
    renderer: str = ""


def _bilinear(height: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Height at ``uv`` ``(n, 2)`` (v up; texel centres at ``(i + 0.5) / R``), 0 outside the tile."""
    r, c = height.shape
    x = uv[:, 0] * c - 0.5
    y = (1.0 - uv[:, 1]) * r - 0.5
    x0 = np.clip(np.floor(x).astype(int), 0, c - 1)
    y0 = np.clip(np.floor(y).astype(int), 0, r - 1)
    x1, y1 = np.clip(x0 + 1, 0, c - 1), np.clip(y0 + 1, 0, r - 1)
    fx, fy = np.clip(x - x0, 0, 1), np.clip(y - y0, 0, 1)
    h = (height[y0, x0] * (1 - fx) * (1 - fy) + height[y0, x1] * fx * (1 - fy)
         + height[y1, x0] * (1 - fx) * fy + height[y1, x1] * fx * fy)
    inside = (uv >= 0).all(1) & (uv <= 1).all(1)
    return np.where(inside, h, 0.0)


def displaced_mesh(mesh: MeshData, maps: ReliefMaps, density: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(points (n, 3) float32, faces (m, 3) int64, colours (n, 3) float32 linear)`` of the displaced mesh."""
    import trimesh.remesh

    v = mesh.positions.astype(np.float64)
    f = mesh.faces.astype(np.int64)
    attrs = {"uv": mesh.uvs.astype(np.float64), "normal": mesh.normals.astype(np.float64),
             "scale": mesh.uv_scale.astype(np.float64)}
    limit = 1.0 / density
    for _ in range(16):
        uv = attrs["uv"][f]
        edge = np.max(np.linalg.norm(uv - np.roll(uv, 1, axis=1), axis=2), axis=1)
        big = np.nonzero(edge > limit * 1.0001)[0]
        if len(big) == 0:
            break
        if len(f) + 3 * len(big) > MAX_TRIANGLES:
            raise GeometryUnavailable(f"density {density}: more than {MAX_TRIANGLES} triangles")
        v, f, attrs = trimesh.remesh.subdivide(v, f, face_index=big, vertex_attributes=attrs)
    uv, n, s = attrs["uv"], attrs["normal"], attrs["scale"]
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    h = _bilinear(maps.height, uv)
    p = v + n * ((h - maps.h_top) * np.sqrt(s[:, 0] * s[:, 1]))[:, None]
    # material of the nearest texel
    r = maps.resolution
    ix = np.clip((uv[:, 0] * r).astype(int), 0, r - 1)
    iy = np.clip(((1.0 - uv[:, 1]) * r).astype(int), 0, r - 1)
    mat = maps.material[iy, ix]
    table = np.array([m.diffuse for m in maps.materials] or [(0.7, 0.7, 0.7)], dtype=np.float64)
    colours = table[np.clip(mat, 0, len(table) - 1)]
    return p.astype(np.float32), f, colours.astype(np.float32)


def render_geometry(mesh: MeshData, maps: ReliefMaps, camera: Camera, light: tuple[float, float],
                    density: int, frames: int = 5, warmup: int = 1,
                    background: tuple[float, float, float] = (0.02, 0.02, 0.025)) -> GeometryResult:
    """Build the displaced mesh at ``density`` and render it with VTK in a subprocess."""
    points, faces, colours = displaced_mesh(mesh, maps, density)
    up = np.linalg.inv(look_at(camera.eye, camera.target))[:3, 1]
    job = {"size": [camera.width, camera.height], "eye": camera.eye.tolist(), "target": camera.target.tolist(),
           "up": up.tolist(), "fov": camera.fov, "near": camera.near, "far": camera.far,
           "light": direction(*light).tolist(), "frames": frames, "warmup": warmup,
           "background": list(background)}
    with tempfile.TemporaryDirectory(prefix="path-detail-geom-") as tmp:
        src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(src, points=points, faces=faces, colours=colours, job=json.dumps(job))
        try:
            proc = subprocess.run([sys.executable, "-m", "path_detail.render.geometry_baseline", str(src), str(dst)],
                                  capture_output=True, text=True, timeout=TIMEOUT)
        except subprocess.TimeoutExpired as exc:
            raise GeometryUnavailable(f"VTK render took longer than {TIMEOUT} s") from exc
        if proc.returncode != 0 or not dst.is_file():
            lines = [ln for ln in (proc.stderr or "").splitlines() if ln.strip() and "WARN" not in ln]
            why = lines[-1].strip() if lines else f"exit code {proc.returncode}"
            raise GeometryUnavailable(f"VTK cannot render off-screen here ({why})")
        with np.load(dst) as z:
            img = z["image"].astype(np.float32) / 255.0
            ms = float(z["ms"])
            renderer = str(z["renderer"])
    from .image import srgb_to_linear

    # VTK shades in display space: its 8-bit output is taken as sRGB
    color = srgb_to_linear(img).astype(np.float32)
    nbytes = points.nbytes * 3 + faces.shape[0] * 3 * 4  # position + normal + colour float32, uint32 indices
    return GeometryResult(color, ms, int(len(faces)), int(nbytes), renderer)


def _vtk_main(src: str, dst: str) -> int:
    """The subprocess: render the mesh in ``src`` with pyvista off-screen, write the image and timing."""
    import statistics
    import time

    import pyvista as pv

    from .image import linear_to_srgb

    pv.OFF_SCREEN = True
    with np.load(src) as z:
        points, faces, colours = z["points"], z["faces"], z["colours"]
        job = json.loads(str(z["job"]))
    w, h = job["size"]
    cells = np.hstack([np.full((len(faces), 1), 3, dtype=np.int64), faces]).ravel()
    poly = pv.PolyData(points.astype(np.float64), cells)
    # colours are linear: VTK shades in display space, so give it sRGB colours
    poly.point_data["rgb"] = np.round(linear_to_srgb(colours) * 255).astype(np.uint8)
    p = pv.Plotter(off_screen=True, window_size=(w, h), lighting="none")
    p.set_background(tuple(float(c) for c in linear_to_srgb(np.array(job["background"]))))
    p.add_mesh(poly, scalars="rgb", rgb=True, smooth_shading=False, ambient=0.1, diffuse=0.9,
               specular=0.05, specular_power=16.0)
    target = np.array(job["target"])
    light = pv.Light(position=tuple(target + np.array(job["light"])), focal_point=tuple(target),
                     light_type="scene light")
    light.positional = False
    p.add_light(light)
    p.camera.position = tuple(job["eye"])
    p.camera.focal_point = tuple(job["target"])
    p.camera.up = tuple(job["up"])
    p.camera.view_angle = float(job["fov"])
    p.camera.clipping_range = (float(job["near"]), float(job["far"]))
    win = p.ren_win
    p.render()
    for _ in range(int(job["warmup"])):
        win.Render()
    times = []
    for _ in range(int(job["frames"])):
        p.renderer.Modified()
        t0 = time.perf_counter()
        win.Render()  # synchronous: VTK swaps (and on EGL finishes) before returning
        times.append((time.perf_counter() - t0) * 1e3)
    img = p.screenshot(return_img=True)
    info = p.ren_win.ReportCapabilities().splitlines()
    renderer = next((ln.split(":", 1)[1].strip() for ln in info if "OpenGL renderer" in ln), type(p.ren_win).__name__)
    p.close()
    np.savez(dst, image=np.asarray(img)[..., :3].astype(np.uint8), ms=statistics.median(times), renderer=renderer)
    return 0


if __name__ == "__main__":
    raise SystemExit(_vtk_main(sys.argv[1], sys.argv[2]))
