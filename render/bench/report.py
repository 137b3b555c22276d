"""``bench.md`` and the matplotlib plots of a bench run (``render/bench/suite.py``'s results dict)."""

from __future__ import annotations

import math
from pathlib import Path

#: the paper's Table 1 (GeForce 8800): figure, fps, memory in KB, grid / data texture resolution
PAPER_TABLE1 = [
    ("1 left", 57.7, 535, "250x250 / 137x137"), ("1 middle", 59.5, 535, "250x250 / 137x137"),
    ("1 right", 78.1, 535, "250x250 / 137x137"), ("8 top left", 245.0, 30.6, "50x50 / 42x42"),
    ("8 top middle", 56.6, 12, "25x25 / 24x24"), ("8 top right", 156.4, 1, "2x2 / 8x8"),
    ("8 bottom left", 193.2, 64, "100x100 / 39x39"), ("8 bottom middle", 36.8, 50, "75x75 / 42x42"),
    ("8 bottom right", 84.4, 198, "100x100 / 101x101"),
]


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points not dominated in (time, error), both lower is better, sorted by time."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def _kb(n: float) -> str:
    return f"{n / 1024:,.1f} KB" if n < 10 * 1024**2 else f"{n / 1024**2:,.1f} MB"


def _family(row: dict) -> tuple[str, str]:
    """(legend label, colour) of an accuracy row."""
    if row["kind"] == "relief":
        return ("relief 4× FSAA", "tab:red") if row["fsaa"] else ("relief", "tab:orange")
    if row["kind"] == "geometry":
        return "geometry", "tab:gray"
    if row["aa"]:
        return "path --aa", "tab:green"
    return ("path point sampling", "tab:blue") if row["samples"] == 1 else ("path supersampling", "tab:purple")


def write_plots(results: dict, out: Path) -> list[str]:
    """Accuracy vs time (one figure per scene, a panel per view, Pareto front marked), memory, grid sweep."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

    written = []
    views = list(results["config"]["views"])
    for sc in results["scenes"]:
        name = sc["name"]
        fig, axes = plt.subplots(1, len(views), figsize=(4.2 * len(views), 3.8), squeeze=False)
        for ax, view in zip(axes[0], views, strict=True):
            rows = [a for a in results["accuracy"] if a["scene"] == name and a["view"] == view]
            if not rows:
                continue
            seen = set()
            for a in rows:
                label, colour = _family(a)
                ax.scatter(a["ms"], max(a["flip"], 1e-5), color=colour, s=22,
                           label=label if label not in seen else None, zorder=3)
                seen.add(label)
                short = a["method"].replace("path ", "").replace("relief ", "R").replace(" 4x FSAA", "+FSAA")
                ax.annotate(short, (a["ms"], max(a["flip"], 1e-5)), fontsize=6, xytext=(3, 2),
                            textcoords="offset points")
            front = pareto([(a["ms"], a["flip"]) for a in rows])
            fx = [rows[i]["ms"] for i in front]
            fy = [max(rows[i]["flip"], 1e-5) for i in front]
            ax.step(fx, fy, where="post", color="black", lw=0.8, ls="--", label="Pareto front", zorder=2)
            ax.set_xscale("log")
            ax.set_yscale("log")
            for axis in (ax.xaxis, ax.yaxis):
                axis.set_minor_formatter(NullFormatter())
                axis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
                axis.set_major_formatter(FormatStrFormatter("%g"))
            ax.set_xlabel("ms / frame")
            ax.set_ylabel("mean FLIP vs reference")
            ax.set_title(f"{name} — {view}", fontsize=9)
            ax.grid(True, which="both", alpha=0.25)
        axes[0][0].legend(fontsize=6, loc="best")
        fig.suptitle(f"accuracy against time ({results['gl_renderer']}, {results['config']['size']}²)", fontsize=9)
        fig.tight_layout()
        fname = f"accuracy-{name}.png"
        fig.savefig(out / fname, dpi=110)
        plt.close(fig)
        written.append(fname)

    # memory: each scene's path textures and relief maps, the paper's Table 1 beside them
    labels, values, colours = [], [], []
    for m in results["memory"]:
        labels.append(f"{m['scene']}: {m['method']}")
        values.append(m["bytes"] / 1024)
        colours.append("tab:blue" if m["method"].startswith("path") else "tab:orange")
    for fig_name, _, kb, _res in PAPER_TABLE1:
        labels.append(f"paper Table 1: Fig. {fig_name}")
        values.append(kb)
        colours.append("tab:green")
    fig, ax = plt.subplots(figsize=(7, 0.22 * len(labels) + 1.2))
    ax.barh(range(len(labels)), values, color=colours)
    ax.set_yticks(range(len(labels)), labels, fontsize=6)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("texture memory (KB, log)")
    ax.set_title("memory: path textures (blue), relief maps with mip-maps (orange), paper Table 1 (green)",
                 fontsize=8)
    ax.grid(True, axis="x", which="both", alpha=0.25)
    fig.tight_layout()
    fig.savefig(out / "memory.png", dpi=110)
    plt.close(fig)
    written.append("memory.png")

    sweep = results.get("grid_sweep") or []
    if sweep:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(8.5, 3.4))
        grids = sorted({r["grid"] for r in sweep})
        mem = [next(r["bytes"] for r in sweep if r["grid"] == g) / 1024 for g in grids]
        a1.plot(grids, mem, "o-")
        a1.set_xscale("log", base=2)
        a1.set_yscale("log")
        a1.set_xlabel("grid resolution (N × N)")
        a1.set_ylabel("memory (KB)")
        a1.grid(True, which="both", alpha=0.25)
        for el in sorted({r["elevation"] for r in sweep}, reverse=True):
            pts = sorted((r["grid"], r["ms"]) for r in sweep if r["elevation"] == el)
            a2.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=f"elevation {el:g}°")
        a2.set_xscale("log", base=2)
        a2.set_xlabel("grid resolution (N × N)")
        a2.set_ylabel("ms / frame")
        a2.legend(fontsize=7)
        a2.grid(True, which="both", alpha=0.25)
        fig.suptitle(f"grid-resolution sweep (Figure 14) — {results.get('grid_sweep_scene', '')}", fontsize=9)
        fig.tight_layout()
        fig.savefig(out / "grid-sweep.png", dpi=110)
        plt.close(fig)
        written.append("grid-sweep.png")
    return written


def _met(m: bool | None) -> str:
    return "not measured" if m is None else ("**met**" if m else "**missed**")


def cpu_speedups(results: dict) -> str | None:
    """The shader's speed-up over the exact CPU method in a run as text (``"58×"``, ``"41–220×"``), or None."""
    ups = [r["speedup"] for r in results.get("cpu_reference") or []]
    if not ups:
        return None
    lo, hi = f"{min(ups):,.0f}", f"{max(ups):,.0f}"
    return f"{lo}×" if lo == hi else f"{lo}–{hi}×"


