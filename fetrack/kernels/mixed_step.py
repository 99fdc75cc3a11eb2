"""The track part of one step of the tension-free track under a vehicle, compiled.

The same arithmetic as the numpy step of
:class:`fetrack.integrators.mixed_soil.TrackSoilIntegrator` for a track without a 3D
substructure (every interface row between two track DOFs or a track DOF and the ground): the
Newmark right-hand side, the solution against the factorised base (banded Cholesky,
:mod:`fetrack.kernels.banded`), the wheels' compliance columns, the active-set passes with the
Woodbury update of the rows that differ from the base, the Hertz contact solve and the
Newmark update, in one call instead of some forty numpy calls (their overhead, ~5 µs each, is
the bulk of a step of a 3,000-DOF model). Its reference is that numpy step: ``tests/
test_compiled_step.py`` runs both on the same cases and compares the histories.

What needs the factorisation or changes the caches (a column not yet solved, a base that has
to move) is left to the caller: :func:`track_step` then returns a status and where it stopped
(the pass and its open set), the caller does the work and calls again from that pass. The
passes depend only on the open set they start from, so a resumed step is the same step.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from fetrack.kernels._numba import JIT
from fetrack.kernels.banded import band_solve_into

__all__ = [
    "STATUS_CONTACT_FAILED",
    "STATUS_DONE",
    "STATUS_NEED_DOF_COLUMNS",
    "STATUS_NEED_REBASE",
    "STATUS_NEED_ROW_COLUMNS",
    "STATUS_NOT_SETTLED",
    "hertz_solve",
    "newmark_finish",
    "step_rhs",
    "track_step",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

STATUS_DONE = 0
STATUS_NEED_DOF_COLUMNS = 1  # the DOFs in ``need`` have no column against the base
STATUS_NEED_ROW_COLUMNS = 2  # the interface rows in ``need`` have no column H_j
STATUS_NEED_REBASE = 3  # the open rows differ from the base by more than the capacity
STATUS_CONTACT_FAILED = 4  # the Hertz Newton did not converge
STATUS_NOT_SETTLED = 5  # the open set did not settle in the allowed passes


@numba.njit(**JIT)
def _residual_norm(
    delta0: FloatArray, comp: FloatArray, k: FloatArray, trial: FloatArray
) -> float:  # pragma: no cover - compiled
    w = trial.size
    s = 0.0
    for i in range(w):
        d = delta0[i]
        for j in range(w):
            d -= comp[i, j] * trial[j]
        d = max(d, 0.0)
        g = trial[i] - k[i] * d * np.sqrt(d)
        s += g * g
    return np.sqrt(s)


@numba.njit(**JIT)
def hertz_solve(
    delta0: FloatArray,
    comp: FloatArray,
    k: FloatArray,
    guess: FloatArray,
    force: FloatArray,
    delta: FloatArray,
    tol: float,
    max_iter: int,
) -> int:  # pragma: no cover - compiled
    """``F = k max(δ₀ − A F, 0)^{3/2}`` for every wheel by Newton with backtracking: the
    algorithm of :func:`fetrack.integrators.mixed.solve_contact` (every wheel active).

    Writes ``force`` and ``delta`` ``(w,)``; returns the iterations used, ``-1`` when it did
    not converge in ``max_iter``.
    """
    w = delta0.size
    for i in range(w):
        force[i] = max(guess[i], 0.0)
    scale = 0.0
    for i in range(w):
        d = max(delta0[i], 0.0)
        scale = max(scale, k[i] * d**1.5)
    scale = max(scale, 1.0)
    g = np.empty(w)
    dh = np.empty(w)
    jac = np.empty((w, w))
    trial = np.empty(w)
    for it in range(1, max_iter + 1):
        gmax = 0.0
        norm0 = 0.0
        for i in range(w):
            d = delta0[i]
            for j in range(w):
                d -= comp[i, j] * force[j]
            delta[i] = d
            dp = max(d, 0.0)
            sq = np.sqrt(dp)
            g[i] = force[i] - k[i] * dp * sq
            dh[i] = 1.5 * k[i] * sq
            gmax = max(gmax, abs(g[i]))
            norm0 += g[i] * g[i]
        if gmax <= tol * scale:
            return it - 1
        norm0 = np.sqrt(norm0)
        for i in range(w):
            for j in range(w):
                jac[i, j] = dh[i] * comp[i, j]
            jac[i, i] += 1.0
        step = np.linalg.solve(jac, -g)
        lam = 1.0
        while lam > 1e-6:
            for i in range(w):
                trial[i] = max(force[i] + lam * step[i], 0.0)
            if _residual_norm(delta0, comp, k, trial) < norm0 or lam < 1e-3:
                break
            lam *= 0.5
        for i in range(w):
            force[i] = trial[i]
    return -1


@numba.njit(**JIT)
def _b_dot(x: FloatArray, track_dofs: IntArray, partner: IntArray, out: FloatArray) -> None:
    for i in range(track_dofs.size):  # pragma: no cover - compiled
        v = x[track_dofs[i]]
        if partner[i] >= 0:
            v -= x[partner[i]]
        out[i] = v


@numba.njit(**JIT)
def _scatter(f: FloatArray, track_dofs: IntArray, partner: IntArray, values: FloatArray) -> None:
    # the order of np.add.at in OpenRows.scatter: the track sides, then the partners
    for i in range(track_dofs.size):  # pragma: no cover - compiled
        f[track_dofs[i]] += values[i]
    for i in range(track_dofs.size):
        if partner[i] >= 0:
            f[partner[i]] -= values[i]


@numba.njit(**JIT)
def _csr_add(
    indptr: IntArray, indices: IntArray, data: FloatArray, x: FloatArray, out: FloatArray
) -> None:
    """``out += A x`` (each row's sum in stored order, as scipy's ``csr_matvec``)."""
    n = indptr.size - 1  # pragma: no cover - compiled
    for i in range(n):
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            s += data[p] * x[indices[p]]
        out[i] += s


@numba.njit(**JIT)
def step_rhs(
    f: FloatArray,
    soil_side: FloatArray,
    track_dofs: IntArray,
    partner: IntArray,
    u: FloatArray,
    v: FloatArray,
    a: FloatArray,
    m_csr: tuple[IntArray, IntArray, FloatArray],
    c_csr: tuple[IntArray, IntArray, FloatArray],
    coef: FloatArray,
    hist_vec: FloatArray,
) -> FloatArray:  # pragma: no cover - compiled
    """The effective right-hand side of a step: ``f`` (modified: plus ``B soil_side``, the
    rows' explicit share) ``+ M (c0 u + c2 v + c3 a) + C (c1 u + c4 v + c5 a)`` with
    ``coef = c0 … c5``, as :meth:`fetrack.integrators.newmark.Newmark.effective_rhs`; an empty
    ``C`` (``indptr`` of size 1) is none. Writes ``hist_vec = c1 u + c4 v + c5 a``."""
    n = u.size
    c0, c1, c2, c3, c4, c5 = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5]
    _scatter(f, track_dofs, partner, soil_side)
    x = np.empty(n)
    mx = np.zeros(n)
    for i in range(n):
        x[i] = c0 * u[i] + c2 * v[i] + c3 * a[i]
    _csr_add(m_csr[0], m_csr[1], m_csr[2], x, mx)
    rhs = np.empty(n)
    for i in range(n):
        rhs[i] = f[i] + mx[i]
    for i in range(n):
        hist_vec[i] = c1 * u[i] + c4 * v[i] + c5 * a[i]
    if c_csr[0].size > 1:
        cx = np.zeros(n)
        _csr_add(c_csr[0], c_csr[1], c_csr[2], hist_vec, cx)
        for i in range(n):
            rhs[i] += cx[i]
    return rhs


@numba.njit(**JIT)
def newmark_finish(
    u1: FloatArray, u: FloatArray, v: FloatArray, a: FloatArray, coef: FloatArray
) -> tuple[FloatArray, FloatArray]:  # pragma: no cover - compiled
    """``a1 = c0 (u1 − u) − c2 v − c3 a``, ``v1 = v + c6 a + c7 a1`` (``coef = c0 … c7``), as
    :meth:`fetrack.integrators.newmark.Newmark.finish`."""
    n = u.size
    c0, c2, c3, c6, c7 = coef[0], coef[2], coef[3], coef[6], coef[7]
    a1 = np.empty(n)
    v1 = np.empty(n)
    for i in range(n):
        a1[i] = c0 * (u1[i] - u[i]) - c2 * v[i] - c3 * a[i]
        v1[i] = v[i] + c6 * a[i] + c7 * a1[i]
    return v1, a1


@numba.njit(**JIT)
def track_step(
    # the Newmark system and its base
    rhs: FloatArray,
    hist_vec: FloatArray,
    ab: FloatArray,
    perm: IntArray,
    base: BoolArray,
    capacity: int,
    # the interface rows
    track_dofs: IntArray,
    partner: IntArray,
    k_row: FloatArray,
    c_row: FloatArray,
    c1: float,
    pair: IntArray,
    normal: BoolArray,
    unilateral: BoolArray,
    soil_side: FloatArray,
    rest: FloatArray,
    # the caches: columns of the wheels' DOFs and of the rows against the base
    dof_slot: IntArray,
    dof_columns: FloatArray,
    dof_projections: FloatArray,
    row_slot: IntArray,
    row_columns: FloatArray,
    row_projections: FloatArray,
    dof_stamp: IntArray,
    row_stamp: IntArray,
    stamp: int,
    # the wheels
    dofs: IntArray,
    coef: FloatArray,
    active: BoolArray,
    ext_delta: FloatArray,
    hertz_k: FloatArray,
    guess: FloatArray,
    # where to start and how far
    is_open: BoolArray,
    sweep: int,
    its_total: int,
    max_passes: int,
    # outputs
    u1: FloatArray,
    p_out: FloatArray,
    bu_out: FloatArray,
    force: FloatArray,
    delta: FloatArray,
    counts: IntArray,
    need: IntArray,
) -> int:  # pragma: no cover - compiled
    """The passes of one step from pass ``sweep + 1`` with the open pairs ``is_open`` (updated
    in place), until the open set settles.

    ``rhs`` ``(n,)`` is the effective right-hand side with the explicit rows' share
    (``f + B soil_side + M(…) + C(…)``), ``hist_vec`` ``(n,)`` ``c1 u + c4 v + c5 a`` of the
    previous state; ``ab``, ``perm`` the base's banded factor (:mod:`fetrack.kernels.banded`)
    and ``base`` ``(m,)`` its open rows. ``ext_delta`` ``(w,)`` is ``r(x) − B q`` of the wheels
    (their irregularity less the predicted wheel heights).

    On :data:`STATUS_DONE`, ``u1`` ``(n,)`` is the displacement, ``p_out`` ``(m,)`` every row's
    bilateral force (open rows not yet zeroed), ``bu_out`` ``(m,)`` ``bᵀ u``, ``force`` and
    ``delta`` ``(w,)`` the contact, ``counts = [sweep, its_total]``. Otherwise ``counts`` holds
    where it stopped and ``need[0]`` how many entries of ``need[1:]`` (DOFs or rows) are
    wanted (:data:`STATUS_NEED_DOF_COLUMNS`, :data:`STATUS_NEED_ROW_COLUMNS`).
    """
    n = rhs.size
    m = track_dofs.size
    w = dofs.shape[0]
    nq = dofs.shape[1]
    n_pairs = unilateral.size
    # -- the wheels' DOF columns: all present, or ask for them
    n_need = 0
    for j in range(w):
        if not active[j]:
            continue
        for q in range(nq):
            if coef[j, q] != 0.0:
                d = dofs[j, q]
                s = dof_slot[d]
                if s < 0:
                    dup = False
                    for t in range(n_need):
                        if need[1 + t] == d:
                            dup = True
                    if not dup:
                        need[1 + n_need] = d
                        n_need += 1
                else:
                    dof_stamp[s] = stamp
    if n_need:
        need[0] = n_need
        counts[0] = sweep
        counts[1] = its_total
        return STATUS_NEED_DOF_COLUMNS
    hist = np.empty(m)
    _b_dot(hist_vec, track_dofs, partner, hist)
    g_row = np.empty(m)
    for i in range(m):
        g_row[i] = soil_side[i] + c_row[i] * hist[i]
    # -- against the base: y0 and the wheels' columns (once per call: the base is fixed)
    rhs_b = rhs.copy()
    any_base = False
    for i in range(m):
        if base[i]:
            any_base = True
    if any_base:
        vals = np.empty(m)
        for i in range(m):
            vals[i] = -g_row[i] if base[i] else -0.0
        _scatter(rhs_b, track_dofs, partner, vals)
    y0 = np.empty(n)
    work = np.empty(n)
    band_solve_into(ab, perm, rhs_b, y0, work)
    by0 = np.empty(m)
    _b_dot(y0, track_dofs, partner, by0)
    # the wheels' columns G_w = K_b⁻¹ Nᵀ are never formed: bᵀ G_w from the DOF columns'
    # projections, Nᵀ G_w from their entries at the rows' DOFs, G_w F as one solve at the end
    bgw = np.zeros((w, m))  # row j: bᵀ of wheel j's column at every interface row
    ny0 = np.zeros(w)
    ngw = np.zeros((w, w))
    for j in range(w):
        if not active[j]:
            continue
        s = 0.0
        for q in range(nq):
            c = coef[j, q]
            s += c * y0[dofs[j, q]]
            if c != 0.0:
                proj = dof_projections[dof_slot[dofs[j, q]]]
                row = bgw[j]
                for i in range(m):
                    row[i] += proj[i] * c
        ny0[j] = s
    for jj in range(w):
        if not active[jj]:
            continue
        for q2 in range(nq):
            c2 = coef[jj, q2]
            if c2 == 0.0:
                continue
            col = dof_columns[dof_slot[dofs[jj, q2]]]
            for j in range(w):
                if not active[j]:
                    continue
                s = 0.0
                for q in range(nq):
                    s += coef[j, q] * col[dofs[j, q]]
                ngw[j, jj] += c2 * s
    open_rows = np.empty(m, dtype=np.bool_)
    rows = np.empty(m, dtype=np.int64)
    slots = np.empty(m, dtype=np.int64)
    bu = np.empty(m)
    p_all = np.empty(m)
    z0 = np.empty(0)
    z1 = np.empty((0, w))
    r = 0
    settled = False
    while sweep < max_passes:
        sweep += 1
        r = 0
        for i in range(m):
            open_rows[i] = is_open[pair[i]]
            if open_rows[i] != base[i]:
                rows[r] = i
                r += 1
        if r > capacity:
            counts[0] = sweep - 1
            counts[1] = its_total
            return STATUS_NEED_REBASE
        n_need = 0
        for a in range(r):
            s = row_slot[rows[a]]
            if s < 0:
                need[1 + n_need] = rows[a]
                n_need += 1
            else:
                slots[a] = s
                row_stamp[s] = stamp
        if n_need:
            need[0] = n_need
            counts[0] = sweep - 1
            counts[1] = its_total
            return STATUS_NEED_ROW_COLUMNS
        for i in range(m):
            bu[i] = by0[i]
        if r:
            cap = np.empty((r, r))
            for a in range(r):
                for b in range(r):
                    cap[a, b] = row_projections[slots[b], rows[a]]
            g_hat = np.empty(r)
            s_mat = np.empty((r, r))
            for a in range(r):
                sign = -1.0 if open_rows[rows[a]] else 1.0
                d_row = sign * (k_row[rows[a]] + c1 * c_row[rows[a]])
                g_hat[a] = -sign * g_row[rows[a]]
                for b in range(r):
                    s_mat[a, b] = cap[a, b]
                s_mat[a, a] = 1.0 / d_row + cap[a, a]
            rhs_s = np.empty((r, 1 + w))
            for a in range(r):
                s = 0.0
                for b in range(r):
                    s += cap[a, b] * g_hat[b]
                rhs_s[a, 0] = by0[rows[a]] - s
                for j in range(w):
                    rhs_s[a, 1 + j] = bgw[j, rows[a]]
            sol = np.linalg.solve(s_mat, rhs_s)
            z0 = np.empty(r)
            z1 = np.empty((r, w))
            for a in range(r):
                z0[a] = g_hat[a] + sol[a, 0]
                for j in range(w):
                    z1[a, j] = sol[a, 1 + j]
            for a in range(r):
                proj = row_projections[slots[a]]
                za = z0[a]
                for i in range(m):
                    bu[i] -= proj[i] * za
        if w:
            comp = ngw.copy()
            d0 = ny0.copy()
            if r:
                nh = np.zeros((w, r))
                for j in range(w):
                    if not active[j]:
                        continue
                    for b in range(r):
                        col = row_columns[slots[b]]
                        s = 0.0
                        for q in range(nq):
                            s += coef[j, q] * col[dofs[j, q]]
                        nh[j, b] = s
                for j in range(w):
                    s = 0.0
                    for b in range(r):
                        s += nh[j, b] * z0[b]
                    d0[j] -= s
                    for jj in range(w):
                        s = 0.0
                        for b in range(r):
                            s += nh[j, b] * z1[b, jj]
                        comp[j, jj] -= s
            for j in range(w):
                d0[j] = d0[j] + ext_delta[j]
            its = hertz_solve(d0, comp, hertz_k, guess, force, delta, 1e-10, 60)
            if its < 0:
                counts[0] = sweep
                counts[1] = its_total
                return STATUS_CONTACT_FAILED
            its_total += its
            # bᵀ G F with G = G_w − H_Δ Z1: (bᵀ G_w) F − P_Δ (Z1 F), never forming bᵀ G
            for i in range(m):
                s = 0.0
                for jj in range(w):
                    s += bgw[jj, i] * force[jj]
                bu[i] -= s
            for b in range(r):
                s = 0.0
                for jj in range(w):
                    s += z1[b, jj] * force[jj]
                proj = row_projections[slots[b]]
                for i in range(m):
                    bu[i] += proj[i] * s
        for i in range(m):
            v_row = c1 * bu[i] - hist[i]
            p_all[i] = -k_row[i] * (bu[i] - rest[i]) - c_row[i] * v_row
        changed = False
        normal_force = np.zeros(n_pairs)
        for i in range(m):
            if normal[i]:
                normal_force[pair[i]] = p_all[i]
        for pp in range(n_pairs):
            new = (normal_force[pp] < 0.0) and unilateral[pp]
            if new != is_open[pp]:
                changed = True
            is_open[pp] = new
        if not changed:
            settled = True
            break
    counts[0] = sweep
    counts[1] = its_total
    if not settled:
        return STATUS_NOT_SETTLED
    # -- u = y0 − G_w F − H_Δ (z0 − Z1 F)
    load = np.zeros(n)
    for j in range(w):
        if not active[j]:
            continue
        for q in range(nq):
            if coef[j, q] != 0.0:
                load[dofs[j, q]] += coef[j, q] * force[j]
    band_solve_into(ab, perm, load, u1, work)
    for i in range(n):
        u1[i] = y0[i] - u1[i]
    for a in range(r):
        s = z0[a]
        for j in range(w):
            s -= z1[a, j] * force[j]
        col = row_columns[slots[a]]
        for i in range(n):
            u1[i] -= col[i] * s
    for i in range(m):
        p_out[i] = p_all[i]
        bu_out[i] = bu[i]
    return STATUS_DONE
