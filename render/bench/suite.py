"""``path-detail bench``: what accuracy costs in time and memory, against relief mapping (paper §6).

From the command line (``cli/bench_cmd.py``)::

    path-detail bench                                  # the bundled scenes on samples/plane.obj
    path-detail bench samples/bricks.paths.json --quick -o bench-out/
    path-detail bench samples/sphere.obj --size 384    # a model: its sidecar detail on its own mesh

From Python: ``run_bench(scenes, config, out_dir)`` → the results dict (also ``bench.json``), with
``bench.md`` and the plots written into ``out_dir``.

What it measures, per scene and view (close, middle, far, grazing):

- FLIP error (and PSNR) against the path shader at ``reference_samples`` samples per pixel, and median
  ms/frame (``ctx.finish()`` around each draw, after a warm-up), for point sampling, ``--aa``, plain
  supersampling (2, 4, 16 spp), relief mapping at each R with and without 4× FSAA, and optionally the
  geometry baseline; the Pareto front of (ms, FLIP) is marked;
- texture bytes of each method (the paper's Table 1 beside relief mapping's maps);
- the grid-resolution sweep of Figure 14: memory and ms/frame against grid resolution at three view
  elevations;
- the specialized shader variant against the generic (all-on) one;
- encode time of each scene, and the vectorize time of its rasterized height map (a callback from the
  CLI, since ``render`` does not import ``vectorize``);
- the exact CPU method (``render/reference/image.py``: the point-membership march of the solid, bisected to
  its surface) against the path shader's point sampling on the same image, at ``cpu_reference_size``² for
  each view of a scene on ``samples/plane.obj``: the shader's speed-up beside the paper's 1500×.

Every ratio is between methods measured in the same run on the same context.
"""

from __future__ import annotations

import json
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from path_detail.encode.errors import InputError
from path_detail.encode.tolerances import BENCH_VIEWS, DEFAULT_FOV, DEFAULT_LIGHT, REFERENCE_SAMPLES

from ..baselines.relief import mip_chain_texels
from ..camera import orbit_camera
from ..compare import MethodSet, MethodSpec, flip_error, psnr
from ..context import get_context, gl_renderer
from ..detail import Detail, as_detail, find_sidecar, load_detail
from ..mesh import MeshData, load_mesh
from ..renderer import Renderer, RenderOptions, time_interleaved

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
DEFAULT_SCENES = ("bricks.paths.json", "crossing.paths.json", "curve.paths.json", "letters.paths.json")
LIGHT = DEFAULT_LIGHT

#: the paper's speed-up of its shader over the exact CPU method of its reference [17] (section 6, Figure 13)
PAPER_CPU_SPEEDUP = 1500.0
H_AGREE_TOL = 1e-4  # texture units: a shader hit height "agrees" with the CPU reference's this closely

@dataclass
class BenchConfig:
    """What to run. Views are ``name → (azimuth, elevation, distance in bounding radii)``."""

    preset: str = "full"
    size: int = 512
    views: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(BENCH_VIEWS))
    resolutions: tuple[int, ...] = (256, 512, 1024, 2048)
    samples: tuple[int, ...] = (2, 4, 16)
    reference_samples: int = REFERENCE_SAMPLES
    frames: int = 5
    warmup: int = 1
    map_supersample: int | None = None  # None: 4 up to 1024², 2 above
    grid_sweep: tuple[int, ...] = (4, 8, 16, 32, 64, 128, 256)
    grid_elevations: tuple[float, ...] = (80.0, 45.0, 15.0)
    geometry: int | None = 512  # density of the geometry baseline (None: skip)
    variants: bool = True
    cpu_reference_size: int | None = 128  # image side for the exact CPU method and its shader rival (None: skip)

    @classmethod
    def quick(cls) -> BenchConfig:
        """Under 2 minutes on a 2-core llvmpipe machine (one scene)."""
        return cls(preset="quick", size=256, views={"close": (20.0, 55.0, 0.55), "middle": (30.0, 40.0, 1.5)},
                   resolutions=(256, 512), samples=(4,), reference_samples=16, frames=3, warmup=1,
                   map_supersample=2, grid_sweep=(8, 32, 128), grid_elevations=(80.0, 45.0, 15.0),
                   geometry=None, cpu_reference_size=64)

    @classmethod
    def tiny(cls) -> BenchConfig:
        """For tests: a few seconds."""
        return cls(preset="tiny", size=48, views={"middle": (30.0, 40.0, 1.5)}, resolutions=(64,), samples=(4,),
                   reference_samples=4, frames=1, warmup=0, map_supersample=1, grid_sweep=(8, 32),
                   grid_elevations=(80.0, 15.0), geometry=None, cpu_reference_size=16)


