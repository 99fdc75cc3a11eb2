"""Mixed explicit/implicit integration of a vehicle on a track (docs/design.md §2).

Per step ``t_n → t_{n+1}``:

1. the vehicle (Zhai, explicit) predicts ``q_{n+1}``, ``q̇_{n+1}``: they need no force at
   ``t_{n+1}``, so the wheel heights ``z_w = B q_{n+1}`` are known;
2. the track (Newmark, implicit) is solved at ``t_{n+1}`` with the Hertz law evaluated with the
   track's own ``n+1`` displacement. Because the track is linear, its rail displacement at the
   contact points is affine in the contact forces ``F``: with one factorisation of the effective
   matrix, ``u = u₀ − G F`` where ``K_eff u₀ = r̂`` and ``K_eff G = Nᵀ`` (``N`` the Hermite
   interpolation rows of the contact points). The contact problem condenses to ``w`` unknowns,

       F = k_H max(δ₀ − A F, 0)^{3/2},   δ₀ = N u₀ + r(x_w) − z_w,   A = N G,

   solved exactly by Newton (``A`` is the track's dynamic compliance at the wheels). No
   iteration between the subsystems is needed and the forces are consistent with the ``n+1``
   state of both sides; a separating wheel gets exactly zero force;
3. the contact forces at ``t_{n+1}`` give the vehicle's accelerations.

Each step costs ``1 + w`` back-substitutions (one multi-right-hand-side call) and a ``w × w``
Newton solve. The number of Newton iterations of each step is reported.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from fetrack.errors import SolverError
from fetrack.integrators.columns import DofColumns
from fetrack.integrators.compiled_step import MAX_BANDWIDTH, bandwidth_permutation
from fetrack.integrators.compiled_vehicle_step import CompiledVehicleTrackStep
from fetrack.integrators.newmark import Newmark, NewmarkState
from fetrack.integrators.zhai import CsrOperator, Zhai, ZhaiState
from fetrack.vehicle.base import VehicleModel
from fetrack.vehicle.contact import HertzContact

FloatArray = NDArray[np.float64]

#: ``(x (w,)) -> (dofs (w, 4), coefficients (w, 4), on_track (w,) bool)``: contact rows.
ContactRows = Callable[[FloatArray], tuple[NDArray[np.int64], FloatArray, NDArray[np.bool_]]]


@dataclass(frozen=True)
class CoupledState:
    """State of the coupled system at ``time``.

    ``contact_force`` ``(w,)`` N (compression positive), ``compression`` ``(w,)`` m, and the
    Newton iterations of the contact solve of the step that produced the state.
    """

    time: float
    track: NewmarkState
    vehicle: ZhaiState
    contact_force: FloatArray
    compression: FloatArray
    iterations: int = 0


def solve_contact(
    delta0: FloatArray,
    compliance: FloatArray,
    contact: HertzContact,
    active: NDArray[np.bool_],
    guess: FloatArray,
    tol: float = 1e-10,
    max_iter: int = 60,
) -> tuple[FloatArray, FloatArray, int]:
    """Solve ``F = k_H max(δ₀ − A F, 0)^{3/2}`` for the active wheels.

    Parameters
    ----------
    delta0
        ``(w,)`` compression with zero contact force, m.
    compliance
        ``(w, w)`` ``A``, m/N (symmetric positive semi-definite).
    contact
        The Hertz law of the ``w`` wheels.
    active
        ``(w,)`` wheels on the track (the others get ``F = 0``).
    guess
        ``(w,)`` starting forces, N.

    Returns
    -------
    force, compression, iterations
        ``(w,)`` N, ``(w,)`` m and the Newton iterations used.

    Raises
    ------
    SolverError
        No convergence in ``max_iter`` iterations.
    """
    w = delta0.size
    force = np.where(active, np.maximum(guess, 0.0), 0.0)
    k = contact.stiffness
    scale = max(float(np.max(k * np.maximum(delta0, 0.0) ** 1.5, initial=0.0)), 1.0)
    for it in range(1, max_iter + 1):
        delta = delta0 - compliance @ force
        d = np.maximum(delta, 0.0)
        h = np.where(active, k * d * np.sqrt(d), 0.0)
        g = force - h
        if np.max(np.abs(g)) <= tol * scale:
            return force, delta, it - 1
        dh = np.where(active, 1.5 * k * np.sqrt(d), 0.0)
        jac = np.eye(w) + dh[:, None] * compliance
        step = np.linalg.solve(jac, -g)
        # backtracking keeps the forces non-negative and the residual decreasing
        lam, norm0 = 1.0, float(np.linalg.norm(g))
        while lam > 1e-6:
            trial = np.maximum(force + lam * step, 0.0)
            dt = np.maximum(delta0 - compliance @ trial, 0.0)
            gt = trial - np.where(active, k * dt * np.sqrt(dt), 0.0)
            if np.linalg.norm(gt) < norm0 or lam < 1e-3:
                break
            lam *= 0.5
        force = trial
    raise SolverError(f"wheel–rail contact: Newton did not converge in {max_iter} iterations")


class VehicleTrackIntegrator:
    """A vehicle (Zhai) coupled to a linear track (Newmark) through Hertz contacts.

    Parameters
    ----------
    track
        The track's Newmark integrator (its effective matrix factorised once).
    vehicle
        The vehicle; integrated with Zhai's scheme at the same ``dt``.
    contact
        Hertz law of each wheel.
    contact_rows
        Interpolation rows of the contact points on the reduced track DOFs at wheel positions;
        a wheel off the modelled track (``on_track`` false) gets no contact force (it hangs
        from its suspension; cases keep every wheel on the track, :mod:`fetrack.case.placement`).
    wheel_x
        ``t -> (w,)`` wheel positions along the track, m.
    irregularity
        ``(x (w,)) -> (w,)`` rail irregularity under the wheels, m (positive = bump).
    track_force
        ``t -> (n_track,)`` external load on the track (gravity, other loads), N.
    row_dofs
        Every track DOF a contact row can use (the rails' ``uz`` and ``ry``), or ``None``.
    compiled
        Step with :class:`~fetrack.integrators.compiled_vehicle_step.CompiledVehicleTrackStep`
        (the same step, its track arithmetic compiled, the track solved with a banded
        Cholesky factor): ``True`` (``ValueError`` without ``row_dofs``, ``SolverError`` when
        ``K_eff`` is not positive definite), ``False`` (numpy), or ``None``: compiled when
        ``row_dofs`` is given, the bandwidth of ``K_eff`` after reverse Cuthill–McKee is at
        most :data:`~fetrack.integrators.compiled_step.MAX_BANDWIDTH` and the banded factor
        exists.
    """

    def __init__(
        self,
        track: Newmark,
        vehicle: VehicleModel,
        contact: HertzContact,
        contact_rows: ContactRows,
        wheel_x: Callable[[float], FloatArray],
        irregularity: Callable[[FloatArray], FloatArray],
        track_force: Callable[[float], FloatArray],
        row_dofs: NDArray[np.int64] | None = None,
        compiled: bool | None = False,
    ) -> None:
        self.track = track
        self.vehicle = vehicle
        self.contact = contact
        self.contact_rows = contact_rows
        self.wheel_x = wheel_x
        self.irregularity = irregularity
        self.track_force = track_force
        self.zhai = Zhai(
            vehicle.mass_diagonal,
            CsrOperator(sp.csr_matrix(vehicle.stiffness)),
            CsrOperator(sp.csr_matrix(vehicle.damping)),
            track.dt,
        )
        self._B = np.asarray(vehicle.wheel_incidence, dtype=np.float64)
        # with the rows' DOFs known, keep every column a run visits (each solved once);
        # else the last 64 (those in use never dropped)
        self.columns = (
            DofColumns(track.solve_effective, track.n)
            if row_dofs is None
            else DofColumns(track.solve_effective, track.n, len(row_dofs), rows=row_dofs)
        )
        self.compiled_step = self._compiled_step(compiled, row_dofs)

    def _compiled_step(
        self, compiled: bool | None, row_dofs: NDArray[np.int64] | None
    ) -> CompiledVehicleTrackStep | None:
        """The compiled step as ``compiled`` asks (see the class parameters)."""
        if compiled is False:
            return None
        if row_dofs is None:
            if compiled:
                raise ValueError("the compiled step needs the contact rows' DOFs (row_dofs)")
            return None
        perm, bw = bandwidth_permutation(self.track.effective_matrix)
        if compiled is None and bw > MAX_BANDWIDTH:
            return None
        try:
            return CompiledVehicleTrackStep(self, row_dofs, CoupledState, perm, bw)
        except SolverError:
            if compiled:
                raise
            return None

    @property
    def dt(self) -> float:
        """Time step, s."""
        return self.track.dt

    def checkpoint_state(self) -> dict[str, Any]:
        """The wheels' cached columns (a resumed run must solve the same ones together), or
        the compiled step's."""
        if self.compiled_step is not None:
            return {"compiled": self.compiled_step.checkpoint_state()}
        return {"columns": self.columns.checkpoint_state()}

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Take back what :meth:`checkpoint_state` saved."""
        if ("compiled" in state) != (self.compiled_step is not None):
            raise ValueError(
                "checkpoint: written by the other step kernel (analysis.mixed_step); resume "
                "with the one that wrote it"
            )
        if self.compiled_step is not None:
            self.compiled_step.restore_checkpoint_state(state["compiled"])
            return
        self.columns.restore_checkpoint_state(state["columns"])

    def _rows_matrix(
        self, dofs: NDArray[np.int64], coef: FloatArray, active: NDArray[np.bool_]
    ) -> FloatArray:
        n, w = self.track.n, dofs.shape[0]
        nt = np.zeros((n, w))
        for j in np.flatnonzero(active):
            np.add.at(nt[:, j], dofs[j], coef[j])
        return nt

    def vehicle_force(self, contact_force: FloatArray) -> FloatArray:
        """Gravity plus ``Bᵀ F`` on the vehicle DOFs, N."""
        return self.vehicle.gravity_force + self._B.T @ contact_force

    def init(
        self, track_u: FloatArray, vehicle_q: FloatArray, contact_force: FloatArray, t0: float = 0.0
    ) -> CoupledState:
        """State at ``t0`` from displacements in equilibrium (velocities zero)."""
        x = self.wheel_x(t0)
        dofs, coef, active = self.contact_rows(x)
        nt = self._rows_matrix(dofs, coef, active)
        f_track = self.track_force(t0) - nt @ contact_force
        n = self.track.n
        tstate = self.track.init(track_u, np.zeros(n), f_track, t0)
        vstate = self.zhai.init(
            vehicle_q, np.zeros(self.vehicle.n_dofs), self.vehicle_force(contact_force), t0
        )
        rail = np.where(active, np.sum(coef * track_u[dofs], axis=1), 0.0)
        delta = rail + self.irregularity(x) - self._B @ vehicle_q
        return CoupledState(t0, tstate, vstate, np.asarray(contact_force, float), delta, 0)

    def step(self, state: CoupledState) -> CoupledState:
        """Advance one step (see the module docstring)."""
        if self.compiled_step is not None:
            return self.compiled_step.step(state)
        t1 = state.time + self.dt
        q1, qd1 = self.zhai.predict(state.vehicle)
        x = self.wheel_x(t1)
        dofs, coef, active = self.contact_rows(x)
        rhs = self.track.effective_rhs(state.track, self.track_force(t1))
        u0 = self.track.solve_effective(rhs)
        # Nᵀ K_eff⁻¹ N from the cached DOF columns' entries at the rows; the track's update
        # K_eff⁻¹ N F is a second back-substitution below, cheaper than forming the (n, w)
        # columns K_eff⁻¹ N for the 32 wheels of a train (seed 003: 16k DOFs, ~5x)
        compliance = self.columns.compliance(dofs, coef, active)
        rail0 = rows_dot(dofs, coef, active, u0)
        delta0 = rail0 + self.irregularity(x) - self._B @ q1
        # every wheel is in the contact law: off the modelled track its row, column and rail
        # displacement are zero, so it rides on a rigid rail there (as in the static start)
        force, delta, its = solve_contact(
            delta0, compliance, self.contact, np.ones_like(active), state.contact_force
        )
        load = np.zeros_like(rhs)
        np.add.at(
            load, dofs.ravel(), (np.where(active[:, None], coef, 0.0) * force[:, None]).ravel()
        )
        u1 = u0 - self.track.solve_effective(load)
        tstate = self.track.finish(state.track, u1, t1)
        vstate = self.zhai.correct(state.vehicle, q1, qd1, self.vehicle_force(force))
        return CoupledState(t1, tstate, vstate, force, delta, its)


def rows_dot(
    dofs: NDArray[np.int64], coef: FloatArray, active: NDArray[np.bool_], x: FloatArray
) -> FloatArray:
    """``Nᵀ x`` for the contact rows (``(w, q)`` DOFs and weights) without forming ``N``:
    ``(w,)`` for ``x`` ``(n,)``, ``(w, k)`` for ``x`` ``(n, k)``; zero on inactive rows."""
    vals = np.einsum("wq,wq...->w...", coef, x[dofs])
    mask = active.reshape((-1,) + (1,) * (vals.ndim - 1))
    return np.where(mask, vals, 0.0)


def static_vehicle_on_track(
    stiffness_solve: Callable[[FloatArray], FloatArray],
    track_load: FloatArray,
    vehicle: VehicleModel,
    contact: HertzContact,
    nt: FloatArray,
    irregularity: FloatArray,
    active: NDArray[np.bool_],
    q0: FloatArray,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Static equilibrium of a vehicle standing on a linear track.

    Solves ``K_t u = f_t − N F``, ``K_v q = f_g + Bᵀ F``, ``F = k_H max(N u + r − B q, 0)^{3/2}``
    by Newton on the vehicle DOFs with the contact forces condensed exactly (as in a step).

    Parameters
    ----------
    stiffness_solve
        ``rhs (n,) or (n, k) -> K_t⁻¹ rhs`` (a factorised track stiffness).
    track_load
        ``(n,)`` track load without the wheels, N.
    nt
        ``(n, w)`` contact rows ``Nᵀ``.
    irregularity
        ``(w,)`` rail irregularity under the wheels, m.
    active
        ``(w,)`` wheels on the track.
    q0
        ``(n_v,)`` starting vehicle displacements (e.g. the rigid-rail equilibrium).

    Returns
    -------
    u, q, force
        Track displacements ``(n,)``, vehicle displacements ``(n_v,)``, contact forces ``(w,)``.
    """
    sol = stiffness_solve(np.column_stack([track_load, nt]))
    ug, g = sol[:, 0], sol[:, 1:]
    compliance = nt.T @ g
    rail_g = nt.T @ ug
    B = np.asarray(vehicle.wheel_incidence, dtype=np.float64)
    K = np.asarray(vehicle.stiffness, dtype=np.float64)
    q = np.array(q0, dtype=np.float64)
    force = np.asarray(vehicle.static_wheel_loads, dtype=np.float64).copy()
    weight = max(abs(float(np.sum(vehicle.gravity_force))), 1.0)
    for _ in range(max_iter):
        delta0 = rail_g + irregularity - B @ q
        # the inner contact solve is held tighter than the outer equilibrium tolerance
        force, delta, _ = solve_contact(
            delta0,
            compliance,
            contact,
            np.ones(active.size, dtype=bool),
            force,
            tol=1e-3 * tol,
        )
        residual = K @ q - vehicle.gravity_force - B.T @ force
        if np.max(np.abs(residual)) <= tol * weight:
            return ug - g @ force, q, force
        dh = 1.5 * contact.stiffness * np.sqrt(np.maximum(delta, 0.0))
        # dF/dq = −(I + D A)⁻¹ D B
        dfdq = -np.linalg.solve(np.eye(dh.size) + dh[:, None] * compliance, dh[:, None] * B)
        jac = K - B.T @ dfdq
        q = q - np.linalg.solve(jac, residual)
    raise SolverError(
        f"static vehicle–track equilibrium: Newton did not converge in {max_iter} iterations"
    )
