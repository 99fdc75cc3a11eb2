"""The state of Mohr–Coulomb hexahedra in an explicit run: :class:`PlasticHexForces`.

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

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fetrack.kernels.colouring import auto_colouring, colour_cells
from fetrack.kernels.csr import ParallelCsrOperator
from fetrack.kernels.hex_operator import HexStiffnessOperator, make_stiffness_operator
from fetrack.kernels.mohr_coulomb.bounds import gauss_stiffness, stress_bound
from fetrack.kernels.mohr_coulomb.cell import (
    commit_cells,
    current_stress,
    current_stress_serial,
    hex8_gauss_geometry,
    hex_forces,
    hex_forces_serial,
)

#: Each cell's (stress (m, 8, 6) Pa, u_ref (m, 8, 3) m, f_e − K_e u_e at u_ref (m, 8, 3) N).
CellState = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _copy_state(state: CellState) -> CellState:
    return (state[0].copy(), state[1].copy(), state[2].copy())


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
    lazy
        Let a cell that is certainly elastic skip its stress update (default): after each
        full update a cell keeps its nodal displacements ``u_ref``, ``f_e − K_e u_e`` there and
        an allowance, its Gauss points' smallest elastic margin over the bound ``L_e`` of
        :func:`~fetrack.kernels.mohr_coulomb.bounds.stress_bound`. While
        ``‖Δu_e − t̄‖ < allowance`` (``Δu_e = u_e − u_ref``; :mod:`~.bounds`) every path since
        ``u_ref`` stayed elastic, so ``f_e = K_e u_e + (f_e − K_e u_e)|_ref`` exactly: the
        stiffness part is the matrix-free product :attr:`elastic_operator`, and the cell adds
        its stored vector. Beyond it the cell takes the stress update from its stresses at
        ``u_ref`` with the strain ``B Δu_e`` — in the elastic range the sum of the per-step
        increments, so the results equal those of ``lazy=False`` (every cell updated every
        call, from the last committed state) to round-off.

    Notes
    -----
    Memory ~ 2 kB per cell (two stress sets, reference displacements and forces, plastic
    strain, weights) plus 1.5 kB per distinct geometry and, once :attr:`elastic_operator` is
    used, 4.6 kB per distinct element matrix.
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
        lazy: bool = True,
    ) -> None:
        self.bbar = bool(bbar)
        self.lazy = bool(lazy)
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
        self._cells_caller = c
        self._cells = np.ascontiguousarray(c[order], dtype=np.int32)
        self._grads = grads
        self._geo = np.ascontiguousarray(geo[order], dtype=np.int32)
        self._wdet = np.ascontiguousarray(wdet[order])
        self._consts = np.ascontiguousarray(K[order])
        self._lip = (
            stress_bound(grads, self._wdet, self._geo.astype(np.int64), self._consts, self.bbar)
            if self.lazy
            else np.ones(m)
        )
        # committed and trial (stress, u_ref, f_e − K_e u_e at u_ref) of each cell
        self._committed: CellState = (
            np.ascontiguousarray(s0[order]),
            np.zeros((m, 8, 3)),
            np.zeros((m, 8, 3)),
        )
        self._trial: CellState = _copy_state(self._committed)
        self._allow = np.full(m, -1.0)  # no cell skips before its first full update
        self._allow_trial = self._allow.copy()
        self._fresh = np.ones(m, dtype=bool)
        self._eq = np.zeros((m, 8))
        self._deq = np.zeros((m, 8))
        self._work = np.zeros(m)
        self._dwork = np.zeros(m)
        self._u = np.zeros(3 * self._n_nodes)
        self._u_trial: NDArray[np.float64] | None = None
        self._position = np.empty(m, dtype=np.int64)
        self._position[order] = np.arange(m)
        self._elastic: HexStiffnessOperator | ParallelCsrOperator | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(3 n_nodes, 3 n_nodes)`` (the operator protocol's size)."""
        n = 3 * self._n_nodes
        return (n, n)

    @property
    def n_cells(self) -> int:
        """Number of cells ``m``."""
        return int(self._cells.shape[0])

    @property
    def elastic_operator(self) -> HexStiffnessOperator | ParallelCsrOperator:
        """``K u`` of these cells with the element matrices the kernel integrates
        (:func:`~fetrack.kernels.mohr_coulomb.bounds.gauss_stiffness`), built on first use."""
        if self._elastic is None:
            mats, index = gauss_stiffness(
                self._grads, self._wdet, self._geo.astype(np.int64), self._consts, self.bbar
            )
            caller_index = np.empty_like(index)
            caller_index[self._order] = index
            self._elastic = make_stiffness_operator(
                self._cells_caller, self._n_nodes, mats, caller_index
            )
        return self._elastic

    @property
    def last_updated_cells(self) -> int:
        """Cells that took the full stress update in the last :meth:`forces` (the rest
        skipped it, being certainly elastic)."""
        return int(np.count_nonzero(self._fresh))

    def _original(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.empty_like(a)
        out[self._order] = a
        return out

    def _current_stress(self, select: NDArray[np.int64]) -> NDArray[np.float64]:
        out = np.empty((select.size, 8, 6))
        stress0, uref0, _ = self._committed
        kernel = current_stress if select.size > 64 else current_stress_serial
        kernel(
            self._u,
            self._cells,
            self._grads,
            self._geo,
            self._wdet,
            self._consts,
            stress0,
            uref0,
            np.ascontiguousarray(select, dtype=np.int64),
            self.bbar,
            out,
        )
        return out

    @property
    def stress(self) -> NDArray[np.float64]:
        """``(m, 8, 6)`` committed Gauss-point stresses, Pa (the caller's cell order)."""
        return self._original(self._current_stress(np.arange(self.n_cells)))

    def cell_stress(self, cell: int) -> NDArray[np.float64]:
        """``(8, 6)`` committed Gauss-point stresses of one cell (the caller's index), Pa."""
        return self._current_stress(np.array([self._position[cell]]))[0]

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

    def _run(
        self,
        u: ArrayLike,
        out: NDArray[np.float64] | None,
        accumulate: bool,
        residual: bool,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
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
        kernel = hex_forces_serial if c.n_blocks <= 1 else hex_forces
        kernel(
            uu,
            self._cells,
            self._grads,
            self._geo,
            self._wdet,
            self._consts,
            self._lip,
            self._committed,
            self._trial,
            self._allow,
            self._allow_trial,
            self._fresh,
            self._deq,
            self._dwork,
            c.block_ptr,
            c.colour_ptr,
            out,
            not accumulate,
            self.bbar,
            self.lazy,
            residual,
        )
        self._u_trial = uu.copy()
        return out, uu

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
        if self.lazy and bool(np.any(self._allow > 0.0)):
            r, uu = self._run(u, out, accumulate, residual=True)
            self.elastic_operator.apply(uu, out=r, accumulate=True)
            return r
        return self._run(u, out, accumulate, residual=False)[0]

    def residual(
        self, u: ArrayLike, out: NDArray[np.float64] | None = None, *, accumulate: bool = False
    ) -> NDArray[np.float64]:
        """Trial ``f_int(u) − K u`` (N; ``K`` of :attr:`elastic_operator`), not committed: the
        part of :meth:`forces` beyond a caller's own product ``K u`` (needs ``lazy``)."""
        if not self.lazy:
            raise ValueError("residual() needs PlasticHexForces(..., lazy=True)")
        return self._run(u, out, accumulate, residual=True)[0]

    def commit(self) -> None:
        """Accept the state of the last :meth:`forces` call."""
        if self._u_trial is None:
            raise RuntimeError("commit() needs a forces() call first")
        if bool(np.all(self._fresh)):
            # every cell was updated: the trial arrays are the new state whole
            self._committed, self._trial = self._trial, self._committed
            self._allow, self._allow_trial = self._allow_trial, self._allow
            self._eq += self._deq
            self._work += self._dwork
        else:
            commit_cells(
                self._fresh,
                self._committed,
                self._trial,
                self._allow,
                self._allow_trial,
                self._eq,
                self._deq,
                self._work,
                self._dwork,
            )
        self._u = self._u_trial
        self._u_trial = None

    def apply(
        self, u: ArrayLike, out: NDArray[np.float64] | None = None, *, accumulate: bool = False
    ) -> NDArray[np.float64]:
        """:meth:`forces` then :meth:`commit` (one call per explicit step)."""
        r = self.forces(u, out, accumulate=accumulate)
        self.commit()
        return r

    def apply_residual(
        self, u: ArrayLike, out: NDArray[np.float64] | None = None, *, accumulate: bool = False
    ) -> NDArray[np.float64]:
        """:meth:`residual` then :meth:`commit`."""
        r = self.residual(u, out, accumulate=accumulate)
        self.commit()
        return r

    def checkpoint_state(self) -> dict[str, Any]:
        """The committed state (each cell's stresses, reference displacement and force and
        allowance, the accumulated ``ε̄p`` and work, the displacement), in the kernel's own
        cell order: a resumed run repeats the arithmetic."""
        stress, uref, res = self._committed
        return {
            "stress": stress.copy(),
            "u_ref": uref.copy(),
            "residual": res.copy(),
            "allowance": self._allow.copy(),
            "eq": self._eq.copy(),
            "work": self._work.copy(),
            "u": self._u.copy(),
        }

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Take back what :meth:`checkpoint_state` saved (same cells, same constructor).

        A state without the reference displacements (saved before cells could skip their
        update) has every cell's stresses at ``u``: each takes the full update next.
        """
        stress = np.ascontiguousarray(state["stress"], dtype=np.float64)
        if stress.shape != self._committed[0].shape:
            raise ValueError(
                f"checkpoint of {stress.shape[0]} Mohr–Coulomb cells, operator has "
                f"{self._committed[0].shape[0]}"
            )
        u = np.array(state["u"], dtype=np.float64)
        m = stress.shape[0]
        if "u_ref" in state:
            uref = np.ascontiguousarray(state["u_ref"], dtype=np.float64)
            res = np.ascontiguousarray(state["residual"], dtype=np.float64)
            allow = np.array(state["allowance"], dtype=np.float64)
        else:
            uref = np.ascontiguousarray(u.reshape(-1, 3)[self._cells])
            res = np.zeros((m, 8, 3))
            allow = np.full(m, -1.0)
        self._committed = (stress, uref, res)
        self._trial = _copy_state(self._committed)
        self._allow = allow
        self._allow_trial = allow.copy()
        self._eq = np.array(state["eq"], dtype=np.float64)
        self._work = np.array(state["work"], dtype=np.float64)
        self._u = u
        self._u_trial = None
