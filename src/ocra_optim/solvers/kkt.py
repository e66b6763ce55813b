"""Compiled kernels (numba) for the KKT conditions of the dense QP.

The problem is that of :class:`~ocra_optim.QPProblem`::

    min 0.5 x^T H x + g^T x   s.t.   A x = b,   l <= C x <= u,   lb <= x <= ub

:func:`check_solution` evaluates, in one pass over the data, everything a caller needs to
accept a candidate ``x`` and to predict the next active set: the smallest slack of the rows
of ``C`` and of the bounds (negative when violated), the largest equality residual, and the
indices and sides of the active rows and bounds.

:func:`solve_on_active_set` solves the QP with a given active set held as equalities
(``G x = e``: the rows of ``A``, the predicted rows of ``C`` at their predicted side, the
predicted bounds) by the range-space method::

    H = L L^T                                 (Cholesky)
    Y = L^-1 G^T,   w = -L^-1 g
    (Y^T Y) lambda = Y^T w - e                (k x k, positive definite: Cholesky again)
    x = L^-T (w - Y lambda)

so that ``H x + g + G^T lambda = 0`` and ``G x = e``; when that answer misses the tolerances
below, up to two steps of iterative refinement with the same factors follow (the
range-space method loses accuracy when ``H`` is ill-conditioned, as a regularisation of
1e-6 makes it; refinement recovers it). The first answer is accepted within a tenth of the
tolerances, a refined one within them; one that meets them only relative to the values
(see below) is accepted after one step, not before: the step usually brings it under the
absolute ones. It then
checks the other KKT conditions of the whole problem: the multiplier of every predicted row
has the sign of an active inequality (``lambda >= 0`` at an upper side, ``<= 0`` at a lower
side, up to ``dual_tol``), and every other row and bound holds (to ``tol``, or ``tol``
relative to the side's value when that is larger than 1: rounding grows with the numbers).
For a convex QP these conditions characterise the minimiser.

The kernels are plain loops compiled by numba on first use (cached on disk); they allocate
nothing per call but the small ``n x (k + 1)`` and ``k x k`` work arrays. ``fastmath`` is limited to
reassociation and contraction, so NaN and infinities propagate as in IEEE arithmetic: a NaN
anywhere in the data makes a check fail.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "DEPENDENT_ROWS",
    "INFINITE_SIDE",
    "NOT_POSITIVE_DEFINITE",
    "OK",
    "TOO_MANY_ROWS",
    "VIOLATED",
    "WRONG_SIGN",
    "check_solution",
    "solve_on_active_set",
    "warm_up",
]

_FAST = {"reassoc", "contract"}

#: Return codes of :func:`solve_on_active_set`.
OK = 0
TOO_MANY_ROWS = 1  # more active rows than unknowns: cannot be independent
INFINITE_SIDE = 2  # a predicted row or bound has an infinite (or NaN) side now
NOT_POSITIVE_DEFINITE = 3  # H is not (numerically) positive definite
DEPENDENT_ROWS = 4  # the active rows are linearly dependent (G H^-1 G^T singular)
WRONG_SIGN = 5  # a multiplier of a predicted row has the sign of an inactive one
VIOLATED = 6  # another row, a bound or an equality does not hold at x

#: Steps of iterative refinement tried when an answer misses the tolerances.
_REFINEMENTS = 2
#: A violation beyond this many ``tol`` after one refinement is a new active constraint,
#: not rounding: no second refinement is tried.
_ROUNDING = 1e3


@njit(cache=True, fastmath=_FAST)
def check_solution(
    C: np.ndarray, l: np.ndarray, u: np.ndarray,
    lb: np.ndarray, ub: np.ndarray, A: np.ndarray, b: np.ndarray, x: np.ndarray,
    active_tol: float, margin: float,
    slack: np.ndarray, act_rows: np.ndarray, act_side: np.ndarray,
    act_bounds: np.ndarray, bound_side: np.ndarray, near_rows: np.ndarray,
) -> tuple[float, float, float, int, int, int]:
    """Slacks, residuals and the active set of ``x``.

    ``lb`` and ``ub`` have size ``n`` or 0 (no such bounds). Writes the slack of every row of
    ``C`` into ``slack``; the rows with slack below ``active_tol`` into ``act_rows`` with
    their side in ``act_side`` (+1 upper, -1 lower, 0 when ``l = u``); the same for the
    bounds into ``act_bounds``/``bound_side``; and the rows with slack below ``margin`` into
    ``near_rows``.

    Returns ``(worst row slack, worst bound slack, largest |A x - b|, number of active rows,
    number of active bounds, number of near rows)``; the slacks are ``inf`` when there is
    nothing to check, and NaN propagates.
    """
    m, n = C.shape
    worst = math.inf
    n_act = 0
    n_near = 0
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += C[i, j] * x[j]
        lo = s - l[i]
        hi = u[i] - s
        upper = hi < lo
        v = hi if upper else lo
        if v != v:  # NaN data
            worst = v
        slack[i] = v
        if v < worst:
            worst = v
        if v < margin:
            near_rows[n_near] = i
            n_near += 1
        if v < active_tol:
            act_rows[n_act] = i
            act_side[n_act] = 0.0 if l[i] == u[i] else (1.0 if upper else -1.0)
            n_act += 1
    worst_b = math.inf
    n_bact = 0
    has_lb = lb.shape[0] > 0
    has_ub = ub.shape[0] > 0
    if has_lb or has_ub:
        for j in range(x.shape[0]):
            lo = x[j] - lb[j] if has_lb else math.inf
            hi = ub[j] - x[j] if has_ub else math.inf
            upper = hi < lo
            v = hi if upper else lo
            if v != v or v < worst_b:
                worst_b = v
            if v < active_tol:
                act_bounds[n_bact] = j
                both = has_lb and has_ub and lb[j] == ub[j]
                bound_side[n_bact] = 0.0 if both else (1.0 if upper else -1.0)
                n_bact += 1
    residual = 0.0
    for i in range(A.shape[0]):
        s = -b[i]
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        r = abs(s)
        if r != r or r > residual:
            residual = r
    return worst, worst_b, residual, n_act, n_bact, n_near


@njit(cache=True, fastmath=_FAST)
def _cholesky(H: np.ndarray, L: np.ndarray) -> int:
    """``H = L L^T`` into the lower triangle of ``L`` (``L`` may be ``H``: in place).

    Returns -1, or the first column ``j`` whose pivot is not positive (``H`` is not
    positive definite; for a Gram matrix, row ``j`` depends on the rows before it).

    Column ``j`` below the diagonal is computed four rows at a time: the four dot products
    share each load of ``L[j, :j]`` and run as independent chains (5.2 us instead of 6.6 us
    at n = 56, the same operations on each entry).

    Compiled loops, not LAPACK: at the sizes of a control cycle (n = 56) ``dpotrf`` took
    7.9 us through ``scipy.linalg.lapack`` and 9.0 us called from compiled code, the loops
    6.4 us before this blocking (same machine, same hour); ``dtrsm`` for the 26 right-hand
    sides of a cascade level 8.1 us against 8.2 us for :func:`_forward_columns` before its
    own blocking (6.0 us after)."""
    n = H.shape[0]
    for j in range(n):
        s = H[j, j]
        for p in range(j):
            s -= L[j, p] * L[j, p]
        if not s > 0.0:  # also NaN
            return j
        d = math.sqrt(s)
        L[j, j] = d
        i = j + 1
        while i + 3 < n:
            t0, t1, t2, t3 = H[i, j], H[i + 1, j], H[i + 2, j], H[i + 3, j]
            for p in range(j):
                ljp = L[j, p]
                t0 -= L[i, p] * ljp
                t1 -= L[i + 1, p] * ljp
                t2 -= L[i + 2, p] * ljp
                t3 -= L[i + 3, p] * ljp
            L[i, j] = t0 / d
            L[i + 1, j] = t1 / d
            L[i + 2, j] = t2 / d
            L[i + 3, j] = t3 / d
            i += 4
        while i < n:
            t = H[i, j]
            for p in range(j):
                t -= L[i, p] * L[j, p]
            L[i, j] = t / d
            i += 1
    return -1


@njit(cache=True, fastmath=_FAST)
def _forward(L: np.ndarray, y: np.ndarray) -> None:
    """``y <- L^-1 y`` (``L`` lower triangular)."""
    n = y.shape[0]
    for i in range(n):
        s = y[i]
        for p in range(i):
            s -= L[i, p] * y[p]
        y[i] = s / L[i, i]


@njit(cache=True, fastmath=_FAST)
def _backward(L: np.ndarray, z: np.ndarray) -> None:
    """``z <- L^-T z`` (``L`` lower triangular), row-oriented on ``L``."""
    n = z.shape[0]
    for i in range(n - 1, -1, -1):
        xi = z[i] / L[i, i]
        z[i] = xi
        for p in range(i):
            z[p] -= L[i, p] * xi


@njit(cache=True, fastmath=_FAST)
def _forward_columns(L: np.ndarray, Y: np.ndarray) -> None:
    """``Y <- L^-1 Y`` for every column of ``Y`` (n x c) at once (``L`` lower triangular).

    Row ``i`` of the result is row ``i`` of ``Y`` minus a combination of the rows above
    it: the innermost loop runs along a row of ``Y`` (all right-hand sides), contiguous and
    without a reduction, which the compiler vectorises; one right-hand side at a time
    (:func:`_forward`) is a dot product per entry, latency-bound."""
    n, c = Y.shape
    for i in range(n):
        # four rows above at a time: row i of Y is loaded and stored once per four
        p = 0
        while p + 3 < i:
            a0, a1, a2, a3 = L[i, p], L[i, p + 1], L[i, p + 2], L[i, p + 3]
            for r in range(c):
                Y[i, r] -= (a0 * Y[p, r] + a1 * Y[p + 1, r]) + (a2 * Y[p + 2, r]
                                                               + a3 * Y[p + 3, r])
            p += 4
        while p < i:
            lip = L[i, p]
            for r in range(c):
                Y[i, r] -= lip * Y[p, r]
            p += 1
        d = 1.0 / L[i, i]
        for r in range(c):
            Y[i, r] *= d


@njit(cache=True, fastmath=_FAST)
def _within_scaled(
    C: np.ndarray, l: np.ndarray, u: np.ndarray, lb: np.ndarray, ub: np.ndarray,
    A: np.ndarray, b: np.ndarray, x: np.ndarray, tol: float,
) -> bool:
    """Whether every row side, bound and equality holds to ``tol`` relative to its value
    (``tol max(1, |value|)``): rounding in ``u - C x`` or ``A x - b`` grows with the size of
    the numbers, so a held equality whose value is large cannot be met to an absolute
    ``tol``. Only called when the absolute test failed; NaN fails."""
    n = x.shape[0]
    for i in range(C.shape[0]):
        s = 0.0
        for j in range(n):
            s += C[i, j] * x[j]
        if l[i] > -math.inf and not s - l[i] >= -tol * max(1.0, abs(l[i])):
            return False
        if u[i] < math.inf and not u[i] - s >= -tol * max(1.0, abs(u[i])):
            return False
        if s != s:
            return False
    has_lb = lb.shape[0] > 0
    has_ub = ub.shape[0] > 0
    for j in range(n):
        if has_lb and lb[j] > -math.inf and not x[j] - lb[j] >= -tol * max(1.0, abs(lb[j])):
            return False
        if has_ub and ub[j] < math.inf and not ub[j] - x[j] >= -tol * max(1.0, abs(ub[j])):
            return False
        if x[j] != x[j]:
            return False
    for i in range(A.shape[0]):
        s = -b[i]
        for j in range(n):
            s += A[i, j] * x[j]
        if not abs(s) <= tol * max(1.0, abs(b[i])):
            return False
    return True


@njit(cache=True, fastmath=_FAST)
def _refine(
    H: np.ndarray, g: np.ndarray, A: np.ndarray, C: np.ndarray, rows: np.ndarray,
    bounds: np.ndarray, e: np.ndarray, L: np.ndarray, Y: np.ndarray, S: np.ndarray,
    x: np.ndarray, lam: np.ndarray,
) -> None:
    """One step of iterative refinement of ``(x, lambda)`` with the factors ``L`` (of
    ``H``), ``Y`` (``L^-1 G^T`` in its first ``k`` columns) and ``S`` (of ``Y^T Y``): the
    correction solves the KKT system for the residuals ``r1 = -(g + H x + G^T lambda)``,
    ``r2 = e - G x``."""
    n = x.shape[0]
    k = lam.shape[0]
    n_eq = A.shape[0]
    k_in = rows.shape[0]
    r1 = np.empty(n)
    for i in range(n):
        s = -g[i]
        for p in range(n):
            s -= H[i, p] * x[p]
        r1[i] = s
    r2 = e.copy()
    for r in range(k):
        lr = lam[r]
        if r < n_eq:
            t = 0.0
            for p in range(n):
                t += A[r, p] * x[p]
                r1[p] -= A[r, p] * lr
        elif r < n_eq + k_in:
            i = rows[r - n_eq]
            t = 0.0
            for p in range(n):
                t += C[i, p] * x[p]
                r1[p] -= C[i, p] * lr
        else:
            j = bounds[r - n_eq - k_in]
            t = x[j]
            r1[j] -= lr
        r2[r] -= t
    _forward(L, r1)
    dlam = np.empty(k)
    for r in range(k):
        dlam[r] = -r2[r]
    for p in range(n):
        rp = r1[p]
        for r in range(k):
            dlam[r] += Y[p, r] * rp
    _forward(S, dlam)
    _backward(S, dlam)
    dx = np.empty(n)
    _primal(L, Y, r1, dlam, dx)
    for i in range(n):
        x[i] += dx[i]
    for r in range(k):
        lam[r] += dlam[r]


@njit(cache=True, fastmath=_FAST)
def _most_violated(
    C: np.ndarray, l: np.ndarray, u: np.ndarray, lb: np.ndarray, ub: np.ndarray,
    x: np.ndarray, slack: np.ndarray, tol: float,
) -> tuple[int, float]:
    """The most violated row (index into ``C``) or bound (``m + j``) and its side."""
    m, n = C.shape
    best = -tol
    culprit = -1
    side = 0.0
    for i in range(m):
        if slack[i] < best:
            best = slack[i]
            culprit = i
    if culprit >= 0:
        s = 0.0
        for j in range(n):
            s += C[culprit, j] * x[j]
        side = 1.0 if u[culprit] - s < s - l[culprit] else -1.0
    for j in range(x.shape[0]):
        if lb.shape[0] > 0 and x[j] - lb[j] < best:
            best = x[j] - lb[j]
            culprit = m + j
            side = -1.0
        if ub.shape[0] > 0 and ub[j] - x[j] < best:
            best = ub[j] - x[j]
            culprit = m + j
            side = 1.0
    return culprit, side


@njit(cache=True, fastmath=_FAST)
def _primal(L: np.ndarray, Y: np.ndarray, w: np.ndarray, lam: np.ndarray,
            x: np.ndarray) -> None:
    """``x = L^-T (w - Y lambda)`` (``Y``: ``L^-1 G^T`` in its first ``k`` columns)."""
    k = lam.shape[0]
    for i in range(x.shape[0]):
        t = w[i]
        for r in range(k):
            t -= Y[i, r] * lam[r]
        x[i] = t
    _backward(L, x)


@njit(cache=True, fastmath=_FAST)
def solve_on_active_set(
    H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray,
    C: np.ndarray, l: np.ndarray, u: np.ndarray,
    lb: np.ndarray, ub: np.ndarray,
    rows: np.ndarray, row_side: np.ndarray, bounds: np.ndarray, bound_side: np.ndarray,
    tol: float, dual_tol: float, active_tol: float, margin: float,
    L: np.ndarray, x: np.ndarray,
    slack: np.ndarray, act_rows: np.ndarray, act_side: np.ndarray,
    act_bounds: np.ndarray, act_bound_side: np.ndarray, near_rows: np.ndarray,
    lam_out: np.ndarray | None = None,
) -> tuple[int, float, float, int, int, int, int, float]:
    """Solve with ``rows`` of ``C`` and ``bounds`` of ``x`` active (see the module notes).

    ``L`` is an ``(n, n)`` work array; the solution goes into ``x`` and the multipliers of
    the equalities, the held rows and the held bounds, in that order, into ``lam_out`` (if given,
    size ``>= n``; stationarity ``H x + g + G^T lam = 0``, the signs of
    :class:`~ocra_optim.QPSolution`); the other outputs are those of
    :func:`check_solution` at ``x`` (the active set for the next prediction).

    Returns ``(code, residual, objective, active rows, active bounds, near rows, culprit,
    side)``: ``code`` is :data:`OK` when ``x`` is the minimiser of the whole problem,
    otherwise why not. For :data:`WRONG_SIGN` ``culprit`` is the position, among the held
    rows then the held bounds, of the most wrongly signed multiplier; for
    :data:`DEPENDENT_ROWS` the position of the first held row or bound that depends
    linearly on the equalities and the ones before it (-1 when an equality does); for
    :data:`VIOLATED`
    the most violated row of ``C`` (``0..m-1``) or bound (``m + j``) and the ``side`` it
    violates (+1 upper, -1 lower); -1 when there is none to name (an equality or
    numerical failure).
    """
    n = H.shape[0]
    n_eq = A.shape[0]
    k_in = rows.shape[0]
    k_b = bounds.shape[0]
    k = n_eq + k_in + k_b
    if k > n:
        return TOO_MANY_ROWS, 0.0, 0.0, 0, 0, 0, -1, 0.0
    # the active constraints G x = e: G^T in the first k columns of Y, -g in the last
    Y = np.zeros((n, k + 1))
    e = np.empty(k)
    for r in range(n_eq):
        for p in range(n):
            Y[p, r] = A[r, p]
        e[r] = b[r]
    for r in range(k_in):
        i = rows[r]
        for p in range(n):
            Y[p, n_eq + r] = C[i, p]
        e[n_eq + r] = l[i] if row_side[r] < 0.0 else u[i]
    for r in range(k_b):
        j = bounds[r]
        Y[j, n_eq + k_in + r] = 1.0
        e[n_eq + k_in + r] = lb[j] if bound_side[r] < 0.0 else ub[j]
    for p in range(n):
        Y[p, k] = -g[p]
    for r in range(n_eq, k):
        if not abs(e[r]) < math.inf:
            return INFINITE_SIDE, 0.0, 0.0, 0, 0, 0, -1, 0.0
    if _cholesky(H, L) >= 0:
        return NOT_POSITIVE_DEFINITE, 0.0, 0.0, 0, 0, 0, -1, 0.0
    # Y <- L^-1 [G^T, -g]: its last column is w = -L^-1 g
    _forward_columns(L, Y)
    w = Y[:, k].copy()
    # S lambda = Y^T w - e with S = Y^T Y: one BLAS product gives both (its last column is
    # Y^T w), then S's Cholesky in place
    YtY = np.dot(Y.T, Y)
    S = YtY[:k, :k]
    lam = np.empty(k)
    for r in range(k):
        lam[r] = YtY[r, k] - e[r]
    dependent = _cholesky(S, S)
    if dependent >= 0:  # name it when it is a held row or bound: dropping it is the next guess
        culprit = dependent - n_eq if dependent >= n_eq else -1
        return DEPENDENT_ROWS, 0.0, 0.0, 0, 0, 0, culprit, 0.0
    _forward(S, lam)
    _backward(S, lam)
    # x = L^-T (w - Y lambda)
    _primal(L, Y, w, lam, x)
    for attempt in range(_REFINEMENTS + 1):
        worst, worst_b, residual, n_act, n_bact, n_near = check_solution(
            C, l, u, lb, ub, A, b, x, active_tol, margin,
            slack, act_rows, act_side, act_bounds, act_bound_side, near_rows,
        )
        # the first answer within a tenth of tol, a refined one within tol: an answer
        # near the tolerance gets a step of refinement (cheap, and it gives a margin)
        within = tol if attempt > 0 else 0.1 * tol
        if worst >= -within and worst_b >= -within and residual <= within:
            break
        # within tol relative to the values: accepted once a step of refinement has tried
        # to meet the absolute tol (it usually does, at the cost of one step)
        if attempt > 0 and _within_scaled(C, l, u, lb, ub, A, b, x, tol):
            break
        # still far off after one refinement: a constraint that is really violated
        genuine = attempt > 0 and (worst < -_ROUNDING * tol or worst_b < -_ROUNDING * tol)
        if attempt == _REFINEMENTS or genuine:
            culprit, side = _most_violated(C, l, u, lb, ub, x, slack, tol)
            return VIOLATED, 0.0, 0.0, 0, 0, 0, culprit, side
        # a step of iterative refinement with the same factors (the range-space method
        # loses accuracy when H or G H^-1 G^T is ill-conditioned)
        _refine(H, g, A, C, rows, bounds, e, L, Y, S, x, lam)
    wrong = -1
    most = -dual_tol
    for r in range(n_eq, k):
        side = row_side[r - n_eq] if r < n_eq + k_in else bound_side[r - n_eq - k_in]
        signed = side * lam[r]
        if signed < most:
            most = signed
            wrong = r - n_eq
    if wrong >= 0:
        return WRONG_SIGN, 0.0, 0.0, 0, 0, 0, wrong, 0.0
    # 0.5 x^T H x + g^T x, with H x = -(g + G^T lambda) and G x = e
    objective = 0.0
    for i in range(n):
        objective += g[i] * x[i]
    for r in range(k):
        objective -= e[r] * lam[r]
    objective *= 0.5
    if not abs(objective) < math.inf:
        return VIOLATED, 0.0, 0.0, 0, 0, 0, -1, 0.0
    residual = max(residual, -worst, -worst_b, 0.0)
    if lam_out is not None:
        for r in range(k):
            lam_out[r] = lam[r]
    return OK, residual, objective, n_act, n_bact, n_near, -1, 0.0


_warm = False


def warm_up() -> None:
    """Compile (first run after installing) or load (later runs) both kernels now, on a
    tiny problem with the argument types a controller passes, so that the first
    prediction of a control loop does not pay for it. Done once per process."""
    global _warm
    if _warm:
        return
    _warm = True
    n, m = 2, 1
    H, g = np.eye(n), np.zeros(n)
    A, b = np.zeros((0, n)), np.zeros(0)
    C, l, u = np.ones((m, n)), np.full(m, -1.0), np.ones(m)
    none = np.zeros(0)
    held_rows, held_side = np.zeros(0, dtype=np.intp), np.zeros(0)
    outputs = (np.zeros(m), np.zeros(m, dtype=np.intp), np.zeros(m),
               np.zeros(n, dtype=np.intp), np.zeros(n), np.zeros(m, dtype=np.intp))
    solve_on_active_set(H, g, A, b, C, l, u, none, none, held_rows, held_side, held_rows,
                        held_side, 1e-9, 1e-9, 1e-8, 1e-3, np.zeros((n, n)), np.zeros(n),
                        *outputs, np.zeros(n))
    check_solution(C, l, u, none, none, A, b, np.zeros(n), 1e-8, 1e-3, *outputs)
