"""The return of ordered principal trial stresses onto the Mohr–Coulomb surface, compiled.

The algorithm (candidate active sets of the face, its edges, the cut-off and the apex, each a
small linear system) is that of :func:`fetrack.elements.mohr_coulomb.principal_return_numpy`,
written point by point for numba with the work arrays of :func:`scratch`; the two are held
equal by ``tests/test_mohr_coulomb.py``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from fetrack.kernels._numba import JIT

#: Relative tolerance of the yield and order checks (as fetrack.elements.mohr_coulomb).
RETURN_TOL = 1e-10


@numba.njit(**JIT)
def _plane(
    i: int, k: float, m: float, sc: float, t: float, a: NDArray[np.float64], b: NDArray[np.float64]
) -> float:
    # normal a, flow direction b and right side r of candidate plane i (see the numpy reference)
    for d in range(3):
        a[d] = 0.0
        b[d] = 0.0
    if i == 0:
        a[0], a[2], b[0], b[2] = k, -1.0, m, -1.0
        return sc
    if i == 1:
        a[1], a[2], b[1], b[2] = k, -1.0, m, -1.0
        return sc
    if i == 2:
        a[0], a[1], b[0], b[1] = k, -1.0, m, -1.0
        return sc
    a[i - 3] = 1.0
    b[i - 3] = 1.0
    return t


@numba.njit(**JIT)
def _det3(A: NDArray[np.float64], n: int) -> float:
    if n == 1:
        return A[0, 0]
    if n == 2:
        return A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    return (
        A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
        - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
        + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0])
    )


@numba.njit(**JIT)
def _solve_small(
    A: NDArray[np.float64],
    rhs: NDArray[np.float64],
    n: int,
    x: NDArray[np.float64],
    M: NDArray[np.float64],
) -> None:
    # Gaussian elimination with partial pivoting on copies in the scratch M (3, 4) (n <= 3)
    for i in range(n):
        for j in range(n):
            M[i, j] = A[i, j]
        M[i, n] = rhs[i]
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[p, c]):
                p = r
        if p != c:
            for j in range(n + 1):
                M[c, j], M[p, j] = M[p, j], M[c, j]
        for r in range(c + 1, n):
            f = M[r, c] / M[c, c]
            for j in range(c, n + 1):
                M[r, j] -= f * M[c, j]
    for i in range(n - 1, -1, -1):
        s = M[i, n]
        for j in range(i + 1, n):
            s -= M[i, j] * x[j]
        x[i] = s / M[i, i]


@numba.njit(**JIT)
def scratch() -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]
]:
    """Work arrays of one thread for :func:`stress_update_ws` (allocated once per cell block,
    not per Gauss point: a yielding point's small heap allocations cost more than its return).

    Returns ``(vec (13, 6), mat (5, 6, 3), solve (3, 4), idx (3,))``.
    """
    return np.empty((13, 6)), np.empty((5, 6, 3)), np.empty((3, 4)), np.empty(3, dtype=np.int64)


@numba.njit(**JIT)
def principal_return(
    sb: NDArray[np.float64], c: NDArray[np.float64], out: NDArray[np.float64]
) -> bool:
    """Return ordered principal trial stresses ``sb (3,)`` with constants ``c (6,)``.

    Writes the returned principal stresses to ``out (3,)`` and returns ``True`` when the point
    yields (``out`` is then meaningful); ``False``: elastic, ``out`` untouched.
    """
    vec, mat, solve, idx = scratch()
    return principal_return_ws(sb, c, out, vec, mat, solve, idx)


@numba.njit(**JIT)
def principal_return_ws(
    sb: NDArray[np.float64],
    c: NDArray[np.float64],
    out: NDArray[np.float64],
    vec: NDArray[np.float64],
    mat: NDArray[np.float64],
    solve: NDArray[np.float64],
    idx: NDArray[np.int64],
) -> bool:
    # principal_return on the scratch of scratch(): vec rows 0-4 and mat[0:3] are used here
    lam, mu, k, sc, m, t = c[0], c[1], c[2], c[3], c[4], c[5]
    scale = max(abs(sb[0]), abs(sb[1]), abs(sb[2]), 1.0)
    if math.isfinite(sc):
        scale = max(scale, sc)
    tol = RETURN_TOL * scale
    finite_t = math.isfinite(t)
    apex = sc / (k - 1.0) if k > 1.0 else math.inf
    with_cutoff = finite_t and t < apex
    f0 = k * sb[0] - sb[2] - sc
    if f0 <= tol and (not finite_t or sb[0] - t <= tol):
        return False
    if f0 > tol:
        # the main face alone first, the common return (the generic loop's first candidate,
        # with the same arithmetic): Δλ = f/(a·D b), σ = σB − Δλ D b
        trb = (m + 0.0) + (-1.0)
        d0 = lam * trb + 2.0 * mu * m
        d1 = lam * trb + 2.0 * mu * 0.0
        d2 = lam * trb + 2.0 * mu * (-1.0)
        a00 = k * d0 - d2
        if a00 > 0.0:
            x = f0 / a00
            r0, r1, r2 = sb[0] - x * d0, sb[1] - x * d1, sb[2] - x * d2
            if (
                x >= -tol / mu
                and r0 - r1 >= -tol
                and r1 - r2 >= -tol
                and k * r0 - r2 - sc <= tol
                and (not with_cutoff or r0 - t <= tol)
            ):
                out[0], out[1], out[2] = r0, r1, r2
                return True
    n_planes = 6 if with_cutoff else 3
    a_all = mat[0]
    db_all = mat[1]
    f_all = vec[0]
    b = vec[1]
    for i in range(n_planes):
        r = _plane(i, k, m, sc, t, a_all[i], b)
        f_all[i] = a_all[i, 0] * sb[0] + a_all[i, 1] * sb[1] + a_all[i, 2] * sb[2] - r
        trb = b[0] + b[1] + b[2]
        for d in range(3):
            db_all[i, d] = lam * trb + 2.0 * mu * b[d]
    A = mat[2]
    rhs = vec[2]
    dl = vec[3]
    sig = vec[4]
    # candidate sets in the order of fetrack.elements.mohr_coulomb.candidate_sets:
    # all singles, then pairs, then triples, each in lexicographic order
    for size in range(1, 4):
        idx[0] = 0
        idx[1] = 1
        idx[2] = 2
        while True:
            ok = True
            amax = 0.0
            for p in range(size):
                for q in range(size):
                    v = 0.0
                    for d in range(3):
                        v += a_all[idx[p], d] * db_all[idx[q], d]
                    A[p, q] = v
                    amax = max(amax, abs(v))
                rhs[p] = f_all[idx[p]]
            if abs(_det3(A, size)) <= 1e-12 * amax**size:
                ok = False
            if ok:
                _solve_small(A, rhs, size, dl, solve)
                for p in range(size):
                    if dl[p] < -tol / mu:
                        ok = False
            if ok:
                for d in range(3):
                    s = sb[d]
                    for p in range(size):
                        s -= dl[p] * db_all[idx[p], d]
                    sig[d] = s
                ordered = sig[0] - sig[1] >= -tol and sig[1] - sig[2] >= -tol
                inside = k * sig[0] - sig[2] - sc <= tol
                below_cutoff = not with_cutoff or sig[0] - t <= tol
                ok = ordered and inside and below_cutoff
            if ok:
                for d in range(3):
                    out[d] = sig[d]
                return True
            # next combination of `size` planes out of n_planes (lexicographic)
            j = size - 1
            while j >= 0 and idx[j] == n_planes - size + j:
                j -= 1
            if j < 0:
                break
            idx[j] += 1
            for q in range(j + 1, size):
                idx[q] = idx[q - 1] + 1
    v = t if with_cutoff else apex
    for d in range(3):
        out[d] = v
    return True
