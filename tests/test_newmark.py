"""Newmark-β: energy, order of accuracy, closed-form SDOF responses, modal references.

References are independent of the integrator: scipy.linalg.eigh modal solutions and textbook
closed-form SDOF responses.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
from verification_report import VerificationRecorder

from fetrack.errors import CaseError, SolverError
from fetrack.integrators.newmark import Newmark, NewmarkParameters, NewmarkState
from fetrack.linsolve import SolverKind, pardiso_available

KINDS = [
    pytest.param(
        SolverKind.PARDISO,
        marks=pytest.mark.skipif(not pardiso_available(), reason="MKL PARDISO not loadable"),
        id="pardiso",
    ),
    pytest.param(SolverKind.SUPERLU, id="superlu"),
]


def chain(masses: np.ndarray, springs: np.ndarray) -> tuple[sp.csr_array, sp.csr_array]:
    """Fixed–free spring–mass chain: spring i joins DOF i−1 (ground for i = 0) and DOF i.

    Returns the lumped mass (kg) and stiffness (N/m) matrices.
    """
    n = masses.size
    k = np.zeros((n, n))
    for i, ki in enumerate(springs):
        k[i, i] += ki
        if i > 0:
            k[i - 1, i - 1] += ki
            k[i - 1, i] -= ki
            k[i, i - 1] -= ki
    return sp.csr_array(sp.diags_array(masses)), sp.csr_array(k)


def random_chain(n: int, seed: int) -> tuple[sp.csr_array, sp.csr_array]:
    rng = np.random.default_rng(seed)
    return chain(rng.uniform(1.0, 2.0, n), rng.uniform(50.0, 150.0, n))


def modal_free_vibration(m, k, u0, v0, t):
    """Exact undamped response u(t) by generalized eigen-decomposition (K φ = ω² M φ)."""
    lam, phi = sla.eigh(k.toarray(), m.toarray())  # phiᵀ M phi = I
    omega = np.sqrt(lam)
    q0 = phi.T @ (m @ u0)
    qd0 = phi.T @ (m @ v0)
    q = q0 * np.cos(omega * t) + qd0 / omega * np.sin(omega * t)
    return phi @ q


def sdof_step_response(m, c, k, f0, t):
    """Closed-form response of an underdamped SDOF at rest to a step force f0 at t = 0."""
    omega = math.sqrt(k / m)
    zeta = c / (2.0 * math.sqrt(k * m))
    wd = omega * math.sqrt(1.0 - zeta**2)
    decay = np.exp(-zeta * omega * t)
    return (
        f0 / k * (1.0 - decay * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)))
    )


def sdof_harmonic_response(omega, zeta, p, big_omega, t):
    """Closed-form response of q'' + 2ζωq' + ω²q = p sin(Ωt) from rest (ζ < 1)."""
    d = (omega**2 - big_omega**2) ** 2 + (2 * zeta * omega * big_omega) ** 2
    a = p * (omega**2 - big_omega**2) / d  # steady state: a sin + b cos
    b = -p * 2 * zeta * omega * big_omega / d
    wd = omega * np.sqrt(1 - zeta**2)
    c1 = -b  # u(0) = 0
    c2 = (zeta * omega * c1 - big_omega * a) / wd  # u'(0) = 0
    steady = a * np.sin(big_omega * t) + b * np.cos(big_omega * t)
    return steady + np.exp(-zeta * omega * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t))


def run(integ: Newmark, state: NewmarkState, force, n_steps: int) -> list[NewmarkState]:
    states = [state]
    for _ in range(n_steps):
        state = integ.step(state, force(state.time + integ.dt))
        states.append(state)
    return states


