"""The exported page in headless chromium (SwiftShader WebGL2): it loads without a console error, its canvas
at a fixed view (the URL hash) matches ``path-detail render`` of that view, with and without ``--aa``, and
its toggles change the variant's defines to the ones ``render`` compiles.

Tolerance (also in README.md, "Live in the browser"): on the 96² image at least 99% of the pixels within 3
of 255 on every channel of the 8-bit sRGB image, and a mean absolute difference of at most 1 of 255 —
ANGLE/SwiftShader and Mesa llvmpipe round differently, and a point-sampled pixel on a feature's edge may
flip (measured: 0.2% of the pixels differ by more than 2, the mean 0.14). With ``--aa`` the outline's
pixels are left out: ``render --aa`` resolves the mesh's outline from a multisampled depth pass
(``shaders/resolve.glsl``, ``sampler2DMS``), which GLSL ES 3.00 cannot express; the page shades it as
``RenderOptions(msaa=0)`` does.

A new shader variant's first frame compiles for 30-90 s in SwiftShader on this 2-core machine, so one page
serves the module and only two variants are drawn (the others' defines are read, not drawn).
"""

from __future__ import annotations

import base64
import functools
import http.server
import io
import json
import threading

import numpy as np
import pytest
from PIL import Image

from path_detail.cli.main import run
from path_detail.render.detail import load_detail, variant_defines

from helpers import SAMPLES

SIZE = 96
VIEW, LIGHT = "30,40,2.5", "45,50"
HASH = f"#view={VIEW}&light={LIGHT}&aa=0&shadows=0&size={SIZE}x{SIZE}"
COMPILE_TIMEOUT_MS = 240_000
WITHIN, SHARE, MEAN = 3, 0.99, 1.0

#: one straight V groove on the plane: the smallest variant the encoder gives, quickest to compile
GROOVE = {"format": "path-detail/paths", "version": 1,
          "profiles": {"v": {"points": [[-0.04, 0.0], [0.0, -0.03], [0.04, 0.0]]}},
          "paths": [{"start": [0.15, 0.3], "segments": [{"kind": "line", "to": [0.85, 0.7]}], "profile": "v"}]}


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


def static_server(folder):
    """A plain static file server (python's http.server) of ``folder`` on 127.0.0.1, in a thread."""
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(folder)))
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("groove")
    for name in ("plane.obj", "plane.mtl"):
        (folder / name).write_bytes((SAMPLES / name).read_bytes())
    (folder / "plane.paths.json").write_text(json.dumps(GROOVE))
    site = folder / "site"
    assert run(["view", str(folder / "plane.obj"), "--export", str(site), "--relief-size", "32"]) == 0
    return folder, site


@pytest.fixture(scope="module")
def page(chromium, scene):
    _, site = scene
    srv = static_server(site)
    pg = chromium.new_page()
    pg.set_default_timeout(COMPILE_TIMEOUT_MS)  # a call made while a variant compiles waits for it
    errors: list[str] = []
    pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(f"http://127.0.0.1:{srv.server_address[1]}/index.html{HASH}")
    pg.wait_for_function("window.pathDetail && (window.pathDetail.ready || window.pathDetail.error)",
                         timeout=COMPILE_TIMEOUT_MS)
    pg.errors = errors
    yield pg
    pg.close()
    srv.shutdown()
    srv.server_close()


def canvas(pg) -> np.ndarray:
    url = pg.evaluate("window.pathDetail.pixels()")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB"), dtype=int)


def rendered(folder, tmp_path, *flags) -> np.ndarray:
    out = tmp_path / "render.png"
    args = ["render", str(folder / "plane.obj"), "--view", VIEW, "--light", LIGHT, "--size", f"{SIZE}x{SIZE}",
            "--no-shadows", "-o", str(out), *flags]
    assert run(args) == 0
    return np.asarray(Image.open(out).convert("RGB"), dtype=int)


