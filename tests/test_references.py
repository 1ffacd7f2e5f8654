"""Comments and docs cite only files that exist in the repository (team rule; issue 13, stale references).

Scans every tracked text file for file citations: a path with a directory and a known extension
(``docs/controller.md``, ``wdm_plant_sim/plant_sim.py``, ``../../../docs/serial_protocol.md``) must
name a tracked file: from the repository root, as the tail of a tracked path (package-relative
citations), or (``../``) relative to the citing file.  A ``../`` that leaves the repository is
reported.  Not citations of repository files, so skipped: paths under a placeholder directory
(``$RUN/``, ``DIR/``, ``<dir>/``), globs, and colcon's generated trees (``ros2_ws/install/``,
``ros2_ws/build/``).
"""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = ('.py', '.md', '.yaml', '.yml', '.sh', '.txt', '.toml', '.cfg', '.ini', '.msg', '.xml')
# a/b.ext, not preceded by a path character, '$', '<', '*' or '{' (placeholders and globs)
CITATION = re.compile(r'(?<![\w/.$<>*{}~-])((?:\.\./)*[A-Za-z_][\w.-]*(?:/[\w.-]+)+'
                      r'\.(?:py|md|yaml|yml|sh|txt|toml|cfg|ini|msg))\b(?![/*])')
GENERATED = ('ros2_ws/install/', 'ros2_ws/build/', 'install/', 'build/')
# names of notes that once lived outside the repository
STALE_NAMES = ('TEAM_NOTES',)


def _tracked() -> list[str]:
    out = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True, check=True)
    return out.stdout.split()


def _citations():
    tracked = _tracked()
    for rel in tracked:
        if not rel.endswith(TEXT_SUFFIXES) or rel == 'tests/test_references.py':
            continue
        try:
            text = (ROOT / rel).read_text(encoding='utf-8')
        except (UnicodeDecodeError, FileNotFoundError):
            continue
        for lineno, line in enumerate(text.splitlines(), 1):
            for m in CITATION.finditer(line):
                yield rel, lineno, m.group(1), line


def test_cited_files_exist():
    tracked = set(_tracked())
    missing = []
    for rel, lineno, cited, _line in _citations():
        if cited.startswith(GENERATED) or cited.split('/', 1)[0].isupper():
            continue   # colcon's output, or a placeholder directory (DIR/, OUT/)
        if cited.startswith('../'):
            target = (ROOT / rel).parent.joinpath(cited).resolve()
            if not target.is_relative_to(ROOT):
                missing.append(f'{rel}:{lineno}: {cited} (outside the repository)')
            elif str(target.relative_to(ROOT)) not in tracked:
                missing.append(f'{rel}:{lineno}: {cited} (resolves to {target.relative_to(ROOT)})')
            continue
        if cited in tracked or any(t.endswith('/' + cited) for t in tracked):
            continue
        missing.append(f'{rel}:{lineno}: {cited}')
    assert not missing, 'citations of files that do not exist:\n' + '\n'.join(missing)


def test_no_stale_note_names():
    hits = []
    for rel in _tracked():
        if not rel.endswith(TEXT_SUFFIXES) or rel == 'tests/test_references.py':
            continue
        try:
            text = (ROOT / rel).read_text(encoding='utf-8')
        except (UnicodeDecodeError, FileNotFoundError):
            continue
        hits += [f'{rel}: {name}' for name in STALE_NAMES if name in text]
    assert not hits, 'references to notes that are not in the repository:\n' + '\n'.join(hits)
