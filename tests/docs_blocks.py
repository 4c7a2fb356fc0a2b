"""The ```sh blocks of README.md and docs/*.md, and one session's runs of them.

Each ```sh block (fence at the start of a line) is a `Block`. `DocsRunner.run` runs a block
as one bash script (`set -euo pipefail`) in a working copy of the repository's configs/,
models/, scripts/ and tests/data/, one copy per page shared by its blocks in order (so a
page's outputs, runs/ and export/, land there), with this interpreter's bin directory first
on PATH (in CI: the activated .ci-venv). Each block runs once per session:
`tests/test_docs_commands.py` checks its exit code, and a test that needs what a block
builds (`conftest.paper_export`: the export docs/codegen.md writes and builds) uses the same
run instead of building it again. An HTML comment on the line before the fence changes what
is expected:

    <!-- docs-test: parse-only (why) -->   not run (hardware, minutes, a measurement)
    <!-- docs-test: exit N -->             run, and must exit with N (a bad-input example)
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
#: What a page's working copy holds (the files its commands name; tests/data: the descriptions
#: `model import` reads).
COPIED = ("configs", "models", "scripts", "tests/data")
SEPARATORS = {"&&", "||", ";", "|", "&"}
MARKER = re.compile(r"<!--\s*docs-test:\s*(?P<directive>.*?)\s*-->")
PARSE_ONLY = re.compile(r"parse-only \((?P<why>.+)\)")
EXIT = re.compile(r"exit (?P<code>\d+)")
RUN_TIMEOUT_S = 900


@dataclass(frozen=True)
class Block:
    """One ```sh block: where it is, its text and the marker on the line before it."""

    page: Path
    line: int  # 1-based line of the opening fence
    text: str
    directive: str | None

    @property
    def name(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"

    @property
    def parse_only(self) -> bool:
        return self.directive is not None and PARSE_ONLY.fullmatch(self.directive) is not None

    @property
    def expected_exit(self) -> int:
        found = EXIT.fullmatch(self.directive or "")
        return int(found["code"]) if found else 0


def sh_blocks(page: Path) -> list[Block]:
    """The page's ```sh blocks, in order."""
    lines = page.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        if not lines[i].startswith("```"):
            i += 1
            continue
        end = next((j for j in range(i + 1, len(lines)) if lines[j].strip() == "```"), None)
        assert end is not None, f"{page.name}:{i + 1}: an unclosed code fence"
        if lines[i].strip() == "```sh":
            marker = MARKER.fullmatch(lines[i - 1].strip()) if i else None
            text = "\n".join(lines[i + 1 : end]) + "\n"
            directive = marker["directive"] if marker else None
            blocks.append(Block(page, i + 1, text, directive))
        i = end + 1
    return blocks


BLOCKS = [block for page in PAGES for block in sh_blocks(page)]
RUN = [b for b in BLOCKS if not b.parse_only]


def commands(script: str) -> list[list[str]]:
    """The simple commands of a script: continuations joined, comments dropped, split at
    `&&`, `||`, `;`, `|` and `&` (enough for the documentation's one-liners)."""
    found: list[list[str]] = []
    for line in script.replace("\\\n", " ").splitlines():
        lexer = shlex.shlex(line, posix=True, punctuation_chars=True)
        lexer.whitespace_split = True
        lexer.commenters = "#"
        current: list[str] = []
        for token in lexer:
            if token in SEPARATORS:
                found.append(current)
                current = []
            else:
                current.append(token)
        found.append(current)
    return [c for c in found if c]


class DocsRunner:
    """The session's runs of the blocks (`RUN`), each run once, in its page's working copy.

    `run(block)` first runs the page's earlier blocks not run yet, so a page's blocks see
    each other's outputs in the page's order whichever test asks first."""

    def __init__(self, factory: pytest.TempPathFactory) -> None:
        self._factory = factory
        self._dirs: dict[Path, Path] = {}
        self._runs: dict[Block, subprocess.CompletedProcess] = {}

    def workdir(self, page: Path) -> Path:
        """The page's working copy, made on first use."""
        if page not in self._dirs:
            folder = self._factory.mktemp(page.stem)
            for name in COPIED:
                shutil.copytree(ROOT / name, folder / name)
            self._dirs[page] = folder
        return self._dirs[page]

    def run(self, block: Block) -> subprocess.CompletedProcess:
        """The block's run (stdout and stderr captured as text)."""
        assert not block.parse_only, f"{block.name} is parse-only"
        for earlier in RUN:
            if earlier.page == block.page and earlier.line <= block.line:
                if earlier not in self._runs:
                    self._runs[earlier] = self._bash(earlier)
        return self._runs[block]

    def _bash(self, block: Block) -> subprocess.CompletedProcess:
        bin_dir = str(Path(sys.executable).parent)
        env = {**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", "")}
        env["MPLBACKEND"] = "Agg"
        return subprocess.run(
            ["bash", "-e", "-u", "-o", "pipefail", "-c", block.text],
            cwd=self.workdir(block.page),
            env=env,
            capture_output=True,
            text=True,
            timeout=RUN_TIMEOUT_S,
            check=False,
        )


def failure(block: Block, proc: subprocess.CompletedProcess) -> str:
    """What a run that did not exit as documented prints: the block and its output's tail."""
    output = (proc.stdout + proc.stderr)[-3000:]
    return (
        f"{block.name} exited with {proc.returncode}, expected {block.expected_exit}:\n"
        f"{block.text}\n--- output (tail) ---\n{output}"
    )
