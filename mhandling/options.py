"""The options of planning, running and the environments, as string enums, and the one time
tolerance.

Each option is a :class:`~enum.StrEnum`: a member equals its string (``Planner.SIPP ==
"sipp"``) and is written to JSON as that string. :meth:`Option.parse` is the one check of a
value given by a user. See docs/architecture.md.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import StrEnum
from typing import Self

#: The time tolerance [s] of every comparison of planned or executed times: plan times are
#: written to the microsecond, so two times closer than this are the same time.
TIME_TOL = 1e-6


class Option(StrEnum):
    """A choice among named values; subclasses name what they choose (:attr:`what`)."""

    @classmethod
    def what(cls) -> str:
        """The option's name in messages: the class name in lower case."""
        return cls.__name__.lower()

    @classmethod
    def parse(
        cls,
        value: str,
        error: type[Exception] = ValueError,
        *,
        among: Iterable[Self] | None = None,
        name: str | None = None,
    ) -> Self:
        """``value`` as a member, or ``error`` naming the value and the choices.

        Args:
            value: The text given.
            error: The exception type to raise (the caller's typed error).
            among: The members allowed here (default: all).
            name: How the message names the option (default: :meth:`what`).
        """
        allowed = tuple(cls) if among is None else tuple(among)
        if value in allowed:
            return cls(value)
        choices = ", ".join(allowed)
        raise error(f"unknown {name or cls.what()} {value!r}; choose one of {choices}")


class Planner(Option):
    """Graph planner: time-varying search per object in queue order, or CP-SAT."""

    SIPP = "sipp"
    PAPER = "paper"
    CPSAT = "cpsat"


#: the planners that plan a queue one object after another (they take orders and checkers)
QUEUE_PLANNERS: tuple[Planner, ...] = (Planner.SIPP, Planner.PAPER)


class Order(Option):
    """Queue order of the queue planners."""

    FIFO = "fifo"
    BEST = "best"
    SEARCH = "search"


class Timing(Option):
    """Step times of a queue planner's plan: as late as arrivals allow, or earliest."""

    LATE = "late"
    EARLY = "early"


class Backend(Option):
    """Where order search runs its workers."""

    PROCESSES = "processes"
    RAY = "ray"


class Mode(Option):
    """How a plan or an environment's transitions are carried out."""

    ABSTRACT = "abstract"  #: durations of the domain, no scene
    KINEMATIC = "kinematic"  #: joints set along their trajectories in MuJoCo
    PHYSICS = "physics"  #: actuators and MuJoCo's dynamics


#: the modes in which ``mhandling run`` executes a plan
RUN_MODES: tuple[Mode, ...] = (Mode.KINEMATIC, Mode.PHYSICS)


class Dispatch(Option):
    """When the executor starts a command."""

    COMMANDS = "commands"  #: once every earlier command has started (the paper's rule)
    DEPENDENCIES = "dependencies"  #: once the earlier parts that share a robot or object have
    #: each action once its plan predecessors are done: its end-effector's previous action,
    #: its object's previous ones and, for a transfer, its partner in place (the default)
    TIMELINE = "timeline"


class Durations(Option):
    """Where the arcs' durations come from (docs/execution.md#durations)."""

    NOMINAL = "nominal"  #: the scenario's speeds, overheads and handling times (the paper's)
    MOTION = "motion"  #: the timed motions that realise each arc, computed in the scene once


class MotionPlanner(Option):
    """OMPL planner of arm motions."""

    RRTCONNECT = "rrtconnect"
    RRTSTAR = "rrtstar"

    @classmethod
    def what(cls) -> str:
        return "motion planner"


class RenderMode(Option):
    """Gymnasium ``render_mode`` of the environments."""

    RGB_ARRAY = "rgb_array"
    HUMAN = "human"

    @classmethod
    def what(cls) -> str:
        return "render_mode"


class GLBackend(Option):
    """Headless OpenGL backend of MuJoCo's renderer (``MUJOCO_GL``), in the order tried."""

    EGL = "egl"
    OSMESA = "osmesa"


class PolicyName(Option):
    """The policies known by name (a trained baseline is named by its run folder)."""

    EXPERT = "expert"  #: the planner's plan (mhandling.ExpertPolicy)
    RANDOM = "random"  #: a uniformly random allowed action
    GREEDY = "greedy"  #: the busiest holder's shortest-path arc first

    @classmethod
    def what(cls) -> str:
        return "policy"


#: the policies whose demonstrations ``mhandling rollout`` records
ROLLOUT_POLICIES: tuple[PolicyName, ...] = (PolicyName.EXPERT, PolicyName.RANDOM)


class ReachOrientation(Option):
    """Orientations sampled by ``mhandling reach``: the gripper pointing down, or any."""

    TOP = "top"
    ANY = "any"

    @classmethod
    def what(cls) -> str:
        return "orientation"
