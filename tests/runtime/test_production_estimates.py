"""The productions' R and C (5.3)-(5.5) of the top automata taken a chunk at a time have the
bits of the whole stage at once, on every example and scenario (direct, indirect and empty
productions) and on a machine with many macro-states."""

import sys
from pathlib import Path

import numpy as np
import pytest

from hgdl.model import cost
from hgdl.model.bind import analyze_file, bind_text
from hgdl.runtime import hlsa
from hgdl.runtime.program import compile_machine

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
import generated  # noqa: E402

MODELS = [*sorted((ROOT / "examples").glob("*.hgd")), ROOT / "tests/models/good/robot.hgd"]


def _cases():
    for path in MODELS:
        model = analyze_file(path)
        for scenario in [None, *(s.name for s in model.scenarios)]:
            yield pytest.param(lambda p=path: analyze_file(p), scenario,
                               id=f"{path.stem}-{scenario}")
    yield pytest.param(lambda: bind_text(generated.state_variables(6)), None, id="variables-6")


@pytest.mark.parametrize(("make", "scenario"), list(_cases()))
@pytest.mark.parametrize("per_chunk", [1, 2, 3])
def test_chunks_give_the_whole_stages_bits(make, scenario, per_chunk, monkeypatch):
    """Chunks of 1, 2 and 3 top automata (the byte budget set to that many automata's
    gathers); a stage of no more automata than a chunk has nothing to split."""
    program = compile_machine(make(), scenario)
    automata, k, length = program.top_event_automata.shape
    if per_chunk >= automata:
        pytest.skip(f"{automata} top automata: one chunk of {per_chunk} is the whole stage")
    rng = np.random.default_rng(11)
    lead = (3, 4)
    r_e = rng.random(lead + (program.bottom.size,))
    c_e = rng.random(lead + (program.bottom.size,))
    own = rng.random(lead + (program.top.size, program.top.width))
    whole = hlsa.production_estimates_of(program, r_e, c_e, own)
    monkeypatch.setattr(cost, "GATHER_BYTES", per_chunk * 12 * k * length * 8)
    chunked = hlsa.production_estimates_of(program, r_e, c_e, own)
    for a, b in zip(whole, chunked, strict=True):
        assert a.shape == b.shape == lead + (program.top.size, program.top.width)
        assert a.tobytes() == b.tobytes()
