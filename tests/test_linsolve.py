"""fetrack.linsolve: PARDISO and SuperLU against dense LAPACK, singularity, lifetime, cost."""

from __future__ import annotations

import gc
import sys
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

from fetrack import linsolve
from fetrack.errors import SolverError
from fetrack.linsolve import SolverKind, factorize, pardiso_available, resolve_solver_kind

needs_pardiso = pytest.mark.skipif(not pardiso_available(), reason="MKL PARDISO not loadable")
KINDS = [
    pytest.param(SolverKind.PARDISO, marks=needs_pardiso, id="pardiso"),
    pytest.param(SolverKind.SUPERLU, id="superlu"),
]


def random_spd(n: int, seed: int) -> sp.csr_array:
    """Sparse SPD matrix B Bᵀ + I with a random sparse B."""
    rng = np.random.default_rng(seed)
    b = sp.random_array((n, n), density=8.0 / n, rng=rng) + sp.eye_array(n)
    return sp.csr_array(b @ b.T + sp.eye_array(n))


def random_nonsymmetric(n: int, seed: int) -> sp.csr_array:
    """Sparse nonsymmetric, non-singular (diagonally shifted) matrix with mixed signs."""
    rng = np.random.default_rng(seed)
    a = sp.random_array((n, n), density=6.0 / n, rng=rng, data_sampler=rng.standard_normal)
    return sp.csr_array(a + 4.0 * sp.eye_array(n))


def chain_laplacian_free(n: int) -> sp.csr_array:
    """Stiffness of a free–free spring chain: singular (rigid-body translation)."""
    main = np.full(n, 2.0)
    main[[0, -1]] = 1.0
    off = -np.ones(n - 1)
    return sp.csr_array(sp.diags_array([off, main, off], offsets=[-1, 0, 1]))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("symmetric", [False, True])
def test_spd_matches_dense_solve(kind: SolverKind, symmetric: bool) -> None:
    a = random_spd(400, seed=1)
    rhs = np.random.default_rng(2).standard_normal(400)
    x_ref = np.linalg.solve(a.toarray(), rhs)
    with factorize(a, kind, symmetric=symmetric) as fact:
        assert fact.kind is kind
        assert fact.symmetric is symmetric
        x = fact.solve(rhs)
    assert x.shape == (400,)
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-12 * np.abs(x_ref).max())


@pytest.mark.parametrize("kind", KINDS)
def test_nonsymmetric_matches_dense_solve(kind: SolverKind) -> None:
    a = random_nonsymmetric(500, seed=3)
    assert abs(a - a.T).max() > 0.1  # really nonsymmetric
    rhs = np.random.default_rng(4).standard_normal(500)
    x_ref = np.linalg.solve(a.toarray(), rhs)
    x = factorize(a, kind).solve(rhs)
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-11 * np.abs(x_ref).max())


@needs_pardiso
@pytest.mark.parametrize("maker", [random_spd, random_nonsymmetric])
def test_pardiso_and_superlu_agree(maker) -> None:
    a = maker(600, seed=5)
    rhs = np.random.default_rng(6).standard_normal((600, 3))
    x_p = factorize(a, "pardiso").solve(rhs)
    x_s = factorize(a, "superlu").solve(rhs)
    np.testing.assert_allclose(x_p, x_s, rtol=0, atol=1e-11 * np.abs(x_s).max())


@pytest.mark.parametrize("kind", KINDS)
def test_multiple_rhs_equal_column_solves(kind: SolverKind) -> None:
    a = random_nonsymmetric(300, seed=7)
    rhs = np.random.default_rng(8).standard_normal((300, 5))
    x_ref = np.linalg.solve(a.toarray(), rhs)
    fact = factorize(a, kind)
    x = fact.solve(rhs)
    assert x.shape == (300, 5)
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-11 * np.abs(x_ref).max())
    for j in range(5):
        np.testing.assert_allclose(fact.solve(rhs[:, j]), x[:, j], rtol=0, atol=1e-13)
    # a C-ordered (n, k) slice and a non-contiguous view give the same answer
    np.testing.assert_allclose(fact.solve(np.ascontiguousarray(rhs)), x, rtol=0, atol=1e-13)
    np.testing.assert_allclose(fact.solve(rhs[:, ::2]), x[:, ::2], rtol=0, atol=1e-13)
    assert fact.solve(np.empty((300, 0))).shape == (300, 0)
    with pytest.raises(ValueError, match="shape"):
        fact.solve(np.ones(299))


