"""The README's example machine stays valid, and describes examples/inspection.hgd's grammar."""

import re
from pathlib import Path

import hgdl

ROOT = Path(__file__).resolve().parents[1]


def test_readme_machine_checks_and_matches_the_example():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## A machine in a few lines\s+```\n(.*?)```", text, re.S).group(1)
    small = hgdl.loads(block, filename="README.md").model
    full = hgdl.load(ROOT / "examples" / "inspection.hgd").model
    assert [(p.premise, p.events, p.next) for p in small.productions] == [
        (p.premise, p.events, p.next) for p in full.productions
    ]
    assert {e.name: [(a.name, a.cost, dict(a.reliability)) for a in e.algorithms]
            for e in small.events} == {
        e.name: [(a.name, a.cost, dict(a.reliability)) for a in e.algorithms] for e in full.events
    }
