"""A consist of lateral cars on the flexible track (LateralConsistTrack).

References (independent of the consist's coupling code):
- the numpy wheel–rail law (:func:`fetrack.vehicle.wheel_rail.wheel_rail_forces` and the rail
  loads of :class:`fetrack.run.lateral_track.LateralCarTrack`) for the compiled law, and
  central differences of it for the compiled Jacobian blocks;
- whole columns of ``K_eff⁻¹`` (:class:`fetrack.integrators.columns.DofColumns`) for the
  windowed ones;
- the one-car coupling :class:`~fetrack.run.lateral_track.LateralCarTrack` (written
  separately, a dense finite-difference Newton) run once per car: two cars with a zero coupler
  far apart on the track are two single cars, statics and steps;
- the hand statics of a coupled pair on the flexible track: ``P = k_y (u_A − u_B)`` with
  ``u_A, u_B`` the coupling points of two single cars on the track loaded by ``∓P`` (the
  scalar root by a secant step, each side solved by LateralCarTrack).
"""

from __future__ import annotations

import functools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from verification_report import VerificationRecorder

from fetrack.case import Case
from fetrack.integrators.columns import DofColumns
from fetrack.model import Model, build_model
from fetrack.run.lateral_consist_track import LateralConsistTrack
from fetrack.run.lateral_track import LateralCarTrack, LateralState, rail_dofs
from fetrack.run.rail_window import RailWindowColumns
from fetrack.run.static import solve_track_static
from fetrack.run.track import track_newmark
from fetrack.vehicle.contact_geometry import WheelsetGeometry
from fetrack.vehicle.lateral_car import LateralCar, point_rows
from fetrack.vehicle.lateral_consist import LateralConsist, tight_lock_coupler
from fetrack.vehicle.lateral_dynamics import RigidTrackCar
from fetrack.vehicle.lateral_presets import crh3_lateral_car
from fetrack.vehicle.profiles import conical_wheel, rail_60e1, s1002_wheel
from fetrack.vehicle.wheel_rail import WheelRailTable

G = 9.81
DT = 2e-4
E_FAR = 30.0  # coupler end distance of the far-apart pair: cars 60 m apart
LENGTH = 130.0
X0 = 95.0  # car 0's centre


@functools.cache
def _model() -> Model:
    case = Case.from_dict(
        {
            "name": "lateral-consist-track",
            "analysis": {"type": "static"},
            "rail": {
                "count": 2,
                "element_length": 0.3,
                "section": {
                    "E": 2.059e11,
                    "A": 7.745e-3,
                    "Iy": 3.217e-5,
                    "Iz": 5.24e-6,
                    "rho": 7829.6,
                    "J": 2.473346e-6,
                },
            },
            "railpads": {
                "k": 6e7,
                "c": 7.5e4,
                "lateral_stiffness": 3e7,
                "rotational_stiffness": 1.2e5,
            },
            "segments": [
                {"name": "t", "x0": 0.0, "x1": LENGTH, "type": "rigid", "rail_seat_spacing": 0.6}
            ],
        }
    )
    return build_model(case)


@functools.cache
def _car() -> tuple[LateralCar, WheelRailTable]:
    car = LateralCar.build(crh3_lateral_car()[0])
    geo = WheelsetGeometry(s1002_wheel(), rail_60e1())
    return car, WheelRailTable.from_geometry(geo, car.total_mass * G / 8.0)


def _zero_track_force(model: Model) -> object:
    n = model.track()[1].n_dofs
    return lambda t: np.zeros(n)


def _consist(
    runs: list[RigidTrackCar], stiffness_y: float = 0.0, **kw: object
) -> LateralConsistTrack:
    model = _model()
    car = runs[0].car
    coupler = replace(
        tight_lock_coupler(E_FAR),
        stiffness=(stiffness_y, 0.0, 0.0, 0.0, 0.0),
        damping=(0.0,) * 5,
        lateral_damper=0.0,
        longitudinal_damper=0.0,
    )
    cs = LateralConsist.build([car] * len(runs), coupler)
    newmark = track_newmark(model, DT)
    return LateralConsistTrack(
        model,
        cs,
        runs,
        newmark,
        _zero_track_force(model),
        X0,
        **kw,  # type: ignore[arg-type]
    )


def _single(run: RigidTrackCar, x_centre: float) -> tuple[LateralCarTrack, LateralState]:
    model = _model()
    system = LateralCarTrack(
        model,
        run,
        track_newmark(model, DT),
        _zero_track_force(model),
        x_centre,  # type: ignore[arg-type]
    )
    return system, system.static_start(lambda rhs: solve_track_static(model, rhs))


