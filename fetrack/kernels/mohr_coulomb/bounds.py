"""The elastic stiffness of Mohr–Coulomb hexahedra as the kernel integrates it, and the bound
of its Gauss-point stress increments: what lets an elastic cell skip its stress update.

A cell that stays elastic has ``f_e(u) = f_e(u_ref) + K_e (u_e − u_ref,e)`` with
``K_e = Σ_g w_g B_gᵀ D B_g`` (:func:`gauss_stiffness`, the same 2×2×2 Gauss points and, with
B-bar, the same ``B̄_g`` as the cell loop), so ``f_e − K_e u_e`` is constant. Whether it stays
elastic is decided without its strains: the stress increment of point ``g`` is
``‖D B_g Δu_e‖_F <= L_e ‖Δu_e − t̄‖₂`` for the cell's largest operator norm ``L_e``
(:func:`stress_bound`; ``t̄`` the mean nodal displacement, a translation ``B_g`` does not see),
and each point's stress may move by its elastic margin
(:func:`fetrack.kernels.mohr_coulomb.point.elastic_margin`) before it can yield.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Relative safety on the computed operator norms (their SVD's round-off is ~1e-15).
NORM_SAFETY = 1.0 + 1e-6


def _pairs(geo: NDArray[np.int64], consts: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """First cell of each distinct (geometry, λ, μ) and each cell's pair index."""
    key = np.column_stack([geo.astype(np.float64), consts[:, 0], consts[:, 1]])
    _, rep, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return rep, inv.reshape(-1)


def _b_matrices(G: NDArray[np.float64], w: NDArray[np.float64], bbar: bool) -> NDArray:
    """``(k, 8, 6, 24)`` strain–displacement matrices of ``k`` cells (Voigt, engineering
    shear, node-major DOFs) from their gradients ``G (k, 8, 8, 3)`` and weights ``w (k, 8)``."""
    k = G.shape[0]
    B: NDArray[np.float64] = np.zeros((k, 8, 6, 8, 3))
    gx, gy, gz = G[..., 0], G[..., 1], G[..., 2]
    B[:, :, 0, :, 0] = gx
    B[:, :, 1, :, 1] = gy
    B[:, :, 2, :, 2] = gz
    B[:, :, 3, :, 1], B[:, :, 3, :, 2] = gz, gy
    B[:, :, 4, :, 0], B[:, :, 4, :, 2] = gz, gx
    B[:, :, 5, :, 0], B[:, :, 5, :, 1] = gy, gx
    if bbar:
        div = G.reshape(k, 8, 24)  # the divergence row b_g of each point
        mean = np.einsum("kg,kgj->kj", w, div) / w.sum(axis=1)[:, None]
        shift = (mean[:, None, :] - div) / 3.0
        flat = B.reshape(k, 8, 6, 24)
        flat[:, :, :3, :] += shift[:, :, None, :]
    return B.reshape(k, 8, 6, 24)


def _d_matrices(consts: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(k, 6, 6)`` isotropic elastic matrices of constants rows ``(λ, μ, …)``."""
    lam, mu = consts[:, 0], consts[:, 1]
    D = np.zeros((consts.shape[0], 6, 6))
    D[:, :3, :3] = lam[:, None, None]
    for i in range(3):
        D[:, i, i] += 2.0 * mu
        D[:, 3 + i, 3 + i] = mu
    return D


def gauss_stiffness(
    grads: NDArray[np.float64],
    wdet: NDArray[np.float64],
    geo: NDArray[np.int64],
    consts: NDArray[np.float64],
    bbar: bool,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Elastic stiffness ``Σ_g w_g B_gᵀ D B_g`` of the distinct cells (geometry and ``λ, μ``).

    Parameters
    ----------
    grads
        ``(u, 8, 8, 3)`` shape-function gradients per geometry, 1/m.
    wdet
        ``(m, 8)`` Gauss weights times ``det J``, m³.
    geo
        ``(m,)`` geometry of each cell.
    consts
        ``(m, 6)`` constants (:func:`fetrack.elements.mohr_coulomb.mc_constants`).
    bbar
        Hughes' B-bar (as the cell loop).

    Returns
    -------
    matrices
        ``(k, 24, 24)`` stiffness matrices, N/m (the first cell's weights of each kind).
    index
        ``(m,)`` matrix of each cell.
    """
    rep, inv = _pairs(geo, consts)
    w = wdet[rep]
    B = _b_matrices(grads[geo[rep]], w, bbar)
    D = _d_matrices(consts[rep])
    K = np.einsum("kg,kgip,kij,kgjq->kpq", w, B, D, B, optimize=True)
    return np.ascontiguousarray(0.5 * (K + K.transpose(0, 2, 1))), inv.astype(np.int64)


def stress_bound(
    grads: NDArray[np.float64],
    wdet: NDArray[np.float64],
    geo: NDArray[np.int64],
    consts: NDArray[np.float64],
    bbar: bool,
) -> NDArray[np.float64]:
    """``(m,)`` ``L_e = max_g ‖W D B_g‖₂`` (Pa/m): a bound of the Frobenius norm of each Gauss
    point's stress increment per unit nodal displacement (``W`` weighs the shear rows by √2).

    Parameters as :func:`gauss_stiffness`.
    """
    rep, inv = _pairs(geo, consts)
    B = _b_matrices(grads[geo[rep]], wdet[rep], bbar)
    D = _d_matrices(consts[rep])
    D[:, 3:, :] *= np.sqrt(2.0)
    M = np.einsum("kij,kgjq->kgiq", D, B)
    norms = np.linalg.svd(M, compute_uv=False)[..., 0].max(axis=1)
    return np.ascontiguousarray(NORM_SAFETY * norms[inv])
