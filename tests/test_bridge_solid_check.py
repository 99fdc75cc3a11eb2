"""The settled bridge, static, against a 3D model of the same bridge (seed 003 §2.2 (1), its ANSYS
cross-check): issue 14's verification of the beam stack by hexahedra.

The bridge is the seed's cross-check: four 32 m girders (32.6 m, 31.5 m between bearings) on
five rigid supports, the middle one (support 2) settled by 10 mm, the CRTS I track and the
values of ``examples/seed003_bridge.toml`` (one rail's share). The beam model is that example
through ``build_model`` and the static solve; the reference is
:func:`fetrack.analytical.solid_bridge.solve_solid_bridge`, a separately written 3D model:
girders as solid I-sections with the beam model's A and I, concrete base, CA mortar (the seed's
FEM values, E = 200 MPa, ν = 0.31, in an assumed 50 mm layer) and slabs as hexahedra, the rail
as Hermite beams on the pads, line bearings under the girders' bottom faces. The beam model
is given the mortar layer's stiffness per metre (constrained modulus × slab width / thickness).

Both are cambered so that the track is level under its weight on unsettled supports (the beam
model by its rule, the girder alone on its bearings; the 3D model by levelling the base in the
whole structure: its base acts compositely with the girder, which the girder-alone camber would
miss by 2.3 mm, docs/seed-003.md). Compared:

- the rail's vertical displacement at the seats, settled state (within 5 %, the issue's figure;
  measured 0.14 % of its 10.1 mm peak);
- the fastener forces due to the settlement (settled minus unsettled state, which removes the
  3D model's ±0.4 kN self-weight pattern at the slab ends) with the example's
  ``stack.element_length`` = 0.3125 m: 3 % of the peak (measured 1.1 %), and their tension and
  compression peaks each within 3 % (measured +0.8 % / +1.1 %). The seats 3.5–78 mm from a slab
  end or a bearing are nodes of the slab alone (fetrack.mesh.stack); before, they were moved
  onto the slab end or bearing and the peaks came out 14 % / 12 % high;
- the reactions: the 3D model's bearings and rail ends carry its weight counted by hand (to
  round-off), and each support's reaction in the two models.

The mesh check halves the 3D model's element length along x (docs/seed-003.md gives the
full refinement, every direction halved, which takes ~30 s and 2.4 GB).
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from fetrack.analytical.solid_bridge import (
    Camber,
    Solid,
    SolidBridge,
    SolidBridgeResult,
    SolidMesh,
    i_section,
    solve_solid_bridge,
)
from fetrack.case import Case
from fetrack.elements.dofs import Dof
from fetrack.materials import GRAVITY
from fetrack.model import build_model
from fetrack.run.static import solve_track_static

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples/seed003_bridge.toml"
SETTLEMENT = 0.010
GIRDERS, LENGTH, SPAN, GAP = 4, 32.6, 31.5, 0.1
MORTAR = Solid(young=2.0e8, poisson=0.31, density=0.0)  # Table 1 FEM; massless as in the beam
MORTAR_THICKNESS = 0.05  # assumed: CRTS I's designed CA mortar layer
SLAB_WIDTH = 1.2


def _mortar_per_metre() -> float:
    """The 3D mortar layer's vertical stiffness per metre of track (N/m²): a thin layer
    between stiff slabs, laterally constrained (constrained modulus × width / thickness)."""
    e, nu = MORTAR.young, MORTAR.poisson
    return e * (1 - nu) / ((1 + nu) * (1 - 2 * nu)) * SLAB_WIDTH / MORTAR_THICKNESS


def solid_bridge(settlement: float) -> SolidBridge:
    """The example's values (one rail's share), written out from the case file by hand."""
    concrete = 2500.0
    return SolidBridge(
        n_girders=GIRDERS,
        girder_length=LENGTH,
        bearing_span=SPAN,
        gap=GAP,
        girder_area=0.25 * 8.83,
        girder_inertia=0.25 * 10.0,
        girder_depth=3.05,  # the standard girder's depth (the example's I is for 3.05 m)
        girder=Solid(3.55e10, 0.2, concrete),
        base_width=1.44,
        base_thickness=0.25,
        base=Solid(3.0e10, 0.2, concrete),
        mortar_thickness=MORTAR_THICKNESS,
        mortar=MORTAR,
        slab_width=SLAB_WIDTH,
        slab_thickness=0.19,
        slab_length=4.962,
        slab_joint=0.07,
        slab=Solid(3.5e10, 0.2, concrete),
        contact=1.0e10,
        bearing=0.25 * 2 * 7.5e8,
        rail_bending=2.1059e11 * 3.1217e-5,
        rail_mass=60.64,
        seat_spacing=0.625,
        pad=6.0e7,
        settled_support=2,
        settlement=settlement,
        camber=Camber.IN_PLACE,
    )


@cache
def solid(settlement: float, dx: float = 0.625) -> SolidBridgeResult:
    return solve_solid_bridge(solid_bridge(settlement), SolidMesh(dx=dx))


@cache
def beam(settlement: float, element: float = 0.3125) -> dict[str, np.ndarray]:
    """The example on the seed's cross-check bridge: seats x, rail uz, pad forces
    (compression positive), bearing x and reactions (upward, N)."""
    case = Case.from_toml(EXAMPLE).with_values(
        {
            "segments[bridge].x1": GIRDERS * (LENGTH + GAP),
            "segments[bridge].bridge.girder.length": LENGTH,
            "segments[bridge].bridge.girder.span": SPAN,
            "segments[bridge].bridge.settlements[0].pier": 2,
            "segments[bridge].bridge.settlements[0].value": settlement,
            "segments[bridge].stack.layers[0].below.stiffness": _mortar_per_metre(),
            "segments[bridge].stack.element_length": element,
            "probes": [],
        }
    )
    model = build_model(case)
    assert model.operators is not None and model.mesh is not None
    u = solve_track_static(model, model.operators.gravity)
    pads = model.mesh.spring_group("railpads")
    rail = u[model.node_dof(pads.node_a, Dof.UZ)]
    support = u[model.node_dof(pads.node_b, Dof.UZ)]
    bearings = model.mesh.spring_group("bearings:bridge")
    z = u[model.node_dof(bearings.node_a, Dof.UZ)]
    supports = np.rint(bearings.x / (LENGTH + GAP)).astype(int)
    d = np.where(supports == 2, settlement, 0.0)
    return {
        "x": pads.x,
        "uz": rail,
        "force": pads.stiffness[:, pads.column(Dof.UZ)] * (support - rail),
        "reaction": np.bincount(
            supports, weights=-bearings.stiffness[:, 2] * (z + d), minlength=GIRDERS + 1
        ),
    }


def _hand_weight() -> float:
    """Rail, slabs, base and girders of the cross-check bridge (N), counted by hand: seven
    slabs per 32.6 m girder (six 70 mm joints)."""
    rail = 60.64 * GIRDERS * (LENGTH + GAP)
    slab = 2500.0 * SLAB_WIDTH * 0.19 * GIRDERS * (LENGTH - 6 * 0.07)
    base = 2500.0 * 1.44 * 0.25 * GIRDERS * LENGTH
    girder = 2500.0 * 0.25 * 8.83 * GIRDERS * LENGTH
    return GRAVITY * (rail + slab + base + girder)


def test_solid_model_reactions_sum_to_the_weight(verification):
    s = solid(SETTLEMENT)
    total = s.support_reaction.sum() + s.rail_end_reaction.sum()
    error = abs(total / _hand_weight() - 1)
    assert error < 1e-9
    verification.record(
        component="settled bridge against a 3D model (seed 003)",
        reference="weight of the 3D model counted by hand",
        quantity="its bearing and rail-end reactions / weight - 1",
        measured_error=error,
        tolerance=1e-9,
    )
    b = beam(SETTLEMENT)
    per_support = float(np.max(np.abs(b["reaction"] - s.support_reaction)) / _hand_weight())
    assert per_support < 1e-4
    verification.record(
        component="settled bridge against a 3D model (seed 003)",
        reference="3D model of hexahedra (girders, base, mortar, slabs), rail beams",
        quantity="each support's bearing reaction, difference / total weight",
        measured_error=per_support,
        tolerance=1e-4,
    )


def test_rail_profile_against_the_solid_model(verification):
    s, b = solid(SETTLEMENT), beam(SETTLEMENT)
    np.testing.assert_allclose(b["x"], s.seat_x, atol=1e-9)  # the same seats
    assert s.rail_uz.min() == pytest.approx(-SETTLEMENT, rel=0.05)  # over the settled support
    error = float(np.max(np.abs(b["uz"] - s.rail_uz)) / np.max(np.abs(s.rail_uz)))
    assert error < 0.05
    verification.record(
        component="settled bridge against a 3D model (seed 003)",
        reference="3D model of hexahedra (girders, base, mortar, slabs), rail beams",
        quantity="rail vertical displacement at every seat, 10 mm settlement, error / peak",
        measured_error=error,
        tolerance=0.05,
    )


def test_fastener_forces_against_the_solid_model(verification):
    """Settlement-induced fastener forces with the example's 0.3125 m stack elements, the
    seats near slab ends and bearings at their own positions."""
    f3 = solid(SETTLEMENT).pad_force - solid(0.0).pad_force
    fb = beam(SETTLEMENT)["force"] - beam(0.0)["force"]
    peak = float(np.max(np.abs(f3)))
    assert peak > 4e3  # kN-level tension and compression around the settled support
    error = float(np.max(np.abs(fb - f3)) / peak)
    assert error < 0.03
    verification.record(
        component="settled bridge against a 3D model (seed 003)",
        reference="3D model of hexahedra (girders, base, mortar, slabs), rail beams",
        quantity="fastener forces due to a 10 mm settlement at every seat, error / peak",
        measured_error=error,
        tolerance=0.03,
    )
    peaks = max(abs(fb.min() / f3.min() - 1), abs(fb.max() / f3.max() - 1))
    assert peaks < 0.03
    verification.record(
        component="settled bridge against a 3D model (seed 003)",
        reference="3D model of hexahedra (girders, base, mortar, slabs), rail beams",
        quantity="tension and compression peaks of those forces, relative error",
        measured_error=float(peaks),
        tolerance=0.03,
    )


def test_every_seat_bears_at_its_own_position():
    """The pads' lower nodes sit at their seats' x (the seats 3.5 mm to 78 mm from a slab end
    or bearing included), except seats in a slab joint or in the 0.1 m gap between girders,
    which bear on the nearest slab end (at most half the gap away)."""
    case = Case.from_toml(EXAMPLE).with_values({"probes": []})
    mesh = build_model(case).mesh
    assert mesh is not None
    pads = mesh.spring_group("railpads")
    moved = np.abs(mesh.nodes[pads.node_b, 0] - pads.x)
    assert np.count_nonzero(moved > 1e-9) == np.count_nonzero(moved > 1e-6)
    assert np.max(moved) <= 0.05 + 1e-9
    # the old rule moved the seats within 0.078 m of a bearing onto it: six on this bridge
    bearings = mesh.spring_group("bearings:bridge").x
    near = np.min(np.abs(pads.x[:, None] - bearings[None, :]), axis=1) < 0.078
    assert np.count_nonzero(near) == 6
    assert np.all(moved[near] < 1e-9)


@pytest.mark.slow
def test_solid_model_converged_along_x():
    """Half the element length along x changes the reference's rail displacement by < 0.1 %
    and its settlement-induced fastener forces by < 1 % of their peaks."""
    coarse = solid(SETTLEMENT).pad_force - solid(0.0).pad_force
    fine = solid(SETTLEMENT, 0.3125).pad_force - solid(0.0, 0.3125).pad_force
    du = np.max(np.abs(solid(SETTLEMENT, 0.3125).rail_uz - solid(SETTLEMENT).rail_uz))
    assert du / np.max(np.abs(solid(SETTLEMENT).rail_uz)) < 1e-3
    assert np.max(np.abs(fine - coarse)) / np.max(np.abs(fine)) < 0.01


def test_i_section_has_the_given_area_and_second_moment():
    """The girder's I-section against its own closed forms (A = 2 b t + w (h − 2 t),
    I = (b h³ − (b − w)(h − 2t)³) / 12, written here) and its bad inputs."""
    sec = i_section(2.2075, 2.5, 3.05, 1.44)
    h, b, t, w = sec.depth, sec.width, sec.flange, sec.web
    assert 2 * b * t + w * (h - 2 * t) == pytest.approx(2.2075, rel=1e-12)
    assert (b * h**3 - (b - w) * (h - 2 * t) ** 3) / 12 == pytest.approx(2.5, rel=1e-10)
    with pytest.raises(ValueError, match="no I-section"):
        i_section(2.2075, 50.0, 3.05, 1.44)  # deeper than 3.05 m can give
    with pytest.raises(ValueError, match="depth must be a positive"):
        i_section(2.2075, 2.5, 0.0, 1.44)
    with pytest.raises(ValueError, match="settled_support = 7"):
        solve_solid_bridge(replace(solid_bridge(0.0), settled_support=7))
