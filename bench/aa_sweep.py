"""The distance and grazing sweeps of ``bench/aa_bench.py --sweep`` (issue 14, item 3).

Views ``(AZIMUTH, ELEVATION, D)`` for ``D`` in :data:`DISTANCES` bounding radii, and ``(AZIMUTH, e,
GRAZING_DISTANCE)`` for ``e`` in :data:`ELEVATIONS` degrees; per view the error of each method against the
converged reference (the point-sampling shader at 64 stratified samples per pixel), as **sRGB RMSE** over
the whole image and over the interior (the pixels the mesh covers in every reference sample, eroded by 2
px), with ms/frame and the texture bytes each method reads. ``targets`` states issue 14's targets, met or
missed. Nothing here depends on how ``--aa`` is built: the renderers are asked for point sampling, ``--aa``
(with the renderer's default coverage) and ``--aa`` with multisampled coverage off, and every texture
the ``--aa`` renderer uploads is counted.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_erosion

from path_detail.encode.tolerances import DEFAULT_FOV, DEFAULT_LIGHT, REFERENCE_SAMPLES

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"

#: name → (model, detail; None: the model's sidecar)
SCENES = {"plane": ("plane.obj", "bricks.paths.json"), "cylinder": ("cylinder.obj", None),
          "sphere": ("sphere.obj", None)}
DEFAULT_SCENES = ("plane", "cylinder")
AZIMUTH, ELEVATION = 30.0, 35.0
DISTANCES = (1.0, 2.0, 4.0, 8.0, 16.0)
GRAZING_DISTANCE = 2.0
ELEVATIONS = (5.0, 10.0, 20.0, 40.0)
QUICK = {"size": 64, "distances": (1.0, 4.0, 16.0), "elevations": (10.0, 40.0), "reference_samples": 32,
         "frames": 1}
INTERIOR_EROSION = 2  # px
RELIEF_RESOLUTION = 1024
#: --aa's supersamples in the sweep's accurate setting (`--aa --samples 16`)
ACCURATE_AA_SAMPLES = 16
#: label → (kind, options); kind "path" takes (aa, msaa or None for the renderer's default, spp, and
#: optionally --aa's supersamples where CSG is needed, the default's otherwise)
METHODS: dict[str, tuple] = {
    "point": ("path", (False, None, 1)),
    "--aa": ("path", (True, None, 1)),
    "--aa, MSAA off": ("path", (True, 0, 1)),
    f"--aa --samples {ACCURATE_AA_SAMPLES}": ("path", (True, None, 1, ACCURATE_AA_SAMPLES)),
    "4 spp": ("path", (False, None, 4)),
    "16 spp": ("path", (False, None, 16)),
    f"relief {RELIEF_RESOLUTION}²": ("relief", RELIEF_RESOLUTION),
}


@dataclass
class SweepSettings:
    size: int = 128
    distances: tuple[float, ...] = DISTANCES
    elevations: tuple[float, ...] = ELEVATIONS
    reference_samples: int = REFERENCE_SAMPLES
    frames: int = 2
    scenes: tuple[str, ...] = DEFAULT_SCENES

    @classmethod
    def quick(cls, scenes: tuple[str, ...] = DEFAULT_SCENES) -> SweepSettings:
        return cls(scenes=scenes, **QUICK)


def views(settings: SweepSettings) -> list[tuple[str, float, tuple[float, float, float]]]:
    """``(sweep, x, (az, el, dist))``: the distance sweep (x = D) then the grazing sweep (x = elevation)."""
    out = [("distance", d, (AZIMUTH, ELEVATION, d)) for d in settings.distances]
    out += [("grazing", e, (AZIMUTH, e, GRAZING_DISTANCE)) for e in settings.elevations]
    return out


def srgb_rmse(reference: np.ndarray, test: np.ndarray, mask: np.ndarray | None = None) -> float | None:
    """RMSE of the sRGB-encoded RGB of two linear ``(H, W, >=3)`` images over ``mask`` ``(H, W) bool``
    (all pixels when None; None when the mask is empty)."""
    from path_detail.render.image import linear_to_srgb

    d = linear_to_srgb(reference[..., :3]) - linear_to_srgb(test[..., :3])
    if mask is not None:
        if not mask.any():
            return None
        d = d[mask]
    return float(np.sqrt(np.mean(d**2)))


def interior_mask(coverage: np.ndarray, erosion: int = INTERIOR_EROSION) -> np.ndarray:
    """Pixels the mesh covers fully (``coverage`` ``(H, W)`` in [0, 1], from the reference), eroded."""
    return binary_erosion(coverage > 0.999, iterations=erosion)


def gl_texture_bytes(textures) -> int:
    """Bytes of moderngl textures: width × height × depth × components × bytes per component, over the whole
    mip chain where the texture is sampled with mip-maps (a mip-mapping minification filter); a storage
    buffer holding the grid's or the data's texels (``CONFIG_DATA_BUFFER``) counts its size."""
    import moderngl

    mipmapped = {moderngl.NEAREST_MIPMAP_NEAREST, moderngl.LINEAR_MIPMAP_NEAREST, moderngl.NEAREST_MIPMAP_LINEAR,
                 moderngl.LINEAR_MIPMAP_LINEAR}
    total = 0
    for t in textures:
        if isinstance(t, moderngl.Buffer):
            total += t.size
            continue
        depth = getattr(t, "depth", 1) or 1
        w, h, level_bytes = t.width, t.height, t.components * int(t.dtype[1:])
        while True:
            total += w * h * depth * level_bytes
            if t.filter[0] not in mipmapped or (w == 1 and h == 1):
                break
            w, h = max(1, w // 2), max(1, h // 2)
    return total


def exr_parts(path: str | None) -> dict[str, int]:
    """Bytes of each part of an encoded EXR (``name`` → width × height × channels × bytes per channel)."""
    if not path or not str(path).lower().endswith(".exr") or not Path(path).is_file():
        return {}
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        return {}
    parts = {}
    try:
        sub = 0
        while inp.seek_subimage(sub, 0):
            spec = inp.spec()
            name = spec.getattribute("name") or f"part{sub}"
            parts[str(name)] = int(spec.image_bytes())
            sub += 1
    finally:
        inp.close()
    return parts


def run_sweep(settings: SweepSettings, advance: Callable[[str], None] = lambda _: None) -> dict:
    """Render and measure every scene × view × method; the result as a JSON-ready dict."""
    from path_detail.render.context import get_context, gl_renderer

    ctx = get_context()
    rows: list[dict] = []
    scenes: dict[str, dict] = {}
    t0 = time.perf_counter()
    for name in settings.scenes:
        scenes[name] = sweep_scene(ctx, name, settings, rows, advance)
    advance("chart edges")
    charts = chart_edges(ctx, settings)
    return {"gl_renderer": gl_renderer(ctx), "size": settings.size, "reference_samples": settings.reference_samples,
            "frames": settings.frames, "light": list(DEFAULT_LIGHT), "fov": DEFAULT_FOV, "azimuth": AZIMUTH,
            "elevation": ELEVATION, "grazing_distance": GRAZING_DISTANCE, "distances": list(settings.distances),
            "elevations": list(settings.elevations), "interior_erosion": INTERIOR_EROSION,
            "seconds": round(time.perf_counter() - t0, 1),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "scenes": scenes, "rows": rows, "targets": targets(rows, scenes), "chart_edges": charts}


class _PathRenderers:
    """The path shader's renderers of one scene, by ``(aa, msaa, aa_samples)`` (``msaa`` None: the default;
    ``aa_samples`` None: --aa's default supersamples)."""

    def __init__(self, ctx, mesh, detail, size: tuple[int, int]) -> None:
        self.ctx, self.mesh, self.detail, self.size = ctx, mesh, detail, size
        self.made: dict[tuple, object] = {}

    def get(self, aa: bool, msaa: int | None, aa_samples: int | None = None):
        from path_detail.render.renderer import Renderer, RenderOptions

        key = (aa, msaa, aa_samples)
        if key not in self.made:
            opts = RenderOptions(aa=aa)
            if msaa is not None:
                opts = dataclasses.replace(opts, msaa=msaa)
            if aa_samples is not None:
                opts = dataclasses.replace(opts, aa_samples=aa_samples)
            self.made[key] = Renderer(self.mesh, self.size, self.detail, opts, ctx=self.ctx)
        return self.made[key]

    def release(self) -> None:
        for r in self.made.values():
            r.release()


