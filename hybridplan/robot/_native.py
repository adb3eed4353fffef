"""What native libraries print: urdfdom and assimp write their own lines to the process's
standard error while a URDF or a mesh loads, before (and instead of) the error this package
raises. :func:`native_stderr` collects them so that the error can quote them on its one line."""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def native_stderr() -> Iterator[list[str]]:
    """Redirect file descriptor 2 while the block runs; the yielded list holds the non-empty
    lines written there once the block ends (Python's own ``sys.stderr`` is flushed first and
    written as usual afterwards)."""
    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with tempfile.TemporaryFile() as sink:
            os.dup2(sink.fileno(), 2)
            try:
                yield lines
            finally:
                os.dup2(saved, 2)
                sink.seek(0)
                text = sink.read().decode("utf-8", errors="replace")
                lines.extend(line.strip() for line in text.splitlines() if line.strip())
    finally:
        os.close(saved)


def quoted(lines: list[str], library: str, limit: int = 3) -> str:
    """`` (urdfdom: first line; second line)`` for a message, or ``""`` without lines."""
    if not lines:
        return ""
    shown = [line for line in lines if not line.startswith("at line")][:limit]
    return f" ({library}: {'; '.join(shown)})"
