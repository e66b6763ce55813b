"""``ocra-demo``: iCub standing on two feet, closed loop, headless, with a summary.

The controller (WOCRA, or HOCRA with ``--controller hocra`` once available) holds both feet
flat (planar contacts, 4 corners, mu 0.3), moves the CoM +-3 cm sideways at 0.5 Hz, keeps the
torso upright and the posture, and sends the right hand to a point 10 cm away. The loop
integrates the QP's own accelerations (semi-implicit Euler on the configuration manifold,
dt = 1 ms): the dynamics are exactly the model's, so this checks the controller, not a
simulator. With ``--log run.npz`` the run's telemetry is saved, and with ``--plot run.png``
plotted (task errors, torques, timings).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ocra_control import (
    CoMTask,
    FullPostureTask,
    OrientationTask,
    PlanarContact,
    PositionTask,
    WholeBodyController,
    WocraController,
)
from ocra_utils import Recorder

from .model import load_model

__all__ = [
    "STANDING_LEVELS",
    "DemoSummary",
    "build_standing_controller",
    "main",
    "run_standing_demo",
]

HAND_OFFSET = np.array([1.0, -1.0, 1.0]) / math.sqrt(3.0) * 0.10  # 10 cm forward-in-up


#: Levels of the standing tasks for the hierarchical controllers (contacts are at 0).
STANDING_LEVELS: dict[str, int] = {"com": 0, "torso": 1, "r_hand": 1, "l_hand": 1, "posture": 2}


def build_standing_controller(
    model,
    controller: type[WholeBodyController] = WocraController,
    *,
    levels: Mapping[str, int] | None = STANDING_LEVELS,
    mu: float = 0.3,
    **kwargs: object,
) -> WholeBodyController:
    """The standing controller: both feet, CoM, posture, torso, both hands.

    ``levels`` (task name -> level) are set after the tasks are added; ``None`` leaves every
    task at level 0. ``mu``: the soles' friction coefficient. Other keyword arguments go to
    the controller.
    """
    ctrl = controller(model, **kwargs)  # type: ignore[arg-type]
    for sole in model.sole_frames:
        ctrl.add_task(PlanarContact(sole, sole, model.sole_corners[sole], mu=mu))
    ctrl.add_task(CoMTask("com", kp=400.0, weight=100.0))
    ctrl.add_task(FullPostureTask("posture", kp=10.0, weight=0.01))
    ctrl.add_task(OrientationTask("torso", "chest", kp=20.0, weight=1.0))
    ctrl.add_task(PositionTask("r_hand", "r_hand", kp=100.0, weight=100.0))
    ctrl.add_task(PositionTask("l_hand", "l_hand", kp=100.0, weight=100.0))
    for name, level in (levels or {}).items():
        ctrl.get_task(name).level = level
    return ctrl


@dataclass
class DemoSummary:
    """Figures of one demo run (SI units unless the name says otherwise)."""

    duration: float
    cycles: int
    com_rms_error: float
    com_max_error: float
    feet_max_drift: float
    hand_error_at_2s: float
    hand_final_error: float
    max_torque_ratio: float
    fallbacks: int
    max_eom_residual: float
    cycle_median_us: float
    cycle_p95_us: float
    predicted_share: float = float("nan")  # cycles answered by the predicted active set
    extra: dict[str, float] = field(default_factory=dict)

    def table(self) -> str:
        """The summary as aligned text."""
        rows = [
            ("simulated time", f"{self.duration:.2f} s ({self.cycles} cycles at 1 kHz)"),
            ("CoM tracking error", f"RMS {1e3 * self.com_rms_error:.2f} mm, "
                                   f"max {1e3 * self.com_max_error:.2f} mm"),
            ("feet drift (max)", f"{1e3 * self.feet_max_drift:.4f} mm"),
            ("right hand error", f"{1e3 * self.hand_error_at_2s:.2f} mm at 2 s, "
                                 f"{1e3 * self.hand_final_error:.2f} mm at the end"),
            ("largest |tau| / tau_max", f"{self.max_torque_ratio:.2f}"),
            ("largest EoM residual", f"{self.max_eom_residual:.1e} (relative)"),
            ("QP fallbacks", f"{self.fallbacks}"),
            ("predicted active set", f"{100 * self.predicted_share:.1f} % of the cycles"),
            ("cycle time (model + control)", f"median {self.cycle_median_us:.0f} us, "
                                             f"p95 {self.cycle_p95_us:.0f} us"),
        ]
        width = max(len(k) for k, _ in rows)
        return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def run_standing_demo(
    duration: float = 5.0,
    *,
    solver: str = "daqp",
    formulation: str = "reduced",
    controller: type[WholeBodyController] = WocraController,
    dt: float = 1e-3,
    recorder: Recorder | None = None,
    check_eom_every: int = 50,
) -> DemoSummary:
    """Run the standing demo for ``duration`` seconds and return its figures."""
    model = load_model()
    q, v = model.home.copy(), np.zeros(model.nv)
    model.update(q, v)
    ctrl = build_standing_controller(model, controller, solver=solver,
                                     formulation=formulation, dt=dt)
    com_task = ctrl.get_task("com")
    hand = ctrl.get_task("r_hand")
    com0 = model.com.copy()
    target = model.position("r_hand") + HAND_OFFSET
    hand.set_desired(target)
    soles0 = {s: model.position(s) for s in model.sole_frames}
    cycles = round(duration / dt)
    omega = 2 * math.pi * 0.5
    com_err = np.zeros(cycles)
    hand_err = np.zeros(cycles)
    times = np.zeros(cycles)
    feet = 0.0
    tau_ratio = 0.0
    fallbacks = 0
    eom = 0.0
    for k in range(cycles):
        t = k * dt
        s, c = math.sin(omega * t), math.cos(omega * t)
        com_task.set_desired(com0 + np.array((0.0, 0.03 * s, 0.0)),
                             (0.0, 0.03 * omega * c, 0.0), (0.0, -0.03 * omega**2 * s, 0.0))
        t0 = time.perf_counter()
        model.update(q, v)
        result = ctrl.compute()
        times[k] = time.perf_counter() - t0
        com_err[k] = float(np.linalg.norm(model.com - com_task.desired_position))
        hand_err[k] = float(np.linalg.norm(model.position("r_hand") - target))
        feet = max(feet, *(float(np.linalg.norm(model.position(f) - p))
                           for f, p in soles0.items()))
        tau_ratio = max(tau_ratio, float(np.max(np.abs(result.tau) / model.tau_max)))
        fallbacks += not result.ok
        if result.ok and k % check_eom_every == 0:
            eom = max(eom, result.eom_residual)
        if recorder is not None:
            recorder.record(
                t=t, tau=result.tau, **{"error/com": model.com - com_task.desired_position,
                                        "error/r_hand": model.position("r_hand") - target},
                **{f"time/{p}": result.timings[p] for p in ("model", "tasks", "assembly",
                                                             "solve")},
            )
        v = v + result.dv * dt
        q = pin.integrate(model.model, q, v * dt)
    at2 = min(cycles - 1, round(2.0 / dt))
    counts = ctrl.prediction_counts
    answered = sum(counts.values())
    return DemoSummary(
        duration=cycles * dt, cycles=cycles,
        com_rms_error=float(np.sqrt(np.mean(com_err**2))), com_max_error=float(com_err.max()),
        feet_max_drift=feet, hand_error_at_2s=float(hand_err[at2]),
        hand_final_error=float(hand_err[-1]), max_torque_ratio=tau_ratio,
        fallbacks=fallbacks, max_eom_residual=eom,
        cycle_median_us=float(np.median(times) * 1e6),
        cycle_p95_us=float(np.percentile(times, 95) * 1e6),
        predicted_share=counts["predicted"] / answered if answered else float("nan"),
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ocra-demo``."""
    parser = argparse.ArgumentParser(prog="ocra-demo", description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds")
    parser.add_argument("--solver", default="daqp")
    parser.add_argument("--formulation", default="reduced",
                        choices=["full", "reduced", "acc_force"])
    parser.add_argument("--log", help="save the telemetry to this .npz file")
    parser.add_argument("--plot", help="plot the telemetry to this .png file")
    args = parser.parse_args(argv)
    recorder = Recorder() if (args.log or args.plot) else None
    print(f"iCub standing demo: WOCRA, solver {args.solver}, {args.formulation} formulation, "
          f"{args.duration:.1f} s closed loop (integrated QP accelerations)")
    summary = run_standing_demo(args.duration, solver=args.solver,
                                formulation=args.formulation, recorder=recorder)
    print(summary.table())
    if recorder is not None and args.log:
        recorder.save(args.log)
        print(f"  telemetry saved to {args.log}")
    if recorder is not None and args.plot:
        from ocra_utils.plots import plot_run

        plot_run(recorder, args.plot, title="iCub standing demo")
        print(f"  plot saved to {args.plot}")
    ok = summary.fallbacks == 0 and summary.com_rms_error < 5e-3
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
