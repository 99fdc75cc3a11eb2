"""A track standing on the 3D substructure, from a case file."""

from __future__ import annotations

import numpy as np
import pytest

from fetrack import cli
from fetrack.case import Case
from fetrack.materials import GRAVITY
from fetrack.model.model import build_model
from fetrack.run.analysis import simulate

CASE = """
name = "coupled-small"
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
x1 = 4.8
type = "slab"
slab = { width = 3.0, thickness = 0.35, grid_spacing = 0.3 }
layers = [{ material = "fpl", thickness = 0.3 }, { material = "subsoil", thickness = 0.9 }]
[[segments]]
name = "ballasted"
x0 = 4.8
x1 = 9.6
type = "ballasted"
sleeper = { length = 2.6 }
layers = [{ material = "ballast", thickness = 0.3 }, { material = "subsoil", thickness = 0.9 }]
[substructure]
width = 4.0
element_size = { near = 0.3, far = 0.6, grading = 1.3 }
boundaries = { sides = "roller", ends = "roller", bottom = "fixed" }
[[probes]]
name = "rail-slab"
quantity = "rail.uz"
x = 2.7
[[probes]]
name = "rail-ballasted"
quantity = "rail.uz"
x = 7.5
"""


def test_coupled_static_equilibrium_carries_the_track_weight(verification):
    """Under self-weight the interface carries exactly the weight of the track (statics),
    and every supported node has a solid node under it."""
    model = build_model(Case.from_toml_string(CASE))
    cm = model.coupled
    assert cm is not None
    result = simulate(model)
    u_t, u_s, _ = cm.static_solution(cm.track.gravity, cm.soil_gravity)
    itf = cm.interface
    # compression on the normal (vertical) rows: the track above the soil node
    force = itf.stiffness * (u_s[itf.soil_dofs] - u_t[itf.track_dofs])
    vertical = np.asarray(itf.normal)
    track_weight = -cm.track.gravity.sum()
    assert force[vertical].sum() == pytest.approx(track_weight, rel=1e-8)
    verification.record(
        component="coupled case (track on the 3D soil): self-weight",
        reference="statics: the interface carries the track's weight",
        quantity="sum of the interface normal forces",
        measured_error=verification.relative_error(force[vertical].sum(), track_weight),
        tolerance=1e-8,
    )
    weight_kg = track_weight / GRAVITY
    assert weight_kg > 2 * 9.6 * 60.2  # rails alone, at least
    assert result.probe("rail-slab")[0] < 0 and result.probe("rail-ballasted")[0] < 0


