"""Task specifications: plain data between an XML task set and the task objects.

A :class:`TaskSpec` says everything needed to build one task (see :mod:`.builder`) and to
write it back (see :mod:`.dump`), with every default already applied:

* ``kp``: 10 [1/s^2] for motion tasks (as the Python task classes), 0 for contacts (the
  no-motion servo) and force tasks;
* ``kd = 2 sqrt(kp)`` [1/s] unless given;
* ``weight``: 1 for tasks (OCRA defaulted to 0), 1e4 for the no-motion rows of contacts
  (used when they are soft);
* ``level`` 0 (the highest priority), ``active`` True, ``transition`` 0 s;
* contacts: ``mu`` 0.5, ``min_normal_force`` 0 N, ``max_normal_force`` inf, no-motion on.

Units are SI, angles radians (the XML may say degrees; the parser converts). Quaternions are
``(w, x, y, z)``, the order of the XML files. Contact frames follow this project's
convention: the contact frame (``frame`` then the ``offset`` rotation) has its +z axis along
the surface normal, pointing from the environment into the robot (the parser converts OCRA's
frames, see ``docs/tasksets.md``).

A :class:`TaskSet` is the list of specs of one file, with the file's optional
``<limits>`` (:class:`LimitsSpec`) and ``robot`` attribute. ``source`` and ``line`` say where
a spec came from; they take no part in equality, so that ``load(dump(specs)) == specs``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields
from typing import Any

from ocra_utils import InvalidValueError

# Importing the task packages registers the built-in task types.
from .. import contacts as _contacts  # noqa: F401
from .. import tasks as _tasks  # noqa: F401
from ..tasks.description import TaskType, task_type, task_types

__all__ = [
    "CONTACT_TYPES",
    "MOTION_TYPES",
    "TASK_TYPES",
    "JointLimitSpec",
    "LimitsSpec",
    "TaskSet",
    "TaskSpec",
]

#: The built-in task types, in the order the documentation lists them (the registry,
#: :func:`ocra_control.tasks.description.task_types`, also has the types users register).
TASK_TYPES = tuple(t.name for t in task_types())
#: Built-in types whose rows are accelerations of the robot (servoed with kp, kd).
MOTION_TYPES = tuple(t.name for t in task_types() if t.kind == "motion")
#: Built-in contact types (force unknowns, friction pyramids, no-motion rows).
CONTACT_TYPES = tuple(t.name for t in task_types() if t.is_contact)

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass
class TaskSpec:
    """One task, as a task set states it (defaults applied by ``__post_init__``).

    Attributes:
        name: unique task name.
        type: a registered task type (:func:`~ocra_control.tasks.description.task_types`).
        frame: the robot frame (``<segment>``) of frame tasks and contacts, else ``None``.
        offset: point in ``frame`` [m] (frame tasks, point contacts).
        offset_orientation: rotation of the controlled/contact frame in ``frame``,
            quaternion ``(w, x, y, z)``.
        points: contact points of a planar contact in ``frame`` [m].
        axes: controlled world axes of cartesian, pose (position part) and CoM tasks.
        joints: joint names of partial postures and torque tasks (``None``: all joints).
        kp, kd: servo gains [1/s^2], [1/s]; force tasks: kp [-] (with ``ki`` [1/s]).
        ki: integral gain of force tasks [1/s].
        weight: scalar weight (>= 0).
        weights: per-row weights, or ``None`` to use ``weight`` on every row.
        level: priority level, 0 highest.
        active: whether the task starts active.
        transition: seconds over which a controller that supports transitions ramps the
            task in (and later changes); 0 is at once.
        priorities: hybrid-controller priority coefficients of this task over others,
            ``{other task: coefficient in [0, 1]}``.
        desired_position: world target [m] of cartesian, pose and CoM tasks.
        desired_orientation: world target orientation ``(w, x, y, z)`` (orientation, pose).
        desired_posture: joint targets of postures [rad or m]; ``None`` entries (and a
            ``None`` vector) hold the joint where it is when the task is added.
        desired_torque: torque targets [Nm] (torque tasks; ``None`` is zero).
        desired_wrench: wrench target ``[fx fy fz tx ty tz]`` [N, Nm] (force tasks).
        mu: friction coefficient of contacts.
        min_normal_force, max_normal_force: normal force bounds per contact point [N].
        hard: contact no-motion as equality (True) or weighted rows (False).
        no_motion: whether the contact has no-motion rows at all.
        contact: the contact task a force task acts on.
        components: the wrench components a force task servos.
        extra: the fields of task types that the common ones above do not cover (a user's
            task type reads, builds and writes them; e.g. ``{"reference": "l_sole"}``).
        source, line: where the spec was read (not compared).
    """

    name: str
    type: str
    frame: str | None = None
    offset: Vec3 = (0.0, 0.0, 0.0)
    offset_orientation: Quat = (1.0, 0.0, 0.0, 0.0)
    points: tuple[Vec3, ...] = ()
    axes: str = "xyz"
    joints: tuple[str, ...] | None = None
    kp: float | None = None
    kd: float | None = None
    ki: float = 0.0
    weight: float | None = None
    weights: tuple[float, ...] | None = None
    level: int = 0
    active: bool = True
    transition: float = 0.0
    priorities: dict[str, float] = field(default_factory=dict)
    desired_position: Vec3 | None = None
    desired_orientation: Quat | None = None
    desired_posture: tuple[float | None, ...] | None = None
    desired_torque: tuple[float, ...] | None = None
    desired_wrench: tuple[float, ...] | None = None
    mu: float = 0.5
    min_normal_force: float = 0.0
    max_normal_force: float = math.inf
    hard: bool = True
    no_motion: bool = True
    contact: str | None = None
    components: str = "fx fy fz"
    extra: dict[str, Any] = field(default_factory=dict)
    source: str = field(default="<python>", compare=False)
    line: int | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        try:
            desc = task_type(self.type)
        except InvalidValueError as exc:
            raise InvalidValueError(f"task spec {self.name!r}: {exc}") from None
        self.type = desc.name
        if self.kp is None:
            self.kp = desc.default_kp
        if self.kd is None:
            self.kd = desc.default_kd(self.kp)
        if self.weight is None:
            self.weight = desc.default_weight

    # ------------------------------------------------------------------ helpers
    @property
    def description(self) -> TaskType:
        """The registered description of this spec's type."""
        return task_type(self.type)

    @property
    def is_contact(self) -> bool:
        """Whether this is a contact (a point or planar contact, or a user contact type)."""
        return task_type(self.type).is_contact

    @property
    def kd_is_critical(self) -> bool:
        """Whether ``kd`` is its default: ``2 sqrt(kp)`` (it then follows ``kp``), 0 for
        types without a servo (torque and force tasks)."""
        return self.kd == task_type(self.type).default_kd(self.kp)

    def label(self) -> str:
        """A short display label of what the task acts on (frame, CoM, joints, contact)."""
        return task_type(self.type).label(self)

    def target(self) -> str:
        """Deprecated: :meth:`label` (this returned a display label, not a target)."""
        warnings.warn("TaskSpec.target() is deprecated: it is a display label, call "
                      "TaskSpec.label()", DeprecationWarning, stacklevel=2)
        return self.label()

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (``source`` and ``line`` included)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def changed_fields(self) -> dict[str, Any]:
        """The fields that differ from a spec of the same name and type with only defaults."""
        base = TaskSpec(self.name, self.type)
        return {
            f.name: getattr(self, f.name) for f in fields(self)
            if f.compare and getattr(self, f.name) != getattr(base, f.name)
        }


