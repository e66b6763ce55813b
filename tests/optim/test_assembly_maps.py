"""Mapped blocks: the one-product ``[T | t]`` path gives the same QP as the plain one."""

from __future__ import annotations

import numpy as np
import pytest

from ocra_optim import BlockMap, QPAssembler
from ocra_utils import ShapeError


def _maps(rng: np.random.Generator, size: int, n: int) -> tuple[BlockMap, BlockMap]:
    TT = np.zeros((n + 1, size))  # [T | t]^T, as the formulations store it
    TT[:] = rng.standard_normal(TT.shape)
    with_tt = BlockMap.mapped(TT[:n].T, TT[n], Tt=TT.T)
    plain = BlockMap.mapped(np.array(TT[:n].T), np.array(TT[n]))
    return with_tt, plain


def _assemble(block: BlockMap, n: int, rng: np.random.Generator) -> QPAssembler:
    size = block.size
    asm = QPAssembler(n)
    asm.begin(3, 4 + size)
    M = rng.standard_normal((size, size))
    asm.add_cost(block, M @ M.T, rng.standard_normal(size))
    A = rng.standard_normal((6, size))
    asm.add_least_squares(block, A, rng.standard_normal(6), rng.random(6))
    asm.add_diagonal_cost(block, 1e-3)
    asm.add_diagonal_cost(block, rng.random(size))
    asm.add_equality(block, rng.standard_normal((3, size)), rng.standard_normal(3))
    asm.add_inequality(block, rng.standard_normal((4, size)), -np.ones(4), np.ones(4))
    asm.add_bounds(block, -2.0 * np.ones(size - 2), 2.0 * np.ones(size - 2),
                   indices=slice(2, size))
    return asm


def test_the_one_product_path_gives_the_same_problem() -> None:
    n, size = 9, 7
    with_tt, plain = _maps(np.random.default_rng(0), size, n)
    a = _assemble(with_tt, n, np.random.default_rng(1)).problem()
    b = _assemble(plain, n, np.random.default_rng(1)).problem()
    for name in ("H", "g", "A", "b", "C", "l", "u"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-12,
                                   err_msg=name)
    x = np.random.default_rng(2).standard_normal(n)
    np.testing.assert_allclose(with_tt.value(x), plain.value(x), atol=1e-12)


def test_tt_must_hold_t_and_T() -> None:
    TT = np.zeros((4, 5))
    with pytest.raises(ShapeError):
        BlockMap.mapped(TT[:3].T, np.zeros(5), Tt=TT.T)  # t is not the last column of Tt


def test_bounds_on_slices_with_indices() -> None:
    asm = QPAssembler(6)
    asm.begin()
    block = BlockMap.slice_of(slice(1, 5))
    asm.add_bounds(block, -np.ones(2), np.ones(2), indices=slice(2, None))
    asm.add_bounds(block, -3.0, 0.5, indices=np.array([0, 3]))
    p = asm.problem()
    np.testing.assert_array_equal(p.lb, [-np.inf, -3.0, -np.inf, -1.0, -1.0, -np.inf])
    np.testing.assert_array_equal(p.ub, [np.inf, 0.5, np.inf, 1.0, 0.5, np.inf])
