"""A priority change at run time, abrupt and over a transition: per-cycle torque changes.

iCub standing (as ``tests/control/helpers.py: icub_standing``) under the hybrid
controller, levels: contacts and CoM 0, hands 1, torso and posture 2. The right hand is sent
15 cm forward and 10 cm up; after ``--settle`` seconds its level goes from 1 to 3 (below the
posture, which then decides the arm), either at once (``task.level = 3``) or through the
priority coefficients over ``--duration`` seconds (``ctrl.set_level("r_hand", 3,
duration=...)``). The loop is integrated (``v += dv dt``, ``q = integrate(q, v dt)``) at
dt = 1 ms. Printed: the largest per-cycle torque change ``max_k ||tau_k - tau_{k-1}||_inf``
after the switch, for both, and before it (the motion alone). ``--plot PATH`` saves the
torque of the right shoulder and elbow joints and the per-cycle change over time.

    python bench/priority_transition.py
    python bench/priority_transition.py --plot docs/img/priority_transition.png
    python bench/priority_transition.py --json
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import pinocchio as pin

from ocra_control import (
    HybridController,
)
from ocra_icub import load_model
from ocra_icub.demo import build_standing_controller

LEVELS = {"com": 0, "r_hand": 1, "l_hand": 1, "torso": 2, "posture": 2}
JOINTS = ("r_shoulder_pitch", "r_elbow")


def build(model) -> HybridController:
    return build_standing_controller(model, HybridController, levels=LEVELS)


def run(duration: float, settle: float = 0.1, after: float = 0.6,
        dt: float = 1e-3) -> dict[str, object]:
    """Torques of one run; ``duration = 0`` switches at once."""
    model = load_model()
    q, v = model.home.copy(), np.zeros(model.nv)
    model.update(q, v)
    ctrl = build(model)
    ctrl.get_task("r_hand").set_desired(model.position("r_hand") + np.array([0.15, 0.0, 0.1]))
    n_settle, n = round(settle / dt), round((settle + after) / dt)
    taus = np.zeros((n, model.na))
    for k in range(n):
        if k == n_settle:
            if duration > 0.0:
                ctrl.set_level("r_hand", 3, duration=duration)
            else:
                ctrl.get_task("r_hand").level = 3
        model.update(q, v)
        result = ctrl.compute()
        if not result.ok:
            raise RuntimeError(f"cycle {k}: {result.message}")
        taus[k] = result.tau
        v = v + result.dv * dt
        q = pin.integrate(model.model, q, v * dt)
    steps = np.abs(np.diff(taus, axis=0)).max(axis=1)  # steps[k-1]: cycle k vs k-1
    return {
        "time": np.arange(n) * dt, "tau": taus, "steps": steps, "switch": n_settle,
        "joints": [model.joint_names.index(j) for j in JOINTS],
        "before": float(steps[: n_settle - 1].max()) if n_settle > 1 else 0.0,
        "after": float(steps[n_settle - 1:].max()),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.5)
    parser.add_argument("--settle", type=float, default=0.1)
    parser.add_argument("--plot", default=None, help="save a PNG there")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    abrupt = run(0.0, settle=args.settle)
    smooth = run(args.duration, settle=args.settle)
    out = {
        "abrupt_max_step_Nm": abrupt["after"], "transition_max_step_Nm": smooth["after"],
        "before_switch_max_step_Nm": smooth["before"], "duration_s": args.duration,
    }
    if args.json:
        json.dump(out, sys.stdout, indent=1)
        print()
    else:
        print(f"largest per-cycle torque change after the switch: abrupt {abrupt['after']:.3f} "
              f"Nm, over {args.duration:g} s {smooth['after']:.3f} Nm (before the switch "
              f"{smooth['before']:.3f} Nm)")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        t = abrupt["time"]
        for j, name in zip(abrupt["joints"], JOINTS, strict=True):
            axes[0].plot(t, abrupt["tau"][:, j], "--", label=f"{name}, abrupt")
            axes[0].plot(t, smooth["tau"][:, j], label=f"{name}, {args.duration:g} s transition")
        axes[0].set_ylabel("torque [Nm]")
        axes[0].legend(fontsize=8)
        axes[0].set_title("r_hand from level 1 to level 3 (below the posture)")
        axes[1].semilogy(t[1:], abrupt["steps"] + 1e-6, "--", label="abrupt")
        axes[1].semilogy(t[1:], smooth["steps"] + 1e-6, label=f"{args.duration:g} s transition")
        axes[1].set_ylabel("max |tau_k - tau_(k-1)| [Nm]")
        axes[1].set_xlabel("time [s]")
        axes[1].legend(fontsize=8)
        for ax in axes:
            ax.axvline(t[abrupt["switch"]], color="grey", lw=0.5)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"saved {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
