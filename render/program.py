"""GLSL assembly: ``#include "file.glsl"`` expansion and ``#define`` injection, then a moderngl program.

Shader sources are real files in ``render/shaders/``. :func:`assemble` expands includes (relative to
that folder, with a depth guard and each file included at most once), inserts the requested ``#define``
lines right after ``#version`` and follows every switch of file with a ``#line LINE SOURCE`` directive,
so a driver error names the line of the original file (the legend of source numbers is appended to
:class:`ShaderError` messages; Mesa prints the line but not the source number).

Every define a caller may pass must be declared in the GLSL with its default::

    #ifndef HAS_QUADRATIC
    #define HAS_QUADRATIC 0
    #endif

:func:`assemble` refuses a define that no file declares that way (a typo would otherwise silently
select the default). The source is never text-replaced.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import moderngl

from path_detail.encode.errors import ShaderError

SHADER_DIR = Path(__file__).parent / "shaders"
MAX_INCLUDE_DEPTH = 8

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_VERSION = re.compile(r"^\s*#\s*version\b")
_DECLARED = re.compile(r"^\s*#\s*ifndef\s+([A-Za-z_][A-Za-z0-9_]*)\s*$")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Assembled:
    """An assembled source: ``text`` for the driver, ``sources[i]`` the file of ``#line`` source ``i``."""

    text: str
    sources: tuple[str, ...]
    declared: frozenset[str]

    def legend(self) -> str:
        return ", ".join(f"{i} = {name}" for i, name in enumerate(self.sources))


def _format_value(value: object) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if "\n" in text:
        raise ShaderError(f"define value {text!r} spans lines")
    return text


def assemble(
    name: str,
    defines: Mapping[str, object] | None = None,
    directory: Path = SHADER_DIR,
    extra: Mapping[str, object] | None = None,
) -> Assembled:
    """Expand ``name`` (a file in ``directory``) with its includes and inject ``defines``.

    ``defines`` must be declared in the GLSL (``#ifndef NAME``); ``extra`` defines are injected without
    that check (e.g. the stage define ``VERTEX_SHADER``). Values: bool → 0/1, int, float, or text.
    """
    sources: list[str] = []
    declared: set[str] = set()
    seen: set[str] = set()
    out: list[str] = []

    def expand(fname: str, depth: int, chain: tuple[str, ...]) -> None:
        if depth > MAX_INCLUDE_DEPTH:
            raise ShaderError(f"#include nested deeper than {MAX_INCLUDE_DEPTH}: {' -> '.join(chain)}")
        path = directory / fname
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except OSError as exc:
            where = f" (included from {chain[-2]})" if len(chain) > 1 else ""
            raise ShaderError(f"cannot read shader {fname}{where}: {exc.strerror or exc}") from exc
        index = len(sources)
        sources.append(fname)
        seen.add(fname)
        start = 0
        if depth == 0:
            if not lines or not _VERSION.match(lines[0]):
                raise ShaderError(f"{fname}: the first line must be #version")
            out.append(lines[0])
            for key, value in (extra or {}).items():
                out.append(f"#define {key} {_format_value(value)}")
            for key, value in (defines or {}).items():
                out.append(f"#define {key} {_format_value(value)}")
            start = 1
        elif any(_VERSION.match(line) for line in lines):
            raise ShaderError(f"{fname}: an included file must not have #version")
        out.append(f"#line {start + 1} {index}")
        for number, line in enumerate(lines[start:], start=start + 1):
            match = _INCLUDE.match(line)
            if match:
                child = match.group(1)
                if child in chain:
                    raise ShaderError(f"#include cycle: {' -> '.join((*chain, child))}")
                if child not in seen:
                    expand(child, depth + 1, (*chain, child))
                    out.append(f"#line {number + 1} {index}")
                else:
                    out.append("")  # keep the line count of this file
                continue
            decl = _DECLARED.match(line)
            if decl:
                declared.add(decl.group(1))
            out.append(line)

    for key in (*(defines or {}), *(extra or {})):
        if not _NAME.match(key):
            raise ShaderError(f"bad define name {key!r}")
    expand(name, 0, (name,))
    unknown = sorted(set(defines or {}) - declared)
    if unknown:
        raise ShaderError(f"{name}: define(s) {', '.join(unknown)} not declared (#ifndef NAME) in the GLSL")
    return Assembled("\n".join(out) + "\n", tuple(sources), frozenset(declared))


def build_program(
    ctx: moderngl.Context,
    vertex: str,
    fragment: str,
    defines: Mapping[str, object] | None = None,
    directory: Path = SHADER_DIR,
) -> moderngl.Program:
    """Compile and link ``vertex`` and ``fragment`` (files in ``directory``) with ``defines``.

    The defines are checked against the fragment shader's declarations and injected into both stages;
    ``VERTEX_SHADER`` / ``FRAGMENT_SHADER`` is defined in its stage.
    """
    frag = assemble(fragment, defines, directory, extra={"FRAGMENT_SHADER": 1})
    known = {k: v for k, v in (defines or {}).items() if k in frag.declared}
    vert = assemble(vertex, None, directory, extra={"VERTEX_SHADER": 1, **known})
    try:
        return ctx.program(vertex_shader=vert.text, fragment_shader=frag.text)
    except moderngl.Error as exc:
        message = str(exc).strip()
        raise ShaderError(
            f"{message}\n(vertex sources: {vert.legend()}; fragment sources: {frag.legend()})"
        ) from exc