# ------------------------------------------------------------------------- energy and order


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("consistent_mass", [False, True])
def test_average_acceleration_conserves_energy(
    kind: SolverKind, consistent_mass: bool, verification: VerificationRecorder
) -> None:
    m, k = random_chain(20, seed=1)
    if consistent_mass:  # tridiagonal SPD mass: init() must factorise M
        tri = sp.diags_array([np.ones(19), 2 * np.ones(20), np.ones(19)], offsets=[-1, 0, 1])
        m = sp.csr_array(m + 0.1 * tri)  # tri(1, 2, 1) is positive definite
    omega_max = math.sqrt(sla.eigh(k.toarray(), m.toarray(), eigvals_only=True)[-1])
    dt = 0.8 / omega_max  # large ω Δt: conservation is exact, not an accuracy effect
    rng = np.random.default_rng(2)
    u0, v0 = rng.standard_normal(20), rng.standard_normal(20)
    zero = np.zeros(20)
    with Newmark(m, None, k, dt, solver=kind) as integ:
        state = integ.init(u0, v0, zero)
        np.testing.assert_allclose(m @ state.acceleration, -(k @ u0), rtol=1e-12, atol=1e-12)
        e0 = integ.kinetic_energy(state) + integ.strain_energy(state)
        worst = 0.0
        for _ in range(10_000):
            state = integ.step(state, zero)
            e = integ.kinetic_energy(state) + integ.strain_energy(state)
            worst = max(worst, abs(e - e0) / e0)
    assert worst < 1e-10
    verification.record(
        component="Newmark average acceleration (β = 1/4, γ = 1/2)",
        reference="exact conservation of the energy of an undamped linear chain",
        quantity="largest relative energy drift over 10 000 steps at ω_max Δt = 0.8",
        measured_error=worst,
        tolerance=1e-10,
    )
    assert state.time == pytest.approx(10_000 * dt, rel=1e-12)


def test_energy_helpers_match_definitions() -> None:
    m, k = random_chain(5, seed=3)
    kx = sp.diags_array(np.full(5, 7.0))
    integ = Newmark(m, None, k, 0.01, extra_stiffness=kx, solver="superlu")
    u, v = np.arange(5.0), np.linspace(-1, 1, 5)
    s = NewmarkState(0.0, u, v, np.zeros(5))
    assert integ.kinetic_energy(s) == pytest.approx(0.5 * v @ m.toarray() @ v, rel=1e-14)
    assert integ.strain_energy(s) == pytest.approx(0.5 * u @ k.toarray() @ u, rel=1e-14)
    assert integ.strain_energy(s, include_extra=True) == pytest.approx(
        0.5 * u @ (k.toarray() + 7.0 * np.eye(5)) @ u, rel=1e-14
    )


def observed_orders(errors: list[float]) -> np.ndarray:
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


def test_second_order_convergence_against_modal_solution(
    verification: VerificationRecorder,
) -> None:
    m, k = random_chain(20, seed=4)
    rng = np.random.default_rng(5)
    u0, v0 = rng.standard_normal(20), rng.standard_normal(20)
    t_end = 4.0
    u_exact = modal_free_vibration(m, k, u0, v0, t_end)
    errors = []
    for n_steps in (400, 800, 1600, 3200):  # ω_max Δt ≈ 0.16 … 0.02: asymptotic range
        integ = Newmark(m, None, k, t_end / n_steps)
        state = integ.init(u0, v0, np.zeros(20))
        for _ in range(n_steps):
            state = integ.step(state, np.zeros(20))
        errors.append(np.abs(state.displacement - u_exact).max() / np.abs(u_exact).max())
    orders = observed_orders(errors)
    assert np.all(np.abs(orders - 2.0) < 0.1), orders
    # phase error of the highest mode, ω³ Δt² t / 12 ≈ 2e-3 at Δt = t_end/3200
    assert errors[-1] < 2e-3
    component = "Newmark average acceleration, free vibration of a 20-DOF chain"
    reference = "modal solution by scipy.linalg.eigh"
    verification.record(
        component=component,
        reference=reference,
        quantity="observed order of convergence, |p − 2|",
        measured_error=float(np.max(np.abs(orders - 2.0))),
        tolerance=0.1,
    )
    verification.record(
        component=component,
        reference=reference,
        quantity="displacement at t = 4 s, Δt = t/3200, error / largest displacement",
        measured_error=float(errors[-1]),
        tolerance=2e-3,
    )


