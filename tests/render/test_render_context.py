from __future__ import annotations

import pytest

from path_detail.render.context import ContextError, create_context, gl_renderer


def test_context_is_gl43_or_better(ctx):
    assert ctx.version_code >= 430
    assert gl_renderer(ctx)
    assert ctx.error == "GL_NO_ERROR"


def test_impossible_version_is_a_context_error():
    with pytest.raises(ContextError) as info:
        create_context(require=990)
    message = str(info.value)
    assert "\n" not in message
    assert "libegl1" in message and "libgl1-mesa-dri" in message
    assert isinstance(info.value, ValueError)
