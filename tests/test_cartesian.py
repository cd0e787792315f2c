"""GraphToCartesian, GetFailedConversion and backtracking (mhandling.sim.grasp): object
and
grasp poses, step conversions, and plans that go around kinematically impossible arcs."""

from __future__ import annotations

import functools
import math
from typing import Any

import mujoco
import numpy as np
import pytest
import yaml

from mhandling.io.inputs import domain_of, load_input
from mhandling.io.resources import bundled_scenarios
from mhandling.io.scenario import Scenario, load_scenario, scenario_from_dict
from mhandling.pipeline import plan_with_kinematics
from mhandling.planning.domain import ArcKind, State
from mhandling.planning.planner import PlanStats, plan_domain
from mhandling.plans.plan import Step
from mhandling.plans.validate import validate_plan
from mhandling.sim.grasp.checker import convert_plan, make_checker
from mhandling.sim.grasp.conversion import RETREAT, RETREAT_LIFTS, StepConversion, convert_step
from mhandling.sim.grasp.poses import (
    CARRY_CLEARANCE,
    Approach,
    Pose,
    approach_of,
    goal_pose,
    grasp_pose,
    initial_pose,
    object_pose,
    slot_xy,
)
from mhandling.sim.scene import names
from mhandling.sim.scene.builder import Scene, build_scene

SCENARIOS = sorted(bundled_scenarios())


@functools.cache
def _scene(name: str) -> Scene:
    return build_scene(load_scenario(bundled_scenarios()[name]))


def _state(spec: Any) -> State:
    return State(spec.ee, spec.grasp, spec.workspace)


def _apply(scene: Scene, conv: StepConversion) -> mujoco.MjData:
    """Home data with the conversion's configurations and object pose set."""
    model = scene.model
    data = scene.data_at_home()
    for c in conv.configs:
        for joint, q in zip(c.joints, c.q, strict=True):
            data.qpos[model.joint(joint).qposadr[0]] = q
    assert conv.object_pose is not None
    adr = model.joint(scene.objects[conv.obj].joint).qposadr[0]
    data.qpos[adr : adr + 3] = conv.object_pose.position
    data.qpos[adr + 3 : adr + 7] = conv.object_pose.quaternion
    mujoco.mj_forward(model, data)
    return data


# --------------------------------------------------------------------------- object poses


@pytest.mark.parametrize("name", SCENARIOS)
def test_initial_object_poses_are_where_the_scene_put_the_objects(name: str) -> None:
    scene = _scene(name)
    data = scene.data_at_home()
    slots: dict[str, int] = {}
    for entry in scene.scenario.objects:
        body = data.body(scene.objects[entry.name].body)
        placed = Pose.of(body.xpos, body.xquat)
        pose = initial_pose(scene, entry.name)
        assert pose.distance_to(placed) < 0.01, entry.name
        assert pose.angle_to(placed) < 0.02, entry.name
        # the same through object_pose: the given spot, or the next slot of the workspace
        state = _state(entry.initial)
        if entry.initial.position is not None:
            again = object_pose(scene, entry.name, state, xy=entry.initial.position[:2])
        else:
            k = slots.get(state.workspace, 0)
            slots[state.workspace] = k + 1
            again = object_pose(scene, entry.name, state, slot=k)
        assert again.distance_to(placed) < 0.01, entry.name


def test_goal_poses_are_the_given_spots_on_the_goal_holder() -> None:
    scene = _scene("two_arms_two_mobiles")
    for entry in scene.scenario.objects:
        pose = goal_pose(scene, entry.name)
        assert entry.goal.position is not None
        assert pose.position[:2] == pytest.approx(entry.goal.position[:2])
        assert pose.position[2] == pytest.approx(0.75, abs=1e-3)  # on the right table


def test_slots_spread_along_y_and_keep_objects_apart() -> None:
    scene = _scene("simple_factory")
    cx, cy, _ = scene.scenario.workspace("ws1").box.centre
    spots = [slot_xy(scene, "ws1", k) for k in range(5)]
    assert spots[0] == pytest.approx((cx, cy))
    assert [round(y - cy, 6) for _, y in spots] == [0.0, 0.14, -0.14, 0.28, -0.28]
    poses = [object_pose(scene, "cylinder", State("table", "bottom", "ws1"), k) for k in range(3)]
    for a in range(3):
        for b in range(a + 1, 3):
            assert poses[a].distance_to(poses[b]) >= 0.14 - 1e-9  # wider than any object
    # resting on the table's surface: the cylinder's bottom face on it
    assert poses[0].position[2] == pytest.approx(0.75, abs=1e-3)


