"""Signatures read from the source (:mod:`hgdl.model.bind_static`) are the imported ones."""

from __future__ import annotations

import importlib
import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

from hgdl.model import bind_static
from hgdl.protocol import is_batched

ROOT = Path(__file__).resolve().parents[2]
DESCRIPTIONS = sorted([*ROOT.glob("examples/*.hgd"), *ROOT.glob("tests/models/good/*.hgd")])
PATH = re.compile(r"\b([A-Za-z_][\w.]*:[A-Za-z_]\w*)\b")


def _paths() -> list[tuple[str, str]]:
    found = set()
    for description in DESCRIPTIONS:
        for match in PATH.finditer(description.read_text(encoding="utf-8")):
            found.add((match.group(1), str(description)))
    return sorted(found)


def _shape(signature: inspect.Signature) -> list[tuple[str, object, bool]]:
    return [(p.name, p.kind, p.default is not p.empty) for p in signature.parameters.values()]


def _read_in_child(path: str, description: str) -> str:
    """The reading as a fresh process does it (the test process has imported the plants)."""
    script = ("from hgdl.model.bind_static import _follow\n"
              f"module, _, attr = {path!r}.partition(':')\n"
              f"found = _follow(module, attr, {description!r})\n"
              "print(None if found is None else "
              "[[p.name, int(p.kind), p.default is not p.empty] "
              "for p in found[0].parameters.values()] + [found[1]])\n")
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=ROOT, timeout=60, check=True).stdout.strip()


def test_the_examples_implementations_are_read_and_match_their_import() -> None:
    paths = [(p, d) for p, d in _paths() if "examples" in d]
    assert len(paths) >= 15
    for path, description in paths:
        read = _read_in_child(path, description)
        assert read != "None", f"{path} not read from its source"
        module, _, attr = path.partition(":")
        real = getattr(importlib.import_module(module), attr)
        expected = [[name, int(kind), has] for name, kind, has in _shape(inspect.signature(real))]
        assert read == str([*expected, is_batched(real)]), path


def test_every_read_signature_of_the_test_models_matches_its_import() -> None:
    for path, description in _paths():
        read = _read_in_child(path, description)
        if read == "None":
            continue
        module, _, attr = path.partition(":")
        real = getattr(importlib.import_module(module), attr)
        expected = [[name, int(kind), has] for name, kind, has in _shape(inspect.signature(real))]
        assert read == str([*expected, is_batched(real)]), path


@pytest.mark.parametrize(("source", "why"), [
    ("import time\ntime.sleep(1000)\ndef act(run):\n    return {}\n", "a call statement"),
    ("import os\nos._exit(4)\ndef act(run):\n    return {}\n", "an exit"),
    ("print('hello')\ndef act(run):\n    return {}\n", "a print"),
    ("def make():\n    return lambda run: {}\nact = make()\n", "a dynamic definition"),
    ("import functools\n@functools.lru_cache\ndef act(run):\n    return {}\n", "a decorator"),
    ("def act(run):\n    return {}\ndef act(run, x):\n    return {}\n", "bound twice"),
    ("import no_such_package_anywhere\ndef act(run):\n    return {}\n", "a missing import"),
    ("def act(run, x=UNDEFINED):\n    return {}\n", "a default that fails"),
    ("try:\n    import json\nexcept ImportError:\n    pass\ndef act(run):\n    return {}\n",
     "a try"),
    ("class Base:\n    pass\nclass act(Base):\n    def __init__(self, run):\n        pass\n",
     "a base class"),
    ("def act(run):\n    return {}\nraise RuntimeError('no')\n", "a raise"),
    ("def act(run) -> Missing:\n    return {}\n", "an evaluated annotation"),
])
def test_what_reading_cannot_settle_is_imported(tmp_path, source, why) -> None:
    name = f"static_case_{abs(hash(why)) % 10**8}"
    (tmp_path / f"{name}.py").write_text(source)
    description = tmp_path / "m.hgd"
    description.write_text("")
    assert bind_static.read(f"{name}:act", str(description), 1, {}) is None, why


def test_a_declarative_module_beside_the_description_is_read(tmp_path) -> None:
    (tmp_path / "static_beside.py").write_text(
        '"""doc"""\nfrom __future__ import annotations\nimport math\nfrom hgdl import batched\n'
        "SCALE = math.pi\nSCALE_TABLE = [1.0]\nSCALE_TABLE.append(2.0)\n\n"
        "@batched\ndef act(batch, *, gain: Unknown = SCALE, limit=2):\n"
        "    return {'ok': gain}\n\n"
        "class World:\n    '''w'''\n    size = 3\n    def __init__(self, *, noise=0.1):\n"
        "        self.noise = noise\n\nif __name__ == '__main__':\n    print(act)\n")
    description = tmp_path / "m.hgd"
    description.write_text("")
    act = bind_static.read("static_beside:act", str(description), 1, {"gain": 2.0})
    assert act is not None and is_batched(act)
    assert list(inspect.signature(act).parameters) == ["batch", "gain", "limit"]
    assert "static_beside" not in sys.modules  # read, not imported
    world = bind_static.read("static_beside:World", str(description), 0, {"noise": 1.0})
    assert world is not None and not is_batched(world)
    # a signature that does not accept the arguments: left to the import (its exact message)
    assert bind_static.read("static_beside:act", str(description), 1, {"gian": 2.0}) is None
    assert bind_static.read("static_beside:World", str(description), 0, {"x": 1.0}) is None
    # the deferred callable imports the real one on first use
    sys.path.append(str(tmp_path))
    try:
        assert act.resolve() is importlib.import_module("static_beside").act
        assert world(noise=0.5).noise == 0.5
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("static_beside", None)


def test_a_reading_is_cached_per_file_and_redone_when_the_file_changes(tmp_path,
                                                                       monkeypatch) -> None:
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path / "cache"))
    module = tmp_path / "static_cached.py"
    module.write_text("def act(run, *, gain=1.0):\n    return {}\n")
    description = tmp_path / "m.hgd"
    description.write_text("")
    monkeypatch.setattr(bind_static, "_MODULES", {})
    assert bind_static.read("static_cached:act", str(description), 1, {"gain": 2.0}) is not None
    assert len(list((tmp_path / "cache" / "sources").iterdir())) == 1

    def no_parsing(*args: object, **kwargs: object) -> None:
        raise AssertionError("parsed again")

    monkeypatch.setattr(bind_static, "_MODULES", {})
    monkeypatch.setattr(bind_static.ast, "parse", no_parsing)
    assert bind_static.read("static_cached:act", str(description), 1, {"gain": 2.0}) is not None
    monkeypatch.undo()
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path / "cache"))
    module.write_text("def act(run, *, gain=1.0, limit):\n    return {}\n")  # now needs limit
    monkeypatch.setattr(bind_static, "_MODULES", {})
    assert bind_static.read("static_cached:act", str(description), 1, {"gain": 2.0}) is None
    assert bind_static.read("static_cached:act", str(description), 1,
                            {"gain": 2.0, "limit": 1.0}) is not None
