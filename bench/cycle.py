"""Per-cycle cost of the iCub standing controller, per controller, solver and formulation.

The problem (the same for every configuration, built by
:func:`ocra_icub.demo.build_standing_controller`): iCub ``iCubGazeboV2_5`` on two feet
(planar contacts, 4 corner points each, mu 0.3), a CoM task tracking a +-3 cm lateral
sinusoid at 0.5 Hz, a full posture task, a torso (chest) orientation task, both hands'
position tasks, torque limits and joint position/velocity limits on. For the hierarchical
controllers the levels are: contacts and CoM 0, torso and hands 1, posture 2 (the hybrid
controller uses the binary coefficients these levels give). Each configuration runs
``--cycles`` cycles at dt = 1 ms, integrating the QP's own accelerations, and reports per
phase the median and the 95th percentile in microseconds:

* ``model``: ``RobotModel.update`` (one Pinocchio pass),
* ``tasks``: task and contact updates (and the reduced formulation's map ``T``),
* ``assembly``: QP assembly,
* ``solve``: the solver adapter call,
* ``cycle``: model + everything ``compute()`` does (what a 1 kHz loop must fit in),
* ``level0``, ``level1``... (hierarchical controllers): each level's reduction and solve.

The ``predicted`` column is the share of cycles answered by the predicted active set (see
``docs/formulation.md``); ``--predict on off`` runs each configuration with and without it.
The baseline of the ratio column is the first configuration of the same run (the machines
are shared and noisy: compare side by side). ``--rounds N`` runs every configuration N
times, round-robin (one round: each configuration once, in order), and reports the median
over the rounds of each figure; the ratio is taken within each round (against that round's
first configuration) and shown as its median and range: a load change that lasts seconds
then moves one round, not one configuration. ``--json`` prints one JSON object instead;
``--plot FILE`` draws every cycle's time (of the last round), the cycles the backend
answered marked.

    python bench/cycle.py                       # WOCRA, all installed solvers, both formulations
    python bench/cycle.py --controllers wocra hocra hybrid --solvers daqp
    python bench/cycle.py --controllers wocra hocra hybrid --solvers daqp \\
        --formulations reduced --rounds 5
    python bench/cycle.py --solvers daqp --formulations reduced --cycles 5000
    python bench/cycle.py --solvers daqp --formulations reduced --predict on off
    python bench/cycle.py --solvers daqp --formulations reduced --predict on off \\
        --plot docs/img/prediction.png
    python bench/cycle.py --json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
import pinocchio as pin

from ocra_control import HocraController, HybridController, WocraController
from ocra_icub import load_model
from ocra_icub.demo import build_standing_controller
from ocra_optim import available_solvers

PHASES = ("model", "tasks", "assembly", "solve", "cycle")
CONTROLLERS = {"wocra": WocraController, "hocra": HocraController, "hybrid": HybridController}


def sway(model, ctrl, cycles: int, dt: float = 1e-3):
    """The benchmarks' closed loop from the model's current state: the CoM target sways
    +-3 cm sideways at 0.5 Hz. Yields ``(k, result, seconds)`` after each cycle
    (``seconds``: ``model.update`` plus ``compute()``), then integrates the QP's own
    accelerations."""
    q, v = model.q.copy(), model.v.copy()
    com = ctrl.get_task("com")
    com0 = model.com.copy()
    w = 2 * math.pi * 0.5
    for k in range(cycles):
        t = k * dt
        s, c = math.sin(w * t), math.cos(w * t)
        com.set_desired(com0 + np.array((0.0, 0.03 * s, 0.0)), (0.0, 0.03 * w * c, 0.0),
                        (0.0, -0.03 * w * w * s, 0.0))
        t0 = time.perf_counter()
        model.update(q, v)
        result = ctrl.compute()
        yield k, result, time.perf_counter() - t0
        v = v + result.dv * dt
        q = pin.integrate(model.model, q, v * dt)


def com_error2(model, ctrl) -> float:
    """Squared CoM tracking error at the model's current state [m^2]."""
    return float(np.sum((model.com - ctrl.get_task("com").desired_position) ** 2))