def test_an_object_held_in_the_air_has_its_grasp_point_at_the_workspace_centre() -> None:
    # the model's grasp_centre by default; the grasp's own point when the type gives one
    scene = _scene("two_arms_two_mobiles")
    pose = object_pose(scene, "object1", State("KL", "top", "left_exchange"))
    centre = np.asarray(scene.scenario.workspace("left_exchange").box.centre)
    grasp_local = scene.model.site("object1/grasp_centre").pos
    assert np.linalg.norm(pose.apply(grasp_local) - centre) < 1e-9
    assert pose.angle_to(Pose((0, 0, 0), (1, 0, 0, 0))) < 1e-9  # upright

    chain = _scene("assembly_chain")
    point = chain.scenario.object_types["box"].approaches["top"].point
    assert point is not None and point != tuple(chain.model.site("box3/grasp_centre").pos)
    pose = object_pose(chain, "box3", State("arm1", "top", "hand12"))
    centre = np.asarray(chain.scenario.workspace("hand12").box.centre)
    assert np.linalg.norm(pose.apply(point) - centre) < 1e-9
    tcp = grasp_pose(chain, "box3", State("arm1", "top", "hand12"), pose)
    assert tcp.pos == pytest.approx(centre)


def test_a_lying_object_is_turned_as_the_scenario_says() -> None:
    scene = _scene("assembly")
    pose = object_pose(scene, "socket", State("table_left", "lying", "left_table"))
    assert pose.matrix[:, 2] @ np.array([0.0, 0.0, 1.0]) == pytest.approx(0.0, abs=1e-9)
    up = object_pose(scene, "socket", State("table_right", "upright", "right_table"))
    assert up.matrix[:, 2] == pytest.approx([0.0, 0.0, 1.0])


# --------------------------------------------------------------------------- grasp poses


def test_faces_map_to_approaches_and_unknown_faces_fall_back_to_top() -> None:
    assert approach_of(["top"]) is Approach.TOP
    assert approach_of(["upper"]) is Approach.TOP
    assert approach_of(["rim"]) is Approach.TOP
    assert approach_of(["side"]) is Approach.SIDE
    assert approach_of(["handle"]) is Approach.SIDE
    assert approach_of(["bottom"]) is Approach.TOP
    assert approach_of(["knob"]) is Approach.TOP
    assert approach_of(["side", "top"]) is Approach.TOP


@pytest.mark.parametrize("name", SCENARIOS)
def test_grasp_poses_follow_the_approach_of_each_grasp(name: str) -> None:
    # top: straight down an upright object; side: horizontal from the arm's base, pitched down
    # by the grasp's tilt; given: the direction in the object's frame, turned with the object.
    # The tcp goes to the grasp's point (the model's grasp_centre by default).
    scene = _scene(name)
    sc = scene.scenario
    data = scene.data_at_home()
    checked = 0
    for entry in sc.objects:
        otype = sc.object_types[entry.type]
        for ee in sc.end_effectors:
            if not scene.end_effectors[ee.name].active:
                continue
            for grasp in ee.grasps.get(entry.type, ()):
                spec = otype.approaches.get(grasp)
                for ws in sc.workspaces:
                    if ee.name not in ws.reached_by:
                        continue
                    state = State(ee.name, grasp, ws.name)
                    pose = grasp_pose(scene, entry.name, state)
                    obj = object_pose(scene, entry.name, state)
                    point = (
                        spec.point
                        if spec is not None and spec.point is not None
                        else scene.model.site(f"{entry.name}/grasp_centre").pos
                    )
                    assert np.linalg.norm(pose.pos - obj.apply(point)) < 1e-9
                    z = pose.matrix[:, 2]
                    if spec is not None and spec.direction is not None:
                        d = obj.matrix @ np.asarray(spec.direction, dtype=float)
                        assert z == pytest.approx(d / np.linalg.norm(d), abs=1e-9), state
                    elif approach_of(otype.grasps[grasp]) is Approach.TOP:
                        assert z == pytest.approx(-obj.matrix[:, 2], abs=1e-9), state
                    else:
                        tilt = math.radians(spec.tilt if spec is not None else 0.0)
                        base = data.body(f"{ee.name}/base").xpos
                        towards = pose.pos - base
                        towards[2] = 0.0
                        assert z[2] == pytest.approx(-math.sin(tilt), abs=1e-9), state
                        assert z @ towards / np.linalg.norm(towards) == pytest.approx(
                            math.cos(tilt), abs=1e-3
                        ), state
                    if spec is not None and spec.closing is not None:
                        c = obj.matrix @ np.asarray(spec.closing, dtype=float)
                        assert abs(pose.matrix[:, 1] @ c) / np.linalg.norm(c) > 0.999, state
                    checked += 1
    assert checked > 0


