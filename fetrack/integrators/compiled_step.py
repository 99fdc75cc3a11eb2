"""The compiled step of a tension-free track under a vehicle (small models).

On a track of a few thousand DOFs (seed 000's vertical-plane member: 3,002) the numpy step of
:class:`~fetrack.integrators.mixed_soil.TrackSoilIntegrator` spends its time in the overhead
of some forty small numpy calls, none of them the bulk (benchmarks/RESULTS.md, seed 000).
:class:`CompiledTrackStep` does the same step with the track's arithmetic in one compiled
call (:func:`fetrack.kernels.mixed_step.track_step`) and the track's system solved with a
banded Cholesky factor (:class:`BandedFactor`: a track is a chain, its reverse Cuthill–McKee
bandwidth is ~12), leaving to Python only the vehicle's and the (empty) substructure's Zhai
updates and the rare work that changes the caches: a column not yet solved against the base,
a base that moves (:mod:`fetrack.integrators.open_rows` explains both). The results are those
of the numpy step to round-off (``tests/test_compiled_step.py``).

It serves a track without a 3D substructure (every interface row between two track DOFs or a
track DOF and the ground, no explicit or implicit solid DOFs) with a vehicle:
:func:`compiled_step_unavailable` says why another model cannot use it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import reverse_cuthill_mckee

from fetrack.errors import SolverError
from fetrack.integrators.newmark import NewmarkState
from fetrack.integrators.open_rows import rows_matrix
from fetrack.integrators.zhai import ZhaiState

# The integrator and its state (fetrack.integrators.mixed_soil, which imports this module):
# typed as Any here to keep the import graph acyclic.
TrackSoilIntegrator = Any
TrackSoilState = Any

__all__ = ["MAX_BANDWIDTH", "BandedFactor", "CompiledTrackStep", "compiled_step_unavailable"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Largest bandwidth (after reverse Cuthill–McKee) the automatic choice compiles: the band
#: factor holds ``n (b + 1)`` numbers and a solve costs ``~4 n b`` operations.
MAX_BANDWIDTH = 64

#: Memory for the cached columns of the wheels' DOFs against the base, bytes.
DOF_COLUMN_BYTES = 64e6

#: Steps whose wheel positions, contact rows and irregularities are computed in one call.
WHEEL_CHUNK = 256

#: Most times one step may go back to Python for columns or a new base before it is a failure.
_MAX_RESUMES = 64

#: The column caches a checkpoint saves and restores (per rail DOF and per contact row).
_CACHE_ARRAYS = tuple(
    f"{kind}_{part}"
    for kind in ("dof", "row")
    for part in ("slot", "owner", "columns", "projections", "stamp")
)


def bandwidth_permutation(matrix: sp.spmatrix | sp.sparray) -> tuple[IntArray, int]:
    """Reverse Cuthill–McKee permutation of a symmetric ``matrix`` and its bandwidth after it.

    Returns
    -------
    perm, bandwidth
        ``(n,)`` row ``k`` of the permuted matrix is row ``perm[k]``; the largest ``|i − j|``
        of a stored entry of the permuted matrix.
    """
    a = sp.csr_matrix(matrix)
    perm = np.asarray(reverse_cuthill_mckee(a, symmetric_mode=True), dtype=np.int64)
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)
    coo = a.tocoo()
    bw = int(np.max(np.abs(inv[coo.row] - inv[coo.col]), initial=0))
    return perm, bw


def newmark_coefficients(beta: float, gamma: float, dt: float) -> FloatArray:
    """``(8,)`` the Newmark constants the compiled kernels take: ``1/(βΔt²)``, ``γ/(βΔt)``,
    ``1/(βΔt)``, ``1/(2β) − 1``, ``γ/β − 1``, ``Δt (γ/β − 2)/2``, ``Δt (1 − γ)``, ``Δt γ``
    (Δt in s)."""
    return np.array(
        [
            1.0 / (beta * dt * dt),
            gamma / (beta * dt),
            1.0 / (beta * dt),
            0.5 / beta - 1.0,
            gamma / beta - 1.0,
            0.5 * dt * (gamma / beta - 2.0),
            dt * (1.0 - gamma),
            dt * gamma,
        ]
    )


def csr_arrays(a: Any) -> tuple[IntArray, IntArray, FloatArray]:
    """``indptr``, ``indices``, ``data`` of ``a`` as CSR, contiguous int64 / float64."""
    c = sp.csr_matrix(a)
    return (
        np.ascontiguousarray(c.indptr, dtype=np.int64),
        np.ascontiguousarray(c.indices, dtype=np.int64),
        np.ascontiguousarray(c.data, dtype=np.float64),
    )


WheelChunk = tuple[FloatArray, IntArray, FloatArray, NDArray[np.bool_], FloatArray]
"""Times ``(c,)`` and, per time, the contact rows' DOFs, coefficients, active flags and the
wheels' irregularity (:func:`wheel_rows_chunk`)."""


