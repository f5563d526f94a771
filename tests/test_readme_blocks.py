"""The README command blocks run as written, in order, on the built workspace.

Every ```bash / ```python block of a README runs here unless the line before it says why not:
``<!-- not-run-here: REASON -->`` (needs apt ROS, a robot, minutes, or it is a synopsis). Each
README's bash blocks run in one shell from the repository root, its python blocks in one
interpreter, so a later block can use what an earlier one made.
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
READMES = sorted([ROOT / 'README.md', ROOT / 'CONTRIBUTING.md', *ROOT.glob('src/*/README.md'),
                  *ROOT.glob('firmware/*/README.md')])
FENCE = re.compile(r'^```(\w*)\s*$')
SKIP = re.compile(r'^<!--\s*not-run-here:\s*(.*?)\s*-->$')
RUNNABLE = {'bash': 'bash', 'sh': 'bash', 'python': 'python'}


@dataclasses.dataclass
class Block:
    path: pathlib.Path
    line: int
    language: str
    text: str
    skip: str | None  # the reason, '' when the marker gives none

    def __str__(self) -> str:
        return f'{self.path.relative_to(ROOT)}:{self.line}'


def blocks(path: pathlib.Path) -> list[Block]:
    out, lines = [], path.read_text().splitlines()
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        end = next(j for j in range(i + 1, len(lines)) if lines[j].startswith('```'))
        before = next((lines[j] for j in range(i - 1, -1, -1) if lines[j].strip()), '')
        skip = SKIP.match(before.strip())
        out.append(Block(path, i + 1, m.group(1), '\n'.join(lines[i + 1:end]) + '\n',
                         skip.group(1) if skip else None))
        i = end + 1
    return out


def runnable(path: pathlib.Path) -> list[Block]:
    return [b for b in blocks(path) if b.language in RUNNABLE and b.skip is None]


def test_every_skipped_block_says_why():
    marked = [b for p in READMES for b in blocks(p) if b.skip is not None]
    assert marked, 'no block is marked: is the marker still parsed?'
    assert all(b.skip for b in marked), [str(b) for b in marked if not b.skip]


def test_there_are_blocks_to_run():
    assert sum(len(runnable(p)) for p in READMES) >= 3


@pytest.mark.parametrize('readme', [p for p in READMES if runnable(p)],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_readme_blocks_run_in_order(readme, ros_domain, tmp_path):
    env = {**os.environ, 'MPLBACKEND': 'Agg', 'HOME': str(tmp_path)}
    for language in ('bash', 'python'):
        mine = [b for b in runnable(readme) if RUNNABLE[b.language] == language]
        if not mine:
            continue
        script = '\n'.join(f'# --- {b}\n{b.text}' for b in mine)
        cmd = (['bash', '-eo', 'pipefail', '-c', script] if language == 'bash'
               else [sys.executable, '-c', script])
        result = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                                timeout=60)
        assert result.returncode == 0, (f'{", ".join(map(str, mine))} failed:\n'
                                        f'{result.stdout[-3000:]}\n{result.stderr[-3000:]}')