def test_a_grasp_given_in_the_parts_frame_comes_from_above_when_it_lies() -> None:
    # the socket's top grasp comes at 45 degrees from the arm's side, in its own frame: down
    # onto the part lying on its back, from KL's side of the line (-y); onto it standing on the
    # right table, turned with its groove towards KR, from KR's side (-x)
    scene = _scene("assembly")
    lying = object_pose(scene, "socket", State("table_left", "lying", "left_table"))
    down = grasp_pose(scene, "socket", State("KL", "top", "left_table"), lying)
    assert down.matrix[:, 2] == pytest.approx([0.0, math.sqrt(0.5), -math.sqrt(0.5)], abs=1e-9)
    upright = object_pose(scene, "socket", State("table_right", "upright", "right_table"))
    onto = grasp_pose(scene, "socket", State("KR", "top", "right_table"), upright)
    assert onto.matrix[:, 2] == pytest.approx([math.sqrt(0.5), 0.0, -math.sqrt(0.5)], abs=1e-9)
    # the fingers close across the socket's 9 cm width (its y axis) in both
    for pose, at in ((down, lying), (onto, upright)):
        assert abs(pose.matrix[:, 1] @ at.matrix[:, 1]) == pytest.approx(1.0)
    # and both convert: picked up lying by KL, put down upright on the right table by KR
    for step in (
        Step(State("table_left", "lying", "left_table"), State("KL", "top", "left_table"), 0, 1),
        Step(
            State("KR", "top", "right_table"), State("table_right", "upright", "right_table"), 0, 1
        ),
    ):
        conv = convert_step(scene, "socket", step)
        assert conv.ok, conv.reason


def test_a_giver_backs_off_along_its_approach_then_lifts() -> None:
    scene = _scene("two_arms_two_mobiles")
    step = Step(State("KL", "top", "left_exchange"), State("M1", "bottom", "left_exchange"), 0, 2)
    conv = convert_step(scene, "object1", step)
    assert conv.ok, conv.reason
    kl = conv.config("KL")
    assert kl.target is not None
    assert [r.ee for r in conv.retreat] == ["KL", "KL"]
    back, up = (r.target for r in conv.retreat)
    assert back is not None and up is not None
    approach = kl.target.matrix[:, 2]
    # 5 mm above the rest when it lets go, then 8 cm back along the approach, then up
    assert back.pos == pytest.approx(kl.target.pos - RETREAT * approach, abs=2e-3)
    lift = up.pos - back.pos  # straight up, by the first of the lifts it can reach
    assert lift[:2] == pytest.approx([0.0, 0.0], abs=2e-3)
    assert min(abs(lift[2] - h) for h in RETREAT_LIFTS) < 2e-3
    # an arm taking an object does not retreat, nor does a passive holder
    take = Step(State("M1", "bottom", "right_exchange"), State("KR", "top", "right_exchange"), 0, 2)
    assert convert_step(scene, "object1", take).retreat == ()


def test_a_passive_holder_grasps_with_its_surface_under_the_object() -> None:
    scene = _scene("two_arms_two_mobiles")
    state = State("table_left", "bottom", "left_table")
    obj = object_pose(scene, "object1", state, 1)
    pose = grasp_pose(scene, "object1", state, obj)
    assert pose.position[:2] == pytest.approx(obj.position[:2])
    assert pose.position[2] == pytest.approx(0.75, abs=1e-6)


# --------------------------------------------------------------------------- conversions


