"""The 35-DOF lateral car on the flexible track: wheel–rail forces on 3D rail beams.

The car (:mod:`fetrack.vehicle.lateral_car`, Zhai's explicit scheme) runs on the case's two
rails (``left``, ``right``: 3D beams, lateral bending and, with ``J > 0``, torsion, on pads
with vertical, lateral and rotational stiffness, over sleepers and ballast as the case builds
them; Newmark). Per wheel three *rail measures* are interpolated from the rail's nodal DOFs at
the wheel's ``x``: the lateral displacement (Hermite on ``uy, rz``), the vertical one
(Hermite on ``uz, ry``) and the twist (linear on ``rx``). The running surface sits ``e``
above the rail's beam axis and the contact ``Δy`` beside the rail's centre line, so the
contact point of the rail moves by::

    u_y,head = u_y − e θ,        u_z,head = u_z + Δy θ

and, by virtual work, the force ``(F_y, F_z)`` of the wheel on the rail loads the rail's
measures with ``(F_y, F_z, Δy F_z − e F_y)``: the lateral and vertical force and the moment
about the rail axis. The wheel–rail law is :func:`fetrack.vehicle.wheel_rail.wheel_rail_forces`
with the rails' motion: the wheelset's shift relative to the mean of its two rails' heads
enters the contact table (a gauge change between the two rails is not in the geometry), each
wheel's normal approach is measured from its own rail's head, and the creepages use the
velocities relative to it.

Per step ``t_n → t_{n+1}`` (as the vertical coupling of :mod:`fetrack.integrators.mixed`):
the car predicts ``q_{n+1}, q̇_{n+1}`` (no force needed); the track's measures are affine in
the rail forces ``R`` (``m = m₀ + A R``, ``ṁ = ṁ₀ + γ/(β Δt) A R``, ``A`` the dynamic
compliance at the measures); ``R = Φ(m(R), ṁ(R))`` is solved by Newton (a finite-difference
Jacobian of the ``3w`` unknowns); the track is updated with ``Nᵀ R`` and the car corrected
with the wheel forces. The static start solves the car and the track (its static stiffness)
together.

The FE track is straight; a curve acts on the car through its curvature and cant (the frame of
:mod:`fetrack.vehicle.lateral_dynamics`; at R = 7000 m the rails' own curvature is negligible
for their bending).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from fetrack.elements.beam3d import hermite_lateral, hermite_vertical, linear_axial
from fetrack.elements.dofs import Dof, global_dof
from fetrack.errors import SolverError
from fetrack.integrators.columns import DofColumns
from fetrack.integrators.newmark import Newmark, NewmarkState
from fetrack.integrators.zhai import CsrOperator, Zhai, ZhaiState
from fetrack.model.model import Model
from fetrack.vehicle.lateral_car import N_DOF, WHEELSETS
from fetrack.vehicle.lateral_dynamics import FREE_DOFS, WHEELSET_DOFS, RigidTrackCar
from fetrack.vehicle.wheel_rail import WheelRailForces, wheel_rail_forces

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = ["RAIL_HEAD_HEIGHT", "LateralCarTrack", "LateralState", "rail_rows"]

RAIL_HEAD_HEIGHT = 0.091
"""``e``: running surface above the beam axis of a 60E1 rail, m (172 mm rail, neutral axis
80.9 mm above the foot, EN 13674-1; the shear centre is taken at the neutral axis: assumed)."""

RAILS = ("left", "right")


def rail_rows(model: Model, x: FloatArray) -> tuple[IntArray, FloatArray]:
    """Rows of the rail measures of wheels at ``x``.

    Parameters
    ----------
    model
        A model with rails ``left`` and ``right``.
    x
        ``(m,)`` wheelset positions along the track, m (each wheelset has a wheel on each rail).

    Returns
    -------
    dofs, coef
        ``(m, 2, 3, 4)`` reduced DOFs and weights: wheelset, rail (left, right), measure
        (lateral, vertical, twist), term; removed DOFs have weight 0.
    """
    dofmap = model.track()[1].dofmap
    m = x.size
    dofs = np.zeros((m, 2, 3, 4), dtype=np.int64)
    coef = np.zeros((m, 2, 3, 4))
    for r, name in enumerate(RAILS):
        line = model.rail(name)
        if np.any(x < line.x[0]) or np.any(x > line.x[-1]):
            raise ValueError(
                f"a wheel at x = {float(np.min(x)):.6g} … {float(np.max(x)):.6g} m is off rail "
                f"'{name}' [{line.x[0]}, {line.x[-1]}] m"
            )
        elem = np.clip(np.searchsorted(line.x, x, side="right") - 1, 0, line.x.size - 2)
        length = line.x[elem + 1] - line.x[elem]
        xi = np.clip((x - line.x[elem]) / length, 0.0, 1.0)
        n1, n2 = line.nodes[elem], line.nodes[elem + 1]
        parts = (
            (hermite_lateral(xi, length), (Dof.UY, Dof.RZ, Dof.UY, Dof.RZ)),
            (hermite_vertical(xi, length), (Dof.UZ, Dof.RY, Dof.UZ, Dof.RY)),
            (np.column_stack([linear_axial(xi), np.zeros((m, 2))]), (Dof.RX, Dof.RX)),
        )
        for k, (c, comps) in enumerate(parts):
            nodes = (n1, n1, n2, n2) if len(comps) == 4 else (n1, n2)
            full = np.column_stack(
                [global_dof(nd, cp) for nd, cp in zip(nodes, comps, strict=True)]
            )
            red = dofmap.to_free(full)
            cc = c[:, : full.shape[1]]
            dofs[:, r, k, : full.shape[1]] = np.where(red >= 0, red, 0)
            coef[:, r, k, : full.shape[1]] = np.where(red >= 0, cc, 0.0)
    return dofs, coef


def rail_dofs(model: Model) -> IntArray:
    """Every reduced DOF of the two rails' nodes a row can use."""
    dofmap = model.track()[1].dofmap
    comps = (Dof.UY, Dof.UZ, Dof.RX, Dof.RY, Dof.RZ)
    out = []
    for name in RAILS:
        nodes = model.rail(name).nodes
        red = dofmap.to_free(np.concatenate([global_dof(nodes, c) for c in comps]))
        out.append(red[red >= 0])
    return np.unique(np.concatenate(out))


