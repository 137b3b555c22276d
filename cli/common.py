"""Shared command-line plumbing: one-line errors with exit code 2, atomic outputs, reports, progress."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import time
from collections.abc import Callable, Iterator
from functools import wraps
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

console = Console(stderr=True, highlight=False)
out = Console(highlight=False)


class UsageError(ValueError):
    """Bad input detected by a command (not by a library): one line, exit 2."""


def fail(message: str) -> None:
    """Print one clear line and exit with code 2."""
    console.print(f"[bold red]error:[/] {message}", soft_wrap=True)
    raise typer.Exit(code=2)


def handles_errors(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn the project's input errors into one line and exit 2, never a traceback.

    Any ``ValueError`` subclass named ``InputError`` (each stage defines one) or :class:`UsageError`
    is caught; so are ``OSError`` (unreadable/unwritable files) and ``MemoryError``.
    """

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except (UsageError, OSError, MemoryError) as exc:
            fail(_one_line(exc))
        except ValueError as exc:
            if type(exc).__name__ in ("InputError", "ContextError"):
                fail(_one_line(exc))
            raise

    return wrapper


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.filename}: {exc.strerror or exc}"
    return " ".join(str(exc).split()) or type(exc).__name__


@contextlib.contextmanager
def atomic_output(dest: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``dest`` (same suffix); rename it onto ``dest`` only on success."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.stem}.", suffix=dest.suffix or ".tmp", dir=dest.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp makes the file private (0600); give the output the usual permissions under the umask
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)
        os.replace(tmp_path, dest)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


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
    )


class Timer:
    """``with Timer() as t: ...; t.seconds``"""

    def __enter__(self) -> Timer:
        self.t0 = time.perf_counter()
        self.seconds = 0.0
        return self

    def __exit__(self, *exc: object) -> None:
        self.seconds = time.perf_counter() - self.t0
