"""The cycle budget in closed loop: cycle times, fallbacks, degraded cycles under a push.

Each controller (``--controllers``) on each backend (``--solvers``) drives
:class:`ocra_icub.ICubSim` (iCub standing on the floor, headless) with the standing
controller of :func:`ocra_icub.scenarios.standing_controller` (levels for the cascades,
reduced formulation), once per ``--budgets`` entry (seconds, ``none``: no budget), for
``--duration`` simulated seconds with a lateral chest push of ``--push`` newtons from 0.5 s
for 0.2 s. Per run it reports, from ``result.timings["total"]`` (the cycle as
``compute()`` measures it), over every cycle but the first (which builds the layout and
loads the kernels: ``first_ms``): the largest and the 99th-percentile cycle time [ms], how
many cycles ended more than 1 ms past the budget, the number of fallback cycles, of
degraded ones (an OK result whose cascade stopped before its last level, for the budget or
because a stage failed) and whether the robot stayed up; and the largest CPU time of a
cycle (``time.thread_time`` around ``compute()``). The machines are shared and noisy: a
cycle preempted by another process shows up in the largest wall time whatever its phase,
not in its CPU time; compare the rows of one run.

    python bench/budget.py                                  # 3 x 3 x (none, 1 ms, 5 ms)
    python bench/budget.py --controllers hocra --solvers daqp --budgets none 0.001 --json
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from ocra_icub import ICubSim
from ocra_icub.scenarios import Push, run_scenario, standing_controller


def _budget(text: str) -> float | None:
    return None if text.lower() == "none" else float(text)


def measure(controller: str, solver: str, budget: float | None, duration: float,
            push: float) -> dict:
    """One closed-loop run; its figures (see the module documentation)."""
    with ICubSim(visual=False) as sim:
        ctrl = standing_controller(sim.model, controller, solver=solver, cycle_budget=budget)
        totals: list[float] = []
        cpu: list[float] = []
        degraded = 0
        compute = ctrl.compute

        def counted():
            nonlocal degraded
            c0 = time.thread_time()
            result = compute()
            cpu.append(time.thread_time() - c0)
            totals.append(result.timings["total"])
            solution = getattr(ctrl, "last_solution", None)
            degraded += bool(result.ok and solution is not None and solution.degraded)
            return result

        ctrl.compute = counted  # type: ignore[method-assign]
        figures = run_scenario(sim, ctrl, duration,
                               push=Push((0.0, push, 0.0), start=0.5, duration=0.2))
    first, t = totals[0] * 1e3, np.array(totals[1:]) * 1e3
    over = int(np.count_nonzero(t > budget * 1e3 + 1.0)) if budget is not None else 0
    return {
        "controller": controller, "solver": solver,
        "budget_ms": None if budget is None else budget * 1e3,
        "max_ms": float(t.max()), "p99_ms": float(np.percentile(t, 99)),
        "median_ms": float(np.median(t)), "first_ms": first, "over_budget": over,
        "cpu_max_ms": float(max(cpu[1:])) * 1e3,
        "fallbacks": figures.fallbacks, "degraded": degraded, "cycles": figures.cycles,
        "survived": not figures.fell,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", nargs="+", default=["wocra", "hocra", "hybrid"])
    parser.add_argument("--solvers", nargs="+", default=["quadprog", "daqp", "proxsuite"])
    parser.add_argument("--budgets", nargs="+", type=_budget, default=[None, 1e-3, 5e-3])
    parser.add_argument("--duration", type=float, default=1.5, help="simulated seconds")
    parser.add_argument("--push", type=float, default=60.0, help="lateral chest push [N]")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    rows = [measure(c, s, b, args.duration, args.push)
            for c in args.controllers for s in args.solvers for b in args.budgets]
    if args.json:
        json.dump({"rows": rows}, sys.stdout, indent=2)
        print()
        return 0
    print("| controller | backend | budget | max [ms] | p99 [ms] | > budget + 1 ms "
          "| max CPU [ms] | fallbacks | degraded | survived |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        budget = "none" if r["budget_ms"] is None else f"{r['budget_ms']:g} ms"
        over = "" if r["budget_ms"] is None else str(r["over_budget"])
        print(f"| {r['controller']} | {r['solver']} | {budget} | {r['max_ms']:.1f} | "
              f"{r['p99_ms']:.2f} | {over} | {r['cpu_max_ms']:.1f} | {r['fallbacks']} | "
              f"{r['degraded']} | "
              f"{'yes' if r['survived'] else 'no'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