def rail_head_forces(
    run: RigidTrackCar,
    curvature: float | FloatArray,
    e: float,
    half_centres: float,
    ws: FloatArray,
    wv: FloatArray,
    meas: FloatArray,
    rate: FloatArray,
) -> tuple[WheelRailForces, FloatArray]:
    """Wheel forces and the loads ``(w, 2, 3)`` on the rails' measures (lateral, vertical,
    roll at the rail's axis) for wheelset states ``ws``, ``wv`` ``(w, ·)`` and the measures and
    rates ``(w, 2, 3)``: the rail head sits ``e`` (m) above the axis, the contact ``dy`` (m)
    off the rail's centre line (lagged: the rigid table's offset); ``run`` holds the contact
    table, speed and friction, ``curvature`` (1/m) per wheelset or one value."""
    sides = np.array([1.0, -1.0])
    eta = run.table.lookup(ws[:, 0])[2]
    dy = ws[:, 0:1] + eta - sides * half_centres
    head = np.stack([meas[..., 0] - e * meas[..., 2], meas[..., 1] + dy * meas[..., 2]], axis=-1)
    head_v = np.stack([rate[..., 0] - e * rate[..., 2], rate[..., 1] + dy * rate[..., 2]], axis=-1)
    f = wheel_rail_forces(
        run.table, ws, wv, run.speed, curvature, run.friction, rail=head, rail_rate=head_v
    )
    load = np.stack([-f.lateral, -f.vertical, -dy * f.vertical + e * f.lateral], axis=-1)
    return f, load


@dataclass(frozen=True)
class LateralState:
    """State of the coupled car and track at ``time``.

    ``rail_force`` ``(4, 2, 3)``: the wheels' loads on the rail measures (lateral N, vertical
    N, moment N·m; + along the track axes); ``wheels``: the wheel–rail forces on the car.
    """

    time: float
    track: NewmarkState
    car: ZhaiState
    rail_force: FloatArray
    wheels: WheelRailForces
    iterations: int = 0