def test_numerically_damped_newmark_is_first_order(verification: VerificationRecorder) -> None:
    """γ > 1/2 trades accuracy for high-frequency dissipation: order 1."""
    m, k = random_chain(10, seed=6)
    u0 = np.random.default_rng(7).standard_normal(10)
    t_end = 2.0
    u_exact = modal_free_vibration(m, k, u0, np.zeros(10), t_end)
    params = NewmarkParameters(beta=0.3025, gamma=0.6)
    errors = []
    for n_steps in (1600, 3200, 6400, 12800):
        integ = Newmark(m, None, k, t_end / n_steps, params)
        state = integ.init(u0, np.zeros(10), np.zeros(10))
        for _ in range(n_steps):
            state = integ.step(state, np.zeros(10))
        errors.append(np.abs(state.displacement - u_exact).max())
    orders = observed_orders(errors)
    assert np.all(np.abs(orders - 1.0) < 0.1), orders
    verification.record(
        component="Newmark with numerical damping (γ = 0.6)",
        reference="modal solution; first-order accuracy for γ > 1/2",
        quantity="observed order of convergence, |p − 1|",
        measured_error=float(np.max(np.abs(orders - 1.0))),
        tolerance=0.1,
    )


# --------------------------------------------------------------------- closed-form SDOF cases


@pytest.mark.parametrize("kind", KINDS)
def test_damped_sdof_step_load(kind: SolverKind, verification: VerificationRecorder) -> None:
    mass, stiff, f0 = 2.0, 800.0, 10.0  # ω = 20 rad/s
    zeta = 0.05
    damp = 2 * zeta * math.sqrt(stiff * mass)
    omega = math.sqrt(stiff / mass)
    t_end = 2.0  # about 6 periods
    m, c, k = (sp.csr_array(np.array([[x]])) for x in (mass, damp, stiff))
    errors = []
    for dt in (1e-3, 5e-4):
        integ = Newmark(m, c, k, dt, solver=kind)
        state = integ.init([0.0], [0.0], [f0])
        assert state.acceleration[0] == pytest.approx(f0 / mass, rel=1e-14)
        states = run(integ, state, lambda t: np.array([f0]), round(t_end / dt))
        t = np.array([s.time for s in states])
        u = np.array([s.displacement[0] for s in states])
        errors.append(np.abs(u - sdof_step_response(mass, damp, stiff, f0, t)).max())
        # Trapezoidal-rule period error ≈ (ωΔt)²/12 per radian: phase lag (ωΔt)² ω t / 12 on
        # a transient of amplitude ≤ f0/k; a factor 2 for the damping terms.
        bound = 2.0 * (omega * dt) ** 2 * omega * t_end / 12.0 * f0 / stiff
        assert errors[-1] < bound
        verification.record(
            component="Newmark, damped single-DOF oscillator under a step force",
            reference="closed-form underdamped step response",
            quantity="largest displacement error / trapezoidal phase-error bound 2(ωΔt)²ωt/12·f₀/k",
            measured_error=errors[-1] / bound,
            tolerance=1.0,
        )
        assert u[-1] == pytest.approx(sdof_step_response(mass, damp, stiff, f0, t_end), abs=bound)
    assert abs(observed_orders(errors)[0] - 2.0) < 0.1
    verification.record(
        component="Newmark, damped single-DOF oscillator under a step force",
        reference="closed-form underdamped step response; second-order accuracy",
        quantity="observed order of convergence, |p − 2|",
        measured_error=abs(observed_orders(errors)[0] - 2.0),
        tolerance=0.1,
    )


