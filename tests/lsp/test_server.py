"""``hgdl lsp`` driven as an editor drives it: a real LSP client over stdio, every wait bounded.

The server runs as ``python -m hgdl lsp`` in a subprocess; :class:`hgdl.lsp.client.LspClient`
frames JSON-RPC messages and fails on a timeout, so a hanging server fails the test.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("pygls")

from hgdl.lsp.client import LspClient, LspError, file_uri  # noqa: E402

#: one worker runs this module (its expensive module fixture is built once)
pytestmark = pytest.mark.xdist_group("lsp_server")

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((REPO / "examples").glob("*.hgd"))
BAD = sorted((REPO / "tests" / "models" / "bad").glob("*.hgd"))
ROBOT = REPO / "examples" / "robot.hgd"


def _env(extra_path: str | None = None) -> dict[str, str]:
    env = dict(os.environ)
    paths = [str(REPO)] + ([extra_path] if extra_path else [])
    env["PYTHONPATH"] = os.pathsep.join(paths + [env.get("PYTHONPATH", "")])
    return env


@pytest.fixture(scope="module")
def client() -> Iterator[LspClient]:
    c = LspClient(env=_env(), cwd=str(REPO))
    c.initialize()
    yield c
    assert c.close() == 0


def _pos(text: str, pattern: str, nth: int = 0, offset: int = 0) -> dict[str, int]:
    """The position of the ``nth`` match of a regex (its group 1 if it has one) + offset."""
    m = list(re.finditer(pattern, text, re.MULTILINE))[nth]
    start = m.start(1) if m.groups() else m.start()
    start += offset
    line = text.count("\n", 0, start)
    return {"line": line, "character": start - (text.rfind("\n", 0, start) + 1)}


def _doc(uri: str) -> dict[str, str]:
    return {"uri": uri}


def _hover(c: LspClient, uri: str, pos: dict[str, int]) -> str:
    result = c.request("textDocument/hover", {"textDocument": _doc(uri), "position": pos})
    return "" if result is None else str(result["contents"]["value"])


_version = iter(range(1000, 10**6))


def _open(c: LspClient, path: Path, text: str | None = None) -> tuple[str, str, list[dict]]:
    """Open a document under a fresh URI; its text and its first diagnostics."""
    text = path.read_text(encoding="utf-8") if text is None else text
    uri = file_uri(path) + f"?v{next(_version)}"
    c.open(uri, text)
    return uri, text, c.diagnostics(uri, 1, timeout=30)


# ----------------------------------------------------------------------------- the editor's path
def test_open_errors_edit_hover_definition_completion_rename(client: LspClient) -> None:
    good = ROBOT.read_text(encoding="utf-8")
    # two problems: an unknown event in a production, an unknown unit in a specification
    text = good.replace("B -> e5        [0.5]", "B -> e6        [0.5]").replace(
        "< 5 mm", "< 5 mmm")
    uri, _, diags = _open(client, ROBOT, text)
    by_message = {d["message"]: d for d in diags}
    unknown = by_message["unknown event 'e6' (did you mean 'e5'?)"]
    assert unknown["severity"] == 1
    assert unknown["range"]["start"] == _pos(text, r"B -> (e6)")
    assert unknown["range"]["end"]["character"] == unknown["range"]["start"]["character"] + 2
    assert any(m.startswith("unknown unit 'mmm'") for m in by_message)

    # fix the event with an incremental one-character edit: the unit error remains
    start = _pos(text, r"B -> e(6)")
    end = dict(start, character=start["character"] + 1)
    client.change(uri, 2, "5", {"start": start, "end": end})
    diags = client.diagnostics(uri, 2)
    assert [d["message"].split(" (")[0] for d in diags] == ["unknown unit 'mmm'"]
    # hover without a machine still names the symbol
    assert "event `e3`" in _hover(client, uri, _pos(text, r"^event (e3)"))
    # fix the unit: no diagnostics at all
    start = _pos(text, r"5 mm(m)")
    end = dict(start, character=start["character"] + 1)
    client.change(uri, 3, "", {"start": start, "end": end})
    assert client.diagnostics(uri, 3) == []

    # hovers with the checked machine
    a11 = _hover(client, uri, _pos(good, r"algorithm (a11)", offset=1))
    assert "normalized cost C = 0.5556" in a11            # Table 7.2
    assert "J at the priors = 1 - R^(0) + C = 1 - 1 + 0.5556 = 0.5556" in a11  # priors no
    e3 = _hover(client, uri, _pos(good, r"^event (e3)"))
    assert "a31" in e3 and "a32" in e3 and "depth_disagreement < 5 mm" in e3
    production = _hover(client, uri, _pos(good, r"^\s+(S) -> A"))
    assert "production 1" in production and "p(0) = 0.5" in production
    lights = _hover(client, uri, _pos(good, r"^\s+(lights) in"))
    assert "{on, off}" in lights and "e3" in lights

    # definition of e3 from its use in a production
    locations = client.request("textDocument/definition", {
        "textDocument": _doc(uri), "position": _pos(good, r"S -> (e3)")})
    assert [loc["range"]["start"] for loc in locations] == [_pos(good, r"^event (e3)")]
    # references of the nonterminal B: two premises, one use, one in 'A -> e4 e1 B'
    refs = client.request("textDocument/references", {
        "textDocument": _doc(uri), "position": _pos(good, r"e1 (B)"),
        "context": {"includeDeclaration": True}})
    assert len(refs) == 3
    # completion after '->' offers events and the command's nonterminals
    pos = _pos(good, r"S -> ()e3 A")
    items = client.request("textDocument/completion", {"textDocument": _doc(uri), "position": pos})
    labels = {i["label"] for i in items["items"]}
    assert {"e1", "e2", "e3", "e4", "e5", "S", "A", "B"} <= labels
    assert "algorithm" not in labels
    # rename e1 everywhere: its declaration, a production, the normalize line
    edit = client.request("textDocument/rename", {
        "textDocument": _doc(uri), "position": _pos(good, r"^event (e1)"), "newName": "move"})
    edits = edit["changes"][uri]
    assert len(edits) == 3 and {e["newText"] for e in edits} == {"move"}
    prepared = client.request("textDocument/prepareRename", {
        "textDocument": _doc(uri), "position": _pos(good, r"^event (e1)")})
    assert prepared["start"] == _pos(good, r"^event (e1)")
    with pytest.raises(LspError):  # a name that would clash
        client.request("textDocument/rename", {
            "textDocument": _doc(uri), "position": _pos(good, r"^event (e1)"), "newName": "e2"})
    symbols = client.request("textDocument/documentSymbol", {"textDocument": _doc(uri)})
    names = [s["name"] for s in symbols]
    assert names[:1] == ["environment"] and "grab_strut" in names and "lights_off" in names
    assert [c["name"] for c in symbols[names.index("e2")]["children"]] == [
        "a21", "a22", "a23", "a24"]


def test_several_syntax_errors_and_navigation_meanwhile(client: LspClient) -> None:
    good = ROBOT.read_text(encoding="utf-8")
    text = (good.replace("spec depth_disagreement < 5 mm", "spec depth_disagreement < < 5 mm")
            .replace("cost kp * kv * 1e-5  ", "cost kp * * kv  ", 1)
            .replace("runs 50", "runs = 50"))
    uri, _, diags = _open(client, ROBOT, text)
    starts = [(d["range"]["start"]["line"], d["range"]["start"]["character"]) for d in diags]
    assert starts == sorted(starts) and len(diags) == 3
    assert all(d["severity"] == 1 for d in diags)
    assert diags[1]["range"]["start"] == _pos(text, r"< (<) 5 mm")
    with pytest.raises(LspError, match="syntax error"):  # uses in broken items would be missed
        client.request("textDocument/rename", {"textDocument": _doc(uri), "newName": "x",
                                               "position": _pos(text, r"^event (e4)")})
    # the unbroken events are still navigable
    use = _pos(text, r"S -> e3 (A)")
    locations = client.request("textDocument/definition", {
        "textDocument": _doc(uri), "position": use})
    assert [loc["range"]["start"] for loc in locations][:1] == [_pos(text, r"^\s+(A) ->")]


# ----------------------------------------------------------------------------- every file
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example(client: LspClient, path: Path) -> None:
    from hgdl.language import syntax as sx
    from hgdl.language.build import parse_document

    uri, text, diags = _open(client, path)
    assert [d for d in diags if d["severity"] == 1] == []
    document = parse_document(text, str(path))
    events = [i for i in document.items if isinstance(i, sx.Event)]
    for event in events:
        pos = {"line": event.name.span.line - 1, "character": event.name.span.column - 1}
        assert f"event `{event.name.text}`" in _hover(client, uri, pos)
        for a in (x for x in event.items if isinstance(x, sx.Algorithm)):
            pos = {"line": a.name.span.line - 1, "character": a.name.span.column - 1}
            hover = _hover(client, uri, pos)
            assert "normalized cost C =" in hover and "J at the priors" in hover
    symbols = client.request("textDocument/documentSymbol", {"textDocument": _doc(uri)})
    assert {e.name.text for e in events} <= {s["name"] for s in symbols}
    end = _pos(text, r"\Z")
    items = client.request("textDocument/completion", {"textDocument": _doc(uri), "position": end})
    assert "event" in {i["label"] for i in items["items"]}


@pytest.fixture(scope="module")
def checked() -> dict[str, list[dict]]:
    """``hgdl check --json``'s diagnostics of every bad fixture (what the server must match)."""
    out = subprocess.run([sys.executable, "-m", "hgdl", "check", "--json", *map(str, BAD)],
                         capture_output=True, text=True, env=_env(), cwd=REPO, timeout=300)
    reports = [json.loads(line) for line in out.stdout.splitlines()]
    return {r["file"]: r["diagnostics"] for r in reports}


