"""The parse without Lark (:mod:`hgdl.language.lalr`) gives Lark's document or steps aside."""

from __future__ import annotations

import marshal
import random
import subprocess
import sys
from pathlib import Path

import pytest

from hgdl.errors import HgdlError
from hgdl.language import lalr, parse_document
from hgdl.language import tables as tb
from hgdl.language.build import Builder, build
from hgdl.language.parse import MAX_DEPTH, grammar_text, parse

ROOT = Path(__file__).resolve().parents[2]
FILES = sorted([*ROOT.glob("examples/*.hgd"), *ROOT.glob("tests/**/*.hgd"),
                *ROOT.glob("bench/*.hgd")])


def _fast(text: str, name: str = "f.hgd") -> object:
    return lalr.document(text, name, Builder(text, name))


def _reference(text: str, name: str = "f.hgd") -> object:
    try:
        return build(parse(text, name), text, name)
    except HgdlError as exc:
        return exc


def _agree(text: str) -> str:
    """'same' (both built the document, equal with equal spans), 'error' (the fast path
    stepped aside and Lark's path raised); anything else fails."""
    fast, reference = _fast(text), _reference(text)
    if fast is None:
        assert isinstance(reference, HgdlError), "stepped aside from a valid description"
        return "error"
    assert not isinstance(reference, HgdlError), f"built a document Lark rejects: {reference}"
    assert fast == reference
    assert repr(fast) == repr(reference)  # also: no token object of either parser inside
    return "same"


def test_every_description_of_the_repository() -> None:
    assert len(FILES) > 50
    outcomes = [_agree(p.read_text(encoding="utf-8", errors="replace")) for p in FILES]
    assert outcomes.count("same") > len(FILES) // 2 and "error" in outcomes
    for path in ROOT.glob("examples/*.hgd"):
        assert _agree(path.read_text(encoding="utf-8")) == "same"


def test_mutated_descriptions_agree() -> None:
    """Deleted, inserted and doubled pieces of the examples: the same document or Lark's error
    (seeded; both outcomes occur)."""
    rng = random.Random(16)
    texts = [p.read_text(encoding="utf-8") for p in sorted(ROOT.glob("examples/*.hgd"))]
    pieces = ["{", "}", "(", ")", ",", "event", "e1", "1", "-", " ", "\n", "#", "[", "]", "mm",
              "->", "=", ":", "and", "not", "^", "2", '"x"', "a.b:c", "1e3"]
    seen = []
    for _ in range(150):
        text = rng.choice(texts)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(text))
            j = min(len(text), i + rng.randint(0, 6))
            op = rng.random()
            if op < 0.4:
                text = text[:i] + text[j:]
            elif op < 0.8:
                text = text[:i] + rng.choice(pieces) + text[i:]
            else:
                text = text[:i] + text[i:j] + text[i:j] + text[j:]
        seen.append(_agree(text))
    assert "same" in seen and "error" in seen


MINIMAL = 'machine m\nevent e1 {{ outputs {{ y }} spec {spec} algorithm a {{ cost 0.1 }} }}\n'


def test_positions_follow_lark_through_inlined_rules() -> None:
    # parentheses, units, unary signs, calls: inlined ?rules whose containers differ
    for spec in ("(y) > 1", "((y + 2 mm) * 3) <= -(4 [m/s])", "not (y > 1) and y < min(2, 3)",
                 "y ^ -2 > 1e-3 m^2", "y > +1"):
        assert _agree(MINIMAL.format(spec=spec)) == "same"


def test_too_deep_and_builder_errors_are_lark_paths() -> None:
    deep = MINIMAL.format(spec="not " * (MAX_DEPTH + 5) + "y > 1")
    assert _agree(MINIMAL.format(spec="(" * 150 + "y" + ")" * 150 + " > 1")) == "same"
    assert _fast(deep) is None
    with pytest.raises(HgdlError, match="nested too deeply"):
        parse_document(deep, "f.hgd")
    unit = MINIMAL.format(spec="y > 2 [2/s]")
    assert _fast(unit) is None
    with pytest.raises(HgdlError, match="cannot contain the number 2"):
        parse_document(unit, "f.hgd")
    assert _fast("machine m\x00") is None


