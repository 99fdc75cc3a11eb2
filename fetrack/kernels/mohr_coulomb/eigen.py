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


#: Smallest gap between principal stresses, relative to the deviator's radius ``2√(J2/3)``,
#: for the closed-form eigenprojections of :func:`spectral_projections` (their round-off grows
#: as ε/gap²: ~1e-12 here); closer roots take :func:`eigh3`.
PROJECTION_GAP = 1e-2


@numba.njit(**JIT)
def spectral_projections(
    t: NDArray[np.float64], w: NDArray[np.float64], P: NDArray[np.float64]
) -> bool:
    """Principal stresses and eigenprojections of a Voigt stress ``t (6,)`` in closed form.

    Writes ``σ1 ≥ σ2 ≥ σ3`` to ``w (3,)`` (the trigonometric solution of the deviator's cubic)
    and the eigenprojections ``P_i = Π_{j≠i} (T − σ_j 1)/(σ_i − σ_j)`` (Sylvester's formula;
    ``T = Σ σ_i P_i``) as Voigt rows ``(xx, yy, zz, yz, xz, xy)`` to ``P (3, 6)``. Returns
    ``False`` (outputs meaningless) when two roots are closer than :data:`PROJECTION_GAP` of
    the radius, where the closed form loses accuracy: the caller then takes :func:`eigh3`.
    """
    p = (t[0] + t[1] + t[2]) / 3.0
    sx, sy, sz = t[0] - p, t[1] - p, t[2] - p
    j2 = 0.5 * (sx * sx + sy * sy + sz * sz) + t[3] * t[3] + t[4] * t[4] + t[5] * t[5]
    scale = max(abs(t[0]), abs(t[1]), abs(t[2]), abs(t[3]), abs(t[4]), abs(t[5]))
    if not j2 > 1e-12 * scale * scale:
        return False
    j3 = (
        sx * (sy * sz - t[3] * t[3])
        - t[5] * (t[5] * sz - t[3] * t[4])
        + t[4] * (t[5] * t[3] - sy * t[4])
    )
    r = 2.0 * math.sqrt(j2 / 3.0)
    x = 1.5 * math.sqrt(3.0) * j3 / (j2 * math.sqrt(j2))
    x = min(1.0, max(-1.0, x))
    theta = math.acos(x) / 3.0
    w[0] = p + r * math.cos(theta)
    w[1] = p + r * math.cos(theta - 2.0 * math.pi / 3.0)
    w[2] = p + r * math.cos(theta + 2.0 * math.pi / 3.0)
    if w[0] - w[1] < PROJECTION_GAP * r or w[1] - w[2] < PROJECTION_GAP * r:
        return False
    for i in range(3):
        j, k = (1, 2) if i == 0 else ((0, 2) if i == 1 else (0, 1))
        # (T − σ_j)(T − σ_k) with a = T − σ_j 1, b = T − σ_k 1 (symmetric, commuting)
        a0, a1, a2 = t[0] - w[j], t[1] - w[j], t[2] - w[j]
        b0, b1, b2 = t[0] - w[k], t[1] - w[k], t[2] - w[k]
        yz, xz, xy = t[3], t[4], t[5]
        d = 1.0 / ((w[i] - w[j]) * (w[i] - w[k]))
        P[i, 0] = (a0 * b0 + xy * xy + xz * xz) * d
        P[i, 1] = (xy * xy + a1 * b1 + yz * yz) * d
        P[i, 2] = (xz * xz + yz * yz + a2 * b2) * d
        P[i, 3] = (xy * xz + a1 * yz + yz * b2) * d
        P[i, 4] = (a0 * xz + xy * yz + xz * b2) * d
        P[i, 5] = (a0 * xy + xy * b1 + xz * yz) * d
    return True
