"""Compute the motion durations of the bundled scenarios that ``envs/motion_durations.db``
lacks (a new scenario, a changed scene) and store them there, so that a fresh install plans
with motion durations at once. Run it after changing a bundled scenario or a model:

    .venv/bin/python scripts/bundled_durations.py [NAME...]
"""

from __future__ import annotations

import sys
import time

from mhandling.io.inputs import domain_of
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario
from mhandling.sim.durations import bundled_cache, motion_durations
from mhandling.sim.render import ensure_gl
from mhandling.sim.scene.builder import build_scene


def main(names: list[str]) -> None:
    ensure_gl()
    path = bundled_cache()
    for name, file in bundled_scenarios().items():
        if names and name not in names:
            continue
        scenario = load_scenario(file)
        started = time.perf_counter()
        out = motion_durations(build_scene(scenario), domain_of(scenario), cache=path)
        what = "stored" if out.cached else f"computed ({out.plannings} motion plannings)"
        print(f"{name}: {what} in {time.perf_counter() - started:.1f} s", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