@pytest.fixture(scope="module")
def importing_client() -> Iterator[LspClient]:
    c = LspClient(env=_env(), cwd=str(REPO))
    c.initialize({"importImplementations": True})
    yield c
    c.close()


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.name)
def test_bad_fixture_diagnostics_are_those_of_check(importing_client: LspClient,
                                                     checked: dict[str, list[dict]],
                                                     path: Path) -> None:
    """With imports enabled, the server reports exactly what ``hgdl check`` reports, located;
    hover, definition, completion and the outline work on whatever parsed."""
    uri, text, diags = _open(importing_client, path)
    expected = checked[str(path)]
    assert expected, "a bad fixture must have a diagnostic"
    got = [{"severity": "error" if d["severity"] == 1 else "warning",
            "line": d["range"]["start"]["line"] + 1,
            "column": d["range"]["start"]["character"] + 1,
            "message": d["message"]} for d in diags]
    # the server may find further syntax errors after the first (recovery); check stops there
    assert got[:len(expected)] == expected
    _navigate_everywhere(importing_client, uri, text)


def _navigate_everywhere(c: LspClient, uri: str, text: str) -> None:
    """Hover and definition on every name the server indexes, completion, the outline."""
    from hgdl.lsp.analysis import analyze_source
    from hgdl.lsp.index import build_index

    document = analyze_source(text, "x.hgd").document
    if document is not None:
        for occ in build_index(document).occurrences:
            pos = {"line": occ.range[0][0], "character": occ.range[0][1]}
            assert f"`{occ.key.name}`" in _hover(c, uri, pos)
            assert c.request("textDocument/definition", {"textDocument": _doc(uri),
                                                         "position": pos}) is not None
    assert c.request("textDocument/completion", {
        "textDocument": _doc(uri), "position": _pos(text, r"\Z")})["items"] is not None
    assert isinstance(c.request("textDocument/documentSymbol", {"textDocument": _doc(uri)}), list)


