"""Build stage: Lark parse tree -> :mod:`hgdl.language.syntax` dataclasses with spans.

:class:`Builder`'s method names are the grammar's rule names; each takes a node's position
(``meta``) and its built children.  :func:`build` applies it to a Lark tree through Lark's
non-recursive transformer (``Transformer_NonRecursive``), so no input can exhaust Python's
stack; :func:`parse_document` applies it at each reduction of :mod:`hgdl.language.lalr`, which
parses a valid description without Lark, and comes back to ``build(parse(text))`` for
everything else (the same document; every error in Lark's path's words).
"""

from __future__ import annotations

import functools
import re
from typing import TYPE_CHECKING, Any

from hgdl.errors import HgdlError, HgdlSyntaxError, Span
from hgdl.language import expressions as ex
from hgdl.language import syntax as sx
from hgdl.language.parse import parse
from hgdl.language.units import UnitRef

if TYPE_CHECKING:
    import lark
    from lark import Token

__all__ = ["Builder", "build", "parse_document"]


def _unquote(token: Token | None) -> str:
    if token is None:
        return ""
    return re.sub(r"\\(.)", r"\1", str(token)[1:-1])


class Builder:
    """Turns each rule of ``hgd.lark`` into its syntax dataclass."""

    def __init__(self, text: str, filename: str) -> None:
        self.text = text
        self.file = filename

    # ------------------------------------------------------------------ helpers
    def _span(self, meta: Any) -> Span:
        if getattr(meta, "empty", True):
            return Span(self.file, 1, 1)
        return Span(self.file, meta.line, meta.column, meta.end_line, meta.end_column)

    def _tspan(self, token: Token) -> Span:
        return Span(self.file, token.line or 1, token.column or 1, token.end_line, token.end_column)

    def _name(self, token: Token | None) -> sx.Name | None:
        return None if token is None else sx.Name(str(token), self._tspan(token))

    def _names(self, tokens: list[Any]) -> tuple[sx.Name, ...]:
        return tuple(sx.Name(str(t), self._tspan(t)) for t in tokens if t is not None)

    def _source(self, meta: Any) -> str:
        return self.text[meta.start_pos : meta.end_pos]

    # ------------------------------------------------------------------ document
    def start(self, meta: Any, children: list[Any]) -> sx.Document:
        header, *items = children
        return sx.Document(self.file, header, tuple(items))

    def header(self, meta: Any, c: list[Any]) -> sx.Header:
        return sx.Header(self._name(c[0]), _unquote(c[1]), self._span(meta))  # type: ignore[arg-type]

    def outcomes(self, meta: Any, c: list[Any]) -> sx.Outcomes:
        return sx.Outcomes(self._name(c[0]), self._span(meta))  # type: ignore[arg-type]

    def world(self, meta: Any, c: list[Any]) -> sx.ImportRef:
        return sx.ImportRef(None if c[0] is None else str(c[0]), c[1] or (), self._span(meta))

    implementation = world

    def arguments(self, meta: Any, c: list[Any]) -> tuple[sx.Argument, ...]:
        return tuple(a for a in c if a is not None)

    def named_argument(self, meta: Any, c: list[Any]) -> sx.Argument:
        return sx.Argument(self._name(c[0]), c[1], self._span(meta))  # type: ignore[arg-type]

    def passed_parameter(self, meta: Any, c: list[Any]) -> sx.Argument:
        return sx.Argument(self._name(c[0]), None, self._span(meta))  # type: ignore[arg-type]

    # ------------------------------------------------------------------ environment
    def environment(self, meta: Any, c: list[Any]) -> sx.Environment:
        return sx.Environment(tuple(c), self._span(meta))

    def variable(self, meta: Any, c: list[Any]) -> sx.Variable:
        return sx.Variable(self._name(c[0]), c[1], self._name(c[2]), self._span(meta))  # type: ignore[arg-type]

    def name_list(self, meta: Any, c: list[Any]) -> tuple[sx.Name, ...]:
        return self._names(c)

    def schedule(self, meta: Any, c: list[Any]) -> sx.Schedule:
        return sx.Schedule(tuple(c), self._span(meta))

    def switch(self, meta: Any, c: list[Any]) -> sx.Switch:
        return sx.Switch(c[0], tuple(c[1:]), self._span(meta))

    def assignment(self, meta: Any, c: list[Any]) -> sx.Assignment:
        return sx.Assignment(self._name(c[0]), self._name(c[1]), self._span(meta))  # type: ignore[arg-type]

    def chain(self, meta: Any, c: list[Any]) -> sx.ChainDecl:
        rows = tuple(r for r in c[1:] if r is not None)
        return sx.ChainDecl(self._name(c[0]), rows, self._span(meta))  # type: ignore[arg-type]

    def chain_row(self, meta: Any, c: list[Any]) -> sx.ChainRow:
        return sx.ChainRow(self._name(c[0]), tuple(c[1:]), self._span(meta))  # type: ignore[arg-type]

    def observed(self, meta: Any, c: list[Any]) -> sx.Observed:
        return sx.Observed(self._name(c[0]), self._span(meta))  # type: ignore[arg-type]

    def initial(self, meta: Any, c: list[Any]) -> sx.Initial:
        return sx.Initial(tuple(c), self._span(meta))

    def sensor(self, meta: Any, c: list[Any]) -> sx.Sensor:
        rows = tuple(r for r in c[2:-2] if r is not None)
        model = c[-2]
        return sx.Sensor(self._name(c[0]), self._name(c[1]), rows, model is not None,  # type: ignore[arg-type]
                         None if model is None else model or None, self._span(meta), c[-1])

    def sensor_act(self, meta: Any, c: list[Any]) -> sx.Name | None:
        return self._name(c[0])

    def sensor_filter(self, meta: Any, c: list[Any]) -> tuple[sx.ChainRow, ...]:
        return tuple(r for r in c if r is not None)

    def monitor(self, meta: Any, c: list[Any]) -> sx.Monitor:
        ref = sx.ImportRef(str(c[2]), c[3] or (), self._tspan(c[2]))
        return sx.Monitor(self._name(c[0]), self._name(c[1]), ref, self._span(meta),  # type: ignore[arg-type]
                          c[4])

    def monitor_classify(self, meta: Any, c: list[Any]) -> sx.ImportRef:
        return sx.ImportRef(str(c[0]), c[1] or (), self._tspan(c[0]))

    def estimate(self, meta: Any, c: list[Any]) -> sx.Estimate:
        return sx.Estimate(self._name(c[0]), self._name(c[1]), self._span(meta))  # type: ignore[arg-type]

    def subset_estimate(self, meta: Any, c: list[Any]) -> sx.SubsetEstimate:
        return sx.SubsetEstimate(self._name(c[0]), self._name(c[1]), self._name(c[2]),  # type: ignore[arg-type]
                                 self._span(meta))

    # ------------------------------------------------------------------ learning, simulation
    def _settings(self, c: list[Any]) -> tuple[sx.Setting, ...]:
        out: list[sx.Setting] = []
        for item in c:
            out.extend(item if isinstance(item, tuple) else (item,))
        return tuple(out)

    def learning(self, meta: Any, c: list[Any]) -> sx.Learning:
        return sx.Learning(self._settings(c), self._span(meta))

    def setting(self, meta: Any, c: list[Any]) -> sx.Setting:
        value = c[1] if isinstance(c[1], sx.Number) else self._name(c[1])
        return sx.Setting(str(c[0]), value, self._span(meta))  # type: ignore[arg-type]

    def setting_key(self, meta: Any, c: list[Any]) -> str:
        return str(c[0])

    forgetting_key = simulation_key = scheme_key = setting_key

    def scheme_setting(self, meta: Any, c: list[Any]) -> sx.Setting:
        params = tuple(p for p in c[2:] if p is not None)
        name = self._name(c[1])
        assert name is not None
        return sx.Setting(str(c[0]), name, self._span(meta), params)

    def detect(self, meta: Any, c: list[Any]) -> sx.Setting:
        *params, restart = c[1:]
        found = tuple(p for p in params if p is not None)
        if restart is not None:
            found += (sx.Setting("restart", self._name(restart), self._tspan(restart)),)  # type: ignore[arg-type]
        name = self._name(c[0])
        assert name is not None
        return sx.Setting("detect", name, self._span(meta), found)

    def scheme_parameter(self, meta: Any, c: list[Any]) -> sx.Setting:
        return sx.Setting(str(c[0]), c[1], self._span(meta))

    def forgetting(self, meta: Any, c: list[Any]) -> tuple[sx.Setting, ...]:
        return tuple(c)

    def forgetting_item(self, meta: Any, c: list[Any]) -> sx.Setting:
        return sx.Setting(f"forgetting.{c[0]}", c[1], self._span(meta))

    def simulation(self, meta: Any, c: list[Any]) -> sx.Simulation:
        return sx.Simulation(tuple(c), self._span(meta))

    def simulation_item(self, meta: Any, c: list[Any]) -> sx.Setting:
        return sx.Setting(str(c[0]), c[1], self._span(meta))

    # ------------------------------------------------------------------ events
    def event(self, meta: Any, c: list[Any]) -> sx.Event:
        return sx.Event(self._name(c[0]), self._name(c[1]), _unquote(c[2]), tuple(c[3:]),  # type: ignore[arg-type]
                        self._span(meta))

    def sees(self, meta: Any, c: list[Any]) -> sx.Sees:
        return sx.Sees(self._names(c), self._span(meta))

    def outputs(self, meta: Any, c: list[Any]) -> sx.Outputs:
        return sx.Outputs(tuple(o for o in c if o is not None), self._span(meta))

    def output(self, meta: Any, c: list[Any]) -> sx.Output:
        return sx.Output(self._name(c[0]), c[1], self._span(meta))  # type: ignore[arg-type]

    def spec(self, meta: Any, c: list[Any]) -> sx.Spec:
        source = self._source(meta)
        source = " ".join(re.sub(r"#[^\n]*", "", source[len("spec"):]).split())
        return sx.Spec(c[0], source, self._span(meta))

    def on_failure(self, meta: Any, c: list[Any]) -> sx.OnFailure:
        return sx.OnFailure(self._name(c[0]), self._span(meta))  # type: ignore[arg-type]

    # ------------------------------------------------------------------ algorithms
    def algorithm(self, meta: Any, c: list[Any]) -> sx.Algorithm:
        return sx.Algorithm(self._name(c[0]), _unquote(c[1]), tuple(c[2:]), self._span(meta))  # type: ignore[arg-type]

    def parameters(self, meta: Any, c: list[Any]) -> sx.Parameters:
        return sx.Parameters(tuple(p for p in c if p is not None), self._span(meta))

    def parameter(self, meta: Any, c: list[Any]) -> sx.Parameter:
        return sx.Parameter(self._name(c[0]), c[1], c[2], self._span(meta))  # type: ignore[arg-type]

    def cost(self, meta: Any, c: list[Any]) -> sx.Cost:
        return sx.Cost(c[0], self._span(meta))

    def reliability_all(self, meta: Any, c: list[Any]) -> sx.Reliability:
        return sx.Reliability(c[0], None, self._span(meta))

    def reliability_table(self, meta: Any, c: list[Any]) -> sx.Reliability:
        return sx.Reliability(None, tuple(e for e in c if e is not None), self._span(meta))

    def table_entry(self, meta: Any, c: list[Any]) -> sx.TableEntry:
        return sx.TableEntry(c[0], c[1], self._span(meta))

    def state_key(self, meta: Any, c: list[Any]) -> tuple[sx.Name, ...]:
        return self._names(c)

    def prior(self, meta: Any, c: list[Any]) -> sx.Prior:
        return sx.Prior(c[0], c[1], self._span(meta))

    def probability(self, meta: Any, c: list[Any]) -> sx.Probability:
        return sx.Probability(c[0], self._span(meta))

    def normalize(self, meta: Any, c: list[Any]) -> sx.Normalize:
        return sx.Normalize(self._names(c), self._span(meta))

    # ------------------------------------------------------------------ commands, scenarios
    def command(self, meta: Any, c: list[Any]) -> sx.Command:
        return sx.Command(self._name(c[0]), _unquote(c[1]), tuple(c[2:]), self._span(meta))  # type: ignore[arg-type]

    def production(self, meta: Any, c: list[Any]) -> sx.Production:
        return sx.Production(self._name(c[0]), c[1], c[2], self._span(meta))  # type: ignore[arg-type]

    def consequent(self, meta: Any, c: list[Any]) -> tuple[sx.Name, ...]:
        return self._names(c)

    def start_symbol(self, meta: Any, c: list[Any]) -> sx.StartSymbol:
        return sx.StartSymbol(self._name(c[0]), self._span(meta))  # type: ignore[arg-type]

    def bound(self, meta: Any, c: list[Any]) -> sx.Bound:
        return sx.Bound(c[0], self._span(meta))

    def subset_learning(self, meta: Any, c: list[Any]) -> sx.SubsetLearning:
        span = self._span(meta)
        return sx.SubsetLearning(self._name(c[0]), sx.Learning(self._settings(c[1:]), span), span)  # type: ignore[arg-type]

    def scenario(self, meta: Any, c: list[Any]) -> sx.Scenario:
        return sx.Scenario(self._name(c[0]), _unquote(c[1]), tuple(c[2:]), self._span(meta))  # type: ignore[arg-type]

    # ------------------------------------------------------------------ numbers and units
    # ------------------------------------------------------------------ command process
    def commands(self, meta: Any, c: list[Any]) -> sx.CommandProcess:
        return sx.CommandProcess(tuple(c), self._span(meta))

    def issue_fixed(self, meta: Any, c: list[Any]) -> sx.Issue:
        return sx.Issue(self._name(c[0]), (), (), self._span(meta))

    def issue_distribution(self, meta: Any, c: list[Any]) -> sx.Issue:
        return sx.Issue(None, tuple(c), (), self._span(meta))

    def issue_when(self, meta: Any, c: list[Any]) -> sx.Issue:
        weights = tuple(w for w in c if isinstance(w, tuple))
        when = tuple(a for a in c if isinstance(a, sx.Assignment))
        return sx.Issue(None, weights, when, self._span(meta))

    def weight(self, meta: Any, c: list[Any]) -> tuple[sx.Name, sx.Number]:
        return (self._name(c[0]), c[1])  # type: ignore[return-value]

    def command_schedule(self, meta: Any, c: list[Any]) -> sx.CommandSchedule:
        return sx.CommandSchedule(tuple(c), self._span(meta))

    def command_switch(self, meta: Any, c: list[Any]) -> sx.CommandSwitch:
        return sx.CommandSwitch(c[0], self._name(c[1]), self._span(meta))  # type: ignore[arg-type]

    def features(self, meta: Any, c: list[Any]) -> sx.Features:
        return sx.Features(tuple(o for o in c if o is not None), self._span(meta))

    def trigger(self, meta: Any, c: list[Any]) -> sx.Trigger:
        source = self._source(meta)
        source = " ".join(re.sub(r"#[^\n]*", "", source.split("when", 1)[1]).split())
        return sx.Trigger(self._name(c[0]), c[1], source, self._span(meta))  # type: ignore[arg-type]

    def signed(self, meta: Any, c: list[Any]) -> sx.Number:
        text = "".join(str(t) for t in c)
        return sx.Number(float(text), text, self._span(meta))

    def unit(self, meta: Any, c: list[Any]) -> UnitRef:
        if isinstance(c[0], UnitRef):
            return c[0]
        return UnitRef((c[0],), self._source(meta), self._span(meta))

    def bracket_unit(self, meta: Any, c: list[Any]) -> UnitRef:
        return c[0]

    def unit_product(self, meta: Any, c: list[Any]) -> UnitRef:
        factors = [c[0]]
        for op, (name, exp) in zip(c[1::2], c[2::2], strict=True):
            factors.append((name, -exp if op == "/" else exp))
        return UnitRef(tuple(factors), self._source(meta), self._span(meta))

    def unit_op(self, meta: Any, c: list[Any]) -> str:
        return str(c[0])

    def unit_factor(self, meta: Any, c: list[Any]) -> tuple[str, int]:
        return (str(c[0]), 1 if c[1] is None else c[1])

    def unit_one(self, meta: Any, c: list[Any]) -> tuple[str, int]:
        if str(c[0]) != "1":
            raise HgdlSyntaxError(f"a unit cannot contain the number {c[0]} (only 1, as in "
                                  "[1/s])", self._tspan(c[0]))
        return ("1", 1)

    def unit_exponent(self, meta: Any, c: list[Any]) -> int:
        return int("".join(str(t) for t in c))

    # ------------------------------------------------------------------ expressions
    def or_(self, meta: Any, c: list[Any]) -> ex.Logic:
        return ex.Logic("or", c[0], c[1], self._span(meta))

    def and_(self, meta: Any, c: list[Any]) -> ex.Logic:
        return ex.Logic("and", c[0], c[1], self._span(meta))

    def not_(self, meta: Any, c: list[Any]) -> ex.Not:
        return ex.Not(c[0], self._span(meta))

    def compare(self, meta: Any, c: list[Any]) -> ex.Compare:
        return ex.Compare(tuple(c[1::2]), tuple(c[0::2]), self._span(meta))

    def compare_op(self, meta: Any, c: list[Any]) -> str:
        return str(c[0])

    def add(self, meta: Any, c: list[Any]) -> ex.Binary:
        return ex.Binary("+", c[0], c[1], self._span(meta))

    def sub(self, meta: Any, c: list[Any]) -> ex.Binary:
        return ex.Binary("-", c[0], c[1], self._span(meta))

    def mul(self, meta: Any, c: list[Any]) -> ex.Binary:
        return ex.Binary("*", c[0], c[1], self._span(meta))

    def div(self, meta: Any, c: list[Any]) -> ex.Binary:
        return ex.Binary("/", c[0], c[1], self._span(meta))

    def power(self, meta: Any, c: list[Any]) -> ex.Binary:
        return ex.Binary("^", c[0], c[1], self._span(meta))

    def neg(self, meta: Any, c: list[Any]) -> ex.Unary:
        return ex.Unary("-", c[0], self._span(meta))

    def pos(self, meta: Any, c: list[Any]) -> ex.Unary:
        return ex.Unary("+", c[0], self._span(meta))

    def quantity(self, meta: Any, c: list[Any]) -> ex.Num:
        return ex.Num(float(c[0]), c[1], self._span(meta))

    def number(self, meta: Any, c: list[Any]) -> ex.Num:
        return ex.Num(float(c[0]), None, self._span(meta))

    def name(self, meta: Any, c: list[Any]) -> ex.Ref:
        return ex.Ref(str(c[0]), self._span(meta))

    def call(self, meta: Any, c: list[Any]) -> ex.Call:
        return ex.Call(str(c[0]), tuple(a for a in c[1:] if a is not None), self._span(meta))


