"""Side-by-side comparisons of the path shader with its baselines, labelled with time, memory and error.

From the command line (``cli/render_cmd.py``)::

    path-detail render samples/plane.obj --compare relief,geometry -o cmp.png
    path-detail render samples/plane.obj --compare ss4,relief1024,relief1024-fsaa --view 30,20,1.2

From Python::

    methods = MethodSet(mesh, scene, detail, (256, 256))
    comp = compare(methods, ["path", "aa", "relief512", "relief512-fsaa"], camera, light)
    write_comparison("cmp.png", comp)      # one image: reference + methods, labels, insets
    methods.release()

Method names (:func:`parse_method`): ``path`` (point sampling), ``aa`` (the path shader's ``--aa``),
``ssN`` (the path shader with N stratified samples per pixel), ``reliefR`` (relief mapping at R², default
512; ``-fsaa`` adds 2×2 supersampling, the paper's "4× FSAA"), ``geometryD`` (a displaced mesh of the
R=D height map drawn as real triangles with the path renderer's shading: ``render/baselines/geometry.py``).
The reference is the path shader at ``reference_samples`` (64) samples per pixel; errors are mean FLIP
(LDR, sRGB, 67 ppd).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from path_detail.encode.errors import GeometryUnavailable, InputError
from path_detail.encode.tolerances import DEFAULT_AA_SAMPLES, REFERENCE_SAMPLES

from .baselines.relief import ReliefMaps, ReliefOptions, ReliefRenderer, relief_maps
from .camera import Camera
from .image import linear_to_srgb
from .mesh import MeshData
from .renderer import Renderer, RenderOptions, subpixel_offsets

DEFAULT_RELIEF = 512
DEFAULT_GEOMETRY = 256

_METHOD = re.compile(r"^(path|aa|ss(\d+)|relief(\d+)?(-fsaa)?|geometry(\d+)?)$")


@dataclass(frozen=True)
class MethodSpec:
    """One method: ``kind`` ``path`` / ``relief`` / ``geometry``; ``samples`` per pixel (path; with ``aa``
    the in-shader supersamples where CSG is needed, 4 by default), ``aa``,
    ``resolution`` (relief / geometry maps), ``fsaa`` (relief 2×2 supersampling)."""

    kind: str
    samples: int = 1
    aa: bool = False
    resolution: int = 0
    fsaa: bool = False

    @property
    def name(self) -> str:
        if self.kind == "path":
            if self.aa:
                return "path --aa" if self.samples in (1, DEFAULT_AA_SAMPLES) else f"path --aa --samples {self.samples}"
            return "path (1 spp)" if self.samples == 1 else f"path {self.samples} spp"
        if self.kind == "relief":
            return f"relief {self.resolution}²" + (" 4x FSAA" if self.fsaa else "")
        return f"geometry {self.resolution}²"


def parse_method(text: str) -> MethodSpec:
    """``path``, ``aa``, ``ss16``, ``relief``, ``relief1024``, ``relief1024-fsaa``, ``geometry512``."""
    m = _METHOD.match(text.strip().lower())
    if not m:
        raise InputError(f"unknown method {text!r} (path, aa, ssN, reliefR[-fsaa], geometryD)")
    word = m.group(1)
    if word == "path":
        return MethodSpec("path")
    if word == "aa":
        return MethodSpec("path", aa=True)
    if m.group(2):
        n = int(m.group(2))
        if not 1 <= n <= 1024:
            raise InputError.at(text, "samples must be 1-1024")
        return MethodSpec("path", samples=n)
    if word.startswith("relief"):
        r = int(m.group(3) or DEFAULT_RELIEF)
        if not 2 <= r <= 8192:
            raise InputError.at(text, "relief resolution must be 2-8192")
        return MethodSpec("relief", resolution=r, fsaa=bool(m.group(4)))
    d = int(m.group(5) or DEFAULT_GEOMETRY)
    if not 2 <= d <= 4096:
        raise InputError.at(text, "geometry density must be 2-4096")
    return MethodSpec("geometry", resolution=d)


def parse_methods(text: str) -> list[MethodSpec]:
    """A comma-separated list (``--compare relief,geometry``)."""
    return [parse_method(t) for t in text.split(",") if t.strip()]


@dataclass
class Result:
    """One method's frame: ``color`` ``(H, W, 3) float32`` linear; ``ms`` median ms/frame (None if not
    timed); ``texture_bytes``; ``flip`` mean FLIP against the reference (None before :func:`compare`)."""

    name: str
    color: np.ndarray
    ms: float | None
    texture_bytes: int
    flip: float | None = None
    flip_map: np.ndarray | None = None
    notes: str = ""
    extra: dict = field(default_factory=dict)


def relief_supersample(resolution: int) -> int:
    """Samples per axis per texel when rasterizing relief maps: 4 up to 1024², 2 above (time)."""
    return 4 if resolution <= 1024 else 2


class MethodSet:
    """Renderers for one mesh + scene at one output ``size``, created on first use and reused across views.

    ``scene``: the validated paths scene (``path_detail.encode.paths.Scene``) the relief maps are
    rasterized from; ``detail``: its encoding for the path shader (``render.detail.Detail``).
    """

    def __init__(self, mesh: MeshData, scene, detail, size: tuple[int, int], shadows: bool = True,
                 generic: bool = False, map_cache: bool = True) -> None:
        self.mesh, self.scene, self.detail, self.size = mesh, scene, detail, size
        self.shadows, self.generic, self.map_cache = shadows, generic, map_cache
        self._path: dict[bool, Renderer] = {}
        self._relief: dict[tuple[int, bool], ReliefRenderer] = {}
        self._maps: dict[int, ReliefMaps] = {}

    @property
    def detail_bytes(self) -> int:
        return int(self.detail.grid.nbytes + self.detail.data.nbytes) if self.detail is not None else 0

    def path_renderer(self, aa: bool = False, aa_samples: int = DEFAULT_AA_SAMPLES) -> Renderer:
        key = (aa, aa_samples if aa else 0)
        if key not in self._path:
            opts = RenderOptions(shadows=self.shadows, generic=self.generic, aa=aa, aa_samples=aa_samples)
            self._path[key] = Renderer(self.mesh, self.size, self.detail, opts)
        return self._path[key]

    def maps(self, resolution: int) -> ReliefMaps:
        if resolution not in self._maps:
            self._maps[resolution] = relief_maps(self.scene, resolution, relief_supersample(resolution),
                                                 cache=self.map_cache)
        return self._maps[resolution]

    def relief_renderer(self, resolution: int, fsaa: bool = False, **options) -> ReliefRenderer:
        key = (resolution, fsaa)
        if options or key not in self._relief:
            opts = ReliefOptions(shadows=self.shadows, supersample=2 if fsaa else 1, **options)
            r = ReliefRenderer(self.mesh, self.size, self.maps(resolution), opts)
            if options:
                return r
            self._relief[key] = r
        return self._relief[key]

    def reference(self, camera: Camera, light: tuple[float, float], samples: int = REFERENCE_SAMPLES) -> Result:
        """The converged reference: the path shader at ``samples`` stratified samples per pixel."""
        frame = self.path_renderer(False).render(camera, light, samples=samples)
        return Result(f"reference (path {samples} spp)", frame.color[..., :3].copy(), None, self.detail_bytes)

    def _path_method(self, spec: MethodSpec) -> tuple[Renderer, int]:
        """A path method's renderer and its draws a frame: --aa one draw, its supersamples in the shader;
        else ``samples`` stratified draws."""
        r = self.path_renderer(spec.aa, spec.samples if spec.aa and spec.samples > 1 else DEFAULT_AA_SAMPLES)
        return r, 1 if spec.aa else spec.samples

    def run(self, spec: MethodSpec, camera: Camera, light: tuple[float, float], frames: int = 3,
            warmup: int = 0) -> Result:
        """Render one method's image, then (when ``frames`` > 0) time ``frames`` more draws after ``warmup``
        untimed ones (the image itself is drawn first, so no warm-up is needed by default)."""
        if spec.kind == "path":
            r, passes = self._path_method(spec)
            color = r.render(camera, light, samples=passes).color[..., :3].copy()
            ms = r.time(camera, light, frames=frames, warmup=warmup,
                        samples_per_pixel=passes).ms_per_frame if frames > 0 else None
            far = self.detail.far_nbytes if r.defines.get("VARIANT_FAR") else 0  # --aa's far-view pyramid
            return Result(spec.name, color, ms, self.detail_bytes + far,
                          extra={"defines": dict(r.defines), "samples": spec.samples, "aa": spec.aa,
                                 "far_bytes": far})
        if spec.kind == "relief":
            r = self.relief_renderer(spec.resolution, spec.fsaa)
            color = r.render(camera, light).color[..., :3].copy()
            ms = r.time(camera, light, frames=frames, warmup=warmup).ms_per_frame if frames > 0 else None
            m = r.maps
            return Result(spec.name, color, ms, m.nbytes, notes=m.format_text,
                          extra={"resolution": spec.resolution, "fsaa": spec.fsaa,
                                 "linear_steps": r.options.linear_steps, "binary_steps": r.options.binary_steps,
                                 "map_supersample": m.supersample, "map_seconds": m.seconds})
        from .baselines.geometry import render_geometry

        g = render_geometry(self.mesh, self.maps(spec.resolution), camera, light, spec.resolution,
                            frames=max(frames, 1), warmup=warmup, options=RenderOptions(shadows=self.shadows))
        return Result(spec.name, g.color, g.ms, g.nbytes, notes=f"{g.triangles} triangles",
                      extra={"triangles": g.triangles, "mesh_bytes": g.nbytes})

    def frame_draw(self, spec: MethodSpec, camera: Camera, light: tuple[float, float]) -> Callable[[], None] | None:
        """One frame of ``spec`` as ``run`` times it, a callable for ``time_interleaved`` (None: the geometry
        baseline, which times itself). It sets its scene first, since methods can share a renderer."""
        if spec.kind == "path":
            r, passes = self._path_method(spec)
            offsets = subpixel_offsets(passes) if passes > 1 else [(0.0, 0.0)]

            def frame() -> None:
                for jitter in offsets:
                    r.set_scene(camera, light, jitter)
                    r.draw()
            return frame
        if spec.kind == "relief":
            rr = self.relief_renderer(spec.resolution, spec.fsaa)

            def frame() -> None:
                rr.set_scene(camera, light)
                rr.draw()
            return frame
        return None

    def release(self) -> None:
        for r in (*self._path.values(), *self._relief.values()):
            r.release()
        self._path.clear()
        self._relief.clear()


# --- error ---------------------------------------------------------------------------------------------


def flip_error(reference: np.ndarray, test: np.ndarray) -> tuple[float, np.ndarray]:
    """Mean FLIP error and the ``(H, W) float32`` error map of two linear RGB ``(H, W, 3)`` images
    (compared as 8-bit-range sRGB, LDR FLIP, 67 pixels per degree)."""
    try:
        import flip_evaluator as flip
    except ImportError as exc:
        raise InputError("FLIP needs the flip-evaluator package (pip install flip-evaluator)") from exc
    ref = np.ascontiguousarray(linear_to_srgb(reference[..., :3]), dtype=np.float32)
    tst = np.ascontiguousarray(linear_to_srgb(test[..., :3]), dtype=np.float32)
    err, mean, _ = flip.evaluate(ref, tst, "LDR", inputsRGB=True, applyMagma=False)
    return float(mean), np.asarray(err, dtype=np.float32).reshape(ref.shape[:2])


def psnr(reference: np.ndarray, test: np.ndarray) -> float:
    """PSNR (dB) of the sRGB-encoded images (100 for identical images)."""
    a, b = linear_to_srgb(reference[..., :3]), linear_to_srgb(test[..., :3])
    mse = float(np.mean((a - b) ** 2))
    return 100.0 if mse <= 1e-10 else float(10.0 * np.log10(1.0 / mse))


@dataclass
class Comparison:
    """The reference and each method's result for one view."""

    reference: Result
    results: list[Result]
    camera: Camera
    light: tuple[float, float]
    skipped: list[str] = field(default_factory=list)  # one line per method that could not run