def sweep_scene(ctx, name: str, settings: SweepSettings, rows: list[dict], advance: Callable[[str], None]) -> dict:
    """Append one scene's rows to ``rows``; return its facts (texture bytes, EXR parts)."""
    from path_detail.encode.encoder import load_any
    from path_detail.render.camera import orbit_camera
    from path_detail.render.compare import MethodSet
    from path_detail.render.detail import find_sidecar, load_detail
    from path_detail.render.mesh import load_mesh

    size = (settings.size, settings.size)
    model, det = SCENES[name]
    mesh = load_mesh(SAMPLES / model)
    detail_path = SAMPLES / det if det else find_sidecar(mesh.source)
    detail = load_detail(detail_path)
    paths = _PathRenderers(ctx, mesh, detail, size)
    methods = MethodSet(mesh, load_any(detail_path).scene, detail, size)
    base_bytes = int(detail.grid.nbytes + detail.data.nbytes)
    aa_bytes = gl_texture_bytes(paths.get(True, None)._textures)
    info = {
        "model": model, "detail": detail_path.name, "grid": list(detail.grid.shape[:2]),
        "texture_bytes": {"grid+data": base_bytes, "point": gl_texture_bytes(paths.get(False, None)._textures),
                          "--aa": aa_bytes,
                          f"relief {RELIEF_RESOLUTION}²": int(methods.maps(RELIEF_RESOLUTION).nbytes)},
        "texture_growth": aa_bytes / base_bytes - 1.0,
        "exr_parts": exr_parts(detail.cache or detail.source),
    }
    for sweep, x, view in views(settings):
        advance(f"{name} {sweep} {x:g}")
        cam = orbit_camera(mesh.centre, mesh.radius, view, DEFAULT_FOV, size)
        ref = paths.get(False, None).render(cam, DEFAULT_LIGHT, samples=settings.reference_samples)
        inside = interior_mask(ref.color[..., 3])
        point_ms = None
        for label, (kind, opt) in METHODS.items():
            if kind == "path":
                aa, msaa, spp, *n = opt
                r = paths.get(aa, msaa, *n)
                img = r.render(cam, DEFAULT_LIGHT, samples=spp).color
                ms = r.time(cam, DEFAULT_LIGHT, frames=settings.frames, warmup=1,
                            samples_per_pixel=spp).ms_per_frame if settings.frames else None
            else:
                rr = methods.relief_renderer(opt)
                img = rr.render(cam, DEFAULT_LIGHT).color
                ms = rr.time(cam, DEFAULT_LIGHT, frames=settings.frames, warmup=1).ms_per_frame \
                    if settings.frames else None
            if label == "point":
                point_ms = ms
            rows.append({"scene": name, "sweep": sweep, "x": x, "view": list(view), "method": label,
                         "rmse": srgb_rmse(ref.color, img), "rmse_interior": srgb_rmse(ref.color, img, inside),
                         "interior_pixels": int(inside.sum()), "ms": ms,
                         "ms_ratio": ms / point_ms if ms and point_ms else None,
                         "finite": bool(np.isfinite(img).all())})
    paths.release()
    methods.release()
    return info


