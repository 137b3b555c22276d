"""Regenerate the README's pictures: ``python docs/make_gallery.py [--size 256] [--aa]``.

Renders every bundled sample with the project's own renderer into ``docs/images/gallery-<name>.png`` and
a labelled contact sheet ``docs/images/gallery.png``. Nothing here is drawn by hand.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from path_detail.render import camera as cam
from path_detail.render.compare import write_srgb8
from path_detail.render.detail import load_detail
from path_detail.render.image import linear_to_srgb
from path_detail.render.mesh import load_mesh
from path_detail.render.renderer import Renderer, RenderOptions

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"
OUT = ROOT / "docs" / "images"

#: (name, model, detail, view azimuth/elevation/distance, caption)
SHOTS = [
    ("bricks", "plane", "bricks", (20, 50, 1.5), "bricks: T junctions"),
    ("crossing", "plane", "crossing", (30, 45, 1.3), "X crossings"),
    ("square", "plane", "square", (25, 50, 1.3), "corners and caps"),
    ("one-sided", "plane", "one-sided", (30, 45, 1.5), "one-sided profile"),
    ("curve", "plane", "curve", (15, 45, 1.3), "curve, sine perturbation"),
    ("overhang", "plane", "overhang", (80, 25, 1.2), "non-height-field"),
    ("cracks", "plane", "cracks", (20, 55, 1.3), "tapering cracks"),
    ("letters", "plane", "letters", (25, 40, 1.4), "protruding letters"),
    ("ornament", "plane", "ornament", (25, 55, 1.5), "ornament (vectorized map)"),
    ("rings", "cylinder", "rings", (30, 20, 2.2), "cylinder: rings at a seam"),
    ("scratches", "sphere", "scratches", (40, 15, 1.6), "sphere: scratches"),
    ("blob", "blob_nouv", "cracks", (30, 30, 2.2), "no UVs: xatlas"),
    ("rounded_box", "rounded_box", "rounded_box", (40, 30, 2.2), "drawn in 3D: encode --mesh"),
]


def _label(img: np.ndarray, text: str) -> np.ndarray:
    """Put ``text`` in a strip under ``img`` (H, W, 3 uint8)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    h, w = 22, img.shape[1]
    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    fig.patch.set_facecolor("#1b1b1f")
    fig.text(0.02, 0.3, text, color="#e8e8e8", fontsize=9, family="DejaVu Sans")
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    strip = np.asarray(canvas.buffer_rgba())[..., :3]
    return np.concatenate([img, strip[:h, :w]], axis=0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--aa", action="store_true", help="render with the approximate antialiasing (--aa)")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    tiles = []
    for name, model, detail, view, caption in SHOTS:
        mesh = load_mesh(SAMPLES / f"{model}.obj")
        det = load_detail(SAMPLES / f"{detail}.paths.json")
        camera = cam.orbit_camera(mesh.centre, mesh.radius, view, 35.0, (args.size, args.size))
        r = Renderer(mesh, (args.size, args.size), det, RenderOptions(aa=args.aa))
        frame = r.render(camera, (60.0, 45.0))
        r.release()
        img = (linear_to_srgb(np.clip(frame.color[..., :3], 0, 1)) * 255 + 0.5).astype(np.uint8)
        write_srgb8(OUT / f"gallery-{name}.png", img)
        tiles.append(_label(img, caption))
        print(f"gallery-{name}.png", flush=True)
    cols = 4
    blank = np.full_like(tiles[0], 0x1b)  # fills the last row
    tiles += [blank] * (-len(tiles) % cols)
    rows = [np.concatenate(tiles[i : i + cols], axis=1) for i in range(0, len(tiles), cols)]
    sheet = np.concatenate(rows, axis=0)
    write_srgb8(OUT / "gallery.png", sheet)
    print("gallery.png")


if __name__ == "__main__":
    main()
