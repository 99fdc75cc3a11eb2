"""Back-substitution with a banded Cholesky factor, compiled.

A symmetric positive definite matrix ``A`` whose nonzeros lie within ``b`` diagonals of the main
one (after a bandwidth-reducing permutation, e.g. reverse Cuthill–McKee: the vertical-plane
track of seed 000 has ``b = 12`` for 3,002 DOFs) has a Cholesky factor ``A = L Lᵀ`` with the same
band. ``scipy.linalg.cholesky_banded(..., lower=True)`` computes it in LAPACK's lower band
storage ``ab[i, j] = L[j + i, j]``; :func:`band_solve` solves ``L Lᵀ x = r`` with it in
``O(n b)`` operations per right-hand side, without the call overhead of LAPACK's ``dpbtrs``
through scipy (``cho_solve_banded``, its numpy/scipy reference in ``tests/test_kernels.py``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from fetrack.kernels._numba import JIT

__all__ = ["band_solve", "band_solve_into"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@numba.njit(**JIT)
def band_solve_into(
    ab: FloatArray, perm: IntArray, rhs: FloatArray, out: FloatArray, work: FloatArray
) -> None:  # pragma: no cover - compiled
    """``out = A⁻¹ rhs`` for one right-hand side, ``A[perm][:, perm] = L Lᵀ``.

    Parameters
    ----------
    ab
        ``(b + 1, n)`` the factor in lower band storage, ``ab[i, j] = L[j + i, j]``.
    perm
        ``(n,)`` the permutation: row ``k`` of the factored matrix is row ``perm[k]`` of ``A``.
    rhs, out, work
        ``(n,)`` right-hand side (read only), solution, scratch.
    """
    n = perm.size
    nb = ab.shape[0] - 1
    y = work
    for j in range(n):
        y[j] = rhs[perm[j]]
    # L y = P r (column-oriented: each solved entry updates the ones below it)
    for j in range(n):
        yj = y[j] / ab[0, j]
        y[j] = yj
        top = min(nb, n - 1 - j)
        for i in range(1, top + 1):
            y[j + i] -= ab[i, j] * yj
    # Lᵀ x = y (row-oriented: the dot product of column j below the diagonal)
    for j in range(n - 1, -1, -1):
        s = y[j]
        top = min(nb, n - 1 - j)
        for i in range(1, top + 1):
            s -= ab[i, j] * y[j + i]
        y[j] = s / ab[0, j]
    for j in range(n):
        out[perm[j]] = y[j]


@numba.njit(**JIT)
def band_solve(ab: FloatArray, perm: IntArray, rhs: FloatArray) -> FloatArray:  # pragma: no cover
    """``A⁻¹ rhs`` for ``rhs`` ``(n, k)`` (a new ``(n, k)`` array; see :func:`band_solve_into`)."""
    n, k = rhs.shape
    out = np.empty((n, k))
    col = np.empty(n)
    res = np.empty(n)
    work = np.empty(n)
    for c in range(k):
        for i in range(n):
            col[i] = rhs[i, c]
        band_solve_into(ab, perm, col, res, work)
        for i in range(n):
            out[i, c] = res[i]
    return out