CHART_SCENE = ("rounded_box.obj", None)
CHART_VIEW = (30.0, 35.0, 2.0)


def seam_pixels(mesh, camera, eye_distance: np.ndarray) -> np.ndarray:
    """``(H, W) bool``: pixels a visible UV chart edge of ``mesh`` crosses (an edge whose two faces give
    its ends different UVs), grown by a pixel. ``eye_distance`` ``(H, W)``: the frame's ``hit[..., 1]``,
    to drop edges hidden behind the surface."""
    from scipy.ndimage import binary_dilation

    key = np.round(mesh.positions.astype(np.float64), 5)
    pos_id = np.unique(key, axis=0, return_inverse=True)[1].reshape(-1)
    seen: dict[tuple[int, int], tuple[int, int]] = {}
    seams = []
    for face in mesh.faces:
        for a, b in ((face[0], face[1]), (face[1], face[2]), (face[2], face[0])):
            pa, pb = pos_id[a], pos_id[b]
            k, ends = ((pa, pb), (a, b)) if pa < pb else ((pb, pa), (b, a))
            if k in seen:
                o = seen[k]
                same = np.allclose(mesh.uvs[o[0]], mesh.uvs[ends[0]]) and np.allclose(mesh.uvs[o[1]], mesh.uvs[ends[1]])
                if not same:
                    seams.append(ends)
            else:
                seen[k] = ends
    h, w = eye_distance.shape
    mask = np.zeros((h, w), dtype=bool)
    vp = camera.view_projection
    for a, b in seams:
        t = np.linspace(0.0, 1.0, 64)[:, None]
        pts = (1 - t) * mesh.positions[a] + t * mesh.positions[b]
        clip = np.c_[pts, np.ones(len(pts))] @ vp.T
        ndc = clip[:, :3] / clip[:, 3:4]
        px = ((ndc[:, 0] + 1) * 0.5 * w).astype(int)
        py = ((1 - ndc[:, 1]) * 0.5 * h).astype(int)
        ok = (px >= 0) & (px < w) & (py >= 0) & (py < h)
        dist = np.linalg.norm(pts - camera.eye, axis=1)
        for x, y, d in zip(px[ok], py[ok], dist[ok], strict=True):
            if abs(eye_distance[y, x] - d) < 0.02 * d:
                mask[y, x] = True
    return binary_dilation(mask, iterations=1)


