"""The shader reads the texture layout the encoder writes: its constants are generated from encode/tolerances.py
(the table encode/pack.py packs with), and no GLSL file types them again."""

from __future__ import annotations

import re

from path_detail.encode import pack, priorities, tolerances
from path_detail.render.program import GENERATED, SHADER_DIR, assemble, generated_constants

_CONST = re.compile(r"^\s*const\s+int\s+([A-Z_][A-Z0-9_]*)\s*=\s*(-?\d+)\s*;", re.M)


def _fragment() -> str:
    return assemble("surface.glsl", extra={"FRAGMENT_SHADER": 1}).text


def _glsl_const(name: str) -> int:
    values = {n: int(v) for n, v in _CONST.findall(_fragment())}
    assert name in values, name
    return values[name]


def test_reference_packing_matches_the_encoder():
    assert _glsl_const("REF_LIMIT") == pack.REF_LIMIT


def test_cell_flags_match_the_encoder():
    assert _glsl_const("CELL_ISOLATED") == pack.FLAG_ISOLATED
    assert _glsl_const("CELL_MULTI") == pack.FLAG_MULTI
    assert _glsl_const("CELL_SPECIAL") == pack.FLAG_SPECIAL


def test_layout_version():
    assert pack.LAYOUT_VERSION == 1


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
