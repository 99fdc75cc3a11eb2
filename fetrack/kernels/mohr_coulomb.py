"""Mohr–Coulomb stress update and hex8 internal forces ``f_int(u) = Σ_e Σ_g Bᵀσ w det J``.

The stress update per Gauss point (elastic predictor, return in principal stress space onto the
face, an edge, a vertex of the cut-off or the apex) is the algorithm of
:mod:`fetrack.elements.mohr_coulomb`, written here point by point for numba; its numpy
reference there is held equal to it by ``tests/test_mohr_coulomb.py``.

:class:`PlasticHexForces` keeps the stresses of the 8 Gauss points of every cell and the
displacement they belong to. :meth:`PlasticHexForces.forces` evaluates the trial state of a
displacement ``u`` from the committed one (strain increment ``B (u − u_committed)``) without
changing it, :meth:`PlasticHexForces.commit` accepts the last trial, and
:meth:`PlasticHexForces.apply` does both: an explicit integrator calls it once per step, so it
is the ``apply(u)`` of the operator protocol of :mod:`fetrack.integrators.zhai` with the
stiffness replaced by the internal force. Cells are processed in the race-free colour blocks of
:func:`fetrack.kernels.colouring.colour_cells`, so the forces do not depend on the thread count.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from fetrack.kernels._numba import JIT
from fetrack.kernels.colouring import auto_colouring, colour_cells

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

    Returns ``(vec (10, 6), mat (5, 6, 3), solve (3, 4), idx (3,))``.
    """
    return np.empty((10, 6)), np.empty((5, 6, 3)), np.empty((3, 4)), np.empty(3, dtype=np.int64)


@numba.njit(**JIT)
def principal_return(
    sb: NDArray[np.float64], c: NDArray[np.float64], out: NDArray[np.float64]
) -> bool:
    """Return ordered principal trial stresses ``sb (3,)`` with constants ``c (6,)``.

    Writes the returned principal stresses to ``out (3,)`` and returns ``True`` when the point
    yields (``out`` is then meaningful); ``False``: elastic, ``out`` untouched.
    """
    vec, mat, solve, idx = scratch()
    return _principal_return_ws(sb, c, out, vec, mat, solve, idx)


