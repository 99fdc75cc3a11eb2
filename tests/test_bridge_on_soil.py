"""A bridge with a 3D-soil approach in one case (issue 14 item 2): the embankment on the
``[substructure]``, the abutment as the segment boundary, the girders on their bearings.

The example ``examples/seed003/bridge_on_embankment.toml``: seed 003's CRTS I slab track on a
12 m embankment of layered soil, over the abutment at x = 12 m onto two 12 m girders on rigid
supports. The substructure lies under the embankment only, its end face at the abutment fixed
(:func:`fetrack.model.track_on_soil.abutment_faces`). References, each a separate run that
shares no part of the combined case's assembly but the element code:

- the same track on the substructure alone (the embankment segment without the bridge; its
  end faces held as the combined case's are in a static solve): the rail deflection under a
  point load 8 m from the abutment;
- the bridge alone (no ``[substructure]``): the rail deflection under a point load on the
  second girder;
- equilibrium: under self-weight and a load either side of the abutment, the soil's base and
  face reactions plus the bearings' forces sum to the weight of rail, slabs, bases, girders and
  soil counted by hand from the case's values, and the loads;
- a load moving over the abutment at 10 m/s (bearings without their dashpots: the seed's
  7.5e7 N s/m bearing dashpots alone take 3.6 % off the quasi-static peak at that speed) gives
  under each probe either side of the abutment the static deflection of a point load there.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fetrack.case import Case
from fetrack.cli.commands import main
from fetrack.elements.dofs import Dof
from fetrack.errors import CaseError
from fetrack.materials import GRAVITY, MATERIALS
from fetrack.model import build_model
from fetrack.model.loads import LoadSet
from fetrack.run.analysis import simulate

EXAMPLE = Path(__file__).parents[1] / "examples" / "seed003" / "bridge_on_embankment.toml"
ABUTMENT = 12.0
SOIL_X = 4.0625  # a seat 8 m from the abutment
BRIDGE_X = 30.4375  # a seat near the middle of the second girder
FORCE = -1.0e5  # N


def _base() -> dict[str, Any]:
    with EXAMPLE.open("rb") as f:
        return tomllib.load(f)


def _variant(
    segments: tuple[str, ...],
    loads: list[dict[str, Any]],
    probes: list[tuple[str, float]],
    analysis: dict[str, Any] | None = None,
) -> Case:
    """The example with only ``segments`` (no ``[substructure]`` without the embankment)."""
    d = _base()
    d["analysis"] = analysis or {"type": "static", "gravity": False}
    d["segments"] = [s for s in d["segments"] if s["name"] in segments]
    if "embankment" not in segments:
        d.pop("substructure")
    d["loads"] = loads
    d["probes"] = [{"name": n, "quantity": "rail.uz", "x": x} for n, x in probes]
    return Case.from_dict(d)


def _static_uz(segments: tuple[str, ...], x: float) -> float:
    case = _variant(segments, [{"type": "point", "x": x, "force": FORCE}], [("u", x)])
    return float(simulate(build_model(case)).probe("u")[0])


def _side_error(x: float, alone: tuple[str, ...]) -> float:
    """``|u_combined / u_alone − 1|`` of the rail deflection under a point load at ``x``."""
    combined = _static_uz(("embankment", "bridge"), x)
    reference = _static_uz(alone, x)
    assert reference < -5e-4  # a real deflection (measured -1.38 mm soil, -0.91 mm bridge)
    return abs(combined / reference - 1)


def test_far_from_the_abutment_the_embankment_is_the_track_on_soil_alone(verification):
    error = _side_error(SOIL_X, ("embankment",))
    assert error < 5e-3
    verification.record(
        component="bridge with a 3D-soil approach, static (soil side)",
        reference="the same track on the substructure alone (a separate run without the bridge)",
        quantity="rail deflection under 100 kN, 7.9 m from the abutment",
        measured_error=error,
        tolerance=5e-3,
    )


def test_far_from_the_abutment_the_bridge_is_the_bridge_alone(verification):
    error = _side_error(BRIDGE_X, ("bridge",))
    assert error < 5e-3
    verification.record(
        component="bridge with a 3D-soil approach, static (bridge side)",
        reference="the bridge alone (a separate run without the substructure)",
        quantity="rail deflection under 100 kN, 18.4 m from the abutment",
        measured_error=error,
        tolerance=5e-3,
    )


def _hand_weight(d: dict[str, Any]) -> float:
    """The weight (N) of rail, slabs, bases, girders and soil from the case's values."""
    emb, bridge = d["segments"]
    sec = d["rail"]["section"]
    length = bridge["x1"] - emb["x0"]
    rail = sec["A"] * sec["rho"] * length
    slab, base = emb["stack"]["layers"]
    # three slabs with two joints on the embankment and on each girder
    girder = bridge["bridge"]["girder"]["length"]
    pieces = [emb["x1"] - emb["x0"], girder, girder]
    slabs = sum(p - 2 * slab["joint"] for p in pieces) * slab["width"] * slab["thickness"] * 2500.0
    bases = sum(pieces) * base["width"] * base["thickness"] * 2500.0
    g = bridge["bridge"]["girder"]
    girders = bridge["bridge"]["share"] * g["area"] * 2500.0 * 2 * g["length"]
    width = d["substructure"]["width"]
    soil = sum(
        MATERIALS[la["material"]].density * la["thickness"] * width * (emb["x1"] - emb["x0"])
        for la in emb["layers"]
    )
    return GRAVITY * (rail + slabs + bases + girders + soil)