def chart_edges(ctx, settings: SweepSettings) -> dict:
    """sRGB RMSE against the reference over the pixels of the rounded box's visible UV chart edges (inside
    the mesh, off its outline), for point sampling, --aa with and without MSAA, and 4 spp."""
    from path_detail.render.camera import orbit_camera
    from path_detail.render.detail import find_sidecar, load_detail
    from path_detail.render.mesh import load_mesh

    size = (settings.size, settings.size)
    mesh = load_mesh(SAMPLES / CHART_SCENE[0])
    detail = load_detail(find_sidecar(mesh.source))
    paths = _PathRenderers(ctx, mesh, detail, size)
    cam = orbit_camera(mesh.centre, mesh.radius, CHART_VIEW, DEFAULT_FOV, size)
    ref = paths.get(False, None).render(cam, DEFAULT_LIGHT, samples=settings.reference_samples)
    point = paths.get(False, None).render(cam, DEFAULT_LIGHT)
    mask = seam_pixels(mesh, cam, point.hit[..., 1]) & interior_mask(ref.color[..., 3])
    inside = interior_mask(ref.color[..., 3]) & ~mask
    out = {"model": CHART_SCENE[0], "view": list(CHART_VIEW), "pixels": int(mask.sum()), "rmse": {},
           "rmse_elsewhere": {}}
    for label in ("point", "--aa, MSAA off", "--aa", "4 spp"):
        _, (aa, msaa, spp) = METHODS[label]
        img = paths.get(aa, msaa).render(cam, DEFAULT_LIGHT, samples=spp).color
        out["rmse"][label] = srgb_rmse(ref.color, img, mask)
        out["rmse_elsewhere"][label] = srgb_rmse(ref.color, img, inside)
    paths.release()
    return out


def _pick(rows: list[dict], scene: str, sweep: str, method: str) -> dict[float, dict]:
    return {r["x"]: r for r in rows if r["scene"] == scene and r["sweep"] == sweep and r["method"] == method}


def targets(rows: list[dict], scenes: dict[str, dict]) -> list[dict]:
    """Issue 14's targets per scene, each ``{"scene", "target", "met", "detail"}``."""
    out = []
    for name, info in scenes.items():
        out += [{"scene": name, "target": t, "met": bool(m), "detail": d}
                for t, m, d in scene_targets(rows, name, info)]
    return out


def _accuracy_targets(rows: list[dict], name: str, method: str) -> list[tuple[str, bool, str]]:
    """The distance sweep's accuracy targets of issue 14 for ``method``."""
    aa = _pick(rows, name, "distance", method)
    ss4 = _pick(rows, name, "distance", "4 spp")
    ss16 = _pick(rows, name, "distance", "16 spp")
    ds = sorted(aa)
    out = []
    ratios = {d: aa[d]["rmse"] / ss4[d]["rmse"] for d in ds if ss4[d]["rmse"]}
    if ratios:
        worst = max(ratios, key=ratios.get)
        out.append((f"{method} whole-image RMSE ≤ 4 spp's at every D", all(r <= 1.0 for r in ratios.values()),
                    f"{method} ÷ 4 spp {min(ratios.values()):.2f}–{max(ratios.values()):.2f} (worst D {worst:g}: "
                    f"{aa[worst]['rmse']:.4f} vs {ss4[worst]['rmse']:.4f})"))
    if len(ds) > 1:
        near, far = ds[0], ds[-1]
        a0, a1 = aa[near]["rmse_interior"], aa[far]["rmse_interior"]
        if a0 and a1 is not None:
            out.append((f"{method} interior RMSE at D {far:g} ≤ 1.5× D {near:g}", a1 <= 1.5 * a0,
                        f"{a1:.4f} vs {a0:.4f} ({a1 / a0:.2f}×)"))
    below = {d: (aa[d]["rmse_interior"], ss16[d]["rmse_interior"]) for d in ds if d >= 8.0}
    below = {d: ab for d, ab in below.items() if None not in ab}  # a view with no interior pixels says nothing
    if below:
        out.append((f"{method} interior RMSE below 16 spp's from D 8 on", all(a < b for a, b in below.values()),
                    "; ".join(f"D {d:g}: {a:.4f} vs {b:.4f}" for d, (a, b) in below.items())))
    return out


