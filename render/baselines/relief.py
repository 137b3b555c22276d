"""Relief mapping, the baseline the paper measures itself against (Policarpo et al. [3]).

From the command line (``cli/render_cmd.py``, ``cli/bench_cmd.py``)::

    path-detail render samples/plane.obj --compare relief            # see render/compare.py
    path-detail bench samples/bricks.paths.json --quick               # see render/bench/suite.py

From Python::

    maps = relief_maps(scene, 1024)                        # cached on disk (see cache_path)
    r = ReliefRenderer(mesh, (512, 512), maps, ReliefOptions(supersample=2))   # 2x2 = "4x FSAA"
    frame = r.render(camera, light)                        # render.renderer.Frame
    ms = r.time(camera, light).ms_per_frame

The maps are rasterized from the same scene the path renderer draws, with the exact geometry of
``docs/geometry.md`` (``path_detail.encode.solid.height_map``, ``supersample²`` samples per texel):

- height ``(R, R) float32``, texture units (negative below the base), row 0 at the top (``v = 1``);
- normal ``(R, R, 3) float32``, unit texture-space ``(u, v, h)`` normals from central differences of
  the height in texture units;
- material ``(R, R) uint8``, the material index of the top surface at each texel centre (0 = base).

On the GPU the height and normal share one mip-mapped RGBA16F texture (8 bytes a texel, the mip chain
adds a third), the material index one R8 texture (nearest, no mip-maps): :attr:`ReliefMaps.nbytes`.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

import moderngl
import numpy as np

from ..camera import Camera
from ..context import get_context, parking_framebuffer
from ..detail import cache_dir
from ..mesh import Material, MeshData
from ..program import build_program
from ..renderer import (
    Frame,
    ProgramOwner,
    RenderOptions,
    Timing,
    draw_front_then_back,
    mesh_vertex_array,
    read_frame,
    time_frames,
    upload_view_and_light,
)

#: the published step counts are 16-32 linear and 6-8 binary; these are the defaults
LINEAR_STEPS = 24
BINARY_STEPS = 8
#: a map-format version: bump when the cached arrays change meaning
MAPS_VERSION = 1



@dataclass
class ReliefMaps:
    """Rasterized relief maps of one scene at ``R × R`` (see the module notes for shapes)."""

    height: np.ndarray
    normal: np.ndarray
    material: np.ndarray
    materials: list[Material]
    h_top: float
    supersample: int
    seconds: float = 0.0  # rasterization time (0 when read from the cache)
    cache: str | None = None

    @property
    def resolution(self) -> int:
        return int(self.height.shape[0])

    @property
    def h_min(self) -> float:
        return min(float(self.height.min()), 0.0)

    @property
    def nbytes(self) -> int:
        """GPU bytes: RGBA16F height + normal with its mip chain, plus the R8 material texture."""
        return mip_chain_texels(self.resolution) * 8 + self.resolution**2

    @property
    def format_text(self) -> str:
        return f"{self.resolution}² RGBA16F (normal, height) + mip-maps, R8 material"


def mip_chain_texels(r: int) -> int:
    """Texels of an ``r × r`` texture and all its mip levels down to 1 × 1."""
    total, w, h = 0, r, r
    while True:
        total += w * h
        if w == 1 and h == 1:
            return total
        w, h = max(w // 2, 1), max(h // 2, 1)


def normals_from_height(height: np.ndarray) -> np.ndarray:
    """Unit texture-space normals ``(R, C, 3) float32`` of ``height`` ``(R, C)`` (row 0 at ``v = 1``).

    Central differences in texture units (one-sided at the borders): ``n ∝ (−∂h/∂u, −∂h/∂v, 1)``.
    """
    rows, cols = height.shape
    d_rows, d_cols = np.gradient(height.astype(np.float64), 1.0 / rows, 1.0 / cols)
    dh_du, dh_dv = d_cols, -d_rows  # rows run toward decreasing v
    n = np.stack([-dh_du, -dh_dv, np.ones_like(dh_du)], axis=-1)
    return (n / np.linalg.norm(n, axis=-1, keepdims=True)).astype(np.float32)


def material_map(scene, resolution: int) -> np.ndarray:
    """Material index ``(R, R) uint8`` of the top surface at each texel centre (0 = base material).

    The top point of each texel (``Solid.top``) is crossed from just above to just below; the element
    whose additions or subtractions change there gives the material (the last one, if several).
    """
    from path_detail.encode.elements import flatten
    from path_detail.encode.solid import Solid

    els = flatten(scene)
    solid = Solid(els)
    r = resolution
    c = (np.arange(r) + 0.5) / r
    U, Y = np.meshgrid(c, c)
    X = np.stack([U.ravel(), 1.0 - Y.ravel()], axis=1)
    out = np.zeros(len(X), dtype=np.uint8)
    chunk = 1 << 17
    for i in range(0, len(X), chunk):
        Xc = X[i : i + chunk]
        top = solid.top(Xc)
        eps = 1e-7
        for e, idx in solid.near(Xc):
            fr = solid.frame(e, Xc[idx])
            ab, sb, _ = solid.regions(e, fr, top[idx] + eps)
            aa, sa, _ = solid.regions(e, fr, top[idx] - eps)
            flipped = (aa & ~ab) | (sb & ~sa)
            out[i + idx[flipped]] = int(els.material[e])
    return out.reshape(r, r)


def scene_materials(scene) -> list[Material]:
    """The material table of the encoder (``encode/pack.py``): base material, then the scene's in order."""
    mats = [scene.base_material] + [scene.materials[m] for m in scene.materials]
    return [Material(tuple(map(float, m.diffuse)), tuple(map(float, m.specular)), float(m.shininess))
            for m in mats]


