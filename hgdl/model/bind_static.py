"""Implementation signatures read from their source, without importing it (``hgdl check``).

``hgdl check`` checks that every implementation, world model, monitor and classifier path names
a callable that accepts the arguments written after it.  Importing the plant modules to find out
costs more than the whole rest of the check (numpy alone takes 0.3 s), so the binder first asks
:func:`read`: it locates the module's file the way the import system would (without running
any package's ``__init__``), parses it with :mod:`ast` and follows the name through
``from ... import`` re-exports to its ``def`` or ``class``.  It answers only when the source
settles everything importing would:

* every module on the way (the packages too, since importing runs them) is *declarative*: its
  top level only imports, defines (functions and classes, any decorators), assigns, calls
  methods of values it assigned itself (``_TABLE.setflags(write=False)``) and holds
  ``if TYPE_CHECKING:`` / ``if __name__ == "__main__":`` blocks - no other call statement (a
  print, a sleep, an exit), no ``raise``, loop, ``with`` or ``try``;
* every absolute import of those modules names an installed top-level package, every relative
  one a module file;
* the name is bound once, by a ``def`` / ``async def`` whose decorators are only
  :func:`hgdl.batched`, or by a ``class`` without decorators, bases, metaclass or ``__new__``
  whose ``__init__`` is a plain ``def``; a package's lazy name (a module ``__getattr__``, PEP 562)
  counts when the package declares it under ``if TYPE_CHECKING:``;
* the names its defaults (and, without ``from __future__ import annotations``, its annotations)
  use are bound by then.

Anything else - a module already imported, an extension module, a dynamic definition, a
signature that does not accept the arguments - gets None, and the binder imports the code as
before, so every message is the import's.  What reading cannot see is an assignment at a
module's top level that fails when run (``X = load("missing.npy")``): ``hgdl simulate``, which
imports the code, reports it.

The callable in the model is then a :class:`Deferred`: it carries the signature read and the
``batched`` mark, and imports the real object on first use.

A module's reading (what each top-level name is; the modules its imports name) is cached in
``<cache>/sources/`` (the cache directory of :mod:`hgdl.native`), keyed by the file's path,
modification time and size, and written atomically (:mod:`hgdl.files`): a later check parses
no plant source again, only looks its imports up again.
"""

from __future__ import annotations

import ast
import builtins
import importlib.machinery
import importlib.util
import inspect
import marshal
import os
import sys
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hgdl.protocol import BATCHED_ATTRIBUTE

__all__ = ["Deferred", "ImportNeeded", "read"]


class ImportNeeded(Exception):  # noqa: N818 - a request, not an error
    """Raised by a binding that may not import code when reading could not settle a path."""

#: Deepest chain of re-exports followed.
MAX_HOPS = 8

#: A signature's parameters: (name, kind as an int of ``inspect.Parameter``, has a default).
Shape = tuple[tuple[str, int, bool], ...]


class Deferred:
    """A callable known from its source: its signature (``__signature__``), the ``batched``
    mark, and the real object imported (as the binder would) on the first call."""

    def __init__(self, path: str, description: str, signature: inspect.Signature,
                 batched: bool) -> None:
        self.path = path
        self.description = description
        self.__signature__ = signature
        self._resolved: Callable[..., Any] | None = None
        if batched:
            setattr(self, BATCHED_ATTRIBUTE, True)

    def resolve(self) -> Callable[..., Any]:
        """The real callable (imported once)."""
        if self._resolved is None:
            from hgdl.model.checks import _import_beside

            module_name, _, attr = self.path.partition(":")
            obj: Any = _import_beside(module_name, self.description)
            for part in attr.split("."):
                obj = getattr(obj, part)
            self._resolved = obj
        return self._resolved

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.resolve()(*args, **kwargs)

    def __repr__(self) -> str:
        return f"<{self.path} read from its source>"


@dataclass
class _Module:
    """What the top level of one module file binds (None: not declarative)."""

    name: str
    package: str  # the package relative imports start from
    tree: ast.Module
    future_annotations: bool
    bindings: dict[str, list[ast.stmt]]  # name -> the statements binding it, in order
    lazy: dict[str, ast.ImportFrom]  # TYPE_CHECKING from-imports (module has __getattr__)
    imports: list[str]  # the modules its imports name (checked again on a cached reading)


_MODULES: dict[str, dict[str, tuple[Any, ...]] | None] = {}
_SPECS: dict[tuple[str, str], importlib.machinery.ModuleSpec | None] = {}
#: Version of the cached readings' layout.
FORMAT = 1


