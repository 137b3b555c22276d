"""``path-detail bake`` (encode/bake.py, cli/bake_cmd.py): the baked maps against the solid, the box filter
against brute force, the normal and material maps, the files as OpenImageIO reads them, and
bake → vectorize giving the paths back."""

from __future__ import annotations

import json

import numpy as np
import OpenImageIO as oiio
import pytest

from path_detail.cli.main import run
from path_detail.encode import bake as bk
from path_detail.encode.encoder import load_any
from path_detail.encode.paths import parse_scene
from path_detail.encode.solid import Solid, height_map
from path_detail.vectorize import compare, pipeline, synth

from helpers import SAMPLES, line_path, scene_doc

#: a V groove along v at u = C (half-width W, depth D), a trapezoid ridge along u at v = 0.7, and a U-ish
#: groove of another material along u at v = 0.3: every height away from their kinks is linear in UV
C, W, D = 0.3, 0.04, 0.02
PROFILES = {
    "v": {"points": [[-W, 0.0], [0.0, -D], [W, 0.0]]},
    "ridge": {"points": [[-0.03, 0.0], [-0.01, 0.012], [0.01, 0.012], [0.03, 0.0]]},
    "box": {"points": [[-0.025, 0.0], [-0.015, -0.01], [0.015, -0.01], [0.025, 0.0]]},
}
MATERIALS = {"red": {"diffuse": [0.8, 0.1, 0.1]}, "blue": {"diffuse": [0.1, 0.1, 0.8]}}


def _doc() -> dict:
    return scene_doc([line_path((C, 0.05), (C, 0.95), profile="v", material="red"),
                      line_path((0.45, 0.7), (0.95, 0.7), profile="ridge", material="blue"),
                      line_path((0.45, 0.3), (0.95, 0.3), profile="box", material="red")],
                     profiles=PROFILES, materials=MATERIALS)


def _scene():
    return parse_scene(_doc()).scene


def _groove(u: np.ndarray) -> np.ndarray:
    """The V groove's surface (texture units) across ``u``, away from its ends."""
    return np.minimum(0.0, -D * (1.0 - np.abs(u - C) / W))