def rasterize_maps(scene, resolution: int, supersample: int = 4) -> ReliefMaps:
    """Rasterize the relief maps of ``scene`` (a validated ``path_detail.encode.paths.Scene``) at R²."""
    from path_detail.encode.elements import flatten
    from path_detail.encode.solid import height_map

    t0 = time.perf_counter()
    height = height_map(scene, resolution, resolution, supersample)
    normal = normals_from_height(height)
    material = material_map(scene, resolution)
    els = flatten(scene)
    h_top = max(float(els.max_h.max()) if els.n else 0.0, 0.0)
    return ReliefMaps(height, normal, material, scene_materials(scene), h_top, supersample,
                      seconds=time.perf_counter() - t0)


def _geometry_fingerprint() -> str:
    """Changes whenever the exact-geometry code (``encode/``) or this module changes."""
    import path_detail.encode as enc

    h = hashlib.sha256()
    for p in sorted(Path(enc.__file__).parent.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()[:12]


def cache_path(scene, resolution: int, supersample: int, root: Path | None = None) -> Path:
    """``<cache>/relief/<scene hash>-<R>-ss<k>-<code hash>.npz`` (``render.detail.cache_dir``:
    ``$PATH_DETAIL_CACHE``, else ``~/.cache/path-detail``)."""
    text = scene.model_dump_json() if hasattr(scene, "model_dump_json") else repr(scene)
    key = hashlib.sha256(f"{MAPS_VERSION}|{text}".encode()).hexdigest()[:16]
    return (root or cache_dir()) / "relief" / f"{key}-{resolution}-ss{supersample}-{_geometry_fingerprint()}.npz"


def relief_maps(scene, resolution: int, supersample: int = 4, cache: bool = True,
                root: Path | None = None) -> ReliefMaps:
    """:func:`rasterize_maps`, read from / written to the on-disk cache when ``cache``."""
    path = cache_path(scene, resolution, supersample, root)
    if cache and path.is_file():
        try:
            with np.load(path) as z:
                height, material = z["height"], z["material"]
                h_top = float(z["h_top"])
            return ReliefMaps(height, normals_from_height(height), material, scene_materials(scene), h_top,
                              supersample, cache=str(path))
        except (OSError, KeyError, ValueError):
            pass  # a broken cache file: rasterize again
    maps = rasterize_maps(scene, resolution, supersample)
    if cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.stem}.{time.time_ns()}.tmp.npz")
        try:
            np.savez_compressed(tmp, height=maps.height, material=maps.material, h_top=maps.h_top)
            tmp.replace(path)
            maps.cache = str(path)
        finally:
            if tmp.exists():
                tmp.unlink()
    return maps


# --- the renderer -------------------------------------------------------------------------------------


def _shading_defaults(name: str):
    return field(default_factory=lambda: getattr(RenderOptions(), name))


@dataclass
class ReliefOptions:
    """``linear_steps`` / ``binary_steps`` of the search, ``shadows``, ``supersample`` 1 or 2 (2: render at
    2× width and height and box-downsample, the paper's "4× FSAA"); shading terms as the path renderer's."""

    linear_steps: int = LINEAR_STEPS
    binary_steps: int = BINARY_STEPS
    shadows: bool = True
    supersample: int = 1
    background: tuple[float, float, float] = _shading_defaults("background")
    light_color: tuple[float, float, float] = _shading_defaults("light_color")
    ambient: tuple[float, float, float] = _shading_defaults("ambient")

    @property
    def name(self) -> str:
        return f"relief{'' if self.supersample == 1 else f' {self.supersample ** 2}x FSAA'}"