def outline(image: np.ndarray) -> np.ndarray:
    """``(H, W) bool``: pixels with both the background and the model within their 3 × 3 neighbourhood."""
    empty = (image == image[0, 0]).all(axis=-1)  # the corner shows the background at this view
    pad = np.pad(empty, 1, mode="edge")
    near = [pad[1 + dy:1 + dy + empty.shape[0], 1 + dx:1 + dx + empty.shape[1]]
            for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    return np.any(near, axis=0) & ~np.all(near, axis=0)


def assert_matches(web: np.ndarray, gl: np.ndarray, skip_outline: bool = False) -> None:
    assert web.shape == gl.shape == (SIZE, SIZE, 3)
    keep = ~outline(web) if skip_outline else np.ones(web.shape[:2], dtype=bool)
    diff = np.abs(web - gl).max(axis=-1)[keep]
    share = float((diff <= WITHIN).mean())
    assert share >= SHARE, f"{share:.4f} of the pixels within {WITHIN}/255 (need {SHARE})"
    assert float(np.abs(web - gl)[keep].mean()) <= MEAN
    assert (gl != gl[0, 0]).any(axis=-1).mean() > 0.3  # the model covers the image: not two blank images


def defines(folder, **options) -> dict:
    return variant_defines(load_detail(folder / "plane.paths.json"), aovs=False, **options)


def test_page_loads_without_console_errors_and_reports_its_first_frame(page, scene):
    folder, _ = scene
    info = page.evaluate("({...window.pathDetail, bench: null, pixels: null, setHash: null})")
    assert info["ready"] is True and info.get("error") is None
    assert info["frames"] >= 1 and info["msPerFrame"] > 0
    assert "SwiftShader" in info["renderer"]
    assert info["defines"] == defines(folder, shadows=False, curved=False, aa=False)
    assert page.errors == []


def test_canvas_matches_render_at_the_hash_view(page, scene, tmp_path):
    folder, _ = scene
    assert_matches(canvas(page), rendered(folder, tmp_path))


def test_toggles_change_the_variant_to_renders_defines(page, scene):
    folder, _ = scene
    # each toggle sets the variant the next frame compiles; toggled back within one task, so no frame
    # is drawn in between (a new variant costs a minute of SwiftShader compile)
    seen = page.evaluate("""() => {
        const out = {};
        for (const id of ['shadows', 'curved']) {
            document.getElementById(id).click();
            out[id] = {defines: {...window.pathDetail.requested}, hash: location.hash};
            document.getElementById(id).click();
        }
        out.back = {...window.pathDetail.requested};
        return out;
    }""")
    assert seen["shadows"]["defines"] == defines(folder, shadows=True, curved=False)
    assert "shadows=1" in seen["shadows"]["hash"]
    assert seen["curved"]["defines"] == defines(folder, shadows=False, curved=True)
    assert "curved=1" in seen["curved"]["hash"]
    assert seen["back"] == defines(folder, shadows=False, curved=False)
    assert page.errors == []


def test_aa_toggle_compiles_renders_aa_variant_and_matches_it(page, scene, tmp_path):
    folder, _ = scene
    frames = page.evaluate("window.pathDetail.frames")
    page.evaluate("document.getElementById('aa').click()")
    page.wait_for_function(f"window.pathDetail.frames > {frames} && window.pathDetail.defines.VARIANT_AA === 1",
                           timeout=COMPILE_TIMEOUT_MS)
    assert page.evaluate("window.pathDetail.defines") == defines(folder, shadows=False, curved=False, aa=True)
    assert "aa=1" in page.evaluate("location.hash")
    # render --aa also antialiases the mesh's outline: a multisampled depth pass and a resolve
    # (shaders/resolve.glsl, sampler2DMS) that GLSL ES 3.00 has no means for; the page compares inside it
    assert_matches(canvas(page), rendered(folder, tmp_path, "--aa"), skip_outline=True)
    assert page.errors == []


def test_every_page_shader_compiles_in_webgl2(page, scene):
    """The ES sources of every variant the page can toggle and of the relief program compile and link in
    the browser's WebGL2 (compile only: drawing each would take minutes)."""
    _, site = scene
    manifest = json.loads((site / "scene.json").read_text())
    result = page.evaluate("""(m) => {
        const gl = document.createElement('canvas').getContext('webgl2');
        const withDefines = (src, defs) => {
            const nl = src.indexOf('\\n');
            return src.slice(0, nl + 1) + Object.entries(defs).map(([k, v]) => `#define ${k} ${v}\\n`).join('') +
                src.slice(nl + 1);
        };
        const build = (shader, defs) => {
            const p = gl.createProgram();
            const logs = [];
            for (const [type, src] of [[gl.VERTEX_SHADER, shader.vertex], [gl.FRAGMENT_SHADER, shader.fragment]]) {
                const s = gl.createShader(type);
                gl.shaderSource(s, withDefines(src, defs));
                gl.compileShader(s);
                if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) logs.push(gl.getShaderInfoLog(s));
                gl.attachShader(p, s);
            }
            gl.linkProgram(p);
            if (!gl.getProgramParameter(p, gl.LINK_STATUS)) logs.push(gl.getProgramInfoLog(p));
            return logs.join(' ');
        };
        const out = {};
        for (const v of m.variants) {
            out[`aa${v.aa} shadows${v.shadows} curved${v.curved} aov${v.aov}`] = build(m.shaders.surface, v.defines);
        }
        for (const s of [0, 1]) {
            out[`relief shadows${s}`] = build(m.shaders.relief, {...m.relief.defines, RELIEF_SHADOWS: s});
        }
        return out;
    }""", manifest)
    assert len(result) == 16 + 2
    assert {k: v for k, v in result.items() if v} == {}