def test_a_transition_puts_the_gripper_at_its_grasp_pose_free_of_collision() -> None:
    scene = _scene("two_arms_two_mobiles")
    step = Step(State("KL", "top", "left_exchange"), State("M1", "bottom", "left_exchange"), 0, 2)
    conv = convert_step(scene, "object1", step)
    assert conv.ok, conv.reason
    assert conv.kind is ArcKind.TRANSITION and conv.workspace == "left_exchange"
    assert [c.ee for c in conv.configs] == ["M1", "KL"]
    kl = conv.config("KL")
    assert kl.joints == tuple(names.arm_joints("KL"))
    data = _apply(scene, conv)
    assert kl.target is not None
    tcp = data.site("KL/gripper/tcp")
    assert np.linalg.norm(tcp.xpos - kl.target.pos) < 2e-3
    assert tcp.xmat.reshape(3, 3)[:, 2] @ np.array([0.0, 0.0, -1.0]) > math.cos(0.03)
    for joint, q in kl.as_dict().items():
        lo, hi = scene.model.joint(joint).range
        assert lo - 1e-6 <= q <= hi + 1e-6
    # the object rests on M1's tray, which stands under the workspace
    tray = data.site("M1/tray").xpos
    centre = scene.scenario.workspace("left_exchange").box.centre
    assert tray[:2] == pytest.approx(centre[:2], abs=1e-6)
    assert conv.object_pose is not None
    assert conv.object_pose.position[2] == pytest.approx(tray[2], abs=2e-3)


def test_displacements_of_a_mobile_robot_and_a_pallet_go_under_the_target() -> None:
    scene = _scene("two_arms_two_mobiles")
    step = Step(
        State("M1", "bottom", "left_exchange"), State("M1", "bottom", "right_exchange"), 0, 5
    )
    conv = convert_step(scene, "object1", step)
    assert conv.ok, conv.reason
    m1 = conv.config("M1").as_dict()
    home = scene.data_at_home()
    centre = scene.scenario.workspace("right_exchange").box.centre
    data = _apply(scene, conv)
    assert data.site("M1/tray").xpos[:2] == pytest.approx(centre[:2], abs=1e-6)
    assert m1["M1/base_yaw"] == pytest.approx(
        home.qpos[scene.model.joint("M1/base_yaw").qposadr[0]]
    )

    chain = _scene("assembly_chain")
    step = Step(State("conveyor", "bottom", "belt1"), State("conveyor", "bottom", "belt5"), 0, 5)
    conv = convert_step(chain, "cylinder1", step)
    assert conv.ok, conv.reason
    assert conv.config("conveyor").joints == ("conveyor/pallet_slide",)
    data = _apply(chain, conv)
    belt5 = chain.scenario.workspace("belt5").box.centre
    assert data.site("conveyor/pallet").xpos[:2] == pytest.approx(belt5[:2], abs=1e-6)


def _carried(scene: Scene, obj: str, arm: str, grasp: str, src: str, dst: str) -> StepConversion:
    """The conversion of ``arm`` carrying ``obj`` from ``src`` to ``dst``, checked ok."""
    conv = convert_step(scene, obj, Step(State(arm, grasp, src), State(arm, grasp, dst), 0, 1))
    assert conv.ok and conv.object_pose is not None, conv.reason
    return conv


def _assert_raised(pose: Pose | None, below: Pose | None) -> None:
    """``pose`` is ``below`` raised by the carrying clearance, turned the same."""
    assert pose is not None and below is not None
    assert pose.pos == pytest.approx(below.pos + np.array([0.0, 0.0, CARRY_CLEARANCE]), abs=1e-9)
    assert pose.angle_to(below) < 1e-9


def test_an_arm_carries_an_object_above_where_it_would_be_set_down() -> None:
    # at the end of its displacement the object is the transfer's rest pose on the mobile
    # robot's tray, raised by the clearance, and the gripper holds it there
    scene = _scene("two_arms_two_mobiles")
    carry = _carried(scene, "object2", "KL", "top", "left_table", "left_exchange")
    put = convert_step(
        scene,
        "object2",
        Step(State("KL", "top", "left_exchange"), State("M1", "bottom", "left_exchange"), 0, 1),
    )
    assert put.ok, put.reason
    _assert_raised(carry.object_pose, put.object_pose)
    data = _apply(scene, carry)
    tcp, grasp = data.site("KL/gripper/tcp").xpos, data.site("object2/grasp_centre").xpos
    assert np.linalg.norm(tcp - grasp) < 2e-3


