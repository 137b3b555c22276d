"""The browser viewer's files: a site is a fixed map of names to bytes (served by ``server.py`` or written
to a folder by ``path-detail view --export``).

:func:`build_site` turns a mesh and its detail into:

- ``scene.json``: the manifest (``docs/format.md`` "The viewer's manifest"): where each texture lies in
  ``scene.bin``, the detail's uniforms, the ``#define``s of every variant the page can toggle (from
  ``render.detail.variant_defines``, the renderer's own), the GLSL ES 3.00 sources assembled from
  ``render/shaders`` (``render.program.assemble(target="es")``), the camera conventions and shading terms;
- ``scene.bin``: the textures, little-endian, each at an offset that is a multiple of 16 bytes;
- ``model.glb``: the mesh as glTF binary (trimesh), with the renderer's vertex layout as attributes;
- the static page: ``index.html``, ``viewer.js``, ``path-detail-material.js`` (the three.js material),
  ``three.module.min.js`` and its licence ``three.LICENSE``.

Arrays follow the renderer: the grid ``(M, N, 4) float32`` (row ``j`` is ``v`` cell ``j``), the data
``(H, W, 4) float32``, uploaded row 0 first (GL row 0 at ``v = 0``); the relief map as RGBA16F
``(n.u, n.v, n.h, h)`` with its whole mip chain (box filtered here, so every browser gets the same levels)
and the R8 material index, both row 0 at ``v = 0``.
"""

from __future__ import annotations

import errno
import io
import json
import math
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from importlib import resources
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from path_detail.encode.tolerances import DEFAULT_AA_SAMPLES, DEFAULT_FOV, DEFAULT_LIGHT, DEFAULT_VIEW

from ..detail import Detail, variant_defines
from ..mesh import Material, MeshData
from ..program import assemble
from ..renderer import RenderOptions, subpixel_offsets

MANIFEST_FORMAT = "path-detail/web"
MANIFEST_VERSION = 1
#: the static files of the page, in ``render/web/static``
STATIC_FILES = ("index.html", "viewer.js", "path-detail-material.js", "three.module.min.js", "three.LICENSE")
#: the relief map the split view compares with (texels per side; the renderer's ``--compare relief512``)
RELIEF_RESOLUTION = 512
_ALIGN = 16


@dataclass
class Site:
    """The viewer's files (name → bytes) and what they hold."""

    files: dict[str, bytes]
    manifest: dict[str, Any]
    notes: list[str] = field(default_factory=list)

    @property
    def nbytes(self) -> int:
        return sum(len(b) for b in self.files.values())


class _Binary:
    """``scene.bin`` under construction: arrays appended at 16-byte offsets, described for the manifest."""

    def __init__(self) -> None:
        self.buffer = io.BytesIO()

    def add(self, array: np.ndarray, dtype: str) -> dict[str, Any]:
        data = np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder("<"))
        pad = (-self.buffer.tell()) % _ALIGN
        self.buffer.write(b"\0" * pad)
        offset = self.buffer.tell()
        self.buffer.write(data.tobytes())
        return {"offset": offset, "length": data.nbytes, "dtype": np.dtype(dtype).name, "shape": list(data.shape)}


def static_bytes(name: str) -> bytes:
    """A file of the page (``render/web/static/NAME``)."""
    return resources.files("path_detail.render.web").joinpath("static", name).read_bytes()


def glb_bytes(mesh: MeshData) -> bytes:
    """``mesh`` as glTF binary: POSITION, NORMAL, TEXCOORD_0 (glTF's ``v`` down) and, exactly as the
    renderer uploads them (``MeshData.interleaved``), ``_UV`` (``v`` up), ``_TANGENT``, ``_UV_SCALE``,
    ``_CURVATURE`` (float32)."""
    tm = trimesh.Trimesh(
        vertices=mesh.positions.astype(np.float64), faces=mesh.faces.astype(np.int64),
        vertex_normals=mesh.normals.astype(np.float64), process=False, validate=False,
        visual=trimesh.visual.TextureVisuals(uv=mesh.uvs.astype(np.float64)),
    )
    tm.vertex_attributes["_UV"] = mesh.uvs.astype(np.float32)
    tm.vertex_attributes["_TANGENT"] = mesh.tangents.astype(np.float32)
    tm.vertex_attributes["_UV_SCALE"] = mesh.uv_scale.astype(np.float32)
    tm.vertex_attributes["_CURVATURE"] = mesh.curvature.astype(np.float32)
    return trimesh.exchange.gltf.export_glb(tm, include_normals=True)


