"""Draw a mesh (and its path-based detail) into a float framebuffer and read it back.

:class:`Renderer` owns the GL objects for one mesh and one detail scene; :meth:`Renderer.render` draws
one frame for a camera and light and returns :class:`Frame` (colour and AOV buffers, top row first).

With multisampled coverage (``RenderOptions.msaa``, on by default with ``--aa``) the surface program
still shades once per pixel, at its centre; a cheap pass draws the mesh's UV and depth alone into a
multisampled target (and at the pixel centres), and ``shaders/resolve.glsl`` gives each covered sample the
colour of the pixel centre on its surface and UV chart (its own, or a neighbour's across an outline or a
chart edge), so outlines and chart edges are box-filtered over the samples while pixels inside a chart
keep their colour; the AOVs are one centre's, never averaged. The resolve runs over the mesh's box on
screen (:func:`screen_box`) only: a far view's mesh covers a small part of the window.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import moderngl
import numpy as np

from path_detail.encode.errors import UsageError
from path_detail.encode.tolerances import (
    DEFAULT_AA_SAMPLES,
    DEFAULT_COVERAGE_SAMPLES,
    EMPTY_PASS_MIN_SHARE,
    FAR_BLEND_FULL,
    FAR_BLEND_START,
    FAR_PASS_MIN_SHARE,
)

from .camera import Camera, direction
from .context import get_context, gl_renderer, masks_branches, parking_framebuffer
from .detail import Detail, variant_defines
from .mesh import VERTEX_ATTRIBUTES, VERTEX_FORMAT, Material, MeshData
from .outline import edge_quads, mesh_edges, outline_edges, section_quads
from .program import build_program

_COMPONENTS = dict(zip(VERTEX_ATTRIBUTES, (int(f[0]) for f in VERTEX_FORMAT.split()), strict=True))


def mesh_buffers(ctx: moderngl.Context, mesh: MeshData) -> tuple[moderngl.Buffer, moderngl.Buffer]:
    """``(vbo, ibo)``: the mesh's interleaved vertices (``VERTEX_FORMAT``) and its triangles."""
    return ctx.buffer(mesh.interleaved().tobytes()), ctx.buffer(mesh.faces.astype(np.uint32).tobytes())


def mesh_vertex_array(ctx: moderngl.Context, program: moderngl.Program, mesh: MeshData, buffers=None):
    """``(vao, vbo, ibo)`` drawing ``mesh`` with ``program``; attributes the program does not use are
    skipped. ``buffers``: ``(vbo, ibo)`` from :func:`mesh_buffers` to share, instead of new ones."""
    vbo, ibo = buffers if buffers is not None else mesh_buffers(ctx, mesh)
    parts, names = [], []
    for name in VERTEX_ATTRIBUTES:
        n = _COMPONENTS[name]
        if name in program:
            parts.append(f"{n}f")
            names.append(name)
        else:
            parts.append(f"{n}x4")
    vao = ctx.vertex_array(program, [(vbo, " ".join(parts), *names)], index_buffer=ibo, index_element_size=4)
    return vao, vbo, ibo


def draw_front_then_back(ctx: moderngl.Context, vao: moderngl.VertexArray) -> None:
    """Draw a mesh's front faces, then its back faces (both drawn: open meshes show their inside).

    A back face hidden behind a front face already drawn then fails the depth test before it is shaded
    (with a discard in the shader, llvmpipe still tests depth early and writes it late): on a closed mesh
    seen from outside the hidden half cost 3-4x the visible half. Same pixels: the nearest fragment the
    shader keeps wins in any order (only an exact depth tie between two triangles could differ). The path
    renderer and the relief-mapping baseline both draw this way, so their times compare like for like.
    """
    ctx.enable(moderngl.CULL_FACE)
    for culled in ("back", "front"):
        ctx.cull_face = culled
        vao.render(moderngl.TRIANGLES)
    ctx.cull_face = "back"
    ctx.disable(moderngl.CULL_FACE)


def read_frame(fbo: moderngl.Framebuffer, size: tuple[int, int], background) -> Frame:
    """Read the float attachments (colour, hit, normal, texture normal) back, top row first; pixels no
    surface covered get ``background`` and feature id −2, and the colour's alpha is the coverage
    ``hit[..., 3]`` (0 or 1; a fraction after a multisample resolve). A framebuffer with the colour alone
    (no AOVs drawn) gives NaN AOVs but for the coverage."""
    w, h = size
    arrays = []
    for k in range(len(fbo.color_attachments)):
        raw = fbo.read(attachment=k, components=4, dtype="f4")
        arrays.append(np.frombuffer(raw, dtype=np.float32).reshape(h, w, 4)[::-1].copy())
    if len(arrays) == 1:
        blank = np.full((h, w, 4), np.nan, dtype=np.float32)
        hit = blank.copy()
        hit[..., 3] = arrays[0][..., 3]
        arrays += [hit, blank.copy(), blank]
    color, hit, normal, tnormal = arrays
    empty = hit[..., 3] <= 0.0
    color[empty, :3] = background
    color[..., 3] = np.where(empty, 0.0, np.clip(hit[..., 3], 0.0, 1.0))
    hit[empty] = (0.0, 0.0, -2.0, 0.0)
    return Frame(color, hit, normal, tnormal)


