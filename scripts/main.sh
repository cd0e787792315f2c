#!/usr/bin/env bash
# Set up .venv if needed, then plan the two-mobile-robot factory of the paper's Fig. 8, write
# its plan (JSON) and Gantt chart (PNG) to out/, and run it in MuJoCo (kinematic mode) with
# its report (JSON), video (MP4) and six frames of it (PNG, as in the README).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/venv.sh"
cd "$ROOT"
mkdir -p out
mhandling plan two_arms_two_mobiles --json out/two_arms_two_mobiles.plan.json
mhandling gantt two_arms_two_mobiles -o out/two_arms_two_mobiles.gantt.png
mhandling run two_arms_two_mobiles --json out/two_arms_two_mobiles.run.json \
  --video out/two_arms_two_mobiles.mp4 --frames out/two_arms_two_mobiles.frames.png
echo "wrote out/two_arms_two_mobiles.{plan.json,gantt.png,run.json,mp4,frames.png}"