def read(path: str, description: str, positional: int,
         kwargs: dict[str, float]) -> Deferred | None:
    """The callable ``package.module:name`` as read from its source, if reading settles it and
    its signature accepts ``positional`` arguments and ``kwargs`` (else None: import it)."""
    module_name, _, attr = path.partition(":")
    if not module_name or not attr or "." in attr:
        return None
    try:
        found = _follow(module_name, attr, description)
        if found is None:
            return None
        signature, batched = found
        signature.bind(*([None] * positional), **kwargs)
    except Exception:  # noqa: BLE001 - a source, a cache entry or a signature it cannot settle
        return None  # (importing decides, with the import's own message)
    return Deferred(path, description, signature, batched)


def _follow(module_name: str, attr: str, description: str
            ) -> tuple[inspect.Signature, bool] | None:
    for _ in range(MAX_HOPS):
        entries = _module(module_name, description)
        if entries is None or attr not in entries:
            return None
        entry = entries[attr]
        if entry[0] == "def" and entry[1] >= 0 and entry[2] is not None:
            return _rebuilt(entry[2]), bool(entry[1])
        if entry[0] == "class" and entry[1] is not None:
            return _rebuilt(entry[1]), False
        if entry[0] != "from":
            return None
        # `from package import name` may bind a submodule: only functions and classes count
        module_name, attr = entry[1], entry[2]
    return None


def _rebuilt(shape: Shape) -> inspect.Signature:
    P = inspect.Parameter
    kinds = {int(k): k for k in (P.POSITIONAL_ONLY, P.POSITIONAL_OR_KEYWORD, P.VAR_POSITIONAL,
                                 P.KEYWORD_ONLY, P.VAR_KEYWORD)}
    return inspect.Signature([P(name, kinds[kind], default=... if has_default else P.empty)
                              for name, kind, has_default in shape])


# ----------------------------------------------------------------------------- modules
def _module(module_name: str, description: str) -> dict[str, tuple[Any, ...]] | None:
    """What the module's top level binds (name -> entry, see :func:`_entries`), if every module
    importing it runs is declarative."""
    if module_name in sys.modules:
        return None  # already imported: the import answers exactly (and costs nothing)
    parts = module_name.split(".")
    for i in range(1, len(parts) + 1):
        name = ".".join(parts[:i])
        if name in sys.modules:
            continue  # a package already run
        if name not in _MODULES:
            _MODULES[name] = _load(name, description)
        if _MODULES[name] is None:
            return None
    return _MODULES[module_name]


def _spec(name: str, description: str) -> importlib.machinery.ModuleSpec | None:
    """The module's spec, found as the import system would, without running any package."""
    key = (name, description)
    if key not in _SPECS:
        _SPECS[key] = _find(name, description)
    return _SPECS[key]


def _find(name: str, description: str) -> importlib.machinery.ModuleSpec | None:
    top, _, rest = name.partition(".")
    if not rest:
        spec = importlib.util.find_spec(top)
        if spec is None and os.path.isfile(description):  # beside the description
            folder = os.path.dirname(os.path.abspath(description))
            spec = importlib.machinery.PathFinder.find_spec(top, [folder])
        return spec
    parent = _spec(name.rpartition(".")[0], description)
    if parent is None or parent.submodule_search_locations is None:
        return None
    return importlib.machinery.PathFinder.find_spec(name, list(parent.submodule_search_locations))


def _load(name: str, description: str) -> dict[str, tuple[Any, ...]] | None:
    spec = _spec(name, description)
    if (spec is None or spec.origin is None or not spec.origin.endswith(".py")
            or not isinstance(spec.loader, importlib.machinery.SourceFileLoader)):
        return None
    package = name if spec.submodule_search_locations is not None else name.rpartition(".")[0]
    stat = os.stat(spec.origin)
    key = (FORMAT, spec.origin, package, stat.st_mtime_ns, stat.st_size)
    cached = _cached(key)
    if cached is not None:
        entries, imports = cached
        if all(_installed(i, description) for i in imports):
            return entries
        return None
    with open(spec.origin, "rb") as f:
        source = importlib.util.decode_source(f.read())
    tree = ast.parse(source, spec.origin)
    module = _Module(name, package, tree, False, {}, {}, [])
    if not _declarative(module, tree.body, description, top=True):
        return None
    if "__getattr__" not in module.bindings:
        module.lazy.clear()
    entries = _entries(module)
    _store(key, entries, module.imports)
    return entries


# ----------------------------------------------------------------------------- the cache
def _cache_file(key: tuple[Any, ...]) -> str:
    from hgdl.files import cache_folder

    crc = zlib.crc32(repr(key).encode("utf-8"))
    tag = sys.implementation.cache_tag or "python"
    return os.path.join(cache_folder(), "sources", f"{crc:08x}-{tag}.marshal")