def test_bad_fixtures_without_imports_report_no_import_problem(client: LspClient) -> None:
    for path in BAD:
        _, _, diags = _open(client, path)
        for d in diags:
            assert not d["message"].startswith("cannot import"), path.name


# ----------------------------------------------------------------------------- no user code
def test_user_code_runs_only_when_enabled(tmp_path: Path) -> None:
    marker = tmp_path / "imported"
    (tmp_path / "sideeffect_impl.py").write_text(
        f"open({str(marker)!r}, 'w').close()\n"
        "def run(r, **kw):\n    return {'ok': 1}\n", encoding="utf-8")
    text = ("machine m\nevent e1 {\n  outputs { ok }\n  spec ok == 1\n"
            "  algorithm a1 { implementation sideeffect_impl:run() }\n}\n"
            "command c { S -> e1 }\n")
    for enabled in (False, True):
        c = LspClient(env=_env(str(tmp_path)), cwd=str(tmp_path))
        try:
            c.initialize({"importImplementations": enabled})
            c.open(file_uri(tmp_path / "m.hgd"), text)
            assert c.diagnostics(file_uri(tmp_path / "m.hgd"), 1, timeout=30) == []
        finally:
            c.close()
        assert marker.exists() == enabled


def test_the_setting_can_change_while_serving(client: LspClient) -> None:
    path = REPO / "tests" / "models" / "bad" / "import_missing_module.hgd"
    uri, _, diags = _open(client, path)
    assert not any(d["message"].startswith("cannot import") for d in diags)
    client.notify("workspace/didChangeConfiguration",
                  {"settings": {"hgdl": {"importImplementations": True}}})
    try:
        diags = client.diagnostics(uri, 1)
        assert any(d["message"].startswith("cannot import 'no_such_module") for d in diags)
    finally:
        client.notify("workspace/didChangeConfiguration",
                      {"settings": {"hgdl": {"importImplementations": False}}})
    assert not any(d["message"].startswith("cannot import") for d in client.diagnostics(uri, 1))


