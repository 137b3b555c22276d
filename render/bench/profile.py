"""``path-detail bench --profile``: where a frame's time goes, stage by stage (issue: "a profile that says
where the time goes").

Each stage is a shader variant compiled to stop after it (``CONFIG_PROFILE_STAGE`` in
``render/shaders/config.glsl``), so the difference between two rows is what the later stage costs:

1. ``walk``: the grid walk (DDA, grid texel reads) up to the first cell whose contents the ray reaches;
2. ``+ decode``: that cell's element records read;
3. ``+ frames``: their frames (closest point, tangent, arc length: the curved elements' cost);
4. ``+ hit``: the whole primary trace (profile intervals, CSG with priorities, refinement, later cells);
5. ``+ shadows``: the light ray of §5.6; colour still unshaded;
6. ``+ shading``: Blinn-Phong of the hit's material (colour attachment only);
7. ``+ AOVs``: the hit, normal and texture-normal buffers written too: the full surface program.

The stages are the surface program alone. Beside them, in the same run: point sampling and ``--aa`` (with
and without shadows) as ``render`` draws them — after the empty pass where the grid has enough empty cells
(``RenderOptions.empty_pass``: the fragments whose rays meet no element shaded by a small program first,
skipped by the surface program) —, and relief mapping at 1024² with and
without 4× FSAA (the baselines of the speed targets). Every figure is the median ms/frame of
``frames`` rounds after ``warmup``, a round drawing every method of the view once in turn
(``renderer.time_interleaved``, ``ctx.finish()`` around each draw); compare rows of one run only.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from path_detail.encode.tolerances import BENCH_VIEWS, DEFAULT_FOV

from ..camera import orbit_camera
from ..compare import MethodSet
from ..context import get_context, gl_renderer
from ..renderer import Renderer, RenderOptions, time_interleaved
from .suite import DEFAULT_SCENES, LIGHT, SAMPLES, load_bench_scene

#: (label, RenderOptions fields) of the cumulative stages
STAGES: tuple[tuple[str, dict], ...] = (
    ("walk", {"profile_stage": 1, "shadows": False, "aovs": False}),
    ("+ decode", {"profile_stage": 2, "shadows": False, "aovs": False}),
    ("+ frames", {"profile_stage": 3, "shadows": False, "aovs": False}),
    ("+ hit", {"profile_stage": 4, "shadows": False, "aovs": False}),
    ("+ shadows", {"profile_stage": 5, "shadows": True, "aovs": False}),
    ("+ shading", {"shadows": True, "aovs": False, "empty_pass": False}),
    ("+ AOVs", {"shadows": True, "aovs": True, "empty_pass": False}),
)
#: the other methods timed in the same run, as ``render`` draws them
EXTRA: tuple[tuple[str, dict], ...] = (
    ("point sampling", {"shadows": True, "aovs": True}),
    ("--aa", {"aa": True, "shadows": True}),
    ("--aa, no shadows", {"aa": True, "shadows": False}),
)
RELIEF_RESOLUTION = 1024
PROFILE_SCENES = (*DEFAULT_SCENES, "sphere.obj")


@dataclass
class ProfileConfig:
    size: int = 256
    views: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(BENCH_VIEWS))
    frames: int = 5  # rounds (time_interleaved)
    warmup: int = 1
    relief: bool = True

    @classmethod
    def quick(cls) -> ProfileConfig:
        return cls(size=128, views={"close": (20.0, 55.0, 0.55), "middle": (30.0, 40.0, 1.5)}, frames=15, warmup=1)

    @classmethod
    def tiny(cls) -> ProfileConfig:
        """For tests: seconds."""
        return cls(size=24, views={"middle": (30.0, 40.0, 1.5)}, frames=1, warmup=0, relief=False)


def run_profile(scenes: list[str | Path], cfg: ProfileConfig, out_dir: str | Path,
                progress: Callable[[str, int], None] | None = None) -> dict:
    """Time every stage of every scene × view; write ``profile.json`` and ``profile.md`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ctx = get_context()
    paths = [Path(s) for s in scenes] or [SAMPLES / s for s in PROFILE_SCENES]
    loaded = [load_bench_scene(p) for p in paths]
    size = (cfg.size, cfg.size)
    results: dict = {"gl_renderer": gl_renderer(ctx), "size": cfg.size, "frames": cfg.frames,
                     "warmup": cfg.warmup, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                     "stages": [s[0] for s in STAGES], "rows": []}
    total = len(loaded) * len(cfg.views)
    for sc in loaded:
        detail = sc.detail()
        renderers = {label: Renderer(sc.mesh, size, detail, RenderOptions(**opts), ctx=ctx)
                     for label, opts in (*STAGES, *EXTRA)}
        methods = MethodSet(sc.mesh, sc.scene, detail, size) if cfg.relief else None
        for view_name, view in cfg.views.items():
            if progress is not None:
                progress(f"{sc.name}: {view_name}", total)
            cam = orbit_camera(sc.mesh.centre, sc.mesh.radius, view, DEFAULT_FOV, size)
            covered = float((renderers["+ AOVs"].render(cam, LIGHT).hit[..., 3] > 0).mean())
            timed = dict(renderers)
            if methods is not None:
                for fsaa in (False, True):
                    timed[f"relief {RELIEF_RESOLUTION}²" + (" 4x FSAA" if fsaa else "")] = \
                        methods.relief_renderer(RELIEF_RESOLUTION, fsaa)
            for r in timed.values():
                r.set_scene(cam, LIGHT)
            # in rounds, every method once a round: a drift of the machine's speed slows them all alike
            timings = time_interleaved(ctx, {label: r.draw for label, r in timed.items()}, cfg.frames, cfg.warmup)
            results["rows"].append({"scene": sc.name, "view": view_name, "covered": covered,
                                    "ms": {k: round(t.ms_per_frame, 3) for k, t in timings.items()},
                                    "ms_rounds": {k: [round(x, 3) for x in t.ms_all] for k, t in timings.items()},
                                    "defines": renderers["+ AOVs"].defines,
                                    # --aa as render --aa draws it: the far-view pyramid's code where the
                                    # view's footprints can reach it (Renderer.drawn_defines)
                                    "aa_far": int(renderers["--aa"].drawn_defines.get("VARIANT_FAR", 0)),
                                    "marks": {label: _marks(renderers[label]) for label, _ in EXTRA}})
        for r in renderers.values():
            r.release()
    results["targets"] = profile_targets(results)
    (out / "profile.json").write_text(json.dumps(results, indent=1))
    (out / "profile.md").write_text(profile_markdown(results))
    return results


def _marks(r: Renderer) -> str:
    """The table's marks of a method as drawn for the last view: † the far-view pyramid's code, ‡ the empty pass."""
    return (" †" if r.drawn_defines.get("VARIANT_FAR") else "") + (" ‡" if r.empty_pass_drawn else "")


def profile_targets(results: dict) -> list[dict]:
    """The speed targets, per scene × view, from one run: point sampling (the full renderer) ≤ relief
    mapping 1024²; ``--aa`` ≤ 2× point sampling and ≤ relief 1024² with 4× FSAA; the sphere's ms per
    covered pixel within 2× the plane's bricks'. A ratio of two methods is the median of their ratios
    round by round (``time_interleaved``), with its range; ``met`` is None where a method was not timed."""
    out = []
    relief, fsaa = f"relief {RELIEF_RESOLUTION}²", f"relief {RELIEF_RESOLUTION}² 4x FSAA"
    def base(name: str) -> str:  # a mesh scene is named "<mesh>+<detail>"
        return name.split("+")[0]

    def point(row) -> str:  # (a run before the empty pass has the full surface program alone)
        return "point sampling" if "point sampling" in row["ms"] else "+ AOVs"

    per_px = {(base(r["scene"]), r["view"]): r["ms"][point(r)] / max(r["covered"], 1e-9) for r in results["rows"]}

    def add(row, target, a, b, factor=1.0):
        ms, rounds = row["ms"], row.get("ms_rounds", {})
        if a not in ms or b not in ms:
            out.append({"scene": row["scene"], "view": row["view"], "target": target, "met": None,
                        "detail": "not timed"})
            return
        # the ratio of the two methods within each round (the same moment), its median the verdict's
        per_round = sorted(x / y for x, y in zip(rounds.get(a, []), rounds.get(b, []), strict=True) if y > 0)
        ratio = statistics.median(per_round) if per_round else ms[a] / ms[b]
        detail = f"{ms[a]:.1f} vs {ms[b]:.1f} ms ({ratio:.2f}×"
        detail += f"; rounds {per_round[0]:.2f}–{per_round[-1]:.2f}×)" if len(per_round) > 1 else ")"
        out.append({"scene": row["scene"], "view": row["view"], "target": target, "met": ratio <= factor,
                    "ratio": round(ratio, 4), "ratio_rounds": [round(x, 4) for x in per_round], "detail": detail})

    for row in results["rows"]:
        add(row, f"point sampling ≤ {relief}", point(row), relief)
        add(row, "--aa ≤ 2× point sampling", "--aa", point(row), 2.0)
        add(row, f"--aa ≤ {fsaa}", "--aa", fsaa)
        if base(row["scene"]) == "sphere" and ("bricks", row["view"]) in per_px:
            out.append({"scene": row["scene"], "view": row["view"], "target": "sphere ≤ 2× bricks per covered pixel",
                        "met": per_px[("sphere", row["view"])] <= 2.0 * per_px[("bricks", row["view"])],
                        "detail": f"{per_px[('sphere', row['view'])] / per_px[('bricks', row['view'])]:.2f}× "
                                  "the bricks' ms per covered pixel"})
    return out


def profile_markdown(results: dict) -> str:
    """The profile as a markdown table: ms/frame per stage (and its increment), then the other methods."""
    stages = results["stages"]
    extra = [k for k in results["rows"][0]["ms"] if k not in stages] if results["rows"] else []
    lines = [f"# Where the time goes ({results['size']}², median of {results['frames']} rounds after "
             f"{results['warmup']} warm-up)", "",
             f"GL renderer: `{results['gl_renderer']}` — {results['date']}. Each stage is a shader variant "
             "that stops after it (`python -m path_detail.cli.main bench --profile`); ms/frame, with the "
             "stage's own share in parentheses. A round draws every method of the view once, in turn, so a "
             "drift of the machine's speed slows them all alike; a target's ratio is the median of the two "
             "methods' ratios round by round, with their range. The stages are the surface program alone; "
             "point sampling and `--aa` are what `render` draws: after the empty pass where the grid has "
             "enough empty cells (‡), and `--aa` with the far-view pyramid's code (`VARIANT_FAR`, †) only in "
             "the views whose footprints can reach it. Compare within this run only.", "",
             "| scene | view | " + " | ".join(stages) + " | " + " | ".join(extra) + " |",
             "|---|---|" + "---:|" * (len(stages) + len(extra))]
    for row in results["rows"]:
        ms = row["ms"]
        cells, prev = [], 0.0
        for s in stages:
            cells.append(f"{ms[s]:.1f} ({ms[s] - prev:+.1f})")
            prev = ms[s]
        marks = row.get("marks", {})
        cells += [f"{ms[k]:.1f}" + marks.get(k, "") for k in extra]
        lines.append(f"| {row['scene']} | {row['view']} | " + " | ".join(cells) + " |")
    targets = results.get("targets") or []
    if targets:
        lines += ["", "## Targets", "", "| scene | view | target | result | numbers |", "|---|---|---|---|---|"]
        for t in targets:
            met = "not measured" if t["met"] is None else ("met" if t["met"] else "**missed**")
            lines.append(f"| {t['scene']} | {t['view']} | {t['target']} | {met} | {t['detail']} |")
    return "\n".join(lines) + "\n"
