"""Mohr–Coulomb material: the compiled stress update and internal forces against references.

References (none uses the return algorithm under test):

* the closed-form triaxial failure stress
  ``σ1 = σ3 (1 + sin φ)/(1 − sin φ) + 2 c cos φ/(1 − sin φ)`` and the plastic dilation ratio
  ``Δε_lat/Δε_ax = −(1 + sin ψ)/(2 (1 − sin ψ))`` of a single hex8 element loaded by a
  prescribed axial displacement under a constant cell pressure;
* for associated flow, the closest point of the admissible set in the complementary-energy
  norm, found by scipy's SLSQP on all nine planes (six Mohr–Coulomb, three cut-offs);
* with ``c → ∞``: the linear element stiffness of scikit-fem (``K u``) and an explicit Zhai run
  with the linear matrix-free operator;
* the geostatic stress against the consistent gravity load (nodal equilibrium);
* the numpy reference of :mod:`fetrack.elements.mohr_coulomb` for the numba kernels (bit-level
  agreement is not expected: 1e-10).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize
from verification_report import VerificationRecorder

from fetrack.elements.hex8 import HEX_CORNERS, hex8_mass_lumped, hex8_stiffness
from fetrack.elements.mohr_coulomb import (
    MohrCoulomb,
    gauss_point_coordinates,
    geostatic_stress,
    hex8_internal_forces_numpy,
    jaky_k0,
    mc_constants,
    mc_utilisation,
    principal_return_numpy,
    stress_update_numpy,
)
from fetrack.integrators.zhai import Zhai
from fetrack.kernels import HexStiffnessOperator
from fetrack.kernels.mohr_coulomb import (
    NonlinearSoilOperator,
    PlasticHexForces,
    principal_return,
    stress_update_points,
)

ROOT = Path(__file__).resolve().parents[1]

MATERIALS = [
    MohrCoulomb(1e8, 0.25, 20e3, 35.0, 10.0),  # seed 001 cement-treated gravel, c and φ
    MohrCoulomb(8e7, 0.2, 3e3, 32.0, 32.0, 1e3),  # associated, with a cut-off below the apex
    MohrCoulomb(5e7, 0.3, 30e3, 0.0, 0.0),  # Tresca
    MohrCoulomb(6e7, 0.2, 0.0, 30.0, 5.0, 0.0),  # cohesionless, zero tension
]


def _box(nx: int, ny: int, nz: int, h: float = 1.0, jitter: float = 0.0, seed: int = 0):
    """Structured hex mesh ``[0, nx h] × [0, ny h] × [0, nz h]``: ``(nodes, cells)``."""
    g = np.stack(
        np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), np.arange(nz + 1), indexing="ij"), -1
    ).reshape(-1, 3)
    nodes = g * h + jitter * h * np.random.default_rng(seed).uniform(-1, 1, g.shape)

    def nid(i, j, k):
        return (i * (ny + 1) + j) * (nz + 1) + k

    cells = np.array(
        [
            [nid(i + a, j + b, k + c) for a, b, c in HEX_CORNERS]
            for i in range(nx)
            for j in range(ny)
            for k in range(nz)
        ]
    )
    return nodes, cells


def _random_principal(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    s = rng.normal(0, 1, (n, 3)) * rng.choice([1e3, 3e4, 3e5], (n, 1)) - rng.uniform(0, 2e5, (n, 1))
    return np.ascontiguousarray(np.sort(s, axis=1)[:, ::-1])


def test_principal_return_kernel_matches_numpy() -> None:
    S = _random_principal(3000, 1)
    idx = np.random.default_rng(2).integers(0, len(MATERIALS), S.shape[0])
    C = mc_constants(MATERIALS, idx)
    ref, plastic = principal_return_numpy(S, C)
    got = S.copy()
    yielded = np.zeros(S.shape[0], dtype=bool)
    out = np.empty(3)
    for i in range(S.shape[0]):
        if principal_return(S[i], C[i], out):
            got[i] = out
            yielded[i] = True
    assert 0.2 < plastic.mean() < 0.8  # both branches are exercised
    np.testing.assert_array_equal(yielded, plastic)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10 * np.abs(S).max())


def _closest_point(sb: np.ndarray, mat: MohrCoulomb) -> np.ndarray:
    """Closest admissible point in the norm (σB − σ)ᵀ D⁻¹ (σB − σ), all nine planes (SLSQP)."""
    lam, mu = mat.lame
    D = lam * np.ones((3, 3)) + 2 * mu * np.eye(3)
    Dinv = np.linalg.inv(D)
    k, sc, t = mat.k, mat.sigma_c, mat.tension
    rows = [(i, j) for i in range(3) for j in range(3) if i != j]
    A = [np.eye(3)[i] * k - np.eye(3)[j] for i, j in rows]
    r = [sc] * 6
    if math.isfinite(t):
        A += list(np.eye(3))
        r += [t] * 3
    A, r = np.array(A), np.array(r)
    scale = max(np.abs(sb).max(), 1.0)
    x0 = np.full(3, min(t, -scale) if math.isfinite(t) else -scale)
    res = minimize(
        lambda x: 0.5 * (sb / scale - x) @ Dinv @ (sb / scale - x) * mu,
        x0 / scale,
        jac=lambda x: -(Dinv @ (sb / scale - x)) * mu,
        constraints=[{"type": "ineq", "fun": lambda x: r / scale - A @ x, "jac": lambda x: -A}],
        method="SLSQP",
        options={"ftol": 1e-15, "maxiter": 500},
    )
    assert res.success, res.message
    return res.x * scale


def test_associated_return_is_the_closest_point(verification: VerificationRecorder) -> None:
    mats = [
        MohrCoulomb(8e7, 0.2, 3e3, 32.0, 32.0, 1e3),
        MohrCoulomb(1e8, 0.3, 20e3, 35.0, 35.0),
    ]
    S = _random_principal(120, 5)
    errs = []
    for i, sb in enumerate(S):
        mat = mats[i % 2]
        got, _ = principal_return_numpy(sb[None], mat.constants()[None])
        ref = _closest_point(sb, mat)
        errs.append(np.abs(got[0] - ref).max() / max(np.abs(sb).max(), mat.sigma_c))
    err = float(np.max(errs))
    assert err < 1e-6
    verification.record(
        component="Mohr–Coulomb return (associated, with cut-off)",
        reference="closest admissible point in the energy norm, SLSQP on all nine planes",
        quantity="returned principal stresses, 120 trial states",
        measured_error=err,
        tolerance=1e-6,
    )


def test_stress_update_kernel_matches_numpy() -> None:
    rng = np.random.default_rng(3)
    n = 2000
    idx = rng.integers(0, len(MATERIALS), n)
    C = mc_constants(MATERIALS, idx)
    s0 = np.zeros((n, 6))
    s0[:, :3] = -rng.uniform(1e3, 1e5, (n, 1)) * np.array([0.6, 0.6, 1.0])
    de = rng.normal(0, 1, (n, 6)) * 1e-3
    ref = stress_update_numpy(s0, de, C)
    s1, ep = np.empty((n, 6)), np.empty((n, 6))
    eq, work, plastic = np.empty(n), np.empty(n), np.zeros(n, dtype=bool)
    stress_update_points(s0, de, C, s1, ep, eq, work, plastic)
    assert 0.2 < ref.plastic.mean() < 0.95
    np.testing.assert_array_equal(plastic, ref.plastic)
    np.testing.assert_allclose(s1, ref.stress, rtol=0, atol=1e-9 * np.abs(ref.stress).max())
    np.testing.assert_allclose(ep, ref.plastic_strain, rtol=0, atol=1e-12)
    np.testing.assert_allclose(eq, ref.equivalent, rtol=0, atol=1e-12)
    np.testing.assert_allclose(work, ref.work, rtol=1e-8, atol=1e-6)
    assert work.min() >= -1e-9 * np.abs(work).max()  # σ : Δεp >= 0 point by point


def test_internal_forces_kernel_matches_numpy() -> None:
    nodes, cells = _box(3, 2, 3, h=0.5, jitter=0.08)
    m = cells.shape[0]
    idx = np.arange(m) % len(MATERIALS)
    C = mc_constants(MATERIALS, idx)
    X = nodes[cells]
    s0 = geostatic_stress(X[:, :, 2].mean(axis=1), 1.6, [-0.2], [19e3], [0.5], surcharge=40e3)
    rng = np.random.default_rng(4)
    u = rng.normal(0, 1.5e-4, 3 * nodes.shape[0])
    op = PlasticHexForces(cells, nodes.shape[0], X, C, s0, block_size=4)
    f = op.forces(u)
    dofs = (3 * cells[:, :, None] + np.arange(3)).reshape(m, 24)
    fe, upd = hex8_internal_forces_numpy(X, u[dofs], np.repeat(s0[:, None], 8, 1), C)
    ref = np.zeros_like(f)
    np.add.at(ref, dofs.ravel(), fe.ravel())
    assert 0.2 < upd.plastic.mean() < 0.95
    np.testing.assert_allclose(f, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    op.commit()
    np.testing.assert_allclose(op.stress.reshape(-1, 6), upd.stress, atol=1e-9 * 4e5)
    np.testing.assert_allclose(op.equivalent_plastic_strain.ravel(), upd.equivalent, atol=1e-12)


def _triaxial(mat: MohrCoulomb, p: float, strains: np.ndarray) -> tuple[np.ndarray, ...]:
    """Unit cube, symmetry planes x = y = z = 0, top lowered, cell pressure p on x = 1, y = 1.

    Returns the axial stress (compression positive) and the mean lateral strain at each axial
    strain.
    """
    nodes = HEX_CORNERS.astype(float)
    cells = np.arange(8)[None]
    op = PlasticHexForces(
        cells,
        8,
        nodes[None],
        mat.constants()[None],
        np.diag([-p] * 3)[None][:, [0, 1, 2, 1, 0, 0], [0, 1, 2, 2, 2, 1]],
    )
    free = np.array(
        [3 * a for a in range(8) if nodes[a, 0] == 1]
        + [3 * a + 1 for a in range(8) if nodes[a, 1] == 1]
    )
    top = np.array([3 * a + 2 for a in range(8) if nodes[a, 2] == 1])
    fext = np.zeros(24)
    fext[free] = -p / 4.0
    u = np.zeros(24)
    axial, lateral = [], []
    for eps in strains:
        u[top] = -eps
        for _ in range(50):
            r = (op.forces(u) - fext)[free]
            if np.abs(r).max() < 1e-9 * p:
                break
            J = np.empty((free.size, free.size))
            h = 1e-9
            for j, dof in enumerate(free):
                up = u.copy()
                up[dof] += h
                J[:, j] = ((op.forces(up) - fext)[free] - r) / h
            u[free] -= np.linalg.solve(J, r)
        else:
            raise AssertionError("Newton did not converge")
        op.forces(u)
        op.commit()
        axial.append(-op.stress[0, :, 2].mean())
        # mean of the x and y expansions: on the triaxial edge σ1 = σ2 the flow rule fixes
        # their sum, not their split (node 1 sits at x = 1, node 3 at y = 1)
        lateral.append(0.5 * (u[3 * 1] + u[3 * 3 + 1]))
    return np.array(axial), np.array(lateral)


def test_triaxial_compression_failure_stress(verification: VerificationRecorder) -> None:
    mat = MohrCoulomb(1e8, 0.25, 20e3, 35.0, 10.0)  # seed 001 Table 2 cement-treated gravel
    p = 50e3
    strains = np.linspace(2.5e-4, 6e-3, 24)
    axial, lateral = _triaxial(mat, p, strains)
    s = math.sin(math.radians(mat.friction_angle))
    closed = p * (1 + s) / (1 - s) + 2 * mat.cohesion * math.cos(math.radians(35)) / (1 - s)
    err = abs(axial[-1] - closed) / closed
    assert err <= 0.005
    assert axial[0] < 0.5 * closed  # elastic at first: the failure stress is reached, not given
    sp = math.sin(math.radians(mat.dilatancy_angle))
    ratio = np.diff(lateral[-4:]) / np.diff(strains[-4:])
    dil = (1 + sp) / (2 * (1 - sp))
    dil_err = float(np.abs(ratio / dil - 1).max())
    assert dil_err < 1e-6
    verification.record(
        component="Mohr–Coulomb single element, triaxial compression",
        reference="closed-form failure stress σ1 = σ3 (1+sinφ)/(1−sinφ) + 2c cosφ/(1−sinφ)",
        quantity="axial stress at failure (c = 20 kPa, φ = 35°, σ3 = 50 kPa)",
        measured_error=err,
        tolerance=0.005,
    )
    verification.record(
        component="Mohr–Coulomb single element, triaxial compression",
        reference="plastic flow rule, lateral/axial strain rate (1+sinψ)/(2(1−sinψ))",
        quantity="dilation ratio at failure (ψ = 10°)",
        measured_error=dil_err,
        tolerance=1e-6,
    )


def test_infinite_cohesion_equals_the_linear_run(verification: VerificationRecorder) -> None:
    nodes, cells = _box(3, 2, 4, h=0.5, jitter=0.1, seed=7)
    n = nodes.shape[0]
    X = nodes[cells]
    E, nu, rho = 8e7, 0.25, 1900.0
    mat = MohrCoulomb(E, nu, math.inf, 30.0, 0.0)
    K = hex8_stiffness(X, E, nu)
    linear = HexStiffnessOperator(cells, n, K)
    rng = np.random.default_rng(8)
    u = rng.normal(0, 1e-3, 3 * n)
    plastic = PlasticHexForces(cells, n, X, np.repeat(mat.constants()[None], len(cells), 0))
    err_static = float(
        np.abs(plastic.forces(u) - linear.apply(u)).max() / np.abs(linear.apply(u)).max()
    )
    assert err_static < 1e-12

    mass = np.zeros(3 * n)
    lumped = hex8_mass_lumped(X, rho)
    np.add.at(mass, (3 * cells[:, :, None] + np.arange(3)).ravel(), np.repeat(lumped, 3).ravel())
    bottom = np.flatnonzero(np.repeat(nodes[:, 2] < 1e-9 + 0.05, 3))
    top = int(np.argmax(nodes[:, 2] + nodes[:, 0] * 1e-3))
    dt = 2e-5
    op = NonlinearSoilOperator(
        None, PlasticHexForces(cells, n, X, plastic._consts[np.argsort(plastic._order)]), linear
    )

    def run(stiffness):
        z = Zhai(mass, stiffness, None, dt, constrained=bottom, fused=False)
        st = z.init()
        hist = []
        for i in range(300):
            f = np.zeros(3 * n)
            f[3 * top + 2] = -5e4 * math.sin(2 * math.pi * 50 * (i + 1) * dt)
            st = z.step(st, f)
            hist.append(st.u.copy())
        return np.array(hist)

    ref = run(linear)
    got = run(op)
    err = float(np.abs(got - ref).max() / np.abs(ref).max())
    assert err < 1e-10
    verification.record(
        component="Mohr–Coulomb internal forces, c → ∞",
        reference="the linear run (scikit-fem element stiffness, matrix-free K u)",
        quantity="displacements of 300 explicit steps under a top load",
        measured_error=max(err, err_static),
        tolerance=1e-10,
    )


def test_plastic_work_is_never_negative(verification: VerificationRecorder) -> None:
    nodes, cells = _box(2, 2, 3, h=0.5, jitter=0.05, seed=9)
    m = cells.shape[0]
    C = mc_constants(MATERIALS, np.arange(m) % len(MATERIALS))
    X = nodes[cells]
    s0 = geostatic_stress(X[:, :, 2].mean(axis=1), 1.5, [0.0], [19e3], [0.5], surcharge=20e3)
    op = PlasticHexForces(cells, nodes.shape[0], X, C, s0)
    rng = np.random.default_rng(10)
    u = np.zeros(3 * nodes.shape[0])
    steps = []
    for _ in range(60):  # a random cyclic path
        u = u + rng.normal(0, 3e-4, u.size)
        op.apply(u)
        steps.append(op.last_plastic_work.copy())
    w = np.array(steps)
    total = float(w.sum())
    assert total > 0.0 and (w > 0).mean() > 0.2
    worst = float(max(0.0, -w.min()) / np.abs(w).max())
    assert worst <= 1e-9
    verification.record(
        component="Mohr–Coulomb dissipation",
        reference="second law: plastic work σ:Δεp >= 0 per step and cell (ψ <= φ)",
        quantity="most negative per-step cell plastic work over the largest, 60 random steps",
        measured_error=worst,
        tolerance=1e-9,
    )


def test_geostatic_stress_balances_gravity(verification: VerificationRecorder) -> None:
    # two layers on a roller box: the nodal forces of σ0 equal the consistent gravity load
    nodes, cells = _box(2, 2, 6, h=0.5)
    X = nodes[cells]
    gam = np.where(X[:, :, 2].mean(axis=1) > 1.5, 18e3, 20e3)
    Cs = np.repeat(MATERIALS[0].constants()[None], len(cells), 0)
    gp_z = gauss_point_coordinates(X)[:, :, 2]
    s0 = geostatic_stress(gp_z.ravel(), 3.0, [1.5, 0.0], [18e3, 20e3], [jaky_k0(30), jaky_k0(35)])
    op = PlasticHexForces(cells, nodes.shape[0], X, Cs, s0.reshape(-1, 8, 6))
    f = op.forces(np.zeros(3 * nodes.shape[0]))
    grav = np.zeros_like(f)
    lumped = hex8_mass_lumped(X, gam)  # ∫ N γ dV per node (γ as a 'density')
    np.add.at(grav, 3 * cells.ravel() + 2, -lumped.ravel())
    inner = (nodes[:, 2] > 1e-9) & (nodes[:, 2] < 3.0 - 1e-9)
    zdofs = 3 * np.flatnonzero(inner) + 2
    err = float(np.abs(f[zdofs] - grav[zdofs]).max() / np.abs(grav[zdofs]).max())
    assert err < 1e-12
    verification.record(
        component="initial geostatic stress (K0)",
        reference="consistent gravity load ∫ N γ dV at the interior nodes",
        quantity="vertical nodal forces of σ0 in a two-layer column",
        measured_error=err,
        tolerance=1e-12,
    )


def test_utilisation_closed_form() -> None:
    c, phi, p = 20e3, 35.0, 50e3
    s = math.sin(math.radians(phi))
    fail = p * (1 + s) / (1 - s) + 2 * c * math.cos(math.radians(phi)) / (1 - s)
    stress = np.array(
        [[-p, -p, -fail, 0, 0, 0], [-p, -p, -p, 0, 0, 0], [-p, -p, -p - 50e3, 0, 0, 0]]
    )
    u = mc_utilisation(stress, c, phi)
    # by hand for the third: radius 25 kPa, centre −75 kPa
    by_hand = 25e3 / (c * math.cos(math.radians(phi)) + 75e3 * s)
    np.testing.assert_allclose(u, [1.0, 0.0, by_hand], rtol=1e-12, atol=1e-12)
    assert mc_utilisation(np.array([[1e6, 1e6, 1e6, 0, 0, 0]]), c, phi)[0] == math.inf


def test_material_refuses_bad_parameters() -> None:
    with pytest.raises(ValueError, match="friction_angle"):
        MohrCoulomb(1e8, 0.2, 1e3, 90.0)
    with pytest.raises(ValueError, match="cohesion"):
        MohrCoulomb(1e8, 0.2, -1.0, 30.0)
    with pytest.raises(ValueError, match="dilatancy_angle"):
        MohrCoulomb(1e8, 0.2, 1e3, 30.0, 31.0)


def test_case_material_and_the_run_path_refusal(tmp_path, capsys) -> None:
    """A ``mohr_coulomb`` material parses (Jaky's K0 by default); ``fetrack check`` refuses the
    case, a static analysis, with exit status 3 (not implemented yet), naming the material."""
    from fetrack import cli
    from fetrack.case import Case, SolidModel

    text = (ROOT / "examples" / "half_space_point_load.toml").read_text(encoding="utf-8")
    text = text.replace(
        "rho = 1800\n",
        'rho = 1800\nmodel = "mohr_coulomb"\ncohesion = 3e3\nfriction_angle = 32.0\n',
        1,
    )
    case = Case.from_toml_string(text)
    mat = case.material("soil")
    assert mat.model is SolidModel.MOHR_COULOMB and mat.dilatancy_angle is None
    assert mat.at_rest_coefficient == pytest.approx(1 - math.sin(math.radians(32.0)), rel=1e-15)
    path = tmp_path / "mc.toml"
    path.write_text(text, encoding="utf-8")
    assert cli.main(["check", str(path)]) == 3
    err = capsys.readouterr().err
    assert "not implemented yet" in err and "['soil']" in err and "mohr_coulomb" in err


def test_nonlinear_operator_splits_the_mesh_like_the_linear_one() -> None:
    """Elastic cells on the linear kernel and c = ∞ cells on the internal forces give the
    linear operator of the whole mesh: K u + β K v, the diagonal and the absolute row sums."""
    nodes, cells = _box(3, 2, 3, h=0.5, jitter=0.1, seed=11)
    n = nodes.shape[0]
    X = nodes[cells]
    K = hex8_stiffness(X, 6e7, 0.3)
    whole = HexStiffnessOperator(cells, n, K)
    top = X[:, :, 2].mean(axis=1) > 0.75
    mat = MohrCoulomb(6e7, 0.3, math.inf, 30.0)
    op = NonlinearSoilOperator(
        HexStiffnessOperator(cells[~top], n, K[~top]),
        PlasticHexForces(cells[top], n, X[top], np.repeat(mat.constants()[None], top.sum(), 0)),
        HexStiffnessOperator(cells[top], n, K[top]),
    )
    rng = np.random.default_rng(12)
    u, v = rng.normal(0, 1e-3, 3 * n), rng.normal(0, 1e-2, 3 * n)
    ref = whole.apply_combined(u, v, 2e-4)
    got = op.apply_combined(u, v, 2e-4)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_allclose(op.diagonal(), whole.diagonal(), rtol=1e-13)
    np.testing.assert_allclose(op.abs_row_sum(), whole.abs_row_sum(), rtol=1e-13)
    with pytest.raises(NotImplementedError, match="per-cell"):
        op.apply_combined(u, v, np.full(len(cells), 2e-4))


def _repeated_root_states(n: int, seed: int) -> np.ndarray:
    """``(n, 6)`` Voigt stresses, Pa, with two (or three) principal values equal or within
    1e-9 of each other, in random orientations: the hard case of a 3×3 eigen-solver."""
    rng = np.random.default_rng(seed)
    w = -rng.uniform(1e3, 2e5, (n, 3))
    w[:, 1] = w[:, 0] * (1.0 + rng.choice([0.0, 1e-12, 1e-9], n))
    w[n // 5 :: 5, 2] = w[n // 5 :: 5, 0]  # some triple roots
    Q, _ = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    S = np.einsum("nij,nj,nkj->nik", Q, w, Q)
    return np.stack(
        [S[:, 0, 0], S[:, 1, 1], S[:, 2, 2], S[:, 1, 2], S[:, 0, 2], S[:, 0, 1]], axis=1
    )


def test_jacobi_eigen_solver_matches_lapack() -> None:
    # eigh3 (the return's eigen-solver, no LAPACK) against numpy's LAPACK eigh, including
    # repeated roots where the eigenvectors are not unique: compare values and V diag(w) Vᵀ
    from fetrack.kernels.mohr_coulomb import eigh3

    rng = np.random.default_rng(7)
    S = np.concatenate([_repeated_root_states(300, 8), rng.normal(0, 1e5, (300, 6))])
    T = np.zeros((6, 3))
    V = np.zeros((6, 3))
    w = np.empty(6)
    for s in S:
        A = np.array([[s[0], s[5], s[4]], [s[5], s[1], s[3]], [s[4], s[3], s[2]]])
        T[:3] = A
        eigh3(T, w, V)
        ref = np.linalg.eigh(A)[0][::-1]
        scale = np.abs(A).max()
        np.testing.assert_allclose(w[:3], ref, rtol=0, atol=1e-13 * scale)
        np.testing.assert_allclose(V[:3].T @ V[:3], np.eye(3), rtol=0, atol=1e-13)
        np.testing.assert_allclose(V[:3] * w[:3] @ V[:3].T, A, rtol=0, atol=1e-13 * scale)


def test_stress_update_kernel_matches_numpy_at_repeated_principal_stresses() -> None:
    # yielding trial states with repeated principal values (edge and apex returns): the
    # kernel's Jacobi eigen-solver against the numpy reference's LAPACK eigh, 1e-10 relative
    n = 1500
    s0 = _repeated_root_states(n, 9)
    rng = np.random.default_rng(10)
    de = np.zeros((n, 6))
    de[:, :3] = rng.normal(0, 1, (n, 1)) * 1e-3  # isotropic: keeps the repeated roots
    C = mc_constants(MATERIALS, rng.integers(0, len(MATERIALS), n))
    ref = stress_update_numpy(s0, de, C)
    s1, ep = np.empty((n, 6)), np.empty((n, 6))
    eq, work, plastic = np.empty(n), np.empty(n), np.zeros(n, dtype=bool)
    stress_update_points(s0, de, C, s1, ep, eq, work, plastic)
    assert 0.3 < ref.plastic.mean() < 0.95
    np.testing.assert_array_equal(plastic, ref.plastic)
    np.testing.assert_allclose(s1, ref.stress, rtol=0, atol=1e-10 * np.abs(ref.stress).max())
    np.testing.assert_allclose(ep, ref.plastic_strain, rtol=0, atol=1e-10 * np.abs(ep).max())


def _moving_bowl_run(
    bbar: bool, lazy: bool, steps: int, checkpoint_at: int | None = None
) -> tuple[PlasticHexForces, list[np.ndarray], list[int]]:
    """A settlement bowl travelling along a geostatically stressed box (c = 3 kPa, φ = 32°):
    cells yield under it, unload behind it and stay elastic ahead of it. Returns the operator,
    the force of every step and the number of fully updated cells per step; with
    ``checkpoint_at`` the state is saved there and restored into a new operator."""
    nodes, cells = _box(8, 4, 5, h=0.3)
    m, n = cells.shape[0], nodes.shape[0]
    X = nodes[cells]
    C = np.tile(MohrCoulomb(8e7, 0.2, 3e3, 32.0, 10.0).constants(), (m, 1))
    s0 = geostatic_stress(X[:, :, 2].mean(axis=1), 1.5, [-0.1], [18e3], [0.5])

    def make() -> PlasticHexForces:
        return PlasticHexForces(cells, n, X, C, s0, block_size=20, lazy=lazy, bbar=bbar)

    op = make()
    rng = np.random.default_rng(0)
    x, z = nodes[:, 0], nodes[:, 2]
    forces, updated = [], []
    for s in range(steps):
        xc = 2.4 * s / steps
        amp = 2e-4 * np.exp(-(((x - xc) / 0.5) ** 2)) * (z / 1.5)
        u = np.zeros(3 * n)
        u[2::3] = -amp
        u[0::3] = 0.3 * amp * np.sign(x - xc)
        u += rng.normal(0, 1e-8, 3 * n)
        forces.append(op.apply(u).copy())
        updated.append(op.last_updated_cells)
        if s == checkpoint_at:
            state = op.checkpoint_state()
            op = make()
            op.restore_checkpoint_state(state)
    return op, forces, updated


@pytest.mark.parametrize("bbar", [False, True])
def test_lazy_elastic_cells_equal_the_full_update(bbar: bool) -> None:
    """Cells that skip their update while certainly elastic (``lazy``, the default) give the
    forces, stresses, plastic strains and work of updating every cell every step, to
    round-off, along a path that loads, yields and unloads; most cell-steps skip."""
    steps = 160
    ref, f_ref, _ = _moving_bowl_run(bbar, False, steps)
    got, f_got, updated = _moving_bowl_run(bbar, True, steps, checkpoint_at=steps // 2)
    scale = max(np.abs(f).max() for f in f_ref)
    for a, b in zip(f_got, f_ref, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * scale)
    s = ref.stress
    np.testing.assert_allclose(got.stress, s, rtol=0, atol=1e-12 * np.abs(s).max())
    eq = ref.equivalent_plastic_strain
    assert 0.5 < np.mean(eq.max(axis=1) > 0) < 0.95  # yielded under the bowl, not everywhere
    np.testing.assert_allclose(got.equivalent_plastic_strain, eq, rtol=0, atol=1e-12 * eq.max())
    np.testing.assert_allclose(got.plastic_work, ref.plastic_work, rtol=1e-10, atol=1e-12)
    assert np.mean(updated[10:]) < 0.7 * ref.n_cells  # the skip is exercised


def test_closed_form_eigenprojections_match_lapack() -> None:
    # spectral_projections (the return's fast path for distinct principal stresses) against
    # LAPACK: eigenvalues, Σ σ_i P_i = T, and P_i = v_i v_iᵀ; refused at near-repeated roots
    from fetrack.kernels.mohr_coulomb.eigen import spectral_projections

    rng = np.random.default_rng(13)
    S = rng.normal(0, 1e5, (400, 6)) + rng.normal(0, 1e5, (400, 1)) * [1, 1, 1, 0, 0, 0]
    w, P = np.empty(3), np.empty((3, 6))
    taken = 0
    for s in S:
        A = np.array([[s[0], s[5], s[4]], [s[5], s[1], s[3]], [s[4], s[3], s[2]]])
        lw, lv = np.linalg.eigh(A)
        lw, lv = lw[::-1], lv[:, ::-1]
        if not spectral_projections(s, w, P):
            assert min(lw[0] - lw[1], lw[1] - lw[2]) < 0.02 * (lw[0] - lw[2])
            continue
        taken += 1
        scale = np.abs(A).max()
        np.testing.assert_allclose(w, lw, rtol=0, atol=1e-13 * scale)
        for i in range(3):
            ref = np.outer(lv[:, i], lv[:, i])
            voigt = [ref[0, 0], ref[1, 1], ref[2, 2], ref[1, 2], ref[0, 2], ref[0, 1]]
            np.testing.assert_allclose(P[i], voigt, rtol=0, atol=1e-11)
    assert taken > 300
    assert not spectral_projections(np.array([-1e5, -1e5, -3e5, 0.0, 0.0, 0.0]), w, P)
