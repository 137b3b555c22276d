"""Writing outputs atomically: a temporary file beside the destination, renamed onto it only once complete,
so that a failure (an error, a full disk, Ctrl-C) leaves the destination as it was. Every command's files
go through :func:`atomic_output` (``cli/common.py`` re-exports it for the commands), the encoded EXR included."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_output(dest: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``dest`` (same suffix); rename it onto ``dest`` only on success.

    On any exception inside the block the temporary file is removed, ``dest`` is left as it was (absent,
    or its previous content), and folders made for it are removed again; an ``OSError`` that names the
    temporary file, or no file, is re-raised as one that names ``dest``.
    """
    dest = Path(dest)
    made = [p for p in (dest.parent, *dest.parent.parents) if not p.exists()]
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp_path: Path | None = None
    try:
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{dest.stem}.", suffix=dest.suffix or ".tmp", dir=dest.parent)
        except OSError as exc:  # a folder that takes no file: say so of dest
            raise OSError(exc.errno, exc.strerror or os.strerror(exc.errno or 0), str(dest)) from exc
        os.close(fd)
        tmp_path = Path(tmp)
        try:
            yield tmp_path
        except OSError as exc:  # say which output failed, not which temporary name
            renamed = _naming(exc, tmp_path, dest)
            if renamed is None:
                raise
            raise renamed from exc
        # mkstemp makes the file private (0600); give the output the usual permissions under the umask
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)
        try:
            os.replace(tmp_path, dest)
        except OSError as exc:  # dest is a folder, say, which the check before the work could not know
            raise (_naming(exc, tmp_path, dest) or exc) from exc
        made = []
    finally:
        if tmp_path is not None and tmp_path.exists():
            tmp_path.unlink()
        for folder in made:  # innermost first; stop at the first one something else has filled
            try:
                folder.rmdir()
            except OSError:
                break


def _naming(exc: OSError, tmp: Path, dest: Path) -> OSError | None:
    """``exc`` said of ``dest`` where it names ``tmp`` or no file at all (None: leave it as it is)."""
    named = exc.filename
    if exc.errno is not None and (named is None or isinstance(named, str | os.PathLike) and Path(named) == tmp):
        return OSError(exc.errno, exc.strerror or os.strerror(exc.errno), str(dest))  # the errno's subclass
    if exc.errno is None and len(exc.args) == 1 and str(tmp) in str(exc.args[0]):
        return OSError(str(exc.args[0]).replace(str(tmp), str(dest)))
    return None
