"""Compare two folders written by ``scripts/outputs.sh`` (or ``plan_outputs.py``,
``env_outputs.py``): plans must be byte-identical, run reports and episodes equal as JSON
(same executed makespan, delivery, timeline and everything else).

Usage: ``python scripts/compare_outputs.py BEFORE_DIR AFTER_DIR [TOLERANCE]``; exit 0 when every
file of BEFORE has an equal counterpart in AFTER, 1 otherwise (each difference named). With a
TOLERANCE, numbers of run reports may differ by that much (absolute) and a quaternion may be
the same rotation with the other sign: for physics runs across MuJoCo releases, whose
dynamics agree to round-off only.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def _summary(report: dict[str, Any]) -> str:
    if "executed_makespan" not in report:  # not a run report: episodes of the environments
        return f"{len(report)} entries"
    return (
        f"executed {report.get('executed_makespan')} s, "
        f"delivered {len(report.get('delivered') or [])}, "
        f"collisions {len(report.get('collisions') or [])}"
    )


def _equal(a: Any, b: Any, tolerance: float, key: str = "") -> bool:
    """Whether two JSON values are equal, numbers within ``tolerance``, quaternions up to sign."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k], tolerance, k) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return False
        if key == "quaternion" and tolerance > 0 and all(isinstance(x, float) for x in a + b):
            flipped = [-x for x in b]
            return _equal(a, b, tolerance) or _equal(a, flipped, tolerance)
        return all(_equal(x, y, tolerance) for x, y in zip(a, b, strict=True))
    both_numbers = isinstance(a, int | float) and isinstance(b, int | float)
    if both_numbers and not isinstance(a, bool) and not isinstance(b, bool):
        return bool(a == b or abs(a - b) <= tolerance)  # a == b: infinities too
    return bool(a == b)


def compare(before: Path, after: Path, tolerance: float = 0.0) -> list[str]:
    """The differences between the outputs in ``before`` and ``after``, one line each (numbers
    of run reports within ``tolerance``)."""
    problems = []
    files = sorted(before.glob("*.json"))
    if not files:
        problems.append(f"{before}: no outputs")
    for old in files:
        new = after / old.name
        if not new.is_file():
            problems.append(f"{new}: missing")
            continue
        if old.name.endswith(".plan.json"):
            if old.read_bytes() != new.read_bytes():
                problems.append(f"{old.name}: plans differ")
            else:
                print(f"{old.name}: identical")
            continue
        a, b = json.loads(old.read_text()), json.loads(new.read_text())
        if not _equal(a, b, tolerance):
            keys = sorted(k for k in set(a) | set(b) if not _equal(a.get(k), b.get(k), tolerance))
            problems.append(
                f"{old.name}: {', '.join(keys)} differ ({_summary(a)} -> {_summary(b)})"
            )
        else:
            how = f"within {tolerance:g}" if tolerance else "equal"
            print(f"{old.name}: {how} ({_summary(a)})")
    return problems


def main() -> int:
    if len(sys.argv) not in (3, 4):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    tolerance = float(sys.argv[3]) if len(sys.argv) == 4 else 0.0
    problems = compare(Path(sys.argv[1]), Path(sys.argv[2]), tolerance)
    for line in problems:
        print(line)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
