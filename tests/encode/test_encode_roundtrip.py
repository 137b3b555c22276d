"""encode → EXR → decode gives back the elements, priorities, profiles and materials."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest

from path_detail.encode.decode import decode
from path_detail.encode.encoder import encode_file, encode_scene
from path_detail.encode.exr import EncodedReadError, read_encoded, write_encoded
from path_detail.encode.paths import SCHEMA_FILE, json_schema, parse_scene

from helpers import SAMPLES, line_path, scene_doc

SAMPLE_FILES = sorted(SAMPLES.glob("*.paths.json"))


@pytest.mark.parametrize("path", SAMPLE_FILES, ids=lambda p: p.name)
def test_roundtrip_samples(tmp_path, path):
    res = encode_file(path)
    out = tmp_path / "x.exr"
    write_encoded(out, res.encoded)
    enc = read_encoded(out)
    assert np.array_equal(enc.grid, res.encoded.grid)
    assert np.array_equal(enc.data, res.encoded.data)
    assert enc.meta["grid"] == res.encoded.meta["grid"]
    for k in ("has_quadratic", "has_special", "has_protrusion", "max_list", "max_hits", "elements"):
        assert int(enc.meta[k]) == int(res.encoded.meta[k])
    dec = decode(enc)
    els = res.elements
    assert dec.element_count == els.n
    seen = dec.elements()
    listed = {e for c in dec.cells.values() for e in (x.id for x in c.elements)}
    assert listed == set(range(els.n)), "every element is listed somewhere"
    for eid, d in seen.items():
        assert d.quad == bool(els.quad[eid]) and d.cap == bool(els.cap[eid])
        want = els.p[eid][[0, 1, 2]] if d.quad else els.p[eid][[0, 2]]
        np.testing.assert_allclose(np.array(d.points), want, atol=1e-6)
        np.testing.assert_allclose(np.array(d.profile), els.profiles[els.profile[eid]], atol=1e-7)
        assert d.material == els.material[eid]
        assert d.s0 == pytest.approx(els.s0[eid], abs=1e-6)
        assert d.s1 == pytest.approx(els.s1[eid], abs=1e-5)
        assert (d.perturbation is None) == (els.perturbation[eid] < 0)
    # counts and offsets are consistent: every list lies inside the data texture's list region
    flat_end = int(enc.data.reshape(-1, 4)[0, 1])
    for c in dec.cells.values():
        assert c.count == len(c.elements) >= 1
        size = sum(3 if e.quad else 2 for e in c.elements)
        assert 2 <= c.offset and c.offset + size <= flat_end
        assert c.max_height == pytest.approx(max(els.max_h[e.id] for e in c.elements), abs=1e-7)
    doc = json.loads(path.read_text())
    scene = parse_scene(doc).scene
    mats = [scene.base_material, *scene.materials.values()]
    assert len(dec.materials) == len(mats)
    for got, want in zip(dec.materials, mats, strict=True):
        np.testing.assert_allclose(got["diffuse"], want.diffuse, atol=1e-6)
        assert got["shininess"] == pytest.approx(want.shininess)


def test_empty_scene_encodes(tmp_path):
    res = encode_scene(parse_scene(scene_doc([])).scene)
    assert res.encoded.meta["elements"] == 0
    assert not res.encoded.grid[..., 1].any()
    write_encoded(tmp_path / "e.exr", res.encoded)
    dec = decode(read_encoded(tmp_path / "e.exr"))
    assert dec.cells == {} and dec.element_count == 0


def test_grid_override_and_auto():
    scene = parse_scene(scene_doc([line_path((0.1, 0.5), (0.9, 0.5))])).scene
    assert encode_scene(scene, grid="16x8").encoded.grid.shape[:2] == (8, 16)
    assert encode_scene(scene, grid=32).encoded.grid.shape[:2] == (32, 32)
    # automatic: a cell is about the feature width (0.04 here)
    assert encode_scene(scene).encoded.grid.shape[:2] == (25, 25)


def test_profiles_and_materials_deduplicated():
    paths = [line_path((0.1, 0.1 + 0.1 * k), (0.9, 0.1 + 0.1 * k), material="m") for k in range(6)]
    paths.append(line_path((0.1, 0.8), (0.9, 0.8), width=2.0, material="m"))
    mats = {"m": {"diffuse": [0.5, 0.5, 0.5]}, "unused": {"diffuse": [0.1, 0.1, 0.1]}}
    res = encode_scene(parse_scene(scene_doc(paths, materials=mats)).scene)
    # one profile per distinct (profile, width, depth) plus the caps' end profiles
    real = res.elements.profile[~res.elements.cap]
    assert len(set(real.tolist())) == 2


def test_not_a_texture_file(tmp_path):
    p = tmp_path / "x.exr"
    p.write_text("hello")
    with pytest.raises(EncodedReadError):
        read_encoded(p)


def test_schema_file_is_current():
    assert json.loads(SCHEMA_FILE.read_text()) == json_schema(), "run: python -m path_detail.encode.paths"


def test_samples_validate_against_schema():
    schema = json.loads(SCHEMA_FILE.read_text())
    for path in SAMPLE_FILES:
        jsonschema.validate(json.loads(path.read_text()), schema)