def run(controller: str, solver: str, formulation: str, cycles: int,
        dt: float = 1e-3, predict: bool = True) -> dict[str, object]:
    """Run one configuration; return per-phase samples [s] and a tracking check."""
    model = load_model()
    model.update(model.home, np.zeros(model.nv))
    ctrl = build_standing_controller(model, CONTROLLERS[controller], solver=solver,
                                     formulation=formulation, dt=dt,
                                     predict_active_set=predict)
    samples = {p: np.zeros(cycles) for p in PHASES}
    levels: dict[str, np.ndarray] = {}
    fallbacks = 0
    err2 = 0.0
    backend = np.zeros(cycles, dtype=bool)  # cycles the prediction did not answer
    for k, result, seconds in sway(model, ctrl, cycles, dt):
        samples["cycle"][k] = seconds
        for phase in ("model", "tasks", "assembly", "solve"):
            samples[phase][k] = result.timings.get(phase, 0.0)
        for key, value in result.timings.items():
            if key.startswith("level"):
                levels.setdefault(key, np.zeros(cycles))[k] = value
        fallbacks += not result.ok
        backend[k] = not ctrl.last_predicted
        err2 += com_error2(model, ctrl)
    counts = ctrl.prediction_counts
    used = sum(counts.values())
    predicted = 100.0 * counts["predicted"] / used if used else float("nan")
    return {"samples": {**samples, **dict(sorted(levels.items()))}, "fallbacks": fallbacks,
            "com_rms_mm": 1e3 * math.sqrt(err2 / cycles), "predicted_pct": predicted,
            "backend": backend}


