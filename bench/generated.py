"""Generated machine descriptions for the benchmarks (``bench/bench_all.py``).

Each function returns the text of a table-driven ``.hgd`` description (no implementations, so
only hgdl's own cost is measured):

* :func:`markov_machine` - 7 events over one 2-valued state variable that follows a Markov
  chain; every event sees it (the "7-event, 2-Markov-state machine" of the speed figures);
* :func:`state_variables` - ``n`` binary state variables, event ``e_i`` sees only ``v_i``;
* :func:`recursive` - ``S -> e0 S | e0`` with a recursion ``bound`` (and the probability of
  going on);
* :func:`wide` - ``events`` events of ``algorithms`` algorithms each, one task of all events;
* :func:`many_events` - ``events`` events, one production per event.

Run on its own to print one: ``.venv/bin/python bench/generated.py markov``.
"""

from __future__ import annotations

import sys

__all__ = ["markov_machine", "state_variables", "recursive", "wide", "many_events"]


def _algorithms(count: int, table: str | None = None, first: float = 0.55) -> list[str]:
    lines = []
    step = min(0.05, 0.8 / max(count - 1, 1))  # costs stay in [0, 1] however many there are
    for j in range(count):
        reliability = round(first + 0.4 * j / max(count - 1, 1), 4)
        cost = round(0.1 + step * j, 4)
        body = table.format(r=reliability, q=round(1.3 - reliability, 4)) if table else reliability
        lines.append(f"    algorithm a{j} {{ cost {cost}  reliability {body} }}")
    return lines


def markov_machine(runs: int = 1000, iterations: int = 600) -> str:
    """7 events, every one seeing the 2-state Markov variable ``s``; 3 tasks of 2-4 events."""
    out = [
        "machine markov7 \"7 events over a 2-state Markov environment\"",
        "environment {",
        "    s in {a, b} = a",
        "    chain s { a: [0.98, 0.02], b: [0.05, 0.95] }",
        "    observed no",
        "}",
        f"simulation {{ runs {runs}  iterations {iterations}  seed 0 }}",
    ]
    for i in range(7):
        out.append(f"event e{i} {{")
        out.append("    sees s")
        out += _algorithms(2 + i % 2, "{{ a: {r}, b: {q} }}")
        out.append("}")
    out += [
        "command c {",
        "    S -> e0 A  [0.5]",
        "    S -> e1 A  [0.5]",
        "    A -> e2 e3 B",
        "    A -> e4 B",
        "    B -> e5",
        "    B -> e6",
        "}",
    ]
    return "\n".join(out) + "\n"


def state_variables(n: int, runs: int = 10, iterations: int = 50) -> str:
    """``n`` binary state variables ``v_i``; event ``e_i`` sees only ``v_i``; one task of all."""
    out = ["machine variables", "environment {"]
    out += [f"    v{i} in {{x, y}} = x" for i in range(n)]
    out += ["    observed no", "}"]
    out.append(f"simulation {{ runs {runs}  iterations {iterations}  seed 0 }}")
    for i in range(n):
        out += [f"event e{i} {{", f"    sees v{i}"]
        out += _algorithms(2, "{{ x: {r}, y: {q} }}")
        out.append("}")
    out += ["command c {", "    S -> " + " ".join(f"e{i}" for i in range(n)), "}"]
    return "\n".join(out) + "\n"


def recursive(bound: int, runs: int = 10, iterations: int = 50, stay: float = 0.5) -> str:
    """``S -> e0 S [stay] | e0 [1 - stay]`` with ``bound`` (tasks of about ``1 / (1 - stay)``
    events at first: 2 for the default, 100 for ``stay`` 0.99, past the 64 steps whose
    uniforms every task run's row holds)."""
    out = [
        "machine recursive",
        f"simulation {{ runs {runs}  iterations {iterations}  seed 0 }}",
        "event e0 {",
        *_algorithms(2),
        "}",
        "command c {",
        f"    S -> e0 S  [{stay}]",
        f"    S -> e0    [{round(1 - stay, 10)}]",
        f"    bound {bound}",
        "}",
    ]
    return "\n".join(out) + "\n"


def wide(events: int, algorithms: int, runs: int = 10, iterations: int = 50) -> str:
    """``events`` events of ``algorithms`` algorithms each; the one task runs them all."""
    out = ["machine wide", f"simulation {{ runs {runs}  iterations {iterations}  seed 0 }}"]
    for i in range(events):
        out += [f"event e{i} {{", *_algorithms(algorithms), "}"]
    out += ["command c {", "    S -> " + " ".join(f"e{i}" for i in range(events)), "}"]
    return "\n".join(out) + "\n"


def many_events(events: int, runs: int = 10, iterations: int = 50) -> str:
    """``events`` events of 2 algorithms; production i is ``S -> e_i`` (equal probabilities)."""
    out = ["machine many", f"simulation {{ runs {runs}  iterations {iterations}  seed 0 }}"]
    for i in range(events):
        out += [f"event e{i} {{", *_algorithms(2), "}"]
    out += ["command c {", *[f"    S -> e{i}" for i in range(events)], "}"]
    return "\n".join(out) + "\n"


def main() -> None:
    kinds = {
        "markov": lambda: markov_machine(),
        "variables": lambda: state_variables(12),
        "recursive": lambda: recursive(10000),
        "wide": lambda: wide(100, 200),
        "many": lambda: many_events(10000),
    }
    if len(sys.argv) != 2 or sys.argv[1] not in kinds:
        sys.exit(f"usage: generated.py {{{','.join(kinds)}}}")
    sys.stdout.write(kinds[sys.argv[1]]())


if __name__ == "__main__":
    main()