@pytest.mark.parametrize("kind", KINDS)
def test_two_factorizations_alive(kind: SolverKind) -> None:
    a = random_spd(300, seed=9)
    b = random_nonsymmetric(250, seed=10)
    ra = np.random.default_rng(11).standard_normal(300)
    rb = np.random.default_rng(12).standard_normal(250)
    xa_ref = np.linalg.solve(a.toarray(), ra)
    xb_ref = np.linalg.solve(b.toarray(), rb)
    fa = factorize(a, kind, symmetric=True)
    fb = factorize(b, kind)
    for _ in range(3):  # interleaved: each keeps its own handle and factors
        np.testing.assert_allclose(fa.solve(ra), xa_ref, rtol=0, atol=1e-12 * abs(xa_ref).max())
        np.testing.assert_allclose(fb.solve(rb), xb_ref, rtol=0, atol=1e-12 * abs(xb_ref).max())
    fa.close()
    assert fa.closed and not fb.closed
    with pytest.raises(SolverError, match="closed"):
        fa.solve(ra)
    np.testing.assert_allclose(fb.solve(rb), xb_ref, rtol=0, atol=1e-12 * abs(xb_ref).max())
    fb.close()
    fb.close()  # idempotent


@pytest.mark.parametrize("kind", KINDS)
def test_context_manager_and_copy_semantics(kind: SolverKind) -> None:
    a = random_spd(200, seed=13)
    rhs = np.ones(200)
    x_ref = np.linalg.solve(a.toarray(), rhs)
    with factorize(a, kind) as fact:
        a.data[:] = 0.0  # the factorisation owns a copy of the matrix
        rhs_copy = rhs.copy()
        x = fact.solve(rhs)
        np.testing.assert_array_equal(rhs, rhs_copy)  # rhs untouched
    assert fact.closed
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-12 * abs(x_ref).max())


@pytest.mark.parametrize("kind", KINDS)
def test_garbage_collection_releases_factors(
    kind: SolverKind, monkeypatch: pytest.MonkeyPatch
) -> None:
    fact = factorize(random_spd(100, seed=24), kind)
    released: list[type] = []
    cls = type(fact)
    original = cls._release
    monkeypatch.setattr(cls, "_release", lambda self: released.append(cls) or original(self))
    del fact
    gc.collect()
    assert released == [cls]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("symmetric", [False, True])
def test_rigid_body_mode_is_singular(kind: SolverKind, symmetric: bool) -> None:
    with pytest.raises(SolverError, match="singular"):
        factorize(chain_laplacian_free(200), kind, symmetric=symmetric)


@pytest.mark.parametrize("kind", KINDS)
def test_dependent_rows_are_singular(kind: SolverKind) -> None:
    a = random_nonsymmetric(150, seed=14).toarray()
    a[7] = 2.0 * a[3] - a[11]  # exact linear dependence, no empty row
    with pytest.raises(SolverError, match="singular"):
        factorize(sp.csr_array(a), kind)


@pytest.mark.parametrize("kind", KINDS)
def test_zero_row_is_singular_and_named(kind: SolverKind) -> None:
    a = random_spd(50, seed=15).tolil()
    a[17, :] = 0.0  # explicit zeros: removed, then detected
    with pytest.raises(SolverError, match=r"row.*17"):
        factorize(a, kind)


@pytest.mark.parametrize("kind", KINDS)
def test_symmetric_indefinite_refused_with_symmetric_true(kind: SolverKind) -> None:
    block = np.array([[1.0, 2.0], [2.0, 1.0]])  # eigenvalues 3 and -1, positive diagonal
    a = sp.block_diag([block] * 50, format="csr")
    with pytest.raises(SolverError, match="not positive definite"):
        factorize(a, kind, symmetric=True)
    x = factorize(a, kind, symmetric=False).solve(np.ones(100))
    np.testing.assert_allclose(x, np.full(100, 1.0 / 3.0), rtol=1e-14)


def test_symmetric_true_refuses_nonsymmetric_matrix() -> None:
    with pytest.raises(ValueError, match="not symmetric"):
        factorize(random_nonsymmetric(50, seed=16), symmetric=True)