def test_a_carried_object_is_clear_of_the_holder_under_it() -> None:
    # simple_factory: arm1 holds the cylinder in ws2 and the mobile robot drives in under it;
    # assembly_chain: arm1 holds cylinder1 in belt1, above the belt and the pallet (at home
    # under belt1). Held at the workspace's centre they touched the tray (0.1 mm) and cut into
    # the belt (11 mm).
    cases = [
        ("simple_factory", "cylinder", ("arm1", "top", "ws1", "ws2"), ("mobile", "ws3")),
        ("assembly_chain", "cylinder1", ("arm1", "top", "input", "belt1"), None),
    ]
    for name, obj, (arm, grasp, src, dst), holder in cases:
        scene = _scene(name)
        data = _apply(scene, _carried(scene, obj, arm, grasp, src, dst))
        if holder is not None:  # drive the mobile robot in under the workspace
            ee, start = holder
            under = convert_step(
                scene, obj, Step(State(ee, "bottom", start), State(ee, "bottom", dst), 0, 1)
            )
            assert under.ok, under.reason
            for joint, q in under.config(ee).as_dict().items():
                data.qpos[scene.model.joint(joint).qposadr[0]] = q
            mujoco.mj_forward(scene.model, data)
        model = scene.model
        body = model.body(scene.objects[obj].body).id
        touching = []
        for i in range(data.ncon):
            c = data.contact[i]
            b1, b2 = (int(model.geom_bodyid[g]) for g in (c.geom1, c.geom2))
            if body in (b1, b2) and c.dist <= 0:
                other = model.body(b2 if b1 == body else b1).name
                if not other.startswith(f"{arm}/"):
                    touching.append(other)
        assert touching == [], (name, touching)


def test_a_carried_object_waits_above_its_goal_or_in_the_air_at_the_centre() -> None:
    # in its goal's workspace: the goal pose raised by the clearance (the peg above the socket
    # it goes into, turned as it will stand); in a hand-over workspace no passive holder
    # reaches: the grasp point at the centre
    scene = _scene("assembly")
    conv = _carried(scene, "peg", "KR", "top", "right_exchange", "right_table")
    _assert_raised(conv.object_pose, goal_pose(scene, "peg"))

    chain = _scene("assembly_chain")
    pose = _carried(chain, "box3", "arm1", "top", "input", "hand12").object_pose
    assert pose is not None
    point = chain.scenario.object_types["box"].approaches["top"].point
    centre = np.asarray(chain.scenario.workspace("hand12").box.centre)
    assert np.linalg.norm(pose.apply(point) - centre) < 1e-9


def test_failures_are_results_that_name_the_end_effector_and_the_cause() -> None:
    scene = _scene("two_arms_two_mobiles")
    far = convert_step(
        scene,
        "object1",
        Step(State("KL", "top", "left_exchange"), State("KL", "top", "right_table"), 0, 8),
    )
    assert not far.ok and far.failed_ee == "KL" and far.object_pose is None
    assert far.reason.startswith("KL: no inverse-kinematics solution")
    into_table = convert_step(
        scene,
        "object1",
        Step(State("M1", "bottom", "left_exchange"), State("M1", "bottom", "left_table"), 0, 1),
    )
    assert not into_table.ok and into_table.failed_ee == "M1"
    assert "M1: the robot collides under the workspace (table_left/" in into_table.reason
    table = convert_step(
        scene,
        "object1",
        Step(
            State("table_left", "bottom", "left_table"),
            State("table_left", "bottom", "left_exchange"),
            0,
            1,
        ),
    )
    assert not table.ok and "table_left: a table cannot carry objects" in table.reason

    chain = _scene("assembly_chain")
    off_belt = convert_step(
        chain,
        "cylinder1",
        Step(State("conveyor", "bottom", "belt1"), State("conveyor", "bottom", "hand12"), 0, 1),
    )
    assert not off_belt.ok and off_belt.failed_ee == "conveyor"
    assert "off the belt" in off_belt.reason


def test_a_mobile_manipulator_moves_its_base_and_arm() -> None:
    data = yaml.safe_load(bundled_scenarios()["two_arms_two_mobiles"].read_text())
    for e in data["end_effectors"]:
        if e["name"] == "M1":
            e.update(kind="mobile_manipulator", model="mobile_manipulator")
            e["grasps"] = {"cylinder": ["top", "side"]}
    scene = build_scene(scenario_from_dict(data, "mm.yaml"))
    step = Step(State("M1", "top", "left_exchange"), State("M1", "top", "right_exchange"), 0, 5)
    conv = convert_step(scene, "object1", step)
    assert conv.ok, conv.reason
    m1 = conv.config("M1")
    assert m1.joints == scene.end_effectors["M1"].joints  # base and arm
    assert len(m1.joints) == 10
    # carried above slot 0 of the workspace, where M2's tray may take it
    centre = scene.scenario.workspace("right_exchange").box.centre
    out = _apply(scene, conv)
    grasp = out.site("object1/grasp_centre").xpos
    assert grasp[:2] == pytest.approx(centre[:2], abs=1e-9)
    assert np.linalg.norm(out.site("M1/gripper/tcp").xpos - grasp) < 2e-3


