"""The shader reads the texture layout the encoder writes: its constants are generated from encode/tolerances.py
(the table encode/pack.py packs with), and no GLSL file types them again."""

from __future__ import annotations

import re

from path_detail.encode import pack, priorities, tolerances
from path_detail.render.program import GENERATED, SHADER_DIR, assemble, generated_constants

_CONST = re.compile(r"^\s*const\s+(?:int|float)\s+([A-Z_][A-Z0-9_]*)\s*=\s*(-?[0-9.eE+-]+)\s*;", re.M)


def _fragment() -> str:
    return assemble("surface.glsl", extra={"FRAGMENT_SHADER": 1}).text


def _glsl_const(name: str) -> float:
    values = {n: (int(v) if v.lstrip("-").isdigit() else float(v)) for n, v in _CONST.findall(_fragment())}
    assert name in values, name
    return values[name]


def test_reference_packing_matches_the_encoder():
    assert _glsl_const("REF_LIMIT") == pack.REF_LIMIT


def test_far_blend_start_is_the_renderers():
    assert _glsl_const("FAR_BLEND_START") == tolerances.FAR_BLEND_START


def test_cell_flags_match_the_encoder():
    assert _glsl_const("CELL_ISOLATED") == pack.FLAG_ISOLATED
    assert _glsl_const("CELL_MULTI") == pack.FLAG_MULTI
    assert _glsl_const("CELL_SPECIAL") == pack.FLAG_SPECIAL


def test_layout_version():
    assert pack.LAYOUT_VERSION == 2  # profile records with their x extent


def test_every_shader_constant_is_the_tables_and_declared_once():
    text = _fragment()
    found = _CONST.findall(text)
    names = [n for n, _ in found]
    for name in tolerances.SHADER_CONSTANTS:
        assert names.count(name) == 1, name
        assert dict(found)[name] == str(getattr(tolerances, name)), name
    # the element and relation bit layout the shader decodes is the one the encoder packs
    assert priorities.pack_relation(tolerances.SIDE_BOTH, tolerances.REL_CAP, 1) == (
        tolerances.SIDE_BOTH | tolerances.REL_CAP << tolerances.REL_KIND_SHIFT | 1 << tolerances.REL_END_SHIFT)
    assert priorities.pack_relation(3, 3, 1) <= tolerances.REL_MASK
    assert tolerances.EL_Q2_SHIFT - tolerances.EL_Q1_SHIFT == tolerances.REL_MASK.bit_length()
    assert tolerances.EL_PERT_SHIFT - tolerances.EL_Q2_SHIFT == tolerances.REL_MASK.bit_length()
    assert tolerances.PERTURBATION_LIMIT == pack.PERTURBATION_LIMIT == (1 << (24 - tolerances.EL_PERT_SHIFT)) - 1


def test_no_glsl_file_types_a_generated_constant():
    generated = set(tolerances.SHADER_CONSTANTS)
    for path in SHADER_DIR.glob("*.glsl"):
        typed = {n for n, _ in _CONST.findall(path.read_text())}
        assert not typed & generated, (path.name, sorted(typed & generated))
    for name in GENERATED:  # a file of that name would be silently shadowed
        assert not (SHADER_DIR / name).exists(), name


def test_generated_text_follows_the_table(monkeypatch):
    monkeypatch.setattr(tolerances, "REF_LIMIT", 1234)
    assert "const int REF_LIMIT = 1234;" in generated_constants()
    assert "const int REF_LIMIT = 1234;" in _fragment()


def test_a_file_of_an_earlier_layout_is_refused_in_one_line(tmp_path):
    """Version 1 files lack the profile records' extent texel: read as version 2 they would draw wrong
    geometry, so the reader refuses them, naming the file and what to do."""
    import dataclasses

    import pytest

    from path_detail.encode.encoder import encode_scene
    from path_detail.encode.errors import EncodedReadError
    from path_detail.encode.exr import read_encoded, write_encoded
    from path_detail.encode.paths import parse_scene

    from helpers import line_path, scene_doc

    enc = encode_scene(parse_scene(scene_doc([line_path((0.1, 0.5), (0.9, 0.5))])).scene).encoded
    assert read_encoded(_write(tmp_path / "now.exr", enc, write_encoded)).meta["version"] == 2
    old = dataclasses.replace(enc, meta={**enc.meta, "version": 1})
    with pytest.raises(EncodedReadError, match=r"old\.exr: texture layout version 1 is not supported .*encode"):
        read_encoded(_write(tmp_path / "old.exr", old, write_encoded))


def _write(path, enc, write):
    write(path, enc)
    return path
