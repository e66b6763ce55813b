"""Write task specs, or a controller's tasks, back to an XML task set.

:func:`dump_taskset` writes one ``<taskset>`` element in the canonical form of the format:
canonical type names, this project's contact convention (``normal="+z"``), radians, every
float with all its digits (``repr``), ``<joints>`` by name. Reading the text back with
:func:`~.parser.load_taskset` gives specs equal to the ones written.

From a controller, :func:`spec_from_task` reads each task's current settings: gains,
weights, level, activity, desired values (a task that has never been updated and had no
target set holds, and is written without ``<desired>``). Per-row gains cannot be written (the
format has scalar gains) and raise :class:`~ocra_utils.TaskSetError`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from lxml import etree

from ocra_utils import TaskSetError
from ocra_utils.conversions import matrix_to_quat, quat_xyzw_to_wxyz

from ..contacts.base import Contact
from ..contacts.planar_contact import PlanarContact
from ..contacts.point_contact import PointContact
from ..tasks import OrientationTask, PoseTask, PositionTask
from ..tasks.base import MotionTask, Task
from ..tasks.com import CoMTask
from ..tasks.force import ContactForceTask
from ..tasks.posture import FullPostureTask, PartialPostureTask
from ..tasks.torque import TorqueTask
from .spec import LimitsSpec, TaskSet, TaskSpec

__all__ = ["dump_taskset", "spec_from_task", "specs_from_controller"]

_IDENTITY = (1.0, 0.0, 0.0, 0.0)
_COMPONENTS = ("fx", "fy", "fz", "tx", "ty", "tz")


def _num(value: float) -> str:
    value = float(value)
    if value == int(value) and abs(value) < 1e15:
        return str(int(value)) if not (value == 0 and math.copysign(1, value) < 0) else "0"
    return repr(value)


def _nums(values: Iterable[float]) -> str:
    return " ".join(_num(v) for v in values)


def _quat(R: np.ndarray) -> tuple[float, float, float, float]:
    q = quat_xyzw_to_wxyz(matrix_to_quat(R))
    return tuple(float(c) for c in q)  # type: ignore[return-value]


def _scalar(value: Any, what: str, task: str) -> float:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size and np.all(arr == arr[0]):
        return float(arr[0])
    raise TaskSetError(
        f"task {task!r}: {what} differs between rows ({arr.tolist()}); the XML format has one "
        f"{what} per task, expected a scalar"
    )


def _weights(task: Task) -> tuple[float, tuple[float, ...] | None]:
    w = task.weight
    if w.size and np.all(w == w[0]):
        return float(w[0]), None
    return 1.0, tuple(float(x) for x in w)


# ====================================================================== tasks -> specs
def spec_from_task(task: Task) -> TaskSpec:
    """The spec of a task's current settings (the task should be added to a controller)."""
    weight, weights = _weights(task)
    f: dict[str, Any] = {"weight": weight, "weights": weights, "level": task.level,
                         "active": task.active}
    if isinstance(task, MotionTask):
        f["kp"] = _scalar(task.kp, "kp", task.name)
        f["kd"] = _scalar(task.kd, "kd", task.name)
    if isinstance(task, (PositionTask, OrientationTask, PoseTask)):
        f["frame"] = task.frame
        f["offset"] = tuple(float(c) for c in task.offset)
        f["offset_orientation"] = _quat(task.offset_rotation)
    if isinstance(task, (PositionTask, PoseTask, CoMTask)):
        f["axes"] = "".join("xyz"[i] for i in task.axes)
    if isinstance(task, (PositionTask, CoMTask)):
        p = task.desired_position
        f["desired_position"] = None if p is None else tuple(float(c) for c in p)
        return TaskSpec(task.name, "cartesian" if isinstance(task, PositionTask) else "com",
                        **f)
    if isinstance(task, OrientationTask):
        R = task.desired_orientation
        f["desired_orientation"] = None if R is None else _quat(R)
        return TaskSpec(task.name, "orientation", **f)
    if isinstance(task, PoseTask):
        pose = task.desired_pose
        if pose is not None:
            f["desired_position"] = tuple(float(c) for c in pose.translation)
            f["desired_orientation"] = _quat(pose.rotation)
        return TaskSpec(task.name, "pose", **f)
    if isinstance(task, (FullPostureTask, PartialPostureTask)):
        q = task.desired_q
        f["desired_posture"] = None if q is None else tuple(float(c) for c in q)
        if isinstance(task, PartialPostureTask):
            f["joints"] = tuple(task.joints)
            return TaskSpec(task.name, "partialposture", **f)
        return TaskSpec(task.name, "fullposture", **f)
    if isinstance(task, TorqueTask):
        model = task.model
        all_joints = model is not None and tuple(task.joints) == tuple(model.joint_names)
        f["joints"] = None if all_joints else tuple(task.joints)
        tau = task.desired_torque
        f["desired_torque"] = None if not np.any(tau) else tuple(float(c) for c in tau)
        return TaskSpec(task.name, "torque", **f)
    if isinstance(task, ContactForceTask):
        f.update(contact=task.contact.name, kp=float(task.kp), ki=float(task.ki),
                 components=" ".join(_COMPONENTS[i] for i in task.components))
        w = task.desired_wrench
        f["desired_wrench"] = None if not np.any(w) else tuple(float(c) for c in w)
        return TaskSpec(task.name, "force", **f)
    if isinstance(task, Contact):
        f.update(frame=task.frame, mu=float(task.mu),
                 min_normal_force=float(task.min_normal_force),
                 max_normal_force=float(task.max_normal_force), hard=bool(task.hard),
                 no_motion=bool(task.no_motion), kp=_scalar(task.motion.kp, "kp", task.name),
                 kd=_scalar(task.motion.kd, "kd", task.name))
        if isinstance(task, PointContact):
            f["offset"] = tuple(float(c) for c in task.offset)
            f["offset_orientation"] = _quat(task.offset_rotation)
            return TaskSpec(task.name, "pointcontact", **f)
        if isinstance(task, PlanarContact):
            f["points"] = tuple(tuple(float(c) for c in p) for p in task.points)
            return TaskSpec(task.name, "planarcontact", **f)
    raise TaskSetError(
        f"task {task.name!r} of type {type(task).__name__} has no XML form; expected a task "
        "of ocra_control.tasks or ocra_control.contacts"
    )