@functools.cache
def _transformer() -> type[Builder]:
    """:class:`Builder` as a Lark transformer (its rule methods receive ``meta`` first)."""
    from lark import Transformer_NonRecursive, v_args

    def __init__(self: Any, text: str, filename: str) -> None:
        Builder.__init__(self, text, filename)
        Transformer_NonRecursive.__init__(self, visit_tokens=False)

    # the rule methods in the class itself: v_args wraps only those (not inherited ones)
    rules = {name: f for name, f in vars(Builder).items()
             if not name.startswith("_") and callable(f)}
    transformer = type("Transformer", (Builder, Transformer_NonRecursive),
                       {**rules, "__init__": __init__})
    return v_args(meta=True)(transformer)  # type: ignore[return-value]


def build(tree: lark.Tree, text: str, filename: str = "<string>") -> sx.Document:
    """Turn a parse tree of ``text`` into a :class:`~hgdl.language.syntax.Document`.

    Raises:
        HgdlSyntaxError: a construct the grammar accepts but the language does not (a number
            other than 1 inside a unit).
    """
    from lark.exceptions import VisitError

    transformer = _transformer()(text, filename)
    try:
        return transformer.transform(tree)  # type: ignore[attr-defined,no-any-return]
    except VisitError as exc:
        if isinstance(exc.orig_exc, HgdlError):
            raise exc.orig_exc from None
        raise


def parse_document(text: str, filename: str = "<string>") -> sx.Document:
    """:func:`~hgdl.language.parse.parse` then :func:`build` - without Lark when the text is a
    valid description (:mod:`hgdl.language.lalr`; the same document)."""
    from hgdl.language.collector import paused
    from hgdl.language.lalr import document

    with paused():
        built = document(text, filename, Builder(text, filename))
    if built is not None:
        return built  # type: ignore[no-any-return]
    return build(parse(text, filename), text, filename)
