"""The language's LALR tables and contextual-lexer data, as plain values cached on disk.

Lark builds the parser of ``hgd.lark`` (:func:`hgdl.language.parse.parser`); this module reads
off everything :mod:`hgdl.language.lalr` needs to parse a description the same way without
importing Lark: the parse table, each rule's tree shaping (``?rule`` inlining, ``_rule``
splicing, filtered tokens, ``[x]`` placeholders, aliases) and, for every parser state, the
terminals its contextual lexer tries in Lark's order with the keywords folded into ``NAME``.

The values are marshalled into ``<cache>/grammar/hgd-<crc>-lark<version>-<python>.marshal``
(the cache directory of :mod:`hgdl.native`: ``$HGDL_CACHE_DIR``, else ``~/.cache/hgdl``),
written atomically through :mod:`hgdl.files`.  The file holds the grammar's whole text and
Lark's version; an entry whose text, version or format differs from this process's is ignored
and rebuilt (one Lark build, about a second, once per grammar and Lark version).  When the
cache cannot be written the tables are still used for this process.

Only the standard library is imported here (Lark only to build missing tables).
"""

from __future__ import annotations

import marshal
import os
import re
import sys
import zlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pathlib import Path

__all__ = ["FORMAT", "Tables", "cache_file", "generate", "lark_version", "load"]

#: Version of the layout below (part of the check of a cached entry).
FORMAT = 1

#: The tables: a dict of plain values (see :func:`generate` for the keys).
Tables = dict[str, Any]

_LOADED: dict[str, Tables | None] = {}


def lark_version() -> str | None:
    """The installed Lark's version, read from its package file without importing it."""
    import importlib.util

    try:
        spec = importlib.util.find_spec("lark")
    except (ImportError, ValueError):  # pragma: no cover - a broken installation
        return None
    if spec is None or spec.origin is None or not os.path.isfile(spec.origin):
        return None
    try:
        with open(spec.origin, encoding="utf-8") as f:
            found = re.search(r"""^__version__\s*(?::\s*str\s*)?=\s*["']([^"']+)["']""", f.read(),
                              re.MULTILINE)
    except (OSError, UnicodeDecodeError):  # pragma: no cover
        return None
    return found.group(1) if found else None


def cache_file(grammar: str, version: str) -> Path:
    """Where the tables of ``grammar`` built by Lark ``version`` are cached."""
    from pathlib import Path

    return Path(_cache_path(grammar, version))


def _cache_path(grammar: str, version: str) -> str:
    from hgdl.files import cache_folder  # (OSError, NoCacheFolder, without a home directory)

    crc = zlib.crc32(grammar.encode("utf-8"))
    tag = sys.implementation.cache_tag or "python"
    return os.path.join(cache_folder(), "grammar", f"hgd-{crc:08x}-lark{version}-{tag}.marshal")


def load(grammar: str) -> Tables | None:
    """The tables of ``grammar`` (cached on disk; built with Lark when missing), or None when
    they cannot be had (Lark's version unknown, or a grammar feature :mod:`~hgdl.language.lalr`
    does not reproduce): the caller then parses with Lark."""
    if grammar in _LOADED:
        return _LOADED[grammar]
    version = lark_version()
    tables: Tables | None = None
    if version is not None:
        try:
            path: str | None = _cache_path(grammar, version)
        except OSError:  # no home directory: no cache
            path = None
        tables = None if path is None else _read(path, grammar, version)
        if tables is None:
            tables = generate(grammar)
            if tables is not None and tables["lark"] == version and path is not None:
                _write(path, tables)
    _LOADED[grammar] = tables
    return tables


def _read(path: str, grammar: str, version: str) -> Tables | None:
    try:
        with open(path, "rb") as f:
            data = marshal.loads(f.read())
    except (OSError, EOFError, ValueError, TypeError):
        return None
    if (not isinstance(data, dict) or data.get("format") != FORMAT
            or data.get("grammar") != grammar or data.get("lark") != version):
        return None
    return data


def _write(path: str, tables: Tables) -> None:
    from hgdl.errors import HgdlError
    from hgdl.files import atomic_path

    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            f.write(marshal.dumps(tables))
    except (OSError, ValueError, HgdlError):  # an unwritable cache: the tables serve this run
        pass


