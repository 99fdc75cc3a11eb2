"""Mohr–Coulomb layers under a track (fetrack.model.plastic_track, fetrack.run.plastic_track).

References: the linear run of the same track on the same layers (the elastic limit c → ∞ of
a separate operator path: the linear matrix-free kernel with its Rayleigh product, against
the Gauss-point stress update), the closed-form geostatic stress ``σzz = −γ d``,
``σxx = σyy = (1 − sin φ) σzz`` of a layered block (Jaky), the second law (a return-mapped
stress never does negative plastic work) and the softening of an elastic–perfectly-plastic
solid (its deflection is never smaller than the elastic one), and the uninterrupted run for a
resumed one.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fetrack.case import Case
from fetrack.model.model import build_model
from fetrack.model.plastic_track import column_k0_stress, track_geostatic_stress
from fetrack.run.analysis import simulate

TRACK = """
name = "track-on-mc"
[analysis]
type = "dynamic"
t_end = {t_end}
gravity = true
[rail]
element_length = 0.3
[railpads]
k = 110e6
[[materials]]
name = "trackbed"
E = 80e6
nu = 0.2
rho = 1800
{model}
cohesion = {cohesion}
friction_angle = 32.0
[[segments]]
name = "ballasted"
x0 = 0.0
x1 = 4.8
type = "ballasted"
sleeper = {{ length = 2.6 }}
layers = [{{ material = "trackbed", thickness = 0.6 }}, {{ material = "subsoil", thickness = 0.6 }}]
[substructure]
width = 4.0
element_size = {{ near = 0.3, far = 0.6, grading = 1.3 }}
[[loads]]
type = "moving"
x0 = 1.0
speed = 40.0
force = -150e3
[[probes]]
name = "rail"
quantity = "rail.uz"
x = 2.4
[[probes]]
name = "bed"
quantity = "soil.uz"
x = 2.4
z = -0.1
[[probes]]
name = "szz"
quantity = "soil.sigma_zz"
x = 2.4
z = -0.15
"""
MC = 'model = "mohr_coulomb"'


def _case(cohesion: float, *, plastic: bool = True, t_end: float = 0.008) -> Case:
    text = TRACK.format(t_end=t_end, model=MC if plastic else "", cohesion=cohesion)
    return Case.from_toml_string(text)


def test_geostatic_start_under_a_track_is_the_layered_closed_form() -> None:
    """The K0 field from the cell columns is Jaky's layered field, already in equilibrium with
    the lumped self-weight (correction at round-off), so σ0 is that field."""
    case = _case(3e3)
    cm = build_model(case).coupled
    assert cm is not None
    mesh = cm.soil_mesh.mesh
    mats = {n: case.material(n) for n in mesh.materials}
    s0, correction = track_geostatic_stress(cm, mats)
    assert correction < 1e-12
    from fetrack.elements.mohr_coulomb import gauss_point_coordinates

    z = gauss_point_coordinates(mesh.nodes[mesh.cells])[..., 2]
    depth = mesh.nodes[:, 2].max() - z
    top = np.array(mesh.materials)[mesh.cell_material] == "trackbed"
    g = 9.81
    # the trackbed's own weight over its 0.6 m; below, the subsoil's density from the case
    rho_sub = case.material("subsoil").density
    expected = np.where(
        top[:, None], -1800 * g * depth, -(1800 * g * 0.6 + rho_sub * g * (depth - 0.6))
    )
    np.testing.assert_allclose(s0[..., 2], expected, rtol=1e-9, atol=1e-6)
    jaky = 1.0 - np.sin(np.radians(32.0))
    np.testing.assert_allclose(s0[top][..., 0], jaky * s0[top][..., 2], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(column_k0_stress(mesh, mats), s0, rtol=1e-9, atol=1e-6)


def test_infinite_cohesion_under_a_track_equals_the_linear_run(verification) -> None:
    """c = 1e30 Pa: rail and soil displacements equal the linear run's to round-off; the stress
    probe differs by a constant, the two geostatic fields' difference (K0 field vs the elastic
    settlement with held faces), so its traffic part is equal too. A weak trackbed yields."""
    lin = simulate(build_model(_case(3e3, plastic=False)))
    mc = simulate(build_model(_case(1e30)))
    info = mc.info["mohr_coulomb"]
    assert info["plastic_work_J"] == 0.0 and info["yielded_cells"] == 0
    assert info["static_start_yielded_points"] == 0
    scale = np.max(np.abs(lin.probes[:, :2]))
    err = float(np.max(np.abs(mc.probes[:, :2] - lin.probes[:, :2]))) / scale
    assert err < 1e-10
    verification.record(
        component="Mohr–Coulomb trackbed under a track (mixed explicit/implicit run)",
        reference="the linear run of the same case (c → ∞ limit, linear kernel path)",
        quantity="rail and soil uz histories, error / largest |uz|",
        measured_error=err,
        tolerance=1e-10,
    )
    d = mc.probes[:, 2] - lin.probes[:, 2]
    np.testing.assert_allclose(d - d[0], 0.0, atol=1e-8 * np.max(np.abs(lin.probes[:, 2])))
    # c = 3 kPa: the moving load makes the trackbed yield beyond the static start, and the
    # elastic–perfectly-plastic bed lets the rail deflect more than the elastic one
    weak = simulate(build_model(_case(3e3)))
    info = weak.info["mohr_coulomb"]
    assert info["yielded_cells"] > 0 and info["max_equivalent_plastic_strain"] > 0.0
    assert info["plastic_work_J"] > info["static_start_plastic_work_J"] > 0.0
    assert np.min(weak.probe("rail")) < np.min(mc.probe("rail"))


def test_per_cell_plastic_work_is_never_negative() -> None:
    """The second law cell by cell: no Mohr–Coulomb cell has done negative plastic work."""
    from fetrack.run.track_soil import build_track_soil_system

    system = build_track_soil_system(build_model(_case(3e3)))
    state = system.initial_state()
    for _ in range(40):
        state = system.integrator.step(state)
    assert system.plastic is not None
    work = system.plastic.plastic.operator.plastic.plastic_work
    system.close()
    assert work.max() > 0.0
    assert work.min() >= -1e-12 * work.max()


def test_plastic_frames_and_resume(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The VTK frames carry equivalent_plastic_strain and the yielded flag (the flag is 1
    exactly where the strain is > 0; the last frame's strain is the run's largest) and the
    utilisation of the stored stresses (<= 1: convexity of the yield surface), and a run
    interrupted mid-way and resumed writes the uninterrupted run's probes.csv, byte for byte,
    and the same plastic work."""
    import meshio

    from fetrack import cli
    from fetrack.integrators import mixed_soil

    text = TRACK.format(t_end=0.008, model=MC, cohesion=3e3)
    text += '[output]\nvtk = { every = 0.004, fields = ["u"] }\n'
    case = tmp_path / "mc.toml"
    case.write_text(text, encoding="utf-8")
    common = ["--quiet", "--no-plots"]
    full, part = tmp_path / "full", tmp_path / "part"
    assert cli.main(["run", str(case), "--out", str(full), *common]) == 0
    frames = sorted((full / "frames").glob("solid_*.vtu"))
    assert len(frames) == 3
    last = meshio.read(frames[-1])
    eq = np.asarray(last.cell_data["equivalent_plastic_strain"][0])
    flag = np.asarray(last.cell_data["yielded"][0])
    np.testing.assert_array_equal(flag, (eq > 0).astype(flag.dtype))
    # the utilisation of the actual stress: a cell's mean of admissible Gauss-point stresses
    # is admissible (the yield surface is convex), so U <= 1 in every Mohr–Coulomb cell
    util = np.asarray(last.cell_data["mc_utilisation"][0])
    trackbed = np.asarray(last.cell_data["material:trackbed"][0]) == 1
    assert np.nanmax(util[trackbed]) <= 1.0 + 1e-9
    assert np.nanmax(util[trackbed & (flag == 1)]) > 0.9
    s_full = json.loads((full / "summary.json").read_text(encoding="utf-8"))
    assert eq.max() == pytest.approx(s_full["mohr_coulomb"]["max_equivalent_plastic_strain"])
    assert int(flag.sum()) == s_full["mohr_coulomb"]["yielded_cells"]

    real = mixed_soil.TrackSoilIntegrator.step
    calls = {"n": 0}

    def interrupt(self, state):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] == 25:
            raise KeyboardInterrupt
        return real(self, state)

    monkeypatch.setattr(mixed_soil.TrackSoilIntegrator, "step", interrupt)
    assert cli.main(["run", str(case), "--out", str(part), *common]) == cli.EXIT_INCOMPLETE
    monkeypatch.setattr(mixed_soil.TrackSoilIntegrator, "step", real)
    assert cli.main(["run", str(case), "--out", str(part), *common, "--resume"]) == 0
    s_part = json.loads((part / "summary.json").read_text(encoding="utf-8"))
    assert s_part["resumed_from_step"] == 24
    assert s_part["mohr_coulomb"] == s_full["mohr_coulomb"]
    assert (part / "probes.csv").read_bytes() == (full / "probes.csv").read_bytes()