def test_no_casadi_or_control_imported() -> None:
    """Analysing, indexing and hovering every example imports neither CasADi nor python-control."""
    code = (
        "import sys, glob\n"
        "import hgdl.lsp.server\n"
        "from hgdl.lsp.analysis import analyze_source\n"
        "from hgdl.lsp.index import build_index\n"
        "from hgdl.lsp.hover import hover_text\n"
        "for f in sorted(glob.glob('examples/*.hgd')):\n"
        "    a = analyze_source(open(f).read(), f)\n"
        "    assert a.machine is not None, f\n"
        "    i = build_index(a.document)\n"
        "    for o in i.occurrences: hover_text(o, i, a.machine)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('casadi', 'control')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_env(), cwd=REPO, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


# ----------------------------------------------------------------------------- bad requests
def test_malformed_requests_and_documents_keep_the_server_serving(client: LspClient) -> None:
    uri, text, _ = _open(client, ROBOT)
    alive = _pos(text, r"^event (e3)")

    def still_serving() -> None:
        assert "event `e3`" in _hover(client, uri, alive)

    client.send_raw(b"{this is not json")
    still_serving()
    client.send_raw(json.dumps({"jsonrpc": "2.0", "id": 999001, "method": "textDocument/hover",
                                "params": {"textDocument": {"uri": 5}}}).encode())
    with pytest.raises(LspError):
        client.response(999001)
    still_serving()
    with pytest.raises(LspError):
        client.request("hgdl/noSuchMethod", {})
    still_serving()
    # positions outside the document: an empty result
    for pos in ({"line": 10**6, "character": 0}, {"line": 0, "character": 10**6}):
        assert client.request("textDocument/hover",
                              {"textDocument": _doc(uri), "position": pos}) is None
        assert client.request("textDocument/definition",
                              {"textDocument": _doc(uri), "position": pos}) == []
        assert client.request("textDocument/completion",
                              {"textDocument": _doc(uri), "position": pos})["items"] == []
    # a request about a document that is not open
    assert client.request("textDocument/hover", {"textDocument": _doc("file:///nowhere.hgd"),
                                                 "position": alive}) is None
    still_serving()
    # a binary document and a 5 MB one: one diagnostic each, quickly
    binary_uri = "file:///binary.hgd"
    client.open(binary_uri, "machine m\n" + "\x00\x01\x02\xfe\xff" * 100)
    [binary] = client.diagnostics(binary_uri, 1, timeout=30)
    assert "binary" in binary["message"]
    big_uri = "file:///big.hgd"
    client.open(big_uri, "machine m\n" + ("# padding line of a comment\n" * 190_000))
    [big] = client.diagnostics(big_uri, 1, timeout=60)
    assert "too large" in big["message"]
    # larger than the editor checks as you type, smaller than hgdl check's limit: a warning
    large_uri = "file:///large.hgd"
    client.open(large_uri, "machine m\n" + "event e { algorithm a { reliability 1 } }\n" * 6000)
    [large] = client.diagnostics(large_uri, 1, timeout=30)
    assert large["severity"] == 2 and "too large to check while editing" in large["message"]
    assert client.request("textDocument/hover", {"textDocument": _doc(big_uri),
                                                 "position": {"line": 3, "character": 3}},
                          timeout=30) is None
    still_serving()


# ----------------------------------------------------------------------------- the command
def test_python_m_hgdl_is_hgdl() -> None:
    out = subprocess.run([sys.executable, "-m", "hgdl", "check", str(ROBOT)],
                         capture_output=True, text=True, env=_env(), cwd=REPO, timeout=120)
    assert out.returncode == 0, out.stderr
    out = subprocess.run([sys.executable, "-m", "hgdl"], capture_output=True, text=True,
                         env=_env(), cwd=REPO, timeout=60)
    assert out.returncode == 2


def test_lsp_without_pygls_exits_2_with_the_install_line() -> None:
    code = ("import sys; sys.modules['pygls'] = None; sys.modules['lsprotocol'] = None\n"
            "from hgdl.cli.main import main; sys.exit(main(['lsp']))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_env(), cwd=REPO, timeout=60)
    assert out.returncode == 2
    assert "pip install 'hgdl[lsp]'" in out.stderr
    assert "Traceback" not in out.stderr


def test_positions_are_utf16_code_units(client: LspClient) -> None:
    """LSP counts UTF-16 code units: a character outside the BMP before a name counts twice."""
    text = ("machine m\nevent e1 { algorithm a { reliability 1 } }\ncommand c { S -> e1 }\n"
            'scenario s "\U0001f600 on" { learning { reinforcement indirekt } }\n')
    uri = "file:///utf16.hgd"
    client.open(uri, text)
    [d] = client.diagnostics(uri, 1)
    line = text.splitlines()[3]
    column = line.index("indirekt")  # code points
    assert d["range"]["start"] == {"line": 3, "character": column + 1}
    assert d["range"]["end"] == {"line": 3, "character": column + 1 + len("indirekt")}
    hover = _hover(client, uri, {"line": 3, "character": line.index(" s ") + 1})
    assert "scenario `s`" in hover


def test_estimators_and_classify_paths(client: LspClient) -> None:
    furnace = REPO / "examples" / "furnace.hgd"
    uri, text, diags = _open(client, furnace)
    assert [d for d in diags if d["severity"] == 1] == []
    use = _pos(text, r"estimate fuel by (analyser)")
    locations = client.request("textDocument/definition", {"textDocument": _doc(uri),
                                                           "position": use})
    assert [loc["range"]["start"] for loc in locations] == [_pos(text, r"sensor (analyser)")]
    assert "**sensor `analyser`** of `fuel`" in _hover(client, uri, use)
    edit = client.request("textDocument/rename", {
        "textDocument": _doc(uri), "position": use, "newName": "gas_analyser"})
    assert len(edit["changes"][uri]) == 2  # the declaration and the scenario's estimate
    with pytest.raises(LspError):  # another estimator's name
        client.request("textDocument/rename", {
            "textDocument": _doc(uri), "position": use, "newName": "residuals"})
    path = _pos(text, r"classify (hgdl\.plants)")
    assert "the classifier of monitor `residuals`" in _hover(client, uri, path)
    refs = client.request("textDocument/references", {
        "textDocument": _doc(uri), "position": path, "context": {"includeDeclaration": True}})
    assert [r["range"]["start"] for r in refs] == [path]
    assert client.request("textDocument/prepareRename", {"textDocument": _doc(uri),
                                                         "position": path}) is None
    with pytest.raises(LspError):
        client.request("textDocument/rename", {
            "textDocument": _doc(uri), "position": path, "newName": "x"})
    symbols = client.request("textDocument/documentSymbol", {"textDocument": _doc(uri)})
    env = next(s for s in symbols if s["name"] == "environment")
    assert {"analyser", "residuals"} <= {c["name"] for c in env["children"]}
