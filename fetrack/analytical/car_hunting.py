"""Linear lateral dynamics of a four-axle car in plan view (14 DOFs), written by hand.

An independent reference for :mod:`fetrack.vehicle.lateral_dynamics`: the classical
plan-view model of a bogie vehicle (e.g. Iwnicki (ed.) (2006) *Handbook of Railway Vehicle
Dynamics*, CRC, ch. 7; Wickens (2003) *Fundamentals of Rail Vehicle Dynamics*, ch. 4), with
every spring at the height of the bodies' centres of gravity so that lateral and yaw decouple
from roll. Coordinates, per body, the lateral shift ``y`` and the yaw ``ψ``: wheelsets 1–4
(front to rear, at ``x_i``), bogies 1–2 (at ``X_j = ±l``), carbody (at 0). The forces are the
elongations of the named springs, written out one by one, on a curve of curvature ``κ`` where
each elongation carries the curve's offset (the track centre ``κ d²/2`` to the side of a body's
tangent a distance ``d`` ahead, its heading ``κ d``):

- primary, per wheelset (two axle boxes, ``d = x_i − X_j``):
  ``e_y = y_i − y_bj − d ψ_bj + κ d²/2``,  ``e_ψ = ψ_i − ψ_bj + κ d``; forces ``2 k_py e_y``
  and ``2 k_px b_p² e_ψ`` (``b_p``: the boxes' lateral half-distance), dampers alike;
- secondary, per bogie (two air springs, ``d = X_j``):
  ``e_y = y_bj − y_c − X_j ψ_c + κ X_j²/2``,  ``e_ψ = ψ_bj − ψ_c + κ X_j``; ``2 k_sy e_y``,
  ``2 k_sx b_s² e_ψ``; dampers ``2 c_sy``, ``2 (c_sx b_s² + c_yd b_yd²)``;
- wheel–rail, per wheelset (Kalker's linear law, conicity γ, gravitational stiffness
  ``k_g``): ``M_z = −2 f11 s (s ψ̇ / V + γ y / r₀ + s κ)`` and
  ``F_y = −2 f22 χ [(cos δ + φ₀' (r₀ cos δ + s sin δ)) ẏ / V − ψ cos δ] − k_g y``. With a
  contact angle δ the lateral creep force lies in the tilted contact plane and the wheelset's
  roll follows the rigid constraint ``φ₀(y)`` (slope ``φ₀'``), whose rate adds lateral
  creepage; the creep force's moment about the axle, ``r₀ F``, is balanced by a load transfer
  between the wheels whose normals then push sideways. Solving the wheelset's roll balance
  ``r₀ F_y + s (F_z,L − F_z,R) = 0`` for the load transfer gives the factor
  ``χ = s / (s cos δ − r₀ sin δ)`` (1 for δ = 0: the classical model);
- on every body the lateral in-plane force ``m a`` (``a``: gravity and centrifugal
  acceleration along the track plane, m/s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["PlanViewCar"]


@dataclass(frozen=True)
class PlanViewCar:
    """The 14-DOF plan-view car (module docstring); SI units, springs per element.

    Attributes
    ----------
    wheelset_mass, wheelset_yaw, bogie_mass, bogie_yaw, carbody_mass, carbody_yaw
        kg and kg·m².
    bogie_half_distance, half_wheelbase
        ``l`` and ``a``, m.
    kpx, kpy, cpx, cpy, box_half_spacing
        Primary per axle box, and ``b_p`` (m).
    ksx, ksy, csx, csy, spring_half_spacing
        Secondary per air spring, and ``b_s`` (m).
    yaw_damper, yaw_damper_half_spacing
        ``c_yd`` per damper (N·s/m) and ``b_yd`` (m).
    f11, f22
        Creep coefficients per wheel, N.
    conicity, rolling_radius, half_contact_distance
        γ, ``r₀`` (m), ``s`` (m).
    gravitational_stiffness
        ``k_g`` per wheelset, N/m.
    contact_angle, roll_slope
        δ (rad) of the centred contact and ``φ₀' = dφ₀/dy`` (rad/m) of the rigid wheelset.
    """

    wheelset_mass: float
    wheelset_yaw: float
    bogie_mass: float
    bogie_yaw: float
    carbody_mass: float
    carbody_yaw: float
    bogie_half_distance: float
    half_wheelbase: float
    kpx: float
    kpy: float
    cpx: float
    cpy: float
    box_half_spacing: float
    ksx: float
    ksy: float
    csx: float
    csy: float
    spring_half_spacing: float
    yaw_damper: float
    yaw_damper_half_spacing: float
    f11: float
    f22: float
    conicity: float
    rolling_radius: float
    half_contact_distance: float
    gravitational_stiffness: float = 0.0
    contact_angle: float = 0.0
    roll_slope: float = 0.0

    def _forces(
        self, q: FloatArray, qd: FloatArray, speed: float, curvature: float, accel: float
    ) -> FloatArray:
        """Generalised forces ``(14,)`` at ``(q, q̇)``."""
        ell, a, kap = self.bogie_half_distance, self.half_wheelbase, curvature
        bp2, bs2 = self.box_half_spacing**2, self.spring_half_spacing**2
        byd2 = self.yaw_damper_half_spacing**2
        s, r0, g, v = self.half_contact_distance, self.rolling_radius, self.conicity, speed
        cd, sd = math.cos(self.contact_angle), math.sin(self.contact_angle)
        chi = s / (s * cd - r0 * sd)
        lateral_rate = cd + self.roll_slope * (r0 * cd + s * sd)
        f = np.zeros(14)
        xw = (ell + a, ell - a, -ell + a, -ell - a)
        xb = (ell, -ell)
        yc, pc, vyc, vpc = q[12], q[13], qd[12], qd[13]
        for i in range(4):
            j = i // 2
            y, p, vy, vp = q[2 * i], q[2 * i + 1], qd[2 * i], qd[2 * i + 1]
            yb, pb, vyb, vpb = q[8 + 2 * j], q[9 + 2 * j], qd[8 + 2 * j], qd[9 + 2 * j]
            d = xw[i] - xb[j]
            ey = y - yb - d * pb + 0.5 * kap * d * d
            dey = vy - vyb - d * vpb
            ep = p - pb + kap * d
            dep = vp - vpb
            lateral = 2.0 * self.kpy * ey + 2.0 * self.cpy * dey
            yawing = 2.0 * bp2 * (self.kpx * ep + self.cpx * dep)
            fy_wr = -2.0 * self.f22 * chi * (lateral_rate * vy / v - cd * p)
            fy_wr -= self.gravitational_stiffness * y
            mz_wr = -2.0 * self.f11 * s * (s * vp / v + g * y / r0 + s * kap)
            f[2 * i] += fy_wr - lateral + self.wheelset_mass * accel
            f[2 * i + 1] += mz_wr - yawing
            f[8 + 2 * j] += lateral
            f[9 + 2 * j] += yawing + d * lateral
        for j in range(2):
            yb, pb, vyb, vpb = q[8 + 2 * j], q[9 + 2 * j], qd[8 + 2 * j], qd[9 + 2 * j]
            x = xb[j]
            ey = yb - yc - x * pc + 0.5 * kap * x * x
            dey = vyb - vyc - x * vpc
            ep = pb - pc + kap * x
            dep = vpb - vpc
            lateral = 2.0 * self.ksy * ey + 2.0 * self.csy * dey
            yawing = (
                2.0 * bs2 * self.ksx * ep + 2.0 * (bs2 * self.csx + byd2 * self.yaw_damper) * dep
            )
            f[8 + 2 * j] += -lateral + self.bogie_mass * accel
            f[9 + 2 * j] += -yawing
            f[12] += lateral
            f[13] += yawing + x * lateral
        f[12] += self.carbody_mass * accel
        return f

    def mass_diagonal(self) -> FloatArray:
        """``(14,)`` kg and kg·m²."""
        w = [self.wheelset_mass, self.wheelset_yaw] * 4
        b = [self.bogie_mass, self.bogie_yaw] * 2
        return np.array(w + b + [self.carbody_mass, self.carbody_yaw])

    def matrices(self, speed: float) -> tuple[FloatArray, FloatArray]:
        """``(K, C)`` of ``M q̈ + C q̇ + K q = f`` at ``speed`` (m/s), each ``(14, 14)``: the
        forces are linear, so their columns are the responses to unit coordinates."""
        k = np.zeros((14, 14))
        c = np.zeros((14, 14))
        zero = np.zeros(14)
        for j in range(14):
            e = np.zeros(14)
            e[j] = 1.0
            k[:, j] = -self._forces(e, zero, speed, 0.0, 0.0)
            c[:, j] = -self._forces(zero, e, speed, 0.0, 0.0)
        return k, c

    def state_matrix(self, speed: float) -> FloatArray:
        """``(28, 28)`` ``A`` of ``ẋ = A x``, ``x = (q, q̇)``."""
        k, c = self.matrices(speed)
        minv = 1.0 / self.mass_diagonal()
        a = np.zeros((28, 28))
        a[:14, 14:] = np.eye(14)
        a[14:, :14] = -minv[:, None] * k
        a[14:, 14:] = -minv[:, None] * c
        return a

    def largest_real_part(self, speed: float) -> float:
        """1/s (> 0: the car hunts)."""
        return float(np.max(np.linalg.eigvals(self.state_matrix(speed)).real))

    def steady_curving(self, speed: float, curvature: float, accel: float) -> FloatArray:
        """``(14,)`` the quasi-static ``q`` on a curve: ``K q = f(κ, a)``."""
        k, _ = self.matrices(speed)
        zero = np.zeros(14)
        return np.asarray(
            np.linalg.solve(k, self._forces(zero, zero, speed, curvature, accel)), dtype=np.float64
        )
