#!/usr/bin/env bash
# Show that a change leaves the behaviour as it was: for two commits, write the plans and the
# kinematic run reports of the six bundled scenarios (scripts/outputs.sh), the plans of
# generated factories (scripts/plan_outputs.py) and seeded episodes of every environment
# (scripts/env_outputs.py), each from a checkout of that commit, and compare them
# (scripts/compare_outputs.py: plans byte-identical, run reports and episodes equal).
#
#   bash scripts/check_unchanged.sh BEFORE [AFTER] [kinematic|physics]
#
# BEFORE and AFTER are git revisions (AFTER defaults to HEAD). It runs with the repository's
# .venv (made by scripts/venv.sh), or with the venv MHANDLING_VENV names, and exits 0 when
# everything is equal, 1 otherwise. Both checkouts run with the same installed dependencies.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BEFORE="${1:?usage: check_unchanged.sh BEFORE [AFTER] [kinematic|physics]}"
AFTER="${2:-HEAD}"
MODE="${3:-kinematic}"
if [ -n "${MHANDLING_VENV:-}" ]; then
  export PATH="$MHANDLING_VENV/bin:$PATH"
else
  source "$ROOT/scripts/venv.sh"
fi
WORK="$(mktemp -d)"
cleanup() {
  for side in before after; do
    git -C "$ROOT" worktree remove --force "$WORK/$side" 2>/dev/null || true
  done
  rm -rf "$WORK"
}
trap cleanup EXIT
for side in before after; do
  rev="$BEFORE"; [ "$side" = after ] && rev="$AFTER"
  git -C "$ROOT" worktree add --quiet --detach "$WORK/$side" "$rev"
  echo "== $side: $(git -C "$ROOT" log -1 --format='%h %s' "$rev" | cut -c1-90)"
  (
    cd "$WORK/$side"
    export PYTHONPATH="$WORK/$side"
    bash "$ROOT/scripts/outputs.sh" "$WORK/out-$side" "$MODE" >/dev/null
    python "$ROOT/scripts/plan_outputs.py" "$WORK/plans-$side" >/dev/null
    python "$ROOT/scripts/env_outputs.py" "$WORK/envs-$side" >/dev/null
  )
done
status=0
python "$ROOT/scripts/compare_outputs.py" "$WORK/out-before" "$WORK/out-after" || status=1
python "$ROOT/scripts/compare_outputs.py" "$WORK/plans-before" "$WORK/plans-after" | tail -n 1 || status=1
python "$ROOT/scripts/compare_outputs.py" "$WORK/envs-before" "$WORK/envs-after" || status=1
n=$(ls "$WORK/plans-before" | wc -l)
if [ "$status" = 0 ]; then
  echo "unchanged: 6 scenarios (plans and $MODE runs), $n generated plans, the environments' episodes"
else
  echo "CHANGED (see above)"
fi
exit "$status"
