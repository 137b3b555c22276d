"""Write and read the encoded textures: one OpenEXR file, part 0 ``grid``, part 1 ``data`` and, where the
encoder built the far-view pyramid (``encode.prefilter``), part 2 ``far``.

``grid`` and ``data`` are RGBA float32, ``far`` 8 half-float channels (level 0 of the pyramid; the
levels below are rebuilt on load); all parts share one display window (OpenImageIO writes multi-part
EXR only then).
Metadata lives in header attributes prefixed ``pathdetail:`` (docs/format.md).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from .errors import EncodedReadError
from .files import atomic_output
from .pack import LAYOUT_VERSION

PREFIX = "pathdetail:"


InputError = EncodedReadError


@dataclass
class Encoded:
    grid: np.ndarray  # (nv, nu, 4) float32, row j = v cell j
    data: np.ndarray  # (H, W, 4) float32
    meta: dict[str, int | float | str]
    far: np.ndarray | None = None  # (h, w, 8) float32: level 0 of the far-view pyramid, row j = v texel j

    @property
    def far_nbytes(self) -> int:
        """Bytes of the far pyramid on the GPU: every level, two RGBA8 textures (``prefilter.gpu_nbytes``)."""
        if self.far is None:
            return 0
        from .prefilter import gpu_nbytes

        return gpu_nbytes(self.far.shape[1], self.far.shape[0])

    @property
    def nbytes(self) -> int:
        """Texture bytes the renderer uploads: grid, data and (if any) the far pyramid's levels."""
        return int(self.grid.nbytes + self.data.nbytes) + self.far_nbytes


def _spec(name: str, arr: np.ndarray, full: tuple[int, int]) -> oiio.ImageSpec:
    h, w = arr.shape[:2]
    if name == "far":
        from .prefilter import CHANNELS

        spec = oiio.ImageSpec(w, h, len(CHANNELS), oiio.HALF)
        spec.channelnames = tuple(f"far.{c}" for c in CHANNELS)
    else:
        spec = oiio.ImageSpec(w, h, 4, oiio.FLOAT)
    spec.full_x, spec.full_y = 0, 0
    spec.full_width, spec.full_height = full
    spec.attribute("oiio:subimagename", name)
    spec.attribute("compression", "zip")
    return spec


def write_encoded(path: str | os.PathLike[str], enc: Encoded) -> None:
    """Write atomically (:func:`encode.files.atomic_output`: a temporary file beside ``path`` renamed onto it
    once complete, with the usual permissions)."""
    path = Path(path)
    parts = [("grid", enc.grid), ("data", enc.data)] + ([("far", enc.far)] if enc.far is not None else [])
    full = (max(a.shape[1] for _, a in parts), max(a.shape[0] for _, a in parts))
    specs = tuple(_spec(name, arr, full) for name, arr in parts)
    for spec in specs:
        for k, v in enc.meta.items():
            spec.attribute(PREFIX + k, v if isinstance(v, str | float) else int(v))
    with atomic_output(path) as tmp_path:
        tmp = str(tmp_path)
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, specs):
            raise OSError(f"{path}: cannot write EXR: {oiio.geterror()}")
        ok = True
        for k, (name, arr) in enumerate(parts):
            if k:
                ok = ok and out.open(tmp, specs[k], "AppendSubimage")
            dtype = np.float16 if name == "far" else np.float32
            ok = ok and out.write_image(np.ascontiguousarray(arr, dtype=dtype))
        out.close()
        if not ok:
            raise OSError(f"{path}: cannot write EXR: {out.geterror()}")


def read_encoded(path: str | os.PathLike[str]) -> Encoded:
    """Read a file written by :func:`write_encoded`. Raises :class:`EncodedReadError` otherwise."""
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise EncodedReadError.at(path, f"cannot read as an image: {oiio.geterror().strip() or 'unknown error'}")
    try:
        parts = []
        meta: dict[str, int | float | str] = {}
        for sub in range(2):
            if not inp.seek_subimage(sub, 0):
                part = ("grid", "data")[sub]
                raise EncodedReadError.at(path, f"not a path-detail texture file (it has no '{part}' part)")
            spec = inp.spec()
            if spec.nchannels != 4:
                raise EncodedReadError.at(path, f"not a path-detail texture file (part {sub} is not RGBA)")
            if sub == 0:
                for attr in spec.extra_attribs:
                    if attr.name.startswith(PREFIX):
                        meta[attr.name[len(PREFIX):]] = attr.value
            arr = inp.read_image(sub, 0, 0, 4, "float")
            parts.append(np.asarray(arr, dtype=np.float32).reshape(spec.height, spec.width, 4))
        far = _read_far(inp, path)
    finally:
        inp.close()
    if meta.get("format") != "path-detail/textures":
        raise EncodedReadError.at(path, "not a path-detail texture file (no pathdetail:format attribute)")
    if int(meta.get("version", 0)) != LAYOUT_VERSION:
        raise EncodedReadError.at(path, f"texture layout version {meta.get('version')} is not supported (expected "
                                        f"{LAYOUT_VERSION}: encode its paths.json again)")
    return Encoded(grid=parts[0], data=parts[1], meta=meta, far=far)


def _read_far(inp: oiio.ImageInput, path: str | os.PathLike[str]) -> np.ndarray | None:
    """Part 2 ``far`` (channels picked by name), or None where the file has none."""
    from .prefilter import CHANNELS

    if not inp.seek_subimage(2, 0):
        return None
    spec = inp.spec()
    names = list(spec.channelnames)
    want = [f"far.{c}" for c in CHANNELS]
    if spec.getattribute("oiio:subimagename") != "far" or any(w not in names for w in want):
        raise EncodedReadError.at(path, "not a path-detail texture file (part 2 is not the far pyramid)")
    arr = np.asarray(inp.read_image(2, 0, 0, spec.nchannels, "float"), dtype=np.float32)
    arr = arr.reshape(spec.height, spec.width, spec.nchannels)
    return np.ascontiguousarray(arr[..., [names.index(w) for w in want]])