def _cached(key: tuple[Any, ...]) -> tuple[dict[str, tuple[Any, ...]], list[str]] | None:
    """A reading of this very file (same path, modification time and size) made before."""
    try:
        with open(_cache_file(key), "rb") as f:
            data = marshal.loads(f.read())
    except (OSError, EOFError, ValueError, TypeError):
        return None
    if not isinstance(data, tuple) or len(data) != 3 or data[0] != key:
        return None
    return data[1], data[2]


def _store(key: tuple[Any, ...], entries: dict[str, tuple[Any, ...]], imports: list[str]
           ) -> None:
    from hgdl.errors import HgdlError
    from hgdl.files import atomic_path

    try:
        path = _cache_file(key)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            f.write(marshal.dumps((key, entries, imports)))
    except (OSError, ValueError, HgdlError):  # an unwritable cache: read again next time
        pass


def _entries(module: _Module) -> dict[str, tuple[Any, ...]]:
    """Per name bound at the top level: ``("def", batched (1, 0; -1: another decorator),
    parameters or None)``, ``("class", parameters or None)``, ``("from", module, name)`` or
    ``("other",)``; parameters as ``(name, kind, has a default)``, None when reading cannot
    settle them.  A package's lazy names (:data:`_Module.lazy`) count as ``from`` imports."""
    out: dict[str, tuple[Any, ...]] = {}
    for name, statements in module.bindings.items():
        statement = statements[0]
        if len(statements) != 1:
            out[name] = ("other",)
        elif isinstance(statement, ast.FunctionDef | ast.AsyncFunctionDef):
            batched = _decorated(module, statement)
            shape = _signature(module, statement.args, statement, drop_first=False)
            out[name] = ("def", batched, shape)
        elif isinstance(statement, ast.ClassDef):
            out[name] = ("class", _class(module, statement))
        elif isinstance(statement, ast.ImportFrom):
            alias = next(a for a in statement.names if (a.asname or a.name) == name)
            out[name] = ("from", _absolute(module, statement), alias.name)
        else:
            out[name] = ("other",)
    for name, statement in module.lazy.items():
        if name not in out:
            alias = next(a for a in statement.names if (a.asname or a.name) == name)
            out[name] = ("from", _absolute(module, statement), alias.name)
    return out


def _declarative(module: _Module, body: list[ast.stmt], description: str, top: bool) -> bool:
    """Record what ``body`` binds; False when it may do anything else on import."""
    for node in body:
        if isinstance(node, ast.Expr):
            if not (isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)
                    or _own_method_call(module, node.value)):
                return False  # a call statement (or any expression run for its effect)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                module.imports.append(alias.name)
                if not _installed(alias.name, description):
                    return False
                _bind(module, alias.asname or alias.name.partition(".")[0], node)
        elif isinstance(node, ast.ImportFrom):
            if node.module == "__future__":
                module.future_annotations |= any(a.name == "annotations" for a in node.names)
                continue
            if any(a.name == "*" for a in node.names):
                return False
            target = _absolute(module, node)
            module.imports.append(target)
            if not _installed(target, description):
                return False
            for alias in node.names:
                _bind(module, alias.asname or alias.name, node)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            _bind(module, node.name, node)
        elif isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for assigned in targets:
                for name in ast.walk(assigned):
                    if isinstance(name, ast.Name):
                        _bind(module, name.id, node)
        elif isinstance(node, ast.If) and top and not node.orelse and _type_checking(node.test):
            for inner in node.body:
                if isinstance(inner, ast.ImportFrom) and inner.module != "__future__":
                    for alias in inner.names:
                        module.lazy[alias.asname or alias.name] = inner
        elif not (isinstance(node, ast.Pass) or isinstance(node, ast.If) and top
                  and not node.orelse and _main_guard(node.test)):
            return False
    return True


def _own_method_call(module: _Module, value: ast.expr) -> bool:
    """``_TABLE.setflags(write=False)``: a method of a value the module itself assigned."""
    if not (isinstance(value, ast.Call) and isinstance(value.func, ast.Attribute)
            and isinstance(value.func.value, ast.Name)):
        return False
    statements = module.bindings.get(value.func.value.id, [])
    return bool(statements) and all(isinstance(s, ast.Assign | ast.AnnAssign) for s in statements)


def _bind(module: _Module, name: str, node: ast.stmt) -> None:
    module.bindings.setdefault(name, []).append(node)


def _type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
        and isinstance(test.value, ast.Name) and test.value.id == "typing")


def _main_guard(test: ast.expr) -> bool:
    return (isinstance(test, ast.Compare) and isinstance(test.left, ast.Name)
            and test.left.id == "__name__" and len(test.comparators) == 1
            and isinstance(test.comparators[0], ast.Constant)
            and test.comparators[0].value == "__main__")


