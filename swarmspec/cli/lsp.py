"""`swarmspec lsp`: the language server, over stdio (editors start it; see docs/editors.md)."""

from __future__ import annotations

import argparse

from swarmspec.cli.common import add_command


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "lsp", "run the language server for editors (LSP over standard input "
                    "and output)", run, "editors start it themselves: see docs/editors.md\n")
    p.add_argument("--stdio", action="store_true",
                   help="talk over standard input and output (the default and only transport; "
                        "accepted because clients such as vscode-languageclient pass it)")


def run(args: argparse.Namespace) -> int:
    from swarmspec.lsp.server import serve

    return serve()