def generate(grammar: str) -> Tables | None:
    """Build the parser of ``grammar`` with Lark and read off its tables (None when the
    grammar uses a feature :mod:`hgdl.language.lalr` does not reproduce).

    Keys: ``format``, ``grammar``, ``lark`` (its version); ``start``/``end`` (parser states);
    ``actions``: per state, terminal or rule name -> next state (shift, >= 0) or ``-1 - r``
    (reduce by rule ``r``); ``rules``: per rule ``(origin, size, name, expand1, include,
    append_none)`` with ``include`` None (children kept as they are) or a tuple of
    ``(index, splice, nones_before)``; ``lexer_of``: per state, its lexer's index;
    ``lexers``: per lexer the terminal names in the order tried, and its keywords
    (terminal -> {text it matched: the keyword terminal it becomes}, e.g. ``NAME`` ->
    ``event``); ``strings``: terminal -> literal text;
    ``patterns``: terminal -> regular expression; ``ignore``; ``newline``: terminals whose
    match may hold a newline (Lark's own test, so that line numbers agree).
    """
    import lark
    from lark.lexer import PatternStr, UnlessCallback
    from lark.parse_tree_builder import (
        ChildFilterLALR,
        ChildFilterLALR_NoPlaceholders,
        maybe_create_child_filter,
    )
    from lark.parsers.lalr_analysis import Shift

    from hgdl.language.parse import lark_parser

    parser = lark_parser(grammar)
    frontend = parser.parser
    options = parser.options
    if (options.lexer_callbacks or options.postlex is not None or options.regex
            or options.ambiguity != "auto" or options.tree_class is not None
            or options.propagate_positions is not True or not options.maybe_placeholders
            or frontend.lexer_conf.g_regex_flags or frontend.lexer_conf.use_bytes):
        return None
    table = frontend.parser._parse_table
    rules = list(frontend.parser.parser.callbacks)
    index = {rule: i for i, rule in enumerate(rules)}
    out_rules = []
    for rule in rules:
        opts = rule.options
        if opts.template_source is not None:
            return None
        chooser = maybe_create_child_filter(rule.expansion, opts.keep_all_tokens, False,
                                            opts.empty_indices)
        include: tuple[tuple[int, bool, int], ...] | None
        append_none = 0
        if chooser is None:
            include = None
        elif chooser.func is ChildFilterLALR:
            include = tuple((i, bool(x), n) for i, x, n in chooser.args[0])
            append_none = chooser.args[1]
        elif chooser.func is ChildFilterLALR_NoPlaceholders:
            include = tuple((i, bool(x), 0) for i, x in chooser.args[0])
        else:  # pragma: no cover - another Lark
            return None
        out_rules.append((rule.origin.name, len(rule.expansion), rule.alias or rule.origin.name,
                          bool(opts.expand1 and not rule.alias), include, append_none))
    actions = []
    for state in range(len(table.states)):
        row = {}
        for symbol, (action, arg) in table.states[state].items():
            row[symbol] = arg if action is Shift else -1 - index[arg]
        actions.append(row)
    contextual = frontend.lexer
    lexers: list[tuple[tuple[str, ...], dict[str, dict[str, str]]]] = []
    seen: dict[int, int] = {}
    lexer_of = []
    strings: dict[str, str] = {}
    patterns: dict[str, str] = {}
    for state in range(len(table.states)):
        basic = contextual.lexers[state]
        if id(basic) not in seen:
            scanner = basic.scanner  # builds it (and its keyword callbacks)
            keywords: dict[str, dict[str, str]] = {}
            for name, callback in basic.callback.items():
                if not isinstance(callback, UnlessCallback):
                    return None
                folded = keywords.setdefault(name, {})
                for terminal in callback.scanner.terminals:
                    if not isinstance(terminal.pattern, PatternStr) or terminal.pattern.flags:
                        return None
                    folded.setdefault(terminal.pattern.value, terminal.name)
            seen[id(basic)] = len(lexers)
            lexers.append((tuple(t.name for t in scanner.terminals), keywords))
            for terminal in scanner.terminals:
                pattern = terminal.pattern
                if isinstance(pattern, PatternStr) and not pattern.flags:
                    strings[terminal.name] = pattern.value
                else:
                    patterns[terminal.name] = pattern.to_regexp()
        lexer_of.append(seen[id(basic)])
    root = contextual.root_lexer
    return _plain({
        "format": FORMAT,
        "grammar": grammar,
        "lark": lark.__version__,
        "start": table.start_states["start"],
        "end": table.end_states["start"],
        "actions": actions,
        "rules": out_rules,
        "lexer_of": lexer_of,
        "lexers": lexers,
        "strings": strings,
        "patterns": patterns,
        "ignore": tuple(sorted(root.ignore_types)),
        "newline": tuple(sorted(root.newline_types)),
    })


def _plain(value: Any) -> Any:
    """``value`` with every string made a plain ``str``: a Lark that built its grammar afresh
    (no cache of its own yet) names rules and terminals with its ``Token``, a ``str`` subclass
    that :mod:`marshal` cannot write."""
    if isinstance(value, str):
        return str(value)
    if isinstance(value, dict):
        return {_plain(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return type(value)(_plain(v) for v in value)
    return value
