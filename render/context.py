"""The headless OpenGL context: moderngl on EGL (Mesa llvmpipe without a GPU, the driver's EGL with one).

Use :func:`get_context` (one context per process, created on first use) rather than creating contexts
freely: EGL contexts are not cheap and some drivers leak them.
"""

from __future__ import annotations

import moderngl

from path_detail.encode.errors import ContextError

#: the OpenGL version the shaders need (``#version 430 core``: SSBO-free, but 4.3 gives us explicit
#: uniform locations, ``textureSize`` on float textures and large fragment loops without surprises).
REQUIRED_GL = 430

INSTALL_HINT = (
    "install an EGL OpenGL driver (Debian/Ubuntu: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri)"
)

_CONTEXT: moderngl.Context | None = None


def create_context(require: int = REQUIRED_GL) -> moderngl.Context:
    """Create a standalone moderngl context on EGL with at least OpenGL ``require`` (e.g. 430 = 4.3).

    Raises :class:`ContextError` (one line, with the packages to install) when EGL or a recent enough
    OpenGL is missing.
    """
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=require)
    except Exception as exc:  # moderngl / glcontext raise bare Exceptions for a missing libEGL
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ContextError(
            f"cannot create an OpenGL {require // 100}.{require % 100 // 10} context on EGL ({reason}); "
            f"{INSTALL_HINT}"
        ) from exc
    if ctx.version_code < require:
        got = ctx.version_code
        ctx.release()
        raise ContextError(
            f"OpenGL {got // 100}.{got % 100 // 10} found, {require // 100}.{require % 100 // 10} needed; "
            f"{INSTALL_HINT}"
        )
    return ctx


def get_context() -> moderngl.Context:
    """The process's shared context (created on first call)."""
    global _CONTEXT
    if _CONTEXT is None:
        _CONTEXT = create_context()
    return _CONTEXT


def gl_renderer(ctx: moderngl.Context) -> str:
    """``GL_RENDERER``, e.g. ``llvmpipe (LLVM 15.0.6, 256 bits)``."""
    return str(ctx.info.get("GL_RENDERER", "unknown"))


def masks_branches(ctx: moderngl.Context) -> bool:
    """Whether the GL runs fragment programs on a CPU's SIMD units (llvmpipe, softpipe, SwiftShader), which
    run every instruction of a program for each group of fragments, taken branch or not: there the renderer's
    empty pass pays (``RenderOptions.empty_pass``). A GPU takes branches; unmeasured there, it is left off."""
    name = gl_renderer(ctx).lower()
    return any(soft in name for soft in ("llvmpipe", "softpipe", "swiftshader"))


_PARKING: dict[int, moderngl.Framebuffer] = {}


def parking_framebuffer(ctx: moderngl.Context) -> moderngl.Framebuffer:
    """A 1×1 framebuffer per context to bind while other framebuffers are released (a standalone context
    has no default one)."""
    fbo = _PARKING.get(id(ctx))
    if fbo is None:
        fbo = _PARKING[id(ctx)] = ctx.framebuffer(color_attachments=[ctx.renderbuffer((1, 1))])
    return fbo
