"""A consist of 35-DOF lateral cars joined by tight-lock couplers and inter-vehicle dampers.

``N`` cars :class:`~fetrack.vehicle.lateral_car.LateralCar` in a row (car 0 in front), each with
its own 35 coordinates in the track-following frame at its own centre; the consist's
coordinates are the cars' one after the other, ``q = (q_0, …, q_{N−1})`` of size ``35 N``.
The car matrices sit on the diagonal of the block system; each gap between car ``i`` and car
``i + 1`` adds

- a **tight-lock coupler** at the coupling point, a distance ``e`` (``end_distance``) behind
  car ``i``'s centre and ahead of car ``i + 1``'s, at the height ``h`` above the rail: a
  spring–damper on the five relative motions ``d = (Δu_y, Δu_z, Δφ, Δθ, Δψ)`` of the two
  carbodies' ends (lateral and vertical displacement of the coupling point, relative roll,
  pitch and yaw). The longitudinal motion is not modelled (constant speed);
- **inter-vehicle dampers**: one lateral damper at the gap (at ``damper_height``) and two
  longitudinal dampers at ``±damper_half_spacing`` whose relative stroke
  ``−η Δψ + ζ Δθ`` damps the relative yaw (and pitch) of neighbouring carbodies.

Each element adds ``Gᵀ diag(k) G`` to ``K`` (``G``: the ``(5, 35 N)`` map from ``q`` to the
element's deflection) and likewise to ``C``; the coupling terms land in the off-diagonal
blocks of the neighbouring cars.

On a curve of curvature ``κ`` the deflection is measured in the track frame at the coupling
point. The lateral offsets of both ends from the centreline are the same (``κ e² / 2`` from each
car's tangent), but the track tangent turns by ``κ e`` between a car centre and the coupling
point, so two cars each on its own tangent (``q = q_ref``) are articulated by ``2 κ e``: the
coupler's yaw deflection is ``Δψ + 2 κ e``. A coupler with yaw stiffness therefore carries a
yaw moment in steady curving; the forces are internal (their sum over the consist is zero).

The consist on the flexible track is :mod:`fetrack.run.lateral_consist_track` (each car on its
own curve there: the constant deflection becomes ``(κ_i + κ_{i+1}) e`` in yaw and the cant
difference in roll).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from fetrack.vehicle.lateral_car import N_DOF, PITCH, ROLL, YAW, LateralCar, point_rows
from fetrack.vehicle.lateral_dynamics import FREE_DOFS, RigidTrackCar

FloatArray = NDArray[np.float64]

__all__ = [
    "COUPLER_DOFS",
    "CouplerParameters",
    "LateralConsist",
    "RigidTrackConsist",
    "tight_lock_coupler",
]

#: The coupler's five relative motions.
COUPLER_DOFS = ("y", "z", "roll", "pitch", "yaw")

ASSUMED = (
    "assumed: order of magnitude for a tight-lock (Scharfenberg-type) coupler with its draft "
    "gear and an inter-car damper of a high-speed EMU; no public data found"
)


@dataclass(frozen=True)
class CouplerParameters:
    """Numbers of one gap between two cars (SI units).

    Attributes
    ----------
    stiffness, damping
        ``(5,)`` of the coupler on ``(Δu_y, Δu_z, Δφ, Δθ, Δψ)``: N/m, N/m, N·m/rad, N·m/rad,
        N·m/rad (and N·s/m, N·m·s/rad).
    end_distance
        ``e``: from a car's centre to the coupling point, m (the cars' centres are ``2 e``
        apart).
    height
        The coupling point above the rail, m.
    lateral_damper
        Inter-vehicle lateral damper, N·s/m (one per gap).
    longitudinal_damper
        Each of the two longitudinal inter-vehicle dampers, N·s/m.
    damper_half_spacing, damper_height
        Lateral half-distance of the longitudinal dampers and the height of all inter-vehicle
        dampers above the rail, m.
    """

    stiffness: tuple[float, float, float, float, float]
    damping: tuple[float, float, float, float, float]
    end_distance: float
    height: float
    lateral_damper: float = 0.0
    longitudinal_damper: float = 0.0
    damper_half_spacing: float = 1.2
    damper_height: float = 3.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if f.name in ("stiffness", "damping") and len(values) != 5:
                raise ValueError(f"CouplerParameters.{f.name} = {value!r} needs 5 values")
            for v in values:
                if not math.isfinite(float(v)):
                    raise ValueError(f"CouplerParameters.{f.name} = {value!r} must be finite")
                if f.name != "height" and float(v) < 0.0:
                    raise ValueError(f"CouplerParameters.{f.name} = {value!r} must be >= 0")
        if not self.end_distance > 0.0:
            raise ValueError(
                f"CouplerParameters.end_distance = {self.end_distance!r} m must be > 0"
            )


def tight_lock_coupler(end_distance: float = 12.5) -> CouplerParameters:
    """A tight-lock coupler and inter-car dampers of a high-speed EMU (all values assumed).

    ===================== ============================ ==========================================
    quantity              value                        source
    ===================== ============================ ==========================================
    k_y, k_z              5e6 N/m                      assumed (:data:`ASSUMED`)
    k_roll, k_pitch       1e6 N·m/rad                  assumed
    k_yaw                 1e5 N·m/rad                  assumed: centring device, soft
    c (all five)          1e4 (N·s/m, N·m·s/rad)       assumed
    lateral damper        50e3 N·s/m                   assumed
    longitudinal dampers  2 × 100e3 N·s/m at ±1.2 m    assumed
    coupler height        1.0 m; dampers 3.0 m         assumed (Scharfenberg head ≈ 1 m)
    end distance          12.5 m (25 m car pitch)      CRH3 intermediate car ≈ 24.8 m + gap
    ===================== ============================ ==========================================
    """
    return CouplerParameters(
        stiffness=(5e6, 5e6, 1e6, 1e6, 1e5),
        damping=(1e4, 1e4, 1e4, 1e4, 1e4),
        end_distance=end_distance,
        height=1.0,
        lateral_damper=50e3,
        longitudinal_damper=100e3,
        damper_half_spacing=1.2,
        damper_height=3.0,
    )


def _end_rows(n_dof: int, car: int, xi: float, zeta: float) -> FloatArray:
    """``(5, n_dof)``: lateral and vertical displacement of a carbody point at ``(ξ, 0, ζ)``
    from the carbody's centre of gravity, and the carbody's roll, pitch, yaw (car ``car``)."""
    g = np.zeros((5, n_dof))
    o = N_DOF * car
    pts = point_rows(0, (xi, 0.0, zeta))
    g[0:2, o : o + N_DOF] = pts[1:3]
    for r, d in ((2, ROLL), (3, PITCH), (4, YAW)):
        g[r, o + d] = 1.0
    return g


@dataclass(frozen=True, eq=False)
class LateralConsist:
    """The block system of ``N`` cars and ``N − 1`` gaps (module docstring).

    Attributes
    ----------
    cars
        The cars, front to rear.
    coupler
        The gap's numbers (all gaps alike).
    mass_diagonal
        ``(35 N,)`` kg and kg·m².
    stiffness, damping
        ``(35 N, 35 N)``: the cars' matrices on the diagonal plus the gaps' terms.
    coupler_rows
        ``(N − 1, 5, 35 N)``: ``G`` of each coupler (car ``i``'s rear end minus car
        ``i + 1``'s front end).
    car_x
        ``(N,)`` position of each car's centre along the consist (0 for car 0, − behind), m.
    """

    cars: tuple[LateralCar, ...]
    coupler: CouplerParameters
    mass_diagonal: FloatArray
    stiffness: FloatArray
    damping: FloatArray
    coupler_rows: FloatArray
    car_x: FloatArray

    @classmethod
    def build(cls, cars: Sequence[LateralCar], coupler: CouplerParameters) -> LateralConsist:
        """Assemble the consist.

        Raises
        ------
        ValueError
            If there is no car.
        """
        if len(cars) < 1:
            raise ValueError(f"a consist needs at least 1 car, got {len(cars)}")
        n = len(cars) * N_DOF
        m = np.concatenate([c.mass_diagonal for c in cars])
        k = np.zeros((n, n))
        c = np.zeros((n, n))
        for j, car in enumerate(cars):
            s = slice(N_DOF * j, N_DOF * (j + 1))
            k[s, s] = car.stiffness
            c[s, s] = car.damping
        e = coupler.end_distance
        rows = np.zeros((max(len(cars) - 1, 0), 5, n))
        kk = np.asarray(coupler.stiffness)
        cc = np.asarray(coupler.damping)
        for i in range(len(cars) - 1):
            front_zc = cars[i].body_z[0]
            rear_zc = cars[i + 1].body_z[0]
            g = _end_rows(n, i, -e, coupler.height - front_zc)
            g -= _end_rows(n, i + 1, e, coupler.height - rear_zc)
            rows[i] = g
            k += g.T @ (kk[:, None] * g)
            c += g.T @ (cc[:, None] * g)
            # inter-vehicle dampers: lateral at the gap, longitudinal pair at ±η
            hd = coupler.damper_height
            gl = _end_rows(n, i, -e, hd - front_zc)[0] - _end_rows(n, i + 1, e, hd - rear_zc)[0]
            c += coupler.lateral_damper * np.outer(gl, gl)
            for eta in (coupler.damper_half_spacing, -coupler.damper_half_spacing):
                pa = point_rows(0, (-e, eta, hd - front_zc))[0]
                pb = point_rows(0, (e, eta, hd - rear_zc))[0]
                gx = np.zeros(n)
                gx[N_DOF * i : N_DOF * (i + 1)] += pa
                gx[N_DOF * (i + 1) : N_DOF * (i + 2)] -= pb
                c += coupler.longitudinal_damper * np.outer(gx, gx)
        car_x = -2.0 * e * np.arange(len(cars), dtype=np.float64)
        for arr in (m, k, c, rows, car_x):
            arr.flags.writeable = False
        return cls(tuple(cars), coupler, m, k, c, rows, car_x)

    @property
    def n_cars(self) -> int:
        """``N``."""
        return len(self.cars)

    def car_slice(self, j: int) -> slice:
        """The coordinates of car ``j`` in the consist's ``q``."""
        if not 0 <= j < self.n_cars:
            raise IndexError(f"car {j} is not in the consist of {self.n_cars} cars")
        return slice(N_DOF * j, N_DOF * (j + 1))

    def coupler_offset(self, curvature: float) -> FloatArray:
        """``(5,)`` the deflection of every coupler when both cars are at ``q = 0`` on a curve
        of ``curvature`` (1/m): the articulation ``2 κ e`` in yaw (module docstring)."""
        d = np.zeros(5)
        d[4] = 2.0 * curvature * self.coupler.end_distance
        return d

    def coupler_deflections(self, q: FloatArray, curvature: float = 0.0) -> FloatArray:
        """``(N − 1, 5)`` the couplers' deflections ``G q + d₀(κ)`` at ``q`` (``(35 N,)``)."""
        return np.asarray(self.coupler_rows @ q) + self.coupler_offset(curvature)

    def coupler_forces(
        self, q: FloatArray, qd: FloatArray | None = None, curvature: float = 0.0
    ) -> FloatArray:
        """``(N − 1, 5)`` the couplers' spring (and damper, with ``qd``) forces and moments on
        car ``i + 1``'s front end (minus them on car ``i``'s rear end), N and N·m."""
        f = self.coupler_deflections(q, curvature) * np.asarray(self.coupler.stiffness)
        if qd is not None:
            f = f + (self.coupler_rows @ qd) * np.asarray(self.coupler.damping)
        return np.asarray(f)

    def reference(self, curvature: float) -> FloatArray:
        """``(35 N,)`` every car on the tangent at its own centre."""
        return np.concatenate([c.straight_line(curvature) for c in self.cars])


@dataclass(frozen=True, eq=False)
class RigidTrackConsist:
    """A :class:`LateralConsist` on a rigid track: each car a
    :class:`~fetrack.vehicle.lateral_dynamics.RigidTrackCar` (same track, speed and contact
    table; its own external force), plus the gaps' forces.

    Attributes
    ----------
    consist
        The block system.
    runs
        ``(N,)`` the cars on the track, in the order of ``consist.cars``.
    """

    consist: LateralConsist
    runs: tuple[RigidTrackCar, ...]

    def __post_init__(self) -> None:
        if len(self.runs) != self.consist.n_cars:
            raise ValueError(f"{len(self.runs)} runs for {self.consist.n_cars} cars")
        kappas = {r.curvature for r in self.runs}
        if len(kappas) != 1:
            raise ValueError("the cars of a consist must run on the same curve")

    @property
    def curvature(self) -> float:
        """1/m."""
        return self.runs[0].curvature

    def forces(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """``(35 N,)`` ``M q̈`` at ``(q, q̇)``, N and N·m."""
        cs = self.consist
        f = np.concatenate(
            [r.forces(q[cs.car_slice(j)], qd[cs.car_slice(j)]) for j, r in enumerate(self.runs)]
        )
        # the gaps: the whole block system less the cars' own blocks (already in the runs)
        f -= cs.stiffness @ q + cs.damping @ qd
        for j, car in enumerate(cs.cars):
            s = cs.car_slice(j)
            f[s] += car.stiffness @ q[s] + car.damping @ qd[s]
        d0 = cs.coupler_offset(self.curvature) * np.asarray(cs.coupler.stiffness)
        for g in cs.coupler_rows:
            f -= g.T @ d0
        return f

    def rhs(self, t: float, x: FloatArray) -> FloatArray:
        """``ẋ`` of ``x = (q, q̇)`` (``70 N``,)."""
        n = self.consist.mass_diagonal.size
        q, qd = x[:n], x[n:]
        return np.concatenate([qd, self.forces(q, qd) / self.consist.mass_diagonal])

    def free_dofs(self) -> FloatArray:
        """Indices of the consist's coordinates without the wheelset spins."""
        return np.concatenate([FREE_DOFS + N_DOF * j for j in range(self.consist.n_cars)])

    def static_equilibrium(self) -> FloatArray:
        """``(35 N,)`` the steady state at rest (a quasi-static curving solution of the
        consist), starting from each car's own equilibrium.

        Raises
        ------
        RuntimeError
            If the solver does not converge.
        """
        q = np.concatenate([r.static_equilibrium() for r in self.runs])
        free = self.free_dofs()
        zero = np.zeros(q.size)
        scale = sum(c.total_mass for c in self.consist.cars) * self.runs[0].gravity

        def residual(u: FloatArray) -> FloatArray:
            qq = q.copy()
            qq[free] = u
            return self.forces(qq, zero)[free] / scale

        u = _newton(residual, q[free])
        q[free] = u
        return q

    def state_matrix(self, q: FloatArray | None = None, step: float = 1e-7) -> FloatArray:
        """Jacobian of :meth:`rhs` at ``(q, 0)`` on ``x = (q without the spins, q̇)``."""
        q = self.static_equilibrium() if q is None else q
        n = q.size
        x0 = np.concatenate([q, np.zeros(n)])
        keep = np.concatenate([self.free_dofs(), n + np.arange(n)])
        jac = np.zeros((keep.size, keep.size))
        for j, col in enumerate(keep):
            h = step * (1.0 if col < n else 1e2)
            xp, xm = x0.copy(), x0.copy()
            xp[col] += h
            xm[col] -= h
            jac[:, j] = (self.rhs(0.0, xp) - self.rhs(0.0, xm))[keep] / (2.0 * h)
        return jac


def _newton(
    residual: Callable[[FloatArray], FloatArray],
    u0: FloatArray,
    tol: float = 1e-10,
    max_iter: int = 40,
) -> FloatArray:
    """Newton's method with a central-difference Jacobian and step halving (the wheel–rail
    forces are smooth but strongly nonlinear in the wheelsets' shifts; a trust-region solver
    started from the uncoupled cars strays off the contact table).

    Raises
    ------
    RuntimeError
        If ``max |residual| ≤ tol`` is not reached.
    """
    u = np.array(u0, dtype=np.float64)
    r = residual(u)
    for _ in range(max_iter):
        if float(np.max(np.abs(r))) <= tol:
            return u
        jac = np.empty((r.size, u.size))
        for j in range(u.size):
            h = 1e-7 * max(1.0, abs(float(u[j])))
            up, um = u.copy(), u.copy()
            up[j] += h
            um[j] -= h
            jac[:, j] = (residual(up) - residual(um)) / (2.0 * h)
        du = np.linalg.solve(jac, -r)
        norm = float(np.max(np.abs(r)))
        step = 1.0
        while step > 1e-4:
            try:
                trial = u + step * du
                rt = residual(trial)
                if float(np.max(np.abs(rt))) < norm:
                    u, r = trial, rt
                    break
            except ValueError:  # off the contact table: a shorter step
                pass
            step *= 0.5
        else:
            break
    if float(np.max(np.abs(r))) <= tol:
        return u
    raise RuntimeError(
        f"the consist's static equilibrium did not converge (max residual "
        f"{float(np.max(np.abs(r))):.3g} of the weight)"
    )
