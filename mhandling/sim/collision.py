"""Collisions: THE contact rule (what may touch what) and focused copies of a MuJoCo model.

:class:`ContactRule` and :func:`handling_geoms` hold the contact rule, which the arm planner
(:func:`~mhandling.sim.motion.arm.plan_arm`) and the executor's contact check both follow.
:func:`focus_model` returns a :class:`FocusedModel`: a copy whose collision bitmasks only
produce the contacts of a moving set. :func:`set_collision_fields` is the one writer of
collision fields. Lengths in metres.
See docs/conversion.md#focused-collision-models-and-the-contact-rule.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mhandling.sim.scene import names

if TYPE_CHECKING:
    from mhandling.sim.scene.builder import Scene

#: contacts deeper than this [m] are collisions in a kinematic run (a physics world has its own
#: threshold) and in the executor's check of crossing drives
PENETRATION = 5e-3

#: geom classes of a :class:`FocusedModel` (the moving ones, and a held object, from MOVING up)
NONE, ENV, TAKEN, MOVING, SKIPPED, CARRIED = 0, 1, 2, 3, 4, 5

# which pairs of classes are reported (symmetric): moving with moving, environment, carried;
# carried with environment and with the moving geoms that are not skipped; taken with the
# moving geoms that are not skipped
_RELEVANT = np.zeros((6, 6), dtype=bool)
for _a, _b in (
    (TAKEN, MOVING),
    (MOVING, MOVING),
    (MOVING, SKIPPED),
    (SKIPPED, SKIPPED),
    (MOVING, ENV),
    (SKIPPED, ENV),
    (CARRIED, ENV),
    (CARRIED, MOVING),
):
    _RELEVANT[_a, _b] = _RELEVANT[_b, _a] = True


@dataclass(frozen=True)
class FocusedModel:
    """A copy of a model that only produces the contacts of a moving set
    (docs/conversion.md#focused-collision-models-and-the-contact-rule).

    Attributes:
        model: The rewritten copy (same bodies, joints and geoms as the original).
        classes: The class of every geom (:data:`NONE`, :data:`ENV`, :data:`TAKEN`,
            :data:`MOVING`, :data:`SKIPPED`, :data:`CARRIED`), shape ``(ngeom,)``.
        needs_filter: The copy may still report irrelevant contacts; pass them through
            :meth:`relevant`.
    """

    model: mujoco.MjModel
    classes: np.ndarray
    needs_filter: bool

    def relevant(self, geom1: np.ndarray, geom2: np.ndarray) -> np.ndarray:
        """Whether each contact between ``geom1[i]`` and ``geom2[i]`` is one of the reported
        kinds (boolean array)."""
        return _RELEVANT[self.classes[geom1], self.classes[geom2]]


def collision_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Boolean mask of the geoms that take part in collisions (a bit in contype or
    conaffinity)."""
    return (model.geom_contype | model.geom_conaffinity) != 0


def subtree_mask(model: mujoco.MjModel, root: int) -> np.ndarray:
    """Boolean mask of the bodies in the subtree of body ``root`` (bodies come after their
    parent)."""
    inside = np.zeros(model.nbody, dtype=bool)
    inside[root] = True
    for body in range(root + 1, model.nbody):
        inside[body] = inside[model.body_parentid[body]]
    return inside


def spare_bits(model: mujoco.MjModel, count: int = 1) -> list[int]:
    """Up to ``count`` collision bits that no geom uses, highest first (of the 31 positive
    bits); fewer when the model uses more."""
    used = int(np.bitwise_or.reduce(model.geom_contype | model.geom_conaffinity, initial=0))
    bits = [1 << bit for bit in range(30, -1, -1) if not used & (1 << bit)]
    return bits[:count]


def spare_bit(model: mujoco.MjModel) -> int | None:
    """The highest collision bit no geom uses, or ``None``."""
    bits = spare_bits(model, 1)
    return bits[0] if bits else None


def has_env_pairs(model: mujoco.MjModel, moving: np.ndarray) -> bool:
    """Whether an explicit ``<pair>`` joins two geoms that are not in the ``moving`` mask."""
    if model.npair == 0:
        return False
    return bool(np.any(~moving[model.pair_geom1] & ~moving[model.pair_geom2]))


def geom_label(model: mujoco.MjModel, geom: int) -> str:
    """A geom's name, or ``<body>#<geom id>`` for an unnamed geom."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
    if name:
        return str(name)
    body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[geom]))
    return f"{body or 'world'}#{geom}"


def set_collision_fields(
    model: mujoco.MjModel,
    geoms: np.ndarray | slice | None = None,
    *,
    contype: np.ndarray | int | None = None,
    conaffinity: np.ndarray | int | None = None,
    margin: np.ndarray | float | None = None,
) -> None:
    """Write the collision fields of ``geoms`` of a compiled model and keep it consistent.

    MuJoCo's compiler derives per-body values from the geoms: ``body_contype`` and
    ``body_conaffinity`` (the OR over a body's geoms) and ``body_margin`` (the largest
    ``margin + gap`` of its geoms). Its collision pipeline prunes whole body pairs on them
    before it looks at a geom (MuJoCo 4.1 does; 4.0 happened not to for these models), so a
    geom field changed without them is silently ignored: contacts go missing. This is the one
    place in the package that changes those fields of a compiled model.

    Args:
        model: The compiled model, changed in place.
        geoms: The geoms to write (index array, boolean mask or slice; ``None``: all).
        contype: New ``geom_contype`` of those geoms (one value or one per geom).
        conaffinity: New ``geom_conaffinity`` of those geoms.
        margin: New ``geom_margin`` [m] of those geoms.
    """
    where = slice(None) if geoms is None else geoms
    if contype is not None:
        model.geom_contype[where] = contype
    if conaffinity is not None:
        model.geom_conaffinity[where] = conaffinity
    if margin is not None:
        model.geom_margin[where] = margin
    derive_body_collision(model)


def derive_body_collision(model: mujoco.MjModel) -> None:
    """Recompute ``body_contype``, ``body_conaffinity`` and ``body_margin`` from the geoms, as
    MuJoCo's compiler does (see :func:`set_collision_fields`)."""
    body = model.geom_bodyid
    contype = np.zeros(model.nbody, dtype=model.body_contype.dtype)
    conaffinity = np.zeros(model.nbody, dtype=model.body_conaffinity.dtype)
    margin = np.zeros(model.nbody, dtype=float)
    np.bitwise_or.at(contype, body, model.geom_contype)
    np.bitwise_or.at(conaffinity, body, model.geom_conaffinity)
    np.maximum.at(margin, body, model.geom_margin + model.geom_gap)
    model.body_contype[:] = contype
    model.body_conaffinity[:] = conaffinity
    model.body_margin[:] = margin


def focus_model(
    model: mujoco.MjModel,
    moving: np.ndarray,
    *,
    carried: np.ndarray | None = None,
    skipped: np.ndarray | None = None,
    taken: np.ndarray | None = None,
    ignored: np.ndarray | None = None,
) -> FocusedModel:
    """A copy of ``model`` whose collisions only involve the ``moving`` and ``carried`` geoms.

    Two geoms collide when ``(contype1 & conaffinity2) | (contype2 & conaffinity1)`` is not
    zero. With ``B1`` and ``B2`` two collision bits that no geom uses, moving geoms get
    ``own bits | B1`` and ``own bits`` (``| B2`` unless skipped), carried ones ``B1 | B2`` and
    0, taken ones ``B2`` and 0, the environment they could meet 0 and ``B1``, every other
    geom 0 and 0. ``B2`` is only needed with a carried or taken set.

    Args:
        model: The model; it is not changed.
        moving: Boolean mask over the geoms that move (an arm and its gripper); geoms that do
            not collide are left out whatever the mask says.
        carried: Geoms carried along (a held object): checked against the environment and the
            moving geoms except the ``skipped`` ones.
        skipped: Moving geoms a carried or taken geom may touch (the gripper).
        taken: Environment geoms that only the moving geoms outside ``skipped`` collide with
            (the object the arm goes to grasp: its links must not touch it, its gripper may).
        ignored: Environment geoms that never count.

    Returns:
        The rewritten copy and the geom classes. When the model has no spare bits, or an
        explicit ``<pair>`` joins geoms the masks cannot silence,
        :attr:`FocusedModel.needs_filter` is true and :meth:`FocusedModel.relevant` sorts
        the contacts in Python instead.
    """
    n = model.ngeom
    collides = collision_geoms(model)
    none = np.zeros(n, dtype=bool)
    carried_m = (none if carried is None else np.asarray(carried, dtype=bool)) & collides
    moving_m = np.asarray(moving, dtype=bool) & collides & ~carried_m
    skipped_m = (none if skipped is None else np.asarray(skipped, dtype=bool)) & moving_m
    ignored_m = (none if ignored is None else np.asarray(ignored, dtype=bool)) & collides
    ignored_m &= ~moving_m & ~carried_m
    taken_m = (none if taken is None else np.asarray(taken, dtype=bool)) & collides
    taken_m &= ~moving_m & ~carried_m & ~ignored_m
    env = collides & ~moving_m & ~carried_m & ~ignored_m & ~taken_m

    classes = np.full(n, NONE, dtype=np.int8)
    classes[env] = ENV
    classes[taken_m] = TAKEN
    classes[moving_m] = MOVING
    classes[skipped_m] = SKIPPED
    classes[carried_m] = CARRIED

    with_carried = bool(carried_m.any())
    with_taken = bool(taken_m.any())
    needed = 2 if with_carried or with_taken else 1
    bits = spare_bits(model, needed)
    focused = copy.deepcopy(model)
    contype = model.geom_contype.copy()
    conaffinity = model.geom_conaffinity.copy()
    contype[ignored_m] = 0
    conaffinity[ignored_m] = 0
    if len(bits) < needed:  # no room for the masks: the whole model, sorted in Python
        set_collision_fields(focused, contype=contype, conaffinity=conaffinity)
        return FocusedModel(focused, classes, True)
    needs_filter = has_env_pairs(model, moving_m | carried_m)
    b1 = bits[0]
    own_ct, own_ca = model.geom_contype, model.geom_conaffinity
    ct = int(np.bitwise_or.reduce(own_ct[moving_m], initial=0))
    ca = int(np.bitwise_or.reduce(own_ca[moving_m], initial=0))
    meets = ((own_ct & ca) | (own_ca & ct)) != 0
    if with_carried:  # a carried geom meets whatever its own bits met before
        hct = int(np.bitwise_or.reduce(own_ct[carried_m], initial=0))
        hca = int(np.bitwise_or.reduce(own_ca[carried_m], initial=0))
        meets |= ((own_ct & hca) | (own_ca & hct)) != 0
    contype[moving_m] |= b1
    contype[env] = 0
    conaffinity[env] = np.where(meets[env], b1, 0)
    if with_carried or with_taken:
        b2 = bits[1]
        conaffinity[moving_m & ~skipped_m] |= b2
        contype[carried_m] = b1 | b2
        conaffinity[carried_m] = 0
        # a taken geom meets the links it could meet before, and nothing else
        contype[taken_m] = np.where(meets[taken_m], b2, 0)
        conaffinity[taken_m] = 0
    set_collision_fields(focused, contype=contype, conaffinity=conaffinity)
    return FocusedModel(focused, classes, needs_filter)


# --------------------------------------------------------------------------- the contact rule


def gripper_root(model: mujoco.MjModel, ee: str) -> int:
    """The body of arm ``ee``'s gripper (``E/gripper/gripper_base``), or its last link's when
    the model has no gripper."""
    gripper = int(
        mujoco.mj_name2id(
            model, mujoco.mjtObj.mjOBJ_BODY, f"{names.gripper_prefix(ee)}gripper_base"
        )
    )
    if gripper >= 0:
        return gripper
    return int(model.jnt_bodyid[model.joint(names.arm_joints(ee)[-1]).id])


def gripper_geoms(model: mujoco.MjModel, ee: str) -> np.ndarray:
    """Boolean mask over the geoms of arm ``ee``'s gripper (mount, palm, fingers, pads: the
    subtree of ``E/gripper/gripper_base``)."""
    return subtree_mask(model, gripper_root(model, ee))[model.geom_bodyid]


def handling_geoms(model: mujoco.MjModel, ee: str) -> np.ndarray:
    """Boolean mask over the geoms of arm ``ee`` that may touch the object it holds or goes
    to take: its gripper's, not its links' (the contact rule for an arm)."""
    return gripper_geoms(model, ee)


@dataclass
class ContactRule:
    """Which contacts between the entities of a scene are collisions during a run: THE
    contact rule.

    An arm's gripper (mount, palm, fingers, pads) may touch the object it holds or goes to
    take, its links may not; a passive holder (table, tray, pallet) may touch what it holds
    or is handing over; two end-effectors never touch; two objects touch only when neither
    is held by an arm.

    Attributes:
        scene: The scene.
    """

    scene: Scene
    _masks: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def handling(self, ee: str) -> np.ndarray:
        """:func:`handling_geoms` of arm ``ee`` (cached)."""
        mask = self._masks.get(ee)
        if mask is None:
            mask = self._masks[ee] = handling_geoms(self.scene.model, ee)
        return mask

    def counts(
        self,
        ea: str,
        eb: str,
        geoms: tuple[int, int],
        holder_of: Callable[[str], str | None],
        handling: Mapping[str, str],
    ) -> bool:
        """Whether a contact between entities ``ea`` and ``eb`` (geoms ``geoms``, in that
        order) is a collision, when ``holder_of(obj)`` is the end-effector holding an object
        and ``handling[ee]`` the object of an end-effector's running action."""
        ees, objects = self.scene.end_effectors, self.scene.objects
        if ea in ees and eb in ees:
            return True
        for (e, o), g in zip(((ea, eb), (eb, ea)), geoms, strict=True):
            if e in ees and o in objects:
                handles = holder_of(o) == e or handling.get(e) == o
                if not ees[e].active:  # a table, tray or pallet
                    return not handles
                return not (handles and bool(self.handling(e)[g]))
        if ea in objects and eb in objects:
            return any((h := holder_of(o)) is not None and ees[h].active for o in (ea, eb))
        return False
