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
``--figures`` measures everything docs/benchmarks.md reports, per controller: a 30 s stand
(base drift, foot slip), the sway (CoM RMS error from MuJoCo's CoM, foot slip and roll,
measured against QP sole forces), the right hand 10 cm forward (error at 2 s), the push
limits, with ``--min-normal-force`` per sole corner [N] (default: the standing set's).
``--plot-push PNG`` draws a lateral push recovery, with and without the minimum normal force;
``--render PNG`` takes the README's picture (iCub after 1 s of standing; needs an OpenGL,
e.g. ``MUJOCO_GL=osmesa``); ``--gif GIF`` an animation of one period of the CoM sway, seen
from the front (20 frames per second; needs Pillow, which matplotlib installs).

    python bench/sim.py                                   # wocra, hocra, hybrid
    python bench/sim.py --controller wocra --duration 10 --json
    python bench/sim.py --push --controller wocra --tolerance 2
    python bench/sim.py --figures --json > figures.json   # slow: about 10 minutes
    python bench/sim.py --plot-push docs/img/push_recovery.png --push-force 50
    MUJOCO_GL=osmesa python bench/sim.py --render docs/img/icub_mujoco.png
    MUJOCO_GL=osmesa python bench/sim.py --gif docs/img/sway.gif
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from ocra_icub import ICubSim
from ocra_icub.scenarios import (
    CONTROLLERS,
    MIN_NORMAL_FORCE,
    Push,
    bisect_push,
    run_scenario,
    standing_controller,
)
from ocra_utils import Recorder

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


def push_limits(controller: str, solver: str, tolerance: float, high: float,
                fmin: float = MIN_NORMAL_FORCE) -> dict:
    """Largest survived and largest clean push [N], lateral and frontal."""

    def make():
        sim = ICubSim(visual=False)
        return sim, standing_controller(sim.model, controller, solver=solver, dt=sim.dt,
                                        min_normal_force=fmin)

    out = {}
    for name, u in DIRECTIONS.items():
        out[name] = {
            crit: bisect_push(make, u, high=high, tolerance=tolerance, criterion=crit)[0]
            for crit in ("survived", "clean")
        }
    return out


def figures(controller: str, solver: str, tolerance: float, high: float, fmin: float) -> dict:
    """Every figure of docs/benchmarks.md for one controller (SI units; roll in degrees)."""

    def run(duration: float, **kwargs):
        with ICubSim(visual=False) as sim:
            ctrl = standing_controller(sim.model, controller, solver=solver, dt=sim.dt,
                                       min_normal_force=fmin)
            return run_scenario(sim, ctrl, duration, check_eom_every=10**9, **kwargs)

    stand, sway, reach = run(30.0), run(10.0, sway=0.03), run(2.5, reach=(0.10, 0.0, 0.0))
    return {
        "stand_30s": {"fell": stand.fell, "base_drift_m": stand.base_drift,
                      "foot_slip_m": stand.foot_slip, "fallbacks": stand.fallbacks},
        "sway_10s": {"fell": sway.fell, "com_rms_m": sway.com_rms_error,
                     "com_max_m": sway.com_max_error, "foot_slip_m": sway.foot_slip,
                     "foot_roll_deg": sway.foot_roll, "min_sole_force_N": sway.min_sole_force,
                     "force_rms_difference_N": sway.force_rms_difference,
                     "peak_sole_force_N": sway.peak_sole_force,
                     "force_error_share": sway.force_error_share,
                     "real_time_factor": sway.real_time_factor,
                     **{f"{p}_median_us": 1e6 * sway.timing(p)[0] for p in PARTS},
                     **{f"{p}_p95_us": 1e6 * sway.timing(p)[1] for p in PARTS}},
        "reach_10cm": {"fell": reach.fell, "hand_error_at_2s_m": reach.hand_error_at_2s,
                       "foot_slip_m": reach.foot_slip},
        "push_limits_N": push_limits(controller, solver, tolerance, high, fmin),
    }


