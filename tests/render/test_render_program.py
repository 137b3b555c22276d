from __future__ import annotations

import re

import pytest

from path_detail.render.program import SHADER_DIR, ShaderError, assemble, build_program

VERT = """#version 430 core
in vec2 in_pos;
void main() { gl_Position = vec4(in_pos, 0.0, 1.0); }
"""


def _write(tmp_path, files):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return tmp_path


def test_defines_after_version_then_line(tmp_path):
    _write(tmp_path, {
        "main.glsl": '#version 430 core\n#include "a.glsl"\n#ifndef FOO\n#define FOO 3\n#endif\nint x = FOO;\n',
        "a.glsl": "#ifndef BAR_FOO\n#define BAR_FOO 0\n#endif\nint a = BAR_FOO;\n",
    })
    src = assemble("main.glsl", {"FOO": 7, "BAR_FOO": True}, directory=tmp_path)
    lines = src.text.splitlines()
    assert lines[0] == "#version 430 core"
    assert lines[1:3] == ["#define FOO 7", "#define BAR_FOO 1"]
    assert lines[3] == "#line 2 0"
    assert "#line 1 1" in lines  # the include starts at its own line 1, source 1
    assert "#line 3 0" in lines  # back in main.glsl after the include line
    assert "int a = BAR_FOO;" in lines and "int x = FOO;" in lines  # never text-replaced
    assert src.sources == ("main.glsl", "a.glsl")
    assert {"FOO", "BAR_FOO"} <= src.declared


def test_undeclared_define_refused(tmp_path):
    _write(tmp_path, {"m.glsl": "#version 430 core\n#ifndef FOO\n#define FOO 0\n#endif\n"})
    with pytest.raises(ShaderError, match="FO not declared"):
        assemble("m.glsl", {"FO": 1}, directory=tmp_path)


def test_include_once_cycle_and_depth(tmp_path):
    _write(tmp_path, {
        "m.glsl": '#version 430 core\n#include "a.glsl"\n#include "a.glsl"\n',
        "a.glsl": "int a;\n",
        "c1.glsl": '#version 430 core\n#include "c2.glsl"\n',
        "c2.glsl": '#include "c3.glsl"\n',
        "c3.glsl": '#include "c2.glsl"\n',
    })
    assert assemble("m.glsl", directory=tmp_path).text.count("int a;") == 1
    with pytest.raises(ShaderError, match="cycle"):
        assemble("c1.glsl", directory=tmp_path)
    chain = {"d0.glsl": '#version 430 core\n#include "d1.glsl"\n'}
    for k in range(1, 12):
        chain[f"d{k}.glsl"] = f'#include "d{k + 1}.glsl"\n'
    chain["d12.glsl"] = "int z;\n"
    _write(tmp_path, chain)
    with pytest.raises(ShaderError, match="deeper"):
        assemble("d0.glsl", directory=tmp_path)
    with pytest.raises(ShaderError, match="cannot read"):
        _write(tmp_path, {"x.glsl": '#version 430 core\n#include "missing.glsl"\n'})
        assemble("x.glsl", directory=tmp_path)


def test_driver_error_points_at_the_original_line(ctx, tmp_path):
    _write(tmp_path, {
        "bad.frag": '#version 430 core\n#include "inc.glsl"\nout vec4 o;\nvoid main() {\n'
                    "    o = vec4(undefined_thing);\n}\n",
        "inc.glsl": "float helper() { return 1.0; }\n// two\n// three\n",
        "ok.vert": VERT,
    })
    with pytest.raises(ShaderError) as info:
        build_program(ctx, "ok.vert", "bad.frag", {}, directory=tmp_path)
    message = str(info.value)
    assert re.search(r"\b5\(", message), message  # line 5 of bad.frag, despite the include and defines
    assert "bad.frag" in message and "inc.glsl" in message


def test_every_declared_define_of_the_renderer():
    src = assemble("surface.glsl", {}, extra={"FRAGMENT_SHADER": 1})
    expected = {"HAS_DETAIL", "HAS_QUADRATIC", "HAS_CSG", "HAS_PROTRUSION", "HAS_PERTURBATION",
                "VARIANT_AA", "VARIANT_SHADOWS", "VARIANT_CURVED", "CONFIG_MAX_HITS", "CONFIG_MAX_LIST"}
    assert expected <= src.declared
    assert (SHADER_DIR / "config.glsl").is_file()
