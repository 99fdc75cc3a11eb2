"""The compiled step of a tension-free track under a vehicle (``analysis.mixed_step``) against
its numpy reference, and its kernels against theirs.

The reference of the whole step is the numpy step of
:class:`fetrack.integrators.mixed_soil.TrackSoilIntegrator` (SuperLU, numpy operations): a
train over sleepers hanging above a 5 cm step gives the same histories through both to
round-off. The kernels: the banded Cholesky back-substitution against LAPACK's
(``scipy.linalg.cho_solve_banded``) and a dense solve, the compiled Hertz solve against
:func:`fetrack.integrators.mixed.solve_contact`, the compiled folding of the wheels' envelopes
against its Python loop (bit for bit).
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from fetrack.case import Case
from fetrack.errors import CaseError
from fetrack.integrators.compiled_step import BandedFactor, bandwidth_permutation
from fetrack.integrators.mixed import solve_contact
from fetrack.model import build_model
from fetrack.run import simulate
from fetrack.run.envelopes import EnvelopeTracker
from fetrack.run.support_contact import build_support_contact_system
from fetrack.vehicle.contact import HertzContact

EXAMPLE = Path(__file__).parents[1] / "examples" / "seed000" / "settlement.toml"


def _train_over_step(mixed_step: str, t_end: float = 0.06) -> Case:
    """SS8 + 209HS at 200 km/h, its leading wheelset 1 m before a 5 cm step on 120 m of
    seed 000's track (the sleepers beyond the step hang)."""
    text = EXAMPLE.read_text(encoding="utf-8")
    text = text.replace("x1 = 300.0", "x1 = 120.0").replace("x0 = 150.0", "x0 = 70.0")
    text = text.replace('t_end = "auto"', f"t_end = {t_end}")
    text = text.replace('consist = [{ preset = "SS8" }, { preset = "209HS", count = 3 }]', "")
    text = text.replace(
        "speed_kmh = 160",
        'speed_kmh = 200\nx0 = 69.0\nconsist = [{ preset = "SS8" }, { preset = "209HS" }]',
    )
    text = text.replace("x = 150.6", "x = 70.6")
    text = text.replace('plane = "vertical"', f'plane = "vertical"\nmixed_step = "{mixed_step}"')
    return Case.from_dict(tomllib.loads(text))


def test_the_compiled_step_repeats_the_numpy_step_over_hanging_sleepers() -> None:
    runs = {kind: simulate(build_model(_train_over_step(kind))) for kind in ("numpy", "auto")}
    ref, new = runs["numpy"], runs["auto"]
    assert ref.info["hanging_sleepers"]["count"] > 0
    # sleepers closed under the wheels and opened again: the low-rank updates were exercised
    assert ref.info["max_open_pairs"] > ref.info["hanging_sleepers"]["count"]
    assert new.info["max_open_pairs"] == ref.info["max_open_pairs"]
    assert new.info["interface_rebases"] == ref.info["interface_rebases"]
    np.testing.assert_array_equal(new.time, ref.time)
    assert new.probe_names == ref.probe_names
    for k, name in enumerate(ref.probe_names):
        scale = float(np.max(np.abs(ref.probes[:, k])))
        err = float(np.max(np.abs(new.probes[:, k] - ref.probes[:, k])))
        # measured 2e-14 … 3e-10; accelerations up to 5e-9: a = c0 (u₁ − u₀) − …, with
        # c0 = 1/(βΔt²) = 1e8 s⁻² times the solvers' round-off in u (SuperLU against Cholesky)
        tol = 1e-8 if name.endswith(("-az-150.6", "carbody-az")) else 1e-9
        assert err <= tol * scale, (name, err, scale)
    wheel = ref.probe("wheel-force")
    assert wheel.min() < 0.5 * wheel[0]  # the wheel dropped into the step: a real transient
    for a, b in zip(ref.envelopes, new.envelopes, strict=True):
        for lo_hi in ("minimum", "maximum"):
            va, vb = getattr(a, lo_hi), getattr(b, lo_hi)
            np.testing.assert_array_equal(np.isnan(va), np.isnan(vb))
            scale = float(np.nanmax(np.abs(va)))
            np.testing.assert_allclose(vb, va, rtol=0.0, atol=1e-9 * scale, equal_nan=True)


def test_the_automatic_choice_and_the_numpy_choice() -> None:
    auto = build_support_contact_system(build_model(_train_over_step("auto")))
    numpy_ = build_support_contact_system(build_model(_train_over_step("numpy")))
    try:
        assert auto.integrator.compiled_step is not None
        assert auto.integrator.compiled_step.bandwidth <= 20  # a chain: narrow band
        assert numpy_.integrator.compiled_step is None
    finally:
        auto.close()
        numpy_.close()