def test_reactions_sum_to_the_weight_and_the_loads(verification):
    loads = [
        {"type": "point", "x": SOIL_X, "force": FORCE},
        {"type": "point", "x": BRIDGE_X, "force": 0.5 * FORCE},
    ]
    case = _variant(("embankment", "bridge"), loads, [("u", SOIL_X)])
    model = build_model(case)
    cm = model.coupled
    assert cm is not None
    f_t = LoadSet(model).static_vector() + cm.track.gravity
    ut, us, _ = cm.static_solution(f_t, cm.soil_gravity)
    itf = cm.interface
    f_int = np.zeros(cm.n_soil)
    np.add.at(f_int, itf.soil_dofs, itf.stiffness * (ut[itf.track_dofs] - us[itf.soil_dofs]))
    held = np.asarray(cm.fixed_static)
    residual = cm.soil_stiffness @ us - cm.soil_gravity - f_int
    soil_up = float(np.sum(residual[held[held % 3 == 2]]))
    bearings = model.mesh.spring_group("bearings:bridge")
    assert np.all(bearings.node_b == -1)  # rigid supports: the bearings stand on the ground
    bearing_up = -float(
        np.sum(bearings.stiffness[:, 2] * ut[model.node_dof(bearings.node_a, Dof.UZ)])
    )
    expected = _hand_weight(_base()) - 1.5 * FORCE
    error = abs((soil_up + bearing_up) / expected - 1)
    assert bearing_up > 0.3 * expected  # both paths carry a real share
    assert error < 1e-8
    verification.record(
        component="bridge with a 3D-soil approach, static",
        reference="weight of rail, slabs, bases, girders and soil by hand, plus the loads",
        quantity="(soil base and face reactions + bearing forces) / (weight + loads) - 1",
        measured_error=error,
        tolerance=1e-8,
    )


def test_a_load_crossing_the_abutment_follows_the_static_deflection(verification):
    """10 m/s from 3 m before the abutment to 2 m past it (the soil's shear wave: 125 m/s, so
    the quasi-static response within (v/c_s)² ≈ 0.6 %); probes 1.7 m either side."""
    x0, speed = ABUTMENT - 2.9375, 10.0
    probes = [("soil", ABUTMENT - 1.6875), ("bridge", ABUTMENT + 1.6875)]
    d = _variant(
        ("embankment", "bridge"),
        [{"type": "moving", "x0": x0, "speed": speed, "force": FORCE}],
        probes,
        {"type": "dynamic", "t_end": 0.5, "gravity": False},
    ).to_dict()
    d["segments"][1]["bridge"]["bearings"]["damping"] = 0.0
    result = simulate(build_model(Case.from_dict(d)))
    worst = 0.0
    for name, x in probes:
        history = result.probe(name)
        k = int(np.argmin(history))
        # the peak when the load is over the probe (a step of 0.17 ms: 1.7 mm of travel)
        assert result.time[k] == pytest.approx((x - x0) / speed, abs=0.01)
        static = _static_uz(("embankment", "bridge"), x)
        worst = max(worst, abs(history[k] / static - 1))
    assert worst < 1e-2
    verification.record(
        component="bridge with a 3D-soil approach, moving load over the abutment",
        reference="the static deflection of a point load at the probe (quasi-static limit)",
        quantity="peak rail deflection at 10 m/s / static - 1, 1.7 m either side",
        measured_error=worst,
        tolerance=1e-2,
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda d: d["segments"][1].__setitem__("layers", d["segments"][0]["layers"]),
            r"segments\[1\]\.layers: segment 'bridge' is a bridge",
        ),
        (lambda d: d["segments"][0].pop("layers"), r"segments\[0\]\.layers is required"),
        (lambda d: d["segments"].pop(0), r"substructure: every segment is a bridge"),
    ],
)
def test_soil_extent_errors_name_the_field(change, message: str, tmp_path: Path):
    d = _base()
    change(d)
    if len(d["segments"]) == 1:  # the bridge alone: its seats start at x0
        d["loads"], d["probes"] = [], [{"name": "u", "quantity": "rail.uz", "x": 20.0}]
    with pytest.raises(CaseError, match=message):
        Case.from_dict(d)


