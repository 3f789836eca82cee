"""The production, algorithm and event entries of a results JSON, written one entry at a time.

A wide machine's ``hgdl.results/1`` document lists one entry per automaton and action (65,536
production entries at 16 binary state variables, each with four mean series and a spread of
six), and its entries' series are slices of a few wide arrays.  Such a list is given to
:func:`hgdl.runtime.json_text.dump` as a :class:`~hgdl.runtime.json_text.Entries`: each entry
is made when the writer reaches it, as one :class:`~hgdl.runtime.json_text.Text` (the text
``json.dumps(..., indent=1)`` gives it at its level), so the entries are never all held.
:class:`Column` makes the series' texts a chunk of entries at a time: the chunk's series are
compared bit for bit, and each distinct one is rounded (:func:`hgdl.runtime.json_series.
rounded`, ``round(x, 12)`` exactly) and written once (:func:`hgdl.runtime.json_floats.
series_texts`) - the automata never visited repeat the same probability, spread and samples.
Equal bits give equal text, so the document's bytes are those of :meth:`Results.to_dict`
written by ``json.dumps(..., indent=1)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl.runtime import spread as spr
from hgdl.runtime.json_floats import series_texts
from hgdl.runtime.json_series import rounded
from hgdl.runtime.json_text import Entries, Text, dumps_at, object_text

if TYPE_CHECKING:
    from hgdl.runtime.results import Results

__all__ = ["CHUNK", "Column", "algorithm_entries", "event_entries", "production_entries"]

#: entries whose series are made at once (the texts held are those of one chunk)
CHUNK = 2048
#: the indentation of the results JSON (Results.to_json)
_INDENT = 1
#: the level of an entry (document, its list of entries, the entry)
_ENTRY = 2


class Column:
    """The series ``values[:, *index[j]]`` of entries j = 0, 1, ... as JSON text at ``level``.

    ``values`` has the iterations first; ``index`` holds one integer array per further axis
    (entries,).  :meth:`text` is asked for the entries in order; the texts of a chunk of
    :data:`CHUNK` entries are made when its first is asked for.
    """

    def __init__(self, values: np.ndarray, index: tuple[np.ndarray, ...], level: int) -> None:
        self.values, self.index, self.level = values, index, level
        self._start = self._stop = 0
        self._texts: list[Text] = []
        self._which: list[int] = []

    def text(self, entry: int) -> Text:
        if not self._start <= entry < self._stop:
            self._make(entry - entry % CHUNK)
        return self._texts[self._which[entry - self._start]]

    def _make(self, start: int) -> None:
        stop = min(start + CHUNK, len(self.index[0]))
        where: tuple[Any, ...] = (slice(None), *(i[start:stop] for i in self.index))
        picked = self.values[where]
        rows = np.ascontiguousarray(np.asarray(picked, dtype=np.float64).T)  # one series a row
        if rows.shape[1]:  # the distinct series, bit for bit
            keys = rows.view(np.dtype((np.void, rows.shape[1] * 8))).reshape(-1)
            _, firsts, which = np.unique(keys, return_index=True, return_inverse=True)
        else:  # no task run completed: every series is the empty one
            firsts, which = np.zeros(1, dtype=np.intp), np.zeros(len(rows), dtype=np.intp)
        self._texts = list(map(Text, series_texts(rounded(rows[firsts]), self.level, _INDENT)))
        self._which, self._start, self._stop = which.reshape(-1).tolist(), start, stop


def _spread_columns(results: Results, name: str, index: tuple[np.ndarray, ...],
                    ) -> tuple[list[tuple[str, Column]], list[Column]]:
    """The columns of ``name``'s ``probability_spread`` (by key) and ``probability_samples``
    (by sample run) at the entries' ``index``, when gathered."""
    from hgdl.runtime.results_io import quantile_key

    spread, samples = results.spread.get(name), results.samples.get(name)
    keyed: list[tuple[str, Column]] = []
    if spread is not None:
        keyed.append(("std", Column(spread.std, index, _ENTRY + 2)))
        keyed += [(quantile_key(q), Column(spread.quantiles[i], index, _ENTRY + 2))
                  for i, q in enumerate(spr.QUANTILES)]
    runs = ([Column(samples[:, r], index, _ENTRY + 2) for r in range(samples.shape[1])]
            if samples is not None else [])
    return keyed, runs


