"""The Mohr–Coulomb stress update of one Gauss point, compiled: the elastic predictor, the
elastic screen, the principal return and the plastic strain increment.

The numpy reference is :func:`fetrack.elements.mohr_coulomb.stress_update_numpy`
(``tests/test_mohr_coulomb.py`` holds :func:`stress_update_points` equal to it, also at
repeated principal stresses).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from fetrack.kernels._numba import JIT
from fetrack.kernels.mohr_coulomb.eigen import eigh3, spectral_projections
from fetrack.kernels.mohr_coulomb.principal import principal_return_ws, scratch


@numba.njit(**JIT)
def elastic_margin(t: NDArray[np.float64], c: NDArray[np.float64], tight: bool) -> float:
    """A lower bound of how far stress ``t (6,)`` is inside the yield surface, Pa.

    Any stress ``σ`` with ``‖σ − t‖₂ < δ`` (spectral norm, so also any ``‖σ − t‖_F < δ``) has
    ``f/(k + 1) = R + C sin φ − c cos φ < −10⁻⁶ s`` and ``σ1 < T − 10⁻⁶ s`` (``R``, ``C`` the
    radius and centre of the largest Mohr circle, ``s`` the stress scale): the principal
    stresses move by at most ``‖σ − t‖₂`` (Weyl), so ``f/(k + 1)`` by at most that too. A
    result ``<= 0`` says nothing (the point may or may not yield).

    Invariant bounds come first (one square root: the radius is at most ``√J2``, the centre at
    most ``p + √(J2/3)/2`` and ``σ1`` at most ``p + 2√(J2/3)``); ``tight`` or a bound ``<= 0``
    takes the trigonometric eigenvalues, which lose up to ~1e-8 of the stress scale near
    repeated roots (well inside the ``10⁻⁶ s`` kept back).
    """
    k, sc, tc = c[2], c[3], c[5]
    if math.isinf(sc) and math.isinf(tc):
        return math.inf
    p = (t[0] + t[1] + t[2]) / 3.0
    sx, sy, sz = t[0] - p, t[1] - p, t[2] - p
    j2 = 0.5 * (sx * sx + sy * sy + sz * sz) + t[3] * t[3] + t[4] * t[4] + t[5] * t[5]
    scale = max(abs(t[0]), abs(t[1]), abs(t[2]), abs(t[3]), abs(t[4]), abs(t[5]), 1.0)
    if math.isfinite(sc):
        scale = max(scale, sc)
    keep = 1e-6 * scale
    sq = math.sqrt(j2)
    sin_phi = (k - 1.0) / (k + 1.0)
    c_cos = 0.5 * sc * (1.0 - sin_phi)  # c cos φ
    shear = c_cos - (sq * (1.0 + sin_phi / (2.0 * math.sqrt(3.0))) + p * sin_phi)
    tension = tc - (p + 2.0 * sq / math.sqrt(3.0))
    bound = min(shear, tension) - keep
    if bound > 0.0 and not tight:
        return bound
    if j2 <= 1e-30 * scale * scale:
        s1 = s3 = p
    else:
        j3 = (
            sx * (sy * sz - t[3] * t[3])
            - t[5] * (t[5] * sz - t[3] * t[4])
            + t[4] * (t[5] * t[3] - sy * t[4])
        )
        r = 2.0 * math.sqrt(j2 / 3.0)
        x = 1.5 * math.sqrt(3.0) * j3 / (j2 * math.sqrt(j2))
        x = min(1.0, max(-1.0, x))
        theta = math.acos(x) / 3.0
        s1 = p + r * math.cos(theta)
        s3 = p + r * math.cos(theta + 2.0 * math.pi / 3.0)
    shear = c_cos - 0.5 * ((s1 - s3) + sin_phi * (s1 + s3))
    return max(bound, min(shear, tc - s1) - keep)


@numba.njit(**JIT)
def clearly_elastic(t: NDArray[np.float64], c: NDArray[np.float64]) -> bool:
    """Trial ``t (6,)`` is inside the surface by a margin (:func:`elastic_margin` ``> 0``).

    Closer points go through ``eigh`` and :func:`principal_return`, as the numpy reference.
    """
    return elastic_margin(t, c, False) > 0.0


@numba.njit(**JIT)
def stress_update(
    s0: NDArray[np.float64],
    de: NDArray[np.float64],
    c: NDArray[np.float64],
    s1: NDArray[np.float64],
    ep: NDArray[np.float64],
) -> tuple[float, float, bool]:
    """One point: ``s0 (6,)`` stress, ``de (6,)`` strain increment, constants ``c (6,)``.

    Writes the new stress ``s1 (6,)`` and the plastic strain increment ``ep (6,)`` (Voigt,
    engineering shear); returns ``(Δε̄p, σ:Δεp, yielded)``. (Allocates its scratch; loops over
    many points call :func:`stress_update_ws` with one :func:`scratch` per thread.)
    """
    vec, mat, solve, idx = scratch()
    return stress_update_ws(s0, de, c, s1, ep, vec, mat, solve, idx)


@numba.njit(**JIT)
def stress_update_ws(
    s0: NDArray[np.float64],
    de: NDArray[np.float64],
    c: NDArray[np.float64],
    s1: NDArray[np.float64],
    ep: NDArray[np.float64],
    vec: NDArray[np.float64],
    mat: NDArray[np.float64],
    solve: NDArray[np.float64],
    idx: NDArray[np.int64],
) -> tuple[float, float, bool]:
    """:func:`stress_update` on the work arrays of :func:`scratch` (no allocation)."""
    lam, mu = c[0], c[1]
    tr = de[0] + de[1] + de[2]
    for i in range(3):
        s1[i] = s0[i] + lam * tr + 2.0 * mu * de[i]
        s1[3 + i] = s0[3 + i] + mu * de[3 + i]
    if clearly_elastic(s1, c):
        for i in range(6):
            ep[i] = 0.0
        return 0.0, 0.0, False
    return return_trial(s1, c, ep, vec, mat, solve, idx)


@numba.njit(**JIT)
def return_trial(
    s1: NDArray[np.float64],
    c: NDArray[np.float64],
    ep: NDArray[np.float64],
    vec: NDArray[np.float64],
    mat: NDArray[np.float64],
    solve: NDArray[np.float64],
    idx: NDArray[np.int64],
) -> tuple[float, float, bool]:
    # the part of stress_update_ws after the elastic screen: trial s1 in, returned s1 out
    lam, mu = c[0], c[1]
    trial = vec[5]
    for i in range(6):
        trial[i] = s1[i]
    sb = vec[6]
    ret = vec[7]
    P = vec[10:13]
    if spectral_projections(trial, sb, P):
        # distinct principal stresses: σ = σ_trial + Σ_q (σ_q,returned − σ_q) P_q
        if not principal_return_ws(sb, c, ret, vec, mat, solve, idx):
            for i in range(6):
                ep[i] = 0.0
            return 0.0, 0.0, False
        for i in range(6):
            s1[i] = trial[i] + (ret[0] - sb[0]) * P[0, i] + (ret[1] - sb[1]) * P[1, i]
            s1[i] += (ret[2] - sb[2]) * P[2, i]
    else:
        T = mat[3]
        V = mat[4]
        T[0, 0], T[1, 1], T[2, 2] = trial[0], trial[1], trial[2]
        T[1, 2] = T[2, 1] = trial[3]
        T[0, 2] = T[2, 0] = trial[4]
        T[0, 1] = T[1, 0] = trial[5]
        eigh3(T, sb, V)
        if not principal_return_ws(sb, c, ret, vec, mat, solve, idx):
            for i in range(6):
                s1[i] = trial[i]
                ep[i] = 0.0
            return 0.0, 0.0, False
        # back to x, y, z with the trial's principal directions (column q is σ_q's)
        for i in range(3):
            for j in range(i, 3):
                v = 0.0
                for q in range(3):
                    v += V[i, q] * ret[q] * V[j, q]
                T[i, j] = v
        s1[0], s1[1], s1[2] = T[0, 0], T[1, 1], T[2, 2]
        s1[3], s1[4], s1[5] = T[1, 2], T[0, 2], T[0, 1]
    ds = vec[8]
    for i in range(6):
        ds[i] = trial[i] - s1[i]
    trs = ds[0] + ds[1] + ds[2]
    cv = lam / (2.0 * mu * (3.0 * lam + 2.0 * mu)) * trs
    for i in range(3):
        ep[i] = ds[i] / (2.0 * mu) - cv
        ep[3 + i] = ds[3 + i] / mu
    sq = 0.0
    work = 0.0
    for i in range(3):
        sq += ep[i] * ep[i] + 0.5 * ep[3 + i] * ep[3 + i]
        work += s1[i] * ep[i] + s1[3 + i] * ep[3 + i]
    return math.sqrt(2.0 / 3.0 * sq), work, True


@numba.njit(parallel=True, **JIT)
def stress_update_points(
    s0: NDArray[np.float64],
    de: NDArray[np.float64],
    c: NDArray[np.float64],
    s1: NDArray[np.float64],
    ep: NDArray[np.float64],
    eq: NDArray[np.float64],
    work: NDArray[np.float64],
    plastic: NDArray[np.bool_],
) -> None:
    """:func:`stress_update` of ``n`` points: ``(n, 6)`` arrays, ``(n,)`` outputs."""
    for i in numba.prange(s0.shape[0]):
        e, w, p = stress_update(s0[i], de[i], c[i], s1[i], ep[i])
        eq[i] = e
        work[i] = w
        plastic[i] = p
