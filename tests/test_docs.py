"""Every Python code block in the README and docs/ runs; every shell command line names real
options and files."""

from __future__ import annotations

import re

import pytest
from conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"```python\n(.*?)```", re.DOTALL)


def pages():
    """Each page's Python blocks, run in order in one namespace (later blocks build on
    earlier ones, as a reader would run them)."""
    for page in PAGES:
        code = BLOCK.findall(page.read_text())
        if code:
            yield pytest.param(code, id=str(page.relative_to(ROOT)))


@pytest.mark.parametrize("blocks", list(pages()))
def test_code_blocks_run(blocks, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__docs__"}
    for k, code in enumerate(blocks):
        exec(compile(code, f"<docs block {k}>", "exec"), namespace)


def test_there_are_code_blocks():
    assert len(list(pages())) >= 1


SHELL = re.compile(r"```bash\n(.*?)```", re.DOTALL)


def commands():
    """Every ``hybridplan ...`` and ``python <script>`` line of the pages' shell blocks."""
    for page in PAGES:
        for block in SHELL.findall(page.read_text()):
            for line in block.splitlines():
                words = line.split("#")[0].split()
                if words[:1] == ["hybridplan"] or (words[:1] == ["python"] and len(words) > 1):
                    yield pytest.param(words, id=f"{page.name}: {' '.join(words)}")


@pytest.mark.parametrize("words", list(commands()))
def test_shell_commands_name_real_options_and_files(words):
    """The documented command lines parse (the CLI's own parser) and name files that exist;
    running them end to end is tests/test_cli.py's and tests/test_examples.py's job."""
    if words[0] == "hybridplan":
        from hybridplan.cli import parser

        args = parser().parse_args(words[1:])
        if args.command == "plan":
            assert (ROOT / args.scene).is_file(), args.scene
        if args.command == "plan-many":
            for scene in args.scenes:
                assert (ROOT / scene).is_file(), scene
    elif words[1] not in ("-m",):
        assert (ROOT / words[1]).is_file(), words[1]