class LateralCarTrack:
    """The lateral car coupled to a linear track (module docstring).

    Parameters
    ----------
    model
        The track model (two rails ``left``/``right``).
    run
        The car, its contact table, speed, curvature and cant (a
        :class:`~fetrack.vehicle.lateral_dynamics.RigidTrackCar`).
    newmark
        The track's Newmark integrator at the step ``dt``.
    track_force
        ``t -> (n_t,)`` track load without the wheels, N.
    x0
        Position of the car's centre at ``t = 0``, m (it moves at ``run.speed``).
    head_height
        ``e``, m.
    rail_centres
        Distance of the rails' centre lines, m.
    """

    def __init__(
        self,
        model: Model,
        run: RigidTrackCar,
        newmark: Newmark,
        track_force: Callable[[float], FloatArray],
        x0: float,
        head_height: float = RAIL_HEAD_HEIGHT,
        rail_centres: float = 1.5,
    ) -> None:
        self.model = model
        self.run = run
        self.track = newmark
        self.track_force = track_force
        self.x0 = float(x0)
        self.e = float(head_height)
        self.half_centres = 0.5 * float(rail_centres)
        car = run.car
        self.zhai = Zhai(
            car.mass_diagonal,
            CsrOperator(sp.csr_matrix(car.stiffness)),
            CsrOperator(sp.csr_matrix(car.damping)),
            newmark.dt,
        )
        rows = rail_dofs(model)
        self.columns = DofColumns(newmark.solve_effective, newmark.n, len(rows), rows=rows)
        p = newmark.parameters
        self._rate = p.gamma / (p.beta * newmark.dt)
        self._prestress = car.stiffness @ car.straight_line(run.curvature) + run.body_forces()

    @property
    def dt(self) -> float:
        """Time step, s."""
        return self.track.dt

    def set_run(self, run: RigidTrackCar) -> None:
        """Take the car at another curvature and cant (the same car, table and speed): the
        curve's forces of the steps that follow."""
        car = run.car
        self.run = run
        self._prestress = car.stiffness @ car.straight_line(run.curvature) + run.body_forces()

    def wheel_x(self, t: float) -> FloatArray:
        """``(4,)`` wheelset positions at ``t``, m."""
        return self.x0 + self.run.speed * t + self.run.car.body_x[list(WHEELSETS)]

    # -- the contact law on the rails' measures
    def _flat_rows(self, t: float) -> tuple[IntArray, FloatArray]:
        dofs, coef = rail_rows(self.model, self.wheel_x(t))
        return dofs.reshape(24, 4), coef.reshape(24, 4)

    def wheel_forces(
        self, q: FloatArray, qd: FloatArray, meas: FloatArray, rate: FloatArray
    ) -> tuple[WheelRailForces, FloatArray]:
        """Wheel forces on the car and the loads ``(4, 2, 3)`` on the rail measures, for the
        car's ``(q, q̇)`` (35,) and the rails' measures and rates (each ``(4, 2, 3)``)."""
        r = self.run
        ws, wv = q[WHEELSET_DOFS], qd[WHEELSET_DOFS]
        return rail_head_forces(r, r.curvature, self.e, self.half_centres, ws, wv, meas, rate)

    def _solve_contact(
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
    ) -> tuple[FloatArray, WheelRailForces, int]:
        """Newton on ``R = Φ(m₀ + A R, ṁ₀ + c A R)``; ``R`` ``(24,)``."""
        scale = self.run.car.total_mass * self.run.gravity

        def residual(rr: FloatArray) -> tuple[FloatArray, WheelRailForces]:
            dm = (compliance @ rr).reshape(4, 2, 3)
            f, load = self.wheel_forces(q, qd, meas0 + dm, rate0 + rate_factor * dm)
            return rr - load.ravel(), f

        rr = guess.copy()
        for it in range(max_iter):
            g, f = residual(rr)
            if float(np.max(np.abs(g))) <= tol * scale:
                return rr, f, it
            jac = np.zeros((24, 24))
            for j in range(24):
                h = 1e-6 * max(abs(float(rr[j])), 1e3)
                rp = rr.copy()
                rp[j] += h
                jac[:, j] = (residual(rp)[0] - g) / h
            rr = rr - np.linalg.solve(jac, g)
        raise SolverError(f"lateral wheel–rail contact: Newton did not converge in {max_iter}")

    def _measures(self, dofs: IntArray, coef: FloatArray, u: FloatArray) -> FloatArray:
        return np.einsum("wq,wq->w", coef, u[dofs]).reshape(4, 2, 3)

    def _load(self, dofs: IntArray, coef: FloatArray, rr: FloatArray, n: int) -> FloatArray:
        out = np.zeros(n)
        np.add.at(out, dofs.ravel(), (coef * rr[:, None]).ravel())
        return out

    def car_force(self, wheels: WheelRailForces) -> FloatArray:
        """``(35,)`` external force on the car: gravity, centrifugal, the curve's prestress
        of the suspension, and the wheel forces."""
        f = self._prestress.copy()
        f[WHEELSET_DOFS] += wheels.generalised
        return f

    # -- start and steps
    def static_start(
        self, stiffness_solve: Callable[[FloatArray], FloatArray], t0: float = 0.0
    ) -> LateralState:
        """The car standing (rolling at its speed, at rest) on the track under its static
        stiffness (``stiffness_solve``: ``K_t⁻¹``), and the track state in that equilibrium."""
        n = self.track.n
        dofs, coef = self._flat_rows(t0)
        nt = np.zeros((n, 24))
        for j in range(24):
            np.add.at(nt[:, j], dofs[j], coef[j])
        sol = stiffness_solve(np.column_stack([self.track_force(t0), nt]))
        ug, g = sol[:, 0], sol[:, 1:]
        compliance = nt.T @ g
        meas_g = (nt.T @ ug).reshape(4, 2, 3)
        zero = np.zeros(N_DOF)
        still = np.zeros((4, 2, 3))
        q = self.run.static_equilibrium()
        weight = self.run.car.total_mass * self.run.gravity
        memo = {"r": self.wheel_forces(q, zero, meas_g, still)[1].ravel()}
        # start from the rigid-rail state lowered by the rails' sag under its wheel loads
        sag = meas_g + (compliance @ memo["r"]).reshape(4, 2, 3)
        q[1::5] += float(np.mean(sag[..., 1]))

        def contact(qq: FloatArray) -> tuple[FloatArray, WheelRailForces]:
            rr, f, _ = self._solve_contact(
                qq, zero, meas_g, still, compliance, 0.0, memo["r"], tol=1e-12
            )
            memo["r"] = rr
            return rr, f

        def residual(u: FloatArray) -> FloatArray:
            qq = q.copy()
            qq[FREE_DOFS] = u
            _, f = contact(qq)
            car = -self.run.car.stiffness @ qq + self.car_force(f)
            return np.asarray(car[FREE_DOFS] / weight, dtype=np.float64)

        # Newton with a finite-difference Jacobian of absolute steps: the coordinates span
        # 0 (a centred wheelset) to 0.4 m (the carbody's sag), relative steps would not do
        u = q[FREE_DOFS].copy()
        r0 = residual(u)
        for _ in range(40):
            if float(np.max(np.abs(r0))) <= 1e-10:
                break
            jac = np.empty((u.size, u.size))
            for j in range(u.size):
                up = u.copy()
                up[j] += 1e-8
                jac[:, j] = (residual(up) - r0) / 1e-8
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
                "static car on the track did not converge: residual "
                f"{float(np.max(np.abs(r0))):.3g} of the car's weight"
            )
        q[FREE_DOFS] = u
        rr, f = contact(q)
        u = ug + g @ rr
        tstate = self.track.init(u, np.zeros(n), self.track_force(t0) + nt @ rr, t0)
        cstate = self.zhai.init(q, zero, self.car_force(f), t0)
        return LateralState(t0, tstate, cstate, rr.reshape(4, 2, 3), f, 0)

    def step(self, state: LateralState) -> LateralState:
        """Advance one step (module docstring)."""
        t1 = state.time + self.dt
        q1, qd1 = self.zhai.predict(state.car)
        dofs, coef = self._flat_rows(t1)
        active = np.ones(24, dtype=bool)
        rhs = self.track.effective_rhs(state.track, self.track_force(t1))
        u0 = self.track.solve_effective(rhs)
        compliance = self.columns.compliance(dofs, coef, active)
        v_const = self.track.velocity_offset(state.track)
        meas0 = self._measures(dofs, coef, u0)
        rate0 = self._measures(dofs, coef, v_const) + self._rate * meas0
        rr, f, its = self._solve_contact(
            q1, qd1, meas0, rate0, compliance, self._rate, state.rail_force.ravel()
        )
        u1 = u0 + self.track.solve_effective(self._load(dofs, coef, rr, self.track.n))
        tstate = self.track.finish(state.track, u1, t1)
        cstate = self.zhai.correct(state.car, q1, qd1, self.car_force(f))
        return LateralState(t1, tstate, cstate, rr.reshape(4, 2, 3), f, its)

    def rail_measures(self, state: LateralState) -> FloatArray:
        """``(4, 2, 3)`` the rails' lateral and vertical displacement (m) and twist (rad)
        under the wheels."""
        dofs, coef = self._flat_rows(state.time)
        return self._measures(dofs, coef, state.track.displacement)