def compare(methods: MethodSet, specs: list[MethodSpec | str], camera: Camera, light: tuple[float, float],
            reference_samples: int = REFERENCE_SAMPLES, frames: int = 3, warmup: int = 0) -> Comparison:
    """Render the reference and every method for one view, time them and measure their FLIP error.

    A method that cannot run here (``geometry`` beyond its triangle budget) is listed in
    :attr:`Comparison.skipped` with its reason instead of failing the comparison.
    """
    ref = methods.reference(camera, light, reference_samples)
    out, skipped = [], []
    for s in specs:
        spec = parse_method(s) if isinstance(s, str) else s
        try:
            res = methods.run(spec, camera, light, frames=frames, warmup=warmup)
        except (InputError, GeometryUnavailable) as exc:
            skipped.append(f"{spec.name}: {exc}")
            continue
        res.flip, res.flip_map = flip_error(ref.color, res.color)
        res.extra["psnr"] = psnr(ref.color, res.color)
        out.append(res)
    return Comparison(ref, out, camera, light, skipped)


# --- the picture ---------------------------------------------------------------------------------------

LABEL_LINES = 4


def label_height(width: int) -> int:
    """Pixels of the label strip under a panel ``width`` wide."""
    return LABEL_LINES * max(9, width // 22)


def inset_size(width: int) -> int:
    """Side of each of the two square insets under a panel (half its width)."""
    return width // 2


def composite_size(panels: int, width: int, height: int, insets: bool = True) -> tuple[int, int]:
    """``(W, H)`` pixels of :func:`comparison_image` for ``panels`` panels of ``width × height``."""
    return panels * width, height + label_height(width) + (inset_size(width) if insets else 0)


def _windows(err: np.ndarray, side: int, count: int = 2) -> list[tuple[int, int]]:
    """Top-left corners of up to ``count`` non-overlapping ``side × side`` windows of largest mean error."""
    h, w = err.shape
    side = max(1, min(side, h, w))
    c = np.pad(np.cumsum(np.cumsum(err.astype(np.float64), 0), 1), ((1, 0), (1, 0)))
    s = c[side:, side:] - c[:-side, side:] - c[side:, :-side] + c[:-side, :-side]
    picks: list[tuple[int, int]] = []
    s = s.copy()
    for _ in range(count):
        y, x = np.unravel_index(int(np.argmax(s)), s.shape)
        picks.append((int(y), int(x)))
        s[max(0, y - side + 1): y + side, max(0, x - side + 1): x + side] = -np.inf
        if not np.isfinite(s).any():
            break
    return picks


def _crop_zoom(img: np.ndarray, y: int, x: int, side: int, out: int) -> np.ndarray:
    crop = img[y : y + side, x : x + side]
    idx = (np.arange(out) * side // out).clip(0, side - 1)
    return crop[idx][:, idx]


def _label(res: Result) -> list[str]:
    ms = "—" if res.ms is None else f"{res.ms:.1f} ms/frame"
    kb = f"{res.texture_bytes / 1024:.0f} KB" if res.texture_bytes < 10 * 1024**2 else \
        f"{res.texture_bytes / 1024**2:.1f} MB"
    flip = "FLIP —" if res.flip is None else f"FLIP {res.flip:.4f}"
    return [res.name, ms, kb, flip]


def figure_over(canvas: np.ndarray, dpi: int = 100):
    """A matplotlib figure of exactly the pixels of ``canvas`` ``(H, W, 3) uint8`` with it drawn
    pixel for pixel, for text on top: ``(figure, axes)`` in pixel coordinates, y down."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    total_h, total_w = canvas.shape[:2]
    fig = Figure(figsize=(total_w / dpi, total_h / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.imshow(canvas, interpolation="nearest", extent=(0, total_w, total_h, 0))
    ax.set_xlim(0, total_w)
    ax.set_ylim(total_h, 0)
    ax.axis("off")
    return fig, ax


def comparison_image(comp: Comparison, insets: bool = True) -> np.ndarray:
    """The figure as ``(H, W, 3) uint8`` sRGB: reference then methods left to right, each labelled with its
    name, ms/frame, texture bytes and FLIP error; under each, zoomed insets of the two windows where the
    methods differ most from the reference (marked on the panels)."""
    from matplotlib.patches import Rectangle

    panels = [comp.reference, *comp.results]
    h, w = comp.reference.color.shape[:2]
    lab = label_height(w)
    ins = inset_size(w) if insets else 0
    total_w, total_h = composite_size(len(panels), w, h, insets)
    canvas = np.full((total_h, total_w, 3), 24, dtype=np.uint8)
    side = max(4, min(w, h) // 6)
    windows: list[tuple[int, int]] = []
    if insets and comp.results:
        err = np.max([r.flip_map for r in comp.results if r.flip_map is not None], axis=0)
        windows = _windows(err, side, 2)
    for k, res in enumerate(panels):
        srgb = np.round(linear_to_srgb(res.color[..., :3]) * 255).astype(np.uint8)
        canvas[:h, k * w:(k + 1) * w] = srgb
        for j, (y, x) in enumerate(windows):
            zoom = _crop_zoom(srgb, y, x, side, ins)
            canvas[h + lab: h + lab + ins, k * w + j * ins: k * w + (j + 1) * ins] = zoom
    fig, ax = figure_over(canvas)
    dpi = fig.dpi
    line = lab / LABEL_LINES
    font = max(4.0, line * 0.72 * 72 / dpi)
    colours = ("#ffcc33", "#33ccff")
    for k, res in enumerate(panels):
        for i, text in enumerate(_label(res)):
            ax.text(k * w + 3, h + (i + 0.55) * line, text, color="white" if i else "#ffe680",
                    fontsize=font, va="center", ha="left", family="DejaVu Sans")
        for j, (y, x) in enumerate(windows):
            ax.add_patch(Rectangle((k * w + x, y), side, side, fill=False, lw=0.8, ec=colours[j]))
            ax.add_patch(Rectangle((k * w + j * ins + 0.5, h + lab + 0.5), ins - 1, ins - 1, fill=False,
                                   lw=0.8, ec=colours[j]))
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    return np.ascontiguousarray(rgba[:total_h, :total_w, :3])


def write_srgb8(path: str | Path, pixels: np.ndarray, format_suffix: str | None = None) -> None:
    """Write an ``(H, W, 3) uint8`` sRGB image with OpenImageIO (``.png``, ``.jpg``, ``.tif``)."""
    import OpenImageIO as oiio

    path = Path(path)
    fmt = (format_suffix or path.suffix).lower().lstrip(".")
    out = oiio.ImageOutput.create(fmt or str(path))
    if out is None:
        raise OSError(f"{path}: OpenImageIO cannot write this format ({oiio.geterror()})")
    h, w, c = pixels.shape
    if not out.open(str(path), oiio.ImageSpec(w, h, c, "uint8")):
        raise OSError(f"{path}: cannot write ({out.geterror()})")
    ok = out.write_image(np.ascontiguousarray(pixels, dtype=np.uint8))
    out.close()
    if not ok:
        raise OSError(f"{path}: write failed")


def write_comparison(path: str | Path, comp: Comparison, insets: bool = True,
                     format_suffix: str | None = None) -> tuple[int, int]:
    """Write :func:`comparison_image` to ``path``; returns its ``(W, H)``."""
    img = comparison_image(comp, insets)
    write_srgb8(path, img, format_suffix)
    return img.shape[1], img.shape[0]


def comparison_report(comp: Comparison) -> dict:
    """The numbers of a comparison as JSON-ready data."""
    return {
        "reference": comp.reference.name,
        "methods": [{"name": r.name, "ms_per_frame": r.ms, "texture_bytes": r.texture_bytes, "flip": r.flip,
                     "psnr": r.extra.get("psnr"), "notes": r.notes,
                     **{k: v for k, v in r.extra.items() if k != "psnr"}} for r in comp.results],
        "skipped": comp.skipped,
    }
