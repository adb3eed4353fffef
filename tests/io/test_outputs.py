"""The output folder: staged files land together, a run without outputs leaves nothing behind."""

from __future__ import annotations

import pytest

from hybridplan.errors import InvalidInput
from hybridplan.io.outputs import OutputFolder


def test_a_created_folder_is_removed_when_nothing_was_committed(tmp_path):
    out = tmp_path / "new" / "out"
    with OutputFolder(out) as folder:
        folder.file("result.json").write_text("{}")  # staged, never committed
    assert not out.exists()
    assert (tmp_path / "new").is_dir()  # only the folder itself is this run's to remove


def test_an_existing_folder_stays_when_nothing_was_committed(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with OutputFolder(out):
        pass
    assert out.is_dir() and not any(out.iterdir())


def test_a_created_folder_that_another_run_filled_stays(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out):
        (out / "theirs.txt").write_text("kept")
    assert (out / "theirs.txt").read_text() == "kept"


def test_committed_files_stay_after_the_block(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out, ("a.csv", "result.json")) as folder:
        folder.file("a.csv").write_text("1")
        folder.file("result.json").write_text("{}")
        written = folder.commit()
    assert written == [out / "a.csv", out / "result.json"]
    assert sorted(p.name for p in out.iterdir()) == ["a.csv", "result.json"]  # no staging


def test_a_name_the_folder_does_not_own_is_refused(tmp_path):
    with OutputFolder(tmp_path / "out") as folder, pytest.raises(InvalidInput, match="notes"):
        folder.file("notes.txt")