def wheel_rows_chunk(
    t1: float,
    dt: float,
    wheel_x: Callable[[float], FloatArray],
    contact_rows: Callable[[FloatArray], tuple[Any, Any, Any]],
    irregularity: Callable[[FloatArray], Any],
) -> WheelChunk:
    """The contact rows of the next ``WHEEL_CHUNK`` steps from ``t1`` (s, step ``dt``), built in
    one vectorised call instead of one per step."""
    times = [t1]
    for _ in range(WHEEL_CHUNK - 1):
        times.append(times[-1] + dt)
    x = np.stack([wheel_x(t) for t in times])
    dofs, coef, active = contact_rows(x)
    return (
        np.array(times),
        np.ascontiguousarray(dofs, dtype=np.int64),
        np.ascontiguousarray(coef, dtype=np.float64),
        np.ascontiguousarray(active, dtype=np.bool_),
        np.asarray(irregularity(x), dtype=np.float64),
    )


class BandedFactor:
    """Cholesky factor of a sparse symmetric positive definite matrix in band storage.

    Parameters
    ----------
    matrix
        ``(n, n)`` symmetric positive definite.
    perm
        A bandwidth-reducing permutation (:func:`bandwidth_permutation`); ``None``: computed.

    Raises
    ------
    SolverError
        The matrix is not positive definite.
    """

    def __init__(self, matrix: sp.spmatrix | sp.sparray, perm: IntArray | None = None) -> None:
        from fetrack.kernels.banded import band_solve

        a = sp.csr_matrix(matrix)
        if perm is None:
            perm, _ = bandwidth_permutation(a)
        self.perm = np.ascontiguousarray(perm, dtype=np.int64)
        inv = np.empty_like(self.perm)
        inv[self.perm] = np.arange(self.perm.size)
        coo = a.tocoo()
        i, j = inv[coo.row], inv[coo.col]
        lower = i >= j
        self.bandwidth = int(np.max(i[lower] - j[lower], initial=0))
        n = int(a.shape[0])
        ab = np.zeros((self.bandwidth + 1, n))
        np.add.at(ab, (i[lower] - j[lower], j[lower]), coo.data[lower])
        try:
            self.ab = np.ascontiguousarray(sla.cholesky_banded(ab, lower=True))
        except np.linalg.LinAlgError as err:
            raise SolverError(
                f"banded Cholesky: the matrix is not positive definite ({err})"
            ) from err
        self.n = n
        self._band_solve = band_solve

    def solve(self, rhs: FloatArray) -> FloatArray:
        """``A⁻¹ rhs`` for ``rhs`` ``(n,)`` or ``(n, k)``."""
        r = np.asarray(rhs, dtype=np.float64)
        out = self._band_solve(self.ab, self.perm, np.ascontiguousarray(r.reshape(self.n, -1)))
        return np.asarray(out).reshape(r.shape)


def compiled_step_unavailable(integ: TrackSoilIntegrator) -> str | None:
    """Why ``integ`` cannot use :class:`CompiledTrackStep`, or ``None`` when it can."""
    if integ.vehicle is None:
        return "no vehicle"
    if integ.n_soil:
        return "a 3D substructure (explicit solid DOFs)"
    if integ.n_implicit != integ.n_track:
        return "implicit solid layers"
    if integ.interface.soil_tie is not None:
        return "a track tied to a user mesh"
    return None


