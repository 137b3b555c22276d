"""Render tests: one shared EGL context; every test leaves ``ctx.error`` at GL_NO_ERROR."""

from __future__ import annotations

import pytest

from path_detail.render.context import get_context


@pytest.fixture(scope="session")
def ctx():
    return get_context()


@pytest.fixture(autouse=True)
def _gl_error_clean(request):
    if "ctx" not in request.fixturenames:
        yield
        return
    context = request.getfixturevalue("ctx")
    assert context.error == "GL_NO_ERROR"
    yield
    assert context.error == "GL_NO_ERROR"