def _time_ratios(rows: list[dict], name: str, method: str) -> list[float]:
    return [r["ms_ratio"] for r in rows if r["scene"] == name and r["method"] == method and r["ms_ratio"]]


def scene_targets(rows: list[dict], name: str, info: dict) -> list[tuple[str, bool, str]]:
    """Issue 14's targets for ``--aa``; then, where the sweep has it, the accurate setting's accuracy
    targets (`--aa --samples 16`), its time beside them."""
    out = _accuracy_targets(rows, name, "--aa")
    timed = _time_ratios(rows, name, "--aa")
    if timed:
        out.append(("--aa time ≤ 2× point sampling (every view of both sweeps)", max(timed) <= 2.0,
                    f"{min(timed):.2f}–{max(timed):.2f}× (median {statistics.median(timed):.2f}×)"))
    accurate = f"--aa --samples {ACCURATE_AA_SAMPLES}"
    if any(r["scene"] == name and r["method"] == accurate for r in rows):
        out += _accuracy_targets(rows, name, accurate)
        timed, ss16 = _time_ratios(rows, name, accurate), _time_ratios(rows, name, "16 spp")
        if timed:
            out.append((f"{accurate} time ≤ 2× point sampling (every view of both sweeps)", max(timed) <= 2.0,
                        f"{min(timed):.2f}–{max(timed):.2f}× (median {statistics.median(timed):.2f}×; 16 spp: "
                        f"median {statistics.median(ss16):.2f}×)" if ss16 else
                        f"{min(timed):.2f}–{max(timed):.2f}× (median {statistics.median(timed):.2f}×)"))
    g, tb = info["texture_growth"], info["texture_bytes"]
    out.append(("texture memory growth ≤ 1/3", g <= 1.0 / 3.0 + 1e-9,
                f"--aa uploads {tb['--aa']} B against grid+data {tb['grid+data']} B (+{100 * g:.1f}%)"))
    return out


