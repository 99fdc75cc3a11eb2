"""A consist of 35-DOF lateral cars with tight-lock couplers and inter-vehicle dampers.

References (independent of the consist's block assembly):
- the gap's matrix entries by hand (``k_y e² + k_ψ`` on a carbody's yaw, …) and the rigid motions
  of the whole train (translation, rigid yaw about any point) in the null space of K and C;
- cars with a coupler of zero stiffness and damping: two single
  :class:`~fetrack.vehicle.lateral_dynamics.RigidTrackCar` runs (statics, forces, eigenvalues);
- the equilibrium of the whole consist: at the balance speed the net lateral wheel–rail force
  vanishes, elsewhere it equals ``−M a``; the couplers' forces are internal;
- a hand statics of the pair under a cross-wind on car 0: the coupler force ``P`` solves
  ``P = k_y (u_A(P) − u_B(P))`` with ``u`` the coupling points' lateral displacements of two
  separately solved single cars loaded by ``∓P`` there (a scalar root).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from scipy.optimize import brentq
from verification_report import VerificationRecorder

from fetrack import cli
from fetrack.case import Case
from fetrack.errors import CaseError
from fetrack.model import build_model
from fetrack.run.lateral_system import build_lateral_track_system
from fetrack.vehicle.contact_geometry import WheelsetGeometry
from fetrack.vehicle.lateral_car import LateralCar, point_rows
from fetrack.vehicle.lateral_consist import (
    CouplerParameters,
    LateralConsist,
    RigidTrackConsist,
    tight_lock_coupler,
)
from fetrack.vehicle.lateral_dynamics import RigidTrackCar, cant_angle
from fetrack.vehicle.lateral_presets import crh3_lateral_car
from fetrack.vehicle.profiles import conical_wheel, rail_60e1
from fetrack.vehicle.wheel_rail import WheelRailTable

G = 9.81
R, CANT = 7000.0, 0.15


@pytest.fixture(scope="module")
def car() -> LateralCar:
    return LateralCar.build(crh3_lateral_car()[0])


@pytest.fixture(scope="module")
def table(car: LateralCar) -> WheelRailTable:
    geo = WheelsetGeometry(conical_wheel(0.05), rail_60e1())
    return WheelRailTable.from_geometry(geo, car.total_mass * G / 8.0, n=121)


def _runs(car: LateralCar, table: WheelRailTable, n: int, v: float, kappa: float = 0.0):
    phi = cant_angle(CANT, kappa) if kappa else 0.0
    return tuple(RigidTrackCar(car, table, v, kappa, phi) for _ in range(n))


def test_gap_matrices_by_hand_and_rigid_motions(car: LateralCar) -> None:
    cp = tight_lock_coupler()
    cs = LateralConsist.build([car] * 3, cp)
    k, c = cs.stiffness, cs.damping
    for a in (k, c):
        np.testing.assert_allclose(a, a.T, atol=1e-9 * np.max(np.abs(a)))
        assert np.min(np.linalg.eigvalsh(a)) > -1e-9 * np.max(np.abs(a))
    e, eta = cp.end_distance, cp.damper_half_spacing
    ky, _, _, _, kpsi = cp.stiffness
    # car 0 carbody lateral against car 1 carbody lateral: −k_y
    assert k[0, 35] == pytest.approx(-ky, rel=1e-12)
    # the middle car's carbody yaw: its own plus two gaps of k_y e² + k_ψ
    assert k[35 + 4, 35 + 4] - car.stiffness[4, 4] == pytest.approx(
        2 * (ky * e * e + kpsi), rel=1e-12
    )
    # its damping: couplers c_y e² + c_ψ, lateral damper c e², longitudinal pair 2 c η²
    cy, cpsi = cp.damping[0], cp.damping[4]
    per_gap = cy * e * e + cpsi + cp.lateral_damper * e * e + 2 * cp.longitudinal_damper * eta**2
    assert c[35 + 4, 35 + 4] - car.damping[4, 4] == pytest.approx(2 * per_gap, rel=1e-12)
    # rigid motions of the whole train: a shift in y and z, a rigid yaw about the front car
    n = 3 * 35
    for dof in (0, 1):
        q = np.zeros(n)
        q[dof::5] = 1.0
        for a in (k, c):
            assert np.max(np.abs(a @ q)) < 1e-6 * np.max(np.abs(a))
    q = np.zeros(n)
    for j in range(3):
        q[35 * j : 35 * j + 35 : 5] = cs.car_x[j] + car.body_x
        q[35 * j + 4 : 35 * j + 35 : 5] = 1.0
    for a in (k, c):
        assert np.max(np.abs(a @ q)) < 1e-6 * np.max(np.abs(a)) * 40.0
    np.testing.assert_allclose(cs.coupler_deflections(q), 0.0, atol=1e-12)


def test_zero_coupler_is_two_single_cars(car: LateralCar, table: WheelRailTable) -> None:
    zero = CouplerParameters(stiffness=(0.0,) * 5, damping=(0.0,) * 5, end_distance=12.5, height=1)
    v = 350.0 / 3.6
    runs = _runs(car, table, 2, v, 1.0 / R)
    pair = RigidTrackConsist(LateralConsist.build([car, car], zero), runs)
    q1 = runs[0].static_equilibrium()
    q = pair.static_equilibrium()
    np.testing.assert_allclose(q, np.concatenate([q1, q1]), atol=1e-9)
    rng = np.random.default_rng(3)
    x = q + 1e-3 * rng.standard_normal(q.size)
    xd = 1e-2 * rng.standard_normal(q.size)
    ref = np.concatenate([runs[0].forces(x[:35], xd[:35]), runs[1].forces(x[35:], xd[35:])])
    np.testing.assert_allclose(pair.forces(x, xd), ref, rtol=1e-12, atol=1e-6)
    # the linearised eigenvalues: the single car's, each twice (tangent track)
    tangent = _runs(car, table, 2, 60.0)
    single = np.linalg.eigvals(tangent[0].state_matrix())
    both = np.linalg.eigvals(
        RigidTrackConsist(LateralConsist.build([car, car], zero), tangent).state_matrix()
    )
    assert both.size == 2 * single.size
    scale = np.maximum(np.abs(single), 1.0)
    dist = np.array([np.sort(np.abs(both - s))[1] for s in single]) / scale
    assert float(np.max(dist)) < 1e-5


def test_consist_at_the_balance_speed(
    car: LateralCar, table: WheelRailTable, verification: VerificationRecorder
) -> None:
    kappa = 1.0 / R
    phi = cant_angle(CANT, kappa)
    balance = math.sqrt(G * R * math.tan(abs(phi)))
    cp = tight_lock_coupler()
    n = 3
    weight = n * car.total_mass * G
    zeros = np.zeros(35)
    nets = []
    for v in (balance, 350.0 / 3.6):
        runs = _runs(car, table, n, v, kappa)
        train = RigidTrackConsist(LateralConsist.build([car] * n, cp), runs)
        q = train.static_equilibrium()
        net = sum(
            float(r.contact(q[35 * j : 35 * j + 35], zeros).lateral.sum())
            for j, r in enumerate(runs)
        )
        accel = -G * math.sin(phi) - v * v * kappa * math.cos(phi)
        nets.append(abs(net + n * car.total_mass * accel) / weight)
        # the couplers are loaded (yaw articulation 2 κ e against k_ψ) yet internal
        # hand: the cars follow their tangents, so the articulation is ≈ 2 κ e
        moments = train.consist.coupler_forces(q, curvature=kappa)[:, 4]
        hand = cp.stiffness[4] * 2.0 * kappa * cp.end_distance
        np.testing.assert_allclose(moments, hand, rtol=0.01)
    assert max(nets) < 1e-6
    verification.record(
        component="consist of 35-DOF lateral cars on rigid track (steady curving)",
        reference="equilibrium of three coupled cars: Σ Q = −M a (0 at the balance speed), "
        "R = 7000 m, h = 150 mm",
        quantity="error of the net lateral wheel–rail force / consist weight",
        measured_error=max(nets),
        tolerance=1e-6,
    )


def test_coupler_force_against_pair_statics(
    car: LateralCar, table: WheelRailTable, verification: VerificationRecorder
) -> None:
    ky = 5e6
    cp = replace(tight_lock_coupler(), stiffness=(ky, 0.0, 0.0, 0.0, 0.0))
    e, zeta = cp.end_distance, cp.height - car.body_z[0]
    wind = 30e3  # N on car 0's carbody
    v = 60.0
    ga = point_rows(0, (-e, 0.0, zeta))[1]
    gb = point_rows(0, (e, 0.0, zeta))[1]
    push = np.zeros(35)
    push[0] = wind
    base = RigidTrackCar(car, table, v)

    def loaded(ext: np.ndarray) -> np.ndarray:
        return replace(base, external=ext).static_equilibrium()

    def gap(p: float) -> float:
        ua = float(ga @ loaded(push - p * ga))
        ub = float(gb @ loaded(p * gb))
        return p - ky * (ua - ub)

    p_ref = brentq(gap, 0.0, wind, xtol=1e-6)
    runs = (replace(base, external=push), base)
    pair = RigidTrackConsist(LateralConsist.build([car, car], cp), runs)
    q = pair.static_equilibrium()
    got = float(pair.consist.coupler_forces(q)[0, 0])
    assert got == pytest.approx(p_ref, rel=1e-5)
    np.testing.assert_allclose(q[35:], loaded(p_ref * gb), atol=1e-9)
    net = sum(
        float(r.contact(q[35 * j : 35 * j + 35], np.zeros(35)).lateral.sum())
        for j, r in enumerate(runs)
    )
    assert net == pytest.approx(-wind, rel=1e-6)
    assert 0.05 * wind < got < 0.95 * wind
    verification.record(
        component="consist of 35-DOF lateral cars on rigid track (coupler statics)",
        reference="hand statics of the pair: P = k_y (u_A − u_B) from two single cars loaded "
        "by ∓P at the coupling point (scalar root)",
        quantity="lateral coupler force under a 30 kN cross-wind on car 0",
        measured_error=verification.relative_error(got, p_ref),
        tolerance=1e-5,
    )


def test_bad_consist_input(car: LateralCar) -> None:
    with pytest.raises(ValueError, match="at least 1 car"):
        LateralConsist.build([], tight_lock_coupler())
    with pytest.raises(ValueError, match="stiffness"):
        replace(tight_lock_coupler(), stiffness=(1.0, -1.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="end_distance"):
        replace(tight_lock_coupler(), end_distance=0.0)
    cs = LateralConsist.build([car, car], tight_lock_coupler())
    with pytest.raises(IndexError, match="car 2"):
        cs.car_slice(2)


def _lateral_case(**vehicle: object) -> dict[str, object]:
    root = Path(__file__).resolve().parents[1]
    with open(root / "examples/seed002_lateral_car.toml", "rb") as fh:
        data = tomllib.load(fh)
    data["vehicle"] = dict(data["vehicle"], **vehicle)
    return data


@pytest.mark.parametrize(
    ("vehicle", "message"),
    [
        ({"lateral_cars": 0}, r"vehicle\.lateral_cars = 0.*\[1, 16\]"),
        ({"lateral_cars": 17}, r"vehicle\.lateral_cars = 17.*\[1, 16\]"),
        ({"lateral_cars": 8, "lateral": False}, r"vehicle\.lateral_cars = 8 needs"),
    ],
)
def test_bad_lateral_cars_names_the_field(
    vehicle: dict[str, object], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _lateral_case(**vehicle)
    with pytest.raises(CaseError, match=message):
        Case.from_dict(data)
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    assert cli.main(["check", str(path)]) == cli.EXIT_INPUT == 2
    assert "Traceback" not in capsys.readouterr().err


def test_consist_off_the_track_names_x0() -> None:
    # eight cars span 195 m of wheelsets: they do not fit on the example's 60 m of track
    case = Case.from_dict(_lateral_case(lateral_cars=8))
    assert case.vehicle is not None and case.vehicle.lateral_cars == 8
    with pytest.raises(CaseError, match=r"vehicle\.x0 = 28 m: the lateral car\(s\) span"):
        build_lateral_track_system(build_model(case))
