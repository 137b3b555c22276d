"""The material's own displacement map: an OBJ + MTL with a 16-bit map renders with no other argument,
and matches rendering its vectorized paths.json explicitly (issue: detail from the model itself)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import OpenImageIO as oiio
import pytest

from path_detail.cli.material_detail import InputError, find_displacement
from path_detail.encode.paths import parse_scene
from path_detail.encode.solid import height_map

from helpers import SAMPLES, line_path, scene_doc


def _write_map(path, value=None):
    doc = scene_doc([line_path((0.15, 0.5), (0.85, 0.5), caps="none"), line_path((0.5, 0.2), (0.5, 0.8))])
    hm = height_map(parse_scene(doc).scene, 96, 96, supersample=2)
    v = np.clip(0.5 + hm / 0.05, 0, 1) if value is None else np.full_like(hm, value)
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(96, 96, 1, oiio.UINT16))
    out.write_image((v * 65535).round().astype(np.uint16)[..., None])
    out.close()


@pytest.fixture
def model(tmp_path):
    shutil.copy(SAMPLES / "plane.obj", tmp_path / "plane.obj")
    (tmp_path / "plane.mtl").write_text("newmtl plane\nKd 0.7 0.7 0.7\nKs 0.1 0.1 0.1\nNs 24\n"
                                        "disp -mm -0.025 0.05 carved.png\n")
    _write_map(tmp_path / "carved.png")
    return tmp_path / "plane.obj"


def _render(*args, cwd):
    return subprocess.run([sys.executable, "-m", "path_detail.cli.main", "render", *args, "--size", "48x48",
                           "--frames", "1", "--warmup", "0"], cwd=cwd, capture_output=True, text=True)


def _pixels(path):
    return oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)


def test_find_displacement_parses_options(model):
    ref = find_displacement(model)
    assert ref.keyword == "disp" and ref.path.name == "carved.png" and ref.line == 5
    assert ref.scale == pytest.approx(0.05) and ref.mid_level == pytest.approx(0.5)


def test_renders_from_the_mtl_and_matches_the_explicit_paths(model, tmp_path):
    res = _render(str(model), "-o", str(tmp_path / "auto.png"), "--report", str(tmp_path / "r.json"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    assert "plane.mtl:5: disp carved.png" in rep["detail_from_material"]
    cached = sorted(tmp_path.glob("plane.carved.*.paths.json"))
    assert len(cached) == 1
    assert len(json.loads(cached[0].read_text())["paths"]) >= 2
    res2 = _render(str(model), "-o", str(tmp_path / "explicit.png"), "--detail", str(cached[0]), cwd=tmp_path)
    assert res2.returncode == 0, res2.stderr
    a, b = _pixels(tmp_path / "auto.png"), _pixels(tmp_path / "explicit.png")
    assert np.array_equal(a, b)
    # the detail is really there: the image differs from the bare base surface
    res3 = _render(str(model), "-o", str(tmp_path / "bare.png"), "--no-detail", cwd=tmp_path)
    assert res3.returncode == 0
    assert np.abs(_pixels(tmp_path / "bare.png") - a).max() > 0.05
    # a second run reuses the cache
    res4 = _render(str(model), "-o", str(tmp_path / "again.png"), "--report", str(tmp_path / "r2.json"), cwd=tmp_path)
    assert "cached" in json.loads((tmp_path / "r2.json").read_text())["detail_from_material"]
    # a changed map invalidates it
    _write_map(tmp_path / "carved.png", value=0.5)
    res5 = _render(str(model), "-o", str(tmp_path / "flat.png"), cwd=tmp_path)
    assert res5.returncode == 0 and res4.returncode == 0
    assert len(sorted(tmp_path.glob("plane.carved.*.paths.json"))) == 2


def test_unreadable_map_names_the_mtl_line(model, tmp_path):
    (tmp_path / "carved.png").write_text("not an image")
    res = _render(str(model), "-o", str(tmp_path / "x.png"), cwd=tmp_path)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "plane.mtl:5" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.png").exists()


def test_malformed_options_and_missing_file(tmp_path):
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "m.mtl").write_text("newmtl a\nbump -bm\n")
    with pytest.raises(InputError, match=r"m.mtl:2"):
        find_displacement(tmp_path / "m.obj")
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 1 1 1\n")
    assert find_displacement(tmp_path / "m.obj") is None
