#!/usr/bin/env bash
# Write the outputs that a behaviour-preserving change must leave as they are: for every
# bundled scenario its plan (JSON) and its run report (JSON) in the given mode, with the
# `mhandling` on PATH (a venv's, or PYTHONPATH=CHECKOUT for another checkout).
#
#   bash scripts/outputs.sh OUT_DIR [kinematic|physics]
#   python scripts/compare_outputs.py BEFORE_DIR AFTER_DIR
set -euo pipefail
OUT="${1:?usage: outputs.sh OUT_DIR [kinematic|physics]}"
MODE="${2:-kinematic}"
mkdir -p "$OUT"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
for name in $(mhandling scenarios); do
  mhandling plan "$name" --json "$OUT/$name.plan.json" >/dev/null
  status=0
  mhandling run "$name" --mode "$MODE" --json "$OUT/$name.$MODE.run.json" >/dev/null || status=$?
  echo "$name: plan and $MODE run written (run exit $status)"
done
