"""Write the plans of generated factories, for comparing the planning core before and after a
change (``scripts/compare_outputs.py`` compares the folders; plans must be byte-identical).

Usage: ``python scripts/plan_outputs.py OUT_DIR``, run from the checkout to measure with it
first on ``PYTHONPATH``. Line factories (arms, mobile robots, conveyors) and the random domains
of the tests, each planned with ``sipp`` and ``paper``, timings ``late`` and ``early``, order
``fifo``
(and ``best`` for queues of at most six objects).
"""

from __future__ import annotations

import importlib
import sys
import warnings
from pathlib import Path


def _module(new: str, old: str):  # type: ignore[no-untyped-def]
    """The module at its new path, or at its path of release 0.1."""
    try:
        return importlib.import_module(new)
    except ImportError:
        return importlib.import_module(old)


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    warnings.simplefilter("ignore", DeprecationWarning)
    generate = _module("mhandling.planning.generate", "mhandling.generate")
    solve = _module("mhandling.planning.solve", "mhandling.solve")
    jsonout = _module("mhandling.io.jsonout", "mhandling.jsonout")
    sys.path.insert(0, str(Path.cwd()))  # the checkout measured: its tests' random domains
    from tests.conftest import random_domain

    domains = {}
    for seed in range(5):
        domains[f"line-3-1-6-s{seed}"] = generate.line_factory(3, 1, 6, seed)
        domains[f"line-4-2-8-s{seed}"] = generate.line_factory(4, 2, 8, seed, grasps_per_ee=3)
        domains[f"line-4-1-8-c2-s{seed}"] = generate.line_factory(4, 1, 8, seed, n_conveyors=2)
    for seed in range(5):
        domains[f"random-s{seed}"] = random_domain(seed, 6)
    n = 0
    for name, domain in domains.items():
        for planner in ("sipp", "paper"):
            for order in ("fifo", "best") if len(domain.objects) <= 6 else ("fifo",):
                for timing in ("late", "early"):
                    plan = solve.solve(domain, planner, order, timing=timing)
                    text = jsonout.dumps(plan.to_json(), name)
                    (out / f"{name}.{planner}.{order}.{timing}.plan.json").write_text(text)
                    n += 1
    print(f"{n} plans written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
