"""Runtime tests build machines by hand (``handmade.py``) so they do not depend on the parser;
``library`` is the compiled kernel built once for the session from this tree's C source."""

import sys
from pathlib import Path

import pytest

from hgdl.runtime import kernel

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session")
def library(tmp_path_factory: pytest.TempPathFactory) -> kernel.Library:
    """The kernel's library compiled into a fresh cache (never a cached build of other
    sources), once per test session: the C compiler must work for the tests that use it."""
    mp = pytest.MonkeyPatch()
    mp.setenv("HGDL_CACHE_DIR", str(tmp_path_factory.mktemp("kernel-cache")))
    mp.setattr(kernel, "_LOADED", {})
    try:
        found = kernel.load(build=True)
    finally:
        mp.undo()
    assert found is not None, "the C compiler must work for these tests"
    return found
