"""``hgdl lsp``: run the language server for ``.hgd`` files on stdin/stdout (see docs/editors.md).

Needs the optional ``lsp`` extra (pygls, lsprotocol); without it the command exits 2 and says how
to install it.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys

from hgdl.errors import EXIT_USAGE

INSTALL = "pip install 'hgdl[lsp]'   (or: pip install 'pygls>=2,<3')"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hgdl lsp``: ``--stdio`` is accepted (and the only transport)."""
    parser.add_argument("--stdio", action="store_true",
                        help="talk LSP over stdin/stdout (the default and only transport)")


def run(args: argparse.Namespace) -> int:
    """Serve until the editor says ``exit``."""
    if importlib.util.find_spec("pygls") is None or importlib.util.find_spec("lsprotocol") is None:
        print(f"hgdl lsp: the language server needs pygls and lsprotocol: {INSTALL}",
              file=sys.stderr)
        return EXIT_USAGE
    if sys.stdin is None:  # started with standard input closed (`hgdl lsp <&-`)
        print("hgdl lsp: standard input is closed", file=sys.stderr)
        return EXIT_USAGE
    from hgdl.lsp.server import main

    return main()
