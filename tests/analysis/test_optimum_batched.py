"""The optimum's per-event and per-production values computed for many at once have the bits of
the former one-at-a-time code (kept here as the reference) on every example, scenario and
generated machine, productions of 8 or more events (numpy's pairwise summation) included."""

import importlib
import sys
from pathlib import Path

import numpy as np
import pytest

from hgdl.errors import HgdlError
from hgdl.model.bind import bind_text
from hgdl.theory import entropy as H
from hgdl.theory import estimators as est

from .test_state_optimum import _models

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
import generated  # noqa: E402

opt = importlib.import_module("hgdl.analysis.optimum")  # the module (the package exports the
og = importlib.import_module("hgdl.analysis.optimum_grammar")  # function of the same name)


def _shares_one_by_one(events, reliabilities):
    shares, entropies = [], []
    for event, r in zip(events, reliabilities, strict=True):
        c = np.array([a.cost for a in event.algorithms], dtype=float)
        p0 = np.array([a.probability for a in event.algorithms], dtype=float)
        j = est.cost_function(r, c)
        p_opt = og.optimal_shares(j)
        shares.append((c, p0, j, p_opt))
        entropies.append((float(H.event_entropy(p0, r)), float(H.event_entropy(p_opt, r))))
    return shares, entropies


def _own_event_values_one_by_one(values):
    r_ev, c_ev, h_ev = [], [], []
    for vals in values:
        r_ev.append((float(np.prod([v.initial_reliability for v in vals])),
                     float(np.prod([v.reliability for v in vals]))))
        c_ev.append((float(sum(v.initial_cost for v in vals)), float(sum(v.cost for v in vals))))
        h_ev.append((float(H.production_entropy([v.entropy_initial for v in vals])),
                     float(H.production_entropy([v.entropy_optimal for v in vals]))))
    return r_ev, c_ev, h_ev


def _generated():
    yield "wide-12x3", lambda: bind_text(generated.wide(12, 3))  # one production of 12 events
    yield "many-40", lambda: bind_text(generated.many_events(40))
    yield "variables-9", lambda: bind_text(generated.state_variables(9))


def _cases():
    for name, make in [*_models(), *_generated()]:
        for scenario in [None, *(s.name for s in make().scenarios)]:
            yield pytest.param(make, scenario, id=f"{name}-{scenario}")


def _records(model, scenario):
    """Every record of the whole optimum, as text (repr tells -0.0 from 0.0; nan is 'nan')."""
    return repr(opt.optimum(model, scenario=scenario))


@pytest.mark.parametrize(("make", "scenario"), list(_cases()))
def test_batched_values_have_the_one_by_one_bits(make, scenario, monkeypatch):
    model = make()
    try:
        batched = _records(model, scenario)
    except HgdlError:
        return  # reliabilities unknown without estimates: nothing computed either way
    monkeypatch.setattr(opt, "_event_shares", _shares_one_by_one)
    monkeypatch.setattr(og, "_own_event_values", _own_event_values_one_by_one)
    assert _records(model, scenario) == batched


def test_a_long_production_sums_pairwise_as_its_list_does():
    """12 event entropies: np.sum of the row is numpy's pairwise sum of the list (not in order)."""
    rng = np.random.default_rng(3)
    rows = rng.random((50, 12))
    np.testing.assert_array_equal(
        H.production_entropy(rows), [H.production_entropy(list(r)) for r in rows])
    assert any(float(np.sum(r)) != sum(r.tolist()) for r in rows)  # the orders do differ
