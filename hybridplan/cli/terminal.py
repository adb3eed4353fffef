"""What the command echoes: one line per message, with nothing a terminal would interpret.

A scenario's name, a file name or a key read from a file can hold control characters: raw, an
escape sequence would recolour or rewrite the terminal, and a newline could forge a second
``hybridplan:`` line. Every text the command prints goes through :func:`clean`.
"""

from __future__ import annotations

import sys
import unicodedata


def clean(text: object) -> str:
    """``text`` with every control or otherwise invisible format character written as its
    Python escape (``\\x1b``, ``\\n``, ``\\u202e``), so that it prints as what it is."""
    out = []
    for ch in str(text):
        if unicodedata.category(ch)[0] == "C":
            out.append(ch.encode("unicode_escape").decode("ascii"))
        else:
            out.append(ch)
    return "".join(out)


def one_line(text: object) -> str:
    """``text`` with its runs of white space (newlines included) made single spaces."""
    return " ".join(str(text).split())


def say(*lines: object) -> None:
    """Print ``lines`` to stdout, each cleaned."""
    print("\n".join(clean(line) for line in lines), flush=True)


def complain(text: object) -> None:
    """One ``hybridplan: ...`` line on stderr: ``text`` cleaned (a newline in it shows as
    ``\\n``)."""
    print(f"hybridplan: {clean(text)}", file=sys.stderr, flush=True)
