"""The CRH3 car's carbody acceleration over a long-wave profile at 350 km/h against a
separately written rigid-wheel car (issue 14, seed 003's carbody-acceleration gap).

Seed 003 reports 0.135 g of carbody vertical acceleration at 10 mm settlement and 350 km/h;
fetrack's members give 0.0235 g (docs/seed-003.md). This test checks the vehicle side of that
number: one ``CRH3`` car (the preset, Velaro E data) runs at 350 km/h on a rigid rail over a
sinusoidal profile of 5 mm amplitude and a 24.7 m wavelength (the pier spacing of the 24 m
bridge: 3.9 Hz), faded in over one wavelength. The reference is the car's six body DOFs
(carbody bounce and pitch, two bogies' bounce and pitch) with the wheels following the profile
exactly, integrated by ``scipy.signal.lsim`` from the static state: written here from the
preset's published values, nothing from ``fetrack.vehicle``. Hertz contact and the wheelset
masses are left out of it (their modes lie above 100 Hz, the excitation at 3.9 Hz).

The closed-form steady state of the same six DOFs (``(K − ω²M + iωC) q = f``), quoted in
docs/seed-003.md, gives 0.019 g at the carbody centre and 0.054 g above the bogies for this
profile: a 24.7 m wave puts the bogies 17.375 m apart nearly in opposition, so the car pitches
more than it bounces.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.signal import StateSpace, lsim

from fetrack.case import Case
from fetrack.errors import CaseError
from fetrack.model import build_model
from fetrack.run import simulate

FloatArray = NDArray[np.float64]

SPEED = 350 / 3.6
AMPLITUDE, WAVELENGTH = 5e-3, 24.7
X_LEAD, X_FADE = 21.0, 25.0  # the leading wheelset at t = 0; the profile starts ahead of it
T_END, DT = 1.6, 1e-3
# the preset's published values (Goicolea 2014, Velaro E motor coach): carbody, bogie masses
# and pitch inertias; secondary per bogie, primary per wheelset (k N/m, c N s/m); half bogie
# distance and half wheelbase (m)
MC, JC, MT, JT = 47800.0, 1.957888e6, 3500.0, 1715.0
KS, CS, KP, CP = 2 * 350e3, 2 * 20e3, 2 * 1.2e6, 2 * 10e3
LC, LT = 17.375 / 2, 1.25
WHEELS = np.array([0.0, 2 * LT, 2 * LC, 2 * LC + 2 * LT])  # behind the leading wheelset, m


def profile(x: FloatArray) -> FloatArray:
    """``r(x)`` (m): the sinusoid faded in over one wavelength from ``X_FADE``."""
    s = np.clip((x - X_FADE) / WAVELENGTH, 0.0, 1.0)
    fade = 0.5 * (1.0 - np.cos(np.pi * s))
    return AMPLITUDE * fade * np.sin(2 * np.pi * (x - X_FADE) / WAVELENGTH)


def case_text(csv: Path) -> str:
    return f"""
