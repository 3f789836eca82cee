"""The registered learning schemes: the names the language accepts and their classes.

A scheme is registered once, here (or by :func:`register` from a plug-in); ``hgdl check``
validates ``scheme NAME { key value }`` against the registered class's declared parameters,
and the runtime instantiates the same class for each stage.
"""

from __future__ import annotations

from importlib import import_module

from hgdl.schemes.base import Scheme

#: the scheme of a stage that names none
DEFAULT = "thesis"

#: name -> its class, or the "module:class" of a built-in not imported yet (the built-ins in
#: registration order, each imported when first asked for: a simulation imports the schemes it
#: runs, not all six)
_SCHEMES: dict[str, type[Scheme] | str] = {
    "thesis": "hgdl.schemes.thesis:Thesis",
    "pursuit": "hgdl.schemes.pursuit:Pursuit",
    "lri": "hgdl.schemes.linear:LinearRewardInaction",
    "lrp": "hgdl.schemes.linear:LinearRewardPenalty",
    "ucb1": "hgdl.schemes.ucb:UCB1",
    "thompson": "hgdl.schemes.thompson:Thompson",
}


def register(cls: type[Scheme]) -> type[Scheme]:
    """Register ``cls`` under ``cls.name`` (usable as a class decorator)."""
    if cls.name in _SCHEMES and scheme_class(cls.name) is not cls:
        raise ValueError(f"a scheme named {cls.name!r} is already registered")
    _SCHEMES[cls.name] = cls
    return cls


def names() -> tuple[str, ...]:
    """Every registered scheme name, in registration order."""
    return tuple(_SCHEMES)


def scheme_class(name: str) -> type[Scheme]:
    """The class registered under ``name`` (KeyError if none)."""
    found = _SCHEMES[name]
    if isinstance(found, str):
        module, _, attribute = found.partition(":")
        found = _SCHEMES[name] = getattr(import_module(module), attribute)
    return found