def test_forced_harmonic_mdof_with_rayleigh_damping(verification: VerificationRecorder) -> None:
    """Chain under a tip force p sin(Ωt) from rest, against modal closed-form responses."""
    m, k = random_chain(10, seed=8)
    lam, phi = sla.eigh(k.toarray(), m.toarray())
    omega = np.sqrt(lam)
    alpha, beta_r = 0.2, 2e-4  # Rayleigh C = αM + βK: modal ζ_i = α/(2ω_i) + β ω_i / 2
    zeta = alpha / (2 * omega) + beta_r * omega / 2
    assert zeta.max() < 1.0
    c = sp.csr_array(alpha * m + beta_r * k)
    p = np.zeros(10)
    p[-1] = 50.0  # N at the free end
    big_omega = 0.8 * omega[1]  # between the first two modes
    t_end = 3.0

    def u_exact(t: float) -> np.ndarray:
        q = sdof_harmonic_response(omega, zeta, phi.T @ p, big_omega, t)
        return phi @ q

    errors = []
    for n_steps in (1000, 2000, 4000):
        integ = Newmark(m, c, k, t_end / n_steps)
        state = integ.init(np.zeros(10), np.zeros(10), np.zeros(10))
        states = run(integ, state, lambda t: p * math.sin(big_omega * t), n_steps)
        errs = [np.abs(s.displacement - u_exact(s.time)).max() for s in states[:: n_steps // 50]]
        errors.append(max(errs))
    scale = np.abs(u_exact(t_end)).max()
    assert errors[-1] < 1e-4 * scale
    orders = observed_orders(errors)
    assert np.all(np.abs(orders - 2.0) < 0.1), orders
    component = "Newmark, harmonically forced chain with Rayleigh damping"
    verification.record(
        component=component,
        reference="modal closed-form forced responses from rest",
        quantity="largest displacement error over 3 s / final displacement amplitude",
        measured_error=float(errors[-1] / scale),
        tolerance=1e-4,
    )
    verification.record(
        component=component,
        reference="modal closed-form forced responses; second-order accuracy",
        quantity="observed order of convergence, |p − 2|",
        measured_error=float(np.max(np.abs(orders - 2.0))),
        tolerance=0.1,
    )


# ------------------------------------------------------------------------ stability limits


def test_linear_acceleration_stability_limit(verification: VerificationRecorder) -> None:
    """β = 1/6: bounded just below ω Δt = 2√3, growing just above."""
    params = NewmarkParameters.linear_acceleration()
    limit = params.critical_omega_dt
    assert limit == pytest.approx(2 * math.sqrt(3))
    verification.record(
        component="Newmark linear acceleration (β = 1/6)",
        reference="closed-form stability limit ω Δt = 2√3 (bounded below, growing above)",
        quantity="critical ω Δt",
        measured_error=verification.relative_error(limit, 2 * math.sqrt(3)),
        tolerance=1e-6,
    )
    assert NewmarkParameters().critical_omega_dt == math.inf
    m, k = sp.csr_array([[1.0]]), sp.csr_array([[1.0]])  # ω = 1
    for ratio, grows in ((0.98, False), (1.02, True)):
        integ = Newmark(m, None, k, ratio * limit, params)
        state = integ.init([1.0], [0.0], [0.0])
        peak = 0.0
        for _ in range(400):
            state = integ.step(state, [0.0])
            peak = max(peak, abs(state.displacement[0]))
        assert bool(peak > 1e3) is grows, (ratio, peak)


# --------------------------------------------------------------- coupling building blocks


def test_step_equals_building_blocks() -> None:
    m, k = random_chain(8, seed=9)
    c = sp.csr_array(0.01 * k + 0.1 * m)
    integ = Newmark(m, c, k, 0.01)
    rng = np.random.default_rng(10)
    state = integ.init(rng.standard_normal(8), rng.standard_normal(8), rng.standard_normal(8))
    f1 = rng.standard_normal(8)
    a = integ.step(state, f1)
    rhs = integ.effective_rhs(state, f1)
    b = integ.finish(state, integ.solve_effective(rhs), state.time + integ.dt)
    for name in ("displacement", "velocity", "acceleration"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    # u_{n+1} satisfies the effective system, and a_{n+1} the equation of motion
    np.testing.assert_allclose(integ.effective_matrix @ a.displacement, rhs, rtol=1e-12)
    np.testing.assert_allclose(
        m @ a.acceleration + c @ a.velocity + k @ a.displacement, f1, atol=1e-10
    )
    # the velocity is affine in the new displacement: v1 = offset + γ Δt / (β Δt²) u1
    p = integ.parameters
    slope = p.gamma / (p.beta * integ.dt)
    np.testing.assert_allclose(
        integ.velocity_offset(state) + slope * a.displacement, a.velocity, rtol=1e-12, atol=1e-12
    )


def test_interface_force_iteration_matches_monolithic(verification: VerificationRecorder) -> None:
    """A spring to ground handled as an interface force, iterated with one factorisation."""
    m, k = random_chain(12, seed=11)
    ks = sp.csr_array((np.array([400.0]), (np.array([11]), np.array([11]))), shape=(12, 12))
    dt = 0.005
    rng = np.random.default_rng(12)
    u0, v0 = rng.standard_normal(12), rng.standard_normal(12)
    mono = Newmark(m, None, k + ks, dt)
    part = Newmark(m, None, k, dt)
    extra = Newmark(m, None, k, dt, extra_stiffness=ks)
    zero = np.zeros(12)
    s_mono = mono.init(u0, v0, zero)
    s_part = part.init(u0, v0, -(ks @ u0))  # interface force at t0
    s_extra = extra.init(u0, v0, zero)
    np.testing.assert_allclose(s_part.acceleration, s_mono.acceleration, rtol=1e-13)
    for _ in range(200):
        s_mono = mono.step(s_mono, zero)
        s_extra = extra.step(s_extra, zero)
        rhs = part.effective_rhs(s_part, zero)
        u = s_part.displacement
        for _ in range(100):  # fixed point on u_{n+1}: the interface law at n+1, not lagged
            u_new = part.solve_effective(rhs - ks @ u)
            if np.abs(u_new - u).max() < 1e-14 * np.abs(u_new).max():
                break
            u = u_new
        s_part = part.finish(s_part, u_new)
    scale = np.abs(s_mono.displacement).max()
    np.testing.assert_allclose(s_part.displacement, s_mono.displacement, atol=1e-12 * scale)
    np.testing.assert_allclose(s_extra.displacement, s_mono.displacement, atol=1e-12 * scale)
    verification.record(
        component="Newmark with an interface force iterated on one factorisation",
        reference="the monolithic Newmark solution with the spring assembled",
        quantity="displacements after 200 steps, error / largest (with assert_allclose's"
        " default rtol 1e-7)",
        measured_error=max(
            verification.absolute_error(s_part.displacement, s_mono.displacement),
            verification.absolute_error(s_extra.displacement, s_mono.displacement),
        )
        / scale,
        tolerance=1e-12 + 1e-7,
    )
    np.testing.assert_allclose(s_extra.velocity, s_mono.velocity, atol=1e-10 * scale)


# ------------------------------------------------------------------------ massless DOFs


def test_massless_dof_equals_static_condensation(verification: VerificationRecorder) -> None:
    """m1 —k— (massless node) —k— m3 behaves as m1 —k/2— m3 (series springs)."""
    kk = 100.0
    k_full = sp.csr_array(kk * np.array([[1, -1, 0], [-1, 2, -1], [0, -1, 1]], dtype=float))
    k_full = sp.csr_array(k_full + sp.diags_array([10.0, 0.0, 20.0]))  # ground springs
    m_full = sp.csr_array(sp.diags_array([1.0, 0.0, 2.0]))
    k_red = np.array([[kk / 2 + 10, -kk / 2], [-kk / 2, kk / 2 + 20]])
    m_red = np.diag([1.0, 2.0])
    u_m = np.array([0.3, -0.2])
    u_mid = u_m.mean()  # equilibrium of the massless node: 2u_mid = u1 + u3
    u0 = np.array([u_m[0], u_mid, u_m[1]])
    v0 = np.array([1.0, 0.0, -0.5])
    dt, n_steps = 0.002, 1500
    full = Newmark(m_full, None, k_full, dt)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # consistent start: no warning
        s = full.init(u0, v0, np.zeros(3))
    assert s.acceleration[1] == 0.0
    for _ in range(n_steps):
        s = full.step(s, np.zeros(3))
    ref = modal_free_vibration(
        sp.csr_array(m_red), sp.csr_array(k_red), u_m, v0[[0, 2]], dt * n_steps
    )
    # phase error ω³ Δt² t / 12 ≈ 1.5e-3 for ω ≈ 11 rad/s
    np.testing.assert_allclose(s.displacement[[0, 2]], ref, atol=3e-3 * np.abs(ref).max())
    verification.record(
        component="Newmark with massless DOFs",
        reference="modal solution of the statically condensed 2-DOF system",
        quantity="displacements after 3 s, error / largest (with assert_allclose's default"
        " rtol 1e-7)",
        measured_error=verification.absolute_error(s.displacement[[0, 2]], ref) / np.abs(ref).max(),
        tolerance=3e-3 + 1e-7,
    )
    red = Newmark(sp.csr_array(m_red), None, sp.csr_array(k_red), dt)
    r = red.init(u_m, v0[[0, 2]], np.zeros(2))
    for _ in range(n_steps):
        r = red.step(r, np.zeros(2))
    # same equations, different round-off path (condensation happens inside the factorisation)
    np.testing.assert_allclose(s.displacement[[0, 2]], r.displacement, rtol=0, atol=1e-10)
    verification.record(
        component="Newmark with massless DOFs",
        reference="Newmark on the statically condensed system",
        quantity="displacements after 3 s",
        measured_error=verification.absolute_error(s.displacement[[0, 2]], r.displacement),
        tolerance=1e-10,
        unit="m",
    )
    assert s.displacement[1] == pytest.approx(s.displacement[[0, 2]].mean(), abs=1e-12)


def test_massless_dof_out_of_balance_warns() -> None:
    k = sp.csr_array(100.0 * np.array([[2, -1], [-1, 2]], dtype=float))
    m = sp.csr_array(sp.diags_array([1.0, 0.0]))
    integ = Newmark(m, None, k, 0.01)
    with pytest.warns(UserWarning, match="massless"):
        s = integ.init([0.0, 0.1], [0.0, 0.0], [0.0, 0.0])
    assert s.acceleration[1] == 0.0
    assert s.acceleration[0] == pytest.approx(10.0)  # (0 − (−100·0.1)) / 1 kg


def test_given_initial_acceleration_is_used() -> None:
    m, k = random_chain(4, seed=13)
    integ = Newmark(m, None, k, 0.01)
    s = integ.init(np.ones(4), np.zeros(4), np.zeros(4), t0=2.5, a0=np.full(4, 3.0))
    assert s.time == 2.5
    np.testing.assert_array_equal(s.acceleration, 3.0)


def test_singular_effective_matrix_raises() -> None:
    k = sp.csr_array(np.array([[1.0, -1.0], [-1.0, 1.0]]))  # free–free, no mass
    with pytest.raises(SolverError, match="singular"):
        Newmark(sp.csr_array((2, 2)), None, k, 0.01)


def test_symmetric_and_general_factorizations_agree() -> None:
    m, k = random_chain(15, seed=14)
    c = sp.csr_array(0.02 * k)
    rng = np.random.default_rng(15)
    u0, v0 = rng.standard_normal(15), rng.standard_normal(15)
    spd = Newmark(m, c, k, 0.01)
    lu = Newmark(m, c, k, 0.01, symmetric=False)
    assert spd.factorization.symmetric and not lu.factorization.symmetric
    a, b = spd.init(u0, v0, np.zeros(15)), lu.init(u0, v0, np.zeros(15))
    for _ in range(100):
        a, b = spd.step(a, np.zeros(15)), lu.step(b, np.zeros(15))
    np.testing.assert_allclose(a.displacement, b.displacement, rtol=0, atol=1e-12)


# ------------------------------------------------------------------ parameters and state


@pytest.mark.parametrize(
    "kwargs", [{"beta": 0.0}, {"beta": -0.25}, {"gamma": 0.0}, {"beta": math.nan}, {"gamma": "x"}]
)
def test_parameters_must_be_positive(kwargs: dict) -> None:
    with pytest.raises(CaseError, match="must be a finite number > 0"):
        NewmarkParameters(**kwargs)
    assert issubclass(CaseError, ValueError)


def test_parameters_properties() -> None:
    p = NewmarkParameters()
    assert (p.beta, p.gamma) == (0.25, 0.5) and p.unconditionally_stable
    assert not NewmarkParameters.linear_acceleration().unconditionally_stable
    with pytest.warns(UserWarning, match="gamma"):
        assert NewmarkParameters(0.25, 0.4).critical_omega_dt == 0.0
    with pytest.raises(AttributeError):
        p.beta = 0.3  # type: ignore[misc]


def test_state_is_immutable_copy() -> None:
    u = np.zeros(3)
    s = NewmarkState(0.0, u, np.ones(3), np.ones(3))
    u[0] = 5.0
    assert s.displacement[0] == 0.0
    with pytest.raises(ValueError):
        s.displacement[0] = 1.0
    with pytest.raises(ValueError, match="shape"):
        NewmarkState(0.0, np.zeros(3), np.zeros(2), np.zeros(3))


def test_constructor_validation() -> None:
    m, k = random_chain(3, seed=16)
    with pytest.raises(ValueError, match="dt"):
        Newmark(m, None, k, 0.0)
    with pytest.raises(ValueError, match="mass"):
        Newmark(sp.eye_array(4), None, k, 0.01)
    integ = Newmark(m, None, k, 0.01)
    with pytest.raises(ValueError, match="f_next"):
        integ.step(integ.init(np.zeros(3), np.zeros(3), np.zeros(3)), np.zeros(4))
    integ.close()
    with pytest.raises(SolverError, match="closed"):
        integ.solve_effective(np.zeros(3))
