#!/usr/bin/env bash
# Make the lock anew: resolve mhandling[dev] in a fresh virtual environment WITHOUT the current
# lock, then write every installed version to scripts/constraints.txt.
#
#   bash scripts/lock.sh                      # the newest releases pyproject.toml's bounds allow
#   bash scripts/lock.sh 'mujoco==4.1.*'      # ... with extra requirements (pins, upgrades)
#
# An upgrade is deliberate: after this, run `bash scripts/test.sh` (it reinstalls .venv from
# the new lock), re-measure the committed results (see the README), and commit the lock with
# them.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
LOCK="$ROOT/scripts/constraints.txt"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
python3 -m venv "$TMP/venv"
PY="$TMP/venv/bin/python"
"$PY" -m pip install --quiet --upgrade pip
# the CPU build of torch first (an unpinned torch would be a CUDA build of several GB)
"$PY" -m pip install --quiet "torch==2.13.0"
"$PY" -m pip install --quiet "$ROOT[dev]" "$@"
{
  echo "# The lock: the exact versions that the committed results were measured with, and that"
  echo "# scripts/venv.sh (so CI) installs through. Made by scripts/lock.sh on $(date -u +%Y-%m-%d)"
  echo "# with $("$PY" --version); edit it only through that script (see the README)."
  echo "pip==$("$PY" -m pip --version | cut -d' ' -f2)"
  "$PY" -m pip freeze --exclude-editable | grep -v '^mhandling[= @]' | sed 's/+cpu$//'
} >"$LOCK"
echo "wrote $LOCK ($(grep -vc '^#' "$LOCK") packages)"