def test_input_validation() -> None:
    with pytest.raises(ValueError, match="square"):
        factorize(sp.csr_array(np.ones((3, 4))))
    bad = sp.eye_array(4, format="csr")
    bad.data[2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        factorize(bad)
    with pytest.raises(TypeError, match="complex"):
        factorize(sp.eye_array(3, dtype=complex))
    with pytest.raises(ValueError):
        factorize(sp.eye_array(3), "umfpack")


def test_dense_input_and_names() -> None:
    a = random_spd(60, seed=17).toarray()
    rhs = np.arange(60.0)
    x = factorize(a, "SuperLU").solve(rhs)
    np.testing.assert_allclose(a @ x, rhs, rtol=0, atol=1e-11 * abs(rhs).max())
    assert SolverKind("PARDISO") is SolverKind.PARDISO
    assert resolve_solver_kind("superlu") is SolverKind.SUPERLU
    assert resolve_solver_kind() in (SolverKind.PARDISO, SolverKind.SUPERLU)


def test_auto_falls_back_to_superlu_when_pypardiso_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    # Forget the loaded library and make ``import pypardiso`` fail, as on a machine without it.
    monkeypatch.setattr(linsolve, "_library", None)
    monkeypatch.setattr(linsolve, "_library_error", None)
    monkeypatch.setitem(sys.modules, "pypardiso", None)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the fallback is quiet
        assert not linsolve.pardiso_available()
        fact = factorize(random_spd(40, seed=18))
    assert fact.kind is SolverKind.SUPERLU
    with pytest.raises(SolverError, match="pypardiso"):
        factorize(random_spd(40, seed=18), "pardiso")


@needs_pardiso
def test_memory_and_nnz_reported() -> None:
    a = random_spd(500, seed=19)
    lu = factorize(a, "pardiso")
    ch = factorize(a, "pardiso", symmetric=True)
    assert lu.nnz == a.nnz
    assert lu.factor_nnz is not None and ch.factor_nnz is not None
    assert lu.factor_nnz >= a.nnz and ch.factor_nnz >= (a.nnz + 500) // 2
    assert ch.factor_nnz < lu.factor_nnz  # Cholesky stores one triangle
    assert lu.memory_bytes is not None and lu.memory_bytes > 8 * lu.factor_nnz
    assert lu.peak_memory_bytes is not None and lu.peak_memory_bytes >= lu.memory_bytes
    assert lu.check_residual is not None and lu.check_residual < 1e-13
    assert "pardiso" in repr(lu)


@needs_pardiso
def test_solve_is_phase_33_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """No per-solve matrix comparison, hashing, index conversion or re-factorisation."""
    import pypardiso

    a = random_spd(300, seed=20)
    rhs = np.random.default_rng(21).standard_normal(300)
    fact = factorize(a, "pardiso")

    def forbidden(*args, **kwargs):
        raise AssertionError("pypardiso's per-call machinery was used")

    for name in ("_call_pardiso", "_is_already_factorized", "_hash_csr_matrix", "_check_A"):
        monkeypatch.setattr(pypardiso.PyPardisoSolver, name, forbidden)
    phases: list[int] = []
    original = fact._call
    monkeypatch.setattr(
        fact, "_call", lambda phase, b, x: phases.append(phase) or original(phase, b, x)
    )
    x = fact.solve(rhs)
    assert phases == [33]
    assert fact.refinement_steps == 0  # a plain back-substitution, no refinement sweeps
    np.testing.assert_allclose(a @ x, rhs, rtol=0, atol=1e-12 * abs(rhs).max())


@needs_pardiso
def test_auto_hands_small_spd_factors_to_superlu(monkeypatch: pytest.MonkeyPatch) -> None:
    """AUTO + symmetric: SuperLU below the factor-size threshold, PARDISO above it and for LU;
    every choice solves the system (dense LAPACK as the reference)."""
    a = random_spd(400, seed=22)
    rhs = np.random.default_rng(23).standard_normal(400)
    x_ref = np.linalg.solve(a.toarray(), rhs)
    atol = 1e-12 * np.abs(x_ref).max()
    with factorize(a, symmetric=True) as small:
        assert small.kind is SolverKind.SUPERLU and small.symmetric
        np.testing.assert_allclose(small.solve(rhs), x_ref, rtol=0, atol=atol)
    with factorize(a, "pardiso", symmetric=True) as asked:  # an explicit choice is kept
        assert asked.kind is SolverKind.PARDISO
    with factorize(a) as lu:  # general LU is never handed over
        assert lu.kind is SolverKind.PARDISO
    monkeypatch.setattr(linsolve, "SMALL_FACTOR_ENTRIES", 1000)  # 400 DOFs: ~10k entries
    with factorize(a, symmetric=True) as large:
        assert large.kind is SolverKind.PARDISO
        np.testing.assert_allclose(large.solve(rhs), x_ref, rtol=0, atol=atol)
    monkeypatch.setattr(linsolve, "SMALL_FACTOR_ENTRIES", 10**9)
    monkeypatch.setattr(linsolve, "SMALL_FACTOR_FILL_RATIO", 0.5)  # SuperLU's fill too large
    with factorize(a, symmetric=True) as kept:
        assert kept.kind is SolverKind.PARDISO