def plot_push(out: str, force: float, solver: str) -> None:
    """A lateral chest push, with the standing set's minimum normal force and without."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    runs = {}
    for label, fmin in ((f"min. normal force {MIN_NORMAL_FORCE:g} N per corner",
                         MIN_NORMAL_FORCE), ("no minimum normal force", 0.0)):
        rec = Recorder()
        with ICubSim(visual=False) as sim:
            ctrl = standing_controller(sim.model, "wocra", solver=solver, dt=sim.dt,
                                       min_normal_force=fmin)
            fig_ = run_scenario(sim, ctrl, 2.5, push=Push((0.0, force, 0.0), 0.3), recorder=rec)
        runs[label] = (rec.as_dict(), fig_)
    fig = Figure(figsize=(9.0, 7.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.93, bottom=0.08, hspace=0.12)
    for (label, (data, result)), color in zip(runs.items(), ("tab:blue", "tab:red"),
                                               strict=True):
        t = data["t"]
        axes[0].plot(t, 1e3 * (data["com"][:, 1] - data["com"][0, 1]), color=color,
                     label=f"{label}: slip {1e3 * result.foot_slip:.1f} mm, roll "
                           f"{result.foot_roll:.2f} deg")
        for sole, style in (("l_sole", "-"), ("r_sole", "--")):
            axes[1].plot(t, data[f"force/{sole}"][:, 2], style, color=color, linewidth=1.0,
                         label=f"{sole}" if color == "tab:blue" else None)
        for sole, style, center in (("l_sole", "-", 0.005), ("r_sole", "--", -0.005)):
            w = data[f"force/{sole}"]  # about the sole origin; sole axes = world axes here
            loaded = w[:, 2] > 1.0
            cop_y = np.where(loaded, w[:, 3] / np.where(loaded, w[:, 2], 1.0), np.nan)
            axes[2].plot(t, 1e3 * (cop_y - center), style, color=color, linewidth=1.0)
    for ax in axes:
        ax.axvspan(0.3, 0.5, color="0.85", zorder=0)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("CoM y [mm]")
    axes[0].legend(loc="lower right", fontsize="small")
    axes[1].set_ylabel("sole normal force [N]\n(measured: l solid, r dashed)")
    axes[1].legend(loc="upper right", fontsize="small")
    for edge in (-36.0, 36.0):
        axes[2].axhline(edge, color="k", linestyle=":", linewidth=1.0)
    axes[2].set_ylabel("lateral CoP in each sole [mm]\n(dotted: the sole edges)")
    axes[2].set_xlabel("time [s] (grey: the push)")
    fig.suptitle(f"iCub in MuJoCo, WOCRA: {force:g} N lateral chest push for 0.2 s")
    fig.savefig(out, dpi=100)


def sway_gif(out: str, solver: str, fps: int = 20) -> int:
    """Render one period of the +-3 cm CoM sway (after the ramp) to a GIF; returns the frames."""
    from PIL import Image

    frames = []
    every = round(1.0 / (fps * 1e-3))
    with ICubSim() as sim:
        ctrl = standing_controller(sim.model, "wocra", solver=solver, dt=sim.dt)

        def grab(s: ICubSim) -> None:
            k = round(s.time / s.dt)
            if k >= 1000 and k % every == 0:
                image = s.render(width=320, height=300, distance=1.9, azimuth=180.0,
                                 elevation=-8.0, lookat=(0.0, 0.0, 0.42))
                frames.append(Image.fromarray(image).quantize(colors=64))

        run_scenario(sim, ctrl, 3.0, sway=0.03, on_step=grab)
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=1000 // fps,
                   loop=0, optimize=True)
    return len(frames)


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
    parser.add_argument("--figures", action="store_true",
                        help="measure every figure of docs/benchmarks.md (slow)")
    parser.add_argument("--min-normal-force", type=float, default=MIN_NORMAL_FORCE,
                        help="per sole corner, for --figures and --push [N]")
    parser.add_argument("--plot-push", metavar="PNG", help="draw a push recovery")
    parser.add_argument("--push-force", type=float, default=50.0,
                        help="lateral push for --plot-push [N]")
    parser.add_argument("--render", metavar="PNG", help="a picture of iCub standing")
    parser.add_argument("--gif", metavar="GIF", help="an animation of the CoM sway")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if not args.duration > 0:
        parser.error(f"--duration: expected simulated seconds > 0, got {args.duration}")

    if args.gif:
        n = sway_gif(args.gif, args.solver)
        print(f"{n} frames saved to {args.gif}")
        return 0
    if args.render:
        with ICubSim() as sim:
            ctrl = standing_controller(sim.model, "wocra", solver=args.solver, dt=sim.dt)
            run_scenario(sim, ctrl, 1.0)
            sim.render(args.render, width=560, height=480)
        print(f"picture saved to {args.render}")
        return 0
    if args.plot_push:
        plot_push(args.plot_push, args.push_force, args.solver)
        print(f"push recovery plot saved to {args.plot_push}")
        return 0
    if args.figures:
        results = {c: figures(c, args.solver, args.tolerance, args.max_force,
                              args.min_normal_force) for c in args.controller}
        json.dump({"solver": args.solver, "min_normal_force_N": args.min_normal_force,
                   "tolerance_N": args.tolerance, "controllers": results}, sys.stdout, indent=1)
        print()
        return 0

    if args.push:
        results = {c: push_limits(c, args.solver, args.tolerance, args.max_force,
                                  args.min_normal_force) for c in args.controller}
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
