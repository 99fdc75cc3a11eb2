"""Mohr–Coulomb layers in the dynamic run of a soil-only case (fetrack.model.plasticity).

References: the linear run of the same block (the elastic limit c → ∞, a separate operator
path: the linear matrix-free kernel), the geostatic equilibrium ``σzz = −γ (z_s − z)``,
``σxx = σyy = K0 σzz`` (closed form: the block must stay at rest under gravity alone), and the
second law (the plastic work of a return-mapped stress is never negative).
"""

from __future__ import annotations

import numpy as np
import pytest

from fetrack.case import Case, ProbeReference
from fetrack.kernels.mohr_coulomb import hex8_gauss_geometry
from fetrack.model.model import build_model
from fetrack.model.soil import soil_load_vector
from fetrack.run.analysis import simulate
from fetrack.run.soil import SoilSystem, build_soil_system

BLOCK = """
name = "mc_block"
[analysis]
type = "dynamic"
t_end = 0.08
dt = "auto"
gravity = {gravity}

[[materials]]
name = "top"
E = 60e6
nu = 0.3
rho = 1800
{top_model}

[[materials]]
name = "base"
E = 150e6
nu = 0.25
rho = 2000

[substructure]
length = 3.0
width = 2.0
layers = [{{ material = "top", thickness = 1.0 }}, {{ material = "base", thickness = 1.0 }}]
element_size = {{ near = 0.5, far = 0.5, grading = 1.0 }}
boundaries = {boundaries}

[[loads]]
type = "point"
on = "soil"
x = 1.5
y = 0.0
force = {force}
history = [[0.0, 0.0], [0.04, 1.0]]

[[probes]]
name = "surface"
quantity = "soil.uz"
x = 1.5

[[probes]]
name = "edge"
quantity = "soil.uz"
x = 0.5
y = 0.5

[[probes]]
name = "deep"
quantity = "soil.uz"
x = 1.5
z = -1.0

[[probes]]
name = "stress_top"
quantity = "soil.sigma_zz"
x = 1.2
z = -0.6

[[probes]]
name = "stress_base"
quantity = "soil.sigma_zz"
x = 1.2
z = -1.3
"""

ROLLER = '{ sides = "roller", ends = "roller", bottom = "fixed" }'
ABSORBING = '{ sides = "absorbing", ends = "absorbing", bottom = "absorbing" }'


def _case(top_model: str, *, gravity: bool = False, force: float = -20e3, bc: str = ROLLER) -> Case:
    text = BLOCK.format(
        gravity=str(gravity).lower(), top_model=top_model, force=force, boundaries=bc
    )
    return Case.from_toml_string(text)


MC_STRONG = 'model = "mohr_coulomb"\ncohesion = 1e12\nfriction_angle = 30.0'
MC_WEAK = 'model = "mohr_coulomb"\ncohesion = 5e3\nfriction_angle = 30.0'
MC_SAND = 'model = "mohr_coulomb"\ncohesion = 0.0\nfriction_angle = 35.0'


def test_below_yield_equals_the_linear_run(verification) -> None:
    """c = 10¹² Pa (never yields): the Mohr–Coulomb run equals the linear run to round-off."""
    linear = simulate(build_model(_case("")))
    plastic = simulate(build_model(_case(MC_STRONG)))
    assert plastic.info["dt_s"] == linear.info["dt_s"]
    uz, sz = slice(0, 3), slice(3, 5)
    peak = np.max(np.abs(linear.probes[:, uz]))
    assert peak > 1e-5  # the load does deform the block
    np.testing.assert_allclose(plastic.probes[:, uz], linear.probes[:, uz], atol=1e-10 * peak)
    verification.record(
        component="Mohr–Coulomb soil in a dynamic run",
        reference="the linear run of the same block (c → ∞)",
        quantity="surface and deep settlement histories, relative to the peak",
        measured_error=float(np.max(np.abs(plastic.probes[:, uz] - linear.probes[:, uz])) / peak),
        tolerance=1e-10,
    )
    # σzz: the stored Gauss-point stresses interpolated, against D B u of the linear run
    speak = np.max(np.abs(linear.probes[:, sz]))
    assert speak > 1e3
    np.testing.assert_allclose(plastic.probes[:, sz], linear.probes[:, sz], atol=1e-9 * speak)
    assert plastic.info["mohr_coulomb"]["plastic_work_J"] == 0.0
    assert plastic.info["mohr_coulomb"]["yielded_cells"] == 0


def _stored_energy(system: SoilSystem) -> float:
    """Elastic energy of the state: ``½ uᵀK u`` of the elastic cells and ``½ σ:C⁻¹:σ`` of the
    Mohr–Coulomb cells' stored Gauss-point stresses (the top material: E = 60 MPa, ν = 0.3)."""
    plastic = system.plastic
    assert plastic is not None
    op = plastic.operator
    mesh = system.soil.mesh
    young, nu = 60e6, 0.3
    wdet = hex8_gauss_geometry(mesh.nodes[mesh.cells[plastic.plastic_cells]])[1]
    s = op.plastic.stress
    eps = np.empty_like(s)
    trace = s[..., :3].sum(axis=-1, keepdims=True)
    eps[..., :3] = ((1.0 + nu) * s[..., :3] - nu * trace) / young
    eps[..., 3:] = s[..., 3:] * 2.0 * (1.0 + nu) / young
    return float(0.5 * np.sum(np.sum(s * eps, axis=-1) * wdet))


