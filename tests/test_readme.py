"""The README's parameter tables match the nodes' declarations; its commands exist."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_parameter_tables_match_the_code():
    result = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'readme_tables.py'), '--check'],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_scripts_named_in_readme_exist():
    text = (ROOT / 'README.md').read_text()
    names = set(re.findall(r'scripts/[A-Za-z0-9_]+\.(?:sh|py)', text))
    assert names, 'README names no scripts'
    missing = [n for n in names if not (ROOT / n).is_file()]
    assert not missing, missing