class ReliefRenderer(ProgramOwner):
    """GL state for one mesh + relief maps. ``size`` ``(w, h)`` pixels of the output."""

    def __init__(self, mesh: MeshData, size: tuple[int, int], maps: ReliefMaps,
                 options: ReliefOptions | None = None, ctx: moderngl.Context | None = None) -> None:
        self.ctx = ctx or get_context()
        self.mesh = mesh
        self.size = size
        self.maps = maps
        self.options = o = options or ReliefOptions()
        if o.supersample not in (1, 2, 3, 4):
            raise ValueError(f"relief supersample must be 1-4 per axis (got {o.supersample})")
        if not (1 <= o.linear_steps <= 256 and 0 <= o.binary_steps <= 32):
            raise ValueError("relief steps: linear 1-256, binary 0-32")
        self.defines = {"RELIEF_LINEAR_STEPS": o.linear_steps, "RELIEF_BINARY_STEPS": o.binary_steps,
                        "RELIEF_SHADOWS": int(o.shadows), "RELIEF_MATERIALS": max(1, len(maps.materials))}
        self.program = build_program(self.ctx, "relief.glsl", "relief.glsl", self.defines)
        self.vao, self._vbo, self._ibo = mesh_vertex_array(self.ctx, self.program, mesh)
        k = o.supersample
        self.render_size = (size[0] * k, size[1] * k)
        self._targets = [self.ctx.texture(self.render_size, 4, dtype="f4") for _ in range(4)]
        self._depth = self.ctx.depth_renderbuffer(self.render_size)
        self.fbo = self.ctx.framebuffer(color_attachments=self._targets, depth_attachment=self._depth)
        r = maps.resolution
        rgba = np.dstack([maps.normal, maps.height[..., None]])[::-1]  # GL row 0 is v = 0
        self._relief = self.ctx.texture((r, r), 4, np.ascontiguousarray(rgba, dtype=np.float16).tobytes(),
                                        dtype="f2")
        self._relief.repeat_x = self._relief.repeat_y = False
        self._relief.build_mipmaps()
        self._relief.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        self._material = self.ctx.texture((r, r), 1, np.ascontiguousarray(maps.material[::-1]).tobytes(),
                                          dtype="f1")
        self._material.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._material.repeat_x = self._material.repeat_y = False
        self._set("u_relief", 0)
        self._set("u_material", 1)
        mats = maps.materials or [Material()]
        self._write("u_mat_diffuse", np.array([m.diffuse for m in mats], dtype=np.float32))
        self._write("u_mat_specular", np.array([m.specular for m in mats], dtype=np.float32))
        self._write("u_mat_shininess", np.array([m.shininess for m in mats], dtype=np.float32))

    @property
    def texture_bytes(self) -> int:
        return self.maps.nbytes

    def set_scene(self, camera: Camera, light: tuple[float, float]) -> None:
        upload_view_and_light(self.program, camera.view_projection, camera, light, self.options.light_color,
                              self.options.ambient)
        self._set("u_h_top", float(self.maps.h_top))
        self._set("u_h_min", float(self.maps.h_min))

    def draw(self) -> None:
        self.fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self._relief.use(location=0)
        self._material.use(location=1)
        draw_front_then_back(self.ctx, self.vao)

    def read(self) -> Frame:
        """The frame at the output size: colour box-filtered over each ``k × k`` block, the AOVs taken at
        the block's first sample."""
        f = read_frame(self.fbo, self.render_size, self.options.background)
        color, hit, normal, tnormal = f.color, f.hit, f.normal, f.tnormal
        k = self.options.supersample
        if k > 1:
            ow, oh = self.size
            color = color.reshape(oh, k, ow, k, 4).mean(axis=(1, 3))
            hit, normal, tnormal = hit[::k, ::k], normal[::k, ::k], tnormal[::k, ::k]
        return Frame(np.ascontiguousarray(color, dtype=np.float32), np.ascontiguousarray(hit),
                     np.ascontiguousarray(normal), np.ascontiguousarray(tnormal))

    def render(self, camera: Camera, light: tuple[float, float]) -> Frame:
        """One frame (``camera`` at the output size)."""
        self.set_scene(camera, light)
        self.draw()
        return self.read()

    def time(self, camera: Camera, light: tuple[float, float], frames: int = 7, warmup: int = 2) -> Timing:
        """Median ms per frame over ``frames`` draws after ``warmup``, ``ctx.finish()`` around each (the
        supersampled variant draws ``k² ×`` the pixels in one pass; the downsample is not timed)."""
        self.set_scene(camera, light)
        return time_frames(self.ctx, self.draw, self.draw, frames, warmup)

    def release(self) -> None:
        parking_framebuffer(self.ctx).use()
        for obj in (self._relief, self._material, *self._targets, self._depth, self.fbo, self.vao,
                    self._vbo, self._ibo, self.program):
            obj.release()
