"""Completion: the keywords and names valid at the cursor.

The context is read from the text before the cursor with a small tokenizer (comments and texts
skipped, braces matched), not from the parse tree, because the line being typed is usually not
well formed yet.  The open blocks give the keywords (an algorithm's items inside ``algorithm``),
the words just before the cursor give the names (state variables after ``sees``, events and the
command's nonterminals after ``->``, the event's outputs in a ``spec``, ...).  Names come from
the :class:`~hgdl.lsp.index.Index` of the last text that parsed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from hgdl.lsp.index import Index, Key
from hgdl.model.observation import ACTS

__all__ = ["Candidate", "complete", "KEYWORDS"]

#: Items of each block (and of the top level, "").
BLOCK_KEYWORDS: dict[str, tuple[str, ...]] = {
    "": ("outcomes", "world", "environment", "learning", "simulation", "event", "normalize",
         "command", "commands", "scenario"),
    "commands": ("issue", "schedule", "features", "trigger"),
    "environment": ("schedule", "chain", "observed", "initial", "sensor", "monitor", "estimate"),
    "schedule": ("at",),
    "learning": ("reinforcement", "forgetting", "acceleration", "priors", "empty_reliability",
                 "scheme", "detect"),
    "forgetting": ("reliability", "algorithm", "production"),
    "simulation": ("runs", "iterations", "seed"),
    "event": ("sees", "outputs", "spec", "on", "learning", "algorithm", "estimate"),
    "algorithm": ("parameters", "cost", "reliability", "implementation", "prior", "probability"),
    "command": ("start", "bound", "learning", "estimate"),
    "scenario": ("simulation", "learning", "environment", "outcomes"),
}

#: Every keyword of the language (names that completion offers as keywords; not new names).
KEYWORDS = frozenset({"machine", "in", "confidence", "failure", "over", "and", "or", "not",
                      "of", "filter", "by", "from", "restart", "classify", "when", "act"}
                     | {k for ks in BLOCK_KEYWORDS.values() for k in ks})

#: The values a setting takes.
CHOICES: dict[str, tuple[str, ...]] = {
    "outcomes": ("implementation", "table"),
    "observed": ("yes", "no"),
    "reinforcement": ("indirect", "direct"),
    "acceleration": ("fu", "none"),
    "priors": ("yes", "no"),
    "scheme": ("thesis", "lri", "lrp", "pursuit", "ucb1", "thompson"),
    "failure": ("continue", "abort"),
    "on": ("failure",),
    "normalize": ("cost",),
    "detect": ("page_hinkley", "cusum"),
    "restart": ("estimates", "all"),
}

FUNCTIONS = ("abs", "sqrt", "min", "max", "exp", "log", "sin", "cos", "tan")

_TOKEN = re.compile(r'#[^\n]*|"(?:[^"\\\n]|\\.)*"?|->|[A-Za-z_][A-Za-z0-9_]*|\d[\w.]*|\n|\S')
_BLOCK_WORDS = set(BLOCK_KEYWORDS) | {"outputs", "parameters", "reliability", "chain", "in"}


@dataclass(frozen=True)
class Candidate:
    """One completion: the text, its kind (``keyword``, ``event``, ...) and a detail line."""

    label: str
    kind: str
    detail: str = ""


@dataclass
class _Block:
    kind: str
    name: str = ""


def _blocks_and_line(text: str) -> tuple[list[_Block], list[str]]:
    """The blocks open at the end of ``text`` and the words of its current statement line."""
    stack: list[_Block] = []
    line: list[str] = []
    for m in _TOKEN.finditer(text):
        tok = m.group()
        if tok.startswith("#") or tok.startswith('"'):
            continue
        if tok == "\n":
            line = []
            continue
        if tok == "{":
            stack.append(_opened(line))
            line = []
        elif tok == "}":
            if stack:
                stack.pop()
            line = []
        else:
            line.append(tok)
    return stack, line


def _opened(words: list[str]) -> _Block:
    """The block a '{' opens, from the words before it on its line."""
    for i, w in enumerate(words):
        if w in _BLOCK_WORDS:
            after = [x for x in words[i + 1:] if re.match(r"[A-Za-z_]", x)]
            name = after[0] if after else ""
            if w == "learning" and name:
                return _Block("learning", name)  # a subset's learning
            return _Block(w, name)
    return _Block("?")


def _names(index: Index, kind: str, scope: str = "") -> list[Candidate]:
    return [Candidate(n, kind) for n in index.names(kind, scope)]


def _outputs(index: Index, event: str) -> list[Candidate]:
    from hgdl.language import syntax as sx

    symbol = index.symbols.get(Key("event", "", event))
    out: list[Candidate] = []
    if symbol is not None and isinstance(symbol.item, sx.Event):
        for item in symbol.item.items:
            if isinstance(item, sx.Outputs):
                out += [Candidate(o.name.text, "output") for o in item.outputs]
    return out


def _parameters(index: Index, event: str, algorithm: str) -> list[Candidate]:
    from hgdl.language import syntax as sx

    symbol = index.symbols.get(Key("algorithm", event, algorithm))
    out: list[Candidate] = []
    if symbol is not None and isinstance(symbol.item, sx.Algorithm):
        for item in symbol.item.items:
            if isinstance(item, sx.Parameters):
                out += [Candidate(p.name.text, "parameter") for p in item.parameters]
    return out


def _keywords(block: str) -> list[Candidate]:
    return [Candidate(k, "keyword") for k in BLOCK_KEYWORDS.get(block, ())]


def _expression(words: list[str], names: list[Candidate]) -> list[Candidate]:
    ops = [Candidate(w, "keyword") for w in ("and", "or", "not")]
    return names + [Candidate(f, "function") for f in FUNCTIONS] + ops


def complete(text_before: str, index: Index, has_header: bool) -> list[Candidate]:
    """The candidates at the end of ``text_before`` (the text up to the cursor).

    The word being typed (letters right before the cursor) is left out of the context; the
    client filters the candidates by it.
    """
    current = re.sub(r'"(?:[^"\\\n]|\\.)*"', "", text_before[text_before.rfind("\n") + 1:])
    if "#" in current or '"' in current:
        return []  # in a comment or a text
    text_before = re.sub(r"[A-Za-z_][A-Za-z0-9_]*$", "", text_before)
    stack, words = _blocks_and_line(text_before)
    block = stack[-1] if stack else _Block("")
    event = next((b.name for b in reversed(stack) if b.kind == "event"), "")
    algorithm = next((b.name for b in reversed(stack) if b.kind == "algorithm"), "")
    command = next((b.name for b in reversed(stack) if b.kind == "command"), "")
    last = words[-1] if words else ""
    first = words[0] if words else ""
    if last in CHOICES and (last != "normalize" or not stack):
        return [Candidate(c, "value") for c in CHOICES[last]]
    if words[-2:] == ["act", "by"]:  # a filtered sensor's decision (docs/state.md)
        return [Candidate(c, "value") for c in ACTS]
    if first == "estimate" and block.kind != "command" and len(words) in (1, 3):
        return _names(index, "variable") if len(words) == 1 else (
            _names(index, "estimator") if last == "by" else [])
    if not stack:
        if not has_header and not words:
            return [Candidate("machine", "keyword")]
        if first == "normalize":
            return ([Candidate("over", "keyword")] if last == "cost"
                    else _names(index, "event") if len(words) >= 3 else [])
        return _keywords("") if not words else []
    if first == "sees" or last in ("chain", "initial") or (
            block.kind == "schedule" and (last in (":", ",") or first == "initial")):
        return _names(index, "variable")
    if block.kind == "command":
        nonterminals = _names(index, "nonterminal", command)
        if "->" in words:
            return _names(index, "event") + nonterminals
        if last in ("start", "learning"):
            return nonterminals
        return _keywords("command") + nonterminals if not words else []
    if first == "spec" and event:
        return _expression(words, _outputs(index, event))
    if first == "cost" and block.kind == "algorithm":
        return _expression(words, _parameters(index, event, algorithm))
    if first == "prior" and len(words) >= 2:
        return [Candidate("confidence", "keyword")]
    if block.kind == "environment" and stack and len(stack) > 1 and not words:
        return _keywords("environment")
    if block.kind == "environment" and not words:
        return [c for c in _keywords("environment") if c.label != "initial"]
    if not words:
        return _keywords(block.kind)
    return []