def test_compiled_law_equals_the_numpy_law() -> None:
    car, table = _car()
    kappa = 1.0 / 7000.0
    runs = [RigidTrackCar(car, table, 97.0, kappa, -0.1)] * 2
    system = _consist(runs)
    reference = _consist(runs, compiled=False, window_tol=None)
    rng = np.random.default_rng(7)
    n = 70
    q = np.zeros(n)
    y = rng.uniform(-4e-3, 4e-3, 8)
    roll0, z0 = table.lookup(y)[:2]
    q[system.ws_dofs[:, 0]] = y
    q[system.ws_dofs[:, 1]] = z0 - rng.uniform(0.7e-4, 1.1e-4, 8)
    q[system.ws_dofs[:, 2]] = roll0 + rng.uniform(-2e-5, 2e-5, 8)
    q[system.ws_dofs[:, 4]] = rng.uniform(-1e-3, 1e-3, 8)
    qd = rng.normal(0.0, 0.05, n)
    meas = rng.normal(0.0, 1e-5, (8, 2, 3))
    rate = rng.normal(0.0, 1e-2, (8, 2, 3))
    got = system.contact(q, qd, meas, rate, 5e3)
    ref = reference.contact(q, qd, meas, rate)
    assert float(np.min(ref.forces.normal)) > 1e4  # every wheel in contact
    for name in ("generalised", "normal", "lateral", "vertical", "longitudinal"):
        np.testing.assert_allclose(
            getattr(got.forces, name), getattr(ref.forces, name), rtol=1e-11, atol=1e-6
        )
    np.testing.assert_allclose(got.load, ref.load, rtol=1e-11, atol=1e-6)
    # the Jacobian blocks against central differences of the numpy law
    h = 1e-8
    assert got.jac is not None
    for j in range(6):
        mp, mm, rp, rm = meas.copy(), meas.copy(), rate.copy(), rate.copy()
        mp[:, j // 3, j % 3] += h
        mm[:, j // 3, j % 3] -= h
        rp[:, j // 3, j % 3] += 5e3 * h
        rm[:, j // 3, j % 3] -= 5e3 * h
        d = (reference.contact(q, qd, mp, rp).load - reference.contact(q, qd, mm, rm).load) / (
            2 * h
        )
        np.testing.assert_allclose(got.jac[:, :, j], d.reshape(8, 6), rtol=2e-4, atol=1e3)


def test_windowed_columns_equal_whole_columns() -> None:
    model = _model()
    newmark = track_newmark(model, DT)
    win = RailWindowColumns(model, newmark.solve_effective, newmark.n, 1e-12)
    rows = rail_dofs(model)
    whole = DofColumns(newmark.solve_effective, newmark.n, len(rows), rows=rows)
    car, table = _car()
    system = _consist([RigidTrackCar(car, table, 50.0)] * 2)
    dofs, coef = system._flat_rows(0.013)
    a = win.compliance(dofs, coef)
    b = whole.compliance(dofs, coef, np.ones(dofs.shape[0], dtype=bool))
    assert 2 <= win.half < 60  # a window of a few metres on 0.3 m elements
    np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-10 * float(np.max(np.abs(b))))


def test_one_car_equals_the_single_car_coupling() -> None:
    car, table = _car()
    kappa = 1.0 / 7000.0
    run = RigidTrackCar(car, table, 97.0, kappa, -0.1, friction=0.3)
    single, s_ref = _single(run, X0)
    system = _consist([run])
    s = system.static_start(lambda rhs: solve_track_static(_model(), rhs))
    scale = float(np.max(np.abs(s_ref.rail_force)))
    np.testing.assert_allclose(s.rail_force, s_ref.rail_force, atol=1e-8 * scale)
    for _ in range(15):
        s, s_ref = system.step(s), single.step(s_ref)
    np.testing.assert_allclose(s.rail_force, s_ref.rail_force, atol=1e-7 * scale)
    np.testing.assert_allclose(s.car.u, s_ref.car.u, rtol=0.0, atol=1e-10)


@pytest.mark.slow
def test_zero_coupler_pair_is_two_single_cars(verification: VerificationRecorder) -> None:
    car, table = _car()
    kappa = 1.0 / 7000.0
    run = RigidTrackCar(car, table, 97.0, kappa, -0.1, friction=0.3)
    system = _consist([run, run])
    s = system.static_start(lambda rhs: solve_track_static(_model(), rhs))
    singles = [_single(run, float(x)) for x in system.car_x(0.0)]
    for _ in range(20):
        s = system.step(s)
        singles = [(a, a.step(b)) for a, b in singles]
    ref = np.concatenate([b.rail_force for _, b in singles])
    scale = float(np.max(np.abs(ref)))
    err = float(np.max(np.abs(s.rail_force - ref))) / scale
    # the track is linear: the pair's rails are the two single cars' superposed
    u_ref = singles[0][1].track.displacement + singles[1][1].track.displacement
    u_err = float(np.max(np.abs(s.track.displacement - u_ref)) / np.max(np.abs(u_ref)))
    q_ref = np.concatenate([b.car.u for _, b in singles])
    np.testing.assert_allclose(s.car.u, q_ref, rtol=0.0, atol=1e-9)
    assert err < 1e-6
    assert u_err < 1e-6
    verification.record(
        component="consist of lateral cars on the flexible track (zero coupler)",
        reference="two single cars run separately by the one-car coupling (LateralCarTrack), "
        "their track displacements superposed; cars 60 m apart, 350 km/h, R = 7000 m",
        quantity="wheel–rail loads and rail displacements after 20 steps (of the largest)",
        measured_error=max(err, u_err),
        tolerance=1e-6,
    )


@pytest.mark.slow
def test_coupled_pair_statics_on_the_flexible_track(verification: VerificationRecorder) -> None:
    car, table = _car()
    ky, wind, crawl = 5e6, 30e3, 5.0
    e, zeta = E_FAR, tight_lock_coupler().height - car.body_z[0]
    ga = point_rows(0, (-e, 0.0, zeta))[1]
    gb = point_rows(0, (e, 0.0, zeta))[1]
    push = np.zeros(35)
    push[0] = wind
    base = RigidTrackCar(car, table, crawl)
    system = _consist([replace(base, external=push), base], stiffness_y=ky)
    xa, xb = (float(x) for x in system.car_x(0.0))
    s = system.static_start(lambda rhs: solve_track_static(_model(), rhs))
    got = float(system.consist.coupler_forces(s.car.u)[0, 0])

    def gap(p: float) -> float:
        ua = float(ga @ _single(replace(base, external=push - p * ga), xa)[1].car.u)
        ub = float(gb @ _single(replace(base, external=p * gb), xb)[1].car.u)
        return p - ky * (ua - ub)

    # one secant-Newton step from the consist's force: gap is nearly linear in P, so the
    # root's error is second order in the (small) correction
    g0, g1 = gap(got), gap(1.01 * got)
    p_ref = got - g0 * 0.01 * got / (g1 - g0)
    assert 0.02 * wind < got < 0.95 * wind
    assert got == pytest.approx(p_ref, rel=1e-5)
    # at crawl speed the pair stays in that equilibrium
    for _ in range(10):
        s = system.step(s)
    assert float(system.consist.coupler_forces(s.car.u)[0, 0]) == pytest.approx(p_ref, rel=1e-4)
    verification.record(
        component="consist of lateral cars on the flexible track (coupler statics)",
        reference="hand statics of the pair: P = k_y (u_A − u_B) from two single cars on the "
        "flexible track (LateralCarTrack) loaded by ∓P at the coupling point (scalar root)",
        quantity="lateral coupler force under a 30 kN cross-wind on car 0, crawl speed",
        measured_error=abs(got - p_ref) / abs(p_ref),
        tolerance=1e-5,
    )


def test_cached_table_is_the_computed_one(tmp_path: Path) -> None:
    geo = WheelsetGeometry(conical_wheel(0.05), rail_60e1())
    fresh = WheelRailTable.from_geometry(geo, 7e4, n=41)
    first = WheelRailTable.cached(geo, 7e4, tmp_path, n=41)
    assert len(list(tmp_path.glob("wheel_rail_*.npz"))) == 1
    again = WheelRailTable.cached(geo, 7e4, tmp_path, n=41)  # read back
    for t in (first, again):
        for name in ("y", "roll", "height", "eta", "radius", "angle"):
            np.testing.assert_array_equal(getattr(t, name), getattr(fresh, name))
        assert (t.hertz, t.f11, t.f22, t.reference_load) == (
            fresh.hertz,
            fresh.f11,
            fresh.f22,
            fresh.reference_load,
        )
    # another load is another table
    other = WheelRailTable.cached(geo, 8e4, tmp_path, n=41)
    assert other.hertz != fresh.hertz or other.f22 != fresh.f22
    assert len(list(tmp_path.glob("wheel_rail_*.npz"))) == 2