@dataclass
class Scene:
    """One bench scene: its name, mesh, parsed paths scene and encoding (grid and data: what the encode
    time and the memory figures are of); ``on_plane`` when the mesh is ``samples/plane.obj`` (the only
    mesh the exact CPU method marches). ``drawn``: the detail the methods draw, loaded as ``render``
    loads the source (``load_detail``, with the far-view pyramid that ``render --aa`` builds), so the
    bench times and measures the images a user gets."""

    name: str
    source: str
    mesh: MeshData
    scene: object
    encoded: object
    encode_seconds: float
    on_plane: bool = False
    drawn: Detail | None = None

    def detail(self) -> Detail:
        """The detail every method draws (point sampling never uploads the pyramid; ``MethodSet`` counts
        its bytes for the methods that read it)."""
        return self.drawn if self.drawn is not None else as_detail(self.encoded.encoded, self.name)


def load_bench_scene(path: str | Path, plane: Path | None = None) -> Scene:
    """A ``.paths.json`` / ``.svg`` (drawn on ``samples/plane.obj``) or a mesh with a sidecar detail file."""
    from path_detail.encode.encoder import encode_scene, load_any

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such scene file")
    name = path.name.lower()
    if name.endswith((".paths.json", ".json", ".svg")):
        mesh_path = Path(plane or SAMPLES / "plane.obj")
        mesh = load_mesh(mesh_path)
        detail_path = path
    else:
        mesh_path = path
        mesh = load_mesh(path)
        side = find_sidecar(path)
        if side is None or side.suffix.lower() == ".exr":
            raise InputError(f"{path}: the bench needs a .paths.json or .svg sidecar (relief maps are "
                             "rasterized from the paths)")
        detail_path = side
    scene = load_any(detail_path).scene
    times, res = [], None
    for _ in range(3):
        t0 = time.perf_counter()
        res = encode_scene(scene, source=str(detail_path))
        times.append(time.perf_counter() - t0)
    stem = detail_path.name.split(".")[0]
    label = stem if detail_path == path else f"{path.stem}+{stem}"
    on_plane = mesh_path.resolve() == (SAMPLES / "plane.obj").resolve()
    # what render draws, with the pyramid render --aa builds (untimed: the encode time above is that of
    # the grid and data, as `encode` without --far)
    drawn = load_detail(detail_path, far=True)
    return Scene(label, str(path), mesh, scene, res, statistics.median(times), on_plane, drawn)


def _specs(cfg: BenchConfig) -> list[MethodSpec]:
    specs = [MethodSpec("path"), MethodSpec("path", aa=True)]
    specs += [MethodSpec("path", samples=n) for n in cfg.samples if n > 1]
    for r in cfg.resolutions:
        specs += [MethodSpec("relief", resolution=r), MethodSpec("relief", resolution=r, fsaa=True)]
    if cfg.geometry:
        specs.append(MethodSpec("geometry", resolution=cfg.geometry))
    return specs


