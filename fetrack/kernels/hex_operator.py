"""Matrix-free ``K u`` (and ``K u + K_β v``) of a hexahedral mesh with a few distinct matrices.

See :mod:`fetrack.kernels` for how the coloured, gathered-``dgemm`` product works.
"""

from __future__ import annotations

from typing import Literal, cast

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from fetrack.kernels._inputs import _check_hex_inputs, _per_cell
from fetrack.kernels._numba import JIT
from fetrack.kernels.colouring import CellColouring, auto_colouring, colour_cells
from fetrack.kernels.csr import ParallelCsrOperator, assemble_hex_csr

#: product on the calling thread (its multithreading threshold is ~2.6e5 multiply-adds).
GEMM_ROWS = 128


@numba.njit(**JIT)
def _block_product(
    u: NDArray[np.float64],
    v: NDArray[np.float64],
    use_u: bool,
    use_v: bool,
    cells: NDArray[np.int32],
    cell_matrix: NDArray[np.int32],
    u_weight: NDArray[np.float64],
    v_weight: NDArray[np.float64],
    matrices: NDArray[np.float64],
    start: int,
    stop: int,
    out: NDArray[np.float64],
) -> None:
    U = np.empty((GEMM_ROWS, 24))
    R = np.empty((GEMM_ROWS, 24))
    e0 = start
    while e0 < stop:
        k = cell_matrix[e0]
        e1 = e0 + 1
        while e1 < stop and e1 - e0 < GEMM_ROWS and cell_matrix[e1] == k:
            e1 += 1
        rows = e1 - e0
        for q in range(rows):
            e = e0 + q
            wu = u_weight[e]
            wv = v_weight[e]
            for a in range(8):
                base = 3 * cells[e, a]
                for d in range(3):
                    val = 0.0
                    if use_u:
                        val = wu * u[base + d]
                    if use_v:
                        val += wv * v[base + d]
                    U[q, 3 * a + d] = val
        Rq = R[:rows]
        np.dot(U[:rows], matrices[k], Rq)
        for q in range(rows):
            e = e0 + q
            for a in range(8):
                base = 3 * cells[e, a]
                for d in range(3):
                    out[base + d] += Rq[q, 3 * a + d]
        e0 = e1


@numba.njit(parallel=True, **JIT)
def _hex_product(
    u: NDArray[np.float64],
    v: NDArray[np.float64],
    use_u: bool,
    use_v: bool,
    cells: NDArray[np.int32],
    cell_matrix: NDArray[np.int32],
    u_weight: NDArray[np.float64],
    v_weight: NDArray[np.float64],
    matrices: NDArray[np.float64],
    block_ptr: NDArray[np.int64],
    colour_ptr: NDArray[np.int64],
    out: NDArray[np.float64],
    zero_out: bool,
) -> None:
    if zero_out:
        for i in numba.prange(out.shape[0]):
            out[i] = 0.0
    for c in range(colour_ptr.shape[0] - 1):
        for b in numba.prange(colour_ptr[c], colour_ptr[c + 1]):
            _block_product(
                u,
                v,
                use_u,
                use_v,
                cells,
                cell_matrix,
                u_weight,
                v_weight,
                matrices,
                block_ptr[b],
                block_ptr[b + 1],
                out,
            )