def test_a_stale_or_broken_cache_entry_is_rebuilt(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(tb, "_LOADED", {})
    grammar = grammar_text()
    version = tb.lark_version()
    assert version is not None
    path = tb.cache_file(grammar, version)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"not marshal data")
    tables = tb.load(grammar)
    assert tables is not None and tables["grammar"] == grammar
    assert marshal.loads(path.read_bytes())["actions"] == tables["actions"]
    stale = dict(tables, grammar=grammar + "\n// changed")
    path.write_bytes(marshal.dumps(stale))
    monkeypatch.setattr(tb, "_LOADED", {})
    assert tb.load(grammar)["grammar"] == grammar  # type: ignore[index]
    assert marshal.loads(path.read_bytes())["grammar"] == grammar


def test_a_machine_without_any_cache_checks_and_writes_one(tmp_path) -> None:
    """A new machine: neither Lark's cache (in the temporary directory) nor hgdl's exists, so
    Lark builds the grammar afresh and names rules with its ``Token``; the tables are written
    with plain strings."""
    import os

    lark_tmp, cache = tmp_path / "tmp", tmp_path / "cache"
    lark_tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(lark_tmp), HGDL_CACHE_DIR=str(cache))
    for _ in range(2):  # the first run builds both caches, the second reads them
        done = subprocess.run([sys.executable, "-m", "hgdl", "check",
                               str(ROOT / "examples" / "furnace.hgd")],
                              capture_output=True, text=True, env=env, timeout=120)
        assert done.returncode == 0, done.stderr
        assert "Traceback" not in done.stderr
    assert list(lark_tmp.iterdir()), "Lark's own cache was not in the fresh directory"
    written = list((cache / "grammar").iterdir())
    assert len(written) == 1
    assert marshal.loads(written[0].read_bytes())["grammar"] == grammar_text()


def test_tables_of_a_fresh_lark_are_plain_and_the_same(monkeypatch) -> None:
    import importlib

    import lark

    parse_module = importlib.import_module("hgdl.language.parse")
    cached = tb.generate(grammar_text())

    def fresh(grammar: str) -> lark.Lark:
        return lark.Lark(grammar, parser="lalr", lexer="contextual", propagate_positions=True,
                         maybe_placeholders=True, cache=False)

    monkeypatch.setattr(parse_module, "lark_parser", fresh)
    built = tb.generate(grammar_text())
    assert built is not None and cached is not None
    assert marshal.loads(marshal.dumps(built)) == built
    assert len(built["actions"]) == len(cached["actions"])  # the numbering of states may differ
    monkeypatch.setattr(tb, "_LOADED", {grammar_text(): built})
    for path in FILES:
        assert _agree(path.read_text(encoding="utf-8")) in ("same", "error"), path


def test_an_unwritable_cache_still_parses(tmp_path, monkeypatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("HGDL_CACHE_DIR", str(blocker / "below"))
    monkeypatch.setattr(tb, "_LOADED", {})
    text = (ROOT / "examples" / "four_algorithms.hgd").read_text(encoding="utf-8")
    assert _fast(text) == _reference(text)


def test_a_valid_description_is_parsed_without_lark() -> None:
    script = ("import sys\nfrom hgdl.language import parse_document\n"
              f"parse_document(open({str(ROOT / 'examples' / 'furnace.hgd')!r}).read())\n"
              "print(any(m == 'lark' or m.startswith('lark.') for m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=ROOT, timeout=60, check=True).stdout
    assert out.strip() == "False"


def test_combined_terminals_give_the_same_document(monkeypatch) -> None:
    """Every lexer state matched by its one alternation from the first token (as long
    descriptions are): the same documents as Lark's path."""
    monkeypatch.setattr(lalr, "COMBINE_AFTER", 1)
    monkeypatch.setattr(lalr, "_COMPILED", {})
    for path in FILES:
        _agree(path.read_text(encoding="utf-8", errors="replace"))
    compiled = next(iter(lalr._COMPILED.values()))
    assert any(lexer.regex is not None for lexer in compiled.lexers)
