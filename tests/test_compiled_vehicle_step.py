"""The compiled step of a vehicle on a bonded track (``analysis.mixed_step``) against its numpy
reference, and its profile back-substitution against LAPACK's.

The reference of the whole step is the numpy step of
:class:`fetrack.integrators.mixed.VehicleTrackIntegrator` (SuperLU, the cached rail columns
gathered with numpy, :func:`~fetrack.integrators.mixed.solve_contact`): a CRH3 car at 350 km/h
from a slab-track approach onto two 32 m girders on bearings, the middle support settled by
10 mm (seed 003's layered stack), gives the same histories, envelopes and deck amplification
through both to the solvers' round-off. A checkpoint of the compiled step's column cache
resumes bit for bit. The row-profile triangular solves are checked against
``scipy.linalg.cho_solve_banded`` and a dense solve.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg as sla

from fetrack.case import Case
from fetrack.integrators.compiled_step import BandedFactor
from fetrack.model import build_model
from fetrack.run import simulate
from fetrack.run.checkpoint import capture, load_checkpoint, restore, save_checkpoint
from fetrack.run.vehicle_track import build_vehicle_track_system

EXAMPLE = Path(__file__).parents[1] / "examples" / "seed003" / "train_32m.toml"


def _car_onto_bridge(mixed_step: str, t_end: float = 0.3) -> Case:
    """One CRH3 car at 350 km/h on 30 m of approach, two 32.6 m girders (supports 0 … 2, the
    middle one settled by 10 mm) and 10 m of exit: the leading wheelset crosses support 0
    and the first girder within ``t_end``."""
    data: dict[str, Any] = tomllib.loads(EXAMPLE.read_text(encoding="utf-8"))
    data["analysis"].update({"t_end": t_end, "mixed_step": mixed_step})
    data["vehicle"]["consist"] = [{"preset": "CRH3", "count": 1}]
    approach, bridge, exit_ = data["segments"]
    approach["x0"] = -30.0
    bridge["x1"] = 65.4
    bridge["bridge"]["settlements"] = [{"pier": 1, "value": 0.010}]
    exit_.update({"x0": 65.4, "x1": 75.4})
    probes = {p["name"]: p for p in data["probes"]}
    probes["deck_mid_span_4"]["x"] = 16.35  # mid-span of girder 0 (the one the car enters)
    probes["deck_acc_mid_span_4"]["x"] = 16.35
    probes["deck_acc_mid_span_3"]["x"] = 49.05
    probes["pad_at_settled_pier"]["x"] = 32.7
    probes["pad_at_neighbour_pier"]["x"] = 0.0
    data["probes"] = [p for p in data["probes"] if p["name"] != "carbody_8"]
    return Case.from_dict(data)


@pytest.fixture(scope="module")
def runs() -> dict[str, Any]:
    return {kind: simulate(build_model(_car_onto_bridge(kind))) for kind in ("numpy", "auto")}


def test_the_compiled_step_repeats_the_numpy_step_on_a_settled_bridge(
    runs: dict[str, Any],
) -> None:
    ref, new = runs["numpy"], runs["auto"]
    np.testing.assert_array_equal(new.time, ref.time)
    assert new.probe_names == ref.probe_names
    wheel = ref.probe("wheel_1")
    # a real transient: the wheel force moves by kilonewtons over the support and the girder
    assert np.ptp(wheel) > 1e3
    assert np.ptp(ref.probe("deck_mid_span_4")) > 1e-4  # the girder deflects under the car
    for k, name in enumerate(ref.probe_names):
        scale = float(np.ptp(ref.probes[:, k]))
        err = float(np.max(np.abs(new.probes[:, k] - ref.probes[:, k])))
        # measured: forces and displacements ≤ 2.1e-7 of their range (wheel force 1.5e-8, deck
        # 7.8e-8, pads 1.3e-8 … 2.1e-7); accelerations to 1e-6 m/s² absolute: a = c0 (u₁ − u₀)
        # − …, c0 = 1/(βΔt²) = 2.5e7 s⁻² times the round-off of u (~4e-14 m; banded Cholesky
        # against SuperLU on a matrix holding rail, mortar, bearing and girder stiffnesses;
        # PARDISO against SuperLU differs as much on seed 003's member, benchmarks/RESULTS.md)
        accel = name.startswith(("deck_acc", "carbody"))
        tol = 1e-6 * scale + (1e-5 if accel else 0.0)
        assert err <= tol, (name, err, scale)
    for a, b in zip(ref.envelopes, new.envelopes, strict=True):
        for lo_hi in ("minimum", "maximum"):
            va, vb = getattr(a, lo_hi), getattr(b, lo_hi)
            np.testing.assert_array_equal(np.isnan(va), np.isnan(vb))
            scale = float(np.nanmax(np.abs(va)))
            # measured ≤ 8e-8 of the largest value (pad forces), ≤ 3e-9 (wheel forces)
            np.testing.assert_allclose(vb, va, rtol=0.0, atol=1e-6 * scale, equal_nan=True)
    amp_ref = ref.info["deck_amplification"]["deck_mid_span_4"]["amplification"]
    amp_new = new.info["deck_amplification"]["deck_mid_span_4"]["amplification"]
    assert amp_new == pytest.approx(amp_ref, rel=1e-6)  # measured 6.6e-8


def test_the_automatic_choice_compiles_a_layered_bridge_and_numpy_does_not() -> None:
    auto = build_vehicle_track_system(build_model(_car_onto_bridge("auto", 0.01)))
    numpy_ = build_vehicle_track_system(build_model(_car_onto_bridge("numpy", 0.01)))
    try:
        step = auto.integrator.compiled_step  # type: ignore[attr-defined]
        assert step is not None
        assert step.bandwidth <= 24  # a chain of four layers: a narrow band
        assert numpy_.integrator.compiled_step is None  # type: ignore[attr-defined]
        with pytest.raises(ValueError, match="other step kernel"):
            numpy_.integrator.restore_checkpoint_state(  # type: ignore[attr-defined]
                auto.integrator.checkpoint_state()  # type: ignore[attr-defined]
            )
    finally:
        auto.close()
        numpy_.close()


def test_a_checkpoint_of_the_compiled_step_resumes_bit_for_bit(tmp_path: Path) -> None:
    """Steps after a checkpoint of the state and the column cache, loaded into a new system,
    are the same floats as those of the uninterrupted run."""
    steps, saved_at = 300, 120
    system = build_vehicle_track_system(build_model(_car_onto_bridge("compiled", 0.2)))
    integ: Any = system.integrator
    state, history = system.initial_state(), []
    path = tmp_path / "checkpoint.npz"
    for step in range(1, steps + 1):
        state = integ.step(state)
        history.append((state.contact_force.copy(), state.track.displacement.copy()))
        if step == saved_at:
            save_checkpoint(path, {"step": step}, {"state": state, "integ": capture(integ)})
            solved_then = integ.compiled_step.solves
    # the car went on solving new rail columns after the checkpoint
    assert integ.compiled_step.solves > solved_then > 0
    system.close()
    again = build_vehicle_track_system(build_model(_car_onto_bridge("compiled", 0.2)))
    sections = load_checkpoint(path, {}).sections
    restore(again.integrator, sections["integ"])
    state = sections["state"]
    assert again.integrator.compiled_step.solves == solved_then  # type: ignore[attr-defined]
    for step in range(saved_at + 1, steps + 1):
        state = again.integrator.step(state)
        now = (state.contact_force, state.track.displacement)
        for got, want in zip(now, history[step - 1], strict=True):
            np.testing.assert_array_equal(got, want, err_msg=f"step {step}")
    again.close()


def _spd_chain(n: int, seed: int) -> np.ndarray:
    """A dense SPD matrix of a chain with couplings 1 and 3 DOFs apart (a gappy band)."""
    rng = np.random.default_rng(seed)
    a = np.diag(rng.uniform(0.5, 1.0, n))
    for gap in (1, 3):
        k = rng.uniform(0.1, 2.0, n - gap)
        for i in range(n - gap):
            a[i, i] += k[i]
            a[i + gap, i + gap] += k[i]
            a[i, i + gap] -= k[i]
            a[i + gap, i] -= k[i]
    return a


def test_the_profile_solve_matches_lapack_and_a_dense_solve() -> None:
    import scipy.sparse as sp

    from fetrack.kernels.banded import band_to_profile, profile_solve_into

    n = 60
    p = np.random.default_rng(4).permutation(n)
    scrambled = _spd_chain(n, 3)[np.ix_(p, p)]
    factor = BandedFactor(sp.csr_matrix(scrambled))  # reverse Cuthill–McKee undoes `p`
    inv = np.empty(n, dtype=np.int64)
    inv[factor.perm] = np.arange(n)
    diag, vals, ptr, first = band_to_profile(factor.ab)
    # the envelope of a chain with a coupling 3 apart: at most 3 entries left of the diagonal
    assert vals.size <= 3 * n and vals.size < factor.bandwidth * n
    rhs = np.random.default_rng(5).standard_normal(n)
    out, work = np.empty(n), np.empty(n)
    profile_solve_into(diag, vals, ptr, first, factor.perm, rhs, out, work, 0)
    reference = sla.cho_solve_banded((factor.ab, True), rhs[factor.perm])
    np.testing.assert_allclose(out[factor.perm], reference, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out, np.linalg.solve(scrambled, rhs), rtol=1e-10, atol=1e-12)
    # a unit vector: the forward solve may start at its permuted position
    d = 17
    e = np.zeros(n)
    e[d] = 1.0
    profile_solve_into(diag, vals, ptr, first, factor.perm, e, out, work, int(inv[d]))
    np.testing.assert_allclose(out, np.linalg.solve(scrambled, e), rtol=1e-10, atol=1e-12)