# --------------------------------------------------------------------------- bundled plans

# The steps of the plain (kinematics-blind) sipp plans that do not convert, with why; the test
# pins them exactly, so that a layout or grasp change that fixes or breaks a step shows. The
# planner picks the cheapest grasps without knowing the arms:
#   assembly_chain: a side grasp handed to a top grasp in the air cannot back off 8 cm (the
#     wrist would come too close to its base), and the pitcher's handle grasp folds the wrist
#     into itself where the handle points away from the arm;
#   dual_arm_table: the box's top grasp handed to a side grasp above w2 leaves the taker's
#     wrist too close to its base (the elbow at its limit); the cylinder's side grasp points
#     towards its top, so an upright cylinder can neither be put down with it nor carried with
#     it to just above the table (the hand would come from under the table top).
#   assembly: the upright socket stands with its groove towards KR (as on its goal, ready for
#     the peg), so its fixed top grasp comes from the far side of a tray at right_exchange;
#     the kinematic plan has M1 carry it lying instead.
# The kinematic plans go around them (test_kinematic_plans_of_the_bundled_scenarios_...).
KNOWN_FAILURES: dict[str, set[str]] = {
    "assembly": {"socket: M1/upright@right_exchange -> KR/top@right_exchange"},
    "assembly_chain": {
        "box3: arm2/side@hand23 -> arm3/top@hand23",
        "box3: arm4/side@hand45 -> arm5/top@hand45",
        "cylinder5: arm2/side@hand23 -> arm3/top@hand23",
        "cylinder5: arm4/side@hand45 -> arm5/top@hand45",
        "pitcher4: arm1/handle@hand12 -> arm2/rim@hand12",
        "pitcher4: arm3/handle@hand34 -> arm4/rim@hand34",
        "pitcher4: arm5/handle@output -> output_table/bottom@output",
    },
    "dual_arm_table": {
        "box: left_arm/top@w2 -> right_arm/side@w2",
        "cylinder_upright: left_arm/side@w2 -> left_arm/side@w3",
        "cylinder_upright: left_arm/side@w3 -> table/upright@w3",
    },
    "simple_factory": set(),
    "two_arms_one_mobile": set(),
    "two_arms_two_mobiles": set(),
}


#: the whole-plan conversions of the five-arm chain take about a minute each
WHOLE_PLANS = [
    pytest.param(n, marks=pytest.mark.slow) if n == "assembly_chain" else n for n in SCENARIOS
]


@pytest.mark.parametrize("name", WHOLE_PLANS)
def test_steps_of_the_sipp_plan_convert_but_the_known_failures(name: str) -> None:
    loaded = load_input(name)
    scene = _scene(name)
    plan = plan_domain(loaded.domain, "sipp")
    conversions = convert_plan(scene, plan)
    failed = {
        f"{obj}: {c.step.source} -> {c.step.target}"
        for obj, convs in conversions.items()
        for c in convs
        if not c.ok
    }
    assert failed == KNOWN_FAILURES[name]
    assert all(c.reason for convs in conversions.values() for c in convs if not c.ok)


# objects that no kinematically feasible path takes to their goal: none since the layouts and
# grasps serve every object (the lying parts, the balls and the flipped cylinder were)
SKIPPED: dict[str, set[str]] = {name: set() for name in SCENARIOS}


