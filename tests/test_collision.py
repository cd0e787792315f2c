"""Collision filtering on compiled models (mhandling.sim.collision): the focused copies that the
motion planner checks, and every other rewrite of collision fields, stay consistent with what
MuJoCo's compiler derives per body, so that no contact is silently lost."""

from __future__ import annotations

import functools

import mujoco
import numpy as np
import pytest

from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import load_scenario
from mhandling.sim.collision import derive_body_collision, focus_model, set_collision_fields
from mhandling.sim.motion.validity import ArmValidity, collision_model
from mhandling.sim.scene.builder import Scene, build_scene
from mhandling.sim.worlds.physics import PhysicsWorld

PENETRATION = 1e-4  #: the planner's threshold [m]
#: (scenario, arm, what the arm does: None, ("take", object) or ("hold", object))
CASES = [
    ("two_arms_two_mobiles", "KL", None),
    ("two_arms_two_mobiles", "KR", ("take", "object2")),
    ("two_arms_two_mobiles", "KL", ("hold", "object1")),
    ("dual_arm_table", "left_arm", None),
    ("dual_arm_table", "right_arm", ("hold", "cylinder_flipped")),
    ("assembly", "KR", ("take", "peg")),
    ("simple_factory", "arm1", None),
]
CONFIGURATIONS = 600  #: random configurations per case (about 4,200 in all)


@functools.cache
def _scene(name: str) -> Scene:
    return build_scene(load_scenario(bundled_scenarios()[name]))


def _consistent(model: mujoco.MjModel) -> bool:
    """Whether the per-body collision values are what MuJoCo's compiler derives from the
    geoms: the OR of their bitmasks, the largest margin + gap."""
    body = model.geom_bodyid
    contype = np.zeros(model.nbody, dtype=np.int64)
    conaffinity = np.zeros(model.nbody, dtype=np.int64)
    margin = np.zeros(model.nbody)
    np.bitwise_or.at(contype, body, model.geom_contype)
    np.bitwise_or.at(conaffinity, body, model.geom_conaffinity)
    np.maximum.at(margin, body, model.geom_margin + model.geom_gap)
    return bool(
        np.array_equal(contype, model.body_contype)
        and np.array_equal(conaffinity, model.body_conaffinity)
        and np.allclose(margin, model.body_margin)
    )


def test_the_compiler_derives_what_the_helper_derives() -> None:
    """On every bundled scene, and on a spec whose geom masks were edited and compiled again,
    :func:`derive_body_collision` reproduces the compiler's per-body values."""
    for name in sorted(bundled_scenarios()):
        model = _scene(name).model
        assert _consistent(model), name
        before = (model.body_contype.copy(), model.body_conaffinity.copy())
        derived = mujoco.MjModel.from_xml_string(_scene(name).spec.to_xml())
        derive_body_collision(derived)
        assert np.array_equal(derived.body_contype, before[0]), name
        assert np.array_equal(derived.body_conaffinity, before[1]), name
    spec = _scene("two_arms_two_mobiles").spec.copy()
    for k, geom in enumerate(spec.geoms):
        if geom.contype or geom.conaffinity:
            geom.contype, geom.conaffinity, geom.margin = 1 << (k % 5), 1 << (k % 3), 0.01 * (k % 4)
    compiled = spec.compile()
    edited = _scene("two_arms_two_mobiles").model.__copy__()
    set_collision_fields(
        edited,
        contype=compiled.geom_contype,
        conaffinity=compiled.geom_conaffinity,
        margin=compiled.geom_margin,
    )
    assert np.array_equal(edited.body_contype, compiled.body_contype)
    assert np.array_equal(edited.body_conaffinity, compiled.body_conaffinity)
    assert np.allclose(edited.body_margin, compiled.body_margin)


@pytest.mark.parametrize(("scenario", "ee", "task"), CASES)
def test_focused_validity_agrees_with_the_whole_model(
    scenario: str, ee: str, task: tuple[str, str] | None
) -> None:
    """The planner's answer (:meth:`ArmValidity.is_valid`, on the focused copy) equals the
    whole model's on random configurations: the same configuration (the held object placed in
    the gripper) checked on the unfiltered model, keeping the contacts of the kinds the copy
    reports. A copy whose per-body values are stale misses some of them (MuJoCo 4.1)."""
    scene = _scene(scenario)
    data = scene.data_at_home()
    kind, obj = task if task is not None else (None, None)
    check = ArmValidity(
        scene,
        data,
        ee,
        held_object=obj if kind == "hold" else None,
        take_object=obj if kind == "take" else None,
    )
    whole = collision_model(scene)
    probe = mujoco.MjData(whole)
    rng = np.random.default_rng(7)
    colliding = 0
    for _ in range(CONFIGURATIONS):
        q = rng.uniform(check.lower, check.upper)
        answer = check.is_valid(q)
        probe.qpos[:] = check.data.qpos  # the arm at q, a held object in its gripper
        mujoco.mj_kinematics(whole, probe)
        mujoco.mj_collision(whole, probe)
        n = probe.ncon
        geom, dist = probe.contact.geom[:n], probe.contact.dist[:n]
        relevant = check.focused.relevant(geom[:, 0], geom[:, 1])
        free = not bool(np.any(dist[relevant] < -PENETRATION))
        assert answer == free, (q.tolist(), check.contacts(q))
        colliding += not free
    assert 0 < colliding < CONFIGURATIONS  # both answers were asked for


def test_every_rewrite_keeps_the_model_consistent() -> None:
    """The focused copy, the planner's copy with margins, and the physics world's grasp masks
    (at an approach and after it) all leave per-body values that match their geoms."""
    scene = _scene("two_arms_two_mobiles")
    model = collision_model(scene)
    moving = np.zeros(model.ngeom, dtype=bool)
    moving[: model.ngeom // 3] = True
    focused = focus_model(model, moving, carried=~moving, ignored=moving[::-1].copy())
    assert _consistent(focused.model)
    check = ArmValidity(scene, scene.data_at_home(), "KL", take_object="object1")
    assert _consistent(check._near_model)
    assert check._near_model.body_margin.max() >= check.margin
    world = PhysicsWorld(scene)
    assert _consistent(world.model)
    world.approach("object1", "KL")
    assert _consistent(world.model)
    world.approach("object1", "KR")  # handed over: the first gripper touches it again
    assert _consistent(world.model)
    assert _consistent(scene.model)  # the scene's own model is not changed