def test_bad_soil_extent_exits_2(tmp_path: Path, capsys):
    text = EXAMPLE.read_text().replace(
        'name = "bridge"\ntype = "layered"',
        'name = "bridge"\ntype = "layered"\nlayers = [{ material = "fpl", thickness = 1.2 }]',
    )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert "segments[1].layers" in capsys.readouterr().err


def test_a_bridge_between_two_embankments(verification):
    """Embankment, three girders, embankment: the soil is one mesh with a void under the
    bridge, its faces at both abutments fixed. Far (8 m and 18 m) from the abutments each
    part is its own track alone."""
    d = _base()
    d["analysis"]["gravity"] = False
    emb, bridge = d["segments"]
    bridge["x1"] = 12.0 + 3 * 12.1
    far = copy.deepcopy(emb)
    far.update(name="far", x0=bridge["x1"], x1=bridge["x1"] + 12.0, first_seat=0.3125)
    parts = {"embankment": emb, "bridge": bridge, "far": far}
    far_x = far["x0"] + 7.8125  # a seat 7.8 m past the second abutment

    def uz(names: tuple[str, ...], x: float) -> float:
        case = copy.deepcopy(d)
        case["segments"] = [parts[n] for n in names]
        if names == ("bridge",):
            case.pop("substructure")
        case["loads"] = [{"type": "point", "x": x, "force": FORCE}]
        case["probes"] = [{"name": "u", "quantity": "rail.uz", "x": x}]
        return float(simulate(build_model(Case.from_dict(case))).probe("u")[0])

    worst = 0.0
    for x, alone in ((SOIL_X, "embankment"), (BRIDGE_X, "bridge"), (far_x, "far")):
        reference = uz((alone,), x)
        assert reference < -5e-4
        worst = max(worst, abs(uz(("embankment", "bridge", "far"), x) / reference - 1))
    assert worst < 5e-3
    verification.record(
        component="bridge between two 3D-soil approaches, static",
        reference="each embankment on the substructure alone and the bridge alone (separate runs)",
        quantity="largest rail deflection error under 100 kN, 7.8 m to 18 m from an abutment",
        measured_error=worst,
        tolerance=5e-3,
    )


def test_the_bridge_may_come_first():
    """The mirror: bridge, then the embankment; the abutment is the soil's x_min face."""
    d = _base()
    emb, bridge = d["segments"]
    length = bridge["x1"] - bridge["x0"]
    bridge.update(x0=0.0, x1=length)
    emb.update(x0=length, x1=length + 12.0, first_seat=0.3125)
    d["segments"] = [bridge, emb]
    x = length + 12.0 - SOIL_X
    d["loads"] = [{"type": "point", "x": x, "force": FORCE}]
    d["probes"] = [{"name": "u", "quantity": "rail.uz", "x": x}]
    d["analysis"]["gravity"] = False
    combined = float(simulate(build_model(Case.from_dict(d))).probe("u")[0])
    d["segments"] = [emb]  # the embankment alone where it lies in the mirror
    alone = float(simulate(build_model(Case.from_dict(d))).probe("u")[0])
    assert alone < -5e-4
    assert combined == pytest.approx(alone, rel=5e-3)


def test_the_mesh_has_no_cells_under_a_bridge_and_fixed_faces_at_its_abutments():
    from fetrack.mesh.soil import Layer, MeshSizing, SoilSegment, layered_mesh

    soil = (Layer("fpl", 0.3), Layer("subsoil", 0.9))
    segments = [
        SoilSegment("a", 0.0, 3.0, soil),
        SoilSegment("bridge", 3.0, 7.0, ()),
        SoilSegment("b", 7.0, 9.0, soil),
    ]
    mesh = layered_mesh(segments, 2.0, MeshSizing(along=0.5, near=0.5, far=0.5)).mesh
    centre_x = mesh.nodes[mesh.cells, 0].mean(axis=1)
    assert not np.any((centre_x > 3.0) & (centre_x < 7.0))
    faces = mesh.face_sets["abutments"]
    np.testing.assert_array_equal(np.unique(mesh.nodes[faces, 0]), [3.0, 7.0])
    # both faces whole: 4 cells across the 2 m width, 3 over the depth (0.3 m; 0.9 m as two)
    assert faces.shape[0] == 2 * 4 * 3
    with pytest.raises(CaseError, match=r"segments\[0\] \('bridge'\)\.layers"):
        layered_mesh(segments[1:], 2.0, MeshSizing(along=0.5, near=0.5, far=0.5))