def _texel_uv(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Texel centres' ``u`` (W,) and ``v`` (H,), row 0 at v = 1."""
    return (np.arange(width) + 0.5) / width, 1.0 - (np.arange(height) + 0.5) / height


def test_height_equals_the_groove_where_it_is_linear_and_the_box_filter_at_its_kinks():
    n, k = 128, 4
    baked = bk.bake(_scene(), n, n, supersample=k)
    us, vs = _texel_uv(n, n)
    rows = np.nonzero((vs > 0.2) & (vs < 0.8) & (np.abs(vs - 0.7) > 0.06) & (np.abs(vs - 0.3) > 0.06))[0]
    x0, x1 = np.arange(n) / n, np.arange(1, n + 1) / n
    kinks = np.array([C - W, C, C + W])
    straddle = ((x0[:, None] < kinks) & (x1[:, None] > kinks)).any(axis=1)
    reach = (x1 > C - W) & (x0 < C + W)
    linear = reach & ~straddle
    assert linear.sum() >= 6 and straddle.sum() == 3
    got = baked.height[np.ix_(rows, np.nonzero(linear)[0])]
    # a linear function's box filter is its value at the texel's centre
    np.testing.assert_allclose(got, np.broadcast_to(_groove(us[linear]), got.shape), rtol=0, atol=2e-8)
    # at a kink, against a brute-force box filter (64² samples) within the k×k midpoint rule's error:
    # one sub-column in k holds the kink and errs by at most |slope jump| x its width / 8
    fine = (np.arange(64) + 0.5) / 64
    cols = np.nonzero(straddle)[0]
    brute = np.array([_groove((c + fine) / n).mean() for c in cols])
    jump = np.array([1.0, 2.0, 1.0]) * D / W
    bound = jump / (8 * n * k * k)
    err = np.abs(baked.height[np.ix_(rows, cols)] - brute)
    assert (err <= bound * 1.05 + 1e-9).all(), (err.max(axis=0), bound)
    # and exactly the mean of Solid.top at the same k×k stratified samples
    solid = Solid.from_scene(_scene())
    r = rows[len(rows) // 2]
    offs = (np.arange(k) + 0.5) / k
    for c in cols:
        uu, vv = np.meshgrid((c + offs) / n, 1.0 - (r + offs) / n)
        ref = solid.top(np.stack([uu.ravel(), vv.ravel()], axis=1)).mean()
        assert abs(baked.height[r, c] - ref) < 1e-8


@pytest.mark.parametrize("name", ["letters", "ornament", "crossing", "one-sided"])
def test_height_is_the_solids_box_filter_over_tiles(name):
    """Protrusions (letters), quadratics (ornament), an X crossing, a one-sided profile, in tiles of 40
    texels (partial ones at the borders): every texel is the mean of Solid.top at its k x k samples, as
    the reference rasterizer (``encode.solid.height_map``, one plain Solid over the whole image) gives."""
    scene = load_any(SAMPLES / f"{name}.paths.json").scene
    n, k = 72, 3
    baked = bk.bake(scene, n, n, supersample=k, tile=40)
    ref = height_map(scene, n, n, supersample=k)
    assert np.abs(ref).max() > 1e-3
    np.testing.assert_allclose(baked.height, ref, rtol=0, atol=1e-8)
    # one tile gives the same maps
    whole = bk.bake(scene, n, n, supersample=k, tile=n)
    assert np.array_equal(whole.height, baked.height) and np.array_equal(whole.material, baked.material)


def test_height_equals_solid_top_at_texel_centres_where_the_surface_is_planar():
    """The letters (protrusions cut by grooves): where Solid.top at 5x5 points of a texel fits a plane,
    the baked texel is Solid.top at its centre."""
    scene = load_any(SAMPLES / "letters.paths.json").scene
    n = 72
    baked = bk.bake(scene, n, n, supersample=3)
    solid = Solid.from_scene(scene)
    f = (np.arange(5) + 0.5) / 5
    cols, rows = np.meshgrid(np.arange(n), np.arange(n))
    X = np.stack([(cols[..., None, None] + f[None, :]) / n + 0 * f[:, None],
                  1.0 - (rows[..., None, None] + f[:, None]) / n + 0 * f[None, :]], axis=-1).reshape(-1, 2)
    top = solid.top(X).reshape(n, n, 25)
    # a plane through the 25 samples of each texel: h = a + b·x + c·y (least squares)
    gx, gy = np.meshgrid(f - 0.5, f - 0.5)
    A = np.stack([np.ones(25), gx.ravel(), gy.ravel()], axis=1)
    coef, *_ = np.linalg.lstsq(A, top.reshape(-1, 25).T, rcond=None)
    resid = np.abs(A @ coef - top.reshape(-1, 25).T).max(axis=0).reshape(n, n)
    planar = resid < 1e-9
    featured = planar & (np.abs(top).max(axis=2) > 1e-6)
    assert featured.sum() >= 40, featured.sum()
    centre = solid.top(np.stack([(cols + 0.5) / n, 1.0 - (rows + 0.5) / n], axis=-1).reshape(-1, 2)).reshape(n, n)
    np.testing.assert_allclose(baked.height[planar], centre[planar], rtol=0, atol=1e-7)


def test_normals_are_the_height_gradient_and_follow_opengl():
    n = 128
    baked = bk.bake(_scene(), n, n, supersample=2)
    nm = bk.normal_map(baked.height)
    assert nm.shape == (n, n, 3) and np.allclose(np.linalg.norm(nm, axis=2), 1.0, atol=1e-6)
    gy, gx = np.gradient(baked.height.astype(np.float64), 1.0 / n)
    want = np.stack([-gx, gy, np.ones_like(gx)], axis=2)  # rows go down: dh/dv = -dh/drow
    want /= np.linalg.norm(want, axis=2, keepdims=True)
    np.testing.assert_allclose(nm, want, atol=1e-5)
    assert np.array_equal(bk.normal_map(baked.height, band=7), nm)  # in bands of rows: the same normals
    us, vs = _texel_uv(n, n)
    r = int(np.argmin(np.abs(vs - 0.5)))
    # the groove's left facet (h falls toward +u) leans toward +u: the facet's own normal (D/W, 0, 1)
    left = np.nonzero((us > C - W + 2 / n) & (us < C - 2 / n))[0]
    facet = np.array([D / W, 0.0, 1.0]) / np.hypot(D / W, 1.0)
    np.testing.assert_allclose(nm[r, left], np.broadcast_to(facet, (len(left), 3)), atol=1e-5)
    # the ridge at v = 0.7: its upper flank (v above the crest) faces +v, green up as in OpenGL
    c = int(np.argmin(np.abs(us - 0.7)))
    upper = int(np.argmin(np.abs(vs - 0.72)))
    lower = int(np.argmin(np.abs(vs - 0.68)))
    assert nm[upper, c, 1] > 0.3 and nm[lower, c, 1] < -0.3


def test_materials_are_the_paths_materials():
    n = 96
    baked = bk.bake(_scene(), n, n, supersample=3)
    assert baked.material_ids == ["red", "blue"]
    us, vs = _texel_uv(n, n)

    def at(u: float, v: float) -> int:
        return int(baked.material[int(np.argmin(np.abs(vs - v))), int(np.argmin(np.abs(us - u)))])

    assert at(C, 0.5) == at(C - 0.6 * W, 0.5) == 1  # the V groove, floor and facet: red
    assert at(0.7, 0.7) == at(0.7, 0.7 + 0.02) == 2  # the ridge's top and flank: blue
    assert at(0.7, 0.3) == 1  # the box groove's floor: red
    assert at(0.1, 0.5) == at(0.7, 0.5) == at(C, 0.99) == 0  # the base
    # the majority: a texel whose samples are mostly groove is the groove's
    solid = Solid.from_scene(_scene())
    k = 3
    offs = (np.arange(k) + 0.5) / k
    edge_cols = np.nonzero(np.abs(us - (C + W)) < 1.5 / n)[0]
    r = int(np.argmin(np.abs(vs - 0.5)))
    for c in edge_cols:
        uu, vv = np.meshgrid((c + offs) / n, 1.0 - (r + offs) / n)
        inside = (solid.top(np.stack([uu.ravel(), vv.ravel()], axis=1)) < -1e-9).sum()
        assert baked.material[r, c] == (1 if inside > k * k / 2 else 0), (c, inside)


def _read(path) -> tuple[np.ndarray, oiio.ImageSpec]:
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    spec = inp.spec()
    px = np.asarray(inp.read_image(0, 0, 0, spec.nchannels, spec.format))
    inp.close()
    return px.reshape(spec.height, spec.width, spec.nchannels), spec


def test_cli_writes_png_and_exr_that_read_back(tmp_path, capsys):
    src = tmp_path / "scene.paths.json"
    src.write_text(json.dumps(_doc()))
    scene = _scene()
    ref = bk.bake(scene, 80, 64, supersample=2)
    for suffix in (".png", ".exr"):
        out, nrm, mat, rep = (tmp_path / f"h{suffix}", tmp_path / f"n{suffix}", tmp_path / "m.png",
                              tmp_path / "r.json")
        code = run(["bake", str(src), "--size", "80x64", "--supersample", "2", "-o", str(out),
                    "--normal", str(nrm), "--material", str(mat), "--report", str(rep)])
        assert code == 0, capsys.readouterr().err
        printed = capsys.readouterr().out
        report = json.loads(rep.read_text())
        # the ridge reaches 0.012 above the base, the groove 0.02 below: within vectorize's ±0.025
        assert (report["mid_level"], report["scale"]) == (0.5, 0.05)
        assert f"read back with: path-detail vectorize {out}\n" in printed
        px, spec = _read(out)
        assert (spec.width, spec.height, spec.nchannels) == (80, 64, 1)
        assert spec.getattribute("pathdetail:mid_level") == "0.5" and spec.getattribute("pathdetail:scale") == "0.05"
        if suffix == ".png":
            assert spec.format == oiio.UINT16
            h = (px[..., 0].astype(np.float64) / 65535 - 0.5) * 0.05
            np.testing.assert_allclose(h, ref.height, atol=0.05 / 65535)
        else:
            assert spec.format == oiio.FLOAT
            np.testing.assert_allclose((px[..., 0] - 0.5) * 0.05, ref.height, atol=1e-8)
        npx, nspec = _read(nrm)
        want = bk.normal_map(ref.height)
        if suffix == ".png":
            assert nspec.format == oiio.UINT16
            np.testing.assert_allclose(npx.astype(np.float64) / 65535 * 2 - 1, want, atol=2 / 65535)
        else:
            np.testing.assert_allclose(npx, want, atol=1e-6)
        mpx, mspec = _read(mat)
        assert mspec.format == oiio.UINT8 and np.array_equal(mpx[..., 0], ref.material)
        assert report["materials"] == {"0": "(base)", "1": "red", "2": "blue"}
        assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []  # no temporaries
        for png in (f for f in (out, nrm, mat) if f.suffix == ".png"):  # data maps: no colour-space chunks
            assert not any(tag in png.read_bytes() for tag in (b"sRGB", b"gAMA", b"iCCP")), png.name


def test_a_scale_that_fits_the_png_and_the_flags_that_read_it(tmp_path, capsys):
    deep = scene_doc([line_path((0.2, 0.5), (0.8, 0.5), profile="deep")],
                     profiles={"deep": {"points": [[-0.05, 0.0], [0.0, -0.04], [0.05, 0.0]]}})
    src = tmp_path / "deep.paths.json"
    src.write_text(json.dumps(deep))
    assert bk.fitting_scale(-0.04, 0.0, 0.5, 0.05) == pytest.approx(0.08)
    assert run(["bake", str(src), "--size", "64", "--report", str(tmp_path / "r.json")]) == 0
    printed = capsys.readouterr().out
    out = tmp_path / "deep.height.png"
    assert f"read back with: path-detail vectorize {out} --scale 0.08" in printed
    res = pipeline.vectorize_file(out, pipeline.Options(scale=0.08))
    depth = min(h for _, h in res.doc["profiles"][res.doc["paths"][0]["profile"]]["points"])
    assert abs(depth * res.doc["paths"][0]["depth"] + 0.04) < 0.04 * 0.065
    # a scale given that would clip the PNG is refused (the EXR keeps any value)
    assert run(["bake", str(src), "--size", "64", "--scale", "0.05", "-o", str(tmp_path / "x.png")]) == 2
    assert "use --scale 0.08 or more" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()
    assert run(["bake", str(src), "--size", "64", "--scale", "0.05", "-o", str(tmp_path / "x.exr")]) == 0


# the vectorizer's documented accuracy on clean maps (README "Vectorizer", held by
# tests/vectorize/test_roundtrip.py): Chamfer <= 0.10 px, Hausdorff <= 1.35 px, widths and depths <= 6.4 %
CLEAN_CHAMFER_PX, CLEAN_HAUSDORFF_PX, CLEAN_SIZE_ERROR = 0.10, 1.35, 0.064


@pytest.mark.parametrize("name", ["straight", "arcs", "bricks"])
def test_bake_then_vectorize_gives_the_paths_back(tmp_path, capsys, name):
    case = synth.CASES[name]()
    src = tmp_path / f"{name}.paths.json"
    src.write_text(json.dumps(case.doc))
    out = tmp_path / f"{name}.png"
    assert run(["bake", str(src), "--size", f"{case.width}x{case.height}", "--supersample", "3",
                "-o", str(out)]) == 0
    assert capsys.readouterr().out.rstrip().endswith(f"read back with: path-detail vectorize {out}")
    res = pipeline.vectorize_file(out, pipeline.Options())  # vectorize's defaults
    m = compare.evaluate(case, res)
    assert m["chamfer_px"] <= CLEAN_CHAMFER_PX, m
    assert m["hausdorff_px"] <= CLEAN_HAUSDORFF_PX, m
    assert m["width_error_max"] <= CLEAN_SIZE_ERROR and m["depth_error_max"] <= CLEAN_SIZE_ERROR, m
    assert (m["paths"], m["lines"], m["quadratics"]) == (m["paths_truth"], m["lines_truth"], m["quadratics_truth"])
    assert m["junctions_matched"] == m["junctions_truth"] == m["junctions_found"]  # the bricks' T junctions
    assert m["ends_matched"] == m["ends_truth"] == m["ends_found"]


def test_the_vectorize_flags_bake_prints():
    from path_detail.cli.bake_cmd import vectorize_flags

    assert vectorize_flags(0.5, 0.05, 8.0) == ""  # vectorize's defaults read it
    assert vectorize_flags(0.4, 0.08, 8.0) == " --mid-level 0.4 --scale 0.08"
    # the bricks' 0.024-wide joints at 1024²: 24.6 px, more than half of vectorize's 41 px base window
    assert vectorize_flags(0.5, 0.05, 24.576) == " --base-window 51"


def test_default_supersample_and_empty_scenes():
    from path_detail.cli.bake_cmd import default_supersample

    assert [default_supersample(s, s) for s in (256, 1024, 2048, 4096, 8192, 16384)] == [4, 4, 4, 2, 1, 1]
    empty = bk.bake(parse_scene(scene_doc([])).scene, 40, 30, supersample=2)
    assert empty.height.shape == (30, 40) and not empty.height.any() and not empty.material.any()
    assert empty.tiles_empty == empty.tiles == 1


_LIMITED = ("import resource, runpy, sys; n = int(sys.argv[1]); resource.setrlimit(resource.RLIMIT_FSIZE, (n, n)); "
            "sys.argv = ['path-detail', *sys.argv[2:]]; runpy.run_module('path_detail.cli.main', run_name='__main__')")


def test_a_map_whose_write_fails_half_way_leaves_every_output_as_it_was(tmp_path):
    """The operating system refuses the normal map part-way (RLIMIT_FSIZE between the sizes of the height
    and material maps and the normal map's): the height and material maps, already written to their
    temporary names, are not renamed into place either, and the error names the normal map."""
    import os
    import subprocess
    import sys

    src = tmp_path / "scene.paths.json"
    src.write_text(json.dumps(_doc()))
    args = ["bake", str(src), "--size", "48", "--supersample", "1"]
    first = tmp_path / "first"
    assert run([*args, "-o", str(first / "h.png"), "--normal", str(first / "n.png"),
                "--material", str(first / "m.png")]) == 0
    sizes = {p.name: p.stat().st_size for p in first.iterdir()}
    assert sizes["n.png"] > max(sizes["h.png"], sizes["m.png"]) + 64
    out = tmp_path / "out"
    out.mkdir()
    for name in ("h.png", "n.png", "m.png"):
        (out / name).write_bytes(b"the previous result")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    limit = max(sizes["h.png"], sizes["m.png"]) + 32
    res = subprocess.run([sys.executable, "-c", _LIMITED, str(limit), *args, "-o", str(out / "h.png"),
                          "--normal", str(out / "n.png"), "--material", str(out / "m.png")],
                         capture_output=True, text=True, cwd=tmp_path, timeout=120, env=dict(os.environ))
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    assert res.stderr.splitlines()[-1].startswith(f"error: {out / 'n.png'}: "), res.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