@dataclass
class JointLimitSpec:
    """Limit overrides of one joint; ``None`` keeps the model's value.

    ``q_min``/``q_max`` [rad or m], ``v_max`` [rad/s or m/s], ``tau_max`` [Nm].
    """

    name: str
    q_min: float | None = None
    q_max: float | None = None
    v_max: float | None = None
    tau_max: float | None = None
    line: int | None = field(default=None, compare=False)

    def position_range(self, model: Any) -> tuple[float, float]:
        """``(q_min, q_max)`` after the overrides (the model's value where ``None``)."""
        i = model.joint_index(self.name)
        lo = self.q_min if self.q_min is not None else float(model.q_min[i])
        hi = self.q_max if self.q_max is not None else float(model.q_max[i])
        return lo, hi

    def empty_range(self, model: Any) -> str | None:
        """The problem of an override that leaves an empty position range, or ``None``.

        The one home of the check (the parser and :func:`~.builder.add_taskset` report it,
        ``RobotModel.set_position_limits`` refuses it).
        """
        if self.q_min is None and self.q_max is None:
            return None
        lo, hi = self.position_range(model)
        if lo < hi:
            return None
        return (f"the position range of joint '{self.name}' is empty (qmin {lo:g} >= qmax "
                f"{hi:g}); expected qmin < qmax")


@dataclass
class LimitsSpec:
    """A task set's ``<limits>``: which limit constraints are on, and per-joint overrides.

    ``None`` switches keep the controller's setting. ``horizon`` is the position-limit
    horizon [s].
    """

    torque: bool | None = None
    position: bool | None = None
    velocity: bool | None = None
    horizon: float | None = None
    joints: tuple[JointLimitSpec, ...] = ()
    line: int | None = field(default=None, compare=False)


class TaskSet(list):
    """The specs of one task set (a ``list`` of :class:`TaskSpec`), plus its limits.

    Attributes:
        limits: the ``<limits>`` element, or ``None``.
        robot: the ``robot`` attribute of ``<taskset>`` (which robot the file is for), or
            ``None``.
        source: the file name, or ``"<string>"``.
    """

    def __init__(
        self, specs: list[TaskSpec] | tuple[TaskSpec, ...] = (), *,
        limits: LimitsSpec | None = None, robot: str | None = None, source: str = "<python>",
    ) -> None:
        super().__init__(specs)
        self.limits = limits
        self.robot = robot
        self.source = source

    def __eq__(self, other: object) -> bool:
        if isinstance(other, TaskSet):
            return (list.__eq__(self, other) and self.limits == other.limits
                    and self.robot == other.robot)
        return list.__eq__(self, other)

    def __ne__(self, other: object) -> bool:
        return not self == other

    __hash__ = None  # type: ignore[assignment]

    def get(self, name: str) -> TaskSpec:
        """The spec called ``name`` (``KeyError`` if none)."""
        for spec in self:
            if spec.name == name:
                return spec
        raise KeyError(name)

    @property
    def names(self) -> list[str]:
        """The task names, in file order."""
        return [s.name for s in self]

    def __repr__(self) -> str:
        return f"TaskSet({list.__repr__(self)}, limits={self.limits!r}, robot={self.robot!r})"