def cpu_reference_lines(results: dict) -> list[str]:
    """The markdown section of the exact CPU method against the shader (empty when not measured)."""
    rows = results.get("cpu_reference") or []
    if not rows:
        return []
    n = rows[0]["size"]
    lines = ["", "## Against the exact CPU method", "",
             f"The CPU reference (`render/reference/image.py`: each pixel's ray marched through the solid's "
             f"point-membership test and bisected to its surface, numpy on one process) and the path shader "
             f"(point sampling, no shadows: the reference traces none) draw the same {n}² image of each view; "
             f"CPU: the wall time of that image; shader: median ms/frame after the image. The shader is "
             f"**{cpu_speedups(results)}** faster here; the paper reports more than "
             f"{rows[0]['paper_speedup']:,.0f}× over its exact method (a GPU against a CPU).", "",
             "| scene | view | image | covered pixels | CPU reference s | shader ms/frame | speed-up | paper | "
             "hit heights agree |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        agree = "—" if r["agree"] is None else f"{100 * r['agree']:.1f}%"
        lines.append(f"| {r['scene']} | {r['view']} | {r['size']}² | {r['pixels']} | {r['cpu_seconds']:.2f} | "
                     f"{r['shader_ms']:.1f} | **{r['speedup']:,.0f}×** | {r['paper_speedup']:,.0f}× | {agree} |")
    return lines


def write_markdown(results: dict, dest: Path) -> None:
    cfg = results["config"]
    lines = [
        "# path-detail bench",
        "",
        f"- GL renderer: `{results['gl_renderer']}` (GL {results['gl_version']}), {results['cpus']} CPUs, "
        f"{results['machine']}; {results['date']}; {results['seconds']} s in all",
        f"- preset `{cfg['preset']}`: {cfg['size']}² images; times are medians of {cfg['frames']} rounds after "
        f"{cfg['warmup']} warm-up, a round drawing every path and relief method of the view once in turn "
        "(the geometry baseline timed on its own), `ctx.finish()` around each; every ratio is between "
        "methods of this run",
        f"- reference: the path shader at {cfg['reference_samples']} stratified samples per pixel; error = mean "
        "FLIP (LDR, sRGB, 67 ppd) and PSNR of the sRGB images",
        f"- relief mapping: {cfg['resolutions']} maps rasterized from the exact geometry "
        "(`encode.solid.height_map`), RGBA16F normal + height with mip-maps and an R8 material map; "
        "24 linear + 8 binary steps, self-shadowing; 4× FSAA = rendered at 2× width and height, box-filtered",
        "",
    ]
    for note in results["notes"]:
        lines.append(f"> {note}")
    for skip in results["skipped"]:
        lines.append(f"> skipped: {skip}")
    if results["notes"] or results["skipped"]:
        lines.append("")
    lines += ["## Targets (issue 6)", "", "| scene | view | target | result | numbers |", "|---|---|---|---|---|"]
    for t in results["targets"]:
        lines.append(f"| {t['scene']} | {t['view']} | {t['target']} | {_met(t['met'])} | {t['detail']} |")
    lines += cpu_reference_lines(results)
    lines += ["", "## Accuracy against time", ""]
    for p in results.get("plots", []):
        if p.startswith("accuracy-"):
            lines.append(f"![{p}]({p})")
    for sc in results["scenes"]:
        for view in cfg["views"]:
            rows = [a for a in results["accuracy"] if a["scene"] == sc["name"] and a["view"] == view]
            if not rows:
                continue
            front = set(pareto([(a["ms"], a["flip"]) for a in rows]))
            base = next((a["ms"] for a in rows if a["method"] == "path (1 spp)"), None)
            lines += ["", f"### {sc['name']} — {view} (view {cfg['views'][view]})", "",
                      "| method | ms/frame | × point sampling | FLIP | PSNR dB | texture bytes | Pareto |",
                      "|---|---|---|---|---|---|---|"]
            for i, a in enumerate(rows):
                ratio = f"{a['ms'] / base:.2f}×" if base else "—"
                lines.append(f"| {a['method']} | {a['ms']:.1f} | {ratio} | {a['flip']:.4f} | {a['psnr']:.1f} | "
                             f"{_kb(a['bytes'])} | {'✓' if i in front else ''} |")
        if sc.get("image"):
            lines += ["", f"![{sc['image']}]({sc['image']})"]
    lines += ["", "## Memory", "", "![memory](memory.png)", "",
              "| scene | path textures (grid / data) | relief 256² | 512² | 1024² | 2048² | 1024² / path |",
              "|---|---|---|---|---|---|---|"]
    for sc in results["scenes"]:
        rel = {m["method"]: m["bytes"] for m in results["memory"] if m["scene"] == sc["name"]}
        lines.append(f"| {sc['name']} | {_kb(sc['path_bytes'])} ({sc['grid']} / {sc['data']}) | "
                     + " | ".join(_kb(rel[f"relief {r}²"]) for r in (256, 512, 1024, 2048))
                     + f" | {rel['relief 1024²'] / sc['path_bytes']:.0f}× |")
    lines += ["", "The paper's Table 1 (GeForce 8800) for comparison:", "",
              "| figure | fps | memory KB | grid / data |",
              "|---|---|---|---|"]
    for fig_name, fps, kb, res in PAPER_TABLE1:
        lines.append(f"| {fig_name} | {fps} | {kb} | {res} |")
    sweep = results.get("grid_sweep") or []
    if sweep:
        lines += ["", f"## Grid resolution (Figure 14) — {results.get('grid_sweep_scene', '')}", "",
                  "![grid sweep](grid-sweep.png)", ""]
        els = sorted({r["elevation"] for r in sweep}, reverse=True)
        lines.append("| grid | memory | longest list | " + " | ".join(f"ms @ {e:g}°" for e in els) + " |")
        lines.append("|---|---|---|" + "---|" * len(els))
        for g in sorted({r["grid"] for r in sweep}):
            rs = {r["elevation"]: r for r in sweep if r["grid"] == g}
            first = next(iter(rs.values()))
            lines.append(f"| {g}² | {_kb(first['bytes'])} | {first['max_list']} | "
                         + " | ".join(f"{rs[e]['ms']:.1f}" for e in els) + " |")
    if results["variants"]:
        lines += ["", "## Specialized against generic shader variants", "",
                  "| scene | specialized ms | generic ms | generic / specialized | specialized defines |",
                  "|---|---|---|---|---|"]
        for v in results["variants"]:
            d = " ".join(f"{k}={x}" for k, x in v["specialized_defines"].items())
            lines.append(f"| {v['scene']} | {v['specialized_ms']:.1f} | {v['generic_ms']:.1f} | "
                         f"{v['speedup']:.2f}× | `{d}` |")
    lines += ["", "## Encode and vectorize", "",
              "| scene | elements | encode s (median of 3) | relief map rasterization s | vectorize |",
              "|---|---|---|---|---|"]
    for sc in results["scenes"]:
        maps = ", ".join(f"{r}²: {s:.1f}" + (" (cached)" if s == 0 else "") for r, s in sc["map_seconds"].items())
        vec = sc.get("vectorize", {})
        if "error" in vec:
            vtext = f"not measured: {vec['error']}"
        else:
            vtext = (f"{vec.get('seconds', 0):.2f} s on its {vec.get('resolution')}² height map, "
                     f"{vec.get('paths')} paths")
        lines.append(f"| {sc['name']} | {sc['elements']} | {sc['encode_seconds']:.3f} | {maps} | {vtext} |")
    dest.write_text("\n".join(lines) + "\n", encoding="utf-8")