@pytest.mark.parametrize("name", WHOLE_PLANS)
def test_kinematic_plans_of_the_bundled_scenarios_convert_step_by_step(name: str) -> None:
    scenario = load_scenario(bundled_scenarios()[name])
    scene = _scene(name)
    checker = make_checker(scene)
    planned = plan_with_kinematics(scenario, scene=scene, checker=checker)
    plan, removed = planned.plan, planned.removed
    assert validate_plan(plan, domain_of(scenario)) == []
    assert {o.name for o in plan.skipped} == SKIPPED[name]
    for o in plan.skipped:
        assert "rejected by the checker" in (o.reason or "")
    for o in plan.planned:
        keys = {a.key for a in removed[o.name]}
        for step in o.steps:
            assert step.key not in keys
            conv = convert_step(scene, o.name, step)  # afresh, not from the cache
            assert conv.ok, conv.reason
    # every removed arc is one the checker rejected, with its reason
    rejected = {(r.obj, r.arc) for r in checker.rejections}
    assert {(o, a.key) for o, arcs in removed.items() for a in arcs} == rejected
    assert all(not r.conversion.ok and r.conversion.reason for r in checker.rejections)


def test_the_checker_caches_conversions_across_the_queue() -> None:
    scenario = load_scenario(bundled_scenarios()["two_arms_two_mobiles"])
    scene = _scene("two_arms_two_mobiles")
    cached = make_checker(scene)
    plan = plan_with_kinematics(scenario, scene=scene, checker=cached).plan
    uncached = make_checker(scene, cache=False)
    again = plan_with_kinematics(scenario, scene=scene, checker=uncached).plan
    assert again.objects == plan.objects
    assert cached.hits > 0 and cached.conversions < uncached.conversions
    assert uncached.hits == 0
    assert set(cached.seconds) == {o.name for o in scenario.objects}


# --------------------------------------------------------------------------- backtracking


def _with_shortcut() -> Scenario:
    """two_arms_two_mobiles with a workspace between the arms that KL is declared to reach
    but does not (1 m from its base): with KL as fast as 1 m/s, handing the cylinders over
    there is the cheapest route for the planner."""
    data = yaml.safe_load(bundled_scenarios()["two_arms_two_mobiles"].read_text())
    data["workspaces"].append(
        {
            "name": "shortcut",
            "region": {"min": [-0.75, -0.2, 0.75], "max": [-0.35, 0.2, 0.95]},
            "reached_by": ["KL", "M1", "M2"],
        }
    )
    for e in data["end_effectors"]:
        if e["name"] == "KL":
            e["speed"] = 1.0
    return scenario_from_dict(data, "shortcut.yaml")


def test_the_cheapest_arc_is_kinematically_impossible_and_the_plan_goes_around_it() -> None:
    scenario = _with_shortcut()
    domain = domain_of(scenario)
    impossible = (State("KL", "top", "left_table"), State("KL", "top", "shortcut"))

    # (a) blind to kinematics, the planner carries object1 to the shortcut with KL
    blind = plan_domain(domain, "sipp")
    assert validate_plan(blind, domain) == []
    assert impossible in [s.key for s in blind.object("object1").steps]

    # (b) with the checker, the arc is rejected (named, with the reason), removed, and the
    # plan goes around it
    scene = build_scene(scenario)
    checker = make_checker(scene)
    stats = PlanStats()
    planned = plan_with_kinematics(scenario, scene=scene, checker=checker, stats=stats)
    plan, removed = planned.plan, planned.removed
    first = checker.rejections[0]
    assert (first.obj, first.arc) == ("object1", impossible)
    assert first.conversion.failed_ee == "KL"
    assert first.conversion.reason.startswith("KL: no inverse-kinematics solution")
    assert impossible in [a.key for a in removed["object1"]]
    assert impossible in [a.key for a in stats.removed_arcs["object1"]]
    assert plan.skipped == ()
    assert validate_plan(plan, domain) == []
    for o in plan.planned:
        for step in o.steps:
            assert not any(st.ee == "KL" and st.workspace == "shortcut" for st in step.key)
            conv = convert_step(scene, o.name, step)
            assert conv.ok, conv.reason
    assert plan.makespan >= blind.makespan - 1e-9  # going around costs time


def test_plan_cli_backtracks_on_arcs_the_scene_cannot_realise(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    from mhandling.cli.app import main

    monkeypatch.setattr(sys, "argv", ["mhandling", "plan", "dual_arm_table", "--kinematics", "-q"])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code in (0, None)
    out = capsys.readouterr().out
    # the side grasp that turns the cylinder over points towards its top: from the table it
    # would come from under the table top, so the plan takes it in the air from the other arm
    assert (
        "cylinder_flipped: table/upright@w2 -> left_arm/side@w2 rejected (left_arm: the arm "
        "collides there" in out
    )
    assert "planned 3, skipped 0" in out
