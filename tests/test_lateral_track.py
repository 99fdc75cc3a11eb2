"""The 35-DOF car coupled to the flexible track (3D rails on lateral, vertical, rotational pads).

References (independent of the coupling code):
- the rails under the car's wheel forces against the superposition, wheel by wheel, of
  Zimmermann's beam on a Winkler bed (vertical with ``EI_y`` and ``k_z``, lateral with ``EI_z``
  and ``k_y``; :func:`fetrack.analytical.beam_on_foundation.winkler_static_deflection`) and of
  the beam on a torsional foundation (``GJ``, ``k_t``) for the rail twist under the moments
  about the rail axis, on dense pads (0.1 m) where the discrete supports act as a bed;
- the car's equilibrium: a constant lateral force on the carbody reaches the rails whole, and
  on a canted curve the rails carry ``−M a`` laterally (a: the in-plane acceleration).
"""

from __future__ import annotations

import functools
import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from verification_report import VerificationRecorder

from fetrack.analytical.beam_on_foundation import winkler_static_deflection
from fetrack.analytical.rail_supports import torsional_foundation_rotation
from fetrack.case import Case
from fetrack.errors import CaseError
from fetrack.materials import RAIL_SECTIONS
from fetrack.model import Model, build_model
from fetrack.run.analysis import simulate
from fetrack.run.lateral_outputs import criteria_summary, simulate_lateral
from fetrack.run.lateral_track import LateralCarTrack, LateralState
from fetrack.run.static import solve_track_static
from fetrack.run.track import track_newmark
from fetrack.vehicle.contact_geometry import WheelsetGeometry
from fetrack.vehicle.lateral_car import LateralCar
from fetrack.vehicle.lateral_dynamics import RigidTrackCar, cant_angle, safety_indices
from fetrack.vehicle.lateral_presets import crh3_lateral_car
from fetrack.vehicle.profiles import conical_wheel, rail_60e1
from fetrack.vehicle.wheel_rail import WheelRailTable

G = 9.81
ROOT = Path(__file__).resolve().parents[1]
UIC60 = RAIL_SECTIONS["UIC60"]
NU = 0.3
J = 2.473346e-6  # seed 002's CN60 torsion constant, m⁴
SECTION = {
    "E": UIC60.young,
    "nu": NU,
    "A": UIC60.area,
    "Iy": UIC60.second_moment_vertical,
    "Iz": UIC60.second_moment_lateral,
    "rho": UIC60.density,
    "J": J,
}
SPACING, LENGTH, X0 = 0.1, 40.0, 20.0
K_Z, K_Y, K_T = 1e8, 5e7, 2e5  # per metre of rail: N/m², N/m², N·m/rad/m
WIND = 20e3  # N on the carbody


@functools.cache
def _model() -> Model:
    case = Case.from_dict(
        {
            "name": "lateral-car-track",
            "analysis": {"type": "static"},
            "rail": {"section": SECTION, "element_length": SPACING, "count": 2},
            "railpads": {
                "k": K_Z * SPACING,
                "lateral_stiffness": K_Y * SPACING,
                "rotational_stiffness": K_T * SPACING,
            },
            "segments": [
                {
                    "name": "t",
                    "x0": 0.0,
                    "x1": LENGTH,
                    "type": "rigid",
                    "rail_seat_spacing": SPACING,
                }
            ],
        }
    )
    return build_model(case)


@functools.cache
def _run(speed: float, curved: bool) -> RigidTrackCar:
    p = crh3_lateral_car()[0]
    car = LateralCar.build(p)
    geo = WheelsetGeometry(conical_wheel(0.05), rail_60e1())
    table = WheelRailTable.from_geometry(geo, car.total_mass * G / 8.0, n=121)
    if not curved:
        return RigidTrackCar(car, table, speed)
    kappa = 1.0 / 7000.0
    return RigidTrackCar(car, table, speed, kappa, cant_angle(0.15, kappa))


@functools.cache
def _coupled(run: RigidTrackCar, wind: float = 0.0) -> tuple[LateralCarTrack, LateralState]:
    model = _model()
    n = model.track()[1].n_dofs
    extra = np.zeros(35)
    extra[0] = wind
    if wind:
        run = replace(run, external=extra)
    system = LateralCarTrack(model, run, track_newmark(model, 2e-4), lambda t: np.zeros(n), X0)
    return system, system.static_start(lambda rhs: solve_track_static(model, rhs))