def clip_coordinates(positions: np.ndarray, view_projection: np.ndarray) -> np.ndarray:
    """``(n, 4)`` float64 clip coordinates of world ``positions`` through ``view_projection``."""
    return np.c_[positions.astype(np.float64), np.ones(len(positions))] @ np.asarray(view_projection, np.float64).T


def screen_box(positions: np.ndarray, view_projection: np.ndarray, size: tuple[int, int]) -> tuple[int, int, int, int]:
    """The window-space box ``(x, y, width, height)`` (GL's: y up, in pixels) holding every pixel that a
    mesh with these vertices can cover through ``view_projection``, a pixel wider on each side; the whole
    window when a vertex is at or behind the camera's plane (its projection is not bounded)."""
    w, h = size
    clip = clip_coordinates(positions, view_projection)
    if not len(clip) or (clip[:, 3] <= 1e-9).any():
        return (0, 0, w, h)
    ndc = clip[:, :2] / clip[:, 3:4]
    lo = np.floor((ndc.min(0) + 1.0) * 0.5 * (w, h)) - 1
    hi = np.ceil((ndc.max(0) + 1.0) * 0.5 * (w, h)) + 1
    x0, y0 = (int(v) for v in np.clip(lo, 0, (w, h)))
    x1, y1 = (int(v) for v in np.clip(hi, 0, (w, h)))
    return (x0, y0, max(x1 - x0, 0), max(y1 - y0, 0))


def far_blend_scale(aa_samples: int) -> float:
    """How much later (in footprint) ``--aa``'s far-view blend starts with ``aa_samples`` supersamples than
    with the default 4: ``sqrt(aa_samples) / 2`` within [1, 2] (``far_weight`` in
    ``shaders/detail_filtered.glsl``, the same numbers)."""
    return min(max(0.5 * math.sqrt(aa_samples), 1.0), 2.0)


def footprint_cells_bound(positions: np.ndarray, faces: np.ndarray, uvs: np.ndarray,
                          view_projection: np.ndarray, size: tuple[int, int], cells: tuple[int, int],
                          pad: float = 1.25, max_clipped: int = 2000) -> float:
    """An upper bound, over every fragment the mesh can give in this view, of the longer of the UV changes
    per pixel along x and y, in grid cells (``cells``: the grid's columns and rows): so also of the
    footprint that ``--aa``'s far views measure (``far_weight`` in ``shaders/detail_filtered.glsl``, the
    geometric mean of the two). Per
    triangle, the perspective-correct UV is ``q_uv / q_w`` with ``q_uv`` (UV over clip w) and ``q_w`` (1
    over w) affine on the screen, so its change per pixel is ``N / q_w²`` with ``N`` affine: bounded by
    the largest ``|N|`` over the vertices of the triangle's part on screen and the smallest ``q_w`` there,
    each moved by ``pad`` pixels' worth of their gradients (a pixel difference of a 2x2 quad spans points
    up to a pixel, in x and in y, from a pixel centre the triangle covers). Infinite where a triangle
    reaching the screen crosses the camera's plane. Past ``max_clipped`` triangles crossing the screen's
    edge, those are taken whole (a larger part, so a larger bound), which keeps a dense mesh's bound fast."""
    w_px, h_px = size
    g = np.asarray(cells, dtype=np.float64)
    s, q, gx, gy, _, crosses = _screen_triangles(positions, faces, uvs, view_projection, size)
    if crosses:
        return math.inf
    # the triangle's part on the screen (grown by pad): its vertices, in screen space (q is affine there);
    # a clipped part has up to 7, the shorter lists padded with their last vertex
    lo, hi = np.array([-pad, -pad]), np.array([w_px + pad, h_px + pad])
    crossing = ((s < lo) | (s > hi)).any((1, 2))
    if crossing.sum() > max_clipped:
        crossing[:] = False
    polys = np.repeat(s[:, -1:], 7, axis=1)
    polys[:, :3] = s
    seen = np.ones(len(s), dtype=bool)
    for k in np.flatnonzero(crossing):
        part = _clip_polygon(s[k], lo, hi)
        if len(part):
            polys[k] = part[np.minimum(np.arange(7), len(part) - 1)]
        else:
            seen[k] = False  # off the screen after all
    return _bound_over(polys[seen], s[seen, 0], q[seen, 0], gx[seen], gy[seen], g, pad)


