"""Every ``sh`` and ``python`` block of the README, the changelog and ``docs/`` runs.

A block runs in a temporary folder that links what the examples read from the
checkout (``build/``'s FMUs, ``examples/``, ``tools/``, ...) and a ``.venv``
that is this interpreter's environment; ``results/`` and anything else a block
writes land in that folder, never in the working tree.  The blocks of one file
run in order in one folder, so a later block may read what an earlier one
wrote.  An HTML comment right before a block changes how it runs
(docs/dev/documentation.md):

``<!-- docs-test: skip REASON -->``
    not run; the reason is required;
``<!-- docs-test: sub OLD => NEW -->``
    OLD replaced by NEW (every occurrence) before the block runs, to run it on
    small sizes; a substitution that matches nothing is an error;
``<!-- docs-test: before COMMAND -->``
    a shell command run first, in the same folder (the inputs a block reads).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SOURCES = (ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").rglob("*.md")))
LANGUAGES = {"sh": "shell", "bash": "shell", "shell": "shell", "python": "python"}
#: What a block may not take longer than [s]: the sizes are small (a ten-second
#: run takes about 0.5 s; a Dask cluster a few seconds to start).
TIMEOUT = 240
_FENCE = re.compile(r"^```\s*([\w-]*)\s*$")
_DIRECTIVE = re.compile(r"^<!--\s*docs-test:\s*(\w+)\s*(.*?)\s*-->\s*$")


class DirectiveError(ValueError):
    """A ``docs-test`` comment that the test does not understand."""


@dataclass
class Block:
    source: Path
    line: int  #: line of the opening fence, 1-based
    language: str  #: "shell" or "python"
    text: str
    skip: str | None = None
    subs: list = field(default_factory=list)
    before: list = field(default_factory=list)

    @property
    def name(self) -> str:
        return f"{self.source.relative_to(ROOT)}:{self.line}"

    def code(self) -> str:
        text = self.text
        for old, new in self.subs:
            if old not in text:
                raise DirectiveError(f"{self.name}: 'sub {old} => {new}' matches nothing")
            text = text.replace(old, new)
        return text


def parse_blocks(path: Path, text: str | None = None) -> list[Block]:
    """The runnable blocks of the Markdown file ``path``, with their directives."""
    lines = (path.read_text(encoding="utf-8") if text is None else text).splitlines()
    blocks, pending, i = [], [], 0
    while i < len(lines):
        line = lines[i]
        directive = _DIRECTIVE.match(line)
        fence = _FENCE.match(line)
        if directive:
            pending.append((i + 1, directive.group(1), directive.group(2)))
        elif fence:
            end = next((j for j in range(i + 1, len(lines)) if lines[j].strip() == "```"), None)
            if end is None:
                raise DirectiveError(f"{path}:{i + 1}: a code block that is not closed")
            language = LANGUAGES.get(fence.group(1))
            if language:
                block = Block(path, i + 1, language, "\n".join(lines[i + 1 : end]) + "\n")
                for where, kind, arg in pending:
                    _apply(block, kind, arg, f"{path}:{where}")
                blocks.append(block)
            elif pending:
                raise DirectiveError(
                    f"{path}:{pending[0][0]}: a docs-test comment before "
                    f"a block that is not run ({fence.group(1) or 'no language'})"
                )
            pending, i = [], end
        elif line.strip() and pending:
            raise DirectiveError(
                f"{path}:{pending[0][0]}: a docs-test comment not right before a code block"
            )
        i += 1
    if pending:
        raise DirectiveError(f"{path}:{pending[0][0]}: a docs-test comment after the last block")
    return blocks


def _apply(block: Block, kind: str, arg: str, where: str) -> None:
    if kind == "skip":
        if not arg:
            raise DirectiveError(f"{where}: 'skip' needs a reason")
        block.skip = arg
    elif kind == "sub":
        old, sep, new = arg.partition(" => ")
        if not sep or not old:
            raise DirectiveError(f"{where}: expected 'sub OLD => NEW', got {arg!r}")
        block.subs.append((old, new))
    elif kind == "before":
        if not arg:
            raise DirectiveError(f"{where}: 'before' needs a command")
        block.before.append(arg)
    else:
        raise DirectiveError(f"{where}: unknown docs-test directive {kind!r}")


def _all_blocks() -> list[Block]:
    return [b for path in SOURCES if path.is_file() for b in parse_blocks(path)]


def _workspace(folder: Path) -> Path:
    """A folder that looks like the checkout to the examples, writable only in itself."""
    for entry in ROOT.iterdir():
        if entry.name in ("build", "results", ".venv", ".git"):
            continue
        (folder / entry.name).symlink_to(entry)
    # build/ is a real folder so that a block may add to it (the C host, build/fmu).
    (folder / "build").mkdir()
    if (ROOT / "build").is_dir():
        for entry in (ROOT / "build").iterdir():
            (folder / "build" / entry.name).symlink_to(entry)
    (folder / ".venv").symlink_to(sys.prefix)
    return folder


def _run(block: Block, folder: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    script = "".join(f"{command}\n" for command in block.before)
    if block.language == "shell":
        args = ["bash", "-e", "-o", "pipefail", "-c", script + block.code()]
    else:
        if script:
            subprocess.run(
                ["bash", "-e", "-c", script], cwd=folder, env=env, check=True, timeout=TIMEOUT
            )
        args = [sys.executable, "-c", block.code()]
    return subprocess.run(
        args, cwd=folder, env=env, capture_output=True, text=True, timeout=TIMEOUT
    )


_BLOCKS = _all_blocks()
_FILES = sorted({b.source for b in _BLOCKS})


@pytest.fixture(scope="module")
def workspaces(tmp_path_factory):
    return {path: _workspace(tmp_path_factory.mktemp("docs-example")) for path in _FILES}


@pytest.mark.slow
@pytest.mark.parametrize("block", _BLOCKS, ids=[b.name for b in _BLOCKS])
def test_code_block_runs(block, workspaces):
    if block.skip:
        # Not a pytest skip (CI allows none): the block is marked as not run, on purpose.
        return
    if not (ROOT / "build" / "FurutaPendulum.fmu").is_file():
        pytest.skip("the FMUs are not built: run 'make fmu' (make test does it)")
    done = _run(block, workspaces[block.source])
    assert done.returncode == 0, (
        f"{block.name} failed (exit status {done.returncode}):\n{block.code()}\n"
        f"--- stdout\n{done.stdout[-3000:]}\n--- stderr\n{done.stderr[-3000:]}"
    )


def test_there_are_blocks_and_every_skip_has_a_reason():
    assert any(b.source.name == "README.md" for b in _BLOCKS)
    assert sum(1 for b in _BLOCKS if not b.skip) >= 10
    assert all(b.skip is None or b.skip.strip() for b in _BLOCKS)


def test_a_substitution_that_matches_nothing_fails():
    text = "<!-- docs-test: sub --t-end 10 => --t-end 1 -->\n```sh\necho hello\n```\n"
    (block,) = parse_blocks(ROOT / "x.md", text)
    with pytest.raises(DirectiveError, match="matches nothing"):
        block.code()


@pytest.mark.parametrize(
    "text, message",
    [
        ("<!-- docs-test: skip -->\n```sh\necho\n```\n", "needs a reason"),
        ("<!-- docs-test: skipp why -->\n```sh\necho\n```\n", "unknown docs-test directive"),
        ("<!-- docs-test: skip why -->\n\nsome text\n```sh\necho\n```\n", "not right before"),
        ("<!-- docs-test: skip why -->\n```text\noutput\n```\n", "not run"),
        ("<!-- docs-test: sub a -> b -->\n```sh\necho a\n```\n", "expected 'sub OLD => NEW'"),
    ],
)
def test_a_malformed_directive_is_an_error(text, message):
    with pytest.raises(DirectiveError, match=message):
        parse_blocks(ROOT / "x.md", text)


def test_directives_apply_to_the_next_block_only():
    text = (
        "<!-- docs-test: sub one => two -->\n<!-- docs-test: before echo first -->\n"
        "```python\nprint('one')\n```\n\n```sh\necho one\n```\n"
    )
    first, second = parse_blocks(ROOT / "x.md", text)
    assert first.code() == "print('two')\n" and first.before == ["echo first"]
    assert second.code() == "echo one\n" and not second.subs and not second.before
