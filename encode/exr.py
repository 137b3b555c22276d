"""Write and read the encoded textures: one OpenEXR file, part 0 ``grid`` and part 1 ``data``.

Both parts are RGBA float32 with the same display window (OpenImageIO writes multi-part EXR only then).
Metadata lives in header attributes prefixed ``pathdetail:`` (docs/format.md).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from .errors import EncodedReadError

PREFIX = "pathdetail:"


InputError = EncodedReadError


@dataclass
class Encoded:
    grid: np.ndarray  # (nv, nu, 4) float32, row j = v cell j
    data: np.ndarray  # (H, W, 4) float32
    meta: dict[str, int | float | str]

    @property
    def nbytes(self) -> int:
        return int(self.grid.nbytes + self.data.nbytes)


def _spec(name: str, arr: np.ndarray, full: tuple[int, int]) -> oiio.ImageSpec:
    h, w = arr.shape[:2]
    spec = oiio.ImageSpec(w, h, 4, oiio.FLOAT)
    spec.full_x, spec.full_y = 0, 0
    spec.full_width, spec.full_height = full
    spec.attribute("oiio:subimagename", name)
    spec.attribute("compression", "zip")
    return spec


def write_encoded(path: str | os.PathLike[str], enc: Encoded) -> None:
    """Write atomically: a temporary file beside ``path`` renamed onto it once complete."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    full = (max(enc.grid.shape[1], enc.data.shape[1]), max(enc.grid.shape[0], enc.data.shape[0]))
    specs = (_spec("grid", enc.grid, full), _spec("data", enc.data, full))
    for spec in specs:
        for k, v in enc.meta.items():
            spec.attribute(PREFIX + k, v if isinstance(v, str | float) else int(v))
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".exr", dir=path.parent)
    os.close(fd)
    try:
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, specs):
            raise OSError(f"{path}: cannot write EXR: {oiio.geterror()}")
        ok = out.write_image(np.ascontiguousarray(enc.grid, dtype=np.float32))
        ok = ok and out.open(tmp, specs[1], "AppendSubimage")
        ok = ok and out.write_image(np.ascontiguousarray(enc.data, dtype=np.float32))
        out.close()
        if not ok:
            raise OSError(f"{path}: cannot write EXR: {out.geterror()}")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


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
    finally:
        inp.close()
    if meta.get("format") != "path-detail/textures":
        raise EncodedReadError.at(path, "not a path-detail texture file (no pathdetail:format attribute)")
    if int(meta.get("version", 0)) != 1:
        raise EncodedReadError.at(path, f"texture layout version {meta.get('version')} is not supported (expected 1)")
    return Encoded(grid=parts[0], data=parts[1], meta=meta)
