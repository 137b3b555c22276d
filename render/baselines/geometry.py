"""The geometry baseline: the relief height map tessellated into a displaced mesh, drawn as real triangles.

Drawn by ``path-detail render model.obj --compare geometry`` (``render/compare.py``) and the bench.

The mesh (:func:`displaced_mesh`, numpy + trimesh): every triangle of the base mesh subdivided
(midpoints; UVs, normals and UV scales interpolated) until its UV edges are at most ``1 / density``, each
vertex moved along its normal by ``(h(uv) − h_top) · sqrt(su · sv)`` (``h`` bilinear in the height map,
the path renderer's height scale).

The drawing (:class:`GeometryRenderer`, moderngl in this process, ``render/shaders/geometry.glsl``) shares
the path renderer's shading: its Blinn-Phong (``shading.glsl``) with the same light direction, light colour
and ambient term, the material table of the relief maps (each fragment takes the material of the texel it
lies on), the flat normal of each triangle turned as the base mesh's smooth normal turns from its own
flat triangles (so the base shades smooth, as in the path renderer), and shadows from a shadow map (an
orthographic depth pass from the light, fitted to the part of the mesh the camera sees), where the path
shader traces its detail toward the light. So at a close view its error against the reference falls as
``density`` rises: the comparison measures the geometry, not the lights. One frame is both passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from path_detail.encode.errors import GeometryUnavailable

from ..camera import Camera, direction, look_at
from ..context import get_context, parking_framebuffer
from ..mesh import Material, MeshData
from ..program import build_program
from ..renderer import (
    Frame,
    ProgramOwner,
    RenderOptions,
    Timing,
    read_frame,
    time_frames,
    upload_view_and_light,
)
from .relief import ReliefMaps

#: most triangles the baseline builds
MAX_TRIANGLES = 8_000_000
#: shadow-map texels per output pixel along each axis (the map is fitted to what the camera sees) ...
SHADOW_TEXELS_PER_PIXEL = 8
#: ... within these bounds (texels per side)
SHADOW_MAP_MIN, SHADOW_MAP_MAX = 1024, 4096
#: a point is moved this many shadow-map texels along its normal before the shadow test (acne)
SHADOW_NORMAL_OFFSET = 1.5
#: depth pass polygon offset (slope factor, units)
SHADOW_POLYGON_OFFSET = (1.5, 2.0)


@dataclass
class DisplacedMesh:
    """``points`` ``(n, 3) float32`` displaced, world; ``base`` ``(n, 3) float32`` the same points before
    displacement; ``normals`` ``(n, 3) float32`` the base surface's unit (smooth) normal at each point;
    ``uvs`` ``(n, 2) float32`` the base UV; ``faces`` ``(m, 3) int64``."""

    points: np.ndarray
    base: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    faces: np.ndarray

    def interleaved(self) -> np.ndarray:
        """``(n, 11) float32``: position, base position, normal, uv (the layout of ``geometry.glsl``)."""
        return np.hstack([self.points, self.base, self.normals, self.uvs]).astype(np.float32)

    @property
    def nbytes(self) -> int:
        """GPU bytes of the vertex buffer (11 float32 a vertex) and the index buffer (uint32)."""
        return int(len(self.points) * 11 * 4 + self.faces.shape[0] * 3 * 4)


@dataclass
class GeometryResult:
    """``color`` ``(H, W, 3) float32`` linear; ``ms`` median ms/frame (shadow pass + shading pass);
    ``triangles``; ``nbytes`` of the vertex and index buffers plus the R8 material texture."""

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


def displaced_mesh(mesh: MeshData, maps: ReliefMaps, density: int) -> DisplacedMesh:
    """The base mesh subdivided to UV edges of at most ``1 / density`` and displaced by the height map."""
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
    return DisplacedMesh(p.astype(np.float32), v.astype(np.float32), n.astype(np.float32), uv.astype(np.float32), f)


def _ortho(left: float, right: float, bottom: float, top: float, near: float, far: float) -> np.ndarray:
    m = np.eye(4)
    m[0, 0], m[0, 3] = 2.0 / (right - left), -(right + left) / (right - left)
    m[1, 1], m[1, 3] = 2.0 / (top - bottom), -(top + bottom) / (top - bottom)
    m[2, 2], m[2, 3] = -2.0 / (far - near), -(far + near) / (far - near)
    return m


def seen_faces(points: np.ndarray, faces: np.ndarray, view_projection: np.ndarray) -> np.ndarray:
    """``(m,) bool``: triangles whose screen bounding box meets the image (or that reach behind the eye)."""
    clip = np.c_[points.astype(np.float64), np.ones(len(points))] @ view_projection.T
    w = clip[:, 3]
    front = w > 1e-9
    ndc = clip[:, :2] / np.where(front, w, 1.0)[:, None]
    behind = ~front[faces].all(1)
    tri = ndc[faces]  # (m, 3, 2)
    lo, hi = tri.min(1), tri.max(1)
    overlap = (lo <= 1.0).all(1) & (hi >= -1.0).all(1)
    z = clip[:, 2] / np.where(front, w, 1.0)
    in_depth = ~((z[faces] > 1.0).all(1) | (z[faces] < -1.0).all(1))
    return behind | (overlap & in_depth)


def light_matrix(points: np.ndarray, faces: np.ndarray, camera: Camera, light: tuple[float, float],
                 texels: int) -> tuple[np.ndarray, float]:
    """The shadow map's world → clip matrix (orthographic from the light) and its texel size in world units.

    Its depth range spans the whole mesh; its footprint the light-space bounding box of the triangles the
    camera sees, which holds every occluder of what the camera sees (an occluder of a point lies on the
    light ray through it, at the same light-space ``x, y``).
    """
    d = direction(*light)
    centre = (points.min(0) + points.max(0)) / 2.0
    radius = float(np.linalg.norm(points.max(0) - points.min(0))) / 2.0 or 1.0
    view = look_at(centre + d * 2.0 * radius, centre)
    ls = np.c_[points.astype(np.float64), np.ones(len(points))] @ view.T
    seen = seen_faces(points, faces, camera.view_projection)
    sel = ls[np.unique(faces[seen])] if seen.any() else ls
    lo, hi = sel[:, :2].min(0), sel[:, :2].max(0)
    side = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-6 * radius))
    pad = 2.0 * side / texels
    mid = (lo + hi) / 2.0
    half = side / 2.0 + pad
    depth = -ls[:, 2]
    near, far = float(depth.min()), float(depth.max())
    dz = max(far - near, 1e-6 * radius) * 0.01
    proj = _ortho(mid[0] - half, mid[0] + half, mid[1] - half, mid[1] + half, near - dz, far + dz)
    return proj @ view, 2.0 * half / texels


def shadow_map_size(size: tuple[int, int]) -> int:
    """Texels per side of the shadow map for an output of ``size`` pixels."""
    return int(np.clip(SHADOW_TEXELS_PER_PIXEL * max(size), SHADOW_MAP_MIN, SHADOW_MAP_MAX))


def _vertex_array(ctx: moderngl.Context, program: moderngl.Program, vbo, ibo):
    parts, names = [], []
    for name, n in (("in_position", 3), ("in_base", 3), ("in_normal", 3), ("in_uv", 2)):
        if name in program:
            parts.append(f"{n}f")
            names.append(name)
        else:
            parts.append(f"{n}x4")
    return ctx.vertex_array(program, [(vbo, " ".join(parts), *names)], index_buffer=ibo, index_element_size=4)


class GeometryRenderer(ProgramOwner):
    """GL state for one displaced mesh. ``size`` ``(w, h)`` pixels; ``options``: the path renderer's
    shading terms (``shadows``, ``background``, ``light_color``, ``ambient``)."""

    def __init__(self, mesh: MeshData, size: tuple[int, int], maps: ReliefMaps, density: int,
                 options: RenderOptions | None = None, ctx: moderngl.Context | None = None) -> None:
        self.ctx = ctx or get_context()
        self.size = size
        self.maps = maps
        self.options = o = options or RenderOptions()
        self.geometry = g = displaced_mesh(mesh, maps, density)
        mats = maps.materials or [Material()]
        self.defines = {"GEOMETRY_SHADOWS": int(o.shadows), "GEOMETRY_MATERIALS": len(mats)}
        self.program = build_program(self.ctx, "geometry.glsl", "geometry.glsl", self.defines)
        self.depth_program = build_program(self.ctx, "geometry.glsl", "geometry.glsl", {"GEOMETRY_DEPTH_PASS": 1})
        self._vbo = self.ctx.buffer(g.interleaved().tobytes())
        self._ibo = self.ctx.buffer(g.faces.astype(np.uint32).tobytes())
        self.vao = _vertex_array(self.ctx, self.program, self._vbo, self._ibo)
        self.depth_vao = _vertex_array(self.ctx, self.depth_program, self._vbo, self._ibo)
        w, h = size
        self._targets = [self.ctx.texture((w, h), 4, dtype="f4") for _ in range(4)]
        self._depth = self.ctx.depth_renderbuffer((w, h))
        self.fbo = self.ctx.framebuffer(color_attachments=self._targets, depth_attachment=self._depth)
        self.shadow_size = shadow_map_size(size)
        self._shadow = self.ctx.depth_texture((self.shadow_size, self.shadow_size))
        self._shadow.compare_func = ""  # read depths, compare in the shader
        self._shadow.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._shadow.repeat_x = self._shadow.repeat_y = False
        self.shadow_fbo = self.ctx.framebuffer(depth_attachment=self._shadow)
        r = maps.resolution
        self._material = self.ctx.texture((r, r), 1, np.ascontiguousarray(maps.material[::-1]).tobytes(), dtype="f1")
        self._material.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._material.repeat_x = self._material.repeat_y = False
        self._set("u_material", 0)
        self._set("u_shadow", 1)
        self._write("u_mat_diffuse", np.array([m.diffuse for m in mats]))
        self._write("u_mat_specular", np.array([m.specular for m in mats]))
        self._write("u_mat_shininess", np.array([m.shininess for m in mats]))

    @property
    def triangles(self) -> int:
        return int(len(self.geometry.faces))

    @property
    def nbytes(self) -> int:
        """The vertex and index buffers plus the R8 material texture."""
        return self.geometry.nbytes + self.maps.resolution**2

    def set_scene(self, camera: Camera, light: tuple[float, float]) -> None:
        """Upload the camera and light, and fit the shadow map to what ``camera`` sees."""
        upload_view_and_light(self.program, camera.view_projection, camera, light, self.options.light_color,
                              self.options.ambient)
        lm, texel = light_matrix(self.geometry.points, self.geometry.faces, camera, light, self.shadow_size)
        self.depth_program["u_view_projection"].write(lm.astype(np.float32).T.copy().tobytes())
        if "u_light_matrix" in self.program:
            self.program["u_light_matrix"].write(lm.astype(np.float32).T.copy().tobytes())
        self._set("u_shadow_offset", float(SHADOW_NORMAL_OFFSET * texel))

    def draw(self) -> None:
        """One frame: the shadow pass (when shadows are on), then the shading pass."""
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        if self.options.shadows:
            self.shadow_fbo.use()
            self.shadow_fbo.clear(depth=1.0)
            self.ctx.polygon_offset = SHADOW_POLYGON_OFFSET
            self.depth_vao.render(moderngl.TRIANGLES)
            self.ctx.polygon_offset = (0.0, 0.0)
        self.fbo.use()
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self._material.use(location=0)
        self._shadow.use(location=1)
        self.vao.render(moderngl.TRIANGLES)

    def read(self) -> Frame:
        return read_frame(self.fbo, self.size, self.options.background)

    def render(self, camera: Camera, light: tuple[float, float]) -> Frame:
        self.set_scene(camera, light)
        self.draw()
        return self.read()

    def time(self, camera: Camera, light: tuple[float, float], frames: int = 7, warmup: int = 2) -> Timing:
        """Median ms per frame (both passes) over ``frames`` draws after ``warmup``, ``ctx.finish()`` around
        each; fitting the shadow map to the view is CPU set-up, not timed."""
        self.set_scene(camera, light)
        return time_frames(self.ctx, self.draw, self.draw, frames, warmup)

    def release(self) -> None:
        parking_framebuffer(self.ctx).use()
        for obj in (self._material, self._shadow, self.shadow_fbo, *self._targets, self._depth, self.fbo,
                    self.vao, self.depth_vao, self._vbo, self._ibo, self.program, self.depth_program):
            obj.release()


def render_geometry(mesh: MeshData, maps: ReliefMaps, camera: Camera, light: tuple[float, float],
                    density: int, frames: int = 5, warmup: int = 1,
                    options: RenderOptions | None = None) -> GeometryResult:
    """Build the displaced mesh at ``density``, render it for ``camera`` and time ``frames`` frames."""
    size = (camera.width, camera.height)
    r = GeometryRenderer(mesh, size, maps, density, options)
    try:
        color = r.render(camera, light).color[..., :3].copy()
        ms = r.time(camera, light, frames=max(frames, 1), warmup=warmup).ms_per_frame
        return GeometryResult(color, ms, r.triangles, r.nbytes, r.gl_renderer)
    finally:
        r.release()