name = "crh3-long-wave"
[analysis]
type = "dynamic"
t_end = {T_END}
dt = {DT}
gravity = true
plane = "vertical"
[rail]
count = 1
element_length = 0.5
section = {{ E = 2.1e11, A = 7.7e-3, Iy = 1.0, Iz = 1.0, rho = 7850.0 }}
[railpads]
k = 1e14
[[segments]]
name = "rigid"
x0 = 0.0
x1 = {X_LEAD + SPEED * T_END + 4.0}
type = "rigid"
rail_seat_spacing = 0.5
[vehicle]
preset = "CRH3"
speed = {SPEED}
x0 = {X_LEAD}
[[irregularities]]
type = "csv"
file = "{csv}"
[[probes]]
name = "body"
quantity = "carbody.az"
[[probes]]
name = "front"
quantity = "carbody.az"
offset = {LC}
[[probes]]
name = "rear"
quantity = "carbody.az"
offset = {-LC}
"""


def rigid_wheel_car(t: FloatArray, offset: float = 0.0) -> FloatArray:
    """Carbody acceleration (m/s², z up) at the point ``offset`` m ahead of its centre, of
    the six body DOFs, the wheels on the profile, from rest at the static state."""
    n = 6  # zc, pitch_c, z1, pitch_1, z2, pitch_2; a point a m ahead moves z − a·pitch
    mass = np.diag([MC, JC, MT, JT, MT, JT])
    K, C = np.zeros((n, n)), np.zeros((n, n))
    bk, bc = np.zeros((n, 4)), np.zeros((n, 4))
    for bogie, a in ((2, LC), (4, -LC)):
        e = np.zeros(n)
        e[[0, 1, bogie]] = (1.0, -a, -1.0)  # carbody point minus bogie
        K += KS * np.outer(e, e)
        C += CS * np.outer(e, e)
        for j, b in enumerate((LT, -LT)):
            e = np.zeros(n)
            e[[bogie, bogie + 1]] = (1.0, -b)  # bogie point minus its wheel's height
            K += KP * np.outer(e, e)
            C += CP * np.outer(e, e)
            wheel = (0 if a > 0 else 2) + j
            bk[:, wheel] += KP * e
            bc[:, wheel] += CP * e
    inv = np.linalg.inv(mass)
    a_mat = np.block([[np.zeros((n, n)), np.eye(n)], [-inv @ K, -inv @ C]])
    b_mat = np.vstack([np.zeros((n, 8)), np.hstack([inv @ bk, inv @ bc])])
    x = X_LEAD + SPEED * t[:, None] - WHEELS[None, :]
    h = 1e-4
    heights = profile(x)
    rates = SPEED * (profile(x + h) - profile(x - h)) / (2 * h)
    point = np.zeros(2 * n)
    point[[n, n + 1]] = (1.0, -offset)  # z̈ − offset θ̈
    system = StateSpace(a_mat, b_mat, point @ a_mat[None, :, :], point @ b_mat[None, :, :])
    _, y, _ = lsim(system, np.hstack([heights, rates]), t)
    return np.asarray(y, dtype=np.float64).ravel()


def harmonic_amplitudes() -> tuple[float, float]:
    """Closed-form steady state of the same six DOFs under ``r = A sin(kx)``: the carbody
    acceleration amplitudes (m/s²) at its centre and the larger above a bogie."""
    n = 6
    w = 2 * np.pi * SPEED / WAVELENGTH
    mass = np.diag([MC, JC, MT, JT, MT, JT])
    dyn = np.zeros((n, n), dtype=complex)
    f = np.zeros(n, dtype=complex)
    for bogie, a in ((2, LC), (4, -LC)):
        e = np.zeros(n)
        e[[0, 1, bogie]] = (1.0, -a, -1.0)
        dyn += (KS + 1j * w * CS) * np.outer(e, e)
        for b in (LT, -LT):
            e = np.zeros(n)
            e[[bogie, bogie + 1]] = (1.0, -b)
            dyn += (KP + 1j * w * CP) * np.outer(e, e)
            # the wheel a + b ahead of the centre meets the wave earlier: phase + k (a + b)
            f += (KP + 1j * w * CP) * e * AMPLITUDE * np.exp(1j * 2 * np.pi * (a + b) / WAVELENGTH)
    q = np.linalg.solve(dyn - w**2 * mass, f)
    acc = w**2 * q
    return float(abs(acc[0])), float(max(abs(acc[0] - LC * acc[1]), abs(acc[0] + LC * acc[1])))


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory):
    folder = tmp_path_factory.mktemp("crh3")
    x = np.arange(0.0, X_LEAD + SPEED * T_END + 8.0, 0.02)
    csv = folder / "profile.csv"
    np.savetxt(
        csv, np.column_stack([x, profile(x)]), delimiter=",", header="x [m], z [m]", comments=""
    )
    return simulate(build_model(Case.from_toml_string(case_text(csv))))


def test_carbody_acceleration_against_the_rigid_wheel_car(run, verification):
    """fetrack's ``carbody.az`` history within 2 % of the reference's peak (about 0.02 g)."""
    assert run.status.value == "completed", run.message
    t = np.asarray(run.time, dtype=np.float64)
    ref = rigid_wheel_car(t)
    got = np.asarray(run.probe("body"), dtype=np.float64)
    peak = float(np.abs(ref).max())
    assert 0.1 < peak < 0.4  # ~0.02 g: the scale of fetrack's seed-003 members, not 0.135 g
    error = float(np.abs(got - ref).max() / peak)
    print(f"peak {peak / 9.81:.4f} g, error {error:.2e}")
    assert error < 0.02
    verification.record(
        component="CRH3 preset: carbody acceleration over a long-wave profile (seed 003)",
        reference="rigid-wheel 6-DOF car (scipy lsim), written from the published values",
        quantity="carbody.az history at 350 km/h, 24.7 m wave, error / peak",
        measured_error=error,
        tolerance=0.02,
    )


def test_carbody_acceleration_above_the_bogies(run, verification):
    """``carbody.az`` with ``offset`` = ± the bogie half distance: the points above the bogies,
    ``z̈ ∓ l_c θ̈``, within 2 % of the reference's peak (about 0.05 g: the pitch the 24.7 m
    wave excites makes them 2.5 times the centre's)."""
    t = np.asarray(run.time, dtype=np.float64)
    errors = []
    for name, offset in (("front", LC), ("rear", -LC)):
        ref = rigid_wheel_car(t, offset)
        peak = float(np.abs(ref).max())
        assert peak > 2 * float(np.abs(rigid_wheel_car(t)).max())
        errors.append(float(np.abs(np.asarray(run.probe(name)) - ref).max() / peak))
    print(errors)
    assert max(errors) < 0.02
    verification.record(
        component="CRH3 preset: carbody acceleration over a long-wave profile (seed 003)",
        reference="rigid-wheel 6-DOF car (scipy lsim), written from the published values",
        quantity="carbody.az with offset = ±l_c (above the bogies), error / peak",
        measured_error=max(errors),
        tolerance=0.02,
    )


def test_offset_is_refused_where_it_means_nothing(tmp_path):
    """``offset`` on a probe other than ``carbody.az`` is an error naming the field."""
    csv = tmp_path / "profile.csv"
    np.savetxt(csv, [[0.0, 0.0], [100.0, 0.0]], delimiter=",", header="x [m], z [m]", comments="")
    rail = case_text(csv) + '[[probes]]\nname = "r"\nquantity = "rail.uz"\nx = 30.0\noffset = 1.0\n'
    with pytest.raises(CaseError, match=re.escape("offset = 1.0 is only used by 'carbody.az'")):
        Case.from_toml_string(rail)


def test_closed_form_steady_state_is_what_the_reference_tends_to():
    """The reference's last wave (after 1.6 s the bounce transient of the fade-in has decayed
    to a few per cent) against the closed-form steady amplitude at the carbody centre."""
    t = np.arange(0.0, 6.0, 1e-3)
    ref = rigid_wheel_car(t)
    centre, above_bogie = harmonic_amplitudes()
    last = ref[t > 6.0 - WAVELENGTH / SPEED]
    assert np.abs(last).max() == pytest.approx(centre, rel=0.02)
    assert centre / 9.81 == pytest.approx(0.0192, abs=5e-4)
    assert above_bogie / 9.81 == pytest.approx(0.0537, abs=5e-4)
