"""The shader reads the texture layout the encoder writes: its constants follow encode/pack.py."""

from __future__ import annotations

import re

from path_detail.encode import pack
from path_detail.render.program import SHADER_DIR


def _glsl_const(name: str) -> int:
    text = (SHADER_DIR / "detail_data.glsl").read_text()
    match = re.search(rf"const int {name} = (\d+);", text)
    assert match, name
    return int(match.group(1))


def test_reference_packing_matches_the_encoder():
    assert _glsl_const("REF_LIMIT") == pack.REF_LIMIT


def test_cell_flags_match_the_encoder():
    assert _glsl_const("CELL_ISOLATED") == pack.FLAG_ISOLATED
    assert _glsl_const("CELL_MULTI") == pack.FLAG_MULTI
    assert _glsl_const("CELL_SPECIAL") == pack.FLAG_SPECIAL


def test_layout_version():
    assert pack.LAYOUT_VERSION == 1
