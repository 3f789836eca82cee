"""The language server's analysis, index and completion, without the protocol."""

from __future__ import annotations

from pathlib import Path

import pytest

from hgdl.errors import HgdlError
from hgdl.language.build import parse_document
from hgdl.lsp.analysis import _document, _parse_pieces, analyze_source
from hgdl.lsp.completion import complete
from hgdl.lsp.index import Key, build_index

REPO = Path(__file__).resolve().parents[2]
FILES = sorted([*REPO.glob("examples/*.hgd"), *REPO.glob("tests/models/*/*.hgd"),
                *REPO.glob("bench/*.hgd")])
ROBOT = (REPO / "examples" / "robot.hgd").read_text(encoding="utf-8")


def _parse_by_items(text: str, filename: str):  # type: ignore[no-untyped-def]
    pieces = _parse_pieces(text, filename)
    if pieces is None or any(p.error for p in pieces):
        return None
    return _document(filename, pieces[0].header, pieces)


@pytest.mark.parametrize("path", FILES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_item_by_item_parse_is_the_whole_parse(path: Path) -> None:
    """Parsing top-level items one by one gives the same document (spans included), or defers."""
    text = path.read_text(encoding="utf-8")
    try:
        whole = parse_document(text, str(path))
    except HgdlError:
        whole = None
    by_items = _parse_by_items(text, str(path))
    assert by_items is None or by_items == whole
    if whole is not None and path.parent.name != "bad":
        assert by_items == whole  # valid files take the fast path


def test_item_by_item_parse_reuses_unchanged_items() -> None:
    first = _parse_by_items(ROBOT, "reuse.hgd")
    edited = _parse_by_items(ROBOT.replace("cost 0.35", "cost 0.36", 1), "reuse.hgd")
    assert first is not None and edited is not None
    same = [a is b for a, b in zip(first.items, edited.items, strict=True)]
    assert same.count(False) == 1  # only the edited event was parsed again


def test_one_error_per_broken_item_and_the_rest_kept() -> None:
    text = (ROBOT.replace("spec depth_disagreement < 5 mm", "spec depth_disagreement < < 5 mm")
            .replace("B -> e2        [0.5]", "B -> e2   ]     [0.5]")
            .replace("learning { reinforcement direct }", "learning { reinforcement direct "))
    result = analyze_source(text, "r.hgd")
    lines = [d.span.line for d in result.diagnostics if d.span]
    assert len(result.diagnostics) == 3 and lines == sorted(lines)
    assert result.diagnostics[0].message.startswith("unexpected '<' in event 'e3'")
    assert result.diagnostics[2].message.startswith("expected '}' to close")
    assert result.machine is None and result.document is not None
    names = {i.name.text for i in result.document.items if hasattr(i, "name")}
    assert {"e4", "e1", "e2", "e5", "accelerated", "lights_off"} <= names
    assert "e3" not in names and "grab_strut" not in names


def test_first_syntax_error_is_the_one_of_check() -> None:
    text = ROBOT.replace("runs 50", "runs = 50")
    with pytest.raises(HgdlError) as err:
        parse_document(text, "r.hgd")
    assert analyze_source(text, "r.hgd").diagnostics[0] == err.value.diagnostics[0]


def test_an_error_in_the_header_and_text_before_it() -> None:
    result = analyze_source('machine m "x" oops\nevent e1 { algorithm a { reliability 1 } }\n'
                            "command c { S -> e1 }\n", "h.hgd")
    assert [d.span.line for d in result.diagnostics if d.span] == [1]
    assert analyze_source("environment { }\n", "h.hgd").diagnostics[0].message.endswith(
        "expected 'machine'")


def test_no_more_than_the_limit_of_errors() -> None:
    text = "machine m\n" + "event e { ? }\n" * 100
    result = analyze_source(text, "many.hgd")
    assert len(result.diagnostics) == 20


def test_index_of_the_robot() -> None:
    document = parse_document(ROBOT, "r.hgd")
    index = build_index(document)
    e1 = index.symbols[Key("event", "", "e1")]
    assert len(e1.declarations) == 1 and len(e1.references) == 2  # A -> e4 e1 B; normalize
    lights = index.symbols[Key("variable", "", "lights")]
    # sees lights; the two lights-off scenarios' schedules; the monitor and the scenario's estimate
    assert len(lights.references) == 5
    b = index.symbols[Key("nonterminal", "grab_strut", "B")]
    assert len(b.declarations) == 2 and len(b.references) == 1
    assert index.names("algorithm", "e2") == ["a21", "a22", "a23", "a24"]
    span = e1.declarations[0]
    occ = index.at(span.line - 1, span.column - 1)
    assert occ is not None and occ.key == e1.key and occ.declaration
    assert index.at(span.line - 1, span.column + 2) is None  # past 'e1 '


def _labels(before: str) -> set[str]:
    index = build_index(parse_document(ROBOT, "r.hgd"))
    return {c.label for c in complete(before, index, "machine" in before)}


def test_completion_contexts() -> None:
    head = ROBOT[:ROBOT.index("event e3")]
    assert _labels("") == {"machine"}
    assert "event" in _labels(head) and "sees" not in _labels(head)
    assert {"sees", "outputs", "spec", "algorithm"} <= _labels(head + "event e9 {\n    ")
    assert _labels(head + "event e9 {\n    sees ") == {"lights"}
    assert {"parameters", "cost", "prior"} <= _labels(head + "event e9 {\n algorithm a {\n  ")
    assert _labels(head + "event e9 {\n on failure ") == {"continue", "abort"}
    assert _labels(head + "learning { reinforcement ") == {"indirect", "direct"}
    assert _labels(head + "learning { forgetting { ") == {"reliability", "algorithm",
                                                          "production"}
    command = head + "command grab_strut {\n    S -> e3 A\n    A -> "
    assert {"e1", "e5", "S", "A", "B"} <= _labels(command)
    assert {"S", "A", "B"} <= _labels(head + "command grab_strut {\n    start ")
    spec = head + "event e3 {\n outputs { depth_disagreement [m] }\n spec depth_"
    assert {"depth_disagreement", "abs", "and"} <= _labels(spec)
    assert _labels(head + "normalize cost over ") >= {"e1", "e2"}
    assert _labels(head + "# event { sees \n") >= {"event"}  # comments do not count


def _hover(path: str, key: Key) -> str:
    from hgdl.lsp.hover import hover_text

    text = (REPO / path).read_text(encoding="utf-8")
    result = analyze_source(text, path)
    index = build_index(result.document)  # type: ignore[arg-type]
    occ = next(o for o in index.occurrences if o.key == key)
    return hover_text(occ, index, result.machine)


def test_hover_values() -> None:
    a4 = _hover("examples/four_algorithms.hgd", Key("algorithm", "e1", "a4"))
    # priors off at the machine level: R^(0) = 1 (binding choice 2); on in 'priors': R0 = 0.9
    assert "J at the priors = 1 - R^(0) + C = 1 - 1 + 0 = 0" in a4
    assert "in scenario `priors` (priors yes): J = 1 - 0.9 + 0 = 0.1" in a4
    assert "| (every state) | 0.95 | 0.05 |" in a4
    a31 = _hover("examples/furnace.hgd", Key("algorithm", "e3", "a31"))
    assert "| methane | 0.6 | 0.4 |" in a31 and "| methane_n2 | 0.8 | 0.2 |" in a31
    a21 = _hover("examples/robot.hgd", Key("algorithm", "e2", "a21"))
    assert "normalized cost C = 0.1852 (raw cost 25)" in a21  # Table 7.2
    fuel = _hover("examples/furnace.hgd", Key("variable", "", "fuel"))
    assert "seen by events: e3, e4" in fuel and "{methane, methane_n2}" in fuel
    production = _hover("examples/robot.hgd", Key("nonterminal", "grab_strut", "B"))
    assert "production 3: `B -> e2` [p(0) = 0.5]" in production


def test_mutated_texts_never_raise() -> None:
    """Random edits of the robot (fixed seed): analysis, index, hover and completion never raise."""
    import random

    from hgdl.lsp.hover import hover_text

    rng = random.Random(17)
    pieces = ["{", "}", "->", "[", "]", "(", ")", ",", ":", "=", '"', "#", "\n", " ", "e1", "S",
              "event", "algorithm", "command", "0.5", "-", "^", "mm", "\x00", "é", "𝜆"]
    robot_index = build_index(parse_document(ROBOT, "r.hgd"))
    for _ in range(60):
        text = ROBOT
        for _ in range(rng.randint(1, 4)):
            at = rng.randrange(len(text))
            cut = rng.choice([0, 0, 1, 3, 20])
            text = text[:at] + rng.choice(pieces) + text[at + cut:]
        result = analyze_source(text, "fuzz.hgd")
        assert result.diagnostics or result.machine is not None
        if result.document is not None:
            index = build_index(result.document)
            for occ in index.occurrences:
                assert hover_text(occ, index, result.machine)
        for at in (rng.randrange(len(text)) for _ in range(5)):
            complete(text[:at], robot_index, True)


def test_no_completion_in_comments_and_texts() -> None:
    head = ROBOT[:ROBOT.index("event e3")]
    assert _labels(head + "event e9 {\n    sees lights  # the li") == set()
    assert _labels(head + 'event e9 "a text with sees ') == set()
    assert _labels(head + 'event e9 "a text" {\n  sees ') == {"lights"}


def test_estimators_and_classify_paths_are_indexed() -> None:
    """Estimators are declared by sensor/monitor and used by 'estimate ... by'; a monitor's
    and its classifier's import paths are 'path' names, referenced and hovered."""
    furnace = (REPO / "examples" / "furnace.hgd").read_text(encoding="utf-8")
    index = build_index(parse_document(furnace, "f.hgd"))
    analyser = index.symbols[Key("estimator", "", "analyser")]
    assert len(analyser.declarations) == 1 and len(analyser.references) == 1  # thesis_analyser
    residuals = index.symbols[Key("estimator", "", "residuals")]
    assert len(residuals.references) == 1  # fuel_monitored
    path = "hgdl.plants.furnace.monitors:classify_fuel"
    classify = index.symbols[Key("path", "", path)]
    assert classify.declarations == [] and len(classify.references) == 1
    (span,) = classify.references
    line = furnace.splitlines()[span.line - 1]
    assert line[span.column - 1:span.end_column - 1] == path  # exactly the path
    features = index.symbols[Key("path", "", "hgdl.plants.furnace.monitors:residual_features")]
    assert features.declarations == [] and len(features.references) >= 1
    assert index.names("estimator") == ["analyser", "tracked_analyser", "sampled_analyser",
                                        "residuals"]
    hover = _hover("examples/furnace.hgd", Key("path", "", path))
    assert "the classifier of monitor `residuals`" in hover
    monitor = _hover("examples/furnace.hgd", Key("estimator", "", "residuals"))
    assert f"classified by `{path}`" in monitor and "scenario `fuel_monitored` (fuel)" in monitor
    sensor = _hover("examples/furnace.hgd", Key("estimator", "", "tracked_analyser"))
    assert "| methane | 0.9 | 0.1 |" in sensor and "the most probable value" in sensor
    sampled = _hover("examples/furnace.hgd", Key("estimator", "", "sampled_analyser"))
    assert "acts on a value drawn from the belief" in sampled
    labels = {c.label for c in complete(furnace[:furnace.index("event e1")]
                                        + "event e9 { sees fuel\n estimate fuel by ", index, True)}
    assert labels == {"analyser", "tracked_analyser", "sampled_analyser", "residuals"}
    labels = {c.label for c in complete("machine m\nenvironment {\n sensor s of x { } filter "
                                        "act by ", index, True)}
    assert labels == {"most_probable", "belief"}


def test_editing_imports_no_monitor_or_classifier(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """Without ``importImplementations`` the editor runs no user code: a monitor's and its
    classifier's modules are not imported (they would leave a marker); with it, they are."""
    marker = tmp_path / "imported"
    (tmp_path / "marking_monitors.py").write_text(
        f"open({str(marker)!r}, 'w').close()\n"
        "def eye(world, rng):\n    return 'bright'\n"
        "def classify(features, threshold):\n    return 'bright'\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    text = ROBOT.replace(
        "monitor spots of lights hgdl.plants.robot.monitors:spot_level(frames = 10, threshold = 2)",
        "monitor spots of lights marking_monitors:eye\n"
        "    classify marking_monitors:classify(threshold = 2)")
    assert "marking_monitors:classify" in text
    quiet = analyze_source(text, "robot.hgd")
    assert quiet.machine is not None, quiet.diagnostics
    assert not marker.exists()
    imported = analyze_source(text, "robot.hgd", import_implementations=True)
    assert marker.exists()
    assert not [d for d in imported.diagnostics if "marking_monitors" in d.message]