def _spread_fields(entry: list[tuple[str, Any]], j: int, keyed: list[tuple[str, Column]],
                   runs: list[Column], sampled: bool) -> None:
    if keyed:
        entry.append(("probability_spread",
                      object_text([(key, column.text(j)) for key, column in keyed], _ENTRY + 1,
                                  _INDENT)))
    if sampled:
        entry.append(("probability_samples", [column.text(j) for column in runs]))


def production_entries(results: Results) -> Entries:
    """The ``productions`` of :meth:`Results.to_dict` with the fields of
    :func:`hgdl.runtime.results_io.add_fields`."""
    prog, means = results.program, results.means
    heads, automata, slots, owners = [], [], [], []
    for pid, prod in enumerate(results.machine.productions):
        pairs = prog.production_automata(pid)
        heads.append((("id", pid), ("command", prod.command), ("premise", prod.premise),
                      ("events", Text(dumps_at(list(prod.events), _ENTRY + 1, _INDENT))),
                      ("next", prod.next)))
        automata += [a for a, _ in pairs]
        slots += [k for _, k in pairs]
        owners += [pid] * len(pairs)
    index = (np.array(automata, dtype=np.intp), np.array(slots, dtype=np.intp))
    columns = [(key, Column(means[name], index, _ENTRY + 1)) for key, name in (
        ("probability", "production_probability"),
        ("cost_function", "production_cost_function"),
        ("reliability", "production_reliability"), ("cost", "production_cost"))]
    visited = results.visited("top").tolist()
    labels = prog.top.state_labels
    keyed, runs = _spread_columns(results, "production_probability", index)
    sampled = "production_probability" in results.samples

    def make(j: int) -> Text:
        a = automata[j]
        entry = [*heads[owners[j]], ("state", labels[a])]
        entry += [(key, column.text(j)) for key, column in columns]
        entry.append(("visited", bool(visited[a])))
        _spread_fields(entry, j, keyed, runs, sampled)
        return object_text(entry, _ENTRY, _INDENT)

    return Entries(len(automata), make)


def algorithm_entries(results: Results) -> Entries:
    """The ``algorithms`` of :meth:`Results.to_dict` with the fields of
    :func:`hgdl.runtime.results_io.add_fields`."""
    prog, means, machine = results.program, results.means, results.machine
    automata, slots, fixed = [], [], []
    observations = results.final["algorithm_observations"].sum(axis=0)
    for a, name in enumerate(prog.bottom.names):
        e_idx = machine.event_index[name]
        for j, alg in enumerate(machine.events[e_idx].algorithms):
            automata.append(a)
            slots.append(j)
            fixed.append((name, alg.name, alg.cost, int(results.invalid[e_idx, j]),
                          int(observations[a, j])))
    index = (np.array(automata, dtype=np.intp), np.array(slots, dtype=np.intp))
    columns = [(key, Column(means[name], index, _ENTRY + 1)) for key, name in (
        ("probability", "algorithm_probability"), ("cost_function", "algorithm_cost_function"),
        ("reliability", "algorithm_reliability"))]
    visited = results.visited("bottom").tolist()
    labels = prog.bottom.state_labels
    keyed, runs = _spread_columns(results, "algorithm_probability", index)
    sampled = "algorithm_probability" in results.samples

    def make(j: int) -> Text:
        a = automata[j]
        event, algorithm, cost, invalid, executions = fixed[j]
        entry: list[tuple[str, Any]] = [("event", event), ("algorithm", algorithm),
                                        ("state", labels[a]), ("cost", cost)]
        entry += [(key, column.text(j)) for key, column in columns]
        entry += [("invalid_outputs", invalid), ("executions", executions),
                  ("visited", bool(visited[a]))]
        _spread_fields(entry, j, keyed, runs, sampled)
        return object_text(entry, _ENTRY, _INDENT)

    return Entries(len(automata), make)


def event_entries(results: Results) -> Entries:
    """The ``events`` of :meth:`Results.to_dict` with their ``visited`` field."""
    prog, means = results.program, results.means
    names = prog.bottom.names
    index = (np.arange(len(names), dtype=np.intp),)
    columns = [(key, Column(means[name], index, _ENTRY + 1)) for key, name in (
        ("reliability", "event_reliability"), ("cost", "event_cost"),
        ("entropy", "event_entropy"))]
    visited = results.visited("bottom").tolist()
    labels = prog.bottom.state_labels

    def make(a: int) -> Text:
        entry: list[tuple[str, Any]] = [("event", names[a]), ("state", labels[a])]
        entry += [(key, column.text(a)) for key, column in columns]
        entry.append(("visited", bool(visited[a])))
        return object_text(entry, _ENTRY, _INDENT)

    return Entries(len(names), make)