def run_bench(scenes: list[str | Path], cfg: BenchConfig, out_dir: str | Path,
              progress: Callable[[str, int], None] | None = None,
              vectorize_timer: Callable[[np.ndarray], dict] | None = None,
              vectorize_note: str = "") -> dict:
    """Run the bench on ``scenes`` and write ``bench.json``, ``bench.md`` and the plots into ``out_dir``.

    ``progress(description, total_steps)`` is called before each step; ``vectorize_timer(height)`` times
    the vectorizer on a height map ``(H, W) float32`` (texture units, row 0 at v = 1) and returns its stats.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ctx = get_context()
    t_start = time.perf_counter()
    paths = [Path(s) for s in scenes] or [SAMPLES / s for s in DEFAULT_SCENES]
    size = (cfg.size, cfg.size)
    results: dict = {
        "config": {**asdict(cfg), "views": {k: list(v) for k, v in cfg.views.items()}},
        "gl_renderer": gl_renderer(ctx), "gl_version": ctx.version_code, "machine": platform.machine(),
        "cpus": _cpus(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "scenes": [], "accuracy": [], "memory": [], "grid_sweep": [], "variants": [], "cpu_reference": [],
        "skipped": [], "notes": [],
    }
    loaded = [load_bench_scene(p) for p in paths]
    specs = _specs(cfg)
    steps_total = len(loaded) * (len(cfg.views) + 2 + bool(cfg.variants) + bool(cfg.cpu_reference_size)) + 1
    step = 0

    def tick(text: str) -> None:
        nonlocal step
        step += 1
        if progress is not None:
            progress(text, steps_total)

    for sc in loaded:
        detail = sc.detail()
        rep = sc.encoded.report()
        entry = {"name": sc.name, "source": sc.source, "mesh": Path(sc.mesh.source).name,
                 "triangles": int(len(sc.mesh.faces)), "encode_seconds": sc.encode_seconds,
                 "grid": rep["grid"], "data": rep["data"], "path_bytes": int(rep["bytes"]),
                 "elements": rep["elements"], "map_seconds": {}}
        methods = MethodSet(sc.mesh, sc.scene, detail, size)
        if cfg.map_supersample is not None:
            from ..baselines.relief import relief_maps

            for r in cfg.resolutions:
                methods._maps[r] = relief_maps(sc.scene, r, cfg.map_supersample)
        for r in cfg.resolutions:
            tick(f"{sc.name}: relief maps {r}²")
            m = methods.maps(r)
            entry["map_seconds"][str(r)] = round(m.seconds, 3)
            entry.setdefault("map_supersample", {})[str(r)] = m.supersample
        for view_name, view in cfg.views.items():
            tick(f"{sc.name}: {view_name} view")
            cam = orbit_camera(sc.mesh.centre, sc.mesh.radius, view, DEFAULT_FOV, size)
            ref = methods.reference(cam, LIGHT, cfg.reference_samples)
            done = []
            # every method's image first; then the path and relief methods timed in rounds, each once a
            # round (time_interleaved: a drift of the machine's speed slows them all alike); the geometry
            # baseline times itself
            ran = []
            for spec in specs:
                try:
                    draw = methods.frame_draw(spec, cam, LIGHT)
                    res = methods.run(spec, cam, LIGHT, frames=0 if draw is not None else cfg.frames,
                                      warmup=cfg.warmup)
                except Exception as exc:  # the geometry baseline may be unavailable: say so and go on
                    line = f"{spec.name}: {' '.join(str(exc).split())}"
                    if line not in results["skipped"]:
                        results["skipped"].append(line)
                    continue
                ran.append((spec, res, draw))
            if cfg.frames > 0:
                timed = time_interleaved(get_context(), {spec.name: d for spec, _, d in ran if d is not None},
                                         cfg.frames, cfg.warmup)
                for spec, res, _ in ran:
                    if spec.name in timed:
                        res.ms = timed[spec.name].ms_per_frame
            for spec, res, _ in ran:
                res.flip, res.flip_map = flip_error(ref.color, res.color)
                done.append(res)
                results["accuracy"].append({
                    "scene": sc.name, "view": view_name, "method": spec.name, "kind": spec.kind,
                    "samples": spec.samples, "aa": spec.aa, "resolution": spec.resolution, "fsaa": spec.fsaa,
                    "ms": res.ms, "flip": res.flip, "psnr": psnr(ref.color, res.color), "bytes": res.texture_bytes,
                })
                if spec.kind == "geometry":
                    entry["geometry_triangles"] = res.extra.get("triangles")
            if view_name in ("middle", "close") and not entry.get("image"):
                entry["image"] = _save_view(out, f"{sc.name}-{view_name}.png", ref, done, cam, cfg)
        # memory: the path textures against relief maps at every R of the issue (analytic for R not run)
        results["memory"].append({"scene": sc.name, "method": "path (grid + data)", "bytes": entry["path_bytes"]})
        for r in sorted({*cfg.resolutions, 256, 512, 1024, 2048}):
            results["memory"].append({"scene": sc.name, "method": f"relief {r}²",
                                      "bytes": mip_chain_texels(r) * 8 + r * r})
        if cfg.variants:
            tick(f"{sc.name}: specialized vs generic")
            results["variants"].append(_variants(sc, detail, cfg))
        if cfg.cpu_reference_size:
            tick(f"{sc.name}: the exact CPU method")
            if sc.on_plane:
                results["cpu_reference"] += _cpu_reference(sc, detail, cfg)
            else:
                results["skipped"].append(f"exact CPU method on {sc.name}: the CPU reference marches only "
                                          "samples/plane.obj's tile")
        tick(f"{sc.name}: vectorize")
        if vectorize_timer is not None:
            hm = methods.maps(cfg.resolutions[0]).height
            try:
                entry["vectorize"] = {"resolution": int(hm.shape[0]), **vectorize_timer(hm)}
            except Exception as exc:  # the vectorizer is someone else's, still in progress: report, go on
                entry["vectorize"] = {"error": " ".join(str(exc).split())[:200]}
        else:
            entry["vectorize"] = {"error": vectorize_note or "not measured"}
        methods.release()
        results["scenes"].append(entry)
    tick("grid-resolution sweep")
    sweep_scene = next((s for s in loaded if s.name.startswith("curve")), loaded[0])
    results["grid_sweep"] = _grid_sweep(sweep_scene, cfg)
    results["grid_sweep_scene"] = sweep_scene.name
    results["targets"] = check_targets(results, cfg)
    results["seconds"] = round(time.perf_counter() - t_start, 1)
    from .report import write_markdown, write_plots

    results["plots"] = write_plots(results, out)
    (out / "bench.json").write_text(json.dumps(results, indent=2, allow_nan=False, default=_json) + "\n")
    write_markdown(results, out / "bench.md")
    return results


def _json(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(type(x).__name__)


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _save_view(out: Path, name: str, ref, done: list, cam, cfg: BenchConfig) -> str:
    """A labelled comparison image of one view: point sampling, --aa, 4 spp and relief at the middle R."""
    from ..compare import Comparison, write_comparison

    r = cfg.resolutions[len(cfg.resolutions) // 2]
    keep = ("path (1 spp)", "path --aa", "path 4 spp", f"relief {r}²", f"relief {r}² 4x FSAA")
    picked = [d for k in keep for d in done if d.name == k]
    write_comparison(out / name, Comparison(ref, picked, cam, LIGHT))
    return name


def _variants(sc: Scene, detail, cfg: BenchConfig) -> dict:
    """Specialized against generic shader variant at the middle (or first) view."""
    view = cfg.views.get("middle", next(iter(cfg.views.values())))
    size = (cfg.size, cfg.size)
    cam = orbit_camera(sc.mesh.centre, sc.mesh.radius, view, DEFAULT_FOV, size)
    row = {"scene": sc.name}
    for generic in (False, True):
        r = Renderer(sc.mesh, size, detail, RenderOptions(generic=generic))
        row["generic_ms" if generic else "specialized_ms"] = r.time(cam, LIGHT, frames=cfg.frames,
                                                                    warmup=cfg.warmup).ms_per_frame
        row["generic_defines" if generic else "specialized_defines"] = dict(r.defines)
        r.release()
    row["speedup"] = row["generic_ms"] / row["specialized_ms"]
    return row


def _cpu_reference(sc: Scene, detail, cfg: BenchConfig) -> list[dict]:
    """The exact CPU method against the path shader on the same image, per view.

    Both draw each view at ``cpu_reference_size``² (the CPU reference takes seconds per image there): the
    CPU reference's wall time of one image (:func:`render.reference.image.reference`: camera rays, the
    march and bisection, feature ids; the solid's set-up not counted), and the shader's median ms/frame of
    point sampling without shadows (the reference traces none), after the image it draws. ``agree``: the
    share of pixels both cover whose hit heights agree within :data:`H_AGREE_TOL`.
    """
    from path_detail.encode.solid import Solid

    from ..reference.image import reference

    n = int(cfg.cpu_reference_size)
    size = (n, n)
    solid = Solid(sc.encoded.elements)
    r = Renderer(sc.mesh, size, detail, RenderOptions(shadows=False))
    rows = []
    try:
        for view_name, view in cfg.views.items():
            cam = orbit_camera(sc.mesh.centre, sc.mesh.radius, view, DEFAULT_FOV, size)
            t0 = time.perf_counter()
            ref = reference(solid, cam)
            cpu_s = time.perf_counter() - t0
            frame = r.render(cam, LIGHT)
            ms = r.time(cam, LIGHT, frames=cfg.frames, warmup=cfg.warmup).ms_per_frame
            covered = ref.hit & (frame.hit[..., 3] > 0)
            agree = float((np.abs(frame.hit[..., 0] - ref.h)[covered] < H_AGREE_TOL).mean()) if covered.any() else None
            rows.append({"scene": sc.name, "view": view_name, "size": n, "pixels": int(ref.hit.sum()),
                         "cpu_seconds": cpu_s, "shader_ms": ms, "speedup": cpu_s * 1e3 / ms,
                         "paper_speedup": PAPER_CPU_SPEEDUP, "agree": agree,
                         "shader": "path (1 spp), no shadows"})
    finally:
        r.release()
    return rows


def _grid_sweep(sc: Scene, cfg: BenchConfig) -> list[dict]:
    """Figure 14: memory and ms/frame of the path shader against grid resolution, three elevations."""
    from path_detail.encode.encoder import encode_scene

    size = (cfg.size, cfg.size)
    rows = []
    for g in cfg.grid_sweep:
        t0 = time.perf_counter()
        res = encode_scene(sc.scene, grid=g)
        enc_s = time.perf_counter() - t0
        detail = as_detail(res.encoded, f"{sc.name}@{g}")
        r = Renderer(sc.mesh, size, detail)
        for el in cfg.grid_elevations:
            cam = orbit_camera(sc.mesh.centre, sc.mesh.radius, (30.0, el, 1.5), DEFAULT_FOV, size)
            ms = r.time(cam, LIGHT, frames=cfg.frames, warmup=cfg.warmup).ms_per_frame
            rows.append({"grid": g, "elevation": el, "ms": ms, "bytes": int(res.encoded.nbytes),
                         "encode_seconds": enc_s, "max_list": int(detail.number("max_list", 1))})
        r.release()
    return rows


def _rows(results: dict, view: str | None = None) -> list[dict]:
    return [a for a in results["accuracy"] if view is None or a["view"] == view]


def check_targets(results: dict, cfg: BenchConfig) -> list[dict]:
    """The speed, accuracy and memory targets at every view, each ``met`` True / False / None (not measured)."""
    out = []
    views = list(cfg.views)
    for sc in results["scenes"]:
        name = sc["name"]
        for view in views:
            rows = {a["method"]: a for a in results["accuracy"] if a["scene"] == name and a["view"] == view}
            point = rows.get("path (1 spp)")
            rel1024 = rows.get("relief 1024²")
            if point and rel1024:
                out.append({"scene": name, "view": view, "target": "point sampling ≤ relief 1024² (ms)",
                            "met": point["ms"] <= rel1024["ms"],
                            "detail": f"{point['ms']:.1f} ms vs {rel1024['ms']:.1f} ms "
                                      f"({point['ms'] / rel1024['ms']:.2f}×)"})
            else:
                out.append({"scene": name, "view": view, "target": "point sampling ≤ relief 1024² (ms)",
                            "met": None, "detail": "relief 1024² not in this run"})
            aa = rows.get("path --aa")
            if aa is not None and point:
                out.append({"scene": name, "view": view, "target": "--aa ≤ 2× point sampling (ms)",
                            "met": aa["ms"] <= 2.0 * point["ms"],
                            "detail": f"{aa['ms']:.1f} ms vs {point['ms']:.1f} ms ({aa['ms'] / point['ms']:.2f}×)"})
            fsaa = [a for a in rows.values() if a["kind"] == "relief" and a["fsaa"]]
            reliefs = [a for a in rows.values() if a["kind"] == "relief" and a["resolution"] <= 2048]
            if aa is not None:
                # relief with 4x FSAA at 1024² when run, else the fastest one that was
                ref_fsaa = rows.get("relief 1024² 4x FSAA") or min(fsaa, key=lambda a: a["ms"], default=None)
                if ref_fsaa is not None:
                    out.append({"scene": name, "view": view, "target": "--aa ≤ relief 4× FSAA (ms)",
                                "met": aa["ms"] <= ref_fsaa["ms"],
                                "detail": f"{aa['ms']:.1f} ms vs {ref_fsaa['method']} {ref_fsaa['ms']:.1f} ms"})
                best = min(reliefs, key=lambda a: a["flip"], default=None)
                if best is not None:
                    out.append({"scene": name, "view": view, "target": "--aa FLIP < relief at every R ≤ 2048²",
                                "met": aa["flip"] < best["flip"],
                                "detail": f"{aa['flip']:.4f} vs best relief ({best['method']}) {best['flip']:.4f}"})
        # memory: independent of the view
        r = 1024
        relief_bytes = mip_chain_texels(r) * 8 + r * r
        out.append({"scene": name, "view": "-", "target": "memory ≥ 10× below relief 1024²",
                    "met": sc["path_bytes"] * 10 <= relief_bytes,
                    "detail": f"{sc['path_bytes'] / 1024:.1f} KB vs {relief_bytes / 1024:.0f} KB "
                              f"({relief_bytes / max(sc['path_bytes'], 1):.0f}× less)"})
    return out
