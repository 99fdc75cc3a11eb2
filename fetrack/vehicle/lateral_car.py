"""A full railway car with lateral DOFs: carbody, two bogies, four wheelsets, 35 DOFs.

Seven rigid bodies — the carbody (``c``), the front and rear bogie frames (``b1``, ``b2``) and
the wheelsets ``w1 … w4`` (front to rear) — each with five coordinates
``(y, z, roll, pitch, yaw)``, the longitudinal one being left out (constant speed): the
35-DOF car of seed 002's vehicle model (its six per body less the longitudinal one, as in
Zhai's vehicle–track model). Axes and rotations as in :mod:`fetrack.vehicle.base` (x forward,
y left, z up; roll about +x lifts the left side, pitch about +y lowers the front, yaw about +z
turns the nose left). A wheelset's "pitch" is the perturbation of its spin angle; the axle
bearings pass no moment about the axle, so the suspension does not see it, only the
longitudinal creep forces do.

Small rotations: a point of a body at ``(ξ, η, ζ)`` from its centre of gravity moves by::

    u_x = ζ θ − η ψ,      u_y = y − ζ φ + ξ ψ,      u_z = z + η φ − ξ θ

Suspension elements are zero-length linear springs with parallel viscous dampers in the three
track directions, between a point of one body and the same point of another (their
coordinates in the car's reference configuration, so every element is at its free length when
``q = 0``): per axle box the primary ``(k_px, k_py, k_pz)``, per air spring the secondary
``(k_sx, k_sy, k_sz)`` (its lateral damper included in ``c_sy``), an anti-roll bar per bogie
(a torsion spring on the roll difference of bogie and carbody), and two longitudinal yaw
dampers per bogie. Each element adds ``Gᵀ diag(k) G`` to ``K`` with ``G`` the ``(3, 35)``
map from ``q`` to its elongation, and likewise to ``C``. Nonlinear dampers and bump stops
(seed 002 §2.1) are not modelled: the suspension is linear.

The wheel–rail forces (:mod:`fetrack.vehicle.wheel_rail`) and the equations of motion on a
rigid, possibly curved and canted track are in :mod:`fetrack.vehicle.lateral_dynamics`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "BODIES",
    "BODY_DOFS",
    "N_DOF",
    "WHEELSETS",
    "LateralCar",
    "LateralCarParameters",
]

BODIES = ("carbody", "bogie1", "bogie2", "wheelset1", "wheelset2", "wheelset3", "wheelset4")
BODY_DOFS = ("y", "z", "roll", "pitch", "yaw")
N_DOF = len(BODIES) * len(BODY_DOFS)
#: Body indices of the wheelsets, front to rear.
WHEELSETS = (3, 4, 5, 6)
Y, Z, ROLL, PITCH, YAW = range(5)


@dataclass(frozen=True)
class LateralCarParameters:
    """Numbers of a 35-DOF car (SI units; stiffness and damping per element).

    Attributes
    ----------
    carbody_mass, bogie_mass, wheelset_mass
        kg.
    carbody_inertia, bogie_inertia, wheelset_inertia
        ``(I_xx, I_yy, I_zz)`` about roll, pitch (for the wheelset: spin) and yaw, kg·m².
    carbody_height, bogie_height
        Centre-of-gravity heights above the top of the rail, m.
    wheel_radius
        Nominal rolling radius ``r₀`` (the wheelset's centre height), m.
    bogie_half_distance
        Half the distance between the bogie centres, m.
    half_wheelbase
        Half the bogie wheelbase, m.
    primary_half_spacing
        Lateral half-distance of the axle boxes, m (the primary springs sit at axle height).
    primary_stiffness, primary_damping
        ``(x, y, z)`` per axle box: N/m and N·s/m.
    secondary_half_spacing, secondary_height
        Lateral half-distance of the air springs and their height above the rail, m.
    secondary_stiffness, secondary_damping
        ``(x, y, z)`` per air spring (the lateral dampers in ``y``): N/m and N·s/m.
    anti_roll_stiffness
        Per bogie, N·m/rad.
    yaw_damper, yaw_damper_half_spacing, yaw_damper_height
        Per yaw damper (two per bogie, longitudinal): N·s/m; lateral half-distance and height
        above the rail, m.
    """

    carbody_mass: float
    carbody_inertia: tuple[float, float, float]
    carbody_height: float
    bogie_mass: float
    bogie_inertia: tuple[float, float, float]
    bogie_height: float
    wheelset_mass: float
    wheelset_inertia: tuple[float, float, float]
    wheel_radius: float
    bogie_half_distance: float
    half_wheelbase: float
    primary_half_spacing: float
    primary_stiffness: tuple[float, float, float]
    primary_damping: tuple[float, float, float]
    secondary_half_spacing: float
    secondary_height: float
    secondary_stiffness: tuple[float, float, float]
    secondary_damping: tuple[float, float, float]
    anti_roll_stiffness: float = 0.0
    yaw_damper: float = 0.0
    yaw_damper_half_spacing: float = 1.3
    yaw_damper_height: float = 0.6

    def __post_init__(self) -> None:
        positive = {
            "carbody_mass",
            "bogie_mass",
            "wheelset_mass",
            "wheel_radius",
            "bogie_half_distance",
            "half_wheelbase",
            "primary_half_spacing",
            "secondary_half_spacing",
            "yaw_damper_half_spacing",
        }
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if f.name.endswith("inertia") and len(values) != 3:
                raise ValueError(f"LateralCarParameters.{f.name} = {value!r} needs 3 values")
            for v in values:
                v = float(v)
                if not math.isfinite(v):
                    raise ValueError(f"LateralCarParameters.{f.name} = {value!r} must be finite")
                must_be_positive = f.name in positive or f.name.endswith("inertia")
                if must_be_positive and not v > 0.0:
                    raise ValueError(f"LateralCarParameters.{f.name} = {value!r} must be > 0")
                if not must_be_positive and not f.name.endswith("height") and v < 0.0:
                    raise ValueError(f"LateralCarParameters.{f.name} = {value!r} must be >= 0")
        if self.half_wheelbase >= self.bogie_half_distance:
            raise ValueError(
                f"LateralCarParameters.half_wheelbase = {self.half_wheelbase!r} m must be less "
                f"than bogie_half_distance = {self.bogie_half_distance!r} m"
            )


def point_rows(body: int, offset: tuple[float, float, float]) -> FloatArray:
    """``(3, 35)`` map from ``q`` to the ``(x, y, z)`` displacement of a point of ``body``.

    Parameters
    ----------
    body
        Index into :data:`BODIES`.
    offset
        ``(ξ, η, ζ)`` of the point from the body's centre of gravity, m.
    """
    xi, eta, zeta = offset
    g = np.zeros((3, N_DOF))
    o = 5 * body
    spin_free = body in WHEELSETS  # the bearings: the axle box does not follow the spin
    g[0, o + YAW] = -eta
    g[1, o + Y] = 1.0
    g[1, o + ROLL] = -zeta
    g[1, o + YAW] = xi
    g[2, o + Z] = 1.0
    g[2, o + ROLL] = eta
    if not spin_free:
        g[0, o + PITCH] = zeta
        g[2, o + PITCH] = -xi
    return g


@dataclass(frozen=True, eq=False)
class LateralCar:
    """The assembled car: masses, suspension stiffness and damping (module docstring).

    Attributes
    ----------
    parameters
        The numbers.
    mass_diagonal
        ``(35,)`` kg and kg·m².
    stiffness, damping
        ``(35, 35)`` symmetric suspension matrices.
    body_x, body_z
        ``(7,)`` longitudinal position (from the car centre, + forward) and height above the
        rail of each body's centre of gravity, m.
    """

    parameters: LateralCarParameters
    mass_diagonal: FloatArray
    stiffness: FloatArray
    damping: FloatArray
    body_x: FloatArray
    body_z: FloatArray

    @classmethod
    def build(cls, p: LateralCarParameters) -> LateralCar:
        """Assemble the car from its parameters."""
        lc, a, r0 = p.bogie_half_distance, p.half_wheelbase, p.wheel_radius
        bx = np.array([0.0, lc, -lc, lc + a, lc - a, -lc + a, -lc - a])
        bz = np.array([p.carbody_height, p.bogie_height, p.bogie_height] + [r0] * 4)
        inertial = [(p.carbody_mass, p.carbody_inertia)]
        inertial += [(p.bogie_mass, p.bogie_inertia)] * 2
        inertial += [(p.wheelset_mass, p.wheelset_inertia)] * 4
        m = np.zeros(N_DOF)
        for b, (mass, (ixx, iyy, izz)) in enumerate(inertial):
            m[5 * b : 5 * b + 5] = (mass, mass, ixx, iyy, izz)
        k = np.zeros((N_DOF, N_DOF))
        c = np.zeros((N_DOF, N_DOF))

        def element(
            b1: int,
            b2: int,
            point: tuple[float, float, float],
            kk: tuple[float, ...],
            cc: tuple[float, ...],
        ) -> None:
            o1 = (point[0] - bx[b1], point[1], point[2] - bz[b1])
            o2 = (point[0] - bx[b2], point[1], point[2] - bz[b2])
            g = point_rows(b1, o1) - point_rows(b2, o2)
            k[:] += g.T @ (np.asarray(kk)[:, None] * g)
            c[:] += g.T @ (np.asarray(cc)[:, None] * g)

        for w in WHEELSETS:
            bogie = 1 if w < 5 else 2
            for side in (1.0, -1.0):
                pt = (float(bx[w]), side * p.primary_half_spacing, r0)
                element(w, bogie, pt, p.primary_stiffness, p.primary_damping)
        for bogie in (1, 2):
            for side in (1.0, -1.0):
                pt = (float(bx[bogie]), side * p.secondary_half_spacing, p.secondary_height)
                element(bogie, 0, pt, p.secondary_stiffness, p.secondary_damping)
                yd = (float(bx[bogie]), side * p.yaw_damper_half_spacing, p.yaw_damper_height)
                element(bogie, 0, yd, (0.0, 0.0, 0.0), (p.yaw_damper, 0.0, 0.0))
            g = np.zeros(N_DOF)
            g[5 * bogie + ROLL], g[ROLL] = 1.0, -1.0
            k += p.anti_roll_stiffness * np.outer(g, g)
        for arr in (m, k, c, bx, bz):
            arr.flags.writeable = False
        return cls(p, m, k, c, bx, bz)

    @property
    def dof_names(self) -> tuple[str, ...]:
        """``"carbody.y"``, …, ``"wheelset4.yaw"``."""
        return tuple(f"{b}.{d}" for b in BODIES for d in BODY_DOFS)

    def index(self, body: int, dof: int) -> int:
        """Index of coordinate ``dof`` (0–4: y, z, roll, pitch, yaw) of ``body``."""
        return 5 * body + dof

    @property
    def total_mass(self) -> float:
        """kg."""
        p = self.parameters
        return p.carbody_mass + 2 * p.bogie_mass + 4 * p.wheelset_mass

    def straight_line(self, curvature: float) -> FloatArray:
        """``(35,)`` the coordinates, in the curved track's frame, of the car's bodies all on the
        tangent at the car centre: the configuration in which the suspension is unstressed on
        a curve of ``curvature`` (1/m, + to the left)::

            y_ref = −κ x² / 2,        ψ_ref = −κ x
        """
        q = np.zeros(N_DOF)
        q[Y::5] = -0.5 * curvature * self.body_x**2
        q[YAW::5] = -curvature * self.body_x
        return q
