"""Shared fixtures (test helpers to import live in tests/helpers.py, on the path via pyproject)."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import SAMPLES


@pytest.fixture
def samples() -> Path:
    return SAMPLES
