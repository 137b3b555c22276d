"""The README's viewer screenshot and its fps line, from one run.

    python docs/make_viewer_screenshot.py [--size 256] [--frames 5]

Exports ``samples/plane.obj`` (the bricks) with ``path-detail view --export``, opens it in headless chromium
(SwiftShader WebGL2) at ``#view=30,40,2.5&light=45,50&size=WxH`` with the relief split view, saves the page
to ``docs/images/viewer.png``, then times the same view without the split in the browser
(``window.pathDetail.bench``: each frame waited for) and with moderngl (``Renderer.time``), and prints both.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import tempfile
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--headless=new", "--no-sandbox",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--frames", type=int, default=5)
    a = parser.parse_args()
    from playwright.sync_api import sync_playwright

    from path_detail.cli.main import run
    from path_detail.render.camera import orbit_camera
    from path_detail.render.detail import load_detail
    from path_detail.render.mesh import load_mesh
    from path_detail.render.renderer import Renderer, RenderOptions

    view, light = (30.0, 40.0, 2.5), (45.0, 50.0)
    hash_ = f"#view=30,40,2.5&light=45,50&size={a.size}x{a.size}"
    with tempfile.TemporaryDirectory() as tmp:
        site = Path(tmp) / "site"
        assert run(["view", str(ROOT / "samples/plane.obj"), "--export", str(site)]) == 0
        srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(site)))
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        url = f"http://127.0.0.1:{srv.server_address[1]}/index.html"
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            page = browser.new_page(viewport={"width": a.size + 300, "height": max(a.size + 40, 560)})
            page.set_default_timeout(600_000)
            page.goto(url + hash_ + "&split=0.5")
            page.wait_for_function("window.pathDetail && window.pathDetail.ready")
            page.evaluate("window.pathDetail.bench(1)")
            page.screenshot(path=str(ROOT / "docs/images/viewer.png"))
            page.evaluate(f"location.hash = '{hash_}'")
            page.wait_for_function("window.pathDetail.state.split === null")
            page.evaluate("window.pathDetail.bench(1)")  # warm-up
            web_ms = page.evaluate(f"window.pathDetail.bench({a.frames})")
            name = page.evaluate("window.pathDetail.renderer")
            browser.close()
        srv.shutdown()
    mesh = load_mesh(ROOT / "samples/plane.obj")
    renderer = Renderer(mesh, (a.size, a.size), load_detail(ROOT / "samples/plane.paths.json"),
                        RenderOptions(aovs=False))
    camera = orbit_camera(mesh.centre, mesh.radius, view, size=(a.size, a.size))
    gl_ms = renderer.time(camera, light, frames=a.frames, warmup=1).ms_per_frame
    print(f"{a.size}² bricks, view 30,40,2.5, light 45,50, shadows, point sampling, median of {a.frames} frames:")
    print(f"  headless Chromium ({name}): {web_ms:.1f} ms/frame ({1000 / web_ms:.2f} fps)")
    print(f"  moderngl ({renderer.gl_renderer}): {gl_ms:.1f} ms/frame ({1000 / gl_ms:.2f} fps)")
    renderer.release()


if __name__ == "__main__":
    main()
