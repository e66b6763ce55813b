"""``ocra-taskset``: check and show XML task sets against a robot.

::

    ocra-taskset check FILE [--robot icub|icub-fixed|panda|PATH.urdf] [--cycle]
    ocra-taskset show FILE [--robot ...] [--xml]

``check`` validates the file (syntax, schema, names on the robot) and prints one line per
task: name, type, frame, level, weight, gains. ``--cycle`` also adds the tasks to a weighted
controller and runs one control cycle at the robot's home posture. ``show`` prints every
resolved spec (defaults applied, OCRA conventions converted), or with ``--xml`` the canonical
XML that :func:`~ocra_control.dump_taskset` writes.

The robot is ``--robot``, else the file's ``<taskset robot="...">``, else iCub. It lives in
this package (the top layer) because it knows every robot: iCub from ``icub-models``, the
Panda from ``example-robot-data``, or any URDF (``--fixed-base`` for arms).

Exit status: 0 when the task set is valid, 1 with the problems on standard error when it is
not (or the robot cannot be loaded), 2 for a wrong command line.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from ocra_control import (
    RobotModel,
    TaskSet,
    TaskSpec,
    WocraController,
    add_taskset,
    dump_taskset,
    load_taskset,
)
from ocra_utils import OcraError, TaskSetError
from ocra_utils.xml import read_xml

__all__ = ["load_robot", "main", "spec_table"]

ROBOTS = ("icub", "icub-fixed", "panda")


def load_robot(robot: str, *, variant: str | None = None, fixed_base: bool = False) -> RobotModel:
    """A robot model by name (``icub``, ``icub-fixed``, ``panda``) or URDF path."""
    from .model import DEFAULT_VARIANT, load_model

    if robot in ("icub", "icub-fixed"):
        return load_model(variant or DEFAULT_VARIANT,
                          floating_base=robot == "icub" and not fixed_base)
    if robot == "panda":
        from ocra_control.robots import load_panda

        return load_panda()
    if robot.endswith(".urdf") or Path(robot).is_file():
        return RobotModel.from_urdf(robot, floating_base=not fixed_base)
    raise OcraError(
        f"unknown robot {robot!r}; expected {', '.join(ROBOTS)} or the path of a .urdf file"
    )


def _g(value: float) -> str:
    return "inf" if math.isinf(value) else f"{value:.4g}"


def _notes(spec: TaskSpec) -> str:
    out = []
    if spec.is_contact:
        if spec.type == "planarcontact":
            out.append(f"{len(spec.points)} points")
        out.append(f"mu {_g(spec.mu)}")
        out.append("hard" if spec.hard and spec.no_motion else
                   "soft" if spec.no_motion else "no no-motion")
    if spec.type in ("cartesian", "pose", "com") and spec.axes != "xyz":
        out.append(f"axes {spec.axes}")
    if spec.weights is not None:
        out.append("per-row weights")
    has_target = any(getattr(spec, f) is not None for f in (
        "desired_position", "desired_orientation", "desired_posture", "desired_torque",
        "desired_wrench"))
    if spec.type not in ("pointcontact", "planarcontact"):
        out.append("target" if has_target else "holds")
    if not spec.active:
        out.append("inactive")
    if spec.priorities:
        out.append("priorities " + ", ".join(f"{k}:{_g(v)}" for k, v in spec.priorities.items()))
    return ", ".join(out)


def spec_table(specs: Sequence[TaskSpec]) -> str:
    """A plain-text table: name, type, frame, level, weight, kp, kd, notes."""
    head = ("name", "type", "frame", "level", "weight", "kp", "kd", "notes")
    rows = [head]
    for s in specs:
        rows.append((s.name, s.type, s.target(), str(s.level), _g(s.weight), _g(s.kp),
                     _g(s.kd), _notes(s)))
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    lines = []
    for r in rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _show(specs: TaskSet, out: TextIO) -> None:
    for spec in specs:
        where = f"line {spec.line}" if spec.line else spec.source
        print(f"{spec.name}: {spec.type} ({where})", file=out)
        changed = spec.changed_fields()
        for key, value in spec.as_dict().items():
            shown = key in ("kp", "kd", "weight", "level") or key in changed
            if shown and key not in ("name", "type", "source", "line"):
                print(f"    {key} = {value!r}", file=out)
    if specs.limits is not None:
        print(f"limits: {specs.limits!r}", file=out)


def _robot_of(path: str) -> str | None:
    try:
        doc = read_xml(path, root_tag="taskset", item_tag="task")
    except TaskSetError:
        return None  # the real load reports it
    return doc.root.get("robot") if not doc.wrapped else None


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ocra-taskset",
        description="Check and show OCRA-Python XML task sets (see docs/tasksets.md).",
    )
    sub = p.add_subparsers(dest="command", required=True)
    for name, helptext in (("check", "validate a task set and print a table of its tasks"),
                           ("show", "print the resolved task specs")):
        s = sub.add_parser(name, help=helptext, description=helptext)
        s.add_argument("file", help="the XML task set")
        s.add_argument("--robot", "-r", help=f"{', '.join(ROBOTS)} or PATH.urdf (default: "
                       "the file's robot attribute, else icub)")
        s.add_argument("--variant", help="icub-models variant (default iCubGazeboV2_5)")
        s.add_argument("--fixed-base", action="store_true",
                       help="fix the base of the robot (URDF robots, or iCub)")
        if name == "check":
            s.add_argument("--cycle", action="store_true",
                           help="also run one control cycle at the home posture")
        else:
            s.add_argument("--xml", action="store_true",
                           help="print the canonical XML instead of the fields")
    return p


def main(argv: Sequence[str] | None = None, *, out: TextIO | None = None,
         err: TextIO | None = None) -> int:
    """Run the command; returns the exit status."""
    out = out or sys.stdout
    err = err or sys.stderr
    args = _parser().parse_args(argv)
    robot_name = args.robot or _robot_of(args.file) or "icub"
    try:
        model = load_robot(robot_name, variant=args.variant, fixed_base=args.fixed_base)
    except OcraError as exc:
        print(f"ocra-taskset: cannot load robot {robot_name!r}: {exc}", file=err)
        return 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            specs = load_taskset(args.file, model)
        except TaskSetError as exc:
            for problem in exc.problems:
                print(problem, file=err)
            n = len(exc.problems)
            print(f"ocra-taskset: {n} problem{'s' if n != 1 else ''} in {args.file}; no task "
                  "was loaded", file=err)
            return 1
    for w in caught:
        print(f"warning: {w.message}", file=err)
    if args.command == "show":
        if args.xml:
            out.write(dump_taskset(specs))
        else:
            _show(specs, out)
        return 0
    print(f"{args.file}: {len(specs)} tasks, valid for robot {model.name!r}", file=out)
    if specs:
        print(spec_table(specs), file=out)
    if specs.limits is not None:
        print(f"limits: {specs.limits!r}", file=out)
    if args.cycle:
        import numpy as np

        controller = WocraController(model)
        try:
            add_taskset(controller, specs)
        except TaskSetError as exc:
            for problem in exc.problems:
                print(problem, file=err)
            return 1
        model.update(model.home, np.zeros(model.nv))
        result = controller.compute()
        status = "ok" if result.ok else f"FAILED ({result.message})"
        print(f"one control cycle at the home posture: {status}", file=out)
        if not result.ok:
            return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
