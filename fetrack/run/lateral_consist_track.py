"""A consist of 35-DOF lateral cars on the flexible track: ``N`` cars, couplers, the rails.

The cars and their gaps are :class:`~fetrack.vehicle.lateral_consist.LateralConsist`'s block
system (tight-lock couplers and inter-vehicle dampers between neighbouring carbodies),
integrated by Zhai's explicit scheme as one ``35 N``-DOF vehicle; each car ``j`` runs on its
own :class:`~fetrack.vehicle.lateral_dynamics.RigidTrackCar` (curvature and cant at its
centre, ``x0 + V t + car_x[j]``; gravity, centrifugal force and the curve's prestress of its
suspension), and each gap's deflection is measured in the track frame at the coupling point:
``G q + d₀`` with ``d₀ = (0, 0, φ_t,i − φ_t,i+1, 0, (κ_i + κ_{i+1}) e)`` (the cars' frames turn
by ``κ e`` each from their centres to the coupling point, and roll with their own cant;
:mod:`fetrack.vehicle.lateral_consist` for one curve). Its force
``−Gᵀ k (G q + d₀)`` is part of ``−K q`` except for the constant ``−Gᵀ (k ⊙ d₀)``, which joins
the prestress.

The wheels and the rails are :mod:`fetrack.run.lateral_track`'s (one car): per wheel the
rails' lateral and vertical displacement and twist at the wheel, the force and the moment
about the rail axis on the rails, Newmark for the track and, per step, Newton on the ``24 N``
rail loads ``R = Φ(m₀ + A R, ṁ₀ + c A R)``. What differs is the cost, which a train of eight
cars on a long track needs (benchmarks/RESULTS.md, seed 002):

- the Jacobian of the Newton closure is ``I − B A`` with ``B`` block diagonal (a wheelset's
  loads depend on its own rails' measures only; :func:`fetrack.kernels.wheel_rail.
  contact_jacobian`): twelve evaluations of the law per wheelset instead of ``24 N + 1``
  evaluations of the whole train's;
- the law is compiled (``compiled=True``; the numpy law of
  :func:`fetrack.vehicle.wheel_rail.wheel_rail_forces` with ``compiled=False``, the reference);
- the compliance ``A`` comes from windowed columns of ``K_eff⁻¹``
  (:class:`~fetrack.run.rail_window.RailWindowColumns`) and the two back-substitutions of a
  step use a banded Cholesky factor of ``K_eff`` when its bandwidth allows
  (:class:`~fetrack.integrators.compiled_step.BandedFactor`).

The static start solves the consist and the track under its static stiffness together, by
Newton with a finite-difference Jacobian coloured by cars (car ``i`` and car ``i + 3`` are
perturbed together: a car's forces depend on its neighbours' coordinates through the
couplers, on farther cars' only through the rails, by ``exp(−5 m / 0.5 m)``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from fetrack.blas import single_threaded_openblas
from fetrack.errors import SolverError
from fetrack.integrators.columns import DofColumns
from fetrack.integrators.compiled_step import MAX_BANDWIDTH, BandedFactor, bandwidth_permutation
from fetrack.integrators.newmark import Newmark
from fetrack.integrators.zhai import CsrOperator, Zhai
from fetrack.kernels.wheel_rail import contact_jacobian, contact_loads
from fetrack.model.model import Model
from fetrack.run.lateral_track import (
    RAIL_HEAD_HEIGHT,
    LateralState,
    rail_dofs,
    rail_head_forces,
    rail_rows,
)
from fetrack.run.rail_window import RailWindowColumns
from fetrack.vehicle.lateral_car import N_DOF, WHEELSETS
from fetrack.vehicle.lateral_consist import LateralConsist
from fetrack.vehicle.lateral_dynamics import FREE_DOFS, WHEELSET_DOFS, RigidTrackCar
from fetrack.vehicle.wheel_rail import WheelRailForces

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = ["LateralConsistTrack"]

SIDES = np.array([1.0, -1.0])
_FD = 1e-9  # forward-difference step of the numpy law's Jacobian (the kernel's), m or rad


@dataclass(frozen=True)
class _Contact:
    forces: WheelRailForces
    load: FloatArray  # (m, 2, 3)
    jac: FloatArray | None  # (m, 6, 6)


def _coupled_groups(compliance: FloatArray, m: int, link_tol: float) -> list[IntArray]:
    """The unknowns of each run of wheelsets (front to rear) linked by compliance above
    ``link_tol`` of its largest entry: the blocks of the Newton system (with windowed columns,
    a bogie or two bogies of neighbouring cars; the static compliance links farther wheelsets
    by less, which the Newton iteration, its residual exact, does not need)."""
    block = np.abs(compliance.reshape(m, 6, m, 6)).max(axis=(1, 3))
    linked = block > link_tol * float(block.max())
    rows = np.arange(6 * m).reshape(m, 6)
    out, start = [], 0
    for w in range(m - 1):
        if not linked[start : w + 1, w + 1 :].any():
            out.append(rows[start : w + 1].ravel())
            start = w + 1
    out.append(rows[start:].ravel())
    return out


class LateralConsistTrack:
    """``N`` lateral cars with couplers on a linear track (module docstring).

    Parameters
    ----------
    model
        The track model (two rails ``left``/``right``).
    consist
        The cars and gaps.
    runs
        ``(N,)`` each car's curve, cant and external force (same table, speed and friction).
    newmark
        The track's Newmark integrator at the step ``dt``.
    track_force
        ``t -> (n_t,)`` track load without the wheels, N.
    x0
        Position of car 0's centre at ``t = 0``, m (the consist moves at the runs' speed).
    head_height, rail_centres
        ``e`` and the rails' centre distance, m.
    compiled
        The compiled contact law (else the numpy reference).
    window_tol
        Relative size of the compliance entries the windowed columns leave out; ``None``: whole
        columns (:class:`~fetrack.integrators.columns.DofColumns`, a short track's reference).
    """

    def __init__(
        self,
        model: Model,
        consist: LateralConsist,
        runs: Sequence[RigidTrackCar],
        newmark: Newmark,
        track_force: Callable[[float], FloatArray],
        x0: float,
        head_height: float = RAIL_HEAD_HEIGHT,
        rail_centres: float = 1.5,
        *,
        compiled: bool = True,
        window_tol: float | None = 1e-12,
    ) -> None:
        if len(runs) != consist.n_cars:
            raise ValueError(f"{len(runs)} runs for {consist.n_cars} cars")
        first = runs[0]
        for r in runs:
            if r.table is not first.table or r.speed != first.speed:
                raise ValueError("the cars of a consist share one contact table and speed")
        self.model = model
        self.consist = consist
        self.track = newmark
        self.track_force = track_force
        self.x0 = float(x0)
        self.e = float(head_height)
        self.half_centres = 0.5 * float(rail_centres)
        self.compiled = bool(compiled)
        n_cars = consist.n_cars
        self.n_wheelsets = 4 * n_cars
        self.ws_dofs = np.concatenate([WHEELSET_DOFS + N_DOF * j for j in range(n_cars)])
        self.zhai = Zhai(
            consist.mass_diagonal,
            CsrOperator(sp.csr_matrix(consist.stiffness)),
            CsrOperator(sp.csr_matrix(consist.damping)),
            newmark.dt,
        )
        self._solve: Callable[[FloatArray], FloatArray] = newmark.solve_effective
        perm, bw = bandwidth_permutation(newmark.effective_matrix)
        if bw <= MAX_BANDWIDTH:
            self._solve = BandedFactor(newmark.effective_matrix, perm).solve
        self.windowed = window_tol is not None
        if window_tol is not None:
            self.columns: RailWindowColumns | DofColumns = RailWindowColumns(
                model, self._solve, newmark.n, window_tol
            )
        else:
            rows = rail_dofs(model)
            self.columns = DofColumns(self._solve, newmark.n, len(rows), rows=rows)
        p = newmark.parameters
        self._rate = p.gamma / (p.beta * newmark.dt)
        ws_x = first.car.body_x[list(WHEELSETS)]
        self._wheel_offset = np.concatenate([consist.car_x[j] + ws_x for j in range(n_cars)])
        tab = first.table
        self._tab = np.ascontiguousarray(
            np.column_stack([tab.roll, tab.height, tab.eta, tab.radius, tab.angle])
        )
        self._y0 = float(tab.y[0])
        self._h = float((tab.y[-1] - tab.y[0]) / (tab.y.size - 1))
        if not np.allclose(np.diff(tab.y), self._h, rtol=1e-9, atol=0.0):
            raise ValueError("the compiled contact law needs a uniformly spaced table")
        self.runs: tuple[RigidTrackCar, ...] = ()
        self._rows_memo: tuple[float, IntArray, FloatArray] | None = None
        self.set_runs(runs)

    # -- the cars' curves
    def set_runs(self, runs: Sequence[RigidTrackCar]) -> None:
        """Take each car at its own curvature and cant (the same cars, table and speed)."""
        cs = self.consist
        self.runs = tuple(runs)
        pre = np.zeros(cs.mass_diagonal.size)
        for j, r in enumerate(self.runs):
            s = cs.car_slice(j)
            pre[s] = r.car.stiffness @ r.car.straight_line(r.curvature) + r.body_forces()
        kk = np.asarray(cs.coupler.stiffness)
        for i, g in enumerate(cs.coupler_rows):
            a, b = self.runs[i], self.runs[i + 1]
            d0 = np.zeros(5)
            d0[2] = a.track_roll - b.track_roll
            d0[4] = (a.curvature + b.curvature) * cs.coupler.end_distance
            pre -= g.T @ (kk * d0)
        self._prestress = pre
        self._kappa = np.repeat([r.curvature for r in self.runs], 4).astype(np.float64)
        r = self.runs[0]
        tab = r.table
        mu = -1.0 if r.friction is None else float(r.friction)
        self._consts = np.array(
            [
                tab.nominal_radius,
                tab.hertz,
                tab.f11,
                tab.f22,
                tab.reference_load,
                mu,
                r.speed,
                self.e,
                self.half_centres,
            ]
        )

    @property
    def dt(self) -> float:
        """Time step, s."""
        return self.track.dt

    @property
    def speed(self) -> float:
        """m/s."""
        return self.runs[0].speed

    @property
    def weight(self) -> float:
        """The consist's weight, N."""
        return sum(r.car.total_mass * r.gravity for r in self.runs)

    def car_x(self, t: float) -> FloatArray:
        """``(N,)`` the cars' centres at ``t``, m."""
        return self.x0 + self.speed * t + self.consist.car_x

    def wheel_x(self, t: float) -> FloatArray:
        """``(4 N,)`` wheelset positions at ``t``, m (front to rear)."""
        return self.x0 + self.speed * t + self._wheel_offset

    # -- the contact law on the rails' measures
    def _flat_rows(self, t: float) -> tuple[IntArray, FloatArray]:
        # the step's rows again for its observation (the same time): kept
        if self._rows_memo is not None and self._rows_memo[0] == t:
            return self._rows_memo[1], self._rows_memo[2]
        dofs, coef = rail_rows(self.model, self.wheel_x(t))
        m = 6 * self.n_wheelsets
        dofs, coef = dofs.reshape(m, 4), coef.reshape(m, 4)
        self._rows_memo = (t, dofs, coef)
        return dofs, coef

    def _law_numpy(
        self, ws: FloatArray, wv: FloatArray, meas: FloatArray, rate: FloatArray
    ) -> tuple[WheelRailForces, FloatArray]:
        return rail_head_forces(
            self.runs[0], self._kappa, self.e, self.half_centres, ws, wv, meas, rate
        )

    def contact(
        self,
        q: FloatArray,
        qd: FloatArray,
        meas: FloatArray,
        rate: FloatArray,
        rate_factor: float | None = None,
    ) -> _Contact:
        """The wheel forces on the cars and the loads ``(4 N, 2, 3)`` on the rails' measures
        for the consist's ``(q, q̇)`` and the measures and rates ``(4 N, 2, 3)``; with
        ``rate_factor`` also the blocks ``(4 N, 6, 6)`` of the loads' Jacobian along measures
        that move their rates by ``rate_factor`` per unit."""
        ws = np.ascontiguousarray(q[self.ws_dofs])
        wv = np.ascontiguousarray(qd[self.ws_dofs])
        m = self.n_wheelsets
        if not self.compiled:
            f, load = self._law_numpy(ws, wv, meas, rate)
            if rate_factor is None:
                return _Contact(f, load, None)
            jac_np = np.empty((m, 6, 6))
            for j in range(6):
                mp, rp = meas.copy(), rate.copy()
                mp[:, j // 3, j % 3] += _FD
                rp[:, j // 3, j % 3] += rate_factor * _FD
                jac_np[:, :, j] = (self._law_numpy(ws, wv, mp, rp)[1] - load).reshape(m, 6) / _FD
            return _Contact(f, load, jac_np)
        out = np.empty((m, 6, 6))
        args = (self._tab, self._y0, self._h, self._consts, ws, wv, self._kappa)
        mm = np.ascontiguousarray(meas, dtype=np.float64)
        rr = np.ascontiguousarray(rate, dtype=np.float64)
        jac = None
        if rate_factor is None:
            status = contact_loads(*args, mm, rr, out)
        else:
            jac = np.empty((m, 6, 6))
            status = contact_jacobian(*args, mm, rr, float(rate_factor), out, jac)
        if status:
            # the numpy law raises the table's own message for this state
            self.runs[0].table.lookup(np.array([ws[status - 1, 0], 1e3]))
        forces = WheelRailForces(
            out[:, 4, :5].copy(), out[:, :2, 0].copy(), out[:, :2, 1].copy(),
            out[:, :2, 2].copy(), out[:, :2, 3].copy(),
        )  # fmt: skip
        return _Contact(forces, out[:, 5, :].reshape(m, 2, 3).copy(), jac)

    def solve_contact(
        self,
        q: FloatArray,
        qd: FloatArray,
        meas0: FloatArray,
        rate0: FloatArray,
        compliance: FloatArray,
        rate_factor: float,
        guess: FloatArray,
        tol: float = 1e-9,
        max_iter: int = 30,
        link_tol: float = 1e-10,
    ) -> tuple[FloatArray, WheelRailForces, int]:
        """Newton on ``R = Φ(m₀ + A R, ṁ₀ + c A R)`` (``R`` ``(24 N,)``, module docstring);
        converged when every load's residual is below ``tol`` of the consist's weight; the
        Jacobian leaves out the links between wheelsets below ``link_tol`` of the compliance
        (:func:`_coupled_groups`)."""
        m = self.n_wheelsets
        scale = self.weight
        shape = (m, 2, 3)
        eye = np.eye(6 * m)

        def evaluate(rr: FloatArray) -> tuple[_Contact, FloatArray, float]:
            dm = (compliance @ rr).reshape(shape)
            c = self.contact(q, qd, meas0 + dm, rate0 + rate_factor * dm, rate_factor)
            g = rr - c.load.ravel()
            return c, g, float(np.max(np.abs(g)))

        groups = _coupled_groups(compliance, m, link_tol)
        rr = guess.copy()
        c, g, norm = evaluate(rr)
        for it in range(max_iter):
            if norm <= tol * scale:
                return rr, c.forces, it
            assert c.jac is not None
            ba = np.einsum("wij,wjk->wik", c.jac, compliance.reshape(m, 6, 6 * m))
            jac = eye - ba.reshape(6 * m, 6 * m)
            step = np.empty_like(g)
            for rows in groups:  # the wheelsets that see each other through the rails
                step[rows] = np.linalg.solve(jac[np.ix_(rows, rows)], g[rows])
            # halve the step while the residual grows: the table is piecewise linear and
            # S1002's contact point jumps between two of its nodes, where a full Newton step
            # can cycle
            lam = 1.0
            while True:
                trial = rr - lam * step
                ct, gt, nt = evaluate(trial)
                if nt < norm or lam < 1.0 / 64.0:
                    break
                lam *= 0.5
            rr, c, g, norm = trial, ct, gt, nt
        raise SolverError(
            f"lateral wheel–rail contact of {self.consist.n_cars} cars: Newton did not converge "
            f"in {max_iter} iterations"
        )

    def _compliance(self, dofs: IntArray, coef: FloatArray) -> FloatArray:
        if isinstance(self.columns, RailWindowColumns):
            return self.columns.compliance(dofs, coef)
        return self.columns.compliance(dofs, coef, np.ones(dofs.shape[0], dtype=bool))

    def _measures(self, dofs: IntArray, coef: FloatArray, u: FloatArray) -> FloatArray:
        return np.einsum("wq,wq->w", coef, u[dofs]).reshape(self.n_wheelsets, 2, 3)

    def _load(self, dofs: IntArray, coef: FloatArray, rr: FloatArray) -> FloatArray:
        weights = (coef * rr[:, None]).ravel()
        out = np.bincount(dofs.ravel(), weights=weights, minlength=self.track.n)
        return np.asarray(out, dtype=np.float64)

    def car_force(self, wheels: WheelRailForces) -> FloatArray:
        """``(35 N,)`` external force on the cars: gravity, centrifugal, the curve's prestress
        of the suspensions and the couplers, and the wheel forces."""
        f = self._prestress.copy()
        f[self.ws_dofs] += wheels.generalised
        return f

    # -- start and steps
    def _static_guess(self) -> FloatArray:
        """Each car's equilibrium on the rigid track (cars alike on one curve solved once)."""
        done: dict[tuple[float, float], FloatArray] = {}
        parts = []
        for r in self.runs:
            key = (r.curvature, r.track_roll)
            if r.external is not None or key not in done:
                q = r.static_equilibrium()
                if r.external is not None:
                    parts.append(q)
                    continue
                done[key] = q
            parts.append(done[key])
        return np.concatenate(parts)

    def static_start(
        self, stiffness_solve: Callable[[FloatArray], FloatArray], t0: float = 0.0
    ) -> LateralState:
        """The consist standing (rolling at its speed, at rest) on the track under its static
        stiffness (``stiffness_solve``: ``K_t⁻¹``), and the track in that equilibrium (OpenBLAS
        on one thread: its dense solves are small and many)."""
        with single_threaded_openblas():
            return self._static_start(stiffness_solve, t0)

    def _static_start(
        self, stiffness_solve: Callable[[FloatArray], FloatArray], t0: float
    ) -> LateralState:
        n, nw = self.track.n, 6 * self.n_wheelsets
        m = self.n_wheelsets
        dofs, coef = self._flat_rows(t0)
        nt = sp.csc_matrix(
            (coef.ravel(), (dofs.ravel(), np.repeat(np.arange(nw), 4))), shape=(n, nw)
        )
        sol = stiffness_solve(np.column_stack([self.track_force(t0), nt.toarray()]))
        ug, g = sol[:, 0], sol[:, 1:]
        compliance = np.asarray(nt.T @ g)
        meas_g = np.asarray(nt.T @ ug).reshape(m, 2, 3)
        n_q = self.consist.mass_diagonal.size
        zero = np.zeros(n_q)
        still = np.zeros((m, 2, 3))
        q = self._static_guess()
        memo = {"r": self.contact(q, zero, meas_g, still).load.ravel()}
        sag = meas_g + (compliance @ memo["r"]).reshape(m, 2, 3)
        q[1::5] += float(np.mean(sag[..., 1]))
        free = np.concatenate([FREE_DOFS + N_DOF * j for j in range(self.consist.n_cars)])
        k_cs = self.consist.stiffness

        def contact(qq: FloatArray) -> tuple[FloatArray, WheelRailForces]:
            rr, f, _ = self.solve_contact(
                qq, zero, meas_g, still, compliance, 0.0, memo["r"], tol=1e-12, link_tol=1e-6
            )
            memo["r"] = rr
            return rr, f

        def residual(u: FloatArray) -> FloatArray:
            qq = q.copy()
            qq[free] = u
            _, f = contact(qq)
            return np.asarray((-k_cs @ qq + self.car_force(f))[free] / self.weight)

        u = q[free].copy()
        r0 = residual(u)
        n_cars, per = self.consist.n_cars, FREE_DOFS.size
        colours = min(n_cars, 3)
        car_of = np.repeat(np.arange(n_cars), per)
        for _ in range(40):
            if float(np.max(np.abs(r0))) <= 1e-10:
                break
            jac = np.zeros((u.size, u.size))
            for colour in range(colours):
                cars = np.arange(colour, n_cars, colours)
                owner = np.full(n_cars, -1)
                for i in cars:  # at most one perturbed car within ±1 of any car
                    owner[max(i - 1, 0) : i + 2] = i
                row_owner = owner[car_of]
                for j in range(per):
                    up = u.copy()
                    up[cars * per + j] += 1e-8
                    d = (residual(up) - r0) / 1e-8
                    for i in cars:
                        rows = row_owner == i
                        jac[rows, i * per + j] = d[rows]
            du = np.linalg.solve(jac, -r0)
            lam = min(1.0, 1e-3 / max(float(np.max(np.abs(du))), 1e-300))
            while True:
                trial = residual(u + lam * du)
                if np.linalg.norm(trial) < np.linalg.norm(r0) or lam < 1e-4:
                    break
                lam *= 0.5
            u, r0 = u + lam * du, trial
        if float(np.max(np.abs(r0))) > 1e-8:
            raise SolverError(
                f"static consist of {n_cars} cars on the track did not converge: residual "
                f"{float(np.max(np.abs(r0))):.3g} of its weight"
            )
        q[free] = u
        rr, f = contact(q)
        u_t = ug + g @ rr
        tstate = self.track.init(u_t, np.zeros(n), self.track_force(t0) + nt @ rr, t0)
        cstate = self.zhai.init(q, zero, self.car_force(f), t0)
        return LateralState(t0, tstate, cstate, rr.reshape(m, 2, 3), f, 0)

    def step(self, state: LateralState) -> LateralState:
        """Advance one step (:mod:`fetrack.run.lateral_track`'s scheme)."""
        t1 = state.time + self.dt
        q1, qd1 = self.zhai.predict(state.car)
        dofs, coef = self._flat_rows(t1)
        rhs = self.track.effective_rhs(state.track, self.track_force(t1))
        u0 = self._solve(rhs)
        compliance = self._compliance(dofs, coef)
        v_const = self.track.velocity_offset(state.track)
        meas0 = self._measures(dofs, coef, u0)
        rate0 = self._measures(dofs, coef, v_const) + self._rate * meas0
        rr, f, its = self.solve_contact(
            q1, qd1, meas0, rate0, compliance, self._rate, state.rail_force.ravel()
        )
        u1 = u0 + self._solve(self._load(dofs, coef, rr))
        tstate = self.track.finish(state.track, u1, t1)
        cstate = self.zhai.correct(state.car, q1, qd1, self.car_force(f))
        return LateralState(t1, tstate, cstate, rr.reshape(self.n_wheelsets, 2, 3), f, its)

    def rail_measures(self, state: LateralState) -> FloatArray:
        """``(4 N, 2, 3)`` the rails' lateral and vertical displacement (m) and twist (rad)
        under the wheels."""
        dofs, coef = self._flat_rows(state.time)
        return self._measures(dofs, coef, state.track.displacement)
