"""``path-detail``: vectorize displacement maps, encode paths into textures, render them.

Usage::

    path-detail encode samples/bricks.paths.json -o bricks.exr --report r.json
    path-detail vectorize ornament.png -o ornament.paths.json
    path-detail render samples/plane.obj --aa -o plane.png

Each command module registers itself on a :class:`typer.Typer` with ``register(app)``. :func:`main`
imports only the module of the command named on the command line (the vectorizer's imports alone take
most of a second), and turns every usage error — a missing argument, an unknown option, a value that
does not parse or is out of range — into one line on stderr and exit code 2, as the commands do with
bad input. ``path-detail`` alone prints the help, like ``--help``.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

import typer
from rich.markup import escape

from .common import console

#: Command name → module (in ``path_detail.cli``), in the order ``--help`` lists them.
COMMANDS = {
    "encode": "encode_cmd",
    "render": "render_cmd",
    "vectorize": "vectorize_cmd",
    "bench": "bench_cmd",
    "demo": "demo_cmd",
    "view": "view_cmd",
    "bake": "bake_cmd",
}

HELP = "Path-based surface detail: vectorize, encode, render (Bosch & Patow)."


def build_app(commands: Sequence[str] = tuple(COMMANDS)) -> typer.Typer:
    """The ``path-detail`` app with the named commands registered (default: all of them)."""
    app = typer.Typer(add_completion=False, no_args_is_help=False, pretty_exceptions_enable=False, help=HELP)

    @app.callback()
    def _root() -> None:
        """Path-based surface detail: vectorize, encode, render (Bosch & Patow)."""

    for name in commands:
        importlib.import_module(f".{COMMANDS[name]}", __package__).register(app)
    return app


def __getattr__(name: str) -> typer.Typer:
    """``from path_detail.cli.main import app``: the app with every command (built on first use)."""
    if name == "app":
        globals()["app"] = built = build_app()
        return built
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def run(args: Sequence[str], prog_name: str | None = None) -> int:
    """Run the command line ``args`` (without the program name) and return the exit code.

    Usage errors (click's ``UsageError`` and ``BadParameter``, typer's base ``TyperException``) print one
    line — the message and where the help is — and give 2; ``--help`` prints the help and gives 0.
    """
    args = list(args) or ["--help"]
    # the root takes no option with a value, so the first word that is not an option names the command
    named = next((a for a in args if not a.startswith("-")), None)
    command = typer.main.get_command(build_app([named] if named in COMMANDS else tuple(COMMANDS)))
    try:
        rv = command.main(args, prog_name=prog_name, standalone_mode=False)
    except typer.TyperException as exc:
        ctx = getattr(exc, "ctx", None)
        message = " ".join(exc.format_message().split()) or type(exc).__name__
        where = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
        console.print(f"[bold red]error:[/] {escape(message)}{escape(where)}", soft_wrap=True)
        return 2
    except typer.Abort:
        console.print("[bold red]error:[/] aborted", soft_wrap=True)
        return 1
    return rv if isinstance(rv, int) else 0


def main() -> None:
    sys.exit(run(sys.argv[1:]))


if __name__ == "__main__":
    main()
