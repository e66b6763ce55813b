"""Dense kernels of the cascades: pivoted QR, orthonormal complements, Cholesky solves.

LAPACK through ``scipy.linalg.lapack`` (imported on first use): the wrappers of
``numpy.linalg`` form full orthogonal factors where only their action is needed, which on
the matrix sizes of a control cycle (tens of rows and columns) costs several times more
than the factorization itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["cholesky_solve", "complement", "equality_subspace", "row_scale"]

_LAPACK: Any = None


def _lapack() -> Any:
    global _LAPACK
    if _LAPACK is None:
        from scipy.linalg import lapack

        _LAPACK = lapack
    return _LAPACK


def row_scale(B: np.ndarray) -> float:
    """The scale of ``B``'s rows for rank decisions: its largest entry in magnitude (1 for
    an empty or all-zero matrix). Within a factor ``sqrt(columns)`` of the largest row norm,
    and one cheap reduction."""
    if B.size == 0:
        return 1.0
    s = float(np.abs(B).max())
    return s if s > 0.0 else 1.0


def _pivoted_qr(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M P = Q R`` (Householder, column pivoting): LAPACK's packed ``qr``, ``tau``, ``perm``."""
    qr, jpvt, tau, _work, info = _lapack().dgeqp3(np.asfortranarray(M))
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeqp3 failed (info={info})")
    return qr, tau, jpvt - 1


def _rank(qr: np.ndarray, tol: float) -> int:
    """Number of leading pivots above ``tol`` (they do not increase with column pivoting)."""
    for i in range(min(qr.shape)):
        if not abs(qr[i, i]) > tol:
            return i
    return min(qr.shape)


def _times_q(Z: np.ndarray, qr: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """``Z Q`` for the orthogonal ``Q`` (p x p) whose reflectors LAPACK packed in ``qr``."""
    k = tau.shape[0]
    if k == 0:
        return np.array(Z, dtype=float, order="F")
    cq, _work, info = _lapack().dormqr(
        "R", "N", qr[:, :k], tau, Z, lwork=max(1, Z.shape[0]) * 64
    )
    if info != 0:
        raise np.linalg.LinAlgError(f"dormqr failed (info={info})")
    return cq


def _times_q_left(C: np.ndarray, qr: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """``Q C`` for the orthogonal ``Q`` whose reflectors LAPACK packed in ``qr``."""
    k = tau.shape[0]
    if k == 0:
        return np.array(C, dtype=float, order="F")
    cq, _work, info = _lapack().dormqr(
        "L", "N", qr[:, :k], tau, C, lwork=max(1, C.shape[1]) * 64
    )
    if info != 0:
        raise np.linalg.LinAlgError(f"dormqr failed (info={info})")
    return cq


def complement(BZ: np.ndarray, Z: np.ndarray, tol: float) -> tuple[np.ndarray, int]:
    """An orthonormal basis of ``{Z y : BZ y = 0}`` and the numerical rank of ``BZ``.

    ``BZ`` (k x d) are rows already expressed in the coordinates ``y`` of ``Z`` (n x d, with
    orthonormal columns). Pivoted QR of ``BZ^T = Q R``: the rank ``r`` is the number of
    ``|R_ii| > tol``; the last ``d - r`` columns of ``Q`` span the kernel of ``BZ`` up to
    directions of size ``tol``, so the result is ``(Z Q)[:, r:]``, still orthonormal.
    """
    d = Z.shape[1]
    if BZ.shape[0] == 0 or d == 0:
        return Z, 0
    qr, tau, _perm = _pivoted_qr(BZ.T)
    r = _rank(qr, tol)
    if r == 0:
        return Z, 0
    return _times_q(Z, qr, tau)[:, r:], r


def equality_subspace(
    E: np.ndarray, e: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray, int, float]:
    """All solutions of ``E x = e``: ``x0 + Z y`` with ``Z`` orthonormal (n x (n - rank)).

    ``x0`` is the minimum-norm solution of the independent rows (found by pivoted QR of
    ``E^T``, rows whose pivot is below ``tol`` count as dependent). Returns
    ``(x0, Z, rank, residual)`` where ``residual = ||E x0 - e||_inf`` says whether the
    dependent rows were consistent with the others.
    """
    m, n = E.shape
    if m == 0:
        return np.zeros(n), np.eye(n), 0, 0.0
    lapack = _lapack()
    qr, tau, perm = _pivoted_qr(E.T)  # E^T P = Q R, Q n x n
    r = _rank(qr, tol)
    Z = _times_q_left(np.eye(n)[:, r:], qr, tau)  # the last n - r columns of Q
    x0 = np.zeros(n)
    if r:
        # E[perm[:r]] = R11^T Q1^T: solve R11^T z = e[perm[:r]] (dtrtrs reads the upper
        # triangle only), x0 = Q [z; 0]
        z, info = lapack.dtrtrs(qr[:r, :r], e[perm[:r]], lower=0, trans=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"dtrtrs failed (info={info})")
        x0[:r] = z
        x0 = _times_q_left(x0[:, None], qr, tau)[:, 0]
    res = E @ x0
    res -= e
    return x0, Z, r, float(np.abs(res).max())


def cholesky_solve(H: np.ndarray, g: np.ndarray) -> np.ndarray | None:
    """``y = -H^{-1} g`` for a symmetric positive definite ``H``; ``None`` if it is not."""
    lapack = _lapack()
    c, info = lapack.dpotrf(H, lower=0, clean=0)
    if info != 0:
        return None
    y, info = lapack.dpotrs(c, g, lower=0)
    if info != 0:
        return None
    np.negative(y, out=y)
    return y
