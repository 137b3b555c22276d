"""Shared command-line plumbing: one-line errors with exit code 2, atomic outputs, reports, progress."""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from path_detail.encode.errors import USER_ERRORS, UsageError
from path_detail.encode.files import atomic_output

console = Console(stderr=True, highlight=False)
out = Console(highlight=False)


def fail(message: str) -> None:
    """Print one clear line and exit with code 2."""
    console.print(f"[bold red]error:[/] {escape(message)}", soft_wrap=True)
    raise typer.Exit(code=2)


#: Keyword arguments of the commands that name something they write: the option's name, and whether
#: the destination may be a folder (``-o`` of ``demo``, ``bench`` and ``render --turntable … -o frames/``).
DESTINATIONS = {"output": ("-o", True), "report": ("--report", False), "svg": ("--svg", False),
                "overlay_png": ("--overlay", False), "normal": ("--normal", False), "material": ("--material", False),
                "export": ("--export", True)}


DESTINATIONS_FOLDER_OK = {option: folder_ok for option, folder_ok in DESTINATIONS.values()}


def distinct_destinations(given: dict[str, Path]) -> None:
    """Raise :class:`UsageError` where two options name the same file (the later write would replace the
    earlier output)."""
    seen: dict[Path, str] = {}
    for option, path in given.items():
        key = path.resolve()
        if key in seen:
            raise UsageError(f"{seen[key]} and {option} name the same file ({path}): give each its own")
        seen[key] = option


def check_destination(path: str | os.PathLike[str], option: str, *, folder_ok: bool = False) -> None:
    """Raise :class:`UsageError` unless ``path`` can be made: it is not a folder (unless ``folder_ok``),
    and its closest existing ancestor is a folder this process may write in."""
    path = Path(path)
    if path.is_dir() and not folder_ok:
        raise UsageError(f"{option} {path}: is a folder")
    existing = next(p for p in (path.parent, *path.parent.parents) if p.exists())
    if not existing.is_dir():
        raise UsageError(f"{option} {path}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {path}: cannot write in {existing}")


def handles_errors(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn the project's input errors into one line and exit 2, never a traceback.

    The project's user errors (``encode/errors.py``: :class:`InputError` with its subclasses, among them
    :class:`UsageError`, and :class:`ContextError`) are caught by type; so are ``OSError``
    (unreadable/unwritable files) and ``MemoryError``. Before the command
    runs, every destination it was given (the keyword arguments in :data:`DESTINATIONS`) is checked with
    :func:`check_destination`, so that a ``--report`` that cannot be written fails before the command has
    written its other outputs, not after.
    """

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            given = {option: Path(kwargs[name]) for name, (option, _) in DESTINATIONS.items()
                     if isinstance(kwargs.get(name), os.PathLike | str)}
            for option, path in given.items():
                check_destination(path, option, folder_ok=DESTINATIONS_FOLDER_OK[option])
            distinct_destinations(given)
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except (*USER_ERRORS, OSError, MemoryError) as exc:
            fail(_one_line(exc))
        except ValueError as exc:
            if isinstance(exc, _legacy_input_errors()):
                fail(_one_line(exc))
            raise

    return wrapper


def _legacy_input_errors() -> tuple[type[Exception], ...]:
    """Input errors still defined outside ``encode/errors.py``: ``render/detail.py``'s own ``InputError``
    (a ``ValueError``), taken only when that module is loaded (else none of it can have been raised)."""
    detail = sys.modules.get("path_detail.render.detail")
    legacy = getattr(detail, "InputError", None)
    return (legacy,) if isinstance(legacy, type) and not issubclass(legacy, USER_ERRORS) else ()


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.filename}: {exc.strerror or exc}"
    return " ".join(str(exc).split()) or type(exc).__name__


def write_json(dest: str | os.PathLike[str], data: Any) -> None:
    """Write JSON atomically (indent 2, trailing newline)."""
    with atomic_output(dest) as tmp:
        tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")


def write_report(dest: str | os.PathLike[str] | None, data: dict[str, Any]) -> None:
    """Write a command's machine-readable report when ``--report`` was given."""
    if dest is not None:
        write_json(dest, data)


def progress() -> Progress:
    """A rich progress bar on stderr (hidden when stderr is not a terminal)."""
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,  # else rich ends the hidden bar with an empty line
    )


class Timer:
    """``with Timer() as t: ...; t.seconds``"""

    def __enter__(self) -> Timer:
        self.t0 = time.perf_counter()
        self.seconds = 0.0
        return self

    def __exit__(self, *exc: object) -> None:
        self.seconds = time.perf_counter() - self.t0
