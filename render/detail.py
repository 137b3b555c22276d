"""The detail a render draws: the encoded grid and data textures (``docs/format.md``), where they come
from, and the shader variant they call for.

:func:`load_detail` is the one place that talks to the encoder: an encoded ``.exr`` is read with
``path_detail.encode.exr.read_encoded``; a ``.paths.json`` / ``.svg`` is encoded with
``path_detail.encode.encoder.encode_file`` and cached (keyed by the file's content and the encoder's
source) so the next render reads the cache.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import moderngl
import numpy as np

from path_detail.encode.errors import InputError  # detail that cannot be used (one line naming the file)
from path_detail.encode.tolerances import DEFAULT_AA_SAMPLES

from .mesh import Material

#: capability flags read from the EXR metadata (``pathdetail:<name>``), all default 0
FLAGS = ("has_quadratic", "has_multi", "has_special", "has_protrusion", "has_perturbation",
         "has_curved_perturbation", "has_crossing", "has_non_height_field")
#: relation flags (``pathdetail:<name>``) that compile a piece of the CSG code in, each default 1: an EXR
#: written before the encoder recorded them keeps the code (docs/format.md)
RELATION_FLAGS = {"has_caps": "HAS_CAPS", "has_corner": "HAS_CORNER", "has_intersected_end": "HAS_INTERSECTED_END"}
#: sizes of the generic (all-on) variant: at least these, more if the scene needs more
GENERIC_MAX_HITS = 16
GENERIC_MAX_LIST = 16




@dataclass
class Detail:
    """Encoded detail. ``grid`` ``(M, N, 4) float32`` (row ``j`` is ``v ∈ [j/M, (j+1)/M)``), ``data``
    ``(H, W, 4) float32`` (texel ``k`` at row ``k // W``, column ``k % W``), ``meta`` the metadata
    (keys without the ``pathdetail:`` prefix)."""

    grid: np.ndarray
    data: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    far: np.ndarray | None = None  # (h, w, 8) float32: level 0 of the far-view pyramid (encode.prefilter)
    encoded_from: str | None = None  # the paths.json / svg this was encoded from, if any
    cache: str | None = None  # the cache file used, if any
    encode_options: dict[str, Any] = field(default_factory=dict)  # what load_detail encoded it with
    far_tried: bool = False  # ensure_far has asked the encoder once

    @property
    def far_nbytes(self) -> int:
        """GPU bytes of the far-view pyramid as uploaded (two RGBA8 textures, whole mip chain); 0 without one."""
        if self.far is None:
            return 0
        from path_detail.encode.prefilter import gpu_nbytes

        return gpu_nbytes(self.far.shape[1], self.far.shape[0])

    def ensure_far(self) -> bool:
        """Give the detail its far-view pyramid where it can have one, on demand (``--aa`` asks): a detail
        encoded from a paths.json / SVG is encoded again with ``far=True`` (cached beside the plain
        encoding); an EXR without the ``far`` part, or a scene too large for the pyramid, stays without.
        True when the detail then has it."""
        if self.far is None and self.encoded_from is not None and not self.far_tried:
            self.far_tried = True
            full = load_detail(self.encoded_from, **{**self.encode_options, "far": True})
            if full.far is not None:
                self.far = full.far
                self.cache = full.cache
                self.meta.update({k: v for k, v in full.meta.items() if k.startswith("far_")})
        return self.far is not None

    def flag(self, name: str) -> bool:
        return bool(int(float(self.meta.get(name, 0) or 0)))

    def number(self, name: str, default: float = 0.0) -> float:
        try:
            return float(self.meta.get(name, default))
        except (TypeError, ValueError):
            return default

    @property
    def header(self) -> tuple[int, int, int, int]:
        """Data texel 0: ``(layout version, profiles_start, materials_start, perturbations_start)``."""
        return tuple(int(x) for x in self.data.reshape(-1, 4)[0])  # type: ignore[return-value]

    @property
    def scene_texel(self) -> tuple[float, float, int, int]:
        """Data texel 1: ``(h_top, h_min, max_hits, element_count)``."""
        t = self.data.reshape(-1, 4)[1]
        return float(t[0]), float(t[1]), int(t[2]), int(t[3])

    @property
    def base_material(self) -> Material | None:
        """Material 0 of the data texture (the scene's base material)."""
        flat = self.data.reshape(-1, 4)
        start = self.header[2]
        if start <= 0 or start + 1 >= len(flat):
            return None
        a, b = flat[start], flat[start + 1]
        return Material(tuple(map(float, a[:3])), tuple(map(float, b[:3])), max(float(a[3]), 1.0))

    def upload(self, ctx: moderngl.Context, far: bool = False,
               buffers: int = 0) -> list[moderngl.Texture | moderngl.Buffer]:
        """Create the grid and the data as float textures (nearest, texelFetch) for units 0 and 1, or as
        storage buffers holding the same texels in order for bindings 0 and 1 (a program's
        ``CONFIG_DATA_BUFFER``: ``buffers`` 1 the grid, 2 the grid and the data); with ``far`` (a program
        that reads the far pyramid, ``VARIANT_FAR``) and a pyramid, also its two mipmapped RGBA8 textures
        (every level of ``encode.prefilter.gpu_levels``; trilinear; the shader decodes them) for units 2 and
        3. A program reads them once :meth:`bind_samplers` has set its units, each draw once :meth:`bind` has
        bound them."""
        m, n = self.grid.shape[:2]
        h, w = self.data.shape[:2]
        grid_bytes = np.ascontiguousarray(self.grid, dtype=np.float32).tobytes()  # cell (i, j) at j N + i
        data_bytes = np.ascontiguousarray(self.data, dtype=np.float32).tobytes()  # texel k at k
        out: list[moderngl.Texture | moderngl.Buffer] = []
        for level, size, data in ((1, (n, m), grid_bytes), (2, (w, h), data_bytes)):
            if buffers >= level:
                out.append(ctx.buffer(data))
                continue
            tex = ctx.texture(size, 4, data, dtype="f4")
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            tex.repeat_x = tex.repeat_y = False
            out.append(tex)
        if self.far is None or not far:
            return out
        return [*out, *self._upload_far(ctx)]

    @staticmethod
    def bind(objects: list[moderngl.Texture | moderngl.Buffer]) -> None:
        """Bind :meth:`upload`'s objects for a draw: textures on their units, buffers on their bindings."""
        for k, obj in enumerate(objects):
            if isinstance(obj, moderngl.Buffer):
                obj.bind_to_storage_buffer(k)
            else:
                obj.use(location=k)

    @staticmethod
    def bind_samplers(program: moderngl.Program) -> None:
        """The texture units :meth:`upload` puts the textures on: grid 0, data 1, the pyramid 2 and 3."""
        for unit, name in enumerate(("u_grid", "u_data", "u_far0", "u_far1")):
            if name in program:
                program[name].value = unit

    def _upload_far(self, ctx: moderngl.Context) -> list[moderngl.Texture]:
        from path_detail.encode.prefilter import gpu_levels

        chain = gpu_levels(self.far)
        h, w = chain[0].shape[:2]
        out = []
        for half in (slice(0, 4), slice(4, 8)):  # units 2 and 3 (bind_samplers)
            tex = ctx.texture((w, h), 4, np.ascontiguousarray(chain[0][..., half]).tobytes(), dtype="f1")
            tex.build_mipmaps()  # allocates the chain; each level is then the box reduction's own
            for k, level in enumerate(chain[1:], start=1):
                tex.write(np.ascontiguousarray(level[..., half]).tobytes(), level=k)
            tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            tex.anisotropy = 1.0  # the shader takes its own taps along the footprint (llvmpipe's
            # anisotropic filtering keeps to level 0 under textureGrad)
            tex.repeat_x = tex.repeat_y = False
            out.append(tex)
        return out

    def set_uniforms(self, setter: Callable[[str, object], None]) -> None:
        m, n = self.grid.shape[:2]
        _, profiles, materials, perturbations = self.header
        h_top, h_min, _, _ = self.scene_texel
        setter("u_grid_size", (n, m))
        setter("u_data_width", int(self.data.shape[1]))
        setter("u_sections", (profiles, materials, perturbations))
        setter("u_h_top", float(h_top))
        setter("u_h_min", float(h_min))
        if self.far is not None:
            pal = [int(x) for x in str(self.meta.get("far_materials", "0,0")).split(",")][:2]
            setter("u_far_materials", tuple(materials + 2 * k for k in (pal + pal[:1] + [0, 0])[:2]))
            from path_detail.encode.prefilter import GPU_OFFSET, GPU_SCALE

            for k in (0, 1):  # the 8-bit channels' decoding: value = offset + scale * stored
                setter(f"u_far_offset{k}", tuple(float(x) for x in GPU_OFFSET[4 * k:4 * k + 4]))
                setter(f"u_far_scale{k}", tuple(float(x) for x in GPU_SCALE[4 * k:4 * k + 4]))


def variant_defines(
    detail: Detail | None, *, shadows: bool = True, curved: bool = False, aa: bool = False,
    generic: bool = False, aa_samples: int = DEFAULT_AA_SAMPLES, aovs: bool = True, profile_stage: int = 0,
    far: bool = True, far_stats: int = 0,
) -> dict[str, int]:
    """The ``#define``s of the shader variant: only what the scene and the options call for, or with
    ``generic`` every data flag on (sizes at least the generic defaults). ``far``: with ``aa``, read the
    far-view pyramid where the detail has one (:meth:`Detail.ensure_far` builds it). ``far_stats``: the
    tests' hook ``CONFIG_FAR_STATS`` (``shaders/config.glsl``), with the pyramid's variant."""
    defines: dict[str, int] = {"HAS_DETAIL": int(detail is not None)}
    if detail is not None:
        max_hits = max(2, int(detail.number("max_hits", detail.scene_texel[2])))
        max_list = max(1, int(detail.number("max_list", 1)))
        if generic:
            defines.update(HAS_QUADRATIC=1, HAS_CSG=1, HAS_PROTRUSION=1, HAS_PERTURBATION=1, HAS_CURVED_PERTURBATION=1,
                           **{name: 1 for name in RELATION_FLAGS.values()},
                           CONFIG_MAX_HITS=max(max_hits, GENERIC_MAX_HITS),
                           CONFIG_MAX_LIST=max(max_list, GENERIC_MAX_LIST))
        else:
            csg = detail.flag("has_multi") or detail.flag("has_special") or detail.flag("has_crossing")
            defines.update(
                HAS_QUADRATIC=int(detail.flag("has_quadratic")),
                HAS_CSG=int(csg),
                HAS_PROTRUSION=int(detail.flag("has_protrusion") or detail.scene_texel[0] > 0),
                HAS_PERTURBATION=int(detail.flag("has_perturbation")),
                HAS_CURVED_PERTURBATION=int(detail.flag("has_curved_perturbation")),
                CONFIG_MAX_HITS=max_hits,
                CONFIG_MAX_LIST=max_list,
                **{define: int(detail.flag(flag) if flag in detail.meta else True)
                   for flag, define in RELATION_FLAGS.items()},
            )
    if detail is not None:
        # a ray crosses at most N + M cells (plus corners); the walk's safety bound follows the grid
        m, n = detail.grid.shape[:2]
        defines["CONFIG_MAX_STEPS"] = 2 * (n + m) + 8
    defines.update(VARIANT_AA=int(aa), VARIANT_SHADOWS=int(shadows), VARIANT_CURVED=int(curved),
                   VARIANT_AOV=int(aovs))
    if aa and far and detail is not None and detail.far is not None:
        # far views: with --aa wherever the detail carries its pyramid (a zoom can reach any footprint;
        # pixels whose footprint stays below the blend's start never read it)
        defines["VARIANT_FAR"] = 1
    if profile_stage:
        defines["CONFIG_PROFILE_STAGE"] = int(profile_stage)
    if far_stats and defines.get("VARIANT_FAR"):
        defines["CONFIG_FAR_STATS"] = int(far_stats)
    if aa and detail is not None:
        defines["CONFIG_AA_SAMPLES"] = int(aa_samples)
    return defines


# --- where detail comes from --------------------------------------------------------------------------

ENCODED_SUFFIXES = (".exr",)
SOURCE_SUFFIXES = (".paths.json", ".json", ".svg")


def _suffix(path: Path) -> str:
    name = path.name.lower()
    return ".paths.json" if name.endswith(".paths.json") else path.suffix.lower()


def find_sidecar(model: str | Path) -> Path | None:
    """The detail file next to ``model``: ``<stem>.exr``, else ``<stem>.paths.json``, else ``<stem>.svg``."""
    model = Path(model)
    for name in (f"{model.stem}.exr", f"{model.stem}.paths.json", f"{model.stem}.svg"):
        candidate = model.with_name(name)
        if candidate.is_file():
            return candidate
    return None


def cache_dir() -> Path:
    """``$PATH_DETAIL_CACHE``, else ``$XDG_CACHE_HOME/path-detail``, else ``~/.cache/path-detail``."""
    if os.environ.get("PATH_DETAIL_CACHE"):
        return Path(os.environ["PATH_DETAIL_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "path-detail"


def _encoder_fingerprint() -> str:
    """Changes whenever the encoder's source changes (so a cache never outlives an encoder fix)."""
    try:
        import path_detail.encode as enc
    except ImportError:
        return "none"
    h = hashlib.sha256()
    for p in sorted(Path(enc.__file__).parent.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def read_encoded_file(path: str | Path) -> Detail:
    """Read an encoded EXR with the encoder's reader, as :class:`Detail`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such detail file")
    try:
        from path_detail.encode.exr import read_encoded
    except ImportError as exc:
        raise InputError(f"{path}: the encoder's EXR reader (path_detail.encode.exr) is not available") from exc
    try:
        result = read_encoded(path)
    except ValueError as exc:  # the encoder's EncodedReadError: one line naming the file
        raise InputError(" ".join(str(exc).split())) from exc
    return as_detail(result, str(path))


def as_detail(result: Any, source: str = "") -> Detail:
    """Adapt the encoder's result (object with ``grid``/``data``/``meta`` or a tuple) to :class:`Detail`."""
    if isinstance(result, Detail):
        return result
    if isinstance(result, tuple):
        grid, data, meta = result[0], result[1], (result[2] if len(result) > 2 else {})
    else:
        grid = result.grid
        data = result.data
        meta = getattr(result, "meta", None) or getattr(result, "metadata", None) or {}
    meta = {str(k).removeprefix("pathdetail:"): v for k, v in dict(meta).items()}
    far = None if isinstance(result, tuple) else getattr(result, "far", None)
    grid = np.asarray(grid, dtype=np.float32)
    data = np.asarray(data, dtype=np.float32)
    if grid.ndim != 3 or grid.shape[2] != 4 or data.ndim != 3 or data.shape[2] != 4:
        raise InputError(f"{source}: grid and data must be RGBA images")
    if far is not None:
        far = np.asarray(far, dtype=np.float32)
        if far.ndim != 3 or far.shape[2] != 8:
            raise InputError(f"{source}: the far pyramid must have 8 channels")
    return Detail(grid=grid, data=data, meta=meta, source=source, far=far)


def load_detail(path: str | Path, **encode_options: Any) -> Detail:
    """Detail from ``path``: an encoded ``.exr`` as it is; a ``.paths.json`` / ``.svg`` encoded on the fly
    (cached under :func:`cache_dir`; the far-view pyramid only with ``far=True``, else on demand:
    :meth:`Detail.ensure_far`)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such detail file")
    suffix = _suffix(path)
    if suffix in ENCODED_SUFFIXES:
        return read_encoded_file(path)
    if suffix not in SOURCE_SUFFIXES:
        raise InputError(f"{path}: unknown detail format (use an encoded .exr, a .paths.json or an .svg)")
    options = {k: v for k, v in encode_options.items() if not (k == "far" and not v)}  # far=False: the plain key
    key = hashlib.sha256(path.read_bytes() + repr(sorted(options.items())).encode()).hexdigest()[:16]
    cached = cache_dir() / f"{path.name}.{key}.{_encoder_fingerprint()}.exr"
    if not cached.is_file():
        _encode_to(path, cached, **encode_options)
    detail = read_encoded_file(cached)
    detail.encoded_from, detail.cache = str(path), str(cached)
    detail.encode_options = {k: v for k, v in options.items() if k != "far"}
    return detail


def _encode_to(source: Path, dest: Path, **options: Any) -> None:
    try:
        from path_detail.encode.encoder import encode_file
        from path_detail.encode.exr import write_encoded
    except ImportError as exc:
        raise InputError(f"{source}: the encoder (path_detail.encode.encoder) is not available") from exc
    result = encode_file(source, **options)
    encoded = getattr(result, "encoded", result)  # EncodeResult carries the textures in .encoded
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.{os.getpid()}.tmp.exr")
    try:
        write_encoded(tmp, encoded)
        os.replace(tmp, dest)
    finally:
        if tmp.exists():
            tmp.unlink()


_as_detail = as_detail  # the earlier private name, still used by some callers
