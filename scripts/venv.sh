#!/usr/bin/env bash
# Create .venv in the repository root when it is missing and install mhandling into it through
# the lock (scripts/constraints.txt: the exact versions the committed results were measured
# with). Sourced by scripts/main.sh and scripts/test.sh; safe to run again: it installs again
# only when pyproject.toml or the lock is newer than the last install.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
LOCK="$ROOT/scripts/constraints.txt"
STAMP="$VENV/.mhandling-installed"
if [ ! -x "$VENV/bin/python" ]; then
  echo "creating $VENV" >&2
  python3 -m venv "$VENV"
fi
if [ ! -f "$STAMP" ] || [ "$ROOT/pyproject.toml" -nt "$STAMP" ] || [ "$LOCK" -nt "$STAMP" ]; then
  echo "installing mhandling and its locked dependencies into $VENV" >&2
  "$VENV/bin/python" -m pip install --quiet --upgrade pip -c "$LOCK"
  # The CPU build of torch first: an unpinned torch (asked for by stable-baselines3) would
  # download a CUDA build of several GB instead.
  "$VENV/bin/python" -m pip install --quiet torch -c "$LOCK"
  "$VENV/bin/python" -m pip install --quiet -e "$ROOT[dev]" -c "$LOCK"
  touch "$STAMP"
fi
export PATH="$VENV/bin:$PATH"
