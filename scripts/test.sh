#!/usr/bin/env bash
# Set up .venv if needed (through the lock), then run the checks and the test suite: lint,
# formatting, types, and pytest (slow tests included; pass -m "not slow" to leave them out).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/venv.sh"
cd "$ROOT"
ruff check .
ruff format --check .
mypy
python -m pytest "$@"