class HexStiffnessOperator:
    """Matrix-free stiffness ``K = Σ_e s_e K_e`` of a hexahedral mesh.

    Parameters
    ----------
    cells
        ``(m, 8)`` node indices, VTK order.
    n_nodes
        Number of nodes; the operator acts on vectors of length ``3 n_nodes`` (node-major).
    matrices
        ``(t, 24, 24)`` distinct element stiffness matrices, N/m, node-major DOFs. They are
        used as given (``K_e`` should be symmetric, as every elastic stiffness is: the kernel
        computes ``K_eᵀ u_e``).
    cell_matrix
        ``(m,)`` index into ``matrices`` of each cell; ``None`` when ``matrices`` holds one
        matrix per cell (``t = m``).
    cell_scale
        ``(m,)`` factor ``s_e`` multiplying the matrix of each cell (e.g. the ratio of Young's
        moduli of cells that share the geometry and Poisson's ratio), dimensionless; default 1.
    block_size
        Cells per colour block (see :func:`colour_cells`); ``None`` (default) picks it with
        :func:`auto_colouring`.

    Attributes
    ----------
    uses_numba_threads
        ``True``: products run on numba's thread pool (see :class:`fetrack.integrators.zhai.Zhai`).

    Notes
    -----
    Memory: ``m`` × (8 int32 nodes + 1 int32 index + 2 float64 weights) + ``t`` × 4.6 kB, i.e.
    ~54 bytes per cell, against ~1.9 kB per cell (~ 81 × 12 bytes per DOF row) for CSR.
    """

    uses_numba_threads = True

    def __init__(
        self,
        cells: ArrayLike,
        n_nodes: int,
        matrices: ArrayLike,
        cell_matrix: ArrayLike | None = None,
        cell_scale: ArrayLike | None = None,
        *,
        block_size: int | None = None,
    ) -> None:
        c, K, idx = _check_hex_inputs(cells, n_nodes, matrices, cell_matrix)
        m = c.shape[0]
        if 3 * n_nodes >= 2**31:
            raise ValueError("too many nodes for 32-bit indices")
        scale = _per_cell(cell_scale, m, "cell_scale", 1.0)
        colouring = (
            auto_colouring(c, n_nodes)
            if block_size is None
            else colour_cells(c, n_nodes, block_size)
        )
        # Within each block, sort cells by matrix so that gemm chunks are long.
        block_of_pos = np.repeat(np.arange(colouring.n_blocks), np.diff(colouring.block_ptr))
        within = np.lexsort((idx[colouring.order], block_of_pos))
        order = colouring.order[within]
        self._n_nodes = int(n_nodes)
        self._n_cells = int(m)
        self._order = order
        self._colouring = CellColouring(
            order, colouring.block_ptr, colouring.colour_ptr, colouring.block_size
        )
        self._cells = np.ascontiguousarray(c[order], dtype=np.int32)
        self._cell_matrix = np.ascontiguousarray(idx[order], dtype=np.int32)
        self._scale = np.ascontiguousarray(scale[order])
        self._matrices = K
        self._abs_matrices: NDArray[np.float64] | None = None
        self._beta_key: object = None
        self._beta_weight: NDArray[np.float64] = self._scale
        self._zeros_v = np.zeros(1)

    # -- properties
    @property
    def shape(self) -> tuple[int, int]:
        """``(3 n_nodes, 3 n_nodes)``."""
        n = 3 * self._n_nodes
        return (n, n)

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return self._n_nodes

    @property
    def n_cells(self) -> int:
        """Number of cells."""
        return self._n_cells

    @property
    def n_unique(self) -> int:
        """Number of distinct element matrices ``t``."""
        return int(self._matrices.shape[0])

    @property
    def colouring(self) -> CellColouring:
        """The block colouring used (with cells sorted by matrix inside each block)."""
        return self._colouring

    @property
    def nbytes(self) -> int:
        """Bytes held by the operator's arrays."""
        return int(
            self._cells.nbytes
            + self._cell_matrix.nbytes
            + self._scale.nbytes
            + self._matrices.nbytes
            + self._order.nbytes
            + self._beta_weight.nbytes
        )

    # -- products
    def _vector(self, x: ArrayLike, name: str) -> NDArray[np.float64]:
        a = np.asarray(x, dtype=np.float64)
        if a.shape != (self.shape[0],):
            raise ValueError(f"{name} must have shape ({self.shape[0]},), got {a.shape}")
        return np.ascontiguousarray(a)

    def _out(
        self, out: NDArray[np.float64] | None, accumulate: bool = False
    ) -> NDArray[np.float64]:
        if out is None:
            if accumulate:
                raise ValueError("accumulate=True needs an out array")
            return np.empty(self.shape[0])
        if out.shape != (self.shape[0],) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError("out must be a contiguous float64 array of the operator's size")
        return out

    def _v_weight(self, beta: float | ArrayLike) -> NDArray[np.float64]:
        """Per-cell ``β_e s_e`` (in the operator's cell order), cached for repeated calls."""
        if isinstance(beta, int | float | np.floating | np.integer):
            key: object = ("scalar", float(beta))
            if not (isinstance(self._beta_key, tuple) and self._beta_key == key):
                self._beta_weight = float(beta) * self._scale
                self._beta_key = key
            return self._beta_weight
        if self._beta_key is beta:
            return self._beta_weight
        b = _per_cell(beta, self._n_cells, "beta", 0.0)
        self._beta_weight = b[self._order] * self._scale
        self._beta_key = beta
        return self._beta_weight

    def apply(
        self, u: ArrayLike, out: NDArray[np.float64] | None = None, *, accumulate: bool = False
    ) -> NDArray[np.float64]:
        """``K u``.

        Parameters
        ----------
        u
            ``(3 n_nodes,)`` displacements, m.
        out
            Optional ``(3 n_nodes,)`` output array.
        accumulate
            Add to ``out`` instead of overwriting it (saves a pass, and a parallel region, when
            the caller keeps ``out`` zeroed).

        Returns
        -------
        numpy.ndarray
            ``(3 n_nodes,)`` forces, N.
        """
        uu = self._vector(u, "u")
        r = self._out(out, accumulate)
        c = self._colouring
        _hex_product(
            uu,
            self._zeros_v,
            True,
            False,
            self._cells,
            self._cell_matrix,
            self._scale,
            self._scale,
            self._matrices,
            c.block_ptr,
            c.colour_ptr,
            r,
            not accumulate,
        )
        return r

    def apply_combined(
        self,
        u: ArrayLike | None,
        v: ArrayLike,
        beta: float | ArrayLike,
        out: NDArray[np.float64] | None = None,
        *,
        accumulate: bool = False,
    ) -> NDArray[np.float64]:
        """``K u + K_β v`` in one pass, with ``K_β = Σ_e β_e s_e K_e``.

        This is the elastic plus stiffness-proportional Rayleigh damping force,
        ``Σ_e s_e K_e (u_e + β_e v_e)``.

        Parameters
        ----------
        u
            ``(3 n_nodes,)`` displacements, m, or ``None`` for ``K_β v`` alone.
        v
            ``(3 n_nodes,)`` velocities, m/s.
        beta
            Stiffness-proportional Rayleigh coefficient, s: a scalar or ``(m,)`` per cell (in
            the caller's cell order). The re-ordered copy is cached for the same array object:
            pass the same (unmodified) array on every call.
        out
            Optional ``(3 n_nodes,)`` output array.
        accumulate
            Add to ``out`` instead of overwriting it.

        Returns
        -------
        numpy.ndarray
            ``(3 n_nodes,)`` forces, N.
        """
        vv = self._vector(v, "v")
        uu = self._zeros_v if u is None else self._vector(u, "u")
        r = self._out(out, accumulate)
        c = self._colouring
        _hex_product(
            uu,
            vv,
            u is not None,
            True,
            self._cells,
            self._cell_matrix,
            self._scale,
            self._v_weight(beta),
            self._matrices,
            c.block_ptr,
            c.colour_ptr,
            r,
            not accumulate,
        )
        return r

    def abs_row_sum(self, cell_weight: float | ArrayLike | None = None) -> NDArray[np.float64]:
        """Upper bound of the absolute row sums ``Σ_j |K_ij|`` (``Σ_e |w_e s_e| |K_e| 1``).

        Parameters
        ----------
        cell_weight
            Optional scalar or ``(m,)`` factor per cell (e.g. a Rayleigh ``β``); default 1.

        Returns
        -------
        numpy.ndarray
            ``(3 n_nodes,)``, N/m (times the unit of ``cell_weight``). Feeds the Gershgorin
            bound of :mod:`fetrack.integrators.stability`.
        """
        if self._abs_matrices is None:
            self._abs_matrices = np.abs(self._matrices)
        if cell_weight is None:
            w = np.abs(self._scale)
        else:
            w = np.abs(
                _per_cell(cell_weight, self._n_cells, "cell_weight", 1.0)[self._order] * self._scale
            )
        ones = np.ones(self.shape[0])
        r = np.empty(self.shape[0])
        c = self._colouring
        _hex_product(
            ones,
            self._zeros_v,
            True,
            False,
            self._cells,
            self._cell_matrix,
            w,
            w,
            self._abs_matrices,
            c.block_ptr,
            c.colour_ptr,
            r,
            True,
        )
        return r

    def diagonal(self) -> NDArray[np.float64]:
        """``(3 n_nodes,)`` diagonal of ``K``, N/m."""
        diag_e = np.einsum("tii->ti", self._matrices)[self._cell_matrix] * self._scale[:, None]
        dofs = (3 * self._cells[:, :, None].astype(np.int64) + np.arange(3)).reshape(-1, 24)
        # float weights give a float64 count; numpy's stubs type bincount as integer
        return cast(
            NDArray[np.float64],
            np.bincount(dofs.ravel(), weights=diag_e.ravel(), minlength=self.shape[0]),
        )

    def to_csr(self) -> sp.csr_matrix:
        """The assembled ``(3 n_nodes, 3 n_nodes)`` CSR matrix (reference and fallback)."""
        inv = np.empty_like(self._order)
        inv[self._order] = np.arange(self._order.size)
        return assemble_hex_csr(
            self._cells[inv],
            self._n_nodes,
            self._matrices,
            self._cell_matrix[inv],
            self._scale[inv],
        )


