"""Hot loops of the explicit substructure step, compiled with numba.

This package is the only place in fetrack that imports numba. Every kernel here has a plain
numpy/scipy reference it is tested against (``tests/test_kernels.py``):

* :class:`HexStiffnessOperator` — matrix-free ``r = K u`` (and ``r = K u + K_β v``, the
  stiffness-proportional Rayleigh damping force, in the same pass) for an 8-node hexahedral mesh
  whose cells share a few distinct element matrices. Reference: ``assemble_hex_csr(...) @ u``.
* :func:`assemble_hex_csr` — the global CSR stiffness of the same mesh (the fallback operator when
  almost every cell has its own matrix). Reference: ``scipy.sparse.coo_matrix(...).tocsr()``.
* :class:`ParallelCsrOperator` — a row-parallel CSR product. Reference: ``matrix @ u`` (equal bit
  for bit).
* :func:`zhai_predict` / :func:`zhai_correct` — the fused vector updates of Zhai's explicit scheme
  (one pass over memory instead of ~10 numpy passes). Reference: the numpy expressions in
  :mod:`fetrack.integrators.zhai`, which they reproduce bit for bit.
* :func:`~fetrack.kernels.mixed_step.track_step` — the track part of one step of a
  tension-free track under a vehicle (:mod:`fetrack.integrators.compiled_step`). Reference: the
  numpy step of :class:`~fetrack.integrators.mixed_soil.TrackSoilIntegrator`
  (``tests/test_compiled_step.py``, histories to round-off).
* :func:`~fetrack.kernels.vehicle_step.vehicle_track_step` — the track part of one step of a
  vehicle on a bonded track (:mod:`fetrack.integrators.compiled_vehicle_step`). Reference: the
  numpy step of :class:`~fetrack.integrators.mixed.VehicleTrackIntegrator`
  (``tests/test_compiled_vehicle_step.py``, histories to round-off).
* :func:`~fetrack.kernels.banded.band_solve` — back-substitution with a banded Cholesky factor;
  :func:`~fetrack.kernels.banded.profile_solve_into` the same with the factor in row-profile
  storage. Reference: ``scipy.linalg.cho_solve_banded``.
* :func:`~fetrack.kernels.envelopes.fold_wheels` — the wheels' envelopes along x. Reference: the
  Python loop of :class:`~fetrack.run.envelopes.EnvelopeTracker` (bit for bit).

DOF layout
----------
Solid DOFs are node-major, three per node: component ``c`` (0 = x, 1 = y, 2 = z) of node ``n``
is entry ``3 n + c`` of a vector of length ``3 n_nodes``; element matrices are ``(24, 24)`` in the
same node-major order over the cell's 8 VTK-ordered nodes (as :mod:`fetrack.elements.hex8`).

How the matrix-free product works
---------------------------------
Cells are split into *blocks* (contiguous runs of ``block_size`` cells in the mesh's own order,
which for the structured meshes of :mod:`fetrack.mesh` is spatially coherent) and the blocks are
coloured greedily so that no two blocks of a colour share a node. Colours run one after the other;
the blocks of a colour run in parallel (``numba.prange``), each block serially, so the scatter-add
is race-free without atomics. :func:`auto_colouring` picks the block size with the fewest colours
(two on a layered mesh, with blocks of about one cell layer), because every colour is a parallel
region whose barrier is expensive on a shared machine. Inside a block, cells are sorted by
element matrix and processed in chunks of up to :data:`GEMM_ROWS` cells: their 24 DOFs are
gathered into a ``(rows, 24)`` array, multiplied by the shared ``(24, 24)`` matrix with one BLAS
``dgemm`` (faster here than a numba loop without FMA contraction) and scattered back. Every
entry of ``r`` receives its contributions in an order fixed by the colouring, so the result is
bitwise independent of the number of threads.

All kernels are compiled with ``cache=True`` (no compile time after the first run) and
``fastmath=False`` (no reassociation, no FMA contraction: the tests compare to 1e-12).

Modules
-------
* :mod:`fetrack.kernels._numba` — the jit options and numba's thread-pool helpers;
* :mod:`fetrack.kernels.colouring` — block colouring of cells (:func:`colour_cells`,
  :func:`auto_colouring`);
* :mod:`fetrack.kernels.hex_operator` — :class:`HexStiffnessOperator`,
  :func:`make_stiffness_operator`;
* :mod:`fetrack.kernels.csr` — :func:`assemble_hex_csr`, :class:`ParallelCsrOperator`;
* :mod:`fetrack.kernels.vectors` — :func:`zhai_predict`, :func:`zhai_correct`;
* :mod:`fetrack.kernels.mixed_step`, :mod:`fetrack.kernels.vehicle_step`,
  :mod:`fetrack.kernels.banded`, :mod:`fetrack.kernels.envelopes` — imported by their users
  when needed.
"""

from fetrack.kernels._numba import get_num_threads, max_threads, set_num_threads, threading_layer
from fetrack.kernels.colouring import (
    AUTO_BLOCK_SIZES,
    DEFAULT_BLOCK_SIZE,
    CellColouring,
    auto_colouring,
    colour_cells,
)
from fetrack.kernels.csr import ParallelCsrOperator, assemble_hex_csr
from fetrack.kernels.hex_operator import GEMM_ROWS, HexStiffnessOperator, make_stiffness_operator
from fetrack.kernels.vectors import zhai_correct, zhai_predict

__all__ = [
    "AUTO_BLOCK_SIZES",
    "DEFAULT_BLOCK_SIZE",
    "GEMM_ROWS",
    "CellColouring",
    "HexStiffnessOperator",
    "ParallelCsrOperator",
    "assemble_hex_csr",
    "auto_colouring",
    "colour_cells",
    "get_num_threads",
    "make_stiffness_operator",
    "max_threads",
    "set_num_threads",
    "threading_layer",
    "zhai_correct",
    "zhai_predict",
]
