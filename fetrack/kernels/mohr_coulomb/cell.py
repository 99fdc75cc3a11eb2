"""Internal forces ``f_e = Σ_g Bᵀσ_g w det J`` of Mohr–Coulomb hexahedra, compiled per cell.

The cell loop of :class:`fetrack.kernels.mohr_coulomb.PlasticHexForces`: the strain increment
``B Δu`` at the 2×2×2 Gauss points (optionally Hughes' B-bar), the stress update of
:mod:`fetrack.kernels.mohr_coulomb.point` inline and the forces of the new stresses, over the
race-free colour blocks of :func:`fetrack.kernels.colouring.colour_cells`. The numpy reference
is :func:`fetrack.elements.mohr_coulomb.hex8_internal_forces_numpy`
(``tests/test_mohr_coulomb.py``).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from fetrack.kernels._numba import JIT
from fetrack.kernels.mohr_coulomb.point import elastic_margin, return_trial
from fetrack.kernels.mohr_coulomb.principal import scratch


@numba.njit(**JIT)
def _mean_gradients(
    G: NDArray[np.float64], w: NDArray[np.float64], gbar: NDArray[np.float64]
) -> None:
    # B-bar's volume-averaged gradients ``(8, 3)`` of a cell with point weights ``w (8,)``
    vol = 0.0
    for a in range(8):
        for d in range(3):
            gbar[a, d] = 0.0
    for g in range(8):
        vol += w[g]
        for a in range(8):
            for d in range(3):
                gbar[a, d] += w[g] * G[g, a, d]
    for a in range(8):
        for d in range(3):
            gbar[a, d] /= vol


@numba.njit(**JIT)
def _strain(
    G: NDArray[np.float64],
    du: NDArray[np.float64],
    w: NDArray[np.float64],
    bbar: bool,
    de: NDArray[np.float64],
) -> None:
    # strains ``de (8, 6)`` (Voigt, engineering shear) of nodal displacements ``du (8, 3)``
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
        for g in range(8):
            vol += w[g]
            ev += w[g] * (de[g, 0] + de[g, 1] + de[g, 2])
        ev /= vol
        for g in range(8):
            shift = (ev - (de[g, 0] + de[g, 1] + de[g, 2])) / 3.0
            for d in range(3):
                de[g, d] += shift


@numba.njit(**JIT)
def _add_bt(
    G: NDArray[np.float64],
    gbar: NDArray[np.float64],
    g: int,
    w: float,
    s: NDArray[np.float64],
    bbar: bool,
    fe: NDArray[np.float64],
) -> None:
    # fe (8, 3) += w B_gᵀ s for the stress s (6,) of point g (B-bar: the mean volumetric part)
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


@numba.njit(**JIT)
def _elastic_stress(
    s0: NDArray[np.float64], dg: NDArray[np.float64], lam: float, mu: float, s: NDArray[np.float64]
) -> None:
    # s (6,) = s0 + D dg (the elastic predictor)
    tr = dg[0] + dg[1] + dg[2]
    for i in range(3):
        s[i] = s0[i] + lam * tr + 2.0 * mu * dg[i]
        s[3 + i] = s0[3 + i] + mu * dg[3 + i]


@numba.njit(**JIT)
def block_forces(
    u: NDArray[np.float64],
    cells: NDArray[np.int32],
    grads: NDArray[np.float64],
    geo: NDArray[np.int32],
    wdet: NDArray[np.float64],
    consts: NDArray[np.float64],
    lip: NDArray[np.float64],
    committed: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    trial: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    allow0: NDArray[np.float64],
    allow1: NDArray[np.float64],
    fresh: NDArray[np.bool_],
    deq: NDArray[np.float64],
    dwork: NDArray[np.float64],
    start: int,
    stop: int,
    out: NDArray[np.float64],
    bbar: bool,
    track: bool,
    residual: bool,
) -> None:
    """Cells ``start:stop`` of :func:`hex_forces` (one colour block, serially)."""
    stress0, uref0, res0 = committed
    stress1, uref1, res1 = trial
    du = np.empty((8, 3))
    de = np.empty((8, 6))
    et = np.empty((8, 6))
    ep = np.empty(6)
    q = np.empty(6)
    zero = np.zeros(6)
    fe = np.empty((8, 3))
    gbar = np.zeros((8, 3))
    vec, mat, solve, idx = scratch()
    for e in range(start, stop):
        mx = my = mz = 0.0
        for a in range(8):
            base = 3 * cells[e, a]
            du[a, 0] = u[base] - uref0[e, a, 0]
            du[a, 1] = u[base + 1] - uref0[e, a, 1]
            du[a, 2] = u[base + 2] - uref0[e, a, 2]
            mx += du[a, 0]
            my += du[a, 1]
            mz += du[a, 2]
        lazy = False
        if residual and allow0[e] > 0.0:
            mx, my, mz = mx / 8.0, my / 8.0, mz / 8.0
            n2 = 0.0
            for a in range(8):
                n2 += (du[a, 0] - mx) ** 2 + (du[a, 1] - my) ** 2 + (du[a, 2] - mz) ** 2
            lazy = n2 < allow0[e] * allow0[e]
        if lazy:
            # lazy: ‖D B_g Δu‖ <= L ‖Δu − mean‖ < every point's elastic margin, so the cell is
            # elastic along the whole path since its last update, f_e − K_e u_e is constant
            fresh[e] = False
            dwork[e] = 0.0
            for g in range(8):
                deq[e, g] = 0.0
            for a in range(8):
                base = 3 * cells[e, a]
                for d in range(3):
                    out[base + d] += res0[e, a, d]
            continue
        fresh[e] = True
        for a in range(8):
            for d in range(3):
                fe[a, d] = 0.0
        G = grads[geo[e]]
        w_e = wdet[e]
        ce = consts[e]
        lam, mu = ce[0], ce[1]
        if bbar:
            _mean_gradients(G, w_e, gbar)
        _strain(G, du, w_e, bbar, de)
        for a in range(8):
            for d in range(3):
                du[a, d] = u[3 * cells[e, a] + d]
                uref1[e, a, d] = du[a, d]
        if track:
            _strain(G, du, w_e, bbar, et)
        cell_work = 0.0
        margin = math.inf
        for g in range(8):
            s = stress1[e, g]
            # the elastic predictor and screen inline: the common elastic point makes no call
            _elastic_stress(stress0[e, g], de[g], lam, mu, s)
            # the tight margin only while it can matter (no point of the cell yielded yet)
            m_g = elastic_margin(s, ce, track and margin > 0.0)
            if m_g > 0.0:
                eqi, wi = 0.0, 0.0
            else:
                eqi, wi, _ = return_trial(s, ce, ep, vec, mat, solve, idx)
            margin = min(margin, m_g)
            deq[e, g] = eqi
            w = w_e[g]
            cell_work += wi * w
            if track:
                # the point's stress less the elastic stress of the total displacement
                _elastic_stress(zero, et[g], lam, mu, q)
                for i in range(6):
                    q[i] = s[i] - q[i]
                _add_bt(G, gbar, g, w, q, bbar, fe)
            else:
                _add_bt(G, gbar, g, w, s, bbar, fe)
        dwork[e] = cell_work
        if track:
            allow1[e] = margin / lip[e] if margin > 0.0 else -1.0
            for a in range(8):
                for d in range(3):
                    res1[e, a, d] = fe[a, d]
            if not residual:
                # the direct forces: add back B_gᵀ D B_g u_e
                for a in range(8):
                    for d in range(3):
                        fe[a, d] = 0.0
                for g in range(8):
                    _add_bt(G, gbar, g, w_e[g], stress1[e, g], bbar, fe)
        for a in range(8):
            base = 3 * cells[e, a]
            for d in range(3):
                out[base + d] += fe[a, d]


@numba.njit(parallel=True, **JIT)
def hex_forces(
    u: NDArray[np.float64],
    cells: NDArray[np.int32],
    grads: NDArray[np.float64],
    geo: NDArray[np.int32],
    wdet: NDArray[np.float64],
    consts: NDArray[np.float64],
    lip: NDArray[np.float64],
    committed: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    trial: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    allow0: NDArray[np.float64],
    allow1: NDArray[np.float64],
    fresh: NDArray[np.bool_],
    deq: NDArray[np.float64],
    dwork: NDArray[np.float64],
    block_ptr: NDArray[np.int64],
    colour_ptr: NDArray[np.int64],
    out: NDArray[np.float64],
    zero_out: bool,
    bbar: bool,
    track: bool,
    residual: bool,
) -> None:
    """Internal forces of the cells from the committed state (the trial into ``trial``).

    ``committed`` and ``trial`` are ``(stress (m, 8, 6), u_ref (m, 8, 3), residual (m, 8, 3))``
    in the kernel's cell order: each cell's Gauss-point stresses at its reference displacement
    ``u_ref`` (the nodal displacements of its last full update) and there ``f_e − K_e u_e``.
    ``track``: compute the trial ``u_ref``, residual and allowance ``allow1`` of every fully
    updated cell; ``residual``: add ``f_e − K_e u_e`` to ``out`` instead of ``f_e`` (the caller
    adds ``K u``), and let a cell whose displacement since ``u_ref`` is below its allowance
    ``allow0`` (m) add its stored residual without an update (``fresh[e] = False``).
    """
    if zero_out:
        for i in numba.prange(out.shape[0]):
            out[i] = 0.0
    for col in range(colour_ptr.shape[0] - 1):
        for b in numba.prange(colour_ptr[col], colour_ptr[col + 1]):
            block_forces(
                u,
                cells,
                grads,
                geo,
                wdet,
                consts,
                lip,
                committed,
                trial,
                allow0,
                allow1,
                fresh,
                deq,
                dwork,
                block_ptr[b],
                block_ptr[b + 1],
                out,
                bbar,
                track,
                residual,
            )


#: The same loop compiled without threads: one colour block (a small mesh) gains nothing from
#: the thread pool, whose wake-up costs more than the block on a loaded machine.
hex_forces_serial = numba.njit(**JIT)(hex_forces.py_func)


@numba.njit(parallel=True, **JIT)
def commit_cells(
    fresh: NDArray[np.bool_],
    committed: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    trial: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
    allow0: NDArray[np.float64],
    allow1: NDArray[np.float64],
    eq: NDArray[np.float64],
    deq: NDArray[np.float64],
    work: NDArray[np.float64],
    dwork: NDArray[np.float64],
) -> None:
    """Take the trial state of the fully updated cells (``fresh``) as committed."""
    stress0, uref0, res0 = committed
    stress1, uref1, res1 = trial
    for e in numba.prange(fresh.shape[0]):
        if not fresh[e]:
            continue
        for g in range(8):
            for i in range(6):
                stress0[e, g, i] = stress1[e, g, i]
            eq[e, g] += deq[e, g]
        for a in range(8):
            for d in range(3):
                uref0[e, a, d] = uref1[e, a, d]
                res0[e, a, d] = res1[e, a, d]
        allow0[e] = allow1[e]
        work[e] += dwork[e]


@numba.njit(parallel=True, **JIT)
def current_stress(
    u: NDArray[np.float64],
    cells: NDArray[np.int32],
    grads: NDArray[np.float64],
    geo: NDArray[np.int32],
    wdet: NDArray[np.float64],
    consts: NDArray[np.float64],
    stress0: NDArray[np.float64],
    uref0: NDArray[np.float64],
    select: NDArray[np.int64],
    bbar: bool,
    out: NDArray[np.float64],
) -> None:
    """``out (k, 8, 6)``: the stresses of cells ``select`` at ``u``, ``σ_ref + D B (u − u_ref)``
    (exact for a cell elastic since its last update, which a lazy cell is)."""
    for j in numba.prange(select.shape[0]):
        e = select[j]
        du = np.empty((8, 3))
        de = np.empty((8, 6))
        for a in range(8):
            for d in range(3):
                du[a, d] = u[3 * cells[e, a] + d] - uref0[e, a, d]
        _strain(grads[geo[e]], du, wdet[e], bbar, de)
        for g in range(8):
            _elastic_stress(stress0[e, g], de[g], consts[e, 0], consts[e, 1], out[j, g])


#: :func:`current_stress` without threads (a probe reads one cell per step).
current_stress_serial = numba.njit(**JIT)(current_stress.py_func)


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