def make_stiffness_operator(
    cells: ArrayLike,
    n_nodes: int,
    matrices: ArrayLike,
    cell_matrix: ArrayLike | None = None,
    cell_scale: ArrayLike | None = None,
    *,
    max_unique: int = 512,
    prefer: Literal["auto", "kernel", "csr"] = "auto",
    block_size: int | None = None,
) -> HexStiffnessOperator | ParallelCsrOperator:
    """The fastest ``K·u`` operator for a hexahedral mesh.

    The matrix-free :class:`HexStiffnessOperator` is chosen when the cells share at most
    ``max_unique`` distinct matrices (layered structured meshes: a few to a few dozen); with more
    (a distorted or unstructured mesh, where every cell has its own matrix) the per-cell matrices
    cost more memory traffic than the assembled matrix, and a :class:`ParallelCsrOperator` is
    returned instead.

    Parameters
    ----------
    cells, n_nodes, matrices, cell_matrix, cell_scale
        As for :class:`HexStiffnessOperator`.
    max_unique
        Largest number of distinct matrices for the matrix-free kernel.
    prefer
        ``"auto"`` (the rule above), or force ``"kernel"`` / ``"csr"``.
    block_size
        Cells per colour block of the kernel (``None``: :func:`auto_colouring`).

    Returns
    -------
    HexStiffnessOperator or ParallelCsrOperator
        Both have ``shape``, ``apply(u)``, ``apply_combined(u, v, beta)`` (the CSR one takes a
        scalar ``beta`` only), ``abs_row_sum()`` and ``diagonal()``.
    """
    if prefer not in ("auto", "kernel", "csr"):
        raise ValueError(f"prefer must be 'auto', 'kernel' or 'csr', got {prefer!r}")
    n_unique = np.asarray(matrices).shape[0]
    if prefer == "kernel" or (prefer == "auto" and n_unique <= max_unique):
        return HexStiffnessOperator(
            cells, n_nodes, matrices, cell_matrix, cell_scale, block_size=block_size
        )
    return ParallelCsrOperator(assemble_hex_csr(cells, n_nodes, matrices, cell_matrix, cell_scale))