def test_yielding_block_dissipates_and_settles_more(verification) -> None:
    """A weak top layer (c = 5 kPa, φ = 30°) under 60 kN on one node: cells yield, every cell's
    plastic work is >= 0, the surface settles more than in the linear run, and the energy
    balances (no damping, rigid supports): external work = kinetic + stored + plastic work."""
    force = -60e3
    linear = simulate(build_model(_case("", force=force)))
    model = build_model(_case(MC_WEAK, force=force))
    system = build_soil_system(model)
    soil = system.soil
    dt = system.grid.dt
    state = system.initial_state()
    f_old = soil_load_vector(soil, 0.0)
    work_ext, surface = 0.0, [0.0]
    for i in range(1, system.grid.n_steps + 1):
        new = system.step(state, i, i * dt)
        f_new = soil_load_vector(soil, i * dt)
        work_ext += 0.5 * float((f_old + f_new) @ (new.u - state.u))
        surface.append(float(system.observe(new, i, i * dt).probes[0]))
        state, f_old = new, f_new
    assert system.plastic is not None
    mc = system.plastic.summary()
    assert mc["yielded_cells"] > 0 and mc["max_equivalent_plastic_strain"] > 0.0
    work = system.plastic.operator.plastic.plastic_work
    assert mc["plastic_work_J"] > 0.0
    assert work.min() >= -1e-12 * work.sum()
    assert -min(surface) > 1.05 * -np.min(linear.probe("surface"))
    kinetic = 0.5 * float(state.v @ (soil.mass * state.v))
    linear_cells = system.plastic.operator.linear
    stored = _stored_energy(system) + 0.5 * float(state.u @ linear_cells.apply(state.u))
    balance = kinetic + stored + mc["plastic_work_J"]
    assert balance == pytest.approx(work_ext, rel=0.01)
    verification.record(
        component="Mohr–Coulomb soil in a dynamic run",
        reference="energy balance: external work = kinetic + elastic + plastic work",
        quantity="energy of a yielding block under a ramped point load",
        measured_error=abs(balance - work_ext) / work_ext,
        tolerance=0.01,
    )


@pytest.mark.parametrize("bc", [ROLLER, ABSORBING], ids=["roller", "absorbing"])
def test_gravity_only_stays_at_rest(bc: str, verification) -> None:
    """Gravity, no load, a cohesionless top layer (Jaky's K0, inside the yield surface) on an
    elastic base (K0 = ν/(1 − ν)): the geostatic stresses carry the weight, nothing moves."""
    case = _case(MC_SAND, gravity=True, force=0.0, bc=bc)
    traffic = case.probes[3].model_copy(
        update={"name": "traffic", "reference": ProbeReference.TRAFFIC}
    )
    case = case.model_copy(update={"probes": (*case.probes, traffic)})
    result = simulate(build_model(case))
    # the linear settlement under the weight, ρ g H²/(2 M) ~ 1e-4 m, sets the scale
    moved = float(np.max(np.abs(result.probes[:, :3])))
    assert moved < 1e-12
    verification.record(
        component="Mohr–Coulomb soil in a dynamic run",
        reference="geostatic equilibrium σzz = −γ(z_s − z), σxx = σyy = K0 σzz",
        quantity="largest displacement under gravity alone, m",
        measured_error=moved,
        tolerance=1e-12,
    )
    mc = result.info["mohr_coulomb"]
    assert mc["plastic_work_J"] == 0.0 and mc["yielded_cells"] == 0
    # σzz = −∫ρ g dz: 0.6 m of the top layer; 1 m of it and 0.3 m of the base
    g = 9.81  # fetrack.materials.GRAVITY
    expected = [-1800 * g * 0.6, -(1800 * g * 1.0 + 2000 * g * 0.3)]
    np.testing.assert_allclose(
        result.probes[:, 3:5], np.broadcast_to(expected, (len(result.time), 2)), rtol=1e-12
    )
    # measured from the self-weight state (the start): nothing changes
    assert np.max(np.abs(result.probe("traffic"))) < 1e-9


def test_static_path_still_refuses_mohr_coulomb() -> None:
    """What is not wired refuses with NotImplementedError naming the path."""
    case = _case(MC_WEAK)
    static = case.model_copy(
        update={"analysis": case.analysis.model_copy(update={"type": "static"})}
    )
    with pytest.raises(NotImplementedError, match="static analysis"):
        build_model(static)


def test_cli_run_reports_the_plastic_work(tmp_path) -> None:
    """``fetrack check`` accepts a yielding soil-only case and ``fetrack run`` writes its plastic
    work to summary.json."""
    import json

    from fetrack import cli

    # 0.02 s: yielding has begun, and the strain under the load stays below the run's 1 %
    # plausibility bound (0.03 s reaches it with the element-bound time step: exit 6, suspect)
    text = BLOCK.format(gravity="true", top_model=MC_WEAK, force=-60e3, boundaries=ROLLER).replace(
        "t_end = 0.08", "t_end = 0.02"
    )
    path = tmp_path / "mc.toml"
    path.write_text(text, encoding="utf-8")
    assert cli.main(["check", str(path)]) == 0
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    mc = summary["mohr_coulomb"]
    assert mc["plastic_work_J"] > 0.0 and mc["yielded_cells"] > 0