def markdown(res: dict) -> str:
    """The sweep as Markdown: settings, one table per scene and sweep, times, texture bytes, targets."""
    rows = res["rows"]
    methods = list(dict.fromkeys(r["method"] for r in rows))
    lines = [
        "# `--aa` from near to far and to grazing: the distance and grazing sweeps",
        "",
        f"`python bench/aa_bench.py --sweep` · {res['date']} · {res['size']}² · reference: point sampling at "
        f"{res['reference_samples']} spp · light {res['light'][0]:g},{res['light'][1]:g} · fov "
        f"{res['fov']:g}° · GL: {res['gl_renderer']} · {res['seconds']:.0f} s",
        "",
        f"Views: azimuth {res['azimuth']:g}°, elevation {res['elevation']:g}°, D bounding radii away "
        f"(distance sweep); D {res['grazing_distance']:g} at elevation e (grazing sweep). Error: sRGB RMSE "
        "against the reference, over the whole image and over the interior (pixels the mesh covers in every "
        f"reference sample, eroded by {res['interior_erosion']} px). ms ratio: ms/frame over point sampling's, "
        "same view, same run.",
    ]
    for name in res["scenes"]:
        for sweep, head in (("distance", "D"), ("grazing", "elevation")):
            xs = sorted({r["x"] for r in rows if r["scene"] == name and r["sweep"] == sweep})
            if not xs:
                continue
            for key, what in (("rmse", "whole image"), ("rmse_interior", "interior"), ("ms_ratio", "ms ratio")):
                lines += ["", f"## {name}, {sweep} sweep: {what}", "",
                          "| method | " + " | ".join(f"{head} {x:g}" for x in xs) + " |",
                          "|---|" + "---:|" * len(xs)]
                for m in methods:
                    by = _pick(rows, name, sweep, m)
                    cells = []
                    for x in xs:
                        v = by[x][key] if x in by else None
                        cells.append("—" if v is None else (f"{v:.2f}" if key == "ms_ratio" else f"{v:.4f}"))
                    lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines += ["", "## What the multisampled coverage costs", "",
              "ms/frame of `--aa` over `--aa, MSAA off` (the same detail shading plus the coverage passes and the "
              "resolve), every view of both sweeps, same run:", ""]
    for name in res["scenes"]:
        by = {}
        for r in rows:
            if r["scene"] == name and r["ms"] and r["method"] in ("--aa", "--aa, MSAA off"):
                by.setdefault((r["sweep"], r["x"]), {})[r["method"]] = r["ms"]
        ratios = [v["--aa"] / v["--aa, MSAA off"] for v in by.values() if len(v) == 2]
        if ratios:
            lines.append(f"- {name}: median {statistics.median(ratios):.2f}×, {min(ratios):.2f}–{max(ratios):.2f}×")
    lines += ["", "## Texture bytes", "", "| scene | grid | grid+data | point | --aa | growth | relief 1024² | "
              "EXR parts |", "|---|---|---:|---:|---:|---:|---:|---|"]
    for name, info in res["scenes"].items():
        tb = info["texture_bytes"]
        parts = ", ".join(f"{k} {v}" for k, v in info["exr_parts"].items()) or "—"
        lines.append(f"| {name} | {info['grid'][1]}×{info['grid'][0]} | {tb['grid+data']} | {tb['point']} | "
                     f"{tb['--aa']} | +{100 * info['texture_growth']:.1f}% | "
                     f"{tb[f'relief {RELIEF_RESOLUTION}²']} | {parts} |")
    ce = res.get("chart_edges")
    if ce:
        lines += ["", f"## UV chart edges ({ce['model']}, view {','.join(f'{v:g}' for v in ce['view'])})", "",
                  f"sRGB RMSE over the {ce['pixels']} interior pixels that a visible chart edge crosses (grown by "
                  "a pixel), and over the rest of the interior.", "",
                  "| method | chart-edge pixels | rest of the interior |", "|---|---:|---:|"]
        for m, v in ce["rmse"].items():
            lines.append(f"| {m} | {v:.4f} | {ce['rmse_elsewhere'][m]:.4f} |")
    lines += ["", "## Targets", "", "| scene | target | met | measured |", "|---|---|---|---|"]
    for t in res["targets"]:
        lines.append(f"| {t['scene']} | {t['target']} | {'**met**' if t['met'] else 'missed'} | {t['detail']} |")
    if not all(r["finite"] for r in rows):
        lines += ["", "**Some image had NaN or Inf.**"]
    return "\n".join(lines) + "\n"


def plot(res: dict, dest: Path) -> None:
    """Error against distance and against elevation, whole image and interior, one row per scene."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = res["rows"]
    names = list(res["scenes"])
    methods = list(dict.fromkeys(r["method"] for r in rows))
    cols = [("distance", "rmse", "whole image"), ("distance", "rmse_interior", "interior"),
            ("grazing", "rmse", "whole image"), ("grazing", "rmse_interior", "interior")]
    fig, axes = plt.subplots(len(names), len(cols), figsize=(4.2 * len(cols), 3.4 * len(names)), squeeze=False)
    styles = {"point": ("k", "o", "-"), "--aa": ("tab:red", "s", "-"), "--aa, MSAA off": ("tab:red", "s", ":"),
              f"--aa --samples {ACCURATE_AA_SAMPLES}": ("tab:orange", "s", "-"),
              "4 spp": ("tab:blue", "^", "-"), "16 spp": ("tab:green", "v", "-")}
    for i, name in enumerate(names):
        for j, (sweep, key, what) in enumerate(cols):
            ax = axes[i][j]
            for m in methods:
                by = _pick(rows, name, sweep, m)
                xs = sorted(x for x in by if by[x][key] is not None)
                color, marker, ls = styles.get(m, ("tab:purple", "D", "--"))
                ax.plot(xs, [by[x][key] for x in xs], color=color, marker=marker, linestyle=ls, label=m, ms=4)
            if sweep == "distance":
                ax.set_xscale("log", base=2)
                ax.set_xticks(res["distances"], [f"{d:g}" for d in res["distances"]])
                ax.set_xlabel("D (bounding radii)")
            else:
                ax.set_xlabel(f"elevation (degrees), D {res['grazing_distance']:g}")
            ax.set_ylabel("sRGB RMSE")
            ax.set_ylim(bottom=0)
            ax.set_title(f"{name}: {sweep}, {what}", fontsize=10)
            ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"Error against the {res['reference_samples']}-spp reference, {res['size']}², "
                 f"{res['gl_renderer']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(dest, dpi=90)
    plt.close(fig)
