"""``path-detail view MODEL``: the model with its detail, live in the browser (WebGL2, three.js).

Examples::

    path-detail view samples/plane.obj                       # prints http://127.0.0.1:PORT/ ; Ctrl-C stops
    path-detail view samples/sphere.obj --port 8000 --open   # a fixed port, and open the default browser
    path-detail view samples/plane.obj --export site/        # the same page as a static folder

Detail as ``render`` finds it (``--detail FILE``, the sidecar, the MTL's ``disp`` map). The page's state is
its URL hash, ``#view=AZ,EL,DIST&light=AZ,EL&aa=1&shadows=1&size=WxH``, with ``render``'s conventions, so
``path-detail render MODEL --view AZ,EL,DIST --light AZ,EL --size WxH [--aa] [--no-shadows]`` draws the
same image. Everything is loaded and the port bound before the URL is printed: bad input (an unreadable
model or detail, a port in use) exits 2 with one line and serves nothing.
"""

from __future__ import annotations

import signal
import time
import webbrowser
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from .common import Timer, UsageError, check_destination, console, handles_errors, out, write_report

DEFAULT_RELIEF = 512


def _load(model: Path, detail: Path | None, no_detail: bool, relief_size: int):
    """Mesh, detail, relief maps (or None) and what the detail came from."""
    from path_detail.render.detail import load_detail
    from path_detail.render.mesh import load_mesh

    from .material_detail import model_detail

    mesh = load_mesh(model)
    source, from_material = model_detail(model, detail, no_detail)
    scene = load_detail(source) if source is not None else None
    relief = None
    if scene is not None and relief_size > 0 and not str(source).lower().endswith(".exr"):
        from path_detail.encode.encoder import load_any
        from path_detail.render.baselines.relief import relief_maps

        with console.status(f"relief map {relief_size}² for the split view (cached after the first time)"):
            relief = relief_maps(load_any(source).scene, relief_size)
    return mesh, scene, relief, source, from_material


@handles_errors
def view(
    model: Annotated[Path, typer.Argument(help="Mesh file (OBJ, PLY, glTF, GLB, ...).")],
    detail: Annotated[Path | None, typer.Option("--detail", help="Encoded .exr, or .paths.json / .svg.")] = None,
    no_detail: Annotated[bool, typer.Option("--no-detail", help="Ignore any sidecar detail.")] = False,
    port: Annotated[int, typer.Option("--port", min=0, max=65535, help="Port on 127.0.0.1 (0: a free one).")] = 0,
    open_browser: Annotated[bool, typer.Option("--open", help="Open the page in the default browser.")] = False,
    export: Annotated[Path | None, typer.Option("--export", help="Write the page as a static folder here "
                                                 "instead of serving it.")] = None,
    relief_size: Annotated[int, typer.Option("--relief-size", min=0, max=4096, help="Texels per side of the "
                                              "relief map of the split view (0: no split view).")] = DEFAULT_RELIEF,
    report: Annotated[Path | None, typer.Option("--report", help="Write a JSON report here.")] = None,
) -> None:
    """Show MODEL with its path-based detail in the browser (a local server, or --export DIR)."""
    from path_detail.render.web.export import build_site, write_site
    from path_detail.render.web.server import SiteServer

    if export is not None:
        if export.exists() and not export.is_dir():
            raise UsageError(f"--export {export}: is a file")
        check_destination(export / "index.html", "--export")
        if port or open_browser:
            raise UsageError("--export writes the page and serves nothing: drop --port / --open")
        if report is not None and export.resolve() in (report.resolve(), *report.resolve().parents):
            raise UsageError(f"--report {report}: not inside --export {export} (the page's own folder)")
    with Timer() as t_load:
        mesh, scene, relief, source, from_material = _load(model, detail, no_detail, relief_size)
        site = build_site(mesh, scene, relief=relief, title=model.name)
    variant = next(v["defines"] for v in site.manifest["variants"]
                   if (v["aa"], v["shadows"], v["curved"], v["aov"]) == (0, 1, int(site.manifest["curved_default"]), 0))
    detail_text = "none (base surface)" if scene is None else (from_material or str(source))
    table = Table(show_header=False, box=None, pad_edge=False)
    table.add_row("mesh", f"{model} · {len(mesh.faces)} triangles")
    table.add_row("detail", detail_text)
    table.add_row("relief", f"{relief.resolution}² split view" if relief is not None else
                  "none (an encoded .exr has no paths to rasterize: give the .paths.json / .svg)"
                  if scene is not None and relief_size > 0 else "none")
    table.add_row("variant", " ".join(f"{k}={v}" for k, v in variant.items()))
    table.add_row("files", f"{len(site.files)} · {site.nbytes / 1e6:.1f} MB · built in {t_load.seconds:.1f} s")
    data = {"command": "view", "model": str(model), "detail": None if scene is None else str(source),
            "relief": None if relief is None else relief.resolution, "files": sorted(site.files),
            "bytes": site.nbytes, "defines": variant, "load_seconds": t_load.seconds}
    if export is not None:
        written = write_site(site, export)
        table.add_row("wrote", f"{export}/ ({', '.join(p.name for p in written)})")
        out.print(table)
        write_report(report, {**data, "export": str(export), "url": None, "port": None})
        return
    server = SiteServer(site.files, port)  # binds now: a port in use fails before anything is served
    write_report(report, {**data, "export": None, "url": server.url, "port": server.port})
    out.print(table)
    # Ctrl-C and SIGTERM stop the server from here on, and only from here on is the URL known to anyone: a
    # signal sent the moment it is printed still stops it cleanly (SIGINT's handler set explicitly, as
    # Python leaves it ignored where the parent ignored it)
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    t0 = time.perf_counter()
    try:
        out.print(f"serving {server.url}  (Ctrl-C stops)")
        if open_browser:
            webbrowser.open(server.url)
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    console.print(f"stopped after {time.perf_counter() - t0:.0f} s")


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def register(app: typer.Typer) -> None:
    app.command("view")(view)
