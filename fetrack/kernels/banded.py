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

__all__ = ["band_solve", "band_solve_into", "band_to_profile", "profile_solve_into"]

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


@numba.njit(**JIT)
def profile_solve_into(
    diag: FloatArray,
    vals: FloatArray,
    ptr: IntArray,
    first: IntArray,
    perm: IntArray,
    rhs: FloatArray,
    out: FloatArray,
    work: FloatArray,
    start: int = 0,
) -> None:  # pragma: no cover - compiled
    """``out = A⁻¹ rhs`` with the Cholesky factor ``L`` in row-profile (envelope) storage.

    Row ``r`` of ``L`` has its nonzeros in columns ``first[r] … r``: the off-diagonal ones are
    ``vals[ptr[r] : ptr[r + 1]]`` (columns ``first[r] … r − 1``), the diagonal ``diag[r]``.
    A factor keeps the envelope of its matrix, and within a band only about half the entries
    lie inside it (the layered stack of seed 003: 119,159 of 249,764), so both triangular
    solves cost about half the band solve's operations.

    Parameters
    ----------
    diag, vals, ptr, first
        The factor of ``A[perm][:, perm]`` (:func:`band_to_profile`).
    perm
        ``(n,)`` row ``k`` of the factored matrix is row ``perm[k]`` of ``A``.
    rhs, out, work
        ``(n,)`` right-hand side (read only), solution, scratch.
    start
        The permuted right-hand side is zero before this row (a unit vector's position):
        the forward solve starts there.
    """
    n = perm.size
    y = work
    for j in range(n):
        y[j] = rhs[perm[j]]
    # L y = P r (row-oriented: the dot product of row i left of the diagonal)
    for i in range(start, n):
        s = y[i]
        f0 = max(first[i], start)
        p = ptr[i] - first[i]
        for k in range(f0, i):
            s -= vals[p + k] * y[k]
        y[i] = s / diag[i]
    # Lᵀ x = y (column-oriented: each solved entry updates the ones it multiplies)
    for i in range(n - 1, -1, -1):
        xi = y[i] / diag[i]
        y[i] = xi
        p = ptr[i] - first[i]
        for k in range(first[i], i):
            y[k] -= vals[p + k] * xi
    for j in range(n):
        out[perm[j]] = y[j]


def band_to_profile(ab: FloatArray) -> tuple[FloatArray, FloatArray, IntArray, IntArray]:
    """The row-profile storage of a Cholesky factor in lower band storage ``ab`` ``(b + 1, n)``
    (``ab[i, j] = L[j + i, j]``): ``diag`` ``(n,)``, ``vals``, ``ptr`` ``(n + 1,)`` and
    ``first`` ``(n,)`` of :func:`profile_solve_into` (zeros left of a row's first nonzero are
    dropped, those inside its envelope kept)."""
    nb1, n = ab.shape
    rows = np.arange(n)
    first = rows.copy()
    for d in range(1, nb1):
        c = rows[d:] - d
        nz = ab[d, c] != 0.0
        first[d:] = np.where(nz, np.minimum(first[d:], c), first[d:])
    lens = rows - first
    ptr = np.zeros(n + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(lens)
    # entry (r, c) of the envelope, c = first[r] … r − 1, row by row
    r_of = np.repeat(rows, lens)
    c_of = np.arange(int(ptr[-1])) - np.repeat(ptr[:-1], lens) + np.repeat(first, lens)
    vals = np.ascontiguousarray(ab[r_of - c_of, c_of])
    return np.ascontiguousarray(ab[0]), vals, ptr, first.astype(np.int64)