def _screen_triangles(positions: np.ndarray, faces: np.ndarray, uvs: np.ndarray, view_projection: np.ndarray,
                      size: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """The mesh's triangles that can give fragments in this view (not wholly outside a clip plane, of some
    area on screen): their screen vertices ``s`` (F, 3, 2), ``q = (uv / w, 1 / w)`` (F, 3, 3), affine on the
    screen with gradients ``gx``, ``gy`` (F, 3) per pixel along x and y, and twice their signed screen areas
    ``det`` (F,); and whether a kept triangle crosses the camera's plane (those are left out)."""
    w_px, h_px = size
    tri = clip_coordinates(positions, view_projection)[faces]    # (F, 3, 4)
    w = tri[..., 3]
    x, y = tri[..., 0], tri[..., 1]
    out = ((x > w).all(1) | (x < -w).all(1) | (y > w).all(1) | (y < -w).all(1) | (w <= 0).all(1)
           | (tri[..., 2] > w).all(1) | (tri[..., 2] < -w).all(1))
    tri, w, f_uv = tri[~out], w[~out], uvs[faces][~out].astype(np.float64)
    behind = (w <= 1e-9).any(1)
    tri, w, f_uv = tri[~behind], w[~behind], f_uv[~behind]
    s = np.stack([(tri[..., 0] / w + 1.0) * 0.5 * w_px, (tri[..., 1] / w + 1.0) * 0.5 * h_px], -1)  # (F, 3, 2)
    q = np.concatenate([f_uv / w[..., None], 1.0 / w[..., None]], -1)                                 # (F, 3, 3)
    e1, e2 = s[:, 1] - s[:, 0], s[:, 2] - s[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    keep = det != 0.0  # a triangle of no area on screen gives no fragment
    s, q, e1, e2, det = s[keep], q[keep], e1[keep], e2[keep], det[keep]
    dq1, dq2 = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]                                                   # (F, 3)
    gx = (dq1 * e2[:, 1:2] - dq2 * e1[:, 1:2]) / det[:, None]   # d q / d x per attribute
    gy = (dq2 * e1[:, 0:1] - dq1 * e2[:, 0:1]) / det[:, None]   # d q / d y
    return s, q, gx, gy, det, bool(behind.any())


def footprint_cells_share(positions: np.ndarray, faces: np.ndarray, uvs: np.ndarray,
                          view_projection: np.ndarray, size: tuple[int, int], cells: tuple[int, int],
                          threshold: float) -> float:
    """An estimate of the share of the mesh's area on screen (its triangles in front of the camera, both
    sides, unclipped) whose footprint reaches ``threshold`` cells as ``far_weight`` measures it (the
    geometric mean of the UV changes per pixel along x and y, in cells), each triangle judged at its
    centroid on screen: what the far pass can take over (``Renderer``'s choice to draw it; not a bound; a
    triangle crossing the camera's plane is left out)."""
    g = np.asarray(cells, dtype=np.float64)
    _, q, gx, gy, det, _ = _screen_triangles(positions, faces, uvs, view_projection, size)
    if not len(det):
        return 0.0
    qc = q.mean(1)
    sides = [np.linalg.norm((d[:, :2] * qc[:, 2:3] - qc[:, :2] * d[:, 2:3]) * g, axis=1) / qc[:, 2] ** 2
             for d in (gx, gy)]
    foot = np.sqrt(sides[0] * sides[1])
    area = 0.5 * np.abs(det)
    return float(area[foot >= threshold].sum() / area.sum())


def _bound_over(polys: np.ndarray, s0: np.ndarray, q0: np.ndarray, gx: np.ndarray, gy: np.ndarray,
                g: np.ndarray, pad: float) -> float:
    """footprint_cells_bound's bound over polygons (F, V, 2) on which q = q0 + (s - s0) . (gx, gy)."""
    if not len(polys):
        return 0.0
    qk = q0[:, None, :] + (polys - s0[:, None, :])[..., 0:1] * gx[:, None, :] \
        + (polys - s0[:, None, :])[..., 1:2] * gy[:, None, :]                       # (F, V, 3)
    qw = qk[..., 2].min(1) - pad * (np.abs(gx[:, 2]) + np.abs(gy[:, 2]))
    if (qw <= 0.0).any():
        return math.inf
    best = 0.0
    for grad in (gx, gy):  # N = d(q_uv) q_w - q_uv d(q_w) at the vertices, then pad pixels of its gradient
        n = grad[:, None, :2] * qk[..., 2:3] - qk[..., :2] * grad[:, None, 2:3]
        slack = pad * (np.abs(grad[:, :2] * gx[:, 2:3] - gx[:, :2] * grad[:, 2:3])
                       + np.abs(grad[:, :2] * gy[:, 2:3] - gy[:, :2] * grad[:, 2:3]))
        top = np.linalg.norm((np.abs(n) + slack[:, None, :]) * g, axis=-1).max(1)
        best = max(best, float((top / qw**2).max()))
    return best


def _clip_polygon(poly: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``poly`` (V, 2) clipped to the box ``[lo, hi]`` (Sutherland-Hodgman)."""
    pts = list(poly)
    for axis in (0, 1):
        for bound, sign in ((lo[axis], 1.0), (hi[axis], -1.0)):
            if not pts:
                return np.zeros((0, 2))
            res = []
            for i, a in enumerate(pts):
                b = pts[(i + 1) % len(pts)]
                ina, inb = sign * (a[axis] - bound) >= 0, sign * (b[axis] - bound) >= 0
                if ina:
                    res.append(a)
                if ina != inb:
                    t = (bound - a[axis]) / (b[axis] - a[axis])
                    res.append(a + t * (b - a))
            pts = res
    return np.array(pts) if pts else np.zeros((0, 2))


def set_uniform(program: moderngl.Program, name: str, value: object) -> None:
    """Set a uniform the program has (a uniform the compiler dropped is skipped)."""
    if name in program:
        program[name].value = value


def write_uniform(program: moderngl.Program, name: str, array: np.ndarray) -> None:
    """Write an array uniform the program has, as float32."""
    if name in program:
        program[name].write(np.ascontiguousarray(array, dtype=np.float32).tobytes())


def upload_view_and_light(program: moderngl.Program, view_projection: np.ndarray, camera: Camera,
                          light: tuple[float, float], light_color, ambient) -> None:
    """The uniforms every surface program shares: ``u_view_projection`` (4, 4), the eye, the light's
    direction (azimuth, elevation in degrees) and colour, the ambient term."""
    program["u_view_projection"].write(np.asarray(view_projection, dtype=np.float32).T.copy().tobytes())
    set_uniform(program, "u_eye", tuple(float(x) for x in camera.eye))
    set_uniform(program, "u_light_dir", tuple(float(x) for x in direction(*light)))
    set_uniform(program, "u_light_color", tuple(light_color))
    set_uniform(program, "u_ambient", tuple(ambient))


@dataclass
class RenderOptions:
    """What to draw: ``shadows`` (section 5.6), ``curved`` (curvature tracking), ``generic`` (all-on
    variant), ``aa`` (section 5.7) with ``aa_samples``, ``msaa`` (multisampled coverage: samples per pixel,
    0 off; None: ``encode.tolerances.DEFAULT_COVERAGE_SAMPLES`` with ``aa``, off without), ``background``
    linear RGB, light colour and ambient term."""

    shadows: bool = True
    curved: bool | None = None  # None: from the mesh (any vertex curvature)
    generic: bool = False
    aa: bool = False
    aa_samples: int = DEFAULT_AA_SAMPLES  # --aa's supersamples where CSG is needed (halfway to the corners for 4)
    msaa: int | None = None  # multisampled coverage, samples per pixel (0: off; None: 4 with aa, else off)
    aovs: bool = True  # draw the hit, normal and texture-normal buffers (False: the colour alone, faster)
    profile_stage: int = 0  # bench --profile: stop after a stage (config.glsl CONFIG_PROFILE_STAGE)
    far_stats: int = 0  # tests: the far views' statistics in place of the colour (config.glsl CONFIG_FAR_STATS)
    data_buffers: bool = True  # the grid (and for point sampling the data) as storage buffers (CONFIG_DATA_BUFFER)
    # the empty pass (draw): the fragments whose rays meet no element shaded by a small program first, where
    # the grid has enough empty cells on a GL that masks branches (None: encode.tolerances.EMPTY_PASS_MIN_SHARE
    # and context.masks_branches; True/False: always/never)
    empty_pass: bool | None = None
    # the far pass (draw): with --aa, the fragments whose footprint the far views' statistics alone shade drawn
    # by a program of the far colour alone first, in views where enough footprints are estimated to be that
    # wide (encode.tolerances.FAR_PASS_MIN_SHARE), on a GL that masks branches (None: context.masks_branches;
    # True/False: always/never)
    far_pass: bool | None = None
    background: tuple[float, float, float] = (0.02, 0.02, 0.025)
    light_color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ambient: tuple[float, float, float] = (0.08, 0.08, 0.08)

    @property
    def coverage_samples(self) -> int:
        """Samples per pixel of the multisampled coverage (0: one sample, at the pixel centre)."""
        if self.msaa is None:
            return DEFAULT_COVERAGE_SAMPLES if self.aa else 0
        return int(self.msaa)


@dataclass
class Frame:
    """One rendered frame; every array ``(H, W, 4) float32``, row 0 at the top.

    ``color``: linear RGB + coverage alpha. ``hit``: (hit height h in texture units, eye distance in
    world units, feature id (−1 base surface, −2 background), coverage). ``normal``: world shading
    normal. ``tnormal``: texture-space ``(u, v, h)`` facet normal. With multisampled coverage the colour
    is the mean over the pixel's samples and the coverage the share of them the mesh covers, while the
    AOVs are those of the pixel centre that colours the most samples (``shaders/resolve.glsl``).
    """

    color: np.ndarray
    hit: np.ndarray
    normal: np.ndarray
    tnormal: np.ndarray


@dataclass
class Timing:
    frames: int
    warmup: int
    ms_per_frame: float
    ms_all: list[float] = field(default_factory=list)


class ProgramOwner:
    """What the path, relief and geometry renderers share: a program on a context, and its uniform setters."""

    ctx: moderngl.Context
    program: moderngl.Program

    @property
    def gl_renderer(self) -> str:
        return gl_renderer(self.ctx)

    def _set(self, name: str, value: object) -> None:
        set_uniform(self.program, name, value)

    def _write(self, name: str, array: np.ndarray) -> None:
        write_uniform(self.program, name, array)


class Renderer(ProgramOwner):
    """GL state for one mesh + detail. ``size`` ``(w, h)`` pixels."""

    def __init__(
        self,
        mesh: MeshData,
        size: tuple[int, int],
        detail: Detail | None = None,
        options: RenderOptions | None = None,
        ctx: moderngl.Context | None = None,
    ) -> None:
        self.ctx = ctx or get_context()
        self.mesh = mesh
        self.size = size
        self.detail = detail
        self.options = options or RenderOptions()
        curved = self.options.curved
        if curved is None:
            curved = bool(np.abs(mesh.curvature).max() > 1e-6) if len(mesh.curvature) else False
        if self.options.aa and detail is not None:
            detail.ensure_far()  # far views read the pyramid: built here, on demand, where it can be
        self.defines = variant_defines(detail, shadows=self.options.shadows, curved=curved,
                                       aa=self.options.aa, generic=self.options.generic,
                                       aa_samples=self.options.aa_samples, aovs=self.options.aovs,
                                       profile_stage=self.options.profile_stage,
                                       far_stats=self.options.far_stats)
        if detail is not None and self.options.data_buffers:
            # the grid and the data read from storage buffers, --aa the grid alone (its many inlined data
            # reads cost it more from a buffer close up): on llvmpipe 0.50-0.92x the point-sampled frame
            # of texel fetches, 0.46-1.00x --aa's, the same pixels (shaders/detail_data.glsl); the browser
            # viewer, on WebGL2, keeps the textures (variant_defines, which it shares, leaves this out)
            self.defines["CONFIG_DATA_BUFFER"] = 1 if self.options.aa else 2
        # --aa with the far-view pyramid has a second variant, without the pyramid's code, for views none of
        # whose footprints reaches the blend (footprint_cells_bound): the same pixels, sooner (on llvmpipe
        # code costs its time where no pixel runs it). Each variant is compiled when a view first needs it.
        self._near_defines = {**self.defines, "VARIANT_FAR": 0} if self.defines.get("VARIANT_FAR") else None
        self._near = False  # the last view's variant is the one without the pyramid
        self._near_key = b""  # ... and its view-projection matrix
        self._programs: dict[bool, tuple[moderngl.Program, moderngl.VertexArray]] = {}
        self._empty_programs: dict[bool, tuple[moderngl.Program, moderngl.VertexArray]] = {}
        self._far_program: tuple[moderngl.Program, moderngl.VertexArray] | None = None
        self._far_reach = False  # enough of the last view's footprints reach FAR_BLEND_FULL (the far pass)
        # the passes' rules (None options): decided once, not per frame
        self._far_wanted = masks_branches(self.ctx)
        self._empty_wanted = detail is not None and self._far_wanted and (
            float((detail.grid[..., 1] < 0.5).mean()) >= EMPTY_PASS_MIN_SHARE["aa" if self.options.aa else "point"])
        self._vbo, self._ibo = mesh_buffers(self.ctx, mesh)
        self._make_framebuffers(size)
        self._textures: list[moderngl.Texture | moderngl.Buffer] = []
        if detail is not None:
            self._textures = detail.upload(self.ctx, far=bool(self.defines.get("VARIANT_FAR")),
                                           buffers=int(self.defines.get("CONFIG_DATA_BUFFER", 0)))
        base = detail.base_material if detail is not None and detail.base_material else None
        self.base_material = base or mesh.material or Material()

    def _variant(self, near: bool) -> tuple[moderngl.Program, moderngl.VertexArray]:
        near = near and self._near_defines is not None
        if near not in self._programs:
            program = build_program(self.ctx, "surface.glsl", "surface.glsl",
                                    self._near_defines if near else self.defines)
            vao = mesh_vertex_array(self.ctx, program, self.mesh, (self._vbo, self._ibo))[0]
            if self.detail is not None:
                self.detail.bind_samplers(program)
            self._programs[near] = (program, vao)
        return self._programs[near]

    def _empty_defines(self, near: bool) -> dict[str, int] | None:
        """The defines of the empty pass before the variant drawn for ``near`` (None: no empty pass):
        with the detail, where the grid has enough empty cells, outside bench --profile's stages (before
        the far-view pyramid's variant it shades only where the pyramid's weight is 0)."""
        defines = self._near_defines if near and self._near_defines is not None else self.defines
        wanted = self.options.empty_pass
        if wanted is None and self.detail is not None:
            wanted = self._empty_wanted
        if not wanted or self.detail is None or defines.get("CONFIG_PROFILE_STAGE"):
            return None
        return {**defines, "VARIANT_AA": 0, "VARIANT_EMPTY": 1}

    def _empty_variant(self, near: bool) -> tuple[moderngl.Program, moderngl.VertexArray] | None:
        defines = self._empty_defines(near)
        if defines is None:
            return None
        near = near and self._near_defines is not None
        if near not in self._empty_programs:
            program = build_program(self.ctx, "surface.glsl", "surface.glsl", defines)
            vao = mesh_vertex_array(self.ctx, program, self.mesh, (self._vbo, self._ibo))[0]
            self.detail.bind_samplers(program)
            self._empty_programs[near] = (program, vao)
        return self._empty_programs[near]

    def _far_variant(self) -> tuple[moderngl.Program, moderngl.VertexArray] | None:
        """The far pass's program for the last view (None: not drawn): with the far views' variant, where
        some footprint of the view can reach ``FAR_BLEND_FULL`` cells and at least ``FAR_PASS_MIN_SHARE``
        of the mesh's area on screen is estimated to (:func:`footprint_cells_share`), on a GL that masks
        branches (a GPU skips the exact walk by branching), outside bench --profile's stages and the tests'
        statistics."""
        wanted = self.options.far_pass
        if wanted is None:
            wanted = self._far_wanted
        if (not wanted or self._near or not self._far_reach or not self.defines.get("VARIANT_FAR")
                or self.defines.get("CONFIG_PROFILE_STAGE") or self.defines.get("CONFIG_FAR_STATS")):
            return None
        if self._far_program is None:
            program = build_program(self.ctx, "surface.glsl", "surface.glsl", {**self.defines, "VARIANT_FAR_PASS": 1})
            vao = mesh_vertex_array(self.ctx, program, self.mesh, (self._vbo, self._ibo))[0]
            self.detail.bind_samplers(program)
            self._far_program = (program, vao)
        return self._far_program

    @property
    def far_pass_drawn(self) -> bool:
        """Whether the last view is drawn after the far pass."""
        return self._far_variant() is not None

    @property
    def empty_pass_drawn(self) -> bool:
        """Whether the last view is drawn after the empty pass."""
        return self._empty_defines(self._near) is not None

    @property
    def program(self) -> moderngl.Program:
        """The surface program of the last view (:meth:`set_scene`)."""
        return self._variant(self._near)[0]

    @property
    def vao(self) -> moderngl.VertexArray:
        return self._variant(self._near)[1]

    @property
    def drawn_defines(self) -> dict[str, int]:
        """The defines of the variant the last view is drawn with (``defines`` less the pyramid's where no
        footprint of the view reaches the blend)."""
        return self._near_defines if self._near and self._near_defines is not None else self.defines

    def _make_framebuffers(self, size: tuple[int, int]) -> None:
        """``fbo``: the per-pixel float attachments read back. Without MSAA the surface program draws into
        it (with a depth buffer). With MSAA it draws into ``shaded_fbo`` (per pixel, with a depth texture),
        ``shaders/coverage.glsl`` draws the mesh's UV and depth into ``coverage_fbo`` (multisampled) and its
        UV at the pixel centres into ``centre_fbo``, and ``shaders/resolve.glsl`` combines them into
        ``fbo``."""
        w, h = size
        count = 4 if self.options.aovs else 1
        self.msaa = self.options.coverage_samples
        allowed = [n for n in (2, 4, 8, 16) if n <= self.ctx.max_samples]
        if self.msaa and self.msaa not in allowed:
            raise UsageError(f"msaa {self.msaa}: this GL ({gl_renderer(self.ctx)}) takes "
                             f"{', '.join(map(str, allowed))} samples per pixel (0: off)")
        self._targets = [self.ctx.texture((w, h), 4, dtype="f4") for _ in range(count)]
        self._extra: list = []  # the MSAA path's own GL objects, released with the renderer
        if not self.msaa:
            self._depth = self.ctx.depth_renderbuffer((w, h))
            self.fbo = self.shaded_fbo = self.ctx.framebuffer(color_attachments=self._targets,
                                                              depth_attachment=self._depth)
            return
        shaded = [self.ctx.texture((w, h), 4, dtype="f4") for _ in range(count)]
        self._depth = self.ctx.depth_texture((w, h))
        self._depth.compare_func = ""  # read as a value (texelFetch), not compared
        self.shaded_fbo = self.ctx.framebuffer(color_attachments=shaded, depth_attachment=self._depth)
        sample_depth = self.ctx.depth_texture((w, h), samples=self.msaa)
        sample_uv = self.ctx.texture((w, h), 2, dtype="f4", samples=self.msaa)
        self.coverage_fbo = self.ctx.framebuffer(color_attachments=[sample_uv], depth_attachment=sample_depth)
        centre_uv = self.ctx.texture((w, h), 2, dtype="f4")
        centre_depth = self.ctx.depth_renderbuffer((w, h))
        self.centre_fbo = self.ctx.framebuffer(color_attachments=[centre_uv], depth_attachment=centre_depth)
        # the resolve runs only where the view's outline edges are (render/outline.py): marked in a depth
        # buffer that it is tested against; elsewhere the shaded pixels are copied
        marks = self.ctx.depth_renderbuffer((w, h))
        self.fbo = self.ctx.framebuffer(color_attachments=self._targets, depth_attachment=marks)
        self._mark_fbo = self.ctx.framebuffer(depth_attachment=marks)
        self._copies = [(self.ctx.framebuffer(color_attachments=[src]), self.ctx.framebuffer(color_attachments=[dst]))
                        for src, dst in zip(shaded, self._targets, strict=True)]
        self._edges = mesh_edges(self.mesh.faces)
        self._outline = build_program(self.ctx, "outline.glsl", "outline.glsl")
        self._mark_vbo = self.ctx.buffer(reserve=4096 * 6 * 2 * 4, dynamic=True)  # (grown when a view needs it)
        self._mark_vao = self.ctx.vertex_array(self._outline, [(self._mark_vbo, "2f", "in_ndc")])
        self._mark_vertices = 0
        self._coverage = build_program(self.ctx, "coverage.glsl", "coverage.glsl")
        self._coverage_vao = mesh_vertex_array(self.ctx, self._coverage, self.mesh, (self._vbo, self._ibo))[0]
        self._resolve = build_program(self.ctx, "resolve.glsl", "resolve.glsl",
                                      {"RESOLVE_SAMPLES": self.msaa, "RESOLVE_AOVS": int(self.options.aovs)})
        self._resolve_vao = self.ctx.vertex_array(self._resolve, [])
        self._resolve_inputs = [*shaded, self._depth, sample_depth, centre_uv, sample_uv]
        names = ("u_color", "u_hit", "u_normal", "u_tnormal")[:count] + ("u_depth", "u_sample_depth", "u_uv",
                                                                         "u_sample_uv")
        for k, name in enumerate(names):
            self._resolve[name].value = k
        set_uniform(self._resolve, "u_background", tuple(float(x) for x in self.options.background))
        self._extra = [*shaded, sample_depth, sample_uv, centre_uv, centre_depth, self.shaded_fbo,
                       self.coverage_fbo, self.centre_fbo, self._coverage_vao, self._coverage,
                       self._resolve_vao, self._resolve, *(f for pair in self._copies for f in pair),
                       self._mark_fbo, marks, self._mark_vao, self._mark_vbo, self._outline]

    # -- uniforms ----------------------------------------------------------------------------------

    def set_scene(self, camera: Camera, light: tuple[float, float], jitter: tuple[float, float] = (0.0, 0.0)) -> None:
        """Upload the camera and light; ``jitter`` shifts the image by a fraction of a pixel (x right, y down)."""
        vp = camera.view_projection
        if jitter != (0.0, 0.0):
            shift = np.eye(4)
            shift[0, 3] = 2.0 * jitter[0] / camera.width
            shift[1, 3] = -2.0 * jitter[1] / camera.height
            vp = shift @ vp
        if self._near_defines is not None:
            key = np.asarray(vp, dtype=np.float64).tobytes()
            if key != self._near_key:  # (a view drawn again, as timing does, keeps its choice)
                m, n = self.detail.grid.shape[:2]
                bound = footprint_cells_bound(self.mesh.positions, self.mesh.faces, self.mesh.uvs, vp,
                                              self.size, (n, m))
                scale = far_blend_scale(int(self.defines["CONFIG_AA_SAMPLES"]))
                self._near, self._near_key = bound < scale * FAR_BLEND_START, key
                self._far_reach = bound >= scale * FAR_BLEND_FULL and footprint_cells_share(
                    self.mesh.positions, self.mesh.faces, self.mesh.uvs, vp, self.size, (n, m),
                    scale * FAR_BLEND_FULL) >= FAR_PASS_MIN_SHARE
        empty = self._empty_variant(self._near)
        far = self._far_variant()
        for program in (self.program,) + ((empty[0],) if empty else ()) + ((far[0],) if far else ()):
            self._upload(program, vp, camera, light)
        if self.msaa:
            self._coverage["u_view_projection"].write(np.asarray(vp, dtype=np.float32).T.copy().tobytes())
            self._resolve["u_near_far"].value = (float(camera.near), float(camera.far))
            self._resolve_box = screen_box(self.mesh.positions, vp, self.size)
            edges = outline_edges(self.mesh.positions, self.mesh.faces, self._edges, camera.eye)
            quads = np.concatenate([edge_quads(self.mesh.positions, edges, vp, self.size),
                                    section_quads(self.mesh.positions, self.mesh.faces, vp, self.size)])
            self._mark_vertices = len(quads)
            if len(quads):
                if quads.nbytes > self._mark_vbo.size:
                    self._mark_vbo.orphan(2 * quads.nbytes)
                self._mark_vbo.write(quads.tobytes())

    def _upload(self, program: moderngl.Program, vp: np.ndarray, camera: Camera, light: tuple[float, float]) -> None:
        """The view, light, base material and detail uniforms of one of the surface programs."""
        upload_view_and_light(program, vp, camera, light, self.options.light_color, self.options.ambient)

        def setter(name: str, value: object) -> None:
            set_uniform(program, name, value)

        m = self.base_material
        setter("u_base_diffuse", tuple(m.diffuse))
        setter("u_base_specular", tuple(m.specular))
        setter("u_base_shininess", float(m.shininess))
        if self.detail is not None:
            self.detail.set_uniforms(setter)
            # the facet loops' bound as a uniform (a constant one gets unrolled, slower on llvmpipe)
            setter("u_point_limit", int(self.defines.get("CONFIG_MAX_HITS", 16)) - 1)
            if "u_aa_offsets" in program:
                offsets = subpixel_offsets(int(self.defines["CONFIG_AA_SAMPLES"]))
                program["u_aa_offsets"].write(np.asarray(offsets, dtype="f4").tobytes())

    # -- drawing -----------------------------------------------------------------------------------

    def draw(self) -> None:
        """One draw of the mesh into ``fbo``; with MSAA, then the coverage passes and the resolve."""
        self.shaded_fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.shaded_fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        Detail.bind(self._textures)
        empty = self._empty_variant(self._near)
        if empty is not None:
            # the empty pass first: where it shades the visible fragment, the surface program's fragment
            # there has the same depth and fails the depth test (LESS), which skips whole blocks of them
            draw_front_then_back(self.ctx, empty[1])
        far = self._far_variant()
        if far is not None:
            # the far pass likewise: the fragments the far views' statistics alone shade
            draw_front_then_back(self.ctx, far[1])
        draw_front_then_back(self.ctx, self.vao)
        if self.msaa:
            for target in (self.coverage_fbo, self.centre_fbo):
                target.use()
                target.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
                self._coverage_vao.render(moderngl.TRIANGLES)
            # the outline's pixels marked (depth 0.9995 on 0), the shaded pixels copied, then the resolve
            # over the marks alone (depth 0.5 < 0.9995; whole blocks that fail the test are skipped) and
            # over the mesh's box on screen: a pixel no outline edge crosses keeps its own colour and AOVs,
            # as the resolve would give it, and one with no coverage stays cleared, which read_frame turns
            # into the background as the resolve would
            self.fbo.use()
            self.fbo.clear(0.0, 0.0, 0.0, 0.0)
            # the marks, the copies and the resolve within the box alone (moderngl keeps a scissor box per
            # framebuffer, applied when it is bound)
            self._mark_fbo.use()
            self.ctx.scissor = self._resolve_box
            self._mark_fbo.clear(depth=0.0)
            self.ctx.depth_func = "1"
            if self._mark_vertices:
                self._mark_vao.render(moderngl.TRIANGLES, vertices=self._mark_vertices)
            self.ctx.depth_func = "<"
            for src, dst in self._copies:
                self.ctx.copy_framebuffer(dst, src)
            self.ctx.scissor = None
            self.fbo.use()
            self.ctx.scissor = self._resolve_box
            self.fbo.depth_mask = False
            for k, tex in enumerate(self._resolve_inputs):
                tex.use(location=k)
            self._resolve_vao.render(moderngl.TRIANGLES, vertices=3)
            self.ctx.scissor = None
            self.fbo.depth_mask = True
            self.ctx.disable(moderngl.DEPTH_TEST)

    def read(self) -> Frame:
        return read_frame(self.fbo, self.size, self.options.background)

    def render(self, camera: Camera, light: tuple[float, float], samples: int = 1) -> Frame:
        """One frame. ``samples > 1``: the colour is the box-filtered mean of that many stratified
        sub-pixel samples (plain supersampling); the AOVs stay point-sampled at the pixel centres."""
        self.set_scene(camera, light)
        self.draw()
        frame = self.read()
        if samples > 1:
            acc = np.zeros_like(frame.color)
            for jitter in subpixel_offsets(samples):
                self.set_scene(camera, light, jitter)
                self.draw()
                acc += self.read().color
            frame.color = acc / samples
        return frame

    def time(self, camera: Camera, light: tuple[float, float], frames: int = 7, warmup: int = 2,
             samples_per_pixel: int = 1) -> Timing:
        """Median ms per frame over ``frames`` draws after ``warmup`` draws, ``ctx.finish()`` around each
        (a frame of ``samples_per_pixel`` > 1 is that many draws)."""
        offsets = subpixel_offsets(samples_per_pixel) if samples_per_pixel > 1 else [(0.0, 0.0)]
        self.set_scene(camera, light)

        def frame() -> None:
            for jitter in offsets:
                if len(offsets) > 1:
                    self.set_scene(camera, light, jitter)
                self.draw()

        return time_frames(self.ctx, self.draw, frame, frames, warmup)

    def release(self) -> None:
        # moderngl rebinds the previously bound framebuffer when it creates one: never leave a released
        # framebuffer bound (a standalone context has no default framebuffer to fall back to)
        parking_framebuffer(self.ctx).use()
        variants = [obj for programs in (self._programs, self._empty_programs,
                                         {0: self._far_program} if self._far_program else {})
                    for pair in programs.values() for obj in reversed(pair)]
        for obj in (*self._textures, *self._targets, self._depth, self.fbo, *variants, self._vbo, self._ibo,
                    *self._extra):
            obj.release()


def time_frames(ctx: moderngl.Context, warm: Callable[[], None], frame: Callable[[], None], frames: int,
                warmup: int) -> Timing:
    """Median ms of ``frame()`` over ``frames`` calls after ``warmup`` calls of ``warm()``, with
    ``ctx.finish()`` around each."""
    for _ in range(warmup):
        warm()
        ctx.finish()
    samples = []
    for _ in range(max(frames, 1)):
        ctx.finish()
        t0 = time.perf_counter()
        frame()
        ctx.finish()
        samples.append((time.perf_counter() - t0) * 1e3)
    return Timing(frames=len(samples), warmup=warmup, ms_per_frame=statistics.median(samples), ms_all=samples)


def time_interleaved(ctx: moderngl.Context, draws: Mapping[str, Callable[[], None]], frames: int,
                     warmup: int) -> dict[str, Timing]:
    """Every one of ``draws`` timed in rounds: ``warmup`` untimed rounds, then ``frames`` rounds that draw
    each in turn, ``ctx.finish()`` around each draw; per draw the median ms. Timed one after another, a
    method measured while the machine was slow (a shared VM, a GPU changing clocks) looks slow; taken in
    rounds a drift slows them all alike, and ``ms_all[i]`` of two draws are the same round's, so their
    ratio round by round shows how steady a comparison is."""
    for _ in range(warmup):
        for draw in draws.values():
            draw()
            ctx.finish()
    samples: dict[str, list[float]] = {label: [] for label in draws}
    for _ in range(max(frames, 1)):
        for label, draw in draws.items():
            ctx.finish()
            t0 = time.perf_counter()
            draw()
            ctx.finish()
            samples[label].append((time.perf_counter() - t0) * 1e3)
    return {label: Timing(frames=len(v), warmup=warmup, ms_per_frame=statistics.median(v), ms_all=v)
            for label, v in samples.items()}


def subpixel_offsets(n: int) -> list[tuple[float, float]]:
    """``n`` stratified sub-pixel offsets in (−0.5, 0.5)²: a k×k grid when ``n = k²``, else a
    Hammersley set (deterministic, so renders are reproducible)."""
    k = int(round(n**0.5))
    if k * k == n:
        return [((i + 0.5) / k - 0.5, (j + 0.5) / k - 0.5) for j in range(k) for i in range(k)]
    out = []
    for i in range(n):
        x, f, b = 0.0, 0.5, i
        while b:
            x += f * (b & 1)
            b >>= 1
            f *= 0.5
        out.append(((i + 0.5) / n - 0.5, x + 0.5 / n - 0.5))
    return out
