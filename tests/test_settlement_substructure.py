"""``[settlement]`` under a track on the 3D substructure (issue 17 item 3): the settled top
surface as the rest offset (gap ``g = −s``) of the bonded interface pairs.

Independent references (rigid-body kinematics, exact): a uniform settlement ``s₀`` moves the
whole track down by ``s₀`` and leaves the interface forces and the soil stresses unchanged;
a linear settlement ``s = a + b x`` (the gentlest profile: no curvature) rotates it rigidly,
so every rail point moves by ``s(x)`` and the soil again feels nothing. Both on the layered
mesher's node-to-node interface and on a user mesh tied by shape functions (a mesh the slab's
nodes do not share). And consistency: a dynamic run without traffic on a curved (cosine)
settlement stays at its static state (the static state's gap load is the integrator's).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from verification_report import VerificationRecorder

from fetrack.case import Case
from fetrack.errors import CaseError
from fetrack.mesh.io import write_msh
from fetrack.mesh.soil import Layer, SoilSegment, layered_mesh
from fetrack.model.model import build_model
from fetrack.run.analysis import simulate

CASE = """
name = "settled-slab"
[analysis]
type = "static"
gravity = true
[rail]
count = 2
element_length = 0.3
[railpads]
k = 110e6
[[segments]]
name = "slab"
x0 = 0.0
x1 = 9.0
type = "slab"
slab = {{ width = 3.0, thickness = 0.3, grid_spacing = 0.3 }}
{layers}
[substructure]
{sub}
[[loads]]
type = "point"
x = 4.5
force = -100e3
[[probes]]
name = "rail_mid"
quantity = "rail.uz"
x = 4.5
[[probes]]
name = "rail_1.5"
quantity = "rail.uz"
x = 1.5
[[probes]]
name = "rail_7.5"
quantity = "rail.uz"
x = 7.5
[[probes]]
name = "interface"
quantity = "interface.force"
x = 4.5
[[probes]]
name = "soil_stress"
quantity = "soil.sigma_zz"
x = 4.5
"""
LAYERS = (
    'layers = [{ material = "ballast", thickness = 0.3 }, '
    '{ material = "subsoil", thickness = 1.2 }]'
)
GENERATED = """width = 4.0
element_size = { near = 0.3, far = 0.6, grading = 1.3 }
boundaries = { sides = "roller", ends = "roller", bottom = "fixed" }"""
X = {"rail_mid": 4.5, "rail_1.5": 1.5, "rail_7.5": 7.5}


def _run(sub: str, layers: str, extra: str = "") -> dict[str, float]:
    case = Case.from_toml_string(CASE.format(layers=layers, sub=sub) + extra)
    r = simulate(build_model(case))
    return {n: float(v) for n, v in zip(r.probe_names, r.probes[0], strict=True)}


@pytest.fixture(scope="module")
def user_mesh(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A block re-meshed every 0.27 m along x (the slab's lines are every 0.3 m)."""
    seg = SoilSegment("slab", 0.0, 9.0, (Layer("ballast", 0.3), Layer("subsoil", 1.2)))
    from fetrack.mesh.soil import MeshSizing

    m = layered_mesh([seg], 4.0, MeshSizing(along=0.27, near=0.3, far=0.6, growth=1.3))
    path = write_msh(tmp_path_factory.mktemp("settle") / "block.msh", m.mesh)
    return (
        f'mesh = "{path}"\nmesh_boundaries = {{ y_min = "roller", y_max = "roller", '
        'x_min = "roller", x_max = "roller", bottom = "fixed" }'
    )


@pytest.mark.parametrize("where", ["layered", "user mesh"])
def test_uniform_and_linear_settlements_move_the_track_rigidly(
    where: str, user_mesh: str, tmp_path: Path, verification: VerificationRecorder
) -> None:
    sub, layers = (GENERATED, LAYERS) if where == "layered" else (user_mesh, "")
    level = _run(sub, layers)
    # uniform: an abrupt step before the track starts
    uniform = _run(sub, layers, "[settlement]\namplitude = 0.01\nlength = 0.0\nx0 = -1.0\n")
    ramp_file = tmp_path / "ramp.csv"
    ramp_file.write_text("x [m],z [mm]\n-1.0,0.0\n10.0,-11.0\n")
    ramp = _run(sub, layers, f'[settlement]\nshape = "csv"\nfile = "{ramp_file}"\n')
    err = 0.0
    for name, x in X.items():
        assert uniform[name] - level[name] == pytest.approx(-0.01, rel=0.0, abs=1e-11)
        assert ramp[name] - level[name] == pytest.approx(-1e-3 * (x + 1.0), rel=0.0, abs=1e-11)
        err = max(
            err,
            abs(uniform[name] - level[name] + 0.01),
            abs(ramp[name] - level[name] + 1e-3 * (x + 1.0)),
        )
    if where == "layered":
        verification.record(
            component="[settlement] under a track on the substructure (layered mesher)",
            reference="rigid-body kinematics: the track moves by s(x), uniform and linear s",
            quantity="rail displacement change minus s(x) at three points, layered mesher",
            measured_error=err,
            tolerance=1e-11,
            unit="m",
        )
    else:
        verification.record(
            component="[settlement] under a track on the substructure (user mesh, area tie)",
            reference="rigid-body kinematics: the track moves by s(x), uniform and linear s",
            quantity="rail displacement change minus s(x) at three points, user mesh",
            measured_error=err,
            tolerance=1e-11,
            unit="m",
        )
    for name in ("interface", "soil_stress"):
        scale = abs(level[name])
        assert uniform[name] == pytest.approx(level[name], abs=1e-9 * scale)
        assert ramp[name] == pytest.approx(level[name], abs=1e-9 * scale)


@pytest.mark.slow
def test_dynamic_run_stays_at_the_settled_static_state() -> None:
    text = CASE.format(layers=LAYERS, sub=GENERATED)
    text = text.replace('type = "static"', 'type = "dynamic"\nt_end = 0.005\ndt = "auto"')
    text = text.replace("force = -100e3", "force = 0.0")
    case = Case.from_toml_string(text + "[settlement]\namplitude = 0.01\nlength = 4.0\nx0 = 2.5\n")
    r = simulate(build_model(case))
    P = r.probes
    # the slab follows the curved settlement only in part (its bending): mid-way 5 mm down
    # at most, fully settled beyond x0 + L
    assert -0.0060 < r.probe("rail_mid")[0] < -0.0045
    assert r.probe("rail_7.5")[0] < -0.0095
    drift = np.abs(P - P[0]).max(axis=0)
    scale = np.abs(P[0])
    assert np.all(drift <= 1e-9 * scale + 1e-12)


def test_heave_and_tension_free_pairs_are_refused(tmp_path: Path) -> None:
    heave = tmp_path / "heave.csv"
    heave.write_text("x [m],z [mm]\n0.0,0.0\n9.0,2.0\n")
    with pytest.raises(CaseError, match=r"settlement: s = .* mm at x = .* is a heave"):
        _run(GENERATED, LAYERS, f'[settlement]\nshape = "csv"\nfile = "{heave}"\n')
    sub = GENERATED + "\ninterface = { slab_unilateral = true }"
    with pytest.raises(NotImplementedError, match="tension-free"):
        _run(sub, LAYERS, "[settlement]\namplitude = 0.01\nlength = 4.0\nx0 = 2.5\n")