@numba.njit(**JIT)
def _principal_return_ws(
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


@numba.njit(**JIT)
def _clearly_elastic(t: NDArray[np.float64], c: NDArray[np.float64]) -> bool:
    """Trial ``t (6,)`` is inside the surface by a margin, from closed-form eigenvalues.

    The trigonometric eigenvalues of a symmetric 3×3 matrix (no LAPACK call) lose up to
    ~1e-8 of the stress scale near repeated roots, so only a margin of 1e-6 of it decides here;
    closer points go through ``eigh`` and :func:`principal_return`, as the numpy reference.
    """
    k, sc, tc = c[2], c[3], c[5]
    if math.isinf(sc) and math.isinf(tc):
        return True
    p = (t[0] + t[1] + t[2]) / 3.0
    sx, sy, sz = t[0] - p, t[1] - p, t[2] - p
    j2 = 0.5 * (sx * sx + sy * sy + sz * sz) + t[3] * t[3] + t[4] * t[4] + t[5] * t[5]
    scale = max(abs(t[0]), abs(t[1]), abs(t[2]), abs(t[3]), abs(t[4]), abs(t[5]), 1.0)
    if math.isfinite(sc):
        scale = max(scale, sc)
    margin = 1e-6 * scale * (k + 1.0)
    # invariant bounds first (one square root): the Mohr circle's radius is at most √J2 and
    # its centre at most p + √(J2/3)/2 above the mean stress; σ1 <= p + 2√(J2/3)
    sq = math.sqrt(j2)
    sin_phi = (k - 1.0) / (k + 1.0)
    c_cos = 0.5 * sc * (1.0 - sin_phi)  # c cos φ
    shear_ok = sq * (1.0 + sin_phi / (2.0 * math.sqrt(3.0))) + p * sin_phi < c_cos - margin
    tension_ok = not math.isfinite(tc) or p + 2.0 * sq / math.sqrt(3.0) < tc - margin
    if shear_ok and tension_ok:
        return True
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
    if k * s1 - s3 - sc > -margin:
        return False
    return not (math.isfinite(tc) and s1 - tc > -margin)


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
    if _clearly_elastic(s1, c):
        for i in range(6):
            ep[i] = 0.0
        return 0.0, 0.0, False
    return _return_trial(s1, c, ep, vec, mat, solve, idx)


@numba.njit(**JIT)
def _return_trial(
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
    T = mat[3]
    V = mat[4]
    T[0, 0], T[1, 1], T[2, 2] = trial[0], trial[1], trial[2]
    T[1, 2] = T[2, 1] = trial[3]
    T[0, 2] = T[2, 0] = trial[4]
    T[0, 1] = T[1, 0] = trial[5]
    sb = vec[6]
    eigh3(T, sb, V)
    ret = vec[7]
    if not _principal_return_ws(sb, c, ret, vec, mat, solve, idx):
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


@numba.njit(**JIT)
def _block_forces(
    u: NDArray[np.float64],
    u0: NDArray[np.float64],
    cells: NDArray[np.int32],
    grads: NDArray[np.float64],
    geo: NDArray[np.int32],
    wdet: NDArray[np.float64],
    consts: NDArray[np.float64],
    stress0: NDArray[np.float64],
    stress1: NDArray[np.float64],
    deq: NDArray[np.float64],
    dwork: NDArray[np.float64],
    start: int,
    stop: int,
    out: NDArray[np.float64],
    bbar: bool,
) -> None:
    du = np.empty((8, 3))
    de = np.empty((8, 6))
    ep = np.empty(6)
    fe = np.empty((8, 3))
    gbar = np.empty((8, 3))
    vec, mat, solve, idx = scratch()
    for e in range(start, stop):
        for a in range(8):
            base = 3 * cells[e, a]
            for d in range(3):
                du[a, d] = u[base + d] - u0[base + d]
                fe[a, d] = 0.0
        G = grads[geo[e]]
        ce = consts[e]
        lam, mu = ce[0], ce[1]
        cell_work = 0.0
        for g in range(8):
            for q in range(6):
                de[g, q] = 0.0
            for a in range(8):
                gx, gy, gz = G[g, a, 0], G[g, a, 1], G[g, a, 2]
                ux, uy, uz = du[a, 0], du[a, 1], du[a, 2]
                de[g, 0] += ux * gx
                de[g, 1] += uy * gy
                de[g, 2] += uz * gz
                de[g, 3] += uy * gz + uz * gy
                de[g, 4] += ux * gz + uz * gx
                de[g, 5] += ux * gy + uy * gx
        if bbar:
            # B-bar: every point takes the cell's mean volumetric strain (Hughes 1980), and the
            # forces the mean gradients' volumetric part, so the pair stays work-conjugate
            vol = 0.0
            ev = 0.0
            for a in range(8):
                for d in range(3):
                    gbar[a, d] = 0.0
            for g in range(8):
                w = wdet[e, g]
                vol += w
                ev += w * (de[g, 0] + de[g, 1] + de[g, 2])
                for a in range(8):
                    for d in range(3):
                        gbar[a, d] += w * G[g, a, d]
            ev /= vol
            for a in range(8):
                for d in range(3):
                    gbar[a, d] /= vol
            for g in range(8):
                shift = (ev - (de[g, 0] + de[g, 1] + de[g, 2])) / 3.0
                for d in range(3):
                    de[g, d] += shift
        for g in range(8):
            s = stress1[e, g]
            # the elastic predictor and screen inline: the common elastic point makes no call
            s0 = stress0[e, g]
            dg = de[g]
            tr = dg[0] + dg[1] + dg[2]
            for i in range(3):
                s[i] = s0[i] + lam * tr + 2.0 * mu * dg[i]
                s[3 + i] = s0[3 + i] + mu * dg[3 + i]
            if _clearly_elastic(s, ce):
                eqi, wi = 0.0, 0.0
            else:
                eqi, wi, _ = _return_trial(s, ce, ep, vec, mat, solve, idx)
            deq[e, g] = eqi
            w = wdet[e, g]
            cell_work += wi * w
            for a in range(8):
                gx, gy, gz = G[g, a, 0], G[g, a, 1], G[g, a, 2]
                fe[a, 0] += w * (s[0] * gx + s[5] * gy + s[4] * gz)
                fe[a, 1] += w * (s[5] * gx + s[1] * gy + s[3] * gz)
                fe[a, 2] += w * (s[4] * gx + s[3] * gy + s[2] * gz)
            if bbar:
                p = w * (s[0] + s[1] + s[2]) / 3.0
                for a in range(8):
                    for d in range(3):
                        fe[a, d] += p * (gbar[a, d] - G[g, a, d])
        dwork[e] = cell_work
        for a in range(8):
            base = 3 * cells[e, a]
            for d in range(3):
                out[base + d] += fe[a, d]


@numba.njit(parallel=True, **JIT)
def _hex_forces(
    u: NDArray[np.float64],
    u0: NDArray[np.float64],
    cells: NDArray[np.int32],
    grads: NDArray[np.float64],
    geo: NDArray[np.int32],
    wdet: NDArray[np.float64],
    consts: NDArray[np.float64],
    stress0: NDArray[np.float64],
    stress1: NDArray[np.float64],
    deq: NDArray[np.float64],
    dwork: NDArray[np.float64],
    block_ptr: NDArray[np.int64],
    colour_ptr: NDArray[np.int64],
    out: NDArray[np.float64],
    zero_out: bool,
    bbar: bool,
) -> None:
    if zero_out:
        for i in numba.prange(out.shape[0]):
            out[i] = 0.0
    for col in range(colour_ptr.shape[0] - 1):
        for b in numba.prange(colour_ptr[col], colour_ptr[col + 1]):
            _block_forces(
                u,
                u0,
                cells,
                grads,
                geo,
                wdet,
                consts,
                stress0,
                stress1,
                deq,
                dwork,
                block_ptr[b],
                block_ptr[b + 1],
                out,
                bbar,
            )


#: The same loop compiled without threads: one colour block (a small mesh) gains nothing from
#: the thread pool, whose wake-up costs more than the block on a loaded machine.
_hex_forces_serial = numba.njit(**JIT)(_hex_forces.py_func)


def hex8_gauss_geometry(
    coords: ArrayLike, rtol: float = 1e-9
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Shape-function gradients of the distinct cell geometries at the 2×2×2 Gauss points.

    Parameters
    ----------
    coords
        ``(m, 8, 3)`` node coordinates, VTK order, m.
    rtol
        Cells whose edge vectors agree to ``rtol`` times the smallest cell size share a geometry
        (as :func:`fetrack.elements.hex8.unique_element_matrices`).

    Returns
    -------
    grads
        ``(u, 8, 8, 3)``: ``∂N_a/∂x_i`` at Gauss point ``g`` of geometry ``u``, 1/m.
    wdet
        ``(m, 8)`` Gauss weight times ``det J`` of each cell, m³.
    geometry
        ``(m,)`` geometry index of each cell.
    """
    from fetrack.elements.hex8 import GAUSS_POINTS, hex8_gauss_gradients

    X = np.asarray(coords, dtype=np.float64)
    m = X.shape[0]
    if m == 0:
        return np.zeros((0, 8, 8, 3)), np.zeros((0, 8)), np.zeros(0, np.int64)
    edges = (X[:, 1:, :] - X[:, :1, :]).reshape(m, 21)
    size = np.max(np.abs(edges), axis=1)
    step = rtol * float(size.min())
    q = np.rint(edges / step).astype(np.int64)
    _, rep, inv = np.unique(q, axis=0, return_index=True, return_inverse=True)
    grads, _ = hex8_gauss_gradients(X[rep], GAUSS_POINTS)
    _, det = hex8_gauss_gradients(X, GAUSS_POINTS)
    return np.ascontiguousarray(grads), np.ascontiguousarray(det), inv.reshape(-1).astype(np.int64)


class PlasticHexForces:
    """Internal forces of 8-node hexahedra of elastic–perfectly-plastic Mohr–Coulomb material.

    Parameters
    ----------
    cells
        ``(m, 8)`` node indices, VTK order.
    n_nodes
        Number of nodes; vectors are ``3 n_nodes`` long (node-major, as :mod:`fetrack.kernels`).
    coords
        ``(m, 8, 3)`` node coordinates of each cell, m.
    constants
        ``(m, 6)`` material constants per cell
        (:func:`fetrack.elements.mohr_coulomb.mc_constants`).
    initial_stress
        ``(m, 6)`` or ``(m, 8, 6)`` stress at ``u = 0`` (e.g. geostatic), Pa; default zero.
    block_size
        Cells per colour block (``None``: :func:`auto_colouring`).
    bbar
        Hughes' B-bar: each Gauss point's volumetric strain is the cell's mean (selective
        integration of the volumetric part), which removes the volumetric locking of the
        fully integrated hexahedron under nearly isochoric plastic flow. Default ``False``:
        the full integration of the linear kernel, so that an elastic cell gives the linear
        stiffness ``K u`` exactly (the c → ∞ limit of a run).

    Notes
    -----
    Memory ~ 1.1 kB per cell (two stress sets, plastic strain, weights) plus 1.5 kB per
    distinct geometry.
    """

    uses_numba_threads = True

    def __init__(
        self,
        cells: ArrayLike,
        n_nodes: int,
        coords: ArrayLike,
        constants: ArrayLike,
        initial_stress: ArrayLike | None = None,
        *,
        block_size: int | None = None,
        bbar: bool = False,
    ) -> None:
        self.bbar = bool(bbar)
        c = np.asarray(cells, dtype=np.int64)
        if c.ndim != 2 or c.shape[1] != 8:
            raise ValueError(f"cells must have shape (m, 8), got {c.shape}")
        m = c.shape[0]
        if c.size and (c.min() < 0 or c.max() >= n_nodes):
            raise ValueError("cells reference nodes outside 0..n_nodes-1")
        X = np.asarray(coords, dtype=np.float64)
        if X.shape != (m, 8, 3):
            raise ValueError(f"coords must have shape ({m}, 8, 3), got {X.shape}")
        K = np.ascontiguousarray(constants, dtype=np.float64)
        if K.shape != (m, 6):
            raise ValueError(f"constants must have shape ({m}, 6), got {K.shape}")
        s0 = np.zeros((m, 8, 6))
        if initial_stress is not None:
            s = np.asarray(initial_stress, dtype=np.float64)
            if s.shape == (m, 6):
                s0[:] = s[:, None, :]
            elif s.shape == (m, 8, 6):
                s0[:] = s
            else:
                raise ValueError(f"initial_stress must be ({m}, 6) or ({m}, 8, 6), got {s.shape}")
        colouring = (
            auto_colouring(c, n_nodes)
            if block_size is None
            else colour_cells(c, n_nodes, block_size)
        )
        order = colouring.order
        grads, wdet, geo = hex8_gauss_geometry(X)
        self._n_nodes = int(n_nodes)
        self._order = order
        self._colouring = colouring
        self._cells = np.ascontiguousarray(c[order], dtype=np.int32)
        self._grads = grads
        self._geo = np.ascontiguousarray(geo[order], dtype=np.int32)
        self._wdet = np.ascontiguousarray(wdet[order])
        self._consts = np.ascontiguousarray(K[order])
        self._stress = np.ascontiguousarray(s0[order])
        self._trial = self._stress.copy()
        self._eq = np.zeros((m, 8))
        self._deq = np.zeros((m, 8))
        self._work = np.zeros(m)
        self._dwork = np.zeros(m)
        self._u = np.zeros(3 * self._n_nodes)
        self._u_trial: NDArray[np.float64] | None = None
        self._position = np.empty(m, dtype=np.int64)
        self._position[order] = np.arange(m)

    @property
    def shape(self) -> tuple[int, int]:
        """``(3 n_nodes, 3 n_nodes)`` (the operator protocol's size)."""
        n = 3 * self._n_nodes
        return (n, n)

    @property
    def n_cells(self) -> int:
        """Number of cells ``m``."""
        return int(self._cells.shape[0])

    def _original(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.empty_like(a)
        out[self._order] = a
        return out

    @property
    def stress(self) -> NDArray[np.float64]:
        """``(m, 8, 6)`` committed Gauss-point stresses, Pa (the caller's cell order)."""
        return self._original(self._stress)

    def cell_stress(self, cell: int) -> NDArray[np.float64]:
        """``(8, 6)`` committed Gauss-point stresses of one cell (the caller's index), Pa."""
        return self._stress[self._position[cell]].copy()

    @property
    def equivalent_plastic_strain(self) -> NDArray[np.float64]:
        """``(m, 8)`` accumulated equivalent plastic strain ``Σ √(2/3 Δεp:Δεp)``."""
        return self._original(self._eq)

    @property
    def plastic_work(self) -> NDArray[np.float64]:
        """``(m,)`` accumulated plastic work ``Σ_steps Σ_g σ:Δεp w det J`` per cell, J."""
        return self._original(self._work)

    @property
    def last_plastic_work(self) -> NDArray[np.float64]:
        """``(m,)`` plastic work of the last evaluated increment per cell, J."""
        return self._original(self._dwork)

    def forces(
        self, u: ArrayLike, out: NDArray[np.float64] | None = None, *, accumulate: bool = False
    ) -> NDArray[np.float64]:
        """Trial internal forces ``f_int(u)`` from the committed state (not committed).

        Parameters
        ----------
        u
            ``(3 n_nodes,)`` displacements, m.
        out
            Optional contiguous float64 ``(3 n_nodes,)`` output.
        accumulate
            Add to ``out`` instead of overwriting it.

        Returns
        -------
        numpy.ndarray
            ``(3 n_nodes,)`` forces, N.
        """
        n = self.shape[0]
        uu = np.ascontiguousarray(np.asarray(u, dtype=np.float64))
        if uu.shape != (n,):
            raise ValueError(f"u must have shape ({n},), got {uu.shape}")
        if out is None:
            if accumulate:
                raise ValueError("accumulate=True needs an out array")
            out = np.empty(n)
        elif out.shape != (n,) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError("out must be a contiguous float64 array of the operator's size")
        c = self._colouring
        kernel = _hex_forces_serial if c.n_blocks <= 1 else _hex_forces
        kernel(
            uu,
            self._u,
            self._cells,
            self._grads,
            self._geo,
            self._wdet,
            self._consts,
            self._stress,
            self._trial,
            self._deq,
            self._dwork,
            c.block_ptr,
            c.colour_ptr,
            out,
            not accumulate,
            self.bbar,
        )
        self._u_trial = uu.copy()
        return out

    def commit(self) -> None:
        """Accept the state of the last :meth:`forces` call."""
        if self._u_trial is None:
            raise RuntimeError("commit() needs a forces() call first")
        self._stress, self._trial = self._trial, self._stress
        self._eq += self._deq
        self._work += self._dwork
        self._u = self._u_trial
        self._u_trial = None

    def apply(
        self, u: ArrayLike, out: NDArray[np.float64] | None = None, *, accumulate: bool = False
    ) -> NDArray[np.float64]:
        """:meth:`forces` then :meth:`commit` (one call per explicit step)."""
        r = self.forces(u, out, accumulate=accumulate)
        self.commit()
        return r

    def checkpoint_state(self) -> dict[str, Any]:
        """The committed state (stresses, accumulated ``ε̄p`` and work, the displacement they
        belong to), in the kernel's own cell order: a resumed run repeats the arithmetic."""
        return {
            "stress": self._stress.copy(),
            "eq": self._eq.copy(),
            "work": self._work.copy(),
            "u": self._u.copy(),
        }

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Take back what :meth:`checkpoint_state` saved (same cells, same constructor)."""
        stress = np.ascontiguousarray(state["stress"], dtype=np.float64)
        if stress.shape != self._stress.shape:
            raise ValueError(
                f"checkpoint of {stress.shape[0]} Mohr–Coulomb cells, operator has "
                f"{self._stress.shape[0]}"
            )
        self._stress = stress
        self._trial = stress.copy()
        self._eq = np.array(state["eq"], dtype=np.float64)
        self._work = np.array(state["work"], dtype=np.float64)
        self._u = np.array(state["u"], dtype=np.float64)
        self._u_trial = None


class NonlinearSoilOperator:
    """Restoring force of a mesh with linear and Mohr–Coulomb cells, in the operator protocol.

    ``apply(u) = K_lin u + f_int(u)`` (the linear matrix-free product over the elastic cells
    and the internal forces of the plastic cells, committed each call), and
    ``apply_combined(u, v, β) = apply(u) + β (K_lin + K_pl) v`` with ``K_pl`` the elastic
    stiffness of the plastic cells (stiffness-proportional Rayleigh damping on the elastic
    stiffness). The Gershgorin bound and the diagonal are those of ``K_lin + K_pl``: the
    elastic–perfectly-plastic tangent is never stiffer than the elastic one, so the explicit
    step bound of the elastic mesh holds.

    Parameters
    ----------
    linear
        Operator of the elastic cells (``apply``, ``apply_combined``, ``abs_row_sum``,
        ``diagonal``, as :class:`fetrack.kernels.HexStiffnessOperator`), or ``None``.
    plastic
        The :class:`PlasticHexForces` of the Mohr–Coulomb cells.
    plastic_elastic
        The elastic stiffness operator of the same Mohr–Coulomb cells.
    """

    uses_numba_threads = True

    def __init__(self, linear: Any, plastic: PlasticHexForces, plastic_elastic: Any) -> None:
        if linear is not None and tuple(linear.shape) != plastic.shape:
            raise ValueError("linear and plastic operators must have the same shape")
        if tuple(plastic_elastic.shape) != plastic.shape:
            raise ValueError("plastic_elastic must have the plastic operator's shape")
        self.linear = linear
        self.plastic = plastic
        self.plastic_elastic = plastic_elastic

    @property
    def shape(self) -> tuple[int, int]:
        """``(3 n_nodes, 3 n_nodes)``."""
        return self.plastic.shape

    def _out(self, out: NDArray[np.float64] | None, accumulate: bool) -> NDArray[np.float64]:
        if out is None:
            if accumulate:
                raise ValueError("accumulate=True needs an out array")
            return np.zeros(self.shape[0])
        if not accumulate:
            out.fill(0.0)
        return out

    def apply(
        self, u: ArrayLike, out: NDArray[np.float64] | None = None, *, accumulate: bool = False
    ) -> NDArray[np.float64]:
        """``K_lin u + f_int(u)``, N (commits the plastic state)."""
        r = self._out(out, accumulate)
        if self.linear is not None:
            self.linear.apply(u, out=r, accumulate=True)
        return self.plastic.apply(u, r, accumulate=True)

    def apply_combined(
        self,
        u: ArrayLike | None,
        v: ArrayLike,
        beta: float | ArrayLike,
        out: NDArray[np.float64] | None = None,
        *,
        accumulate: bool = False,
    ) -> NDArray[np.float64]:
        """``apply(u) + β (K_lin + K_pl) v``, N; ``u = None`` for the damping part alone.

        ``beta`` is one scalar (s): the two operators hold different cells, so a per-cell
        array has no single cell order here.
        """
        if not isinstance(beta, float | int):
            raise NotImplementedError("a per-cell Rayleigh beta on a nonlinear soil operator")
        r = self._out(out, accumulate)
        if self.linear is not None:
            self.linear.apply_combined(u, v, beta, out=r, accumulate=True)
        self.plastic_elastic.apply_combined(None, v, beta, out=r, accumulate=True)
        if u is not None:
            self.plastic.apply(u, r, accumulate=True)
        return r

    def abs_row_sum(self, cell_weight: float | None = None) -> NDArray[np.float64]:
        """Absolute row sums of ``K_lin + K_pl`` (the stability bound's input), N/m."""
        if cell_weight is not None and not isinstance(cell_weight, float | int):
            raise NotImplementedError("per-cell weights of a nonlinear soil operator")
        r = np.asarray(self.plastic_elastic.abs_row_sum(cell_weight), dtype=np.float64)
        if self.linear is not None:
            r = r + self.linear.abs_row_sum(cell_weight)
        return r

    def checkpoint_state(self) -> dict[str, Any]:
        """The plastic cells' committed state (:meth:`PlasticHexForces.checkpoint_state`)."""
        return self.plastic.checkpoint_state()

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Take back what :meth:`checkpoint_state` saved."""
        self.plastic.restore_checkpoint_state(state)

    def diagonal(self) -> NDArray[np.float64]:
        """Diagonal of ``K_lin + K_pl``, N/m."""
        d = np.asarray(self.plastic_elastic.diagonal(), dtype=np.float64)
        if self.linear is not None:
            d = d + self.linear.diagonal()
        return d
