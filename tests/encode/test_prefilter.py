"""The far-view pyramid (encode/prefilter.py): its levels against the same quantities sampled directly at
that level (no box reduction), against closed forms on a single groove, and through the EXR round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from path_detail.encode import prefilter
from path_detail.encode.encoder import encode_file, encode_scene
from path_detail.encode.exr import read_encoded, write_encoded
from path_detail.encode.paths import parse_scene

from helpers import SAMPLES, line_path, scene_doc

#: sampling error of one texel's mean (stratified samples, 4 per cell in the pyramid and 6 in the brute
#: force: a wall a fifth of a cell wide is under a sample either way; shadows from a quarter of the
#: pyramid's samples: a mean of some 64 yes/no per texel), and of the whole tile's mean
TOL = {"share": 0.03, "normal": 0.03, "moment": 0.04, "shadow": 0.08}
TOL_TILE = 0.006


def _encode(doc, grid):
    scene = parse_scene(doc).scene
    res = encode_scene(scene, grid=grid, far=True)
    return scene, res


def _check(level, brute):
    np.testing.assert_allclose(level[..., 0:2], brute[..., 0:2], atol=TOL["share"])
    np.testing.assert_allclose(level[..., 2], brute[..., 2], atol=TOL["shadow"])
    np.testing.assert_allclose(level[..., 3:6], brute[..., 3:6], atol=TOL["normal"])
    np.testing.assert_allclose(level[..., 6:8], brute[..., 6:8], atol=TOL["moment"])
    np.testing.assert_allclose(level.mean(axis=(0, 1)), brute.mean(axis=(0, 1)), atol=TOL_TILE)


@pytest.mark.parametrize("name,level", [("bricks", 2), ("letters", 1), ("crossing", 3)])
def test_pyramid_levels_equal_the_brute_force_ones(name, level):
    doc = parse_scene(json_doc(name)).scene
    res = encode_scene(doc, far=True)
    chain = prefilter.levels(res.encoded.far)
    assert [c.shape[:2][::-1] for c in chain] == prefilter.level_sizes(*res.encoded.far.shape[1::-1])
    brute = prefilter.brute_force_level(doc, res.elements, res.encoded.meta, res.encoded.far.shape[:2], level)
    assert brute.shape == chain[level].shape
    assert brute[..., 0:2].max() > 0.05  # features are there
    _check(chain[level], brute)


def json_doc(name):
    import json

    return json.loads((SAMPLES / f"{name}.paths.json").read_text())


def test_a_single_v_groove_has_its_closed_form_statistics():
    # one V groove along u across the tile: half-width a, depth d; walls of slope d / a
    a, d = 0.02, 0.015
    doc = scene_doc([line_path((-0.5, 0.5), (1.5, 0.5), caps="none")])
    _, res = _encode(doc, 16)
    top = prefilter.levels(res.encoded.far)[-1][0, 0]
    share = 2 * a
    nz = 1 / math.hypot(1, d / a)
    assert top[0] + top[1] == pytest.approx(share, abs=0.003)
    assert top[3] == pytest.approx(share * nz, abs=0.003)  # n.h
    assert top[4] == pytest.approx(0.0, abs=1e-3) and top[5] == pytest.approx(0.0, abs=1e-3)  # walls cancel
    assert top[6] == pytest.approx(0.0, abs=1e-3)
    assert top[7] == pytest.approx(share * (1 - nz**2) / nz, abs=0.004)  # n_v^2 / n_h
    # shadows at 45°: a wall steeper than the light (d / a = 0.75 < 1: not) casts none here
    assert top[2] == pytest.approx(0.0, abs=1e-3)


def test_a_box_groove_shadows_its_floor_as_the_light_crosses_it():
    # box groove of width w, depth d < w: under a 45° light at azimuth phi the floor's shadow is
    # d·|sin phi| wide (the component across the groove); mean over the 4 diagonals: d / sqrt 2
    w, d = 0.06, 0.02
    profiles = {"box": {"points": [[-w / 2, 0.0], [-w / 2, -d], [w / 2, -d], [w / 2, 0.0]]}}
    doc = scene_doc([line_path((-0.5, 0.5), (1.5, 0.5), caps="none", profile="box")], profiles=profiles)
    _, res = _encode(doc, 16)
    top = prefilter.levels(res.encoded.far)[-1][0, 0]
    assert top[0] + top[1] == pytest.approx(w, abs=0.004)
    assert top[2] == pytest.approx(d / math.sqrt(2), abs=0.003)
    assert top[3] == pytest.approx(w, abs=0.004)  # the floor, flat; the walls have no area from above


def test_the_far_part_round_trips_through_the_exr(tmp_path):
    scene = parse_scene(json_doc("letters")).scene
    res = encode_scene(scene, far=True)
    path = tmp_path / "letters.exr"
    write_encoded(path, res.encoded)
    back = read_encoded(path)
    assert back.far is not None and back.far.shape == res.encoded.far.shape
    np.testing.assert_allclose(back.far, res.encoded.far, atol=2e-3, rtol=2e-3)  # half floats
    assert back.meta["far_materials"] == res.encoded.meta["far_materials"]
    # without the pyramid the file is the two-part one, read as before
    res.encoded.far = None
    write_encoded(path, res.encoded)
    assert read_encoded(path).far is None


def test_the_palette_takes_the_two_largest_feature_materials():
    kd = np.array([[0.5, 0.5, 0.5], [0.9, 0.1, 0.1], [0.1, 0.9, 0.1], [0.85, 0.15, 0.1]])
    pal, slot = prefilter.palette(kd, np.array([0.0, 3.0, 2.0, 1.0]))
    assert pal == [1, 2]
    assert slot.tolist()[1:] == [0, 1, 0]  # material 3 counts as the red one, nearer in colour


def test_reduction_is_the_area_weighted_mean():
    rng = np.random.default_rng(3)
    lv = rng.random((7, 5, 8)).astype(np.float32)
    nxt = prefilter.reduce_level(lv)
    assert nxt.shape == (3, 2, 8)
    # the whole tile's mean is kept at every level
    for level in prefilter.levels(lv):
        np.testing.assert_allclose(level.mean(axis=(0, 1)), lv.mean(axis=(0, 1)), rtol=1e-5)


def test_the_pyramid_is_built_only_on_request():
    # encodes that no far view reads (the suite's, point sampling's) do not pay for it
    plain = encode_file(SAMPLES / "crossing.paths.json")
    assert plain.encoded.far is None and plain.report()["far_bytes"] == 0
    far = encode_file(SAMPLES / "crossing.paths.json", far=True)
    assert far.encoded.far is not None and far.encoded.far.shape[:2] == prefilter.base_size(
        *plain.encoded.grid.shape[1::-1])[::-1]
    np.testing.assert_array_equal(far.encoded.grid, plain.encoded.grid)
    # every level on the GPU, within a third of the grid and data textures
    assert 0 < far.report()["far_bytes"] <= (plain.encoded.grid.nbytes + plain.encoded.data.nbytes) / 3


def test_the_gpu_storage_keeps_the_means_and_a_third_of_the_grid():
    # 8-bit channels by an affine map: a value in range comes back within half a step; the mip chain of
    # level 0 at about sqrt 2 cells a texel takes at most a third of the grid texture's 16 bytes a cell
    scene = parse_scene(json_doc("bricks")).scene
    far = encode_scene(scene, far=True).encoded.far
    for level in prefilter.levels(far):
        inside = np.clip(level, prefilter.GPU_OFFSET, prefilter.GPU_OFFSET + prefilter.GPU_SCALE)
        back = prefilter.from_gpu(prefilter.to_gpu(level))
        assert np.all(np.abs(back - inside) <= prefilter.GPU_SCALE / 510 + 1e-6)
    assert far[..., 6:8].max() <= prefilter.M2_MAX  # the bricks' steep walls fit the moments' range
    for n in (2, 3, 7, 16, 42, 64, 255, 1024):  # (a 1x1 grid still gets its one 8-byte texel)
        w, h = prefilter.base_size(n, n)
        assert w == h >= 1 and (w % 4 == 0 or w < 8)
        assert prefilter.gpu_nbytes(w, h) <= 16 * n * n / 3
