"""``check_singles`` reports what ``check_single`` of each kind in turn reports, in that order."""

from __future__ import annotations

import pytest

from hgdl.errors import HgdlSemanticError
from hgdl.language import syntax as sx
from hgdl.model import checks as ck
from hgdl.model.bind import bind_text

TEXT = """machine m
event e1 {
    algorithm a {
        cost 0.1  reliability 0.9  cost 0.2  prior 0.5 confidence 1  reliability 0.8  cost 0.3
        probability 0.5  prior 0.4 confidence 2
    }
    algorithm b { cost 0.2  reliability 0.8 }
}
command c { S -> e1 }
"""
KINDS = ((sx.Parameters, "parameters"), (sx.Cost, "cost"), (sx.Reliability, "reliability"),
         (sx.ImportRef, "implementation"), (sx.Prior, "prior"), (sx.Probability, "probability"))


def test_the_same_items_and_diagnostics_as_one_check_each() -> None:
    from hgdl.language import parse_document

    event = next(i for i in parse_document(TEXT).items if isinstance(i, sx.Event))
    items = next(i for i in event.items if isinstance(i, sx.Algorithm)).items
    one, each = ck.Diagnostics(), ck.Diagnostics()
    found = ck.check_singles(items, KINDS, "algorithm 'e1.a'", one)
    expected = [ck.check_single(items, cls, what, "algorithm 'e1.a'", each)
                for cls, what in KINDS]
    assert found == expected and found[0] is None and found[1] is not None
    assert [str(x) for x in one.items] == [str(x) for x in each.items]
    assert len(one.items) == 4  # two more costs, one more reliability, one more prior


def test_binding_reports_every_duplicate() -> None:
    with pytest.raises(HgdlSemanticError) as caught:
        bind_text(TEXT, "m.hgd")
    messages = [str(d) for d in caught.value.diagnostics]
    assert messages[:4] == [
        "m.hgd:4:36: error: duplicate 'cost' in algorithm 'e1.a' (first at 4:9)",
        "m.hgd:4:70: error: duplicate 'reliability' in algorithm 'e1.a' (first at 4:19)",
        "m.hgd:4:87: error: duplicate 'cost' in algorithm 'e1.a' (first at 4:9)",
        "m.hgd:5:26: error: duplicate 'prior' in algorithm 'e1.a' (first at 4:46)",
    ]
