"""Seed 001's study files (issue 17 item 5): they parse into the members the seed describes,
and a few steps of the quick case run from the static state of Table 1's train.

References are the seed's own numbers (Park et al. 2020, Appl. Sci. 10, 7174: Table 1, Table 2,
KR C-14040's allowables, the 85 kN static wheel load) and hand arithmetic on them, not the
code's output.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fetrack import cli
from fetrack.case import Case
from fetrack.case.placement import end_time, start_position, wheelsets
from fetrack.study import sweep

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "examples" / "studies"
CASE = ROOT / "examples" / "seed001" / "ktx_transition.toml"
#: seed 001 Table 1, per rail: carbody 269.58 kN, 2 bogies 11.87 kN, 4 wheelsets 10.05 kN
WHEEL_LOAD_N = (269.58e3 + 2 * 11.87e3 + 4 * 10.05e3) / 4


@pytest.fixture()
def at_root(monkeypatch: pytest.MonkeyPatch) -> None:
    """The case's paths (mesh, settlement CSV) are relative to the repository's root."""
    monkeypatch.chdir(ROOT)


@pytest.mark.parametrize(
    ("study", "mesh"),
    [
        ("seed001_speed.toml", "meshes/seed001/seed001_transition.msh"),
        ("seed001_speed_quick.toml", "meshes/seed001/seed001_transition_quick.msh"),
    ],
)
def test_speed_study_members_are_the_seeds_speeds_and_train(
    study: str, mesh: str, at_root: None, tmp_path: Path
):
    plan = sweep.plan_study(sweep.Study.from_toml(STUDIES / study), tmp_path)
    speeds = [m.case.vehicle.speed for m in plan.members if m.case.vehicle is not None]
    np.testing.assert_allclose(speeds, [100 / 3.6, 200 / 3.6, 300 / 3.6], rtol=1e-12)
    case = plan.members[2].case
    assert str(case.substructure.mesh) == mesh
    # two cars of Table 1's geometry: bogie distance 14 m, wheelbase 3 m, 22.5 m apart
    names, offsets = wheelsets(case)
    assert len(names) == 8
    np.testing.assert_allclose(offsets, [0, 3, 14, 17, 22.5, 25.5, 36.5, 39.5], atol=1e-9)
    # the last wheelset starts 2 m onto the track (x = -9.9 m); the lead stops 2 m before 109.9
    assert start_position(case) == pytest.approx(-9.9 + 2.0 + 39.5)
    assert end_time(case) == pytest.approx((109.9 - 2.0 - 31.6) / (300 / 3.6), rel=1e-12)
    lines = {line.name: line for line in case.stress_lines}
    assert lines["TCL"].allowable == pytest.approx(1.7e6)  # KR C-14040
    assert lines["HSB"].allowable == pytest.approx(1.57e6)
    points = {w.name: (w.x, w.static) for w in case.wheel_loads}
    assert points == {
        "Point 1": (0.0, 85e3),
        "Point 2": (35.0, 85e3),
        "Point 3": (49.0, 85e3),
        "Point 4": (58.0, 85e3),
    }


def test_mohr_coulomb_study_makes_table2_trackbed_plastic(at_root: None, tmp_path: Path):
    plan = sweep.plan_study(sweep.Study.from_toml(STUDIES / "seed001_mc.toml"), tmp_path)
    assert len(plan.members) == 2
    linear = {m.name: m.model for m in plan.members[0].case.materials}
    assert set(linear.values()) == {"elastic"}
    case = plan.members[1].case
    mats = {m.name: m for m in case.materials}
    for name, c, phi in (("upper_trackbed", 3e3, 32.0), ("lower_trackbed", 5e3, 30.0)):
        assert mats[name].model == "mohr_coulomb"
        assert mats[name].cohesion == pytest.approx(c)
        assert mats[name].friction_angle == pytest.approx(phi)
    assert mats["TCL"].model == "elastic" and mats["HSB"].model == "elastic"
    assert case.vehicle is not None and case.vehicle.speed == pytest.approx(300 / 3.6)


@pytest.mark.slow
def test_quick_case_runs_a_few_steps_from_table1_static_loads(at_root: None, tmp_path: Path):
    """Five steps of the quick case at 300 km/h: it starts with every wheel at Table 1's static
    wheel load (83.38 kN, hand sum), stays there over the steps within 2 %, and checks the TCL
    and HSB against KR C-14040."""
    case = Case.from_toml(CASE)
    tiny = tmp_path / "tiny.toml"
    quick = {**case.quick, "analysis.t_end": 2.0e-4, "output.plots": False}
    case.model_copy(update={"quick": quick}).to_toml(tiny)
    out = tmp_path / "out"
    assert cli.main(["run", str(tiny), "--quick", "--out", str(out), "--quiet", "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["n_steps"] >= 3
    np.testing.assert_allclose(summary["initial_contact_forces_N"], WHEEL_LOAD_N, rtol=1e-6)
    probes = np.genfromtxt(out / "probes.csv", delimiter=",", names=True)
    np.testing.assert_allclose(probes["wheel_1_N"], WHEEL_LOAD_N, rtol=0.02)
    checked = {c["name"]: c for c in summary["stress_lines"]["checked"]}
    assert checked["TCL"]["allowable_Pa"] == pytest.approx(1.7e6) and checked["TCL"]["passed"]
    assert checked["HSB"]["allowable_Pa"] == pytest.approx(1.57e6) and checked["HSB"]["passed"]


def test_quick_mesh_is_the_scripts_with_the_documented_layer_volumes():
    """meshes/seed001/seed001_transition_quick.msh is what the script writes with the quick
    options (--dx 2.4 --dx-far 4.8 --dy 0.7 --slab-cells 1), and its layers have the volumes of
    the documented geometry in closed form (the wedges' and layers' areas by hand)."""
    import importlib.util

    from fetrack.mesh.io import read_msh

    folder = ROOT / "meshes" / "seed001"
    spec = importlib.util.spec_from_file_location("gen001", folder / "make_seed001_transition.py")
    assert spec is not None and spec.loader is not None
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    mesh = read_msh(folder / "seed001_transition_quick.msh")
    fresh = script.build(dx=2.4, dx_far=4.8, dy=0.7, slab_cells=1)
    np.testing.assert_allclose(mesh.nodes, fresh.points, atol=1e-12)
    # cell volumes by five tetrahedra (exact for the planar-faced hexahedra of the script)
    tets = ((0, 1, 3, 4), (1, 2, 3, 6), (1, 4, 5, 6), (3, 4, 6, 7), (1, 3, 4, 6))
    vol = np.zeros(mesh.cells.shape[0])
    for a, b, c, d in tets:
        pa, pb, pc, pd = (mesh.nodes[mesh.cells[:, i]] for i in (a, b, c, d))
        vol += np.einsum("ij,ij->i", pb - pa, np.cross(pc - pa, pd - pa)) / 6.0
    expected = {
        "TCL": 120 * 0.24 * 2.8,
        "HSB": 120 * 0.3 * 3.4,
        "abutment": 10 * 5.3 * 10,
        "cement_treated_gravel": 10 * 5 * (2 + 5 / 2),
        "gravel": 10 * 5 * 3,
        "reinforced_trackbed": 110 * 0.3 * 10,
        "upper_trackbed": 110 * 3 * 10 - 10 * (3 * 2 + (5**2 - 2**2) / 2) - 10 * 3 * 3,
        "lower_trackbed": 110 * 2 * 10 - 10 * (2 * 2 + 2**2 / 2) - 10 * 3 * 2,
    }
    for tag, name in enumerate(mesh.materials):
        assert vol[mesh.cell_material == tag].sum() == pytest.approx(expected[name], rel=1e-9)
    assert np.ptp(
        mesh.nodes[mesh.cells][:, :, 2][mesh.cell_material == mesh.materials.index("TCL")], axis=1
    ).max() == (pytest.approx(0.24))  # one cell through the TCL
    with pytest.raises(ValueError, match="slab_cells = 0"):
        script.build(slab_cells=0)
