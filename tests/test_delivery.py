"""Every bundled scenario, run end to end in the kinematic mode (mhandling.pipeline): planned with
the kinematic check, executed in MuJoCo, every object delivered at its goal within the
executor's tolerances, and no collision recorded by the run's own check; the assembly's parts
end ready to be put together."""

from __future__ import annotations

import functools
import math
from typing import Any

import mujoco
import numpy as np
import pytest

from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import Scenario, load_scenario
from mhandling.pipeline import run_scenario
from mhandling.sim.execution.executor import POS_TOLERANCE, ROT_TOLERANCE
from mhandling.sim.execution.motions import Motions
from mhandling.sim.grasp.poses import Pose
from mhandling.sim.scene.builder import models_dir

#: runs longer than about 20 s on this machine (whole run: scene, kinematic plan, execution)
SLOW = {"assembly_chain"}

SCENARIOS = [
    pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in sorted(bundled_scenarios())
]


@functools.cache
def _scenario(name: str) -> Scenario:
    return load_scenario(bundled_scenarios()[name])


@functools.cache
def _report(name: str) -> dict[str, Any]:
    return run_scenario(_scenario(name), durations="nominal")  # the paper's plans


@pytest.mark.parametrize("name", SCENARIOS)
def test_the_kinematic_run_delivers_every_object_without_a_collision(name: str) -> None:
    scenario = _scenario(name)
    report = _report(name)
    queue = [o.name for o in scenario.objects]
    assert report["skipped"] == [], report["plan"]["objects"]
    assert report["undelivered"] == [], {
        n: r["failure"] for n, r in report["objects"].items() if not r["delivered"]
    }
    assert sorted(report["delivered"]) == sorted(queue)
    assert report["collisions"] == []
    for obj in queue:
        r = report["objects"][obj]
        assert r["delivered"] and r["failure"] == "", obj
        assert r["position_error"] <= POS_TOLERANCE, obj
        assert r["orientation_error"] <= ROT_TOLERANCE, obj
        assert r["delivered_at"] is not None
    assert (
        0.0
        < report["executed_makespan"]
        <= max(r["delivered_at"] for r in report["objects"].values())
    )


def test_without_the_retreat_the_released_object_is_dragged_through_the_fingers(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the run's collision check at work: when KL lets go of a cylinder on M1's tray and stays
    # where it is, M1 drives the cylinder out through KL's open fingers
    monkeypatch.setattr(Motions, "add_retreat", lambda self, task: None)
    report = run_scenario(_scenario("two_arms_one_mobile"), durations="nominal")
    assert report["collisions"], "expected the check to see the fingers in the cylinder"
    assert all("KL/gripper/" in c and "/cylinder_collision" in c for c in report["collisions"])


#: how far off the socket's groove axis [m] the peg may stand: the 3 mm clearance per side of
#: the hole, so that a straight move along the axis takes the stem in
INSERT_LATERAL = 0.003
#: how far the peg may be turned from the socket's frame [rad] to count as aligned
INSERT_ANGLE = math.radians(2.0)
#: how far beyond the groove's open face [m] the peg's stem may stand, at most
INSERT_REACH = 0.10


def _final_pose(report: dict[str, Any], obj: str) -> Pose:
    p = report["objects"][obj]["pose"]
    return Pose.of(p["position"], np.asarray(p["quaternion"], dtype=float))


def _extent(model_file: str, geom: str | None = None) -> np.ndarray:
    """The largest x, y, z [m] that the collision geoms (or one geom) of an object file reach
    in its body frame."""
    model = mujoco.MjModel.from_xml_path(str(models_dir() / "objects" / model_file))
    collision = [g for g in range(model.ngeom) if model.geom_group[g] == 3]
    ids = [model.geom(geom).id] if geom else collision
    return np.max([model.geom_pos[g] + model.geom_size[g] for g in ids], axis=0)


def assert_ready_to_insert(
    report: dict[str, Any], peg: str = "peg", socket: str = "socket"
) -> None:
    """The peg of a run's report stands ready to be put into the socket: turned as the socket's
    ``peg_target`` wants it (within :data:`INSERT_ANGLE`), on the socket's groove axis (its
    +x, within :data:`INSERT_LATERAL`, on the same surface), in front of the groove's open face
    and clear of it, at most :data:`INSERT_REACH` beyond it."""
    s, p = _final_pose(report, socket), _final_pose(report, peg)
    assert s.matrix[:, 2] @ np.array([0.0, 0.0, 1.0]) > math.cos(INSERT_ANGLE), "socket tilted"
    assert p.angle_to(s) < INSERT_ANGLE, (p, s)
    x, y, z = s.matrix.T @ (p.pos - s.pos)  # the peg's body origin in the socket's frame
    assert abs(y) < INSERT_LATERAL and abs(z) < INSERT_LATERAL, (x, y, z)
    face = _extent("assembly_socket.xml")[0]  # the groove's open face
    stem = _extent("assembly_peg.xml", "peg_stem")[0]  # half the stem's width
    assert face < x - stem <= face + INSERT_REACH, (x, face, stem)


def test_the_kinematic_run_leaves_the_peg_ready_to_insert_into_the_socket() -> None:
    assert_ready_to_insert(_report("assembly"))
