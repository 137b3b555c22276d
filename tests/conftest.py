"""Shared fixtures (test helpers to import live in tests/helpers.py, on the path via pyproject)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

from helpers import SAMPLES

# Property tests draw the same examples on every run (a CI run that fails must fail again, and a submission
# must not fail by chance); HYPOTHESIS_PROFILE=explore draws new ones, to look for more.
settings.register_profile("ci", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def samples() -> Path:
    return SAMPLES