def plot_cycles(runs: dict[str, dict[str, object]], path: str) -> None:
    """Cycle time against cycle index for each configuration, the cycles that the backend
    answered (not the prediction) marked; saved to ``path`` (matplotlib, Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.5), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for name, out in runs.items():
        us = out["samples"]["cycle"] * 1e6  # type: ignore[index]
        line = ax.plot(us, lw=0.6, label=f"{name}: median {np.median(us):.0f} us")[0]
        marks = np.flatnonzero(out["backend"])  # type: ignore[arg-type]
        if marks.size and marks.size < us.size:
            ax.plot(marks, us[marks], "o", ms=3, color=line.get_color(), mfc="none")
    ax.axhline(400, color="k", lw=0.8, ls="--", label="goal 400 us")
    ax.set_yscale("log")
    top = 5000.0  # the first cycles of a process (kernel loads, workspaces) go above
    first = max(float(out["samples"]["cycle"][0]) * 1e6 for out in runs.values())  # type: ignore[index]
    ax.set_ylim(200.0, top)
    if first > top:
        ax.text(0.01, 0.97, f"first cycle: up to {first / 1e3:.0f} ms (off the scale)",
                transform=ax.transAxes, fontsize=8, va="top")
    ax.set_xlabel("cycle (1 ms each)")
    ax.set_ylabel("model update + compute() [us]")
    ax.set_title("iCub standing: cycle time; circles: cycles the QP backend answered")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path)


def summarize(samples: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """Median and p95 in microseconds per phase."""
    return {
        p: {"median_us": float(np.median(s) * 1e6), "p95_us": float(np.percentile(s, 95) * 1e6)}
        for p, s in samples.items()
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controllers", nargs="*", default=["wocra"],
                        choices=sorted(CONTROLLERS))
    parser.add_argument("--solvers", nargs="*", default=None,
                        help="solver names (default: quadprog, proxsuite, daqp if installed)")
    parser.add_argument("--formulations", nargs="*", default=["reduced", "full"])
    parser.add_argument("--cycles", type=int, default=2000)
    parser.add_argument("--predict", nargs="*", default=["on"], choices=["on", "off"],
                        help="solve on the predicted active set first (WOCRA; default on)")
    parser.add_argument("--rounds", type=int, default=1,
                        help="run the configurations this many times, round-robin, and "
                             "report medians over the rounds (default 1)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plot", metavar="PNG", help="plot the cycle times to this file")
    args = parser.parse_args(argv)
    installed = available_solvers()
    solvers = args.solvers or [s for s in ("daqp", "proxsuite", "quadprog") if s in installed]
    configs = []
    for controller in args.controllers:
        for solver in solvers:
            for formulation in args.formulations:
                for predict in args.predict:
                    name = f"{controller}/{solver}/{formulation}"
                    if len(args.predict) > 1 or predict == "off":
                        name += f"/predict-{predict}"
                    configs.append((name, controller, solver, formulation, predict == "on"))
    rounds: dict[str, list[dict[str, object]]] = {name: [] for name, *_ in configs}
    runs: dict[str, dict[str, object]] = {}
    for _round in range(max(1, args.rounds)):
        for name, controller, solver, formulation, predict in configs:
            out = run(controller, solver, formulation, args.cycles, predict=predict)
            runs[name] = out
            rounds[name].append({
                **summarize(out["samples"]),
                "fallbacks": out["fallbacks"],
                "com_rms_mm": out["com_rms_mm"],
                "predicted_pct": out["predicted_pct"],
            })
    results = combine(rounds)
    if args.plot:
        plot_cycles(runs, args.plot)
    if args.json:
        json.dump({"cycles": args.cycles, "rounds": max(1, args.rounds),
                   "configurations": results}, sys.stdout, indent=1)
        print()
        return 0
    width = max(28, *(len(name) + 1 for name in results))
    head = f"{'configuration':<{width}}" + "".join(f"{p + ' med/p95':>18}" for p in PHASES)
    several = args.rounds > 1
    print(f"iCub standing, {args.cycles} cycles, microseconds; ratio = cycle median / first row;"
          " predicted = cycles answered by the predicted active set"
          + (f"; medians over {args.rounds} rounds, ratio range in brackets" if several else ""))
    print(head + f"{'ratio':>8}" + (f"{'range':>13}" if several else "")
          + f"{'CoM rms mm':>12}{'fallbacks':>10}{'predicted':>11}  levels med/p95")
    for name, r in results.items():
        cells = "".join(f"{r[p]['median_us']:>10.0f} /{r[p]['p95_us']:>6.0f}" for p in PHASES)
        ratio = r["ratio"]
        spread = f"  [{ratio['min']:.2f}-{ratio['max']:.2f}]" if several else ""
        lv = "  ".join(f"{k[5:]}: {r[k]['median_us']:.0f}/{r[k]['p95_us']:.0f}"
                       for k in r if k.startswith("level"))
        pred = r["predicted_pct"]
        pred_txt = f"{pred:.1f} %" if pred == pred else "-"
        print(f"{name:<{width}}{cells}{ratio['median']:>8.2f}"
              + (f"{spread:>13}" if several else "")
              + f"{r['com_rms_mm']:>12.2f}{r['fallbacks']:>10d}{pred_txt:>11}  {lv}")
    return 0


def combine(rounds: dict[str, list[dict[str, object]]]) -> dict[str, dict[str, object]]:
    """Per configuration, the median over the rounds of every phase's median and p95, the
    most fallbacks of a round, and the cycle ratio against the first configuration taken
    round by round (median, min, max)."""
    names = list(rounds)
    first = rounds[names[0]]
    out: dict[str, dict[str, object]] = {}
    for name in names:
        rs = rounds[name]
        phases = [k for k, v in rs[0].items() if isinstance(v, dict)]
        r: dict[str, object] = {
            p: {stat: float(np.median([x[p][stat] for x in rs]))  # type: ignore[index]
                for stat in ("median_us", "p95_us")}
            for p in phases
        }
        ratios = [x["cycle"]["median_us"] / b["cycle"]["median_us"]  # type: ignore[index]
                  for x, b in zip(rs, first, strict=True)]
        r["ratio"] = {"median": float(np.median(ratios)), "min": float(min(ratios)),
                      "max": float(max(ratios))}
        r["fallbacks"] = int(max(x["fallbacks"] for x in rs))  # type: ignore[type-var]
        r["com_rms_mm"] = float(np.median([x["com_rms_mm"] for x in rs]))
        r["predicted_pct"] = float(np.median([x["predicted_pct"] for x in rs]))
        out[name] = r
    return out


if __name__ == "__main__":
    raise SystemExit(main())
