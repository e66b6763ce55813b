"""Controller plus MuJoCo at 1 kHz: real-time factor and the cost of each part, per controller.

Each controller (``--controller``, several side by side in one run) drives
:class:`ocra_icub.ICubSim` (iCub ``iCubGazeboV2_5`` standing on the floor, headless) with the
standing controller of :func:`ocra_icub.scenarios.standing_controller` (solver ``--solver``,
reduced formulation), while the CoM sways +-3 cm sideways at 0.5 Hz, for ``--duration``
simulated seconds. Per cycle it times three parts:

* ``model``: reading the state from MuJoCo and ``RobotModel.update`` (one Pinocchio pass),
* ``controller``: ``compute()`` (tasks, assembly, solve),
* ``sim``: ``ICubSim.step`` (``mj_step1``, the torques, ``mj_step2``),

and reports their median and 95th percentile [us], and the real-time factor: simulated time
over the wall time of the three together (above 1: faster than real time). The machines
are shared and noisy: compare controllers within one run.

``--push`` instead finds, by bisection, the largest 0.2 s chest push (lateral and frontal)
each controller survives and the largest it recovers from cleanly (slow: a few minutes).

    python bench/sim.py                                   # wocra, hocra, hybrid
    python bench/sim.py --controller wocra --duration 10 --json
    python bench/sim.py --push --controller wocra --tolerance 2
"""

from __future__ import annotations

import argparse
import json
import sys

from ocra_icub import ICubSim
from ocra_icub.scenarios import CONTROLLERS, bisect_push, run_scenario, standing_controller

PARTS = ("model", "controller", "sim")
DIRECTIONS = {"lateral": (0.0, 1.0, 0.0), "frontal": (1.0, 0.0, 0.0)}


def measure(controller: str, solver: str, duration: float) -> dict:
    """One sway run: the real-time factor, median/p95 per part [us], the tracking figures."""
    with ICubSim(visual=False) as sim:
        ctrl = standing_controller(sim.model, controller, solver=solver, dt=sim.dt)
        fig = run_scenario(sim, ctrl, duration, sway=0.03, check_eom_every=10**9)
    out: dict = {"real_time_factor": fig.real_time_factor, "fallbacks": fig.fallbacks,
                 "fell": fig.fell, "com_rms_mm": 1e3 * fig.com_rms_error}
    for part in PARTS:
        med, p95 = fig.timing(part)
        out[part] = {"median_us": 1e6 * med, "p95_us": 1e6 * p95}
    return out


def push_limits(controller: str, solver: str, tolerance: float, high: float) -> dict:
    """Largest survived and largest clean push [N], lateral and frontal."""

    def make():
        sim = ICubSim(visual=False)
        return sim, standing_controller(sim.model, controller, solver=solver, dt=sim.dt)

    out = {}
    for name, u in DIRECTIONS.items():
        out[name] = {
            crit: bisect_push(make, u, high=high, tolerance=tolerance, criterion=crit)[0]
            for crit in ("survived", "clean")
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", nargs="+", default=list(CONTROLLERS),
                        choices=list(CONTROLLERS), help="controllers to compare")
    parser.add_argument("--solver", default="daqp", help="QP solver (default daqp)")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds")
    parser.add_argument("--push", action="store_true", help="bisect the push limits instead")
    parser.add_argument("--tolerance", type=float, default=2.0,
                        help="push bisection tolerance [N]")
    parser.add_argument("--max-force", type=float, default=300.0,
                        help="push bisection upper bound [N]")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if not args.duration > 0:
        parser.error(f"--duration: expected simulated seconds > 0, got {args.duration}")

    if args.push:
        results = {c: push_limits(c, args.solver, args.tolerance, args.max_force)
                   for c in args.controller}
        if args.json:
            json.dump({"solver": args.solver, "tolerance_N": args.tolerance,
                       "push_limits_N": results}, sys.stdout, indent=1)
            print()
            return 0
        print(f"0.2 s chest push limits [N] (+-{args.tolerance:g} N), solver {args.solver}")
        print(f"{'controller':<11}{'lateral survived':>18}{'lateral clean':>15}"
              f"{'frontal survived':>18}{'frontal clean':>15}")
        for c, r in results.items():
            print(f"{c:<11}{r['lateral']['survived']:>18.0f}{r['lateral']['clean']:>15.0f}"
                  f"{r['frontal']['survived']:>18.0f}{r['frontal']['clean']:>15.0f}")
        return 0

    results = {c: measure(c, args.solver, args.duration) for c in args.controller}
    if args.json:
        json.dump({"solver": args.solver, "duration_s": args.duration,
                   "controllers": results}, sys.stdout, indent=1)
        print()
        return 0
    print(f"controller + MuJoCo, {args.duration:g} s of CoM sway, solver {args.solver} "
          "(median / p95 per cycle, us)")
    print(f"{'controller':<11}{'RTF':>6}" + "".join(f"{p:>18}" for p in PARTS)
          + f"{'fallbacks':>11}")
    for c, r in results.items():
        cells = "".join(f"{r[p]['median_us']:>10.0f} / {r[p]['p95_us']:<5.0f}" for p in PARTS)
        print(f"{c:<11}{r['real_time_factor']:>6.2f}{cells}{r['fallbacks']:>11}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
