"""Wheel–rail forces of a wheelset with five DOFs: Hertz normal, Kalker + SHE tangential.

Contact geometry is tabulated once against the wheelset's lateral shift relative to the track
``y`` (:class:`WheelRailTable`, from :class:`fetrack.vehicle.contact_geometry.WheelsetGeometry`
with the roll solved): for both wheels the contact's lateral offset from the wheelset centre
``η(y)``, the rolling radius ``r(y)`` and the contact angle ``δ(y)``, and the rigid
wheelset's constraint: the roll ``φ₀(y)`` and height ``z₀(y)`` at which both wheels just touch.

**Normal force** (elastic contact, the quasi-elastic "constraint offset" treatment): a
wheelset at ``(y, z, φ)`` is ``Δz = z − z₀(y)``, ``Δφ = φ − φ₀(y)`` from touching; the wheel's
contact point then sits ``w = Δz + η Δφ`` above the touching position, the normal approach is
``p = −w cos δ`` and ``N = k_H max(p, 0)^{3/2}`` (Hertz; ``k_H`` of the ellipse at the
reference load, :func:`fetrack.vehicle.creep.hertz_ellipse`). Flange contact enters through
the steep rise of ``z₀`` and ``δ`` in the table; the wheel's lift-off is ``N = 0``.

**Creepages** (each wheel; contact point at ``(0, η, −r)`` from the wheelset centre; ``κ`` the
track curvature, the wheels' path speed ``V (1 − κ (y + η))``)::

    ξx = [V (1 − κ (y + η)) − η ψ̇ − (V / r₀ + θ̇) r] / V
    ξy = [(ẏ + r φ̇ − V ψ) cos δ + (ż + η φ̇) σ sin δ] / V        (σ = +1 left, −1 right)

(``θ̇``: the wheelset's spin perturbation). Kalker's linear law ``Fx = −f11 ξx``,
``Fy = −f22 ξy`` with ``f11 = G ab C11``, ``f22 = G ab C22`` scaled by ``(N / N_ref)^{2/3}``
(``ab ∝ N^{2/3}``), saturated by Shen–Hedrick–Elkins with ``μ N``
(:func:`fetrack.vehicle.creep.she_factor`). The spin creepage, the contact frame's yaw and the
rotation of the ellipse are left out (small for tread contact; they matter in flange contact).

**Forces on the wheel** in the track frame: the normal along ``n = (−σ sin δ, cos δ)`` and the
lateral creep force along ``t = (cos δ, σ sin δ)`` in the ``(y, z)`` plane, the longitudinal
one along x; their generalised forces on ``(y, z, roll, pitch, yaw)`` follow by virtual work
from the point's motion. Per wheel the outputs are the lateral force ``Q`` and the vertical
force ``P`` of the rail on the wheel (``Q/P``: the derailment quotient L/V).
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from fetrack.vehicle.contact_geometry import WheelsetGeometry
from fetrack.vehicle.creep import hertz_ellipse, kalker_coefficients, she_factor, shear_modulus

FloatArray = NDArray[np.float64]

__all__ = ["WheelRailForces", "WheelRailTable", "wheel_rail_forces"]

SIDES = np.array([1.0, -1.0])  # left, right
_TABLE_VERSION = "wheel-rail-table-1"  # change when from_geometry's numbers change
_TABLE_ARRAYS = ("y", "roll", "height", "eta", "radius", "angle")
_TABLE_CONSTANTS = ("nominal_radius", "hertz", "f11", "f22", "reference_load")


@dataclass(frozen=True, eq=False)
class WheelRailTable:
    """Contact geometry and contact constants of one wheelset (module docstring).

    Attributes
    ----------
    y
        ``(n,)`` increasing lateral shifts of the wheelset relative to the track, m.
    roll, height
        ``(n,)`` the touching roll ``φ₀`` (rad) and height ``z₀`` (m, 0 at ``y = 0``).
    eta, radius, angle
        ``(n, 2)`` per wheel (left, right): the contact's lateral offset from the wheelset
        centre (m), the rolling radius (m) and the contact angle (rad).
    nominal_radius
        ``r₀``, m.
    hertz
        ``k_H``, N/m^{3/2}.
    f11, f22
        Kalker's coefficients at the reference load, N.
    reference_load
        ``N_ref``, N.
    """

    y: FloatArray
    roll: FloatArray
    height: FloatArray
    eta: FloatArray
    radius: FloatArray
    angle: FloatArray
    nominal_radius: float
    hertz: float
    f11: float
    f22: float
    reference_load: float

    @classmethod
    def from_geometry(
        cls,
        geometry: WheelsetGeometry,
        reference_load: float,
        *,
        y_max: float = 0.012,
        n: int = 241,
        young: float = 2.1e11,
        poisson: float = 0.3,
    ) -> WheelRailTable:
        """Tabulate ``geometry`` over ``−y_max … y_max`` (m) and take the Hertz and Kalker
        constants of the centred contact under ``reference_load`` (N, per wheel)."""
        if not (math.isfinite(reference_load) and reference_load > 0.0):
            raise ValueError(f"reference_load = {reference_load!r} N must be > 0")
        ys = np.linspace(-y_max, y_max, n)
        cs = [geometry.contact(float(v)) for v in ys]
        centre = geometry.contact(0.0)
        eta = np.array([[c.left.y - c.y, c.right.y - c.y] for c in cs])
        radius = np.array([[c.left.rolling_radius, c.right.rolling_radius] for c in cs])
        angle = np.array([[c.left.contact_angle, c.right.contact_angle] for c in cs])
        pt = centre.left
        ellipse = hertz_ellipse(
            reference_load,
            pt.rolling_radius,
            pt.wheel_radius,
            pt.rail_radius,
            young=young,
            poisson=poisson,
        )
        coeff = kalker_coefficients(ellipse.aspect, poisson)
        gab = shear_modulus(young, poisson) * ellipse.a * ellipse.b
        return cls(
            ys,
            np.array([c.roll for c in cs]),
            np.array([c.z for c in cs]) - centre.z,
            eta,
            radius,
            angle,
            geometry.nominal_radius,
            ellipse.stiffness,
            gab * coeff.c11,
            gab * coeff.c22,
            float(reference_load),
        )

    @classmethod
    def cached(
        cls,
        geometry: WheelsetGeometry,
        reference_load: float,
        cache_dir: str | Path | None = None,
        **options: float,
    ) -> WheelRailTable:
        """:meth:`from_geometry`, kept on disk: the table of a pair of profiles does not change
        between runs (241 contact searches, seconds of CPU), so it is read back from
        ``cache_dir`` (default ``$FETRACK_CACHE_DIR`` or ``~/.cache/fetrack``) when a file of
        the same inputs (profiles, wheelset geometry, load, options; their SHA-256) is there,
        and written after it is computed (a cache that cannot be written is skipped)."""
        g = geometry
        digest = hashlib.sha256(_TABLE_VERSION.encode())
        for arr in (g.wheel.s, g.wheel.z, g.rail.s, g.rail.z):
            digest.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
        scalars = [g.nominal_radius, g.gauge, g.taping_half_distance, g.rail_inclination]
        scalars += [g.gauge_depth, float(reference_load)]
        scalars += [float(options[k]) for k in sorted(options)]
        digest.update(repr((scalars, sorted(options))).encode())
        folder = Path(
            cache_dir
            if cache_dir is not None
            else os.environ.get("FETRACK_CACHE_DIR", Path.home() / ".cache" / "fetrack")
        )
        path = folder / f"wheel_rail_{digest.hexdigest()[:24]}.npz"
        try:
            with np.load(path) as data:
                arrays = [np.array(data[k], dtype=np.float64) for k in _TABLE_ARRAYS]
                c = [float(v) for v in data["constants"]]
            if len(c) != len(_TABLE_CONSTANTS):
                raise ValueError("a cached table of another layout")
            y, roll, height, eta, radius, angle = arrays
            return cls(y, roll, height, eta, radius, angle, c[0], c[1], c[2], c[3], c[4])
        except (OSError, KeyError, ValueError):
            pass
        table = cls.from_geometry(geometry, reference_load, **options)  # type: ignore[arg-type]
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
            np.savez(
                tmp,
                constants=np.array([getattr(table, k) for k in _TABLE_CONSTANTS]),
                **{k: getattr(table, k) for k in _TABLE_ARRAYS},
            )
            os.replace(tmp, path)  # atomic: parallel members never read half a file
        except OSError:
            pass
        return table

    def lookup(self, y: FloatArray) -> tuple[FloatArray, ...]:
        """``(φ₀, z₀, η, r, δ)`` at the shifts ``y`` (shape ``(m,)``; the last three
        ``(m, 2)``); a shift outside the table raises ``ValueError`` (the wheel is off its
        rail or beyond the flange)."""
        if np.any(y < self.y[0]) or np.any(y > self.y[-1]):
            bad = float(y[np.argmax(np.abs(y))])
            raise ValueError(
                f"wheelset shift y = {bad * 1e3:.6g} mm is outside the contact table "
                f"({self.y[0] * 1e3:.6g} … {self.y[-1] * 1e3:.6g} mm): flange climb or a "
                "derailment"
            )
        out = [np.interp(y, self.y, self.roll), np.interp(y, self.y, self.height)]
        for arr in (self.eta, self.radius, self.angle):
            out.append(np.stack([np.interp(y, self.y, arr[:, j]) for j in (0, 1)], axis=-1))
        return tuple(out)

    @property
    def half_contact_distance(self) -> float:
        """Half the distance of the contact points at ``y = 0``, m."""
        e = self.eta[self.y.size // 2]
        return float(0.5 * (e[0] - e[1]))

    @property
    def conicity(self) -> float:
        """``dΔr/dy / 2`` at ``y = 0`` (central difference over the table's step)."""
        i, h = self.y.size // 2, float(self.y[1] - self.y[0])
        dr = self.radius[:, 0] - self.radius[:, 1]
        return float((dr[i + 1] - dr[i - 1]) / (4.0 * h))


@dataclass(frozen=True)
class WheelRailForces:
    """Contact forces of ``m`` wheelsets.

    Attributes
    ----------
    generalised
        ``(m, 5)`` forces on each wheelset's ``(y, z, roll, pitch, yaw)``: N and N·m.
    normal
        ``(m, 2)`` normal forces (left, right), N.
    lateral, vertical
        ``(m, 2)`` lateral ``Q`` and vertical ``P`` force of the rail on each wheel in the
        track frame, N.
    longitudinal
        ``(m, 2)`` longitudinal creep forces, N.
    """

    generalised: FloatArray
    normal: FloatArray
    lateral: FloatArray
    vertical: FloatArray
    longitudinal: FloatArray


def wheel_rail_forces(
    table: WheelRailTable,
    q: FloatArray,
    v: FloatArray,
    speed: float,
    curvature: float | FloatArray = 0.0,
    friction: float | None = 0.3,
    rail: FloatArray | None = None,
    rail_rate: FloatArray | None = None,
) -> WheelRailForces:
    """Contact forces of wheelsets on rigid rails (module docstring).

    Parameters
    ----------
    table
        Contact geometry.
    q, v
        ``(m, 5)`` each wheelset's ``(y, z, roll, pitch, yaw)`` relative to the track and
        their rates (m, rad; m/s, rad/s).
    speed
        ``V``, m/s (> 0).
    curvature
        ``κ`` of the track, 1/m (+ turning left): one for all, or ``(m,)`` per wheelset.
    friction
        μ of the Shen–Hedrick–Elkins saturation, or ``None`` for Kalker's linear law.
    rail, rail_rate
        ``(m, 2, 2)`` the lateral and vertical displacement (m) of each wheel's rail head
        (left, right) and their rates (m/s), or ``None`` for rigid rails. The wheelset's shift
        relative to the mean of its two rails enters the table; each wheel's approach and
        creepages are measured from its own rail.
    """
    y, z, roll, yaw = q[:, 0], q[:, 1], q[:, 2], q[:, 4]
    vy, vz, vroll, vspin, vyaw = v[:, 0], v[:, 1], v[:, 2], v[:, 3], v[:, 4]
    m = q.shape[0]
    head = np.zeros((m, 2, 2)) if rail is None else rail
    head_v = np.zeros((m, 2, 2)) if rail_rate is None else rail_rate
    roll0, z0, eta, r, delta = table.lookup(y - head[:, :, 0].mean(axis=1))
    cd, sd = np.cos(delta), np.sin(delta)
    lift = (z - z0)[:, None] + eta * (roll - roll0)[:, None] - head[:, :, 1]
    approach = np.maximum(-lift * cd, 0.0)
    normal = table.hertz * approach**1.5
    vv = float(speed)
    kappa = np.reshape(np.asarray(curvature, dtype=np.float64), (-1, 1))
    path = vv * (1.0 - kappa * (y[:, None] + eta))
    xi_x = (path - eta * vyaw[:, None] - (vv / table.nominal_radius + vspin[:, None]) * r) / vv
    lat = (vy[:, None] - head_v[:, :, 0] + r * vroll[:, None] - vv * yaw[:, None]) * cd
    vert = vz[:, None] - head_v[:, :, 1] + eta * vroll[:, None]
    xi_y = (lat + vert * SIDES * sd) / vv
    scale = (normal / table.reference_load) ** (2.0 / 3.0)
    fx = -table.f11 * scale * xi_x
    ft = -table.f22 * scale * xi_y
    if friction is not None:
        limit = friction * normal
        resultant = np.hypot(fx, ft)
        ratio = np.divide(resultant, limit, out=np.zeros_like(resultant), where=limit > 0.0)
        k = np.where(resultant > 0.0, she_factor(ratio), 1.0)
        fx, ft = fx * k, ft * k
    fy = ft * cd - normal * SIDES * sd
    fz = ft * SIDES * sd + normal * cd
    gen = np.zeros((q.shape[0], 5))
    gen[:, 0] = fy.sum(axis=1)
    gen[:, 1] = fz.sum(axis=1)
    gen[:, 2] = (r * fy + eta * fz).sum(axis=1)
    gen[:, 3] = (-r * fx).sum(axis=1)
    gen[:, 4] = (-eta * fx).sum(axis=1)
    return WheelRailForces(gen, normal, fy, fz, fx)
