"""Binding of the estimated state (:mod:`hgdl.model.observation`) and of change detection.

Checked here, each problem reported at its place in the file: a sensor of an unknown variable,
a confusion row that is not a distribution or names a value outside the domain, a ``filter`` on
a variable with no Markov chain (and no model of its own), ``act by belief`` on a sensor with no
filter, a monitor that does not import or
does not accept its parameters, an ``estimate`` naming an unknown variable or estimator or an
estimator of another variable, an event estimating a variable it does not see, a subset taking a
variable from an event that is not in it; a detector's method and parameters.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from hgdl.language import syntax as sx
from hgdl.model import checks as ck
from hgdl.model import machine as m
from hgdl.model import observation as ob
from hgdl.theory import change_detection as cd

__all__ = ["bind_detector", "bind_estimates", "bind_estimators", "bind_subset_estimates"]

#: resolves a monitor's import reference (label, positional parameters: 2 for the monitor, 1 for
#: its classifier, the ``implementations`` key that may give the callable) to (callable, keyword
#: parameters), or None (reported)
Resolver = Callable[[sx.ImportRef, str, int, str],
                    tuple[Callable[..., Any], dict[str, float]] | None]


def bind_estimators(
    items: Sequence[Any],
    domains: Mapping[str, tuple[str, ...]],
    chains: Mapping[str, tuple[tuple[float, ...], ...]],
    resolve: Resolver,
    diags: ck.Diagnostics,
) -> tuple[ob.Estimator, ...]:
    """The sensors and monitors of the machine's environment."""
    declared = [i for i in items if isinstance(i, sx.Sensor | sx.Monitor)]
    ck.check_unique((i.name for i in declared), "estimator", diags)
    out: list[ob.Estimator] = []
    seen: set[str] = set()
    for item in declared:
        if item.name.text in seen:
            continue
        seen.add(item.name.text)
        variable = item.variable.text
        if variable not in domains:
            diags.error(f"unknown state variable '{variable}'{ck.suggest(variable, domains)}",
                        item.variable.span)
            continue
        if isinstance(item, sx.Sensor):
            sensor = _sensor(item, domains[variable], chains, diags)
            if sensor is not None:
                out.append(sensor)
        else:
            got = resolve(item.ref, f"monitor '{item.name.text}'", 2,
                          f"monitor:{item.name.text}")
            classifier = None
            if item.classify is not None:
                classifier = resolve(item.classify,
                                     f"the classifier of monitor '{item.name.text}'", 1,
                                     f"classify:{item.name.text}")
            if got is not None and (item.classify is None or classifier is not None):
                function, parameters = got
                out.append(ob.Monitor(
                    item.name.text, variable, item.ref.path or "", function, parameters,
                    item.name.span, classifier,
                    "" if item.classify is None else item.classify.path or ""))
    return tuple(out)


def _sensor(
    item: sx.Sensor,
    values: tuple[str, ...],
    chains: Mapping[str, tuple[tuple[float, ...], ...]],
    diags: ck.Diagnostics,
) -> ob.Sensor | None:
    table = f"the confusion table of sensor '{item.name.text}'"
    rows = sx.ChainDecl(item.variable, item.rows, item.span)
    confusion = ck.check_markov_rows(rows, values, diags, table, "reading probability")
    model: tuple[tuple[float, ...], ...] | None = None
    ok = confusion is not None
    if item.filtered:
        if item.model is not None:
            own = sx.ChainDecl(item.variable, item.model, item.span)
            model = ck.check_markov_rows(
                own, values, diags, f"the chain model of sensor '{item.name.text}'")
            ok &= model is not None
        elif item.variable.text in chains:
            model = chains[item.variable.text]
        else:
            diags.error(f"sensor '{item.name.text}' filters '{item.variable.text}', which has no "
                        f"Markov chain: declare 'chain {item.variable.text} {{ ... }}' or give the "
                        "machine's model after 'filter' ({ value: [...], ... })", item.span)
            ok = False
    act = ob.ACTS[0]
    if item.act is not None:
        chosen = ck.check_choice(item.act, ob.ACTS, "act by", diags)
        if chosen is None:
            ok = False
        elif chosen == "belief" and not item.filtered:
            diags.error(f"sensor '{item.name.text}' acts by its belief, but it keeps none: "
                        "'act by belief' needs 'filter' (the HMM belief over the variable's "
                        "chain)", item.act.span)
            ok = False
        else:
            act = chosen
    if not ok:
        return None
    assert confusion is not None
    return ob.Sensor(item.name.text, item.variable.text, confusion, model, item.name.span, act)