def test_rails_under_the_car_are_zimmermann(verification: VerificationRecorder) -> None:
    system, state = _coupled(_run(50.0, False), wind=WIND)
    x = system.wheel_x(0.0)
    meas = system.rail_measures(state)
    load = state.rail_force  # (4, 2, 3) on the rails: lateral, vertical, moment
    # the cross-wind reaches the rails whole
    assert float(load[..., 0].sum()) == pytest.approx(WIND, rel=1e-6)
    ei_y = UIC60.young * UIC60.second_moment_vertical
    ei_z = UIC60.young * UIC60.second_moment_lateral
    gj = UIC60.young / (2 * (1 + NU)) * J
    errs, twist_errs = [], []
    for r in (0, 1):
        dx = x[:, None] - x[None, :]
        lat = winkler_static_deflection(dx, 1.0, ei_z, K_Y) @ load[:, r, 0]
        vert = winkler_static_deflection(dx, 1.0, ei_y, K_Z) @ load[:, r, 1]
        twist = torsional_foundation_rotation(dx, 1.0, gj, K_T) @ load[:, r, 2]
        np.testing.assert_allclose(meas[:, r, 1], vert, rtol=0.01)
        np.testing.assert_allclose(meas[:, r, 0], lat, rtol=0.01)
        np.testing.assert_allclose(meas[:, r, 2], twist, rtol=0.03)
        twist_errs.append(verification.relative_error(meas[:, r, 2], twist))
        errs.append(
            max(
                verification.relative_error(meas[:, r, 0], lat),
                verification.relative_error(meas[:, r, 1], vert),
            )
        )
    verification.record(
        component="lateral car on the flexible track (static)",
        reference="superposed Zimmermann beams on a Winkler bed, lateral EI_z, k_y and "
        "vertical EI_y, k_z, under the computed wheel forces",
        quantity="rail lateral and vertical displacement under the 8 wheels, 20 kN cross-wind",
        measured_error=max(errs),
        tolerance=0.01,
    )
    verification.record(
        component="lateral car on the flexible track (static)",
        reference="superposed beams on a torsional foundation θ = T/(2 GJ β) exp(−β|x|) under "
        "the computed moments about the rail axis",
        quantity="rail twist under the 8 wheels",
        measured_error=max(twist_errs),
        tolerance=0.03,
    )


def test_curve_with_cant_on_the_flexible_track() -> None:
    run = _run(350.0 / 3.6, True)
    system, state = _coupled(run)
    load = state.rail_force
    accel = -G * math.sin(run.track_roll) - run.speed**2 * run.curvature * math.cos(run.track_roll)
    # the rails carry the car's uncompensated centrifugal force, outward (−y on a left curve)
    assert float(load[..., 0].sum()) == pytest.approx(run.car.total_mass * accel, rel=1e-6)
    meas = system.rail_measures(state)
    assert np.all(meas[:, 1, 0] < meas[:, 0, 0])  # the high (right) rail pushed outward most
    idx = safety_indices(state.wheels)
    assert np.all(idx.derailment < 0.8)
    assert np.all(state.wheels.vertical[:, 1] > state.wheels.vertical[:, 0])


def test_a_few_steps_stay_near_the_static_state() -> None:
    system, state = _coupled(_run(50.0, False))
    weight = system.run.car.total_mass * G
    s, history = simulate_lateral(system, state, 20)
    assert s.time == pytest.approx(20 * 2e-4)
    assert history.time.shape == (21,)
    assert float(s.wheels.vertical.sum()) == pytest.approx(weight, rel=0.02)
    # a symmetric car on tangent track stays symmetric
    np.testing.assert_allclose(s.wheels.vertical[:, 0], s.wheels.vertical[:, 1], rtol=1e-6)
    np.testing.assert_allclose(s.wheels.lateral[:, 0], -s.wheels.lateral[:, 1], rtol=1e-6)
    axle = weight / 4.0
    summary = criteria_summary(history, axle)
    json.dumps(summary)
    lv = np.abs(history.lateral) / history.vertical
    assert summary["derailment_quotient_L_over_V"]["max"] == pytest.approx(float(lv.max()))
    p = history.vertical
    dv = np.abs(p[..., 0] - p[..., 1]) / (p[..., 0] + p[..., 1])
    assert summary["wheel_unloading_dV_over_V"]["max"] == pytest.approx(float(dv.max()), abs=1e-12)
    assert summary["wheel_rail_lateral_force"]["limit"] == pytest.approx(10e3 + axle / 3.0)
    assert all(summary[k]["ok"] for k in summary if isinstance(summary[k], dict))


def _example(**changes: object) -> dict[str, object]:
    with open(ROOT / "examples/seed002_lateral_car.toml", "rb") as fh:
        data = tomllib.load(fh)
    data["analysis"]["t_end"] = 0.002  # 10 steps: the start and the first steps
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return data


@pytest.mark.slow
def test_fetrack_run_of_the_lateral_car_on_tangent_and_curved_track() -> None:
    tangent = _example(alignment=None)
    tangent["segments"][0].pop("failed_fasteners")  # type: ignore[index]
    res = simulate(build_model(Case.from_dict(tangent)))
    info = res.info["lateral_car"]
    # a symmetric car on tangent track: equal wheel loads (ΔV/V = 0), all criteria met
    assert info["wheel_unloading_dV_over_V"]["max"] < 1e-6
    assert all(v["ok"] for v in info.values() if isinstance(v, dict))
    curved = simulate(build_model(Case.from_dict(_example())))
    info = curved.info["lateral_car"]
    # 350 km/h in the 7000 m / 150 mm curve: a cant deficiency of 65 mm unloads the inner
    # wheels by ≈ a_nc h / (g s) (the car's roll adds to it)
    a_nc = (350 / 3.6) ** 2 / 7000.0 - G * 0.15 / 1.5
    assert info["wheel_unloading_dV_over_V"]["max"] > 0.5 * a_nc * 1.2 / (G * 1.5)
    assert all(v["ok"] for v in info.values() if isinstance(v, dict))


def test_lateral_vehicle_case_errors() -> None:
    bad = _example()
    bad["vehicle"] = dict(bad["vehicle"], preset="SS8")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"vehicle\.preset = 'SS8' with lateral = true"):
        Case.from_dict(bad)
    one_rail = _example()
    one_rail["rail"] = dict(one_rail["rail"], count=1)  # type: ignore[arg-type]
    one_rail["probes"] = []
    one_rail["segments"][0].pop("failed_fasteners")  # type: ignore[index]
    with pytest.raises(CaseError, match=r"rail\.count = 1 with vehicle\.lateral = true"):
        simulate(build_model(Case.from_dict(one_rail)))