def test_compiled_without_a_vehicle_is_refused_naming_the_field() -> None:
    data: dict[str, Any] = tomllib.loads(EXAMPLE.read_text(encoding="utf-8"))
    data.pop("vehicle")
    wheel = ("wheel", "car")
    data["probes"] = [p for p in data["probes"] if not p["quantity"].startswith(wheel)]
    data["envelopes"] = [e for e in data["envelopes"] if not e["quantity"].startswith(wheel)]
    data["analysis"].update({"mixed_step": "compiled", "t_end": 0.01})
    data["loads"] = [{"type": "moving", "x0": 10.0, "speed": 30.0, "force": -1e5, "t0": 0.0}]
    with pytest.raises(CaseError, match=r"analysis.mixed_step = 'compiled'.*no vehicle"):
        build_support_contact_system(build_model(Case.from_dict(data)))


def _chain(n: int, seed: int) -> sp.csr_matrix:
    """A random SPD matrix of a chain with extra couplings 3 DOFs apart, scrambled."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(1.0, 2.0, n - 1)
    c = rng.uniform(0.1, 0.3, n - 3)
    a = sp.diags(rng.uniform(0.5, 1.0, n)).tolil()
    for i in range(n - 1):
        a[i, i] += k[i]
        a[i + 1, i + 1] += k[i]
        a[i, i + 1] -= k[i]
        a[i + 1, i] -= k[i]
    for i in range(n - 3):
        a[i, i] += c[i]
        a[i + 3, i + 3] += c[i]
        a[i, i + 3] -= c[i]
        a[i + 3, i] -= c[i]
    p = rng.permutation(n)
    return sp.csr_matrix(a.tocsr()[p][:, p])


def test_banded_cholesky_solves_as_lapack_and_a_dense_solve() -> None:
    a = _chain(300, 1)
    perm, bw = bandwidth_permutation(a)
    assert bw <= 6  # RCM recovers the chain's band from the scrambled numbering
    factor = BandedFactor(a, perm)
    rng = np.random.default_rng(2)
    rhs = rng.standard_normal((300, 3))
    x = factor.solve(rhs)
    dense = np.linalg.solve(a.toarray(), rhs)
    np.testing.assert_allclose(x, dense, rtol=0, atol=1e-12 * np.max(np.abs(dense)))
    # LAPACK's back-substitution with the same factor
    ref = sla.cho_solve_banded((factor.ab, True), rhs[perm])
    out = np.empty_like(ref)
    out[perm] = ref
    np.testing.assert_allclose(x, out, rtol=0, atol=1e-14 * np.max(np.abs(out)))
    np.testing.assert_allclose(factor.solve(rhs[:, 0]), x[:, 0], rtol=0, atol=0)


def test_compiled_hertz_solve_matches_solve_contact() -> None:
    from fetrack.kernels.mixed_step import hertz_solve

    rng = np.random.default_rng(3)
    w = 8
    g = rng.standard_normal((w, w))
    comp = 1e-9 * (g @ g.T / w + np.eye(w))  # m/N, SPD
    delta0 = rng.uniform(-2e-5, 1e-4, w)  # some wheels lifted
    contact = HertzContact(np.full(w, 1e11))
    guess = rng.uniform(0.0, 1e5, w)
    ref_f, ref_d, ref_it = solve_contact(delta0, comp, contact, np.ones(w, bool), guess)
    force, delta = np.empty(w), np.empty(w)
    its = hertz_solve(delta0, comp, contact.stiffness, guess, force, delta, 1e-10, 60)
    assert its == ref_it and its > 1
    assert np.any(ref_f == 0.0) and np.any(ref_f > 0.0)
    np.testing.assert_allclose(force, ref_f, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(delta, ref_d, rtol=1e-12, atol=1e-18)


def test_compiled_wheel_envelopes_equal_the_python_loop_bit_for_bit() -> None:
    model = build_model(_train_over_step("numpy"))
    rails = ["left"] * 8
    trackers = [EnvelopeTracker(model, compiled=c) for c in (False, True)]
    rng = np.random.default_rng(4)
    x = 69.0 - np.array([0.0, 2.5, 17.5, 20.0, 26.0, 28.5, 43.5, 46.0])
    for step in range(400):
        # steps of up to two elements, a wheel midway between two nodes, one leaving the rail
        x = x + rng.uniform(0.0, 1.3)
        if step == 10:
            x[1] = 0.5 * (model.rail("left").x[200] + model.rail("left").x[201])
        forces = rng.uniform(0.0, 2e5, 8)
        comp = rng.uniform(-1e-4, 1e-4, 8)
        u = np.zeros(model.operators.n_dofs)
        for t in trackers:
            t.update(u, u, x.copy(), forces, rails, a=u, wheel_compression=comp)
    assert x.max() > 120.0  # the leading wheels ran off the rail's end
    for a, b in zip(trackers[0].envelopes(), trackers[1].envelopes(), strict=True):
        np.testing.assert_array_equal(a.minimum, b.minimum)
        np.testing.assert_array_equal(a.maximum, b.maximum)
