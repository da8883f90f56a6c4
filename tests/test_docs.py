"""Every code block in README.md and docs/*.md runs as written.

Each page runs in a fresh folder of its own, its blocks in page order, each block on its own
(a Python block is a standalone script, a shell block a standalone shell command), so a
block may only rely on files, never on another block's variables. A block is labelled with
its language:

- ``python``: run as a script; ``bash``: run with ``bash -e -o pipefail``; ``console``: the
  ``$ `` lines are run as commands;
- ``yaml``, ``json``, ``csv``: parsed (a robot file is loaded and validated);
- ``text``: not run (usage synopses, listings).

An HTML comment on the line before a block's fence says more about it:

- ``<!-- docs-test: file=NAME -->``: the block is the content of a data file that the page's
  commands use; every such file of a page is written before the page's commands run;
- ``<!-- docs-test: output-of=COMMAND -->``: the block is what COMMAND prints (it is run,
  after the page's earlier blocks, and its output compared line by line);
- ``<!-- docs-test: same-as=PAGE -->``: a shell block whose every command is also a command
  of a runnable block of PAGE (a path from the repository's root; comments and spacing
  aside), so it runs there and not twice (the README's summaries of the docs pages);
- ``<!-- docs-test: skip REASON -->``: not run, for the reason given.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

import cablekit as ck

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUN = {"python", "bash", "console"}
PARSE = {"yaml", "json", "csv"}
LANGUAGES = RUN | PARSE | {"text"}
# Slow pages: they run a reproduction, a Monte Carlo or a design study as written.
SLOW = {"README.md", "calibration.md", "design.md", "reproduce.md", "simulation.md", "workspace.md"}

_FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```[ \t]*$", re.S | re.M)
_MARK = re.compile(r"<!--\s*docs-test:\s*(file=|output-of=|same-as=|skip\b)\s*(.*?)\s*-->\s*$")


@dataclass(frozen=True)
class Block:
    page: Path
    line: int
    lang: str
    body: str
    mark: str = ""  # "file", "output-of", "same-as" or "skip"
    arg: str = ""

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    text = page.read_text(encoding="utf-8")
    out = []
    for m in _FENCE.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        mk = _MARK.search(before)
        mark, arg = "", ""
        if mk:
            mark = mk.group(1).rstrip("=")
            arg = mk.group(2).strip().strip('"')
        out.append(Block(page, line, m.group(1), m.group(2), mark, arg))
    return out


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    env["MPLBACKEND"] = "Agg"
    env["COLUMNS"] = "100"
    env.pop("FORCE_COLOR", None)
    env["NO_COLOR"] = "1"
    return env


def _run(cmd: list[str], cwd: Path, block: Block, timeout: float = 1200) -> str:
    # The examples folder is reachable from the page's folder, as from a checkout.
    res = subprocess.run(cmd, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=timeout)
    if res.returncode != 0:
        pytest.fail(
            f"{block.where}: the {block.lang} block failed with exit status {res.returncode}\n"
            f"--- block ---\n{block.body}\n--- stdout ---\n{res.stdout[-3000:]}\n"
            f"--- stderr ---\n{res.stderr[-3000:]}"
        )
    return res.stdout


def _output(command: str, cwd: Path) -> str:
    """What a command prints, stdout then stderr, whatever its exit status (error examples)."""
    res = subprocess.run(
        ["bash", "-o", "pipefail", "-c", command],
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=1200,
    )
    return res.stdout + res.stderr


def _commands(block: Block) -> str:
    if block.lang == "console":
        return "\n".join(ln[2:] for ln in block.body.splitlines() if ln.startswith("$ "))
    return block.body


def _shell_commands(block: Block) -> list[str]:
    """The block's commands, one per logical line: continuations joined, comments and
    repeated spaces dropped."""
    text = _commands(block).replace("\\\n", " ")
    out = []
    for line in text.splitlines():
        words = shlex.split(line, comments=True)
        if words:
            out.append(shlex.join(words))
    return out


def _check_same_as(block: Block) -> None:
    assert block.lang in ("bash", "console"), f"{block.where}: same-as is for shell blocks"
    other = ROOT / block.arg
    assert other.is_file() and other != block.page, f"{block.where}: no page {block.arg!r}"
    there = {
        c
        for b in blocks(other)
        if b.lang in ("bash", "console") and not b.mark
        for c in _shell_commands(b)
    }
    missing = [c for c in _shell_commands(block) if c not in there]
    assert not missing, f"{block.where}: not run by a block of {block.arg}: {missing}"


def _parse(block: Block, cwd: Path) -> None:
    if block.lang == "json":
        json.loads(block.body)
    elif block.lang == "csv":
        rows = list(csv.reader(io.StringIO(block.body)))
        assert rows and all(len(r) == len(rows[0]) for r in rows), block.where
    else:
        data = yaml.safe_load(block.body)
        if isinstance(data, dict) and "cables" in data and "platform" in data:
            path = cwd / f"robot-{block.line}.yaml"
            path.write_text(block.body, encoding="utf-8")
            ck.load_robot(path)  # a robot file in the docs is a valid robot file


def _setup(cwd: Path) -> None:
    # Pages refer to the repository's examples as from a checkout's root.
    (cwd / "examples").symlink_to(ROOT / "examples")


def _page_id(page: Path) -> str:
    return page.name


@pytest.mark.parametrize(
    "page",
    [pytest.param(p, marks=[pytest.mark.slow] if p.name in SLOW else []) for p in PAGES],
    ids=_page_id,
)
def test_every_code_block_runs(page: Path, tmp_path: Path):
    todo = blocks(page)
    bad = [b.where for b in todo if b.lang not in LANGUAGES]
    assert not bad, f"code blocks without a known language label ({sorted(LANGUAGES)}): {bad}"
    _setup(tmp_path)
    for b in todo:
        if b.mark == "file":
            (tmp_path / b.arg).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / b.arg).write_text(b.body, encoding="utf-8")
    for b in todo:
        if b.mark == "same-as":
            _check_same_as(b)
            continue
        if b.mark in ("skip", "file"):
            if b.mark == "skip":
                assert b.arg, f"{b.where}: a skipped block must say why"
            elif b.lang in PARSE:
                _parse(b, tmp_path)
            continue
        if b.mark == "output-of":
            got = _output(b.arg, tmp_path)
            want = [ln.rstrip() for ln in b.body.rstrip("\n").splitlines()]
            have = [ln.rstrip() for ln in got.rstrip("\n").splitlines()]
            assert have == want, f"{b.where}: `{b.arg}` prints\n" + "\n".join(have)
            continue
        if b.lang == "python":
            script = tmp_path / f"block_{b.line}.py"
            script.write_text(b.body, encoding="utf-8")
            _run([sys.executable, str(script)], tmp_path, b)
        elif b.lang in ("bash", "console"):
            _run(["bash", "-e", "-o", "pipefail", "-c", _commands(b)], tmp_path, b)
        elif b.lang in PARSE:
            _parse(b, tmp_path)


def test_markers_are_well_formed():
    """A docs-test comment that the harness does not understand is an error, not ignored."""
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for m in re.finditer(r"<!--\s*docs-test:(.*?)-->", text):
            assert _MARK.search(m.group(0)), f"{page.name}: malformed marker {m.group(0)!r}"
        for b in blocks(page):
            if b.mark == "output-of":
                shlex.split(b.arg)


def test_same_as_names_a_command_the_page_does_not_run(tmp_path):
    """A README summary that drifts from its page fails; the page's skipped blocks do not count."""
    page = ROOT / "docs" / "workspace.md"
    ok = Block(
        ROOT / "README.md",
        1,
        "bash",
        "cablekit   workspace cdsmg-b --json  # note\n",
        "same-as",
        "docs/workspace.md",
    )
    _check_same_as(ok)
    assert page.is_file()
    drifted = Block(
        ROOT / "README.md",
        1,
        "bash",
        "cablekit workspace cdsmg-b --step 0.3\n",
        "same-as",
        "docs/workspace.md",
    )
    with pytest.raises(AssertionError, match="--step 0.3"):
        _check_same_as(drifted)
    with pytest.raises(AssertionError, match="no page"):
        _check_same_as(Block(ROOT / "README.md", 1, "bash", "ls\n", "same-as", "docs/none.md"))
