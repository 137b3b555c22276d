"""``path-detail``: vectorize displacement maps, encode paths into textures, render them.

Usage::

    path-detail encode samples/bricks.paths.json -o bricks.exr --report r.json
    path-detail vectorize ornament.png -o ornament.paths.json
    path-detail render samples/plane.obj --aa -o plane.png

Each command module registers itself on :data:`app` with ``register(app)``.
"""

from __future__ import annotations

import typer

from . import bench_cmd, demo_cmd, encode_cmd, render_cmd, vectorize_cmd

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Path-based surface detail: vectorize, encode, render (Bosch & Patow).",
)



@app.callback()
def _root() -> None:
    """Path-based surface detail: vectorize, encode, render (Bosch & Patow)."""


for _module in (encode_cmd, render_cmd, vectorize_cmd, bench_cmd, demo_cmd):
    _module.register(app)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