def mip_chain(rgba: np.ndarray) -> list[np.ndarray]:
    """``rgba`` ``(R, R, C)`` and its box-filtered levels down to 1 × 1 (odd sizes keep their last row and
    column out of the average, as ``glGenerateMipmap`` may)."""
    levels = [rgba.astype(np.float32)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        a = levels[-1]
        h, w = max(a.shape[0] // 2, 1), max(a.shape[1] // 2, 1)
        a = a[: 2 * h if a.shape[0] > 1 else 1, : 2 * w if a.shape[1] > 1 else 1]
        ky, kx = (2 if a.shape[0] > 1 else 1), (2 if a.shape[1] > 1 else 1)
        levels.append(a.reshape(h, ky, w, kx, -1).mean(axis=(1, 3)))
    return levels


def shader_pair(name: str) -> dict[str, Any]:
    """The ES 3.00 vertex and fragment sources of ``name`` without variant defines (the page adds them
    after the ``#version`` line, as ``render.program`` does), with the declared names and the legend."""
    frag = assemble(name, None, extra={"FRAGMENT_SHADER": 1}, target="es")
    vert = assemble(name, None, extra={"VERTEX_SHADER": 1}, target="es")
    return {"vertex": vert.text, "fragment": frag.text, "declared": sorted(frag.declared),
            "sources": list(frag.sources)}


def _material(m: Material) -> dict[str, Any]:
    return {"diffuse": list(map(float, m.diffuse)), "specular": list(map(float, m.specular)),
            "shininess": float(m.shininess)}


def variants(detail: Detail | None, *, aa_samples: int = DEFAULT_AA_SAMPLES) -> list[dict[str, Any]]:
    """Every variant the page toggles (``aa``, ``shadows``, ``curved``, ``aov``), each with the defines
    ``render`` compiles for those options and the uniforms that depend on them."""
    out = []
    for aa, shadows, curved, aov in product((0, 1), repeat=4):
        defines = variant_defines(detail, shadows=bool(shadows), curved=bool(curved), aa=bool(aa),
                                  aa_samples=aa_samples, aovs=bool(aov),
                                  far=False)  # the page does not upload the far-view pyramid
        uniforms: dict[str, Any] = {}
        if detail is not None:
            uniforms["u_point_limit"] = int(defines.get("CONFIG_MAX_HITS", 16)) - 1
            if "CONFIG_AA_SAMPLES" in defines:
                offsets = subpixel_offsets(int(defines["CONFIG_AA_SAMPLES"]))
                uniforms["u_aa_offsets"] = [float(np.float32(c)) for xy in offsets for c in xy]
        out.append({"aa": aa, "shadows": shadows, "curved": curved, "aov": aov, "defines": defines,
                    "uniforms": uniforms})
    return out


def build_site(mesh: MeshData, detail: Detail | None, *, relief=None, title: str = "path-detail",
               options: RenderOptions | None = None) -> Site:
    """The viewer's files for ``mesh`` with ``detail`` (``None``: the bare mesh); ``relief`` a
    ``render.baselines.relief.ReliefMaps`` for the split view, or ``None`` (no split view)."""
    options = options or RenderOptions()
    binary = _Binary()
    textures: dict[str, Any] = {}
    uniforms: dict[str, Any] = {}
    if detail is not None:
        textures["grid"] = binary.add(detail.grid, "float32")
        textures["data"] = binary.add(detail.data, "float32")
        detail.set_uniforms(lambda name, value: uniforms.__setitem__(name, _jsonable(value)))
    base = detail.base_material if detail is not None and detail.base_material else None
    base = base or mesh.material or Material()
    curved_default = bool(np.abs(mesh.curvature).max() > 1e-6) if len(mesh.curvature) else False
    shaders = {"surface": shader_pair("surface.glsl")}
    relief_info = None
    if relief is not None:
        from ..baselines.relief import BINARY_STEPS, LINEAR_STEPS

        rgba = np.dstack([relief.normal, relief.height[..., None]])[::-1]  # GL row 0 is v = 0
        levels = [binary.add(level, "float16") for level in mip_chain(rgba)]
        mats = relief.materials or [Material()]
        relief_info = {
            "resolution": relief.resolution, "levels": levels,
            "material": binary.add(np.ascontiguousarray(relief.material[::-1]), "uint8"),
            # the relief renderer's defaults; RELIEF_SHADOWS follows the page's shadows toggle
            "defines": {"RELIEF_LINEAR_STEPS": LINEAR_STEPS, "RELIEF_BINARY_STEPS": BINARY_STEPS,
                        "RELIEF_MATERIALS": max(1, len(mats))},
            "uniforms": {"u_h_top": float(relief.h_top), "u_h_min": float(relief.h_min),
                         "u_mat_diffuse": [float(c) for m in mats for c in m.diffuse],
                         "u_mat_specular": [float(c) for m in mats for c in m.specular],
                         "u_mat_shininess": [float(m.shininess) for m in mats]},
        }
        shaders["relief"] = shader_pair("relief.glsl")
    h_top, h_min = (detail.scene_texel[:2] if detail is not None else (0.0, 0.0))
    manifest = {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "title": title,
        "binary": "scene.bin",
        "mesh": "model.glb",
        "camera": {"centre": [float(x) for x in mesh.centre], "radius": float(mesh.radius),
                   "fov": float(DEFAULT_FOV), "view": list(map(float, DEFAULT_VIEW)),
                   "light": list(map(float, DEFAULT_LIGHT))},
        "shading": {"background": list(options.background), "light_color": list(options.light_color),
                    "ambient": list(options.ambient), "base_material": _material(base)},
        "detail": None if detail is None else {
            "source": detail.encoded_from or detail.source, "textures": textures, "uniforms": uniforms,
            "h_top": float(h_top), "h_min": float(h_min)},
        "curved_default": curved_default,
        "variants": variants(detail),
        "shaders": shaders,
        "relief": relief_info,
    }
    files = {name: static_bytes(name) for name in STATIC_FILES}
    files["scene.json"] = (json.dumps(manifest, allow_nan=False, separators=(",", ":")) + "\n").encode()
    files["scene.bin"] = binary.buffer.getvalue()
    files["model.glb"] = glb_bytes(mesh)
    return Site(files, manifest)


def _jsonable(value: Any) -> Any:
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"non-finite uniform value {value}")
    return value


def write_site(site: Site, folder: str | os.PathLike[str]) -> list[Path]:
    """Write ``site`` into ``folder``: every file goes to a temporary folder beside it first; a new folder is
    then that folder renamed, an existing one gets the files renamed in only once all are written and none
    of its names is taken by a folder. A failure leaves ``folder`` as it was (a folder made for it removed);
    errors name the file in ``folder`` they concern."""
    folder = Path(folder)
    for name in site.files:
        if (folder / name).is_dir():
            raise OSError(errno.EISDIR, "is a folder, where the page puts a file", str(folder / name))
    made = [p for p in (folder, *folder.parents) if not p.exists()]
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    try:
        umask = os.umask(0)
        os.umask(umask)
        for name, data in site.files.items():
            try:
                (tmp / name).write_bytes(data)
            except OSError as exc:  # a full disk, say: name the output, not the temporary file
                raise OSError(exc.errno, exc.strerror or str(exc), str(folder / name)) from exc
            os.chmod(tmp / name, 0o666 & ~umask)
        if not folder.exists():
            os.chmod(tmp, 0o777 & ~umask)
            os.replace(tmp, folder)
        else:
            for name in site.files:
                os.replace(tmp / name, folder / name)
        made = []
        return [folder / name for name in site.files]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        for made_folder in made:  # innermost first (the folder itself was never made: skip it)
            if not made_folder.exists():
                continue
            try:
                made_folder.rmdir()
            except OSError:
                break
