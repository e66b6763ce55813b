"""QPs with a known solution, for the solver tests (and the benchmark).

:func:`known_qp` builds a strictly convex QP around a chosen optimum ``x*``: it picks which
rows and bounds are active at ``x*`` (upper or lower side), sets them to hold with equality
there, keeps the others inactive with a margin, picks multipliers of the right sign, and
then chooses ``g`` so that the KKT conditions hold at ``x*``:

    H x* + g + A^T y + C^T z + w = 0,   z_i > 0 (upper active), z_i < 0 (lower active),
                                        z_i = 0 (inactive), w likewise for the bounds.

Since ``H`` is positive definite, ``x*`` is the unique solution: a reference that does not
come from any solver.
"""

from __future__ import annotations

import numpy as np

from ocra_optim import QPProblem


def _sides(rng: np.random.Generator, values: np.ndarray, n_up: int, n_low: int):
    """Lower/upper sides around ``values``: the first ``n_up`` active at their upper side,
    the next ``n_low`` at their lower side, the rest inactive; some sides infinite."""
    m = values.shape[0]
    kind = np.zeros(m, dtype=int)  # +1 upper active, -1 lower active, 0 inactive
    order = rng.permutation(m)
    kind[order[:n_up]] = 1
    kind[order[n_up:n_up + n_low]] = -1
    width = rng.uniform(0.5, 1.5, m)
    margin = rng.uniform(0.1, 1.0, m)
    low = np.where(kind == 1, values - width, np.where(kind == -1, values, values - margin))
    high = np.where(kind == -1, values + width, np.where(kind == 1, values, values + margin))
    # Make some of the sides that are not active infinite.
    drop_low = (kind != -1) & (rng.random(m) < 0.3)
    drop_high = (kind != 1) & (rng.random(m) < 0.3) & ~drop_low
    low[drop_low] = -np.inf
    high[drop_high] = np.inf
    mult = np.where(kind == 1, rng.uniform(0.5, 2.0, m), 0.0)
    mult = np.where(kind == -1, -rng.uniform(0.5, 2.0, m), mult)
    return low, high, mult


def known_qp(
    seed: int,
    n: int = 20,
    n_eq: int = 5,
    n_in: int = 16,
    *,
    bounds: str = "both",
    n_active_in: tuple[int, int] = (4, 3),
    n_active_bounds: tuple[int, int] = (2, 2),
) -> tuple[QPProblem, np.ndarray]:
    """A QP and its exact solution. ``bounds``: "both", "lb", "ub" or "none"."""
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((n, n))
    H = M @ M.T / n + 0.5 * np.eye(n)
    x_star = rng.standard_normal(n)
    A = rng.standard_normal((n_eq, n))
    b = A @ x_star
    y = rng.standard_normal(n_eq)
    C = rng.standard_normal((n_in, n))
    # Active rows and bounds: keep them fewer than n - n_eq, or the active constraints are
    # linearly dependent at x* (a degenerate problem, which quadprog rightly may reject).
    up, low = n_active_in
    up = min(up, n_in)
    low = min(low, n_in - up)
    bu, bl = n_active_bounds
    if bounds in ("none", "lb"):
        bu = 0
    if bounds in ("none", "ub"):
        bl = 0
    counts = [bu, bl, up, low]
    k = 0
    while n_eq + sum(counts) > n - 1 and any(counts):
        if counts[k % 4]:
            counts[k % 4] -= 1
        k += 1
    bu, bl, up, low = counts
    l, u, z = _sides(rng, C @ x_star, up, low)
    lb = ub = None
    w = np.zeros(n)
    if bounds != "none":
        lo, hi, w = _sides(rng, x_star, bu, bl)
        lb = lo if bounds in ("both", "lb") else None
        ub = hi if bounds in ("both", "ub") else None
    g = -(H @ x_star + A.T @ y + C.T @ z + w)
    return QPProblem(H=H, g=g, A=A, b=b, C=C, l=l, u=u, lb=lb, ub=ub), x_star