def bind_estimates(
    items: Sequence[Any],
    estimators: Mapping[str, ob.Estimator],
    domains: Mapping[str, tuple[str, ...]],
    diags: ck.Diagnostics,
    owner: str,
    sees: Sequence[str] | None = None,
) -> dict[str, str]:
    """``estimate VARIABLE by NAME`` items: variable -> estimator (``sees``: an event's)."""
    out: dict[str, str] = {}
    for item in (i for i in items if isinstance(i, sx.Estimate)):
        variable, name = item.variable.text, item.estimator.text
        if variable not in domains:
            diags.error(f"unknown state variable '{variable}'{ck.suggest(variable, domains)}",
                        item.variable.span)
            continue
        if variable in out:
            diags.error(f"'{variable}' is estimated twice in {owner}", item.span)
            continue
        if name not in estimators:
            known = ", ".join(estimators) or "none declared"
            diags.error(f"unknown estimator '{name}'{ck.suggest(name, estimators)} (sensors and "
                        f"monitors of the environment: {known})", item.estimator.span)
            continue
        if estimators[name].variable != variable:
            diags.error(f"estimator '{name}' estimates '{estimators[name].variable}', not "
                        f"'{variable}'", item.estimator.span)
            continue
        if sees is not None and variable not in sees:
            diags.error(f"{owner} does not see '{variable}': add it to 'sees' or remove the "
                        "estimate", item.variable.span)
            continue
        out[variable] = name
    return out


def bind_subset_estimates(
    commands: Sequence[sx.Command],
    productions: Sequence[m.Production],
    events: Sequence[m.PrimitiveEvent],
    diags: ck.Diagnostics,
) -> dict[tuple[str, str], dict[str, str]]:
    """``estimate PREMISE VARIABLE from EVENT`` items of every command: (command, premise) ->
    {variable: event}.  The event must be in one of the subset's productions and see the
    variable."""
    sees = {e.name: e.sees for e in events}
    out: dict[tuple[str, str], dict[str, str]] = {}
    for c in commands:
        subset_events: dict[str, list[str]] = {}
        for p in productions:
            if p.command == c.name.text:
                subset_events.setdefault(p.premise, []).extend(p.events)
        for item in (i for i in c.items if isinstance(i, sx.SubsetEstimate)):
            premise, variable, event = item.premise.text, item.variable.text, item.event.text
            if premise not in subset_events:
                diags.error(f"no production subset '{premise}' in command '{c.name.text}'"
                            f"{ck.suggest(premise, subset_events)}", item.premise.span)
                continue
            members = subset_events[premise]
            if event not in members:
                which = ", ".join(dict.fromkeys(members)) or "none"
                diags.error(f"event '{event}' is not in the productions of subset '{premise}' "
                            f"(its events: {which})", item.event.span)
                continue
            if variable not in sees.get(event, ()):
                diags.error(f"event '{event}' does not see '{variable}'", item.variable.span)
                continue
            own = out.setdefault((c.name.text, premise), {})
            if variable in own:
                diags.error(f"the macro-state of subset '{premise}' takes '{variable}' twice",
                            item.span)
                continue
            own[variable] = event
    return out


def bind_detector(setting: sx.Setting, diags: ck.Diagnostics) -> cd.Detector | None:
    """``detect page_hinkley|cusum { delta D threshold H [warmup W] } [restart estimates|all]``."""
    method = setting.value
    assert isinstance(method, sx.Name)
    if method.text not in cd.METHODS:
        diags.error(f"unknown change detector '{method.text}'{ck.suggest(method.text, cd.METHODS)}"
                    f" (detectors: {', '.join(cd.METHODS)})", method.span)
        return None
    allowed = ("delta", "threshold") + (("warmup",) if method.text == "cusum" else ())
    values: dict[str, float] = {}
    restart = "estimates"
    ok = True
    for p in setting.parameters:
        if p.key == "restart":
            assert isinstance(p.value, sx.Name)
            restart = ck.check_choice(p.value, ("estimates", "all"), "restart", diags) or restart
            continue
        if p.key not in allowed:
            diags.error(f"detector {method.text} has no parameter '{p.key}'"
                        f"{ck.suggest(p.key, allowed)} (its parameters: {', '.join(allowed)})",
                        p.span)
            ok = False
            continue
        if p.key in values:
            diags.error(f"duplicate parameter '{p.key}' of detector {method.text}", p.span)
            ok = False
            continue
        assert isinstance(p.value, sx.Number)
        v = p.value.value
        if p.key == "warmup":
            w = ck.check_count(p.value, "warmup", 1, diags)
            ok &= w is not None
            values[p.key] = float(w or 1)
        elif not (v >= 0.0 and v < float("inf")) or (p.key == "threshold" and v == 0.0):
            bound = "> 0" if p.key == "threshold" else ">= 0"
            diags.error(f"parameter '{p.key}' of detector {method.text} must be {bound} and "
                        f"finite, not {p.value.text}", p.value.span)
            ok = False
        else:
            values[p.key] = v
    missing = [k for k in ("threshold",) if k not in values]
    if missing and ok:
        diags.error(f"detector {method.text} needs a 'threshold' (the alarm level)", setting.span)
        ok = False
    if not ok:
        return None
    return cd.Detector(
        method.text,  # type: ignore[arg-type]
        values.get("delta", 0.0),
        values["threshold"],
        int(values.get("warmup", 20.0)),
        restart == "all",
    )
