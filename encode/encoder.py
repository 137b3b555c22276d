"""``encode``: paths.json or SVG → grid and data textures (paper §4.2–4.3).

>>> res = encode_file("samples/bricks.paths.json")          # doctest: +SKIP
>>> res.encoded.grid.shape, res.report()["bytes"]
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import tolerances as tol
from .elements import Elements, flatten
from .exr import Encoded
from .grid import auto_resolution, chords, cover
from .kernel import curves
from .pack import pack
from .paths import InputError, LoadedScene, Scene, load_scene
from .priorities import order_cells


@dataclass
class EncodeResult:
    encoded: Encoded
    elements: Elements
    stats: dict[str, int | float]
    warnings: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def report(self) -> dict:
        g, d = self.encoded.grid, self.encoded.data
        return {
            "grid": f"{g.shape[1]}x{g.shape[0]}",
            "data": f"{d.shape[1]}x{d.shape[0]}",
            "bytes": self.encoded.nbytes,
            "kb": round(self.encoded.nbytes / 1024, 2),
            "grid_bytes": int(g.nbytes),
            "data_bytes": int(d.nbytes),
            "far_bytes": self.encoded.far_nbytes,
            "elements": int(self.encoded.meta["elements"]),
            "paths": int(self.stats.get("paths", 0)),
            **{k: v for k, v in self.stats.items() if k != "paths"},
            "capabilities": {k: v for k, v in self.encoded.meta.items() if k.startswith(("has_", "max_"))},
            "warnings": list(self.warnings),
            "seconds": round(self.seconds, 4),
        }


def parse_grid(spec: str | int | tuple[int, int] | None) -> tuple[int, int] | None:
    """``"64"`` → (64, 64); ``"64x32"`` → (64, 32); None → automatic."""
    if spec is None:
        return None
    if isinstance(spec, tuple):
        nu, nv = spec
    elif isinstance(spec, int):
        nu = nv = spec
    else:
        parts = spec.lower().split("x")
        try:
            nums = [int(p) for p in parts]
        except ValueError:
            raise InputError(f"--grid: expected N or WxH, got {spec!r}", location="--grid") from None
        if len(nums) not in (1, 2):
            raise InputError(f"--grid: expected N or WxH, got {spec!r}", location="--grid")
        nu, nv = (nums[0], nums[0]) if len(nums) == 1 else nums
    if not (1 <= nu <= 8192 and 1 <= nv <= 8192):
        raise InputError(f"--grid: each side must be between 1 and 8192 (got {nu}x{nv})", location="--grid")
    return nu, nv


def encode_scene(
    scene: Scene,
    grid: str | int | tuple[int, int] | None = None,
    margin_cells: float = tol.AA_MARGIN_CELLS,
    source: str = "",
    far: bool = False,
) -> EncodeResult:
    """Encode a validated scene. ``grid`` overrides the automatic resolution; ``margin_cells`` is the
    antialiasing margin in cells added to every footprint; ``far`` adds the far-view pyramid
    (``encode.prefilter``; skipped with a warning above ``prefilter.MAX_ELEMENTS`` elements)."""
    t0 = time.perf_counter()
    if not (math.isfinite(margin_cells) and margin_cells >= 0):
        raise InputError(f"--margin must be a number >= 0 (got {margin_cells})", location="--margin")
    els = flatten(scene)
    real = ~els.cap
    size = parse_grid(grid)
    if size is None:
        lengths = curves.lengths(els.p[real], els.quad[real])
        n = auto_resolution(els.extent[real], lengths)
        size = (n, n)
    nu, nv = size
    margin = margin_cells * max(1.0 / nu, 1.0 / nv)
    # quadratics are split finely enough that the footprint overshoots by at most 5% of a cell
    a, b, err, owner = chords(els.p, els.quad, max_err=0.05 * min(1.0 / nu, 1.0 / nv))
    radius = els.extent[owner] + err + margin
    if els.relations:
        at = np.array([r.at for r in els.relations for _ in (0, 1)], dtype=np.float64)
        rel_owner = np.array([x for r in els.relations for x in (r.a, r.b)], dtype=np.int64)
        rel_r = np.array([r.reach + margin + 1e-9 for r in els.relations for _ in (0, 1)])
        # reach must cover the elements' own footprints near the joint too
        rel_r = np.maximum(rel_r, els.extent[rel_owner] + margin + 1e-9)
        a, b = np.concatenate([a, at]), np.concatenate([b, at])
        radius = np.concatenate([radius, rel_r])
        owner = np.concatenate([owner, rel_owner])
    cells, elems = cover(a, b, radius, owner, nu, nv)
    lists = order_cells(cells, elems, els)
    packed = pack(scene, els, lists, nu, nv)
    packed.meta["source"] = Path(source).name if source else ""
    far_level = None
    warnings = list(els.warnings)
    if far:
        from . import prefilter

        if els.n <= prefilter.MAX_ELEMENTS:
            far_level, far_meta = prefilter.build_far(scene, els, nu, nv)
            packed.meta.update(far_meta)
        else:
            warnings.append(f"no far-view pyramid: {els.n} elements (more than {prefilter.MAX_ELEMENTS})")
    stats: dict[str, int | float] = {"paths": len(scene.paths), "cap_elements": int(els.cap.sum())}
    stats.update(els.stats)
    stats.update(packed.stats)
    return EncodeResult(
        encoded=Encoded(packed.grid, packed.data, packed.meta, far=far_level),
        elements=els,
        stats=stats,
        warnings=warnings,
        seconds=time.perf_counter() - t0,
    )


#: images that are not paths documents (``load_any`` says so rather than failing to parse them as JSON)
IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg", ".hdr")


def load_any(path: str | Path) -> LoadedScene:
    """paths.json or SVG, by extension; an image (an encoded EXR, a height map) is refused in one line."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".exr":
        raise InputError.at(str(path), "an encoded EXR (or an image) is not a paths document: give the "
                                       ".paths.json or .svg it came from")
    if suffix in IMAGE_SUFFIXES:
        raise InputError.at(str(path), "an image is not a paths document: vectorize it first "
                                       "(path-detail vectorize), then give the .paths.json")
    if suffix == ".svg":
        from .svg import read_svg

        return read_svg(path)
    return load_scene(path)


def encode_file(path: str | Path, **kw) -> EncodeResult:
    """Load (paths.json or .svg), validate and encode (the far-view pyramid only with ``far=True``);
    warnings from loading are carried along."""
    t0 = time.perf_counter()
    loaded = load_any(path)
    res = encode_scene(loaded.scene, source=str(path), **kw)
    res.warnings = loaded.warnings + res.warnings
    res.seconds = time.perf_counter() - t0
    return res
