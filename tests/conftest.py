"""Shared test helpers: where the repository, its examples and the test models are."""

from __future__ import annotations

from pathlib import Path

import pytest


def pytest_configure(config: pytest.Config) -> None:
    """Ctrl-C as the tests expect it, whatever the process was started with: a test run that
    is a background job of a script (``pytest ... &``: SIGINT ignored, which every process it
    starts inherits) left the tests that send SIGINT to themselves waiting forever, and the
    commands they interrupt running to their end.  With Python's own handler back, the
    commands the tests start begin with SIGINT at its default too."""
    import signal

    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
MODELS = REPO / "tests" / "models"


@pytest.fixture
def repo() -> Path:
    """The repository root."""
    return REPO
