"""Time every available QP solver on a whole-body-control sized QP sequence.

Usage::

    python bench/solvers.py                  # table, 1000 solves per solver
    python bench/solvers.py --json           # one JSON object on stdout
    python bench/solvers.py --mode static --solvers quadprog,daqp --generic

The problem is a dense QP of the size of an iCub whole-body controller (60 variables, 18
equalities, 66 inequality rows, a third of them one-sided; seeded), with a Hessian
``J^T W J + 1e-3 I`` of tasks that do not span the whole space, as the controllers build.
``--mode`` says how it moves from one solve to the next, in place as a controller fills it:

* ``varying`` (default): every matrix and vector changes a little each cycle (a control
  loop: model, Jacobians and references move);
* ``vectors``: only ``g``, ``b``, ``l``, ``u`` change (matrices constant);
* ``static``: the same problem every time (the best case for warm starts).

The problem stays feasible (an interior point is kept feasible by construction) and has 7
to 14 active inequality rows at the solution (seed 0). Each solver gets ``--warmup``
untimed solves, then ``--n-solves`` timed ones; the wall time of ``solver.solve(problem)``
(adapter included: screening, data conversion, residual) is measured, and the backend's own
``solve_time`` reported beside it. Ratios are against quadprog measured in the same run;
``max_dx`` is the largest distance to quadprog's solution on the same cycle. This is a
benchmark, not a test.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

import numpy as np

from ocra_optim import QPProblem, available_solvers, get_solver

BASELINE = "quadprog"


class MovingQP:
    """A WBC-sized QP that moves smoothly with the cycle index, filled in place."""

    def __init__(self, seed: int, n: int = 60, n_eq: int = 18, n_in: int = 66,
                 n_task: int = 48) -> None:
        rng = np.random.default_rng(seed)
        self.x0 = rng.uniform(-0.5, 0.5, n)  # stays strictly feasible
        self.J0, self.J1 = rng.standard_normal((2, n_task, n))
        self.W = rng.uniform(0.1, 10.0, n_task)
        self.r0, self.r1 = 1.5 * rng.standard_normal((2, n_task))
        self.A0, self.A1 = rng.standard_normal((2, n_eq, n))
        self.C0, self.C1 = rng.standard_normal((2, n_in, n))
        self.lo_margin = rng.uniform(2.0, 8.0, n_in)
        self.hi_margin = rng.uniform(2.0, 8.0, n_in)
        self.one_sided = rng.random(n_in) < 1.0 / 3.0
        self.problem = QPProblem(
            H=np.zeros((n, n)), g=np.zeros(n), A=self.A0.copy(), b=np.zeros(n_eq),
            C=self.C0.copy(), l=np.zeros(n_in), u=np.zeros(n_in),
        )
        self._J = np.zeros_like(self.J0)
        self._r = np.zeros_like(self.r0)
        self._WJ = np.zeros_like(self.J0)
        self.set_cycle(0, "varying")

    def set_cycle(self, k: int, mode: str) -> None:
        """Fill the problem for cycle ``k`` (in place)."""
        p = self.problem
        if mode == "static":
            k = 0
        s, c = np.sin(2 * np.pi * k / 250.0), np.cos(2 * np.pi * k / 170.0)
        matrices = mode == "varying" or k == 0
        if matrices:
            np.multiply(self.J1, 0.05 * s, out=self._J)
            self._J += self.J0
            np.multiply(self._J, self.W[:, None], out=self._WJ)
            np.matmul(self._J.T, self._WJ, out=p.H)
            p.H[np.diag_indices_from(p.H)] += 1e-3
            np.multiply(self.A1, 0.02 * s, out=p.A)
            p.A += self.A0
            np.multiply(self.C1, 0.02 * c, out=p.C)
            p.C += self.C0
        np.multiply(self.r1, 0.3 * c, out=self._r)
        self._r += self.r0
        np.matmul(self._WJ.T, self._r, out=p.g)
        np.negative(p.g, out=p.g)
        x0 = self.x0 * (1.0 + 0.05 * s)
        np.matmul(p.A, x0, out=p.b)
        cx = p.C @ x0
        np.subtract(cx, self.lo_margin * (1.0 + 0.2 * c), out=p.l)
        np.add(cx, self.hi_margin * (1.0 + 0.2 * s), out=p.u)
        p.l[self.one_sided] = -np.inf


def run_solver(name: str, qp: MovingQP, mode: str, n_solves: int, warmup: int,
               reference: list[np.ndarray] | None) -> tuple[dict, list[np.ndarray]]:
    solver = get_solver(name)
    for k in range(warmup):
        qp.set_cycle(k, mode)
        solver.solve(qp.problem)
    wall = np.empty(n_solves)
    backend = np.empty(n_solves)
    iterations = np.empty(n_solves)
    residual = 0.0
    max_dx = 0.0
    failures = 0
    xs: list[np.ndarray] = []
    clock = time.perf_counter
    for i in range(n_solves):
        qp.set_cycle(warmup + i, mode)
        start = clock()
        sol = solver.solve(qp.problem)
        wall[i] = clock() - start
        backend[i] = sol.solve_time
        iterations[i] = sol.iterations
        if not sol.ok:
            failures += 1
            xs.append(sol.x)
            continue
        residual = max(residual, sol.primal_residual)
        xs.append(sol.x)
        if reference is not None and np.isfinite(reference[i]).all():
            max_dx = max(max_dx, float(np.max(np.abs(sol.x - reference[i]))))
    stats = {
        "median_us": float(np.median(wall) * 1e6),
        "p95_us": float(np.percentile(wall, 95) * 1e6),
        "backend_median_us": float(np.median(backend) * 1e6),
        "iterations_median": float(np.median(iterations)),
        "failures": failures,
        "max_primal_residual": residual,
        "max_dx_vs_quadprog": max_dx if reference is not None else 0.0,
    }
    return stats, xs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--n-solves", type=int, default=1000)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--mode", choices=("varying", "vectors", "static"), default="varying")
    parser.add_argument("--solvers", default="", help="comma-separated names (default: all)")
    parser.add_argument("--generic", action="store_true",
                        help="also time the qpsolvers path of the dedicated backends")
    args = parser.parse_args(argv)

    names = [s for s in args.solvers.split(",") if s] or available_solvers()
    if args.generic:
        names += [f"qpsolvers:{s}" for s in ("quadprog", "daqp") if s in available_solvers()]
    names = [BASELINE] + [s for s in names if s != BASELINE]

    qp = MovingQP(args.seed)
    p = qp.problem
    results: dict[str, dict] = {}
    reference: list[np.ndarray] | None = None
    for name in names:
        stats, xs = run_solver(name, qp, args.mode, args.n_solves, args.warmup, reference)
        if name == BASELINE:
            reference = xs
        results[name] = stats
    base = results[BASELINE]["median_us"]
    base95 = results[BASELINE]["p95_us"]
    for stats in results.values():
        stats["ratio_median_vs_quadprog"] = stats["median_us"] / base
        stats["ratio_p95_vs_quadprog"] = stats["p95_us"] / base95

    meta = {
        "problem": {"n": p.n, "n_eq": p.n_eq, "n_in": p.n_in,
                    "one_sided_rows": int(qp.one_sided.sum()), "seed": args.seed},
        "mode": args.mode,
        "n_solves": args.n_solves,
        "warmup": args.warmup,
        "baseline": BASELINE,
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    if args.json:
        print(json.dumps({**meta, "solvers": results}, indent=None))
        return 0
    print(f"QP n={p.n} n_eq={p.n_eq} n_in={p.n_in} ({meta['problem']['one_sided_rows']} "
          f"one-sided), mode={args.mode}, {args.n_solves} solves each, seed {args.seed}")
    header = (f"{'solver':<20} {'median us':>10} {'p95 us':>10} {'backend us':>11} "
              f"{'x quadprog':>10} {'iters':>6} {'fail':>5} {'max resid':>10} {'max dx':>9}")
    print(header)
    print("-" * len(header))
    for name, s in results.items():
        print(f"{name:<20} {s['median_us']:>10.1f} {s['p95_us']:>10.1f} "
              f"{s['backend_median_us']:>11.1f} {s['ratio_median_vs_quadprog']:>10.2f} "
              f"{s['iterations_median']:>6.0f} {s['failures']:>5d} "
              f"{s['max_primal_residual']:>10.1e} {s['max_dx_vs_quadprog']:>9.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
