"""The compiled step of a vehicle on a bonded (linear) track.

A track without tension-free supports (rails on fasteners on sleepers, slabs, a layered stack
on a bridge: seed 003's members) is stepped by
:class:`~fetrack.integrators.mixed.VehicleTrackIntegrator`, whose numpy step spends a large
share of its time in SuperLU's two back-substitutions per step and in gathering the cached
rail columns into the wheels' compliance (benchmarks/RESULTS.md, seed 003).
:class:`CompiledVehicleTrackStep` does the same step with the track's arithmetic in one
compiled call (:func:`fetrack.kernels.vehicle_step.vehicle_track_step`) and the track's system
solved with a banded Cholesky factor after reverse Cuthill–McKee
(:class:`~fetrack.integrators.compiled_step.BandedFactor`: a layered beam stack is a chain, its
bandwidth ~17), leaving to Python the vehicle's Zhai updates, the track load and a rail DOF's
column the first time a wheel reaches it. The results are those of the numpy step to
round-off (``tests/test_compiled_vehicle_step.py``).

It serves a vehicle-track integrator whose contact rows' DOFs are known (``row_dofs``):
every rail DOF's column is then kept at the rails' DOFs only, as the numpy step does.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from fetrack.errors import SolverError
from fetrack.integrators.compiled_step import (
    BandedFactor,
    bandwidth_permutation,
    csr_arrays,
    newmark_coefficients,
    wheel_rows_chunk,
)
from fetrack.integrators.newmark import NewmarkState

__all__ = ["CompiledVehicleTrackStep"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# The integrator and its state (fetrack.integrators.mixed, which imports this module): typed
# as Any here to keep the import graph acyclic.
VehicleTrackIntegrator = Any
CoupledState = Any


class CompiledVehicleTrackStep:
    """:meth:`VehicleTrackIntegrator.step` with the track's arithmetic compiled.

    Parameters
    ----------
    integ
        The integrator (its Newmark track, vehicle, contact and kinematics).
    row_dofs
        ``(n_r,)`` every track DOF a contact row can use (the rails' ``uz`` and ``ry``).
    state_type
        The integrator's state class (:class:`~fetrack.integrators.mixed.CoupledState`).
    perm, bandwidth
        The reverse Cuthill–McKee permutation of ``K_eff`` and its bandwidth, if known.

    Raises
    ------
    SolverError
        ``K_eff`` is not symmetric positive definite (the banded Cholesky factor fails).
    """

    def __init__(
        self,
        integ: VehicleTrackIntegrator,
        row_dofs: IntArray,
        state_type: Callable[..., Any],
        perm: IntArray | None = None,
        bandwidth: int | None = None,
    ) -> None:
        from fetrack.kernels import mixed_step, vehicle_step

        self._ms = mixed_step
        self._vs = vehicle_step
        self._state_type = state_type
        self.integ = integ
        tr = integ.track
        n = tr.n
        self.n = n
        self.coef = newmark_coefficients(tr.parameters.beta, tr.parameters.gamma, tr.dt)
        self._m = csr_arrays(tr.mass)
        damping = tr.damping
        empty = (np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0))
        self._c = empty if damping is None else csr_arrays(damping)
        k_eff = sp.csr_matrix(tr.effective_matrix)
        if perm is None or bandwidth is None:
            perm, bandwidth = bandwidth_permutation(k_eff)
        self.bandwidth = int(bandwidth)
        band = BandedFactor(k_eff, perm)
        from fetrack.kernels.banded import band_to_profile

        diag, vals, ptr, first = band_to_profile(band.ab)
        # the factor in row-profile storage: half the band's entries (kernels/banded.py)
        self.factor = (diag, vals, ptr, first, band.perm)
        self.inverse_perm = np.empty_like(band.perm)
        self.inverse_perm[band.perm] = np.arange(n)
        self.rail_dofs = np.unique(np.asarray(row_dofs, dtype=np.int64))
        self.where = np.full(n, -1, dtype=np.int64)
        self.where[self.rail_dofs] = np.arange(self.rail_dofs.size)
        self.hertz_k = np.ascontiguousarray(integ.contact.stiffness, dtype=np.float64)
        self.incidence = np.ascontiguousarray(integ.vehicle.wheel_incidence, dtype=np.float64)
        w = self.incidence.shape[0]
        self._need = np.zeros(1 + 4 * w + 1, dtype=np.int64)
        self._empty_rows = (np.zeros(0, dtype=np.int64), np.zeros(0))
        self._chunk: tuple[FloatArray, IntArray, FloatArray, NDArray[np.bool_], FloatArray] | None
        self._chunk = None
        self._chunk_next = 0
        self._reset_columns()

    # ------------------------------------------------------------------ the column cache
    def _reset_columns(self) -> None:
        n_r = self.rail_dofs.size
        self.dof_slot = np.full(self.n, -1, dtype=np.int64)
        # every rail DOF's column kept (np.zeros maps pages only when they are written)
        self.columns = np.zeros((n_r, n_r))
        self.n_columns = 0

    @property
    def solves(self) -> int:
        """Columns solved so far."""
        return self.n_columns

    def _add_columns(self, dofs: IntArray) -> None:
        if np.any(self.where[dofs] < 0):
            raise SolverError("compiled vehicle step: a contact row uses a DOF off the rails")
        k0 = self.n_columns
        k1 = k0 + dofs.size
        out = np.empty((dofs.size, self.rail_dofs.size))
        self._vs.rail_columns(self.factor, self.inverse_perm, dofs, self.rail_dofs, out)
        self.columns[k0:k1] = out
        self.dof_slot[dofs] = np.arange(k0, k1)
        self.n_columns = k1

    def checkpoint_state(self) -> dict[str, Any]:
        """The solved columns (in their slots) and which DOF each belongs to."""
        k = self.n_columns
        owner = np.full(k, -1, dtype=np.int64)
        has = np.flatnonzero(self.dof_slot >= 0)
        owner[self.dof_slot[has]] = has
        return {"owner": owner, "columns": self.columns[:k].copy()}

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Take back what :meth:`checkpoint_state` saved."""
        self._reset_columns()
        owner = np.asarray(state["owner"], dtype=np.int64)
        k = owner.size
        self.columns[:k] = np.asarray(state["columns"], dtype=np.float64)
        self.dof_slot[owner] = np.arange(k)
        self.n_columns = k

    # ------------------------------------------------------------------ the step
    def _wheels(self, t1: float) -> tuple[IntArray, FloatArray, NDArray[np.bool_], FloatArray]:
        """The wheels' contact rows and irregularity at ``t1``, computed for
        :data:`WHEEL_CHUNK` steps at once (the step times follow ``t + Δt`` as the states'
        do; a time not in the chunk, e.g. after a restart, starts a new one)."""
        chunk = self._chunk
        k = self._chunk_next
        if chunk is None or k >= chunk[0].size or chunk[0][k] != t1:
            integ = self.integ
            chunk = wheel_rows_chunk(
                t1, integ.dt, integ.wheel_x, integ.contact_rows, integ.irregularity
            )
            self._chunk = chunk
            k = 0
        self._chunk_next = k + 1
        return chunk[1][k], chunk[2][k], chunk[3][k], chunk[4][k]

    def step(self, state: CoupledState) -> CoupledState:
        """Advance one step: :meth:`VehicleTrackIntegrator.step` for this model."""
        integ = self.integ
        ms = self._ms
        t1 = state.time + integ.dt
        tr = state.track
        f_t = np.array(integ.track_force(t1), dtype=np.float64)
        none_i, none_f = self._empty_rows
        rhs = ms.step_rhs(
            f_t,
            none_f,
            none_i,
            none_i,
            tr.displacement,
            tr.velocity,
            tr.acceleration,
            self._m,
            self._c,
            self.coef,
            np.empty(self.n),
        )
        q1, qd1 = integ.zhai.predict(state.vehicle)
        dofs, coef, active, irr = self._wheels(t1)
        ext_delta = irr - self.incidence @ q1
        w = dofs.shape[0]
        guess = np.ascontiguousarray(state.contact_force, dtype=np.float64)
        u1 = np.empty(self.n)
        force = np.empty(w)
        delta = np.empty(w)
        counts = np.zeros(1, dtype=np.int64)
        need = self._need
        if need.size < 1 + dofs.size:  # room for every DOF of every row (no bounds checks)
            need = self._need = np.zeros(1 + dofs.size, dtype=np.int64)
        for _ in range(2):
            status = self._vs.vehicle_track_step(
                rhs,
                self.factor,
                self.where,
                self.dof_slot,
                self.columns,
                dofs,
                coef,
                active,
                ext_delta,
                self.hertz_k,
                guess,
                u1,
                force,
                delta,
                counts,
                need,
            )
            if status != self._vs.STATUS_NEED_DOF_COLUMNS:
                break
            self._add_columns(need[1 : 1 + need[0]].copy())
        if status == self._vs.STATUS_CONTACT_FAILED:
            raise SolverError("wheel–rail contact: Newton did not converge in 60 iterations")
        if status != self._vs.STATUS_DONE:
            raise SolverError(f"compiled vehicle step: no progress at t = {t1:.6g} s")
        v1, a1 = ms.newmark_finish(u1, tr.displacement, tr.velocity, tr.acceleration, self.coef)
        tstate = NewmarkState(t1, u1, v1, a1)
        vstate = integ.zhai.correct(state.vehicle, q1, qd1, integ.vehicle_force(force))
        new: CoupledState = self._state_type(t1, tstate, vstate, force, delta, int(counts[0]))
        return new