def test_user_mesh_with_an_inclined_layer_starts_in_equilibrium(tmp_path: Path) -> None:
    """The case's own mesh with the layer interface tilted (up to 0.12 m over 4.8 m) and read
    back as ``substructure.mesh``: the column K0 field is then out of equilibrium, and the
    corrected σ0 balances the lumped self-weight at every free DOF (the geostatic start of a
    user mesh such as seed 001's wedges); with c = 1e30 the run equals the linear run."""
    from dataclasses import replace

    from fetrack.kernels.mohr_coulomb import PlasticHexForces
    from fetrack.mesh.io import write_msh

    generated = build_model(_case(3e3)).coupled
    assert generated is not None
    mesh = generated.soil_mesh.mesh
    z = mesh.nodes[:, 2]
    zt, zb = z.max(), z.min()
    nodes = mesh.nodes.copy()
    nodes[:, 2] += 0.12 * np.sin(np.pi * (z - zb) / (zt - zb)) * nodes[:, 0] / 4.8
    path = write_msh(tmp_path / "tilted.msh", replace(mesh, nodes=nodes))
    bounds = (
        'mesh_boundaries = { y_min = "roller", y_max = "roller", x_min = "roller", '
        'x_max = "roller", bottom = "fixed" }'
    )
    sub = f'[substructure]\nmesh = "{path}"\n{bounds}\ninterface = {{ tie = "area" }}\n'

    def user_case(plastic: bool) -> Case:
        text = TRACK.format(t_end=0.002, model=MC if plastic else "", cohesion=1e30)
        # the sleepers' rocking: the trackbed's constrained modulus over its 0.6 m (as the
        # generated layers default to)
        text = "\n".join(
            "support = { modulus = 1.48e8 }" if ln.startswith("layers = ") else ln
            for ln in text.splitlines()
        )
        head, rest = text.split("[substructure]")
        # the rail probe only (soil probes on a user mesh are the user-mesh tests' subject)
        rest = rest.split("[[loads]]", 1)[1].split('[[probes]]\nname = "bed"')[0]
        return Case.from_toml_string(head + sub + "[[loads]]" + rest)

    case = user_case(True)
    model = build_model(case)
    cm = model.coupled
    assert cm is not None
    user = cm.soil_mesh.mesh
    mats = {n: case.material(n) for n in user.materials}
    s0, correction = track_geostatic_stress(cm, mats)
    assert correction > 1e-3  # the tilted layers' K0 field does not balance the weight
    const = np.tile([1e9, 1e9, 1.0, np.inf, 1.0, np.inf], (user.n_cells, 1))
    f = PlasticHexForces(user.cells, user.n_nodes, user.nodes[user.cells], const, s0)
    residual = f.forces(np.zeros(3 * user.n_nodes)) - cm.soil_gravity
    free = np.setdiff1d(np.arange(3 * user.n_nodes), cm.fixed_static)
    assert np.max(np.abs(residual[free])) < 1e-9 * np.max(np.abs(cm.soil_gravity))
    mc = simulate(model)
    lin = simulate(build_model(user_case(False)))
    scale = np.max(np.abs(lin.probes))
    np.testing.assert_allclose(mc.probes, lin.probes, atol=1e-10 * scale)


def test_static_analysis_of_a_track_on_mohr_coulomb_is_refused() -> None:
    """The static analysis of a track on Mohr–Coulomb layers: NotImplementedError naming it."""
    case = _case(3e3)
    static = case.model_copy(
        update={"analysis": case.analysis.model_copy(update={"type": "static"})}
    )
    with pytest.raises(NotImplementedError, match=r"static analysis.*\['trackbed'\]"):
        build_model(static)
