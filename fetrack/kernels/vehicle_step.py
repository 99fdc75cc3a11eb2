"""The track part of one step of a vehicle on a bonded (linear) track, compiled.

The same arithmetic as :meth:`fetrack.integrators.mixed.VehicleTrackIntegrator.step` between
the vehicle's prediction and its correction: the predictor ``u₀ = K_eff⁻¹ r̂`` (banded Cholesky,
:mod:`fetrack.kernels.banded`), the wheels' compliance ``A = N K_eff⁻¹ Nᵀ`` from the cached
columns of the rails' DOFs (their entries at the rails' DOFs only, as
:meth:`fetrack.integrators.columns.DofColumns.compliance`), the Hertz contact solve
(:func:`fetrack.kernels.mixed_step.hertz_solve`) and the update ``u = u₀ − K_eff⁻¹ Nᵀ F``, in one
call instead of some thirty numpy calls. Its reference is that numpy step:
``tests/test_compiled_vehicle_step.py`` runs both on the same cases and compares the histories.

A column not yet solved is left to the caller: :func:`vehicle_track_step` then returns
:data:`STATUS_NEED_DOF_COLUMNS` before any work, the caller solves them and calls again.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from fetrack.kernels._numba import JIT
from fetrack.kernels.banded import profile_solve_into
from fetrack.kernels.mixed_step import (
    STATUS_CONTACT_FAILED,
    STATUS_DONE,
    STATUS_NEED_DOF_COLUMNS,
    hertz_solve,
)

__all__ = [
    "STATUS_CONTACT_FAILED",
    "STATUS_DONE",
    "STATUS_NEED_DOF_COLUMNS",
    "vehicle_track_step",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@numba.njit(**JIT)
def vehicle_track_step(
    rhs: FloatArray,
    factor: tuple[FloatArray, FloatArray, IntArray, IntArray, IntArray],
    where: IntArray,
    dof_slot: IntArray,
    columns: FloatArray,
    dofs: IntArray,
    coef: FloatArray,
    active: BoolArray,
    ext_delta: FloatArray,
    hertz_k: FloatArray,
    guess: FloatArray,
    u1: FloatArray,
    force: FloatArray,
    delta: FloatArray,
    counts: IntArray,
    need: IntArray,
) -> int:  # pragma: no cover - compiled
    """One step of the track under the wheels' contact forces.

    Parameters
    ----------
    rhs
        ``(n,)`` the Newmark effective right-hand side at ``t_{n+1}``, N.
    factor
        ``(diag, vals, ptr, first, perm)``: the Cholesky factor of ``K_eff`` in row-profile
        storage and its permutation (:func:`fetrack.kernels.banded.profile_solve_into`).
    where
        ``(n,)`` each DOF's index among the rails' DOFs (``-1``: not a rail DOF).
    dof_slot
        ``(n,)`` the row of ``columns`` holding a DOF's column (``-1``: not solved yet).
    columns
        ``(capacity, n_r)`` ``K_eff⁻¹ e_d`` at the rails' DOFs, one row per solved DOF ``d``.
    dofs, coef, active
        ``(w, q)`` the wheels' contact rows (DOFs and weights) and ``(w,)`` the wheels on the
        modelled track (the others ride on a rigid rail: zero row).
    ext_delta
        ``(w,)`` ``r(x) − B q`` (the irregularity less the predicted wheel heights), m.
    hertz_k, guess
        ``(w,)`` Hertz constants (N/m^1.5) and the previous step's forces (N).
    u1, force, delta
        Outputs: ``(n,)`` displacement at ``t_{n+1}`` (m), ``(w,)`` contact forces (N) and
        compressions (m).
    counts
        Output: ``counts[0]`` the Hertz Newton iterations.
    need
        Output on :data:`STATUS_NEED_DOF_COLUMNS`: ``need[0]`` DOFs ``need[1:]`` lack a column.

    Returns
    -------
    int
        :data:`STATUS_DONE`, :data:`STATUS_NEED_DOF_COLUMNS` or :data:`STATUS_CONTACT_FAILED`.
    """
    n = rhs.size
    w = dofs.shape[0]
    nq = dofs.shape[1]
    n_need = 0
    for j in range(w):
        if not active[j]:
            continue
        for q in range(nq):
            if coef[j, q] != 0.0:
                d = dofs[j, q]
                if dof_slot[d] < 0:
                    dup = False
                    for t in range(n_need):
                        if need[1 + t] == d:
                            dup = True
                    if not dup:
                        need[1 + n_need] = d
                        n_need += 1
    if n_need:
        need[0] = n_need
        return STATUS_NEED_DOF_COLUMNS
    y0 = np.empty(n)
    work = np.empty(n)
    diag, vals, ptr, first, perm = factor
    profile_solve_into(diag, vals, ptr, first, perm, rhs, y0, work, 0)
    # δ₀ = N u₀ + r − B q and A = N K_eff⁻¹ Nᵀ: the columns of wheel jj's DOFs read at the
    # rail DOFs of wheel j (zero rows and columns for a wheel off the track, as in numpy)
    d0 = np.zeros(w)
    comp = np.zeros((w, w))
    for j in range(w):
        s = 0.0
        if active[j]:
            for q in range(nq):
                s += coef[j, q] * y0[dofs[j, q]]
        d0[j] = s + ext_delta[j]
    for jj in range(w):
        if not active[jj]:
            continue
        for q2 in range(nq):
            c2 = coef[jj, q2]
            if c2 == 0.0:
                continue
            col = columns[dof_slot[dofs[jj, q2]]]
            for j in range(w):
                if not active[j]:
                    continue
                s = 0.0
                for q in range(nq):
                    c = coef[j, q]
                    if c != 0.0:
                        s += c * col[where[dofs[j, q]]]
                comp[j, jj] += c2 * s
    its = hertz_solve(d0, comp, hertz_k, guess, force, delta, 1e-10, 60)
    if its < 0:
        return STATUS_CONTACT_FAILED
    counts[0] = its
    load = np.zeros(n)
    for j in range(w):
        if not active[j]:
            continue
        for q in range(nq):
            load[dofs[j, q]] += coef[j, q] * force[j]
    profile_solve_into(diag, vals, ptr, first, perm, load, u1, work, 0)
    for i in range(n):
        u1[i] = y0[i] - u1[i]
    return STATUS_DONE


@numba.njit(**JIT)
def rail_columns(
    factor: tuple[FloatArray, FloatArray, IntArray, IntArray, IntArray],
    inverse_perm: IntArray,
    dofs: IntArray,
    rail_dofs: IntArray,
    out: FloatArray,
) -> None:  # pragma: no cover - compiled
    """``out[k] = (K_eff⁻¹ e_{dofs[k]})[rail_dofs]`` ``(len(dofs), len(rail_dofs))``: the
    columns of single DOFs against the factor (``factor`` as for :func:`vehicle_track_step`,
    ``inverse_perm[perm[k]] = k``), kept at the rails' DOFs only."""
    diag, vals, ptr, first, perm = factor
    n = perm.size
    e = np.zeros(n)
    x = np.empty(n)
    work = np.empty(n)
    for k in range(dofs.size):
        e[dofs[k]] = 1.0
        profile_solve_into(diag, vals, ptr, first, perm, e, x, work, inverse_perm[dofs[k]])
        e[dofs[k]] = 0.0
        for i in range(rail_dofs.size):
            out[k, i] = x[rail_dofs[i]]