def specs_from_controller(controller: Any) -> TaskSet:
    """The specs of every task of a controller (in insertion order), with its limit switches.

    A hybrid controller's priority coefficients that differ from what the levels give (1
    from a higher level to a lower one, else 0) become ``<priority>`` elements.
    """
    tasks = controller.tasks
    specs = [spec_from_task(t) for t in tasks.values()]
    if hasattr(controller, "priority"):  # the hybrid controller: coefficients off the levels
        for spec in specs:
            for other in tasks:
                if other == spec.name:
                    continue
                value = float(controller.priority(spec.name, other))
                default = 1.0 if tasks[spec.name].level < tasks[other].level else 0.0
                if value != default:
                    spec.priorities[other] = value
    limits = None
    if all(hasattr(controller, a) for a in ("torque_limits", "joint_limits",
                                            "velocity_limits")):
        limits = LimitsSpec(
            torque=bool(controller.torque_limits.enabled),
            position=bool(controller.joint_limits.enabled),
            velocity=bool(controller.velocity_limits.enabled),
            horizon=float(controller.joint_limits.horizon),
        )
    return TaskSet(specs, limits=limits, robot=getattr(controller.model, "name", None))


# ====================================================================== specs -> XML
def _sub(parent: etree._Element, tag: str, text: str | None = None, **attrs: str) -> Any:
    el = etree.SubElement(parent, tag, {k: v for k, v in attrs.items() if v is not None})
    if text is not None:
        el.text = text
    return el


