"""Every command's usage and input errors, through the real ``path-detail`` command line in a subprocess.

Each case must exit with code 2, print exactly one line on stderr (``error: …``) and no traceback, and
leave its folder as it was: every file and folder under the case's directory (inputs, an output folder
holding a file from before, the working directory) and the bundled samples are listed with their sizes
and modification times before and after the run. Every case fails on bad input before any heavy work.

The cases run in processes forked from one server (this file run as a script) that has imported the
commands once: each is a separate process running :func:`path_detail.cli.main.main` with its own argv,
working directory, environment, stdout and stderr, as the ``path-detail`` entry point does, without a
second of interpreter and import start-up per case. :func:`test_forked_and_executed_runs_agree` holds a
few cases, one per command, to the same output from ``python -m path_detail.cli.main``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import SAMPLES

PLANE = str(SAMPLES / "plane.obj")
BRICKS = str(SAMPLES / "bricks.paths.json")
FAST_RENDER = ("--size", "16x16", "--frames", "1", "--warmup", "0")

# (case id, argv after ``path-detail``); {in} is a folder of inputs, {out} an output folder that already
# holds keep.txt, {file} a regular file (a folder under it cannot be made)
CASES = [
    # the program itself
    ("root-unknown-command", ["nope"]),
    ("root-unknown-option", ["--bogus"]),
    # vectorize
    ("vectorize-no-argument", ["vectorize"]),
    ("vectorize-missing-file", ["vectorize", "{in}/missing.png", "-o", "{out}/v.paths.json"]),
    ("vectorize-garbage-image", ["vectorize", "{in}/garbage.png", "-o", "{out}/v.paths.json"]),
    ("vectorize-empty-image", ["vectorize", "{in}/empty.png", "-o", "{out}/v.paths.json"]),
    ("vectorize-folder-as-image", ["vectorize", "{in}", "-o", "{out}/v.paths.json"]),
    ("vectorize-bad-alpha", ["vectorize", "{in}/flat.png", "--alpha", "banana", "-o", "{out}/v.paths.json"]),
    ("vectorize-bad-features", ["vectorize", "{in}/flat.png", "--features", "dents", "-o", "{out}/v.paths.json"]),
    ("vectorize-tolerance-zero", ["vectorize", "{in}/flat.png", "--tolerance", "0", "-o", "{out}/v.paths.json"]),
    ("vectorize-tolerance-text", ["vectorize", "{in}/flat.png", "--tolerance", "fine", "-o", "{out}/v.paths.json"]),
    ("vectorize-scale-zero", ["vectorize", "{in}/flat.png", "--scale", "0", "-o", "{out}/v.paths.json"]),
    ("vectorize-profile-points-1", ["vectorize", "{in}/flat.png", "--profile-points", "1",
                                    "-o", "{out}/v.paths.json"]),
    ("vectorize-base-window-0", ["vectorize", "{in}/flat.png", "--base-window", "0", "-o", "{out}/v.paths.json"]),
    ("vectorize-max-size-0", ["vectorize", "{in}/flat.png", "--max-size", "0", "-o", "{out}/v.paths.json"]),
    ("vectorize-missing-labels", ["vectorize", "{in}/flat.png", "--labels", "{in}/missing.png",
                                  "-o", "{out}/v.paths.json"]),
    ("vectorize-unknown-option", ["vectorize", "{in}/flat.png", "--bogus"]),
    ("vectorize-output-under-a-file", ["vectorize", "{in}/flat.png", "-o", "{file}/v.paths.json"]),
    ("vectorize-report-under-a-file", ["vectorize", "{in}/flat.png", "-o", "{out}/v.paths.json",
                                       "--report", "{file}/r.json"]),
    ("vectorize-report-is-a-folder", ["vectorize", "{in}/flat.png", "-o", "{out}/v.paths.json",
                                      "--report", "{out}"]),
    ("vectorize-svg-under-a-file", ["vectorize", "{in}/flat.png", "-o", "{out}/v.paths.json",
                                    "--svg", "{file}/v.svg"]),
    ("vectorize-overlay-under-a-file", ["vectorize", "{in}/flat.png", "-o", "{out}/v.paths.json",
                                        "--overlay", "{file}/v.png"]),
    # encode
    ("encode-no-argument", ["encode"]),
    ("encode-missing-file", ["encode", "{in}/missing.paths.json", "-o", "{out}/e.exr"]),
    ("encode-not-json", ["encode", "{in}/garbage.json", "-o", "{out}/e.exr"]),
    ("encode-empty-file", ["encode", "{in}/empty.json", "-o", "{out}/e.exr"]),
    ("encode-wrong-format", ["encode", "{in}/wrong.json", "-o", "{out}/e.exr"]),
    ("encode-garbage-svg", ["encode", "{in}/garbage.svg", "-o", "{out}/e.exr"]),
    ("encode-folder-as-input", ["encode", "{in}", "-o", "{out}/e.exr"]),
    ("encode-grid-text", ["encode", BRICKS, "--grid", "banana", "-o", "{out}/e.exr"]),
    ("encode-grid-zero", ["encode", BRICKS, "--grid", "0", "-o", "{out}/e.exr"]),
    ("encode-grid-half", ["encode", BRICKS, "--grid", "32x", "-o", "{out}/e.exr"]),
    ("encode-margin-text", ["encode", BRICKS, "--margin", "wide", "-o", "{out}/e.exr"]),
    ("encode-margin-negative", ["encode", BRICKS, "--margin", "-1", "-o", "{out}/e.exr"]),
    ("encode-world-paths-without-mesh", ["encode", "{in}/ring.paths.json", "-o", "{out}/e.exr"]),
    ("encode-missing-mesh", ["encode", "{in}/ring.paths.json", "--mesh", "{in}/missing.obj", "-o", "{out}/e.exr"]),
    ("encode-garbage-mesh", ["encode", "{in}/ring.paths.json", "--mesh", "{in}/garbage.obj", "-o", "{out}/e.exr"]),
    ("encode-world-paths-off-the-mesh", ["encode", "{in}/ring.paths.json", "--mesh", str(SAMPLES / "plane.obj"),
                                         "-o", "{out}/e.exr"]),
    ("encode-unknown-option", ["encode", BRICKS, "--bogus"]),
    ("encode-output-under-a-file", ["encode", BRICKS, "-o", "{file}/e.exr"]),
    ("encode-report-under-a-file", ["encode", BRICKS, "-o", "{out}/e.exr", "--report", "{file}/r.json"]),
    # render
    ("render-no-argument", ["render"]),
    ("render-missing-model", ["render", "{in}/missing.obj", "-o", "{out}/r.png"]),
    ("render-garbage-model", ["render", "{in}/garbage.obj", "-o", "{out}/r.png"]),
    ("render-empty-model", ["render", "{in}/empty.obj", "-o", "{out}/r.png"]),
    ("render-folder-as-model", ["render", "{in}", "-o", "{out}/r.png"]),
    ("render-size-text", ["render", PLANE, "--size", "banana", "-o", "{out}/r.png"]),
    ("render-size-zero", ["render", PLANE, "--size", "0x3", "-o", "{out}/r.png"]),
    ("render-size-half", ["render", PLANE, "--size", "32x", "-o", "{out}/r.png"]),
    ("render-size-huge", ["render", PLANE, "--size", "100000x100000", "-o", "{out}/r.png"]),
    ("render-view-one-number", ["render", PLANE, "--view", "10", "-o", "{out}/r.png"]),
    ("render-view-text", ["render", PLANE, "--view", "a,b", "-o", "{out}/r.png"]),
    ("render-view-elevation-100", ["render", PLANE, "--view", "0,100", "-o", "{out}/r.png"]),
    ("render-view-distance-negative", ["render", PLANE, "--view", "0,30,-1", "-o", "{out}/r.png"]),
    ("render-light-text", ["render", PLANE, "--light", "sun", "-o", "{out}/r.png"]),
    ("render-light-elevation-95", ["render", PLANE, "--light", "0,95", "-o", "{out}/r.png"]),
    ("render-fov-text", ["render", PLANE, "--fov", "wide", "-o", "{out}/r.png"]),
    ("render-fov-zero", ["render", PLANE, "--fov", "0", "-o", "{out}/r.png"]),
    ("render-fov-180", ["render", PLANE, "--fov", "180", "-o", "{out}/r.png"]),
    ("render-samples-zero", ["render", PLANE, "--samples", "0", "-o", "{out}/r.png"]),
    ("render-frames-zero", ["render", PLANE, "--frames", "0", "-o", "{out}/r.png"]),
    ("render-warmup-negative", ["render", PLANE, "--warmup", "-1", "-o", "{out}/r.png"]),
    ("render-unknown-aov", ["render", PLANE, "--aov", "albedo", "-o", "{out}/r.png"]),
    ("render-aov-without-value", ["render", PLANE, "-o", "{out}/r.png", "--aov"]),
    ("render-unknown-image-format", ["render", PLANE, "-o", "{out}/r.bmpx"]),
    ("render-missing-detail", ["render", PLANE, "--detail", "{in}/missing.exr", "-o", "{out}/r.png"]),
    ("render-garbage-detail-exr", ["render", PLANE, "--detail", "{in}/garbage.exr", "-o", "{out}/r.png"]),
    ("render-garbage-detail-json", ["render", PLANE, "--detail", "{in}/garbage.json", "-o", "{out}/r.png"]),
    ("render-wrong-detail-json", ["render", PLANE, "--detail", "{in}/wrong.json", "-o", "{out}/r.png"]),
    ("render-unknown-option", ["render", PLANE, "--bogus"]),
    ("render-output-under-a-file", ["render", PLANE, "--no-detail", *FAST_RENDER, "-o", "{file}/r.png"]),
    ("render-report-under-a-file", ["render", PLANE, "--no-detail", *FAST_RENDER, "-o", "{out}/r.png",
                                    "--report", "{file}/r.json"]),
    # render --compare
    ("compare-unknown-method", ["render", PLANE, "--compare", "nonsense", "-o", "{out}/c.png"]),
    ("compare-without-detail", ["render", PLANE, "--no-detail", "--compare", "ss4", "-o", "{out}/c.png"]),
    ("compare-relief-size-text", ["render", PLANE, "--compare", "reliefbig", "-o", "{out}/c.png"]),
    # render --turntable
    ("turntable-zero", ["render", PLANE, "--turntable", "0", "-o", "{out}/t.gif"]),
    ("turntable-negative", ["render", PLANE, "--turntable", "-3", "-o", "{out}/t.gif"]),
    ("turntable-text", ["render", PLANE, "--turntable", "many", "-o", "{out}/t.gif"]),
    ("turntable-too-many", ["render", PLANE, "--turntable", "100000", "-o", "{out}/t.gif"]),
    ("turntable-elevation-text", ["render", PLANE, "--turntable", "2", "--elevation", "high",
                                  "-o", "{out}/t.gif"]),
    ("turntable-unknown-format", ["render", PLANE, "--turntable", "2", "-o", "{out}/t.bmpx"]),
    ("turntable-compare-unknown", ["render", PLANE, "--turntable", "2", "--compare", "nonsense",
                                   "-o", "{out}/t.gif"]),
    # bench
    ("bench-missing-scene", ["bench", "{in}/missing.paths.json", "--tiny", "-o", "{out}/b"]),
    ("bench-not-json-scene", ["bench", "{in}/garbage.json", "--tiny", "-o", "{out}/b"]),
    ("bench-wrong-format-scene", ["bench", "{in}/wrong.json", "--tiny", "-o", "{out}/b"]),
    ("bench-size-text", ["bench", "--tiny", "--size", "big", "-o", "{out}/b"]),
    ("bench-size-too-small", ["bench", "--tiny", "--size", "8", "-o", "{out}/b"]),
    ("bench-resolutions-text", ["bench", "--tiny", "--resolutions", "abc", "-o", "{out}/b"]),
    ("bench-resolutions-too-small", ["bench", "--tiny", "--resolutions", "4", "-o", "{out}/b"]),
    ("bench-reference-samples-zero", ["bench", "--tiny", "--reference-samples", "0", "-o", "{out}/b"]),
    ("bench-frames-zero", ["bench", "--tiny", "--frames", "0", "-o", "{out}/b"]),
    ("bench-geometry-negative", ["bench", "--tiny", "--geometry", "-1", "-o", "{out}/b"]),
    ("bench-unknown-option", ["bench", "--tiny", "--bogus"]),
    ("bench-output-under-a-file", ["bench", "--tiny", "-o", "{file}/b"]),
    # demo
    ("demo-size-text", ["demo", "--size", "big", "-o", "{out}/d"]),
    ("demo-size-too-small", ["demo", "--size", "10", "-o", "{out}/d"]),
    ("demo-frames-zero", ["demo", "--frames", "0", "-o", "{out}/d"]),
    ("demo-frames-too-many", ["demo", "--frames", "1000", "-o", "{out}/d"]),
    ("demo-extra-argument", ["demo", "extra", "-o", "{out}/d"]),
    ("demo-unknown-option", ["demo", "--bogus"]),
    ("demo-output-is-a-file", ["demo", "-o", "{file}"]),
    ("demo-output-under-a-file", ["demo", "-o", "{file}/d"]),
    # bake
    ("bake-no-argument", ["bake"]),
    ("bake-missing-file", ["bake", "{in}/missing.paths.json", "-o", "{out}/h.png"]),
    ("bake-not-json", ["bake", "{in}/garbage.json", "-o", "{out}/h.png"]),
    ("bake-wrong-format", ["bake", "{in}/wrong.json", "-o", "{out}/h.png"]),
    ("bake-garbage-svg", ["bake", "{in}/garbage.svg", "-o", "{out}/h.png"]),
    ("bake-folder-as-input", ["bake", "{in}", "-o", "{out}/h.png"]),
    ("bake-size-text", ["bake", BRICKS, "--size", "banana", "-o", "{out}/h.png"]),
    ("bake-size-zero", ["bake", BRICKS, "--size", "0", "-o", "{out}/h.png"]),
    ("bake-size-half", ["bake", BRICKS, "--size", "32x", "-o", "{out}/h.png"]),
    ("bake-supersample-zero", ["bake", BRICKS, "--size", "16", "--supersample", "0", "-o", "{out}/h.png"]),
    ("bake-supersample-text", ["bake", BRICKS, "--size", "16", "--supersample", "many", "-o", "{out}/h.png"]),
    ("bake-output-jpg", ["bake", BRICKS, "--size", "16", "-o", "{out}/h.jpg"]),
    ("bake-normal-tif", ["bake", BRICKS, "--size", "16", "-o", "{out}/h.png", "--normal", "{out}/n.tif"]),
    ("bake-material-exr", ["bake", BRICKS, "--size", "16", "-o", "{out}/h.png", "--material", "{out}/m.exr"]),
    ("bake-scale-zero", ["bake", BRICKS, "--size", "16", "--scale", "0", "-o", "{out}/h.png"]),
    ("bake-scale-clips-the-png", ["bake", BRICKS, "--size", "16", "--scale", "0.01", "-o", "{out}/h.png"]),
    ("bake-mid-level-nan", ["bake", BRICKS, "--size", "16", "--mid-level", "nan", "-o", "{out}/h.png"]),
    ("bake-same-file-twice", ["bake", BRICKS, "--size", "16", "-o", "{out}/h.png", "--normal", "{out}/h.png"]),
    ("bake-output-under-a-file", ["bake", BRICKS, "--size", "16", "-o", "{file}/h.png"]),
    ("bake-normal-under-a-file", ["bake", BRICKS, "--size", "16", "-o", "{out}/h.png", "--normal", "{file}/n.png"]),
    ("bake-material-under-a-file", ["bake", BRICKS, "--size", "16", "-o", "{out}/h.png",
                                    "--material", "{file}/m.png"]),
    ("bake-report-under-a-file", ["bake", BRICKS, "--size", "16", "-o", "{out}/h.png", "--report", "{file}/r.json"]),
    ("bake-unknown-option", ["bake", BRICKS, "--bogus"]),
    ("bake-output-is-a-folder", ["bake", BRICKS, "--size", "16", "-o", "{out}"]),
    ("bake-report-is-the-output", ["bake", BRICKS, "--size", "16", "-o", "{out}/h.png", "--report", "{out}/h.png"]),
    ("bake-mid-level-zero-png", ["bake", BRICKS, "--size", "16", "--mid-level", "0", "-o", "{out}/h.png"]),
    ("bake-mid-level-two-png", ["bake", BRICKS, "--size", "16", "--mid-level", "2", "-o", "{out}/h.png"]),
    ("bake-an-encoded-exr", ["bake", "{in}/garbage.exr", "--size", "16", "-o", "{out}/h.png"]),
    ("bake-an-image", ["bake", "{in}/flat.png", "--size", "16", "-o", "{out}/h.png"]),
    # encode, more
    ("encode-margin-nan", ["encode", BRICKS, "--margin", "nan", "-o", "{out}/e.exr"]),
    ("encode-margin-inf", ["encode", BRICKS, "--margin", "inf", "-o", "{out}/e.exr"]),
    ("encode-output-not-exr", ["encode", BRICKS, "-o", "{out}/e.png"]),
    ("encode-output-is-a-folder", ["encode", BRICKS, "-o", "{out}/sub.exr"]),
    ("encode-report-is-the-output", ["encode", BRICKS, "-o", "{out}/e.exr", "--report", "{out}/e.exr"]),
    # view (what fails before anything is served or written)
    ("view-detail-and-no-detail", ["view", PLANE, "--detail", BRICKS, "--no-detail"]),
    ("view-export-and-port", ["view", PLANE, "--relief-size", "0", "--export", "{out}/site", "--port", "8000"]),
    ("view-report-inside-export", ["view", PLANE, "--relief-size", "0", "--export", "{out}/site",
                                   "--report", "{out}/site/index.html"]),
]


def _make_inputs(root: Path) -> dict[str, str]:
    """The folders and files the cases name: {in}, {out} (holding keep.txt) and {file}."""
    import OpenImageIO as oiio

    inp, out = root / "in", root / "out"
    inp.mkdir()
    out.mkdir()
    (out / "keep.txt").write_text("from before\n")
    (out / "sub.exr").mkdir()  # a folder where an output file is asked for
    (inp / "file").write_text("a file, not a folder\n")
    for name in ("garbage.png", "garbage.json", "garbage.svg", "garbage.obj", "garbage.exr"):
        (inp / name).write_bytes(b"\x00\x9fnot what the suffix says {<\n" * 8)
    for name in ("empty.png", "empty.json", "empty.obj"):
        (inp / name).write_bytes(b"")
    (inp / "wrong.json").write_text(json.dumps({"format": "something/else", "version": 7}))
    ring = {"format": "path-detail/paths", "version": 1, "paths": [],
            "profiles": {"v": {"points": [[-0.5, 0], [0, -0.5], [0.5, 0]]}},
            "world_paths": [{"points3d": [[0.35, 0.2, 0], [0, 0.2, 0.35], [-0.35, 0.2, 0]], "profile": "v",
                             "width": 0.02, "depth": 0.01}]}
    (inp / "ring.paths.json").write_text(json.dumps(ring))  # a groove drawn on samples/cylinder.obj
    flat = oiio.ImageBuf(oiio.ImageSpec(16, 16, 1, "uint8"))
    flat.set_write_format("uint8")
    oiio.ImageBufAlgo.fill(flat, (0.5,))
    assert flat.write(str(inp / "flat.png")), oiio.geterror()
    return {"in": str(inp), "out": str(out), "file": str(inp / "file")}


def snapshot(*roots: Path) -> dict[str, tuple[int, int] | None]:
    """Every file (size and modification time, ns) and folder (None) under ``roots``.

    A folder's own time is left out: a temporary file made and removed inside it changes that alone.
    """
    seen: dict[str, tuple[int, int] | None] = {}
    for root in roots:
        for dirpath, dirnames, filenames in os.walk(root):
            seen.update({str(Path(dirpath, d)): None for d in dirnames})
            for name in filenames:
                st = Path(dirpath, name).stat()
                seen[str(Path(dirpath, name))] = (st.st_size, st.st_mtime_ns)
    return seen


class ForkServer:
    """This file run as a script: it imports the commands, then forks one child per request."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen([sys.executable, __file__, "--serve"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, cwd=Path(__file__).parent)
        assert self.proc.stdout.readline().strip() == "ready"

    def run(self, argv: list[str], cwd: Path, env: dict[str, str], io: Path) -> subprocess.CompletedProcess:
        io.mkdir(parents=True, exist_ok=True)
        req = {"argv": argv, "cwd": str(cwd), "env": env, "stdout": str(io / "stdout"), "stderr": str(io / "stderr")}
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        rc = json.loads(self.proc.stdout.readline())["rc"]
        return subprocess.CompletedProcess(argv, rc, (io / "stdout").read_text(), (io / "stderr").read_text())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def serve() -> None:
    """Read one JSON request a line; fork, run ``main()`` in the child, answer with its exit code."""
    import importlib
    import signal
    import traceback

    from path_detail.cli import main as cli

    for module in (*(f"path_detail.cli.{m}" for m in cli.COMMANDS.values()), "path_detail.cli.material_detail",
                   "path_detail.render.renderer", "path_detail.render.detail", "path_detail.render.output",
                   "path_detail.render.compare", "path_detail.render.turntable", "path_detail.render.bench.suite",
                   "path_detail.encode.encoder", "path_detail.encode.exr", "path_detail.encode.worldpaths",
                   "path_detail.vectorize.pipeline"):
        importlib.import_module(module)  # what the commands import when they run
    print("ready", flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        pid = os.fork()
        if pid == 0:
            code = 1
            try:
                signal.alarm(120)
                os.chdir(req["cwd"])
                os.environ.update(req["env"])
                for fd, name in ((1, "stdout"), (2, "stderr")):
                    target = os.open(req[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                    os.dup2(target, fd)
                    os.close(target)
                os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
                sys.argv = ["path-detail", *req["argv"]]
                try:
                    cli.main()
                    code = 0
                except SystemExit as exc:
                    code = exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 1
                except BaseException:
                    traceback.print_exc()  # as the interpreter would, then exit 1
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(code)
        _, status = os.waitpid(pid, 0)
        print(json.dumps({"rc": os.waitstatus_to_exitcode(status)}), flush=True)


@pytest.fixture(scope="module")
def forked():
    server = ForkServer()
    yield server
    server.close()


def cli_env(tmp_path: Path) -> dict[str, str]:
    return {"PATH_DETAIL_CACHE": str(tmp_path / "cache"), "COLUMNS": "80"}


def run_cli(argv: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    """``python -m path_detail.cli.main ARGV``, the interpreter started afresh."""
    return subprocess.run([sys.executable, "-m", "path_detail.cli.main", *argv], cwd=cwd, env={**os.environ, **env},
                          capture_output=True, text=True, timeout=120)


def _case(tmp_path: Path, args: list[str]) -> tuple[Path, list[str]]:
    work = tmp_path / "work"
    work.mkdir()
    names = _make_inputs(work)
    return work, [a.format(**names) for a in args]


@pytest.mark.parametrize("args", [c[1] for c in CASES], ids=[c[0] for c in CASES])
def test_usage_and_input_errors_exit_2_with_one_line_and_write_nothing(tmp_path, forked, args):
    work, argv = _case(tmp_path, args)
    before = snapshot(work, SAMPLES)
    res = forked.run(argv, work, cli_env(tmp_path), tmp_path / "io")
    assert res.returncode == 2, (res.returncode, res.stderr, res.stdout)
    assert "Traceback" not in res.stderr + res.stdout
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and lines[0][7:].strip(), res.stderr
    assert snapshot(work, SAMPLES) == before


AGREE = ["root-unknown-command", "vectorize-bad-alpha", "encode-not-json", "render-size-text", "turntable-zero",
         "compare-unknown-method", "bench-resolutions-text", "demo-output-is-a-file"]


@pytest.mark.parametrize("name", AGREE)
def test_forked_and_executed_runs_agree(tmp_path, forked, name):
    work, argv = _case(tmp_path, dict(CASES)[name])
    before = snapshot(work, SAMPLES)
    executed = run_cli(argv, work, cli_env(tmp_path))
    res = forked.run(argv, work, cli_env(tmp_path), tmp_path / "io")
    assert snapshot(work, SAMPLES) == before
    # click names the program as it was started: python -m path_detail.cli.main, or path-detail
    assert (executed.returncode, executed.stdout) == (res.returncode, res.stdout) == (2, "")
    assert executed.stderr.replace("python -m path_detail.cli.main", "path-detail") == res.stderr


@pytest.mark.parametrize("args, shows", [(["--help"], "vectorize"), ([], "vectorize"),
                                         (["render", "--help"], "--turntable"), (["encode", "--help"], "--grid")])
def test_help_still_works(args, shows):
    res = subprocess.run([sys.executable, "-m", "path_detail.cli.main", *args], capture_output=True, text=True,
                         env={**os.environ, "COLUMNS": "120"})
    assert res.returncode == 0, (args, res.stderr)
    assert "Usage" in res.stdout and shows in res.stdout and res.stderr == ""


def test_the_entry_point_gives_the_same_one_line():
    exe = Path(sys.executable).with_name("path-detail")
    if not exe.exists():
        pytest.skip("the path-detail entry point is not installed beside this Python")
    res = subprocess.run([str(exe), "render", "--size", "banana", "--turntable", "0"], capture_output=True,
                         text=True)
    assert res.returncode == 2
    assert res.stderr.splitlines() == [
        "error: Invalid value for '--turntable': Input should be greater than or equal to 1 "
        "(see 'path-detail render --help')"]


def test_the_snapshot_sees_a_rewritten_file_and_a_new_folder(tmp_path):
    names = _make_inputs(tmp_path)
    before = snapshot(tmp_path)
    keep = Path(names["out"]) / "keep.txt"
    keep.write_text("from after, longer\n")
    assert snapshot(tmp_path) != before
    before = snapshot(tmp_path)
    (Path(names["out"]) / "new").mkdir()
    assert snapshot(tmp_path) != before


if __name__ == "__main__" and sys.argv[1:] == ["--serve"]:
    serve()
