"""One error hierarchy (encode/errors.py): every stage's error name is the shared class, input errors carry
their location, and the command line catches them by type, not by name."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import pytest
import typer

from path_detail.cli.common import UsageError, handles_errors
from path_detail.encode import errors
from path_detail.encode.paths import load_scene, parse_scene

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def test_every_stage_name_is_the_shared_class():
    from path_detail.cli import material_detail
    from path_detail.encode import encoder, exr, meshfile, paths, svg, worldpaths
    from path_detail.render import camera, compare, context, mesh, program, turntable
    from path_detail.render.baselines import geometry as geometry_baseline
    from path_detail.render.bench import suite as bench_suite
    from path_detail.vectorize import heightfield, materials, pipeline

    for module in (paths, svg, worldpaths, meshfile, encoder, camera, compare, turntable, mesh, bench_suite,
                   heightfield, materials, pipeline, material_detail):
        assert module.InputError is errors.InputError, module.__name__
    assert exr.InputError is exr.EncodedReadError is errors.EncodedReadError
    assert issubclass(errors.EncodedReadError, errors.InputError)
    assert context.ContextError is errors.ContextError
    assert program.ShaderError is errors.ShaderError
    assert geometry_baseline.GeometryUnavailable is errors.GeometryUnavailable
    assert UsageError is errors.UsageError and issubclass(UsageError, errors.InputError)
    for cls in (errors.InputError, errors.ContextError, errors.ShaderError, errors.GeometryUnavailable):
        assert issubclass(cls, errors.PathDetailError)
    # what callers caught before still catches them
    assert issubclass(errors.InputError, ValueError) and issubclass(errors.ContextError, ValueError)
    assert issubclass(errors.ShaderError, RuntimeError) and issubclass(errors.GeometryUnavailable, RuntimeError)


def test_input_errors_carry_their_location(tmp_path):
    bad = tmp_path / "bad.paths.json"
    bad.write_text("{not json")
    with pytest.raises(errors.InputError) as info:
        load_scene(bad)
    assert info.value.location == str(bad)
    assert str(info.value).startswith(f"{bad}: malformed JSON at line 1")

    doc = json.loads((SAMPLES / "square.paths.json").read_text())
    doc["paths"][1]["profile"] = "nope"
    with pytest.raises(errors.InputError) as info:
        parse_scene(doc, source="s.json")
    assert info.value.location is not None and info.value.location.startswith("s.json: paths[1].profile")
    assert str(info.value).startswith(info.value.location + ": ")
    doc["paths"][1]["profile"], doc["paths"][0]["start"] = "v", [0.25, "x"]  # a schema error: its JSON path
    with pytest.raises(errors.InputError) as info:
        parse_scene(doc, source="s.json")
    assert info.value.location == "s.json: paths[0].start[1]", info.value


def test_location_survives_pickling():
    exc = errors.InputError.at("a.json", "paths[0].width: too wide")
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is errors.InputError and str(back) == str(exc) and back.location == "a.json"
    read = pickle.loads(pickle.dumps(errors.EncodedReadError.at("x.exr", "not a path-detail texture file")))
    assert type(read) is errors.EncodedReadError and read.location == "x.exr"


def _run(exc: BaseException) -> None:
    @handles_errors
    def command() -> None:
        raise exc

    command()


@pytest.mark.parametrize("exc", [errors.InputError("x.json: bad"), errors.EncodedReadError("y.exr: bad"),
                                 errors.ContextError("no EGL"), UsageError("--size: bad")])
def test_cli_turns_user_errors_into_exit_2(exc, capsys):
    with pytest.raises(typer.Exit) as info:
        _run(exc)
    assert info.value.exit_code == 2
    assert str(exc) in capsys.readouterr().err


def test_cli_catches_by_type_not_by_name():
    class InputError(ValueError):  # a stranger's class that happens to share the name
        pass

    with pytest.raises(InputError):
        _run(InputError("not ours"))
    with pytest.raises(errors.ShaderError):  # a program error stays a traceback
        _run(errors.ShaderError("compile failed"))


def test_report_of_a_bad_document_names_it(tmp_path):
    # the whole route: a file on disk, the loader, the error's location is the file that was named
    f = tmp_path / "list.paths.json"
    f.write_text(json.dumps([1, 2]))
    with pytest.raises(errors.InputError) as info:
        load_scene(f)
    assert info.value.location == str(f)
