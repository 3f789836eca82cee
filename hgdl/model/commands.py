"""The command process: how the machine's commands are issued (Def. 5.3.14's Pr{c_i|x}).

At the start of every task run the command issued is, in this order:

1. the command of the first trigger whose condition holds on the world model's features (read
   from its ``features()`` hook before the task run, i.e. after the previous task was applied,
   as the thesis's furnace checks the vision features "after each task is applied", section
   7.1.1);
2. otherwise, with a schedule, the command scheduled for this task run;
3. otherwise one drawn from ``Pr{c|x}``: the first ``issue`` row whose ``when`` holds in the true
   state x, else the row without ``when`` (a fixed ``issue NAME`` is a row with probability 1).

Without a ``commands`` block the machine issues its first command at every task run.
"""

from __future__ import annotations

from collections.abc import Mapping

from hgdl.errors import Span
from hgdl.language.expressions import CompiledSpecification
from hgdl.model.machine import Output
from hgdl.records import frozen


@frozen
class IssueRow:
    """``Pr{c|x}`` for the states where ``when`` holds (all states when it is empty)."""

    probabilities: tuple[float, ...]  # per command, in declaration order
    when: tuple[tuple[str, str], ...] = ()
    span: Span | None = None

    def holds(self, state: Mapping[str, str]) -> bool:
        return all(state.get(v) == x for v, x in self.when)


@frozen
class Trigger:
    """``trigger COMMAND when CONDITION`` over the world's features."""

    command: int
    condition: CompiledSpecification
    source: str
    span: Span | None = None


@frozen
class CommandProcess:
    """How commands are issued (module docstring)."""

    rows: tuple[IssueRow, ...] = (IssueRow((1.0,)),)
    schedule: tuple[tuple[int, int], ...] = ()  # (first task run, command), increasing
    features: tuple[Output, ...] = ()
    triggers: tuple[Trigger, ...] = ()
    span: Span | None = None

    def probabilities(self, state: Mapping[str, str]) -> tuple[float, ...]:
        """``Pr{c|x}`` of the ``issue`` rows in the state ``state`` ({variable: value}); there
        are rows unless a schedule issues the commands."""
        for row in self.rows:
            if row.when and row.holds(state):
                return row.probabilities
        return next(r.probabilities for r in self.rows if not r.when)

    def scheduled(self, iteration: int) -> int | None:
        """The command the schedule issues at task run ``iteration`` (0-based), or None."""
        found = None
        for start, command in self.schedule:
            if iteration >= start:
                found = command
        return found

    def design_probabilities(self, state: Mapping[str, str], iterations: int
                             ) -> tuple[float, ...]:
        """``Pr{c|x}`` for the analysis: the ``issue`` row of ``state``, or under a schedule the
        fraction of the ``iterations`` task runs each command is scheduled.  Triggers depend on
        the plant's run and are not included."""
        if not self.schedule:
            return self.probabilities(state)
        n = max(1, iterations)
        commands = max(c for _, c in self.schedule) + 1
        share = [0.0] * commands
        bounds = [s for s, _ in self.schedule] + [n]
        for (start, c), end in zip(self.schedule, bounds[1:], strict=True):
            share[c] += max(0, min(end, n) - min(start, n)) / n
        return tuple(share)

    @property
    def draws(self) -> bool:
        """Whether any row leaves a choice (then one uniform per task run is drawn)."""
        return not self.schedule and any(
            sum(p > 0.0 for p in r.probabilities) > 1 for r in self.rows)


def fixed(command: int, commands: int) -> CommandProcess:
    """The process that issues ``command`` at every task run."""
    return CommandProcess((IssueRow(tuple(float(i == command) for i in range(commands))),))
