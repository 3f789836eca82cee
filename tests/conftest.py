"""Shared test helpers: where the repository, its examples and the test models are."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
MODELS = REPO / "tests" / "models"


@pytest.fixture
def repo() -> Path:
    """The repository root."""
    return REPO
