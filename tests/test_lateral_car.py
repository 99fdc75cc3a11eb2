"""The 35-DOF lateral car on rigid track: statics, hunting speed, steady curving, L/V, ΔV/V.

References (independent of the car's generic spring assembly and its numerical Jacobian):
- the vertical statics of a two-stage suspension by hand: ``z_c = m_c g/(4 k_sz) + …``;
- :class:`fetrack.analytical.car_hunting.PlanViewCar`, a 14-DOF plan-view model whose
  springs and creep forces are written out one by one (critical speed; quasi-static curving
  with the curve's offsets in every elongation), for a car with all springs at the height of
  the centres of gravity so that its lateral plane decouples from roll;
- the equilibrium of the whole car: at the balance speed ``√(g R tan φ_t)`` the net lateral
  wheel–rail force vanishes, elsewhere it equals ``−M a`` (a: the in-plane acceleration);
- Shen–Hedrick–Elkins: the creep resultant never exceeds μN.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import brentq
from verification_report import VerificationRecorder

from fetrack.analytical.car_hunting import PlanViewCar
from fetrack.vehicle.contact_geometry import WheelsetGeometry
from fetrack.vehicle.lateral_car import LateralCar, LateralCarParameters
from fetrack.vehicle.lateral_dynamics import RigidTrackCar, cant_angle, safety_indices
from fetrack.vehicle.lateral_presets import crh3_lateral_car
from fetrack.vehicle.profiles import conical_wheel, rail_60e1
from fetrack.vehicle.wheel_rail import WheelRailTable, wheel_rail_forces

G = 9.81
R, CANT = 7000.0, 0.15  # seed 002's curve


@pytest.fixture(scope="module")
def preset() -> LateralCarParameters:
    return crh3_lateral_car()[0]


@pytest.fixture(scope="module")
def planar(preset: LateralCarParameters) -> LateralCarParameters:
    """The preset with every body and spring at axle height: lateral/yaw decouple from roll."""
    h = preset.wheel_radius
    return replace(
        preset,
        carbody_height=h,
        bogie_height=h,
        secondary_height=h,
        yaw_damper_height=h,
    )


@pytest.fixture(scope="module")
def table(preset: LateralCarParameters) -> WheelRailTable:
    geo = WheelsetGeometry(conical_wheel(0.05), rail_60e1())
    load = LateralCar.build(preset).total_mass * G / 8.0
    return WheelRailTable.from_geometry(geo, load, n=121)


def _hand(p: LateralCarParameters, tab: WheelRailTable) -> PlanViewCar:
    """The plan-view model with the contact constants read off the geometry table."""
    i, h = tab.y.size // 2, float(tab.y[1] - tab.y[0])
    delta = float(tab.angle[i, 0])
    weight = (p.carbody_mass + 2 * p.bogie_mass + 4 * p.wheelset_mass) * G
    n0 = weight / 8.0 / math.cos(delta)  # the normal whose vertical part carries P = W/8
    lateral = n0 * (-np.sin(tab.angle[:, 0]) + np.sin(tab.angle[:, 1]))
    k_grav = -(lateral[i + 1] - lateral[i - 1]) / (2.0 * h)
    scale = (n0 / tab.reference_load) ** (2.0 / 3.0)
    return PlanViewCar(
        wheelset_mass=p.wheelset_mass,
        wheelset_yaw=p.wheelset_inertia[2],
        bogie_mass=p.bogie_mass,
        bogie_yaw=p.bogie_inertia[2],
        carbody_mass=p.carbody_mass,
        carbody_yaw=p.carbody_inertia[2],
        bogie_half_distance=p.bogie_half_distance,
        half_wheelbase=p.half_wheelbase,
        kpx=p.primary_stiffness[0],
        kpy=p.primary_stiffness[1],
        cpx=p.primary_damping[0],
        cpy=p.primary_damping[1],
        box_half_spacing=p.primary_half_spacing,
        ksx=p.secondary_stiffness[0],
        ksy=p.secondary_stiffness[1],
        csx=p.secondary_damping[0],
        csy=p.secondary_damping[1],
        spring_half_spacing=p.secondary_half_spacing,
        yaw_damper=p.yaw_damper,
        yaw_damper_half_spacing=p.yaw_damper_half_spacing,
        f11=tab.f11 * scale,
        f22=tab.f22 * scale,
        conicity=tab.conicity,
        rolling_radius=p.wheel_radius,
        half_contact_distance=tab.half_contact_distance,
        gravitational_stiffness=k_grav,
        contact_angle=delta,
        roll_slope=float((tab.roll[i + 1] - tab.roll[i - 1]) / (2.0 * h)),
    )


def test_car_matrices_have_the_rigid_body_modes(preset: LateralCarParameters) -> None:
    car = LateralCar.build(preset)
    k = car.stiffness
    np.testing.assert_allclose(k, k.T, atol=1e-9 * np.max(np.abs(k)))
    assert np.min(np.linalg.eigvalsh(k)) > -1e-9 * np.max(np.abs(k))
    for dof in (0, 1):  # all bodies shifted laterally / vertically alike: no force
        q = np.zeros(35)
        q[dof::5] = 1.0
        assert np.max(np.abs(k @ q)) < 1e-6 * np.max(np.abs(k))
    # a rigid yaw of the whole car about its centre: y = x ψ, ψ = 1
    q = np.zeros(35)
    q[0::5] = car.body_x
    q[4::5] = 1.0
    assert np.max(np.abs(k @ q)) < 1e-6 * np.max(np.abs(k))
    # a straight line on a curve is such a rigid motion plus a rigid parabola … not stress free
    # in general, but at κ = 0 it is the zero configuration
    assert np.all(car.straight_line(0.0) == 0.0)


def test_vertical_statics_by_hand(preset: LateralCarParameters, table: WheelRailTable) -> None:
    run = RigidTrackCar(LateralCar.build(preset), table, 50.0)
    q = run.static_equilibrium()
    p = preset
    delta = float(table.angle[table.y.size // 2, 0])
    n0 = run.car.total_mass * G / 8.0 / math.cos(delta)
    z_w = -((n0 / table.hertz) ** (2.0 / 3.0)) / math.cos(delta)
    z_b = z_w - (p.carbody_mass / 2 + p.bogie_mass) * G / (4 * p.primary_stiffness[2])
    z_c = z_b - p.carbody_mass * G / (4 * p.secondary_stiffness[2])
    np.testing.assert_allclose(q[1::5], [z_c, z_b, z_b, z_w, z_w, z_w, z_w], rtol=1e-6)
    forces = run.contact(q, np.zeros(35))
    np.testing.assert_allclose(forces.vertical, run.car.total_mass * G / 8.0, rtol=1e-9)
    idx = safety_indices(forces)
    np.testing.assert_allclose(idx.unloading, 0.0, atol=1e-9)


def test_hunting_speed_against_plan_view_model(
    planar: LateralCarParameters, table: WheelRailTable, verification: VerificationRecorder
) -> None:
    run = RigidTrackCar(LateralCar.build(planar), table, 50.0, friction=None)
    got = run.critical_speed(100.0, 300.0, n_scan=5)
    hand = _hand(planar, table)
    ref = brentq(hand.largest_real_part, 100.0, 300.0, xtol=1e-6)
    assert got == pytest.approx(ref, rel=0.01)
    verification.record(
        component="35-DOF lateral car on rigid track (hunting)",
        reference="separately written 14-DOF plan-view car (fetrack.analytical.car_hunting), "
        "springs and creep forces written out one by one",
        quantity="critical hunting speed, cone 1:20 on 60E1",
        measured_error=verification.relative_error(got, ref),
        tolerance=0.01,
    )


def test_steady_curving_against_plan_view_model(
    planar: LateralCarParameters, table: WheelRailTable, verification: VerificationRecorder
) -> None:
    car = LateralCar.build(planar)
    hand = _hand(planar, table)
    kappa = 1.0 / R
    phi = cant_angle(CANT, kappa)
    order = (3, 4, 5, 6, 1, 2, 0)  # the plan-view model's body order
    errs = []
    for kmh in (250.0, 350.0):
        v = kmh / 3.6
        q = RigidTrackCar(car, table, v, kappa, phi, friction=None).static_equilibrium()
        accel = -G * math.sin(phi) - v * v * kappa * math.cos(phi)
        ref = hand.steady_curving(v, kappa, accel)
        got_y = np.array([q[5 * b] for b in order])
        got_yaw = np.array([q[5 * b + 4] for b in order])
        # wheelsets and bogies sit a few mm outward; compare to the largest of them
        scale_y = float(np.max(np.abs(ref[0:12:2])))
        np.testing.assert_allclose(got_y[:6], ref[0:12:2], atol=0.05 * scale_y)
        np.testing.assert_allclose(got_y[6], ref[12], rtol=0.01)
        scale_p = float(np.max(np.abs(ref[1:12:2])))
        np.testing.assert_allclose(got_yaw[:6], ref[1:12:2], atol=0.05 * scale_p)
        errs.append(float(np.max(np.abs(got_y[:6] - ref[0:12:2]))) / scale_y)
    verification.record(
        component="35-DOF lateral car on rigid track (steady curving)",
        reference="quasi-static solution of the separately written plan-view car, R = 7000 m, "
        "h = 150 mm",
        quantity="wheelset and bogie lateral positions, error / largest position",
        measured_error=max(errs),
        tolerance=0.05,
    )


def test_net_lateral_force_vanishes_at_the_balance_speed(
    preset: LateralCarParameters, table: WheelRailTable, verification: VerificationRecorder
) -> None:
    car = LateralCar.build(preset)
    kappa = 1.0 / R
    phi = cant_angle(CANT, kappa)
    balance = math.sqrt(G * R * math.tan(abs(phi)))
    weight = car.total_mass * G
    run = RigidTrackCar(car, table, balance, kappa, phi)
    f = run.contact(run.static_equilibrium(), np.zeros(35))
    net = abs(float(f.lateral.sum())) / weight
    assert net < 1e-6
    fast = RigidTrackCar(car, table, 350.0 / 3.6, kappa, phi)
    f = fast.contact(fast.static_equilibrium(), np.zeros(35))
    accel = -G * math.sin(phi) - (350.0 / 3.6) ** 2 * kappa * math.cos(phi)
    assert float(f.lateral.sum()) == pytest.approx(-car.total_mass * accel, rel=1e-6)
    # cant deficiency: the outer (right, high) wheels carry more, and L/V, ΔV/V stay small
    assert np.all(f.vertical[:, 1] > f.vertical[:, 0])
    idx = safety_indices(f)
    assert np.all(idx.derailment < 0.8) and np.all(idx.unloading < 0.8)
    verification.record(
        component="35-DOF lateral car on rigid track (steady curving)",
        reference="equilibrium of the car at the balance speed √(g R tan φ_t): Σ Q = 0",
        quantity="net lateral wheel–rail force / car weight",
        measured_error=net,
        tolerance=1e-6,
    )


def test_wheel_rail_forces_closed_forms(table: WheelRailTable) -> None:
    # a centred wheelset pressed down by p: N = k_H (p cos δ)^{3/2} on both wheels
    delta = float(table.angle[table.y.size // 2, 0])
    q = np.zeros((1, 5))
    q[0, 1] = -1e-4
    f = wheel_rail_forces(table, q, np.zeros((1, 5)), 50.0)
    np.testing.assert_allclose(f.normal, table.hertz * (1e-4 * math.cos(delta)) ** 1.5, rtol=1e-9)
    # a yawed wheelset: lateral creepage −ψ cos δ, Kalker's F_t = f22 ψ cos δ below saturation
    q[0, 4] = 1e-5
    lin = wheel_rail_forces(table, q, np.zeros((1, 5)), 50.0, friction=None)
    scale = (f.normal[0, 0] / table.reference_load) ** (2.0 / 3.0)
    ft = table.f22 * scale * 1e-5 * math.cos(delta)
    sides = np.array([1.0, -1.0])
    expected = ft * math.cos(delta) - lin.normal * sides * math.sin(delta)
    np.testing.assert_allclose(lin.lateral, expected, rtol=1e-9)
    # saturation: a large yaw, the creep resultant in the contact plane at most μN (SHE)
    q[0, 4] = 0.05
    sat = wheel_rail_forces(table, q, np.zeros((1, 5)), 50.0, friction=0.3)
    sides = np.array([1.0, -1.0])
    tangential = sat.lateral * math.cos(delta) + sat.vertical * sides * math.sin(delta)
    resultant = np.hypot(sat.longitudinal, tangential)
    assert np.all(resultant <= 0.3 * sat.normal * (1.0 + 1e-9))
    assert np.all(resultant >= 0.29 * sat.normal)  # ε ≫ 3: saturated


def test_bad_car_and_cant_input(preset: LateralCarParameters) -> None:
    with pytest.raises(ValueError, match="bogie_mass"):
        replace(preset, bogie_mass=-1.0)
    with pytest.raises(ValueError, match="half_wheelbase"):
        replace(preset, half_wheelbase=20.0)
    with pytest.raises(ValueError, match="cant"):
        cant_angle(1.6, 1.0 / R)
