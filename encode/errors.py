"""The project's one error hierarchy: every stage raises these, the command line catches them by type.

::

    PathDetailError
    ├── InputError (ValueError)       bad input: one line naming its location (file, JSON path, option)
    │   ├── EncodedReadError          not a path-detail texture file (encode/exr.py)
    │   └── UsageError                bad input detected by a command, not a library (cli/common.py)
    ├── ContextError (ValueError)     no usable OpenGL context (render/context.py); says what to install
    ├── ShaderError (RuntimeError)    a shader failed to assemble, compile or link (render/program.py)
    └── GeometryUnavailable (RuntimeError)  the geometry baseline cannot be built here at that density

``InputError`` and ``ContextError`` are what a user can fix: ``cli/common.py``'s ``handles_errors`` prints
their one line and exits 2. ``ShaderError`` and ``GeometryUnavailable`` are the program's own limits and are
handled where they arise (a traceback for the first, a skipped method for the second). The historic names
(``encode.paths.InputError``, ``render.camera.InputError``, ``vectorize.heightfield.InputError``, …) are
imports of these classes.
"""

from __future__ import annotations

import os


class PathDetailError(Exception):
    """Base of every error the project raises on purpose."""


class InputError(PathDetailError, ValueError):
    """Bad input. The message is one line and starts with what it names; ``location`` is that name
    (a file, ``file: paths[3].width``, an option such as ``--view``) where the raiser gave it, else None.

    >>> exc = InputError.at("scene.json", "the document must be a JSON object")
    >>> str(exc), exc.location
    ('scene.json: the document must be a JSON object', 'scene.json')
    """

    def __init__(self, message: str, *, location: str | os.PathLike[str] | None = None) -> None:
        super().__init__(message)
        self.location = None if location is None else str(location)

    @classmethod
    def at(cls, location: str | os.PathLike[str], text: str) -> InputError:
        """The error ``"{location}: {text}"`` with its ``location`` set."""
        return cls(f"{location}: {text}", location=location)

    def __reduce__(self):  # keep ``location`` across pickling (process pools)
        return (_rebuild, (type(self), str(self), self.location))


def _rebuild(cls: type[InputError], message: str, location: str | None) -> InputError:
    return cls(message, location=location)


class EncodedReadError(InputError):
    """Not a path-detail texture file, or one of an unsupported layout (one line naming the file)."""


class UsageError(InputError):
    """Bad input detected by a command (not by a library): one line, exit 2."""


class ContextError(PathDetailError, ValueError):
    """No usable OpenGL context: the message is one line and says what to install."""


class ShaderError(PathDetailError, RuntimeError):
    """A shader failed to assemble, compile or link (the message names files and lines)."""


class GeometryUnavailable(PathDetailError, RuntimeError):
    """The geometry baseline cannot be built at this density here (one line)."""


#: what the command line turns into one line on stderr and exit code 2
USER_ERRORS: tuple[type[Exception], ...] = (InputError, ContextError)
