"""Where the tests need the learner's compiled step."""

import shutil
import sysconfig
from pathlib import Path

import pytest

from hgdl import native
from hgdl.runtime.kernel import learner_step


def compiled_learner_step() -> None:
    """Skip where the learner's compiled step cannot be built (no C compiler, or no Python.h);
    where both are present, a failing build is an error, not a skip."""
    header = Path(sysconfig.get_paths()["include"]) / "Python.h"
    if shutil.which(native.compiler()) is None or not header.is_file():
        pytest.skip("no C compiler or no Python.h: the learner's step cannot be compiled here")
    assert learner_step.load(True) is not None, "the learner's step failed to build"
