"""Binding of implementations: an algorithm's function or the world model, from the file's
import path or the ``implementations`` given to :func:`hgdl.model.bind.bind`, with the keyword
arguments written after the path."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from hgdl.language import syntax as sx
from hgdl.language import units
from hgdl.model import checks as ck
from hgdl.model import machine as m
from hgdl.model.binders.context import Binder
from hgdl.protocol import is_batched

Implementations = Mapping[str, Callable[..., Any]]


class ImplementationBinder(Binder):
    """Binds import paths; ``given``: ``"event.algorithm"`` -> callable, ``"world"`` -> class,
    ``"monitor:NAME"`` and ``"classify:NAME"`` -> a monitor's and its classifier's callables."""

    def __init__(self, d: ck.Diagnostics, source: str | None,
                 given: dict[str, Callable[..., Any]], read_sources: bool = False,
                 imports: bool = True) -> None:
        super().__init__(d, source)
        self.given = given
        self.used: set[str] = set()
        self.read_sources = read_sources
        self.imports = imports

    def _resolve(self, path: str, span: Any, positional: int,
                 kwargs: dict[str, float] | None) -> Callable[..., Any] | None:
        """The callable at ``path``: with ``read_sources``, read from its source when that
        settles it (:mod:`hgdl.model.bind_static`), else imported - or, without ``imports``,
        :class:`~hgdl.model.bind_static.ImportNeeded` raised."""
        if self.read_sources and kwargs is not None and span is not None:
            from hgdl.model.bind_static import read

            deferred = read(path, span.file, positional, kwargs)
            if deferred is not None:
                return deferred
        if not self.imports:
            from hgdl.model.bind_static import ImportNeeded

            raise ImportNeeded(path)
        return ck.import_callable(path, span, self.d)

    def check_used(self, events: list[m.PrimitiveEvent]) -> None:
        """Every given implementation must name an algorithm (or monitor) of the machine."""
        for key in self.given:
            if key != "world" and key not in self.used:
                known = [f"{e.name}.{a.name}" for e in events for a in e.algorithms]
                what = "monitor" if key.startswith(("monitor:", "classify:")) else "algorithm"
                self.d.error(f"implementations: no {what} '{key}' in the machine"
                             f"{ck.suggest(key, known)}", None)

    def _arguments(self, ref: sx.ImportRef, params: dict[str, float],
                   dims: dict[str, units.Dimension], owner: str) -> dict[str, float] | None:
        ck.check_unique((arg.name for arg in ref.arguments), "argument", self.d, owner)
        out: dict[str, float] = {}
        ok = True
        for arg in ref.arguments:
            if arg.value is None:
                if arg.name.text in params:
                    out[arg.name.text] = params[arg.name.text]
                else:
                    self.d.error(f"'{arg.name.text}' is not a parameter of {owner}"
                                 f"{ck.suggest(arg.name.text, params)}", arg.name.span)
                    ok = False
                continue
            value, _ = self.value(arg.value, params, dims, owner, f"argument '{arg.name.text}'")
            if value is None:
                ok = False
            else:
                out[arg.name.text] = value
        return out if ok else None

    def implementation(self, e: sx.Event, a: sx.Algorithm, ref: sx.ImportRef | None,
                       params: dict[str, float], dims: dict[str, units.Dimension],
                       table: bool) -> m.Implementation | None:
        key = f"{e.name.text}.{a.name.text}"
        given = self.given.get(key)
        if given is not None:
            self.used.add(key)
        if ref is None and given is None:
            return None
        owner = f"algorithm '{key}'"
        kwargs = self._arguments(ref, params, dims, owner) if ref is not None else {}
        span = ref.span if ref is not None else a.name.span
        if given is None and ref is not None and ref.path is None:
            ck.check_supplied(key, ref, table, self.d)
            return None
        if given is not None:
            if not callable(given):
                self.d.error(f"implementations['{key}'] is not callable", span)
                return None
            function = given
            path = (ref.path if ref is not None else None) or _qualified(given)
        else:
            assert ref is not None and ref.path is not None
            function = self._resolve(ref.path, span, 1, kwargs)  # type: ignore[assignment]
            path = ref.path
        if function is None or kwargs is None:
            return None
        if not ck.check_signature(function, kwargs, 1, path, span, self.d):
            return None
        return m.Implementation(path, function, is_batched(function), kwargs, span)

    def monitor(self, ref: sx.ImportRef, owner: str, positional: int = 2, key: str = "",
                ) -> tuple[Callable[..., Any], dict[str, float]] | None:
        """A monitoring algorithm's callable, ``function(world, rng, **parameters)``, and its
        keyword arguments (docs/state.md); with ``positional`` 1, a monitor's classifier,
        ``classify(features, **parameters)``.  ``key``: where ``implementations`` may give the
        callable instead of its path (``"monitor:NAME"``, ``"classify:NAME"``)."""
        if ref.path is None:  # the grammar always writes one for a monitor
            self.d.error(f"{owner} needs an import path (package.module:function)", ref.span)
            return None
        kwargs = self._arguments(ref, {}, {}, owner)
        given = self.given.get(key) if key else None
        if given is not None:
            self.used.add(key)
            if not callable(given):
                self.d.error(f"implementations['{key}'] is not callable", ref.span)
                return None
            function: Callable[..., Any] | None = given
        else:
            function = self._resolve(ref.path, ref.span, positional, kwargs)
        if function is None or kwargs is None:
            return None
        if not ck.check_signature(function, kwargs, positional, ref.path, ref.span, self.d):
            return None
        return function, kwargs

    def world(self, ref: sx.ImportRef | None) -> m.WorldModel | None:
        given = self.given.get("world")
        if ref is None and given is None:
            return None
        kwargs = self._arguments(ref, {}, {}, "the world model") if ref is not None else {}
        span = ref.span if ref is not None else None
        if given is None and ref is not None and ref.path is None:
            ck.check_supplied("world", ref, False, self.d)
            return None
        if given is not None:
            factory: Callable[..., Any] | None = given
            path = (ref.path if ref is not None else None) or _qualified(given)
        else:
            assert ref is not None and ref.path is not None
            factory = self._resolve(ref.path, ref.span, 0, kwargs)
            path = ref.path
        if factory is None or kwargs is None:
            return None
        if not ck.check_signature(factory, kwargs, 0, path, span, self.d):  # type: ignore[arg-type]
            return None
        return m.WorldModel(path, factory, kwargs, span)


def _qualified(obj: Any) -> str:
    module = getattr(obj, "__module__", None) or "<implementations>"
    return f"{module}:{getattr(obj, '__qualname__', type(obj).__name__)}"