def _task_element(parent: etree._Element, spec: TaskSpec) -> None:
    task = _sub(parent, "task", name=spec.name, type=spec.type)
    t = spec.type
    params: dict[str, str] = {}
    if t != "torque":
        params["kp"] = _num(spec.kp)
    if t not in ("torque", "force") and not spec.kd_is_critical:
        params["kd"] = _num(spec.kd)
    if t == "force" and spec.ki:
        params["ki"] = _num(spec.ki)
    params["weight"] = _num(spec.weight)
    if spec.level:
        params["hierarchyLevel"] = str(int(spec.level))
    if t in ("cartesian", "pose", "com") and spec.axes != "xyz":
        params["axes"] = spec.axes
    if t == "force":
        params["components"] = spec.components
    if spec.is_contact:
        params["mu"] = _num(spec.mu)
        if spec.min_normal_force:
            params["minNormalForce"] = _num(spec.min_normal_force)
        if math.isfinite(spec.max_normal_force):
            params["maxNormalForce"] = _num(spec.max_normal_force)
        if t == "pointcontact" or not spec.hard:
            params["hard"] = "true" if spec.hard else "false"
        if not spec.no_motion:
            params["noMotion"] = "false"
        if t == "pointcontact":
            params["normal"] = "+z"
    if not spec.active:
        params["active"] = "false"
    if spec.transition:
        params["transition"] = _num(spec.transition)
    _sub(task, "params", **params)
    if spec.frame is not None:
        _sub(task, "segment", spec.frame)
    has_offset = (tuple(spec.offset) != (0.0, 0.0, 0.0)
                  or tuple(spec.offset_orientation) != _IDENTITY)
    if t in ("cartesian", "pose", "orientation", "pointcontact") and has_offset:
        attrs = dict(zip(("x", "y", "z"), (_num(c) for c in spec.offset), strict=True))
        if tuple(spec.offset_orientation) != _IDENTITY:
            attrs.update(zip(("qw", "qx", "qy", "qz"),
                             (_num(c) for c in spec.offset_orientation), strict=True))
        _sub(task, "offset", **attrs)
    if t == "planarcontact":
        for p in spec.points:
            _sub(task, "offset", **dict(zip(("x", "y", "z"), (_num(c) for c in p),
                                            strict=True)))
    if t == "force" and spec.contact is not None:
        _sub(task, "contact", spec.contact)
    # desired values
    attrs: dict[str, str] = {}
    if spec.desired_position is not None and t in ("cartesian", "pose", "com"):
        attrs.update(zip(("x", "y", "z"), (_num(c) for c in spec.desired_position),
                         strict=True))
    if spec.desired_orientation is not None and t in ("orientation", "pose"):
        attrs.update(zip(("qw", "qx", "qy", "qz"), (_num(c) for c in spec.desired_orientation),
                         strict=True))
    if attrs:
        _sub(task, "desired", **attrs)
    posture = spec.desired_posture if t in ("fullposture", "partialposture") else None
    holes = posture is not None and any(v is None for v in posture)
    if posture is not None and not holes:
        _sub(task, "desired", _nums(posture))  # type: ignore[arg-type]
    if t == "torque" and spec.desired_torque is not None:
        _sub(task, "desired", _nums(spec.desired_torque))
    if t == "force" and spec.desired_wrench is not None:
        _sub(task, "desired", _nums(spec.desired_wrench))
    # joints: the selection (partial posture, torque) and the held entries of a target
    joints = list(spec.joints) if spec.joints is not None else None
    if (t in ("partialposture", "torque") and joints is not None) or holes:
        el = _sub(task, "joints")
        names = joints if joints is not None else None
        if names is None:  # a full posture with held joints: only the joints with a target
            names_des = [(i, v) for i, v in enumerate(posture or ())]
            for i, v in names_des:
                if v is not None:
                    _sub(el, "joint", index=str(i), des=_num(v))
        else:
            for i, name in enumerate(names):
                des = None
                if holes and posture is not None and posture[i] is not None:
                    des = _num(posture[i])
                _sub(el, "joint", name=name, des=des)
    if spec.weights is not None:
        _sub(task, "weights", _nums(spec.weights))
    for other, value in spec.priorities.items():
        _sub(task, "priority", over=other, value=_num(value))


def _limits_element(parent: etree._Element, limits: LimitsSpec) -> None:
    attrs: dict[str, str] = {}
    for key in ("torque", "position", "velocity"):
        value = getattr(limits, key)
        if value is not None:
            attrs[key] = "true" if value else "false"
    if limits.horizon is not None:
        attrs["horizon"] = _num(limits.horizon)
    el = _sub(parent, "limits", **attrs)
    for j in limits.joints:
        _sub(el, "joint", name=j.name,
             qmin=None if j.q_min is None else _num(j.q_min),
             qmax=None if j.q_max is None else _num(j.q_max),
             vmax=None if j.v_max is None else _num(j.v_max),
             taumax=None if j.tau_max is None else _num(j.tau_max))


def dump_taskset(what: Any, *, robot: str | None = None) -> str:
    """XML text of a task set.

    Args:
        what: a controller (its tasks, via :func:`spec_from_task`, and its limit switches),
            a :class:`~.spec.TaskSet`, or any iterable of :class:`~.spec.TaskSpec` or of
            (added) :class:`~ocra_control.tasks.base.Task`.
        robot: the ``robot`` attribute to write (default: the task set's, or the
            controller's model name).

    Returns:
        the text of one ``<taskset>`` document, ending with a newline.
    """
    if hasattr(what, "tasks") and hasattr(what, "model"):
        specs: TaskSet = specs_from_controller(what)
    elif isinstance(what, TaskSet):
        specs = what
    else:
        items = list(what)
        specs = TaskSet([spec_from_task(x) if isinstance(x, Task) else x for x in items])
        for s in specs:
            if not isinstance(s, TaskSpec):
                raise TaskSetError(f"dump_taskset: expected tasks or task specs, got "
                                   f"{type(s).__name__}")
    root = etree.Element("taskset")
    name = robot if robot is not None else specs.robot
    if name:
        root.set("robot", name)
    for spec in specs:
        _task_element(root, spec)
    if specs.limits is not None:
        _limits_element(root, specs.limits)
    etree.indent(root, space="  ")
    body = etree.tostring(root, encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n"
