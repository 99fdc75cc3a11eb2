"""Internal forces ``f_e = Σ_g Bᵀσ_g w det J`` of Mohr–Coulomb hexahedra, compiled per cell.

The cell loop of :class:`fetrack.kernels.mohr_coulomb.PlasticHexForces`: the strain increment
``B Δu`` at the 2×2×2 Gauss points (optionally Hughes' B-bar), the stress update of
:mod:`fetrack.kernels.mohr_coulomb.point` inline and the forces of the new stresses, over the
race-free colour blocks of :func:`fetrack.kernels.colouring.colour_cells`. The numpy reference
is :func:`fetrack.elements.mohr_coulomb.hex8_internal_forces_numpy`
(``tests/test_mohr_coulomb.py``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from fetrack.kernels._numba import JIT
from fetrack.kernels.mohr_coulomb.point import clearly_elastic, return_trial
from fetrack.kernels.mohr_coulomb.principal import scratch


@numba.njit(**JIT)
def block_forces(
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
            if clearly_elastic(s, ce):
                eqi, wi = 0.0, 0.0
            else:
                eqi, wi, _ = return_trial(s, ce, ep, vec, mat, solve, idx)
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
def hex_forces(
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
            block_forces(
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
hex_forces_serial = numba.njit(**JIT)(hex_forces.py_func)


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
