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
uc = importlib.import_module("hgdl.analysis.unconditional")


def _shares_one_by_one(events, reliabilities):
    shares, entropies, means = [], [], []
    for event, r in zip(events, reliabilities, strict=True):
        c = np.array([a.cost for a in event.algorithms], dtype=float)
        p0 = np.array([a.probability for a in event.algorithms], dtype=float)
        j = est.cost_function(r, c)
        p_opt = og.optimal_shares(j)
        shares.append((c, p0, j, p_opt))
        entropies.append((float(H.event_entropy(p0, r)), float(H.event_entropy(p_opt, r))))
        r_opt, c_opt = float(p_opt @ r), float(p_opt @ c)
        means.append((r_opt, c_opt, float(est.cost_function(r_opt, c_opt)), float(p0 @ r),
                      float(p0 @ c)))
    return shares, entropies, means


def _task_values_one_by_one(derivations, row, width, first, laid, columns):
    """The former loop: each task's values from its own gathered columns."""
    r_col, r0_col, c_col, h0_col, h1_col, p0_col, p1_col = columns
    tasks, r0_list = [], []
    for events, used in derivations:
        us = row[np.array(used, dtype=np.intp)]
        n_ev = width[us]
        ends = np.cumsum(n_ev)
        ev = laid[np.repeat(first[us] - (ends - n_ev), n_ev) + np.arange(len(events))]
        r = float(np.prod(r_col[ev]))
        c = float(sum(c_col[ev].tolist()))
        r0_list.append(float(np.prod(r0_col[ev])))
        tasks.append(opt.TaskValue(
            events=events, productions=used, reliability=r, cost=c, cost_function=1.0 - r + c,
            initial_probability=float(np.prod(p0_col[us])),
            optimal_probability=float(np.prod(p1_col[us])),
            entropy_initial=float(H.task_entropy(h0_col[ev])),
            entropy_optimal=float(H.task_entropy(h1_col[ev]))))
    return tasks, r0_list


def _own_event_values_one_by_one(values):
    r_ev, c_ev, h_ev = [], [], []
    for vals in values:
        r_ev.append((float(np.prod([v.initial_reliability for v in vals])),
                     float(np.prod([v.reliability for v in vals]))))
        c_ev.append((float(sum(v.initial_cost for v in vals)), float(sum(v.cost for v in vals))))
        h_ev.append((float(H.production_entropy([v.entropy_initial for v in vals])),
                     float(H.production_entropy([v.entropy_optimal for v in vals]))))
    return r_ev, c_ev, h_ev


def _event_entropies_one_by_one(machine, event_rows, env, iterations):
    """The former loop: each event's terms from its own (states, algorithms) arrays."""
    from hgdl.model.states import occupancy

    events, by_event = {}, {}
    for ev in event_rows:
        by_event.setdefault(ev.event, []).append(ev)
    for name, rows in by_event.items():
        px_map = occupancy(env, iterations, machine.event(name).sees)
        px = np.array([px_map[r.key] for r in rows])
        pair = []
        for which in ("initial", "optimal"):
            p = np.array([[(a.initial_probability if which == "initial"
                            else a.optimal_probability) for a in r.algorithms] for r in rows])
            rel = np.array([[a.reliability for a in r.algorithms] for r in rows])
            pair.append(float(sum(H.event_entropy_terms(px, p, rel))))
        events[name] = pair
    return events


def _generated():
    yield "wide-12x3", lambda: bind_text(generated.wide(12, 3))  # one production of 12 events
    yield "many-40", lambda: bind_text(generated.many_events(40))
    yield "variables-9", lambda: bind_text(generated.state_variables(9))
    yield "recursive-300", lambda: bind_text(generated.recursive(300))  # tasks of 1-300 events
    yield "recursive-40-0.9", lambda: bind_text(generated.recursive(40, stay=0.9))
    yield "tasks-of-many-shapes", lambda: bind_text(_shapes())


def _shapes():
    """Tasks of 0 to 13 events through 1 to 3 productions, costs of every sign of zero."""
    out = ["machine shapes", "simulation { runs 2  iterations 5  seed 0 }"]
    for i in range(13):
        cost = ("-0.0", "0.0", "0.25", "1e-17")[i % 4]
        out += [f"event e{i} {{", f"    algorithm a {{ cost {cost}  reliability 0.{i + 3} }}",
                f"    algorithm b {{ cost 0.{i + 1}  reliability 0.9 }}", "}"]
    out += ["command c {", "    S -> e0 A", "    S -> e1 e2 e3 e4 e5 e6 e7 e8 e9 A", "    S -> A",
            "    A -> e10 e11 e12 e0 e1 e2 e3 e4 B", "    A -> e5 B", "    A -> B", "    B -> e9",
            "    B ->", "}"]
    return "\n".join(out) + "\n"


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
    monkeypatch.setattr(opt, "_task_values", _task_values_one_by_one)
    monkeypatch.setattr(uc, "_event_entropies", _event_entropies_one_by_one)
    assert _records(model, scenario) == batched


def test_the_rows_dot_products_are_each_rows_own():
    """Stacked (1, n) @ (n, 1) products have the bits of each contiguous row's 1-D product
    (BLAS ddot), at every length; a strided row's 1-D product is numpy's own loop, which
    ``dot_rows`` does not copy (it makes the rows contiguous first)."""
    from hgdl.theory.sums import dot_rows

    rng = np.random.default_rng(5)
    for n in [*range(0, 20), 31, 64, 129, 300]:
        p, r = rng.random((40, n)), rng.random((40, n))
        p[::3] /= np.maximum(p[::3].sum(axis=1, keepdims=True), 1e-300)
        np.testing.assert_array_equal(dot_rows(p, r), [p[i] @ r[i] for i in range(40)])
        np.testing.assert_array_equal(dot_rows(p[:, ::-1], r), [p[i, ::-1].copy() @ r[i]
                                                                for i in range(40)])


def test_a_long_production_sums_pairwise_as_its_list_does():
    """12 event entropies: np.sum of the row is numpy's pairwise sum of the list (not in order)."""
    rng = np.random.default_rng(3)
    rows = rng.random((50, 12))
    np.testing.assert_array_equal(
        H.production_entropy(rows), [H.production_entropy(list(r)) for r in rows])
    assert any(float(np.sum(r)) != sum(r.tolist()) for r in rows)  # the orders do differ
