"""Detail from the model's own material: the MTL's displacement map, vectorized and cached by content.

``path-detail render model.obj`` with no ``--detail`` and no sidecar reads the model's MTL files
(``mtllib``). The first of these statements found is used (paper §6: the Knight Champion's engravings came
as the artist's displacement map):

- ``disp [-mm base gain] file`` / ``map_disp [...] file``: a height map; ``-mm base gain`` (the MTL way to
  remap a scalar texture, ``value' = base + gain · value``) gives the vectorizer's scale ``gain`` and
  mid-level ``−base / gain`` (heights in texture units); without it, the vectorizer's defaults;
- ``bump [-bm mult] file`` / ``map_bump [...] file``, when the image is a height map (one channel, or RGB
  that is not a tangent-space normal map): ``-bm mult`` is the scale.

The map is vectorized with the vectorizer's defaults otherwise, and the paths.json is cached beside the
model as ``<model>.<map>.<hash>.paths.json``, the hash covering the map's bytes and the options, so a
second run reuses it and a changed map makes a new one. glTF has no displacement slot
(KHR_materials_displacement is not ratified): there the route is a sidecar or ``--detail``.
"""

from __future__ import annotations

import hashlib
import json
import shlex
from dataclasses import dataclass
from pathlib import Path

from path_detail.encode.errors import InputError

KEYWORDS = ("disp", "map_disp", "bump", "map_bump")
_ONE_VALUE = ("-blendu", "-blendv", "-boost", "-cc", "-clamp", "-imfchan", "-texres", "-type")


@dataclass(frozen=True)
class DisplacementMap:
    """Where the map was named (``mtl``:``line``), the statement's ``keyword``, the image ``path`` and
    the vectorizer settings taken from its options (None: the default)."""

    mtl: Path
    line: int
    keyword: str
    path: Path
    mid_level: float | None = None
    scale: float | None = None

    @property
    def where(self) -> str:
        return f"{self.mtl}:{self.line}"


def _mtllibs(model: Path) -> list[Path]:
    libs: list[Path] = []
    try:
        text = model.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return libs
    for raw in text.splitlines():
        if raw.startswith("mtllib"):
            libs += [model.parent / name for name in raw.split()[1:]]
    return libs


def _parse(mtl: Path, lineno: int, line: str) -> DisplacementMap | None:
    try:
        words = shlex.split(line, posix=True)
    except ValueError:
        words = line.split()
    if not words or words[0].lower() not in KEYWORDS:
        return None
    keyword, args = words[0].lower(), words[1:]
    mid = scale = None
    files: list[str] = []
    i = 0
    try:
        while i < len(args):
            a = args[i]
            if a == "-mm":
                base, gain = float(args[i + 1]), float(args[i + 2])
                if gain == 0:
                    raise InputError(f"{mtl}:{lineno}: {keyword}: -mm gain must not be 0")
                scale, mid = abs(gain), -base / gain
                i += 3
            elif a == "-bm":
                scale = float(args[i + 1])
                i += 2
            elif a in ("-o", "-s", "-t"):  # up to three numbers
                i += 1
                for _ in range(3):
                    if i < len(args) and _is_number(args[i]):
                        i += 1
            elif a in _ONE_VALUE:
                i += 2
            else:
                files.append(a)
                i += 1
    except (IndexError, ValueError):
        raise InputError(f"{mtl}:{lineno}: {keyword}: malformed options in {line.strip()!r}") from None
    if not files:
        raise InputError(f"{mtl}:{lineno}: {keyword}: no image file named")
    return DisplacementMap(mtl, lineno, keyword, mtl.parent / files[-1], mid, scale)


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def find_displacement(model: str | Path) -> DisplacementMap | None:
    """The first displacement (or height-map bump) statement of the model's MTL files, if any."""
    model = Path(model)
    if model.suffix.lower() != ".obj":
        return None
    for mtl in _mtllibs(model):
        try:
            lines = mtl.read_text(encoding="utf-8", errors="replace").splitlines()
        except OSError:
            continue
        for n, line in enumerate(lines, start=1):
            ref = _parse(mtl, n, line.strip())
            if ref is not None:
                return ref
    return None


def _is_normal_map(values) -> bool:
    import numpy as np

    if values.ndim != 3 or values.shape[2] < 3:
        return False
    rgb = values[..., :3].reshape(-1, 3).astype(np.float64)
    mean = rgb.mean(0)
    return bool(mean[2] > 0.7 and abs(mean[0] - 0.5) < 0.1 and abs(mean[1] - 0.5) < 0.1)


def vectorized_detail(model: str | Path, ref: DisplacementMap) -> tuple[Path, bool]:
    """Vectorize ``ref``'s map into a paths.json cached beside ``model``; returns ``(path, reused)``."""
    import OpenImageIO as oiio

    from path_detail.cli.common import write_json
    from path_detail.vectorize import pipeline

    model = Path(model)
    try:
        data = ref.path.read_bytes()
    except OSError as exc:
        raise InputError.at(ref.where, f"{ref.keyword} {ref.path.name}: cannot read ({exc.strerror})") from None
    opts = pipeline.Options()
    if ref.mid_level is not None:
        opts.mid_level = ref.mid_level
    if ref.scale is not None:
        opts.scale = ref.scale
    key = hashlib.sha256(data + json.dumps([ref.keyword, opts.mid_level, opts.scale]).encode()).hexdigest()[:12]
    dest = model.with_name(f"{model.stem}.{ref.path.stem}.{key}.paths.json")
    if dest.is_file():
        return dest, True
    if ref.keyword in ("bump", "map_bump"):
        buf = oiio.ImageBuf(str(ref.path))
        if buf.has_error:
            raise InputError.at(ref.where, f"{ref.keyword} {ref.path.name}: cannot read as an image")
        if _is_normal_map(buf.get_pixels(oiio.FLOAT)):
            raise InputError(f"{ref.where}: {ref.keyword} {ref.path.name} is a normal map, not a height map; "
                             "give the detail with --detail or a sidecar", location=ref.where)
    try:
        res = pipeline.vectorize_file(ref.path, opts)
    except ValueError as exc:
        raise InputError.at(ref.where, f"{ref.keyword} {ref.path.name}: {exc}") from None
    write_json(dest, res.doc)
    return dest, False


def model_detail(model: Path, detail: Path | None, no_detail: bool) -> tuple[Path | None, str | None]:
    """The detail file a model is drawn with — ``detail``, else its sidecar, else its MTL's ``disp`` map
    vectorized (and cached) — or ``None`` with ``no_detail``; and, for a map, where it came from in words."""
    from path_detail.render.detail import find_sidecar

    if no_detail and detail is not None:
        raise InputError(f"--no-detail and --detail {detail}: give one of them", location="--detail")
    source = None if no_detail else (detail or find_sidecar(model))
    if source is not None or no_detail:
        return source, None
    ref = find_displacement(model)
    if ref is None:
        return None, None
    source, reused = vectorized_detail(model, ref)
    return source, (f"{ref.where}: {ref.keyword} {ref.path.name} "
                    f"(vectorized{', cached' if reused else ''} → {source.name})")
