"""The 35-DOF car on a rigid track: equations of motion, statics, hunting, steady curving.

Equations in the track-following frame of a curve of constant curvature ``κ`` and cant angle
``φ_t`` (the track plane's roll; a positive cant on a left-hand curve lowers the left rail,
``φ_t = −asin(h/s)``)::

    M q̈ = −K (q − q_ref(κ)) − C q̇ + f_body + Σ_w F_wr(q_w, q̇_w)

- ``q_ref``: the car's bodies on the tangent at the car centre
  (:meth:`fetrack.vehicle.lateral_car.LateralCar.straight_line`): on a curve the suspension is
  deflected by the track's curvature.
- ``f_body``: gravity and the centrifugal force of each body in the track frame,
  ``F_y = m (−g sin φ_t − V² κ cos φ_t)``, ``F_z = m (−g cos φ_t + V² κ sin φ_t)``; the two
  lateral terms cancel at the balance speed ``V_b = √(g R tan |φ_t|)``.
- ``F_wr``: the wheel–rail forces of :func:`fetrack.vehicle.wheel_rail.wheel_rail_forces`.

The frame's yaw rate ``V κ`` (the gyroscopic and the Coriolis terms) and the variation of ``κ``
along the car are left out: the model is for the body of a constant-radius curve and for
tangent track; clothoids are passed quasi-statically by changing ``κ`` and ``φ_t``.

A wheelset's spin perturbation is a free coordinate (no suspension moment about the axle): it
has no static position, so :meth:`RigidTrackCar.static_equilibrium` keeps it at 0 and the
linearised state matrix (:meth:`RigidTrackCar.state_matrix`) drops it (only its rate remains,
damped by the longitudinal creep).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, root

from fetrack.materials import GRAVITY
from fetrack.vehicle.lateral_car import N_DOF, PITCH, WHEELSETS, LateralCar, Z
from fetrack.vehicle.wheel_rail import WheelRailForces, WheelRailTable, wheel_rail_forces

FloatArray = NDArray[np.float64]

__all__ = [
    "FREE_DOFS",
    "WHEELSET_DOFS",
    "RigidTrackCar",
    "SafetyIndices",
    "cant_angle",
    "safety_indices",
]

#: ``(4, 5)`` the car's coordinates of each wheelset.
WHEELSET_DOFS = np.array([5 * w + d for w in WHEELSETS for d in range(5)]).reshape(4, 5)
#: The wheelsets' spin perturbations (no static position).
SPIN_DOFS = WHEELSET_DOFS[:, PITCH]
#: Every other coordinate: the unknowns of a static solve.
FREE_DOFS = np.setdiff1d(np.arange(N_DOF), SPIN_DOFS)


def cant_angle(cant: float, curvature: float, rail_centres: float = 1.5) -> float:
    """Track-plane roll ``φ_t`` (rad) of a cant ``h`` (m, outer rail over inner) on a curve of
    curvature ``κ`` (1/m; + left): ``−sign(κ) asin(h / s)``, 0 on tangent track."""
    if not (0.0 <= cant < rail_centres):
        raise ValueError(f"cant = {cant!r} m must be in [0, {rail_centres}) (rail centres)")
    if curvature == 0.0:
        if cant != 0.0:
            raise ValueError("a cant on tangent track (curvature 0)")
        return 0.0
    return -math.copysign(math.asin(cant / rail_centres), curvature)


@dataclass(frozen=True, eq=False)
class RigidTrackCar:
    """A :class:`~fetrack.vehicle.lateral_car.LateralCar` running on a rigid track.

    Attributes
    ----------
    car
        The car.
    table
        Wheel–rail contact of its wheelsets (all four alike).
    speed
        ``V``, m/s (> 0).
    curvature
        ``κ``, 1/m (+ a left-hand curve).
    track_roll
        ``φ_t``, rad (:func:`cant_angle`).
    friction
        μ, or ``None`` for Kalker's linear law without saturation.
    gravity
        m/s².
    external
        ``(35,)`` a constant external force on the car (e.g. a cross-wind on the carbody's
        ``y``), N and N·m, or ``None``.
    """

    car: LateralCar
    table: WheelRailTable
    speed: float
    curvature: float = 0.0
    track_roll: float = 0.0
    friction: float | None = 0.3
    gravity: float = GRAVITY
    external: FloatArray | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and self.speed > 0.0):
            raise ValueError(f"RigidTrackCar.speed = {self.speed!r} m/s must be > 0")

    def at_speed(self, speed: float) -> RigidTrackCar:
        """The same car at another speed (m/s)."""
        return replace(self, speed=float(speed))

    def body_forces(self) -> FloatArray:
        """``(35,)`` gravity, centrifugal and external forces in the track frame, N."""
        m = self.car.mass_diagonal
        c, s = math.cos(self.track_roll), math.sin(self.track_roll)
        v2k = self.speed**2 * self.curvature
        f = np.zeros(N_DOF)
        f[0::5] = m[0::5] * (-self.gravity * s - v2k * c)
        f[Z::5] = m[Z::5] * (-self.gravity * c + v2k * s)
        if self.external is not None:
            f += self.external
        return f

    def contact(self, q: FloatArray, qd: FloatArray) -> WheelRailForces:
        """Wheel–rail forces at the state ``(q, q̇)`` (each ``(35,)``)."""
        return wheel_rail_forces(
            self.table,
            q[WHEELSET_DOFS],
            qd[WHEELSET_DOFS],
            self.speed,
            self.curvature,
            self.friction,
        )

    def forces(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """``(35,)`` the right-hand side ``M q̈`` at ``(q, q̇)``, N and N·m."""
        car = self.car
        f = -car.stiffness @ (q - car.straight_line(self.curvature)) - car.damping @ qd
        f += self.body_forces()
        f[WHEELSET_DOFS] += self.contact(q, qd).generalised
        return f

    def rhs(self, t: float, x: FloatArray) -> FloatArray:
        """``ẋ`` of the state ``x = (q, q̇)`` (70,), for an ODE solver."""
        q, qd = x[:N_DOF], x[N_DOF:]
        return np.concatenate([qd, self.forces(q, qd) / self.car.mass_diagonal])

    def _initial_guess(self) -> FloatArray:
        """The vertical sag of a linearised car (Hertz springs at the static wheel load) under
        the vertical body forces; the lateral plane starts centred."""
        load = self.car.total_mass * self.gravity / 8.0
        kc = 1.5 * self.table.hertz ** (2.0 / 3.0) * load ** (1.0 / 3.0)
        s = self.table.half_contact_distance
        k = self.car.stiffness.copy()
        for w in WHEELSETS:
            k[5 * w + Z, 5 * w + Z] += 2.0 * kc
            k[5 * w + 2, 5 * w + 2] += 2.0 * kc * s * s
        vertical = np.array([i for i in FREE_DOFS if i % 5 in (Z, PITCH)])
        q = np.zeros(N_DOF)
        f = self.body_forces()
        q[vertical] = np.linalg.solve(k[np.ix_(vertical, vertical)], f[vertical])
        return q

    def straight(self) -> FloatArray:
        """The unstressed configuration on this track (``q_ref``)."""
        return self.car.straight_line(self.curvature)

    def static_equilibrium(self, q0: FloatArray | None = None) -> FloatArray:
        """``(35,)`` the steady state ``q`` at rest (``q̇ = 0``) at this speed (a quasi-static
        curving solution on a curve), wheelset spin perturbations 0.

        Raises
        ------
        RuntimeError
            If the solver does not converge.
        """
        q = self._initial_guess() if q0 is None else np.array(q0, dtype=np.float64)
        zero = np.zeros(N_DOF)
        scale = self.car.total_mass * self.gravity

        def residual(u: FloatArray) -> FloatArray:
            qq = q.copy()
            qq[FREE_DOFS] = u
            return self.forces(qq, zero)[FREE_DOFS] / scale

        sol = root(residual, q[FREE_DOFS], method="hybr", options={"xtol": 1e-13})
        if not sol.success or float(np.max(np.abs(residual(sol.x)))) > 1e-9:
            raise RuntimeError(f"the car's static equilibrium did not converge: {sol.message}")
        q[FREE_DOFS] = sol.x
        return q

    def state_matrix(self, q: FloatArray | None = None, step: float = 1e-7) -> FloatArray:
        """``(66, 66)`` Jacobian of :meth:`rhs` at the rest state ``(q, 0)`` (central
        differences), on ``x = (q without the 4 wheelset spins, q̇)``."""
        q = self.static_equilibrium() if q is None else q
        x0 = np.concatenate([q, np.zeros(N_DOF)])
        keep = np.concatenate([FREE_DOFS, N_DOF + np.arange(N_DOF)])
        jac = np.zeros((keep.size, keep.size))
        for j, col in enumerate(keep):
            h = step * (1.0 if col < N_DOF else 1e2)
            xp, xm = x0.copy(), x0.copy()
            xp[col] += h
            xm[col] -= h
            jac[:, j] = (self.rhs(0.0, xp) - self.rhs(0.0, xm))[keep] / (2.0 * h)
        return jac

    def largest_real_part(self, q: FloatArray | None = None) -> float:
        """The largest real part of the linearised eigenvalues at rest, 1/s (> 0: hunting)."""
        return float(np.max(np.linalg.eigvals(self.state_matrix(q)).real))

    def critical_speed(self, v_min: float, v_max: float, n_scan: int = 12) -> float:
        """The lowest speed (m/s) in ``[v_min, v_max]`` at which the linearised car on tangent
        track becomes unstable (scan, then Brent's method).

        Raises
        ------
        ValueError
            If the car is unstable at ``v_min`` or stable up to ``v_max``.
        """
        q = self.static_equilibrium()  # on tangent track the rest state is speed-independent

        def re(v: float) -> float:
            return self.at_speed(v).largest_real_part(q)

        grid = np.linspace(v_min, v_max, n_scan)
        vals = [re(float(v)) for v in grid]
        if vals[0] > 0.0:
            raise ValueError(f"the car is already unstable at v_min = {v_min:g} m/s")
        for j in range(1, grid.size):
            if vals[j] > 0.0:
                return float(brentq(re, grid[j - 1], grid[j], xtol=1e-6))
        raise ValueError(f"the car is stable up to v_max = {v_max:g} m/s")


@dataclass(frozen=True)
class SafetyIndices:
    """Running-safety quotients of one instant.

    Attributes
    ----------
    derailment
        ``(4, 2)`` ``L/V = |Q| / P`` per wheel (left, right); ``inf`` for a lifted wheel.
    unloading
        ``(4,)`` ``ΔV/V = |P_L − P_R| / (P_L + P_R)`` per wheelset (seed 002 eq. 11).
    axle_lateral
        ``(4,)`` the wheelset's net lateral track force ``|Q_L + Q_R|``, N.
    """

    derailment: FloatArray
    unloading: FloatArray
    axle_lateral: FloatArray


def safety_indices(forces: WheelRailForces) -> SafetyIndices:
    """L/V, ΔV/V and the axle's lateral force from the wheel–rail forces."""
    p, qy = forces.vertical, forces.lateral
    with np.errstate(divide="ignore", invalid="ignore"):
        lv = np.where(p > 0.0, np.abs(qy) / np.where(p > 0.0, p, 1.0), np.inf)
    total = p.sum(axis=1)
    dv = np.abs(p[:, 0] - p[:, 1]) / total
    return SafetyIndices(lv, dv, np.abs(qy.sum(axis=1)))