def _absolute(module: _Module, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.package.split(".")
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def _spec_or_none(name: str, description: str) -> importlib.machinery.ModuleSpec | None:
    try:
        return _spec(name, description)
    except (ImportError, ValueError):
        return None


def _installed(name: str, description: str) -> bool:
    """Whether ``import name`` would find its module (the first party's files are looked up,
    an installed package's top level is taken as importing)."""
    top = name.partition(".")[0]
    if top == "hgdl":
        return _spec_or_none(name, description) is not None
    if top in sys.modules or top in sys.builtin_module_names:
        return True
    return _spec_or_none(top, description) is not None


# ----------------------------------------------------------------------------- signatures
def _decorated(module: _Module, node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """1: marked ``@batched``; 0: no decorator; -1: another decorator (reading cannot tell)."""
    batched = 0
    for decorator in node.decorator_list:
        if not _is_batched(module, decorator):
            return -1
        batched = 1
    return batched


def _class(module: _Module, node: ast.ClassDef) -> Shape | None:
    if node.decorator_list or node.keywords or any(
            not (isinstance(b, ast.Name) and b.id == "object") for b in node.bases):
        return None
    inits = []
    for item in node.body:
        names: list[str] = []
        if isinstance(item, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names = [item.name]
        elif isinstance(item, ast.Assign | ast.AnnAssign | ast.AugAssign):
            targets = item.targets if isinstance(item, ast.Assign) else [item.target]
            names = [n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)]
        elif not (isinstance(item, ast.Pass)
                  or isinstance(item, ast.Expr) and isinstance(item.value, ast.Constant)):
            return None
        if {"__new__", "__signature__", "__text_signature__", "__init_subclass__",
                "__class_getitem__"} & set(names):
            return None
        if "__init__" in names:
            inits.append(item)
    if len(inits) != 1 or not isinstance(inits[0], ast.FunctionDef) or inits[0].decorator_list:
        return None
    return _signature(module, inits[0].args, inits[0], drop_first=True)


def _is_batched(module: _Module, decorator: ast.expr) -> bool:
    """``@batched`` imported from hgdl (or hgdl.protocol), or ``@hgdl.batched``."""
    if isinstance(decorator, ast.Name):
        statements = module.bindings.get(decorator.id, [])
        return len(statements) == 1 and isinstance(statements[0], ast.ImportFrom) and any(
            (a.asname or a.name) == decorator.id and a.name == "batched"
            for a in statements[0].names) and _absolute(module, statements[0]) in (
            "hgdl", "hgdl.protocol")
    if isinstance(decorator, ast.Attribute) and decorator.attr == "batched":
        root = decorator.value
        dotted = []
        while isinstance(root, ast.Attribute):
            dotted.append(root.attr)
            root = root.value
        if not isinstance(root, ast.Name):
            return False
        statements = module.bindings.get(root.id, [])
        full = ".".join([root.id, *reversed(dotted)])
        return (full in ("hgdl", "hgdl.protocol") and len(statements) == 1
                and isinstance(statements[0], ast.Import))
    return False


def _signature(module: _Module, args: ast.arguments, node: ast.stmt,
               drop_first: bool) -> Shape | None:
    """The parameters ``inspect.signature`` gives the ``def`` (of a class: without ``self``),
    as ``(name, kind, has a default)``, if the names its defaults and evaluated annotations use
    are bound before it."""
    evaluated: list[ast.expr] = [*args.defaults, *(d for d in args.kw_defaults if d is not None)]
    if not module.future_annotations:
        every = [*args.posonlyargs, *args.args, *args.kwonlyargs, args.vararg, args.kwarg]
        evaluated += [a.annotation for a in every if a is not None and a.annotation is not None]
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.returns is not None:
            evaluated.append(node.returns)
    for expression in evaluated:
        for name in ast.walk(expression):
            if isinstance(name, ast.Name) and not _bound_before(module, name.id, node):
                return None
    P = inspect.Parameter
    positional = [(a, int(P.POSITIONAL_ONLY)) for a in args.posonlyargs] + [
        (a, int(P.POSITIONAL_OR_KEYWORD)) for a in args.args]
    firsts = len(positional) - len(args.defaults)
    parameters = [(a.arg, kind, i >= firsts) for i, (a, kind) in enumerate(positional)]
    if drop_first:
        if not parameters:
            return None  # `__init__()` without self: calling the class fails
        parameters = parameters[1:]
    if args.vararg is not None:
        parameters.append((args.vararg.arg, int(P.VAR_POSITIONAL), False))
    for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True):
        parameters.append((a.arg, int(P.KEYWORD_ONLY), d is not None))
    if args.kwarg is not None:
        parameters.append((args.kwarg.arg, int(P.VAR_KEYWORD), False))
    return tuple(parameters)


def _bound_before(module: _Module, name: str, node: ast.stmt) -> bool:
    if hasattr(builtins, name):
        return True
    line = getattr(node, "lineno", 0)
    return any(s.lineno < line for s in module.bindings.get(name, []))
