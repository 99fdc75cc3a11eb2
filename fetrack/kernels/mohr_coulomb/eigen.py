"""Eigenvalues of a symmetric 3×3 stress: the Jacobi solver of the return and the closed form
of the elastic screen.

:func:`eigh3` (cyclic Jacobi rotations) replaces LAPACK's ``eigh`` in the compiled return
(its reference: ``numpy.linalg.eigh``, ``tests/test_mohr_coulomb.py``);
:func:`principal_extremes` is the trigonometric closed form of ``σ1`` and ``σ3``, cheap but
~1e-8 of the stress scale off near repeated roots, so it only ever decides with a margin.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from fetrack.kernels._numba import JIT


@numba.njit(**JIT)
def eigh3(T: NDArray[np.float64], w: NDArray[np.float64], V: NDArray[np.float64]) -> None:
    """Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations.

    ``T`` (its upper-left 3×3, overwritten: diagonalised) holds the matrix; writes the
    eigenvalues in descending order to ``w (3,)`` and the unit eigenvectors to the columns of
    ``V`` (upper-left 3×3): ``T_in = V diag(w) Vᵀ``. Jacobi's rotations are accurate to
    round-off of the matrix norm also at repeated eigenvalues (where the trigonometric closed
    form loses ~√ε), with no LAPACK call and no allocation; 3-5 sweeps converge quadratically.
    """
    for i in range(3):
        for j in range(3):
            V[i, j] = 1.0 if i == j else 0.0
    for _ in range(30):
        off = T[0, 1] * T[0, 1] + T[0, 2] * T[0, 2] + T[1, 2] * T[1, 2]
        dia = T[0, 0] * T[0, 0] + T[1, 1] * T[1, 1] + T[2, 2] * T[2, 2]
        if off <= 1e-36 * dia or off == 0.0:
            break
        for pq in range(3):
            p = 0 if pq < 2 else 1
            q = 1 if pq == 0 else 2
            r = 3 - p - q
            apq = T[p, q]
            if apq == 0.0:
                continue
            theta = (T[q, q] - T[p, p]) / (2.0 * apq)
            if abs(theta) > 1e150:
                t = 0.5 / theta
            else:
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
            cs = 1.0 / math.sqrt(t * t + 1.0)
            sn = t * cs
            T[p, p] -= t * apq
            T[q, q] += t * apq
            T[p, q] = T[q, p] = 0.0
            arp, arq = T[r, p], T[r, q]
            T[r, p] = T[p, r] = cs * arp - sn * arq
            T[r, q] = T[q, r] = sn * arp + cs * arq
            for k in range(3):
                vkp, vkq = V[k, p], V[k, q]
                V[k, p] = cs * vkp - sn * vkq
                V[k, q] = sn * vkp + cs * vkq
    # descending order: permute the eigenvalues and the columns together
    i0, i1, i2 = 0, 1, 2
    if T[i1, i1] > T[i0, i0]:
        i0, i1 = i1, i0
    if T[i2, i2] > T[i1, i1]:
        i1, i2 = i2, i1
    if T[i1, i1] > T[i0, i0]:
        i0, i1 = i1, i0
    w[0], w[1], w[2] = T[i0, i0], T[i1, i1], T[i2, i2]
    for k in range(3):
        a, b, c = V[k, i0], V[k, i1], V[k, i2]
        V[k, 0], V[k, 1], V[k, 2] = a, b, c
