"""Per-cycle cost of the prioritization strategies on the iCub standing problem.

The problem (as ``tests/control/helpers.py: icub_standing``): iCub on two feet (planar
contacts, 4 corner points each, mu 0.3), a CoM task tracking a +-3 cm lateral sinusoid at
0.5 Hz, a full posture task, a torso (chest) orientation task, both hands' position tasks,
torque limits and joint position/velocity limits on. Levels for the hierarchical
controllers: contacts and CoM 0, hands 1, posture and torso 2. Each configuration runs
``--cycles`` cycles at dt = 1 ms from the home posture, integrating the QP's own
accelerations, and reports medians and 95th percentiles in microseconds of:

* ``level0``, ``level1``, ``level2``: each level's reduced problem and solve (``timings``),
* ``assembly``: the QP data (constraints, regularisation, task rows mapped onto ``x``),
* ``solve``: everything after the assembly (all levels, nullspaces, checks),
* ``cycle``: model update + ``compute()`` (what a 1 kHz loop must fit in),

and ``ratio``, the cycle median over the weighted controller's in the same run. Rows:

* ``wocra``: :class:`WocraController`, one QP (the baseline);
* ``hocra``: :class:`HocraController`, three levels;
* ``hybrid``: :class:`HybridController`, the same three levels as coefficients (binary);
* ``hybrid-soft``: the hybrid with ``alpha(hands, posture) = 0.5`` (a stage per hand);
* ``hocra-nullspace``: HOCRA without the predicted cascade (the nullspace cascade every
  cycle), to show what the prediction buys;
* ``hocra-qp``: the nullspace cascade with the unconstrained shortcut and the working set
  off as well (every level a full QP), to show what they buy.

    python bench/priorities.py                 # table
    python bench/priorities.py --cycles 5000 --solver daqp
    python bench/priorities.py --json          # one JSON object
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from ocra_control import (
    HocraController,
    HybridController,
    WocraController,
)
from ocra_icub import load_model
from ocra_icub.demo import build_standing_controller

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cycle import com_error2, summarize, sway  # the same loop and statistics as cycle.py

LEVELS = {"com": 0, "r_hand": 1, "l_hand": 1, "posture": 2, "torso": 2}
PHASES = ("level0", "level1", "level2", "assembly", "solve", "cycle")
CONFIGS = ("wocra", "hocra", "hybrid", "hybrid-soft", "hocra-nullspace", "hocra-qp")


def build(model, config: str, solver: str, formulation: str):
    """The iCub standing controller of the module docstring for one configuration."""
    kwargs: dict[str, object] = {"solver": solver, "formulation": formulation}
    if config == "wocra":
        cls: type = WocraController
    elif config.startswith("hybrid"):
        cls = HybridController
    else:
        cls = HocraController
        kwargs["fast_path"] = kwargs["working_set"] = config != "hocra-qp"
        kwargs["predict_active_set"] = config == "hocra"
    ctrl = build_standing_controller(model, cls, levels=None if config == "wocra" else LEVELS,
                                     **kwargs)
    if config == "hybrid-soft":
        ctrl.set_priority("r_hand", "posture", 0.5)
        ctrl.set_priority("l_hand", "posture", 0.5)
    return ctrl


def run(config: str, cycles: int, solver: str, formulation: str,
        dt: float = 1e-3) -> dict[str, object]:
    """Run one configuration; return per-phase samples [s] and tracking figures."""
    model = load_model()
    model.update(model.home, np.zeros(model.nv))
    ctrl = build(model, config, solver, formulation)
    samples = {p: np.zeros(cycles) for p in PHASES}
    fallbacks, qp_levels, err2 = 0, 0, 0.0
    for k, result, seconds in sway(model, ctrl, cycles, dt):
        samples["cycle"][k] = seconds
        for phase in PHASES[:-1]:
            samples[phase][k] = result.timings.get(phase, 0.0)
        fallbacks += not result.ok
        solution = getattr(ctrl, "last_solution", None)
        if solution is not None:
            qp_levels += sum(stage.qp for stage in solution.stages)
        err2 += com_error2(model, ctrl)
    return {"samples": samples, "fallbacks": fallbacks, "qp_stages_per_cycle": qp_levels / cycles,
            "com_rms_mm": 1e3 * math.sqrt(err2 / cycles)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=2000)
    parser.add_argument("--solver", default="quadprog")
    parser.add_argument("--formulation", default="reduced", choices=("reduced", "full"))
    parser.add_argument("--configs", nargs="*", default=list(CONFIGS), choices=CONFIGS)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    configs = list(dict.fromkeys(["wocra", *args.configs]))  # the baseline first
    results = {}
    for config in configs:
        out = run(config, args.cycles, args.solver, args.formulation)
        results[config] = {
            **summarize(out["samples"]),
            "fallbacks": out["fallbacks"],
            "qp_stages_per_cycle": out["qp_stages_per_cycle"],
            "com_rms_mm": out["com_rms_mm"],
        }
    base = results["wocra"]["cycle"]["median_us"]
    for r in results.values():
        r["ratio"] = r["cycle"]["median_us"] / base
    if args.json:
        json.dump({"cycles": args.cycles, "solver": args.solver,
                   "formulation": args.formulation, "configurations": results},
                  sys.stdout, indent=1)
        print()
        return 0
    print(f"iCub standing, {args.cycles} cycles, {args.solver}/{args.formulation}, "
          "microseconds (median / p95); ratio = cycle median / wocra's")
    head = f"{'configuration':<16}" + "".join(f"{p:>15}" for p in PHASES)
    print(head + f"{'ratio':>7}{'QPs/cyc':>8}{'CoM mm':>8}{'fallb.':>7}")
    for name, r in results.items():
        cells = "".join(f"{r[p]['median_us']:>8.0f} /{r[p]['p95_us']:>5.0f}" for p in PHASES)
        print(f"{name:<16}{cells}{r['ratio']:>7.2f}{r['qp_stages_per_cycle']:>8.2f}"
              f"{r['com_rms_mm']:>8.2f}{r['fallbacks']:>7d}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