class CompiledTrackStep:
    """:meth:`TrackSoilIntegrator.step` with the track's arithmetic compiled (module docstring).

    Parameters
    ----------
    integ
        The integrator (its operators, interface, vehicle and counters); it must be one that
        :func:`compiled_step_unavailable` accepts.
    capacity
        Most rows held in the low-rank update before the base moves (the integrator's
        ``open_capacity``).
    state_type
        The integrator's state class (:class:`~fetrack.integrators.mixed_soil.TrackSoilState`).
    """

    def __init__(
        self, integ: TrackSoilIntegrator, capacity: int, state_type: Callable[..., Any]
    ) -> None:
        self._state_type = state_type
        from fetrack.kernels import mixed_step

        why = compiled_step_unavailable(integ)
        if why is not None:
            raise ValueError(f"the compiled step does not serve this model: {why}")
        self._k = mixed_step
        self.integ = integ
        tr = integ.track
        n = tr.n
        self.n = n
        self.coef = newmark_coefficients(tr.parameters.beta, tr.parameters.gamma, tr.dt)
        self.c1 = float(self.coef[1])
        self._m = csr_arrays(tr.mass)
        damping = tr.damping
        empty = (np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0))
        self._c = empty if damping is None else csr_arrays(damping)
        self._k_eff = sp.csr_matrix(tr.effective_matrix)
        self.perm, self.bandwidth = bandwidth_permutation(self._k_eff)
        self._eff_factor = BandedFactor(self._k_eff, self.perm)
        self._factor = self._eff_factor
        itf = integ.interface
        self.track_dofs = np.ascontiguousarray(itf.track_dofs, dtype=np.int64)
        self.partner = np.ascontiguousarray(integ.partner, dtype=np.int64)
        self.k_row = np.ascontiguousarray(itf.stiffness, dtype=np.float64)
        self.c_row = np.ascontiguousarray(itf.damping, dtype=np.float64)
        self.d_row = self.k_row + self.c1 * self.c_row
        self.pair = np.ascontiguousarray(itf.pair, dtype=np.int64)
        self.normal = np.ascontiguousarray(itf.normal, dtype=np.bool_)
        self.unilateral = np.ascontiguousarray(itf.unilateral_pairs, dtype=np.bool_)
        self.row_gap = np.ascontiguousarray(-itf.row_gap, dtype=np.float64)
        self.tangential = ~self.normal
        m = self.track_dofs.size
        self.m = m
        self.capacity = int(capacity)
        assert integ.vehicle is not None  # compiled_step_unavailable
        self.hertz_k = np.ascontiguousarray(integ.vehicle.contact.stiffness, dtype=np.float64)
        w = int(np.asarray(integ.vehicle_incidence).shape[0])
        self._need = np.zeros(1 + max(m, 4 * w), dtype=np.int64)
        # every rail DOF's column kept while memory allows: each following wheel of a train
        # finds the columns of the nodes the leading one solved (64 kept: one solve per wheel)
        self._dof_capacity = max(4 * w + 64, min(n, int(DOF_COLUMN_BYTES // (8 * n))))
        self.base = np.zeros(m, dtype=bool)
        self.rebases = 0
        self.column_solves = 0
        self.stamp = 0
        self._chunk: tuple[FloatArray, IntArray, FloatArray, NDArray[np.bool_], FloatArray] | None
        self._chunk = None
        self._chunk_next = 0
        self._reset_columns()

    # ------------------------------------------------------------------ caches
    def _reset_columns(self) -> None:
        n, m = self.n, self.m
        self.dof_slot = np.full(n, -1, dtype=np.int64)
        self.dof_owner = np.full(self._dof_capacity, -1, dtype=np.int64)
        self.dof_columns = np.zeros((self._dof_capacity, n))
        self.dof_projections = np.zeros((self._dof_capacity, m))
        self.dof_stamp = np.full(self._dof_capacity, -1, dtype=np.int64)
        self.row_slot = np.full(m, -1, dtype=np.int64)
        self.row_owner = np.full(self.capacity, -1, dtype=np.int64)
        self.row_columns = np.zeros((self.capacity, n))
        self.row_projections = np.zeros((self.capacity, m))
        self.row_stamp = np.full(self.capacity, -1, dtype=np.int64)

    def _free_slots(self, owner: IntArray, stamps: IntArray, count: int, what: str) -> IntArray:
        """``count`` slots to write: unused ones first, then the least recently used among
        those not used in this step."""
        order = np.lexsort((stamps, owner >= 0))  # unused first, then by stamp
        picked = order[:count]
        if picked.size < count or np.any((owner[picked] >= 0) & (stamps[picked] >= self.stamp)):
            raise SolverError(
                f"compiled step: more {what} needed in one step than the cache holds "
                f"({owner.size}); use analysis.mixed_step = 'numpy'"
            )
        return picked

    def _add_dof_columns(self, dofs: IntArray) -> None:
        slots = self._free_slots(self.dof_owner, self.dof_stamp, dofs.size, "DOF columns")
        e = np.zeros((self.n, dofs.size))
        e[dofs, np.arange(dofs.size)] = 1.0
        sol = self._factor.solve(e)
        self.column_solves += int(dofs.size)
        old = self.dof_owner[slots]
        self.dof_slot[old[old >= 0]] = -1
        self.dof_owner[slots] = dofs
        self.dof_slot[dofs] = slots
        self.dof_columns[slots] = sol.T
        self.dof_projections[slots] = self._b_dot(sol).T
        self.dof_stamp[slots] = self.stamp

    def _b_dot(self, x: FloatArray) -> FloatArray:
        out = x[self.track_dofs].copy()
        mine = self.partner >= 0
        out[mine] -= x[self.partner[mine]]
        return out

    def _add_row_columns(self, rows: IntArray) -> None:
        slots = self._free_slots(self.row_owner, self.row_stamp, rows.size, "open-row columns")
        cols = np.arange(rows.size)
        e = np.zeros((self.n, rows.size))
        e[self.track_dofs[rows], cols] = 1.0
        q = self.partner[rows]
        mine = q >= 0
        e[q[mine], cols[mine]] = -1.0
        sol = self._factor.solve(e)
        self.column_solves += int(rows.size)
        old = self.row_owner[slots]
        self.row_slot[old[old >= 0]] = -1
        self.row_owner[slots] = rows
        self.row_slot[rows] = slots
        self.row_columns[slots] = sol.T
        self.row_projections[slots] = self._b_dot(sol).T
        self.row_stamp[slots] = self.stamp

    def _rebase(self, open_rows: NDArray[np.bool_]) -> None:
        """Move the base to ``open_rows`` (back to ``K_eff`` when none is open)."""
        if self.base.any() and not open_rows.any():
            self._factor = self._eff_factor
        else:
            rows = np.flatnonzero(open_rows)
            removed = rows_matrix(
                self.track_dofs[rows], self.partner[rows], self.d_row[rows], self.n
            )
            self._factor = BandedFactor(self._k_eff - removed, self.perm)
        self.base = open_rows.copy()
        self.rebases += 1
        self._reset_columns()

    def checkpoint_state(self) -> dict[str, Any]:
        """The base and both caches (a resumed run finds every column where it was)."""
        return {
            "base": self.base.copy(),
            "rebases": self.rebases,
            "column_solves": self.column_solves,
            "stamp": self.stamp,
            **{name: getattr(self, name).copy() for name in _CACHE_ARRAYS},
        }

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Take back what :meth:`checkpoint_state` saved (the base is refactorised)."""
        base = np.asarray(state["base"], dtype=bool)
        self.base = np.zeros(self.m, dtype=bool)
        self._factor = self._eff_factor
        if base.any():
            self._rebase(base)
        for name in _CACHE_ARRAYS:
            setattr(self, name, np.array(state[name]))
        self.rebases = int(state["rebases"])
        self.column_solves = int(state["column_solves"])
        self.stamp = int(state["stamp"])

    # ------------------------------------------------------------------ the step
    def _wheels(self, t1: float) -> tuple[IntArray, FloatArray, NDArray[np.bool_], FloatArray]:
        """The wheels' contact rows and irregularity at ``t1``, computed for
        :data:`WHEEL_CHUNK` steps at once (the step times follow ``t + Δt`` as the states'
        do; a time not in the chunk, e.g. after a restart, starts a new one)."""
        chunk = self._chunk
        k = self._chunk_next
        if chunk is None or k >= chunk[0].size or chunk[0][k] != t1:
            vehicle = self.integ.vehicle
            assert vehicle is not None
            chunk = wheel_rows_chunk(
                t1, self.integ.dt, vehicle.wheel_x, vehicle.contact_rows, vehicle.irregularity
            )
            self._chunk = chunk
            k = 0
        self._chunk_next = k + 1
        return chunk[1][k], chunk[2][k], chunk[3][k], chunk[4][k]

    def step(self, state: TrackSoilState) -> TrackSoilState:
        """Advance one step: :meth:`TrackSoilIntegrator.step` for this model."""
        integ = self.integ
        vehicle = integ.vehicle
        zhai = integ.vehicle_zhai
        assert vehicle is not None and zhai is not None and state.vehicle is not None
        k = self._k
        t1 = state.time + integ.dt
        rest = self.row_gap if state.slip is None else self.row_gap + state.slip
        soil_side = self.k_row * rest
        tr = state.implicit
        f_t = np.array(integ.track_force(t1), dtype=np.float64)
        hist_vec = np.empty(self.n)
        rhs = k.step_rhs(
            f_t,
            soil_side,
            self.track_dofs,
            self.partner,
            tr.displacement,
            tr.velocity,
            tr.acceleration,
            self._m,
            self._c,
            self.coef,
            hist_vec,
        )
        q1, qd1 = zhai.predict(state.vehicle)
        dofs, coef, active, irr = self._wheels(t1)
        ext_delta = irr - integ.vehicle_incidence @ q1
        w = dofs.shape[0]
        is_open = state.open.copy()
        guess = np.ascontiguousarray(state.contact_force, dtype=np.float64)
        u1 = np.empty(self.n)
        p_all = np.empty(self.m)
        bu = np.empty(self.m)
        force = np.empty(w)
        delta = np.empty(w)
        counts = np.zeros(2, dtype=np.int64)
        need = self._need
        sweep, its_total = 0, 0
        self.stamp += 1
        for _ in range(_MAX_RESUMES):
            status = k.track_step(
                rhs,
                hist_vec,
                self._factor.ab,
                self._factor.perm,
                self.base,
                self.capacity,
                self.track_dofs,
                self.partner,
                self.k_row,
                self.c_row,
                self.c1,
                self.pair,
                self.normal,
                self.unilateral,
                soil_side,
                rest,
                self.dof_slot,
                self.dof_columns,
                self.dof_projections,
                self.row_slot,
                self.row_columns,
                self.row_projections,
                self.dof_stamp,
                self.row_stamp,
                self.stamp,
                dofs,
                coef,
                active,
                ext_delta,
                self.hertz_k,
                guess,
                is_open,
                sweep,
                its_total,
                integ.max_interface_iterations,
                u1,
                p_all,
                bu,
                force,
                delta,
                counts,
                need,
            )
            sweep, its_total = int(counts[0]), int(counts[1])
            if status == k.STATUS_DONE:
                break
            if status == k.STATUS_NEED_DOF_COLUMNS:
                self._add_dof_columns(need[1 : 1 + need[0]].copy())
            elif status == k.STATUS_NEED_ROW_COLUMNS:
                self._add_row_columns(need[1 : 1 + need[0]].copy())
            elif status == k.STATUS_NEED_REBASE:
                self._rebase(is_open[self.pair])
            elif status == k.STATUS_CONTACT_FAILED:
                raise SolverError("wheel–rail contact: Newton did not converge in 60 iterations")
            else:
                raise SolverError(
                    f"track–substructure interface: the open/closed set did not settle in "
                    f"{integ.max_interface_iterations} passes at t = {t1:.6g} s"
                )
        else:
            raise SolverError(f"compiled step: no progress at t = {t1:.6g} s")
        p_eff = np.where(is_open[self.pair], 0.0, p_all)
        integ.max_open_pairs = max(integ.max_open_pairs, int(np.count_nonzero(is_open)))
        slip = state.slip
        moving = self.tangential & is_open[self.pair]
        if moving.any():
            slip = np.zeros(self.m) if slip is None else slip.copy()
            slip[moving] = bu[moving]
        v1, a1 = k.newmark_finish(u1, tr.displacement, tr.velocity, tr.acceleration, self.coef)
        tstate = NewmarkState(t1, u1, v1, a1)
        # no solid DOF (compiled_step_unavailable): the substructure's state only counts steps
        soil = state.soil
        sstate = ZhaiState(t1, soil.u, soil.v, soil.a, soil.a, soil.step + 1)
        vf = vehicle.vehicle.gravity_force + integ.vehicle_incidence.T @ force
        vstate = zhai.correct(state.vehicle, q1, qd1, vf)
        integ.timing["steps"] += 1
        new: TrackSoilState = self._state_type(
            t1,
            tstate,
            sstate,
            vstate,
            p_eff,
            is_open,
            force,
            delta,
            its_total,
            sweep,
            integ.n_track,
            slip,
        )
        return new