def test_check_reports_the_coupled_step(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(CASE.replace('type = "static"', 'type = "dynamic"\nt_end = 0.01'))
    assert cli.main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "interface pairs" in out and "soil stability  Zhai explicit bound" in out


def test_layers_without_substructure_are_refused():
    from fetrack.errors import CaseError

    head, rest = CASE.split("[substructure]")
    probes = "[[probes]]" + rest.split("[[probes]]", 1)[1]
    with pytest.raises(CaseError, match=r"segments\[0\]\.layers needs a \[substructure\]"):
        Case.from_toml_string(head + probes)


def test_soil_and_interface_probes_under_the_track_are_consistent(verification):
    """Under the rail at the loaded sleeper (x = 7.5 m, 50 kN on each rail), against numbers
    worked out by hand:

    - the interface spring is the documented rule ``k_z = penalty · M · A / h``: penalty 10,
      the ballast's constrained modulus M = E(1−ν)/((1+ν)(1−2ν)) = 144.4 MPa, the bearing
      area A of the sleeper node under the rail (half the node gaps on either side along the
      sleeper, (1.3 − 0.7175)/6 and 1.435/15 m, times the 0.25 m width) and the top element
      height h = 0.3 m (the ballast layer in one element): soil.uz − sleeper.uz =
      interface.force / k_z (both displacements from the as-built state), within 1e-9
      (measured 1e-15);
    - the loaded sleeper's vertical equilibrium: the interface forces on its 28 nodes carry
      the two pad.force probes plus its own weight ρ g w h L = 3188 N, within 1e-9
      (measured 9e-13);
    - the two rails' pad forces are equal (the model is symmetric about y = 0);
    - the interface is in compression and the stress probe (total stress) too."""
    text = (
        CASE
        + """
[[loads]]
type = "point"
x = 7.5
force = -50e3
[[probes]]
name = "sleeper"
quantity = "sleeper.uz"
x = 7.5
[[probes]]
name = "soil"
quantity = "soil.uz"
x = 7.5
y = 0.7175
[[probes]]
name = "interface"
quantity = "interface.force"
x = 7.5
[[probes]]
name = "pad-left"
quantity = "pad.force"
x = 7.5
[[probes]]
name = "pad-right"
quantity = "pad.force"
x = 7.5
rail = "right"
[[probes]]
name = "stress"
quantity = "soil.sigma_zz"
x = 7.5
y = 0.7175
z = -0.15
"""
    )
    model = build_model(Case.from_toml_string(text))
    result = simulate(model)
    e, nu = 130e6, 0.2  # the ballast preset
    constrained = e * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    bearing = 0.5 * ((1.3 - 0.7175) / 6 + 1.435 / 15) * 0.25
    k_rule = 10.0 * constrained * bearing / 0.3
    force = result.probe("interface")[0]
    assert force > 0
    assert result.probe("soil")[0] - result.probe("sleeper")[0] == pytest.approx(
        force / k_rule, rel=1e-9
    )
    # the loaded sleeper as a free body: its interface rows against its pads and weight
    cm = model.coupled
    from fetrack.model.loads import LoadSet

    u_t, u_s, _ = cm.static_solution(
        LoadSet(model).static_vector() + cm.track.gravity, np.zeros(cm.n_soil)
    )
    itf = cm.interface
    rows_force = itf.stiffness * (u_s[itf.soil_dofs] - u_t[itf.track_dofs])
    xyz = cm.track_mesh.nodes[cm.track_nodes[itf.pair]]
    under = itf.normal & np.isclose(xyz[:, 0], 7.5) & (xyz[:, 2] < -1e-9)
    pads = result.probe("pad-left")[0] + result.probe("pad-right")[0]
    weight = 2500.0 * GRAVITY * 0.25 * 0.2 * 2.6
    assert int(under.sum()) == 28
    assert rows_force[under].sum() == pytest.approx(pads + weight, rel=1e-9)
    component = "coupled case: soil, interface and pad probes under the track"
    verification.record(
        component=component,
        reference="the interface rule k = p M A / h by hand (bearing area of the sleeper node)",
        quantity="soil − sleeper displacement against interface force / k",
        measured_error=verification.relative_error(
            result.probe("soil")[0] - result.probe("sleeper")[0], force / k_rule
        ),
        tolerance=1e-9,
    )
    verification.record(
        component=component,
        reference="the loaded sleeper as a free body: pad forces plus its weight",
        quantity="sum of the sleeper's interface forces",
        measured_error=verification.relative_error(rows_force[under].sum(), pads + weight),
        tolerance=1e-9,
    )
    assert result.probe("pad-left")[0] == pytest.approx(result.probe("pad-right")[0], rel=1e-9)
    assert result.probe("stress")[0] < 0  # compression in the ballast under the sleeper


QS_CASE = """
name = "qs-coupled"
[analysis]
type = "dynamic"
t_end = 2.0
dt = "auto"
gravity = true
[[materials]]
name = "ballast_d"
E = 130e6
nu = 0.2
rho = 1800
damping = { alpha = 20.0, beta = 0.0 }
[[materials]]
name = "subsoil_d"
E = 60e6
nu = 0.2
rho = 1600
damping = { alpha = 20.0, beta = 0.0 }
[rail]
count = 1
element_length = 0.3
[railpads]
k = 110e6
c = 30e3
[[segments]]
name = "ballasted"
x0 = 0.0
x1 = 9.6
type = "ballasted"
sleeper = { length = 2.6, element_length = 0.3 }
layers = [{ material = "ballast_d", thickness = 0.3 }, { material = "subsoil_d", thickness = 0.9 }]
[substructure]
width = 3.6
element_size = { near = 0.3, far = 0.6, grading = 1.3 }
boundaries = { sides = "roller", ends = "roller", bottom = "fixed" }
[vehicle]
preset = "OBW10"
speed = 1.0
x0 = 7.0                   # both axles (6.5 m apart) on the track from start to end
[[probes]]
name = "rail"
quantity = "rail.uz"
x = 3.0
[[probes]]
name = "itf"
quantity = "interface.force"
x = 3.0
"""


@pytest.mark.slow
def test_quasi_static_vehicle_on_the_substructure_equals_static_solutions(verification):
    """(a) OBW 10 (half vehicle, single rail) at 1 m/s over sleepers on a two-layer soil (the
    rear axle passes the probes): the rail displacement and the interface force under the
    rail follow the static coupled solutions with the static wheel loads at the same
    positions within 1 % (mass-proportional soil damping damps the start)."""
    from fetrack.model.vehicle import build_vehicle

    case = Case.from_toml_string(QS_CASE)
    result = simulate(build_model(case))
    assert result.status.value == "completed"
    vehicle, _ = build_vehicle(case)
    sample = np.arange(0, result.time.size, 1000)
    static_rail, static_force = [], []
    for i in sample:
        x = case.vehicle.x0 + case.vehicle.speed * result.time[i] - vehicle.wheel_offsets
        loads = [
            {"type": "point", "x": float(xj), "force": -float(q)}
            for xj, q in zip(x, vehicle.static_wheel_loads, strict=True)
            if 0 <= xj <= 9.6
        ]
        sc = Case.from_dict(
            {
                **case.to_dict(),
                "analysis": {"type": "static", "gravity": True},
                "vehicle": None,
                "loads": loads,
            }
        )
        r = simulate(build_model(sc))
        static_rail.append(r.probe("rail")[0])
        static_force.append(r.probe("itf")[0])
    rail, force = result.probe("rail")[sample], result.probe("itf")[sample]
    assert np.max(np.abs(rail - static_rail)) < 0.01 * np.max(np.abs(static_rail))
    assert np.max(np.abs(force - static_force)) < 0.01 * np.max(np.abs(static_force))
    component = "vehicle on the track on the 3D soil, quasi-static passage at 1 m/s"
    reference = "static coupled solutions with the static wheel loads at the same positions"
    verification.record(
        component=component,
        reference=reference,
        quantity="rail displacement history, error / its peak",
        measured_error=float(np.max(np.abs(rail - static_rail)) / np.max(np.abs(static_rail))),
        tolerance=0.01,
    )
    verification.record(
        component=component,
        reference=reference,
        quantity="interface force history under the rail, error / its peak",
        measured_error=float(np.max(np.abs(force - static_force)) / np.max(np.abs(static_force))),
        tolerance=0.01,
    )


def test_rest_start_on_the_substructure_is_refused_not_ignored():
    """``initial_state = "rest"`` is not built for the track–soil scheme: the run says so
    instead of starting from the static state it would otherwise solve silently."""
    dynamic = 'type = "dynamic"\nt_end = 0.001\ninitial_state = "rest"'
    text = CASE.replace('type = "static"', dynamic)
    model = build_model(Case.from_toml_string(text))
    with pytest.raises(NotImplementedError, match="initial_state = 'rest'"):
        simulate(model)
