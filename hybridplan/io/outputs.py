"""A run's output folder: checked before planning, its files written completely or not at all.

:class:`OutputFolder` makes sure the folder can be written before a long run starts, stages
every file in a private temporary folder inside it, and only then moves them into place, each
with an atomic rename: a full disk or a Ctrl-C leaves the earlier files or none, never a
truncated ``result.json`` or a CSV that ends mid-motion. The files of an earlier run that this
run does not write again (a ``clearance.png`` from a run with obstacles) are removed, so what
the folder holds belongs to one run. A rename replaces a planted symbolic link rather than
writing through it. A folder created for a run that ends without outputs is removed again.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

from ..errors import InvalidInput, OutputFailed

# What a plan writes; nothing else in the folder is touched.
PLAN_FILES = (
    "trajectory.csv",
    "joint_trajectory.json",
    "front.png",
    "joints.png",
    "clearance.png",
    "scene.png",
    "animation.html",
    "result.json",
)


class OutputFolder:
    """The folder ``path`` (created if missing) and the files ``owned`` that a run writes there.

    Use it as a context manager: write each file at :meth:`file`, then :meth:`commit`; leaving
    the block without committing (an error, Ctrl-C) discards what was staged.

    Raises
    ------
    InvalidInput
        If ``path`` exists and is not a folder, or cannot be created or written.
    """

    def __init__(self, path: str | os.PathLike[str], owned: Sequence[str] = PLAN_FILES) -> None:
        self.path = Path(path)
        self.owned = tuple(owned)
        if self.path.exists() and not self.path.is_dir():
            raise InvalidInput(
                f"{self.path}: exists and is not a folder (expected an output folder)"
            )
        # A folder this run made is removed again if the run ends without outputs.
        self._created = not self.path.exists()
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self._staging = Path(tempfile.mkdtemp(prefix=".hybridplan-", dir=self.path))
        except OSError as error:
            raise InvalidInput(
                f"{self.path}: cannot write the outputs there: {error.strerror or error}"
            ) from None

    def __enter__(self) -> OutputFolder:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.discard()

    def file(self, name: str) -> Path:
        """Where to write the output ``name`` now (in the staging folder)."""
        if name not in self.owned:
            raise InvalidInput(f"{name!r} is not one of this folder's outputs {self.owned}")
        return self._staging / name

    def commit(self) -> list[Path]:
        """Move the staged files into the folder and remove the owned files not written this
        time; return the paths of the files now in place, in the order of :attr:`owned`.

        The files are moved in the order of :attr:`owned`, so the last of them (``result.json``
        for a plan) appears only once the others are in place.
        """
        staged = [name for name in self.owned if (self._staging / name).exists()]
        final = self.owned[-1] if self.owned else None
        try:
            # First the earlier run's result, then its files this run does not write again:
            # until this run's result is in place, no result here can be taken for this run's.
            for name in reversed(self.owned):
                target = self.path / name
                stale = name == final or name not in staged
                if stale and (target.is_symlink() or target.is_file()):
                    target.unlink()
            for name in staged:
                os.replace(self._staging / name, self.path / name)
            self._created = False
        except OSError as error:
            raise OutputFailed(
                f"{self.path}: moving the outputs into place failed: {error.strerror or error}"
            ) from None
        finally:
            self.discard()
        return [self.path / name for name in staged]

    def discard(self) -> None:
        """Remove the staging folder and whatever it still holds, and the folder itself if this
        run created it and it is still empty."""
        shutil.rmtree(self._staging, ignore_errors=True)
        if self._created:
            with contextlib.suppress(OSError):  # not empty: other runs' files stay
                self.path.rmdir()
