#!/usr/bin/env bash
# The lint and type gate (issue 13): .ci/run runs it before the tests.
#   bash scripts/lint.sh
#  1. ruff check: the rule set and why in ruff.toml (pyflakes, pycodestyle, bugbear, naming, import order,
#     pyupgrade), on every Python file of the repository;
#  2. mypy --strict on the pure-Python core (ros2_ws/src/wdm_core/wdm_core; settings in mypy.ini);
#  3. no stale references: comments and docs cite only files that exist (tests/test_references.py).
# Exits non-zero on the first failing step, naming it.  Sets up .venv first when needed (scripts/setup.sh).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
PY="$ROOT/.venv/bin/python"
t0=$(date +%s%N)
step() { printf '[lint] %s\n' "$1"; }
fail() { printf '[lint] FAILED: %s\n[lint] What to do: %s\n' "$1" "$2" >&2; exit 1; }

step "ruff check (ruff.toml)"
"$PY" -m ruff check --no-cache . || fail "ruff found the problems above" \
    "fix them (many: .venv/bin/ruff check --fix .); a per-line '# noqa: CODE' only with the reason beside it"

step "mypy --strict ros2_ws/src/wdm_core/wdm_core (mypy.ini)"
"$PY" -m mypy --strict --cache-dir "$ROOT/.venv/mypy-cache" ros2_ws/src/wdm_core/wdm_core \
    || fail "mypy found the type errors above in the core" \
            "fix them; a '# type: ignore[code]' only with the reason beside it"

step "stale references (tests/test_references.py)"
"$PY" -m pytest -q -p no:cacheprovider --no-header tests/test_references.py \
    || fail "a comment or doc cites a file that does not exist" "correct the citation or add the file"

ms=$(( ($(date +%s%N) - t0) / 1000000 ))
printf '[lint] passed in %d.%03d s (after set-up)\n' $((ms / 1000)) $((ms % 1000))
