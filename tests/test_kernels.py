"""The numba kernels of fetrack.kernels against plain numpy/scipy references."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.typing import NDArray

from fetrack import kernels
from fetrack.integrators.zhai import CsrOperator
from fetrack.mesh.solid import HEX_CORNERS, box_mesh

# --- a private pure-numpy hex8 stiffness (2×2×2 Gauss), independent of fetrack.elements ------

_SIGNS = 2.0 * HEX_CORNERS.astype(np.float64) - 1.0  # natural coordinates of the VTK nodes


def _hex8_stiffness(
    coords: NDArray[np.float64],
    young: float | NDArray[np.float64],
    poisson: float | NDArray[np.float64],
) -> NDArray[np.float64]:
    """``(m, 24, 24)`` trilinear hexahedron stiffness, node-major ``(ux, uy, uz)`` DOFs."""
    X = np.asarray(coords, dtype=np.float64)
    m = X.shape[0]
    E = np.broadcast_to(np.asarray(young, dtype=np.float64), (m,))
    nu = np.broadcast_to(np.asarray(poisson, dtype=np.float64), (m,))
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    K = np.zeros((m, 24, 24))
    for gp in _SIGNS / np.sqrt(3.0):
        f = 1.0 + gp[None, :] * _SIGNS  # (8, 3)
        dN = np.empty((8, 3))
        dN[:, 0] = _SIGNS[:, 0] * f[:, 1] * f[:, 2] / 8
        dN[:, 1] = _SIGNS[:, 1] * f[:, 0] * f[:, 2] / 8
        dN[:, 2] = _SIGNS[:, 2] * f[:, 0] * f[:, 1] / 8
        J = np.einsum("ad,eai->edi", dN, X)
        det = np.linalg.det(J)
        G = np.einsum("eid,ad->eai", np.linalg.inv(J), dN)  # dN_a/dx_i
        B = np.zeros((m, 6, 24))
        for a in range(8):
            gx, gy, gz = G[:, a, 0], G[:, a, 1], G[:, a, 2]
            B[:, 0, 3 * a], B[:, 1, 3 * a + 1], B[:, 2, 3 * a + 2] = gx, gy, gz
            B[:, 3, 3 * a + 1], B[:, 3, 3 * a + 2] = gz, gy
            B[:, 4, 3 * a], B[:, 4, 3 * a + 2] = gz, gx
            B[:, 5, 3 * a], B[:, 5, 3 * a + 1] = gy, gx
        D = np.zeros((m, 6, 6))
        D[:, :3, :3] = lam[:, None, None]
        D[:, [0, 1, 2], [0, 1, 2]] += 2 * mu[:, None]
        D[:, [3, 4, 5], [3, 4, 5]] = mu[:, None]
        K += np.einsum("eki,ekl,elj,e->eij", B, D, B, det)
    return K


def _coo_reference(
    cells: NDArray[np.int64], n_nodes: int, blocks: NDArray[np.float64]
) -> sp.csr_matrix:
    dofs = (3 * cells[:, :, None] + np.arange(3)).reshape(-1, 24)
    rows = np.repeat(dofs, 24, axis=1).ravel()
    cols = np.tile(dofs, (1, 24)).ravel()
    n = 3 * n_nodes
    return sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def _layered_box() -> tuple[object, NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
    """A 3-layer box: matrices per (layer geometry, material), index per cell, E ratio."""
    mesh = box_mesh(
        np.linspace(0.0, 3.0, 9), np.linspace(0.0, 1.8, 7), np.array([-1.5, -1.0, -0.6, -0.3, 0.0])
    )
    X = mesh.nodes[mesh.cells]
    dz = np.round(X[:, 4, 2] - X[:, 0, 2], 9)
    _, idx = np.unique(dz, return_inverse=True)
    idx = idx.ravel()
    reps = np.array([np.flatnonzero(idx == k)[0] for k in range(idx.max() + 1)])
    mats = _hex8_stiffness(X[reps], 1.0e8, 0.3)
    scale = np.where(X[:, 0, 2] < -0.9, 4.0, 1.0)  # a stiffer bottom layer, same ν
    return mesh, mats, idx, scale


def _rel(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


# --- tests ----------------------------------------------------------------------------------


@pytest.mark.parametrize("block_size", [1, 7, 64, 10_000])
def test_colouring_is_race_free(block_size: int) -> None:
    mesh = box_mesh(np.arange(7.0), np.arange(5.0), np.arange(4.0))
    col = kernels.colour_cells(mesh.cells, mesh.n_nodes, block_size)
    assert np.array_equal(np.sort(col.order), np.arange(mesh.n_cells))
    colour = col.cell_colour()
    block = col.cell_block()
    for c in range(col.n_colours):
        cells_c = np.flatnonzero(colour == c)
        # a node may appear in several cells of one block, never in two blocks of a colour
        pairs = np.unique(
            np.column_stack([mesh.cells[cells_c].ravel(), np.repeat(block[cells_c], 8)]), axis=0
        )
        assert np.unique(pairs[:, 0]).size == pairs.shape[0]
    if block_size == 1:
        assert col.n_colours == 8  # the classical structured-hexahedron colouring


def test_kernel_equals_csr_structured_box() -> None:
    mesh, mats, idx, scale = _layered_box()
    K_ref = _coo_reference(mesh.cells, mesh.n_nodes, mats[idx] * scale[:, None, None])
    op = kernels.HexStiffnessOperator(mesh.cells, mesh.n_nodes, mats, idx, scale, block_size=16)
    assert op.n_unique == mats.shape[0] <= 4
    assert op.colouring.n_colours >= 2
    rng = np.random.default_rng(1)
    u, v = rng.standard_normal((2, 3 * mesh.n_nodes))
    assert _rel(op.apply(u), K_ref @ u) < 1e-12
    # fused elastic + stiffness-proportional damping force, scalar and per-cell beta
    assert _rel(op.apply_combined(u, v, 2e-3), K_ref @ (u + 2e-3 * v)) < 1e-12
    beta = rng.uniform(0.0, 1e-3, mesh.n_cells)
    K_beta = _coo_reference(mesh.cells, mesh.n_nodes, mats[idx] * (scale * beta)[:, None, None])
    assert _rel(op.apply_combined(u, v, beta), K_ref @ u + K_beta @ v) < 1e-12
    assert _rel(op.apply_combined(None, v, beta), K_beta @ v) < 1e-12
    # same array object again (cached reordering) and an out= buffer
    out = np.empty_like(u)
    assert op.apply_combined(u, v, beta, out=out) is out
    assert _rel(out, K_ref @ u + K_beta @ v) < 1e-12
    # diagonal, absolute row sums, CSR export
    assert np.allclose(op.diagonal(), K_ref.diagonal(), rtol=1e-13, atol=0)
    bound = op.abs_row_sum()
    assert np.all(bound >= np.asarray(abs(K_ref).sum(axis=1)).ravel() * (1 - 1e-13))
    assert abs(op.to_csr() - K_ref).max() < 1e-12 * abs(K_ref).max()


def test_kernel_result_independent_of_threads() -> None:
    mesh, mats, idx, scale = _layered_box()
    op = kernels.HexStiffnessOperator(mesh.cells, mesh.n_nodes, mats, idx, scale, block_size=8)
    u = np.random.default_rng(2).standard_normal(3 * mesh.n_nodes)
    before = kernels.get_num_threads()
    try:
        results = []
        for n in sorted({1, kernels.max_threads()}):
            kernels.set_num_threads(n)
            results.append(op.apply(u))
    finally:
        kernels.set_num_threads(before)
    assert all(np.array_equal(r, results[0]) for r in results)


def test_rigid_body_motion_gives_no_force() -> None:
    mesh, mats, idx, scale = _layered_box()
    op = kernels.HexStiffnessOperator(mesh.cells, mesh.n_nodes, mats, idx, scale)
    x = mesh.nodes
    rot = np.column_stack([-x[:, 1], x[:, 0], np.zeros(mesh.n_nodes)]).ravel()  # about z
    trans = np.tile([0.3, -0.2, 0.1], mesh.n_nodes)
    f_scale = np.abs(op.apply(np.random.default_rng(0).standard_normal(op.shape[0]))).max()
    for u in (rot, trans):
        assert np.abs(op.apply(u)).max() < 1e-9 * f_scale


def test_distorted_mesh_per_cell_matrices_and_csr_fallback() -> None:
    mesh = box_mesh(np.linspace(0, 2.0, 6), np.linspace(0, 1.2, 4), np.linspace(-1.0, 0, 4))
    rng = np.random.default_rng(3)
    nodes = mesh.nodes + rng.uniform(-0.06, 0.06, mesh.nodes.shape)  # every cell differs
    X = nodes[mesh.cells]
    E = rng.uniform(5e7, 2e8, mesh.n_cells)
    mats = _hex8_stiffness(X, E, 0.3)
    K_ref = _coo_reference(mesh.cells, mesh.n_nodes, mats)
    u = rng.standard_normal(3 * mesh.n_nodes)
    # the kernel still works with one matrix per cell
    op = kernels.HexStiffnessOperator(mesh.cells, mesh.n_nodes, mats, block_size=5)
    assert op.n_unique == mesh.n_cells
    assert _rel(op.apply(u), K_ref @ u) < 1e-12
    # ... and make_stiffness_operator falls back to CSR when matrices are (nearly) all distinct
    auto = kernels.make_stiffness_operator(mesh.cells, mesh.n_nodes, mats, max_unique=16)
    assert isinstance(auto, CsrOperator)
    assert _rel(auto.apply(u), K_ref @ u) < 1e-12
    forced = kernels.make_stiffness_operator(mesh.cells, mesh.n_nodes, mats, prefer="kernel")
    assert isinstance(forced, kernels.HexStiffnessOperator)
    small = kernels.make_stiffness_operator(
        mesh.cells, mesh.n_nodes, mats[:1], np.zeros(mesh.n_cells, dtype=np.int64)
    )
    assert isinstance(small, kernels.HexStiffnessOperator)


def test_unstructured_cell_order() -> None:
    """Cells in random order (an unstructured mesh's numbering): still race-free and exact."""
    mesh, mats, idx, scale = _layered_box()
    perm = np.random.default_rng(4).permutation(mesh.n_cells)
    cells, idx_p, scale_p = mesh.cells[perm], idx[perm], scale[perm]
    K_ref = _coo_reference(cells, mesh.n_nodes, mats[idx_p] * scale_p[:, None, None])
    for bs in (1, 3, 32):
        op = kernels.HexStiffnessOperator(cells, mesh.n_nodes, mats, idx_p, scale_p, block_size=bs)
        u = np.random.default_rng(bs).standard_normal(3 * mesh.n_nodes)
        assert _rel(op.apply(u), K_ref @ u) < 1e-12


def test_assemble_hex_csr_equals_coo() -> None:
    mesh, mats, idx, scale = _layered_box()
    K_ref = _coo_reference(mesh.cells, mesh.n_nodes, mats[idx] * scale[:, None, None])
    K = kernels.assemble_hex_csr(mesh.cells, mesh.n_nodes, mats, idx, scale)
    assert K.has_sorted_indices and K.nnz == K_ref.nnz
    assert abs(K - K_ref).max() < 1e-12 * abs(K_ref).max()
    # symmetric, and the pattern holds every node pair sharing a cell
    assert abs(K - K.T).max() < 1e-9 * abs(K).max()


def test_isolated_nodes_have_empty_rows() -> None:
    mesh, mats, idx, _ = _layered_box()
    K = kernels.assemble_hex_csr(mesh.cells, mesh.n_nodes + 2, mats, idx)
    assert K.shape == (3 * mesh.n_nodes + 6,) * 2
    assert np.all(np.diff(K.indptr)[-6:] == 0)
    op = kernels.HexStiffnessOperator(mesh.cells, mesh.n_nodes + 2, mats, idx)
    u = np.random.default_rng(5).standard_normal(op.shape[0])
    assert _rel(op.apply(u), K @ u) < 1e-12


def test_input_validation() -> None:
    mesh, mats, idx, _ = _layered_box()
    with pytest.raises(ValueError, match="cell_matrix"):
        kernels.HexStiffnessOperator(mesh.cells, mesh.n_nodes, mats, idx[:-1])
    with pytest.raises(ValueError, match="one matrix per cell"):
        kernels.HexStiffnessOperator(mesh.cells, mesh.n_nodes, mats)
    with pytest.raises(ValueError, match="outside"):
        kernels.HexStiffnessOperator(mesh.cells, 3, mats, idx)
    op = kernels.HexStiffnessOperator(mesh.cells, mesh.n_nodes, mats, idx)
    with pytest.raises(ValueError, match="shape"):
        op.apply(np.zeros(5))
    with pytest.raises(ValueError, match="prefer"):
        kernels.make_stiffness_operator(mesh.cells, mesh.n_nodes, mats, idx, prefer="fast")  # type: ignore[arg-type]


@pytest.mark.parametrize("with_force", [True, False])
@pytest.mark.parametrize("with_diag", [True, False])
def test_fused_zhai_updates_match_numpy_bitwise(with_force: bool, with_diag: bool) -> None:
    rng = np.random.default_rng(6)
    n = 50_001
    u, v, a, ap, r, f, d = rng.standard_normal((7, n))
    inv_m = rng.uniform(0.5, 2.0, n)
    inv_m[::17] = 0.0
    h = 1.3e-4
    cu_a, cu_p, cv_a, cv_p = 1.0 * h * h, 0.5 * h * h, 1.5 * h, 0.5 * h
    u1, v1 = np.empty(n), np.empty(n)
    kernels.zhai_predict(u, v, a, ap, h, cu_a, cu_p, cv_a, cv_p, u1, v1)
    assert np.array_equal(u1, u + h * v + cu_a * a - cu_p * ap)
    assert np.array_equal(v1, v + cv_a * a - cv_p * ap)
    out = np.empty(n)
    amax, finite = kernels.zhai_correct(
        f if with_force else None, r, d if with_diag else None, v, inv_m, out
    )
    ref = f - r if with_force else -r
    if with_diag:
        ref = ref - d * v
    ref = inv_m * ref
    assert np.array_equal(out, ref)
    assert amax == np.abs(ref).max() and finite
    r[123] = np.nan
    _, finite = kernels.zhai_correct(None, r, None, v, inv_m, out)
    assert not finite


def test_parallel_csr_operator_equals_scipy_bitwise() -> None:
    mesh, mats, idx, scale = _layered_box()
    K = kernels.assemble_hex_csr(mesh.cells, mesh.n_nodes, mats, idx, scale)
    op = kernels.ParallelCsrOperator(K)
    rng = np.random.default_rng(8)
    u, v = rng.standard_normal((2, K.shape[0]))
    assert np.array_equal(op.apply(u), K @ u)
    assert np.array_equal(op.apply_combined(u, v, 3e-3), K @ (u + 3e-3 * v))
    assert np.array_equal(op.apply_combined(None, v, 3e-3), K @ (3e-3 * v))
    with pytest.raises(ValueError, match="scalar beta"):
        op.apply_combined(u, v, np.ones(mesh.n_cells))


def test_zhai_uses_fused_updates_with_numba_operators_only() -> None:
    from fetrack.integrators.zhai import FUSED_MIN_DOFS, Zhai

    mesh = box_mesh(np.arange(20.0), np.arange(20.0), np.arange(18.0))
    n = 3 * mesh.n_nodes
    assert n >= FUSED_MIN_DOFS
    mats = _hex8_stiffness(mesh.nodes[mesh.cells[:1]], 1e8, 0.3)
    op = kernels.HexStiffnessOperator(
        mesh.cells, mesh.n_nodes, mats, np.zeros(mesh.n_cells, dtype=np.int64)
    )
    mass = np.full(n, 100.0)
    assert Zhai(mass, op, None, 1e-5).fused
    assert not Zhai(mass, CsrOperator(op.to_csr()), None, 1e-5).fused
    assert Zhai(mass, kernels.ParallelCsrOperator(op.to_csr()), None, 1e-5).fused
    assert not Zhai(mass[:30], CsrOperator(sp.identity(30)), None, 1e-5).fused


def test_zhai_with_kernel_operator_matches_csr() -> None:
    """A damped run through the matrix-free kernel (fused updates) equals the CSR/numpy one."""
    from fetrack.integrators.zhai import RayleighDamping, Zhai

    mesh, mats, idx, scale = _layered_box()
    n = 3 * mesh.n_nodes
    K_ref = _coo_reference(mesh.cells, mesh.n_nodes, mats[idx] * scale[:, None, None])
    beta = np.where(scale > 1.0, 1e-4, 3e-4)  # per material group
    K_beta = _coo_reference(mesh.cells, mesh.n_nodes, mats[idx] * (scale * beta)[:, None, None])
    mass = np.full(n, 50.0)
    diag = 2.0 * mass
    op = kernels.HexStiffnessOperator(mesh.cells, mesh.n_nodes, mats, idx, scale)
    z_k = Zhai(mass, op, RayleighDamping(op, beta, diagonal=diag), 2e-5, fused=True)
    C_ref = CsrOperator(K_beta + sp.diags_array(diag))
    z_c = Zhai(mass, CsrOperator(K_ref), C_ref, 2e-5, fused=False)
    u0 = 1e-4 * np.random.default_rng(9).standard_normal(n)
    s_k, s_c = z_k.init(u0), z_c.init(u0)
    for k in range(50):
        f = np.full(n, float(k))
        s_k, s_c = z_k.step(s_k, f), z_c.step(s_c, f)
    assert _rel(s_k.u, s_c.u) < 1e-12 and _rel(s_k.a, s_c.a) < 1e-10


def test_auto_colouring_two_colours_on_layered_mesh() -> None:
    mesh = box_mesh(np.arange(21.0), np.arange(11.0), np.arange(7.0))  # 200 cells per layer
    col = kernels.auto_colouring(mesh.cells, mesh.n_nodes, min_blocks_per_colour=1)
    assert col.n_colours == 2
    colour, block = col.cell_colour(), col.cell_block()
    for c in range(col.n_colours):
        sel = np.flatnonzero(colour == c)
        pairs = np.unique(
            np.column_stack([mesh.cells[sel].ravel(), np.repeat(block[sel], 8)]), axis=0
        )
        assert np.unique(pairs[:, 0]).size == pairs.shape[0]
    # asking for more parallel blocks than the mesh allows keeps the smallest block size
    small = kernels.auto_colouring(mesh.cells, mesh.n_nodes, min_blocks_per_colour=10**6)
    assert small.block_size == kernels.AUTO_BLOCK_SIZES[0]
