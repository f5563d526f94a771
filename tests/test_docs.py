"""The repository stands alone: every cited document is in it, and no machine path appears."""
from __future__ import annotations

import pathlib
import re
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[1]
CITATION = re.compile(r'(?<![\w/.])((?:\.\./)*docs/[\w.-]+\.md)(?:#([a-z0-9-]+))?')


def tracked_text_files() -> list[pathlib.Path]:
    out = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.split()
    files = []
    for name in out:
        path = ROOT / name
        if path.suffix in {'.py', '.md', '.yaml', '.msg', '.srv', '.action', '.h', '.cpp', '.ino',
                           '.txt', '.sh', '.toml', '.cfg', '.xml'} or path.name == 'Makefile':
            files.append(path)
    return files


def slug(heading: str) -> str:
    text = re.sub(r'[^\w\s-]', '', heading.strip().lower())
    return re.sub(r'\s', '-', text)


def anchors(doc: pathlib.Path) -> set[str]:
    return {slug(line.lstrip('#')) for line in doc.read_text().splitlines()
            if line.startswith('#')}


def test_no_tracked_file_names_a_machine_path_or_an_outside_document():
    # the workspace root and the steering repo's folder, spelled so this file does not name them
    work, shared = '/' + 'work' + '/', r'\.\./' + 'shared' + '/'
    outside = re.compile(work + '|' + shared + r'|\bMODEL\.md|\bcontracts\.md|/tmp/[a-z]+\d')
    bad = []
    for path in tracked_text_files():
        rel = str(path.relative_to(ROOT))
        if rel == 'tests/test_docs.py':
            continue
        for n, line in enumerate(path.read_text(errors='replace').splitlines(), 1):
            if outside.search(line):
                bad.append(f'{rel}:{n}: {line.strip()}')
    assert not bad, '\n'.join(bad)


def test_every_cited_docs_page_and_section_exists():
    cited = 0
    missing = []
    for path in tracked_text_files():
        rel = path.relative_to(ROOT)
        for n, line in enumerate(path.read_text(errors='replace').splitlines(), 1):
            for target, anchor in CITATION.findall(line):
                cited += 1
                # a link cites from its own directory, a comment from the repository or its package
                package = ROOT.joinpath(*rel.parts[:2]) if rel.parts[0] == 'src' else ROOT
                candidates = [(path.parent / target).resolve(), ROOT / target, package / target]
                doc = next((c for c in candidates if c.is_file()), None)
                if doc is None:
                    missing.append(f'{rel}:{n}: {target} does not exist')
                elif anchor and anchor not in anchors(doc):
                    missing.append(f'{rel}:{n}: {target} has no section #{anchor}')
    assert cited > 20
    assert not missing, '\n'.join(missing)
