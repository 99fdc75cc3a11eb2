"""Layer stresses (``[[stress_lines]]``) against Burmister's two-layer solution.

Verification ladder, step 2 (docs/design.md §5): a uniform circular load (a = 1 m,
q = 100 kPa) on a stiff layer (E₁ = 600 MPa, ν₁ = 0.25, h₁ = 1 m) bonded to a softer deep layer
(E₂ = 60 MPa, ν₂ = 0.35, to a fixed base at 8 m), the hex8 soil of fetrack (quarter block
8 m × 8 m, symmetry rollers, rollers on the far sides, cells of a/8 graded by 1.3 beyond
1.5 a) read by the stress-line operator (:mod:`fetrack.model.stress_lines`) at the interface:
at depth 1 m in the stiff layer and at depth 0 in the soft one, along the line y = 0. The
reference is the separately written Hankel-transform solution of
:mod:`fetrack.analytical.layered_elastic` (bonded layers on a rigid base; it reduces to Love's
closed form for one material, checked here to 1e-6).

Measured: σ_zz at the interface on the axis 0.3164 q (reference), 0.3179 q read in the stiff
layer (+0.47 %), 0.3148 q in the soft one (−0.53 %); along the line to r = 1.5 a within
−1.9 % … +0.5 % (stiff side) and −1.3 % … −0.5 % (soft side). Read at the stiff cell's face
instead (``ζ = −1``, no interpolation) the axis value is −24 %: the first-order error of a
trilinear element in bending, which the quadratic interpolation through the mid-heights
removes.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_boussinesq_circle import circle_load
from verification_report import VerificationRecorder

from fetrack.analytical.layered_elastic import ElasticLayer, layered_stress_zz_under_circle
from fetrack.analytical.soils import boussinesq_stress_zz_under_circle
from fetrack.errors import CaseError
from fetrack.mesh.soil import graded_lines
from fetrack.mesh.solid import SolidMesh, box_mesh
from fetrack.model.stress_lines import build_stress_line, principal_stresses
from fetrack.model.substructure import (
    boundary_dofs,
    cell_stress,
    solid_stiffness_matrix,
    solve_static,
)

A, Q = 1.0, 100e3
H1, DEPTH, WIDTH = 1.0, 8.0, 8.0
E1, NU1, E2, NU2 = 600e6, 0.25, 60e6, 0.35
MATS = {
    "stiff": {"young": E1, "poisson": NU1, "density": 2000.0},
    "soft": {"young": E2, "poisson": NU2, "density": 1800.0},
}


def two_layer_mesh(h: float = A / 8, growth: float = 1.3) -> SolidMesh:
    """The quarter block: cells of ``h`` to 1.5 a in plan and 1 m below the interface."""

    def size(zone: float):  # type: ignore[no-untyped-def]
        return lambda s: h + (growth - 1.0) * np.maximum(s - zone, 0.0)

    xy = graded_lines(np.array([0.0, A, 1.5 * A, WIDTH]), size(1.5 * A))
    dz = graded_lines(np.array([0.0, H1, H1 + 1.0, DEPTH]), size(H1 + 1.0))
    mesh = box_mesh(xy, xy, -dz[::-1])
    zc = mesh.nodes[mesh.cells].mean(axis=1)[:, 2]
    return dataclasses.replace(
        mesh, cell_material=(zc > -H1).astype(np.int64), materials=("soft", "stiff")
    )


@pytest.fixture(scope="module")
def solved() -> tuple[SolidMesh, np.ndarray]:
    mesh = two_layer_mesh()
    K = solid_stiffness_matrix(mesh, MATS)
    fixed = boundary_dofs(
        mesh,
        {s: "roller" for s in ("x_min", "y_min", "x_max", "y_max")} | {"bottom": "fixed"},
    )
    return mesh, solve_static(K, circle_load(mesh, A, Q), fixed)


def test_reference_reduces_to_love() -> None:
    r = np.array([0.0])
    for z in (0.3, 1.0, 2.5):
        one = [ElasticLayer(0.7, 50e6, 0.3), ElasticLayer(np.inf, 50e6, 0.3)]
        got = layered_stress_zz_under_circle(r, z, one, Q, A)
        assert got[0] == pytest.approx(boussinesq_stress_zz_under_circle(z, Q, A), rel=1e-6)
    # a deep rigid base is the half-space (Burmister's chart value for E1/E2 = 10, h = a,
    # ν = 0.5 is about 0.3 q: Huang 2004, Fig. 2.15)
    deep = [ElasticLayer(1.0, 1e8, 0.3), ElasticLayer(30.0, 1e7, 0.4)]
    half = [ElasticLayer(1.0, 1e8, 0.3), ElasticLayer(np.inf, 1e7, 0.4)]
    a = layered_stress_zz_under_circle(r, 1.0, deep, 1.0, 1.0, rigid_base=True)
    b = layered_stress_zz_under_circle(r, 1.0, half, 1.0, 1.0)
    assert a[0] == pytest.approx(b[0], rel=1e-3)
    assert 0.28 < b[0] < 0.34


def test_operator_matches_cell_stress(solved: tuple[SolidMesh, np.ndarray]) -> None:
    """At a cell's mid-height in its interior the line reads that cell's stress."""
    mesh, u = solved
    xs = np.array([0.0625, 0.3125])
    line = build_stress_line(mesh, MATS, layer="stiff", depth=0.0625, y=0.0625, x=xs)
    centre = mesh.nodes[mesh.cells].mean(axis=1)
    cells = [int(np.argmin(np.linalg.norm(centre - [x, 0.0625, -0.0625], axis=1))) for x in xs]
    np.testing.assert_allclose(
        line.stress(u), cell_stress(mesh, MATS, u, cells), rtol=1e-9, atol=1e-9 * Q
    )
    p = principal_stresses(line.stress(u))
    assert np.all(np.diff(p, axis=1) >= 0)
    np.testing.assert_allclose(p.sum(axis=1), line.stress(u)[:, :3].sum(axis=1), rtol=1e-12)


def test_interface_stress_against_burmister(
    solved: tuple[SolidMesh, np.ndarray], verification: VerificationRecorder
) -> None:
    mesh, u = solved
    xs = np.array([0.0, 0.0625, 0.5625, 1.0, 1.0625, 1.5])
    layers = [ElasticLayer(H1, E1, NU1), ElasticLayer(DEPTH - H1, E2, NU2)]
    exact = layered_stress_zz_under_circle(xs, H1, layers, Q, A, rigid_base=True)
    stiff = build_stress_line(mesh, MATS, layer="stiff", depth=H1, y=0.0, x=xs)
    soft = build_stress_line(mesh, MATS, layer="soft", depth=0.0, y=0.0, x=xs)
    np.testing.assert_allclose(stiff.z, -H1, atol=1e-12)
    err_stiff = -stiff.stress(u)[:, 2] / exact - 1.0
    err_soft = -soft.stress(u)[:, 2] / exact - 1.0
    print("\nσ_zz at the interface / q:", np.round(exact / Q, 4))
    print("  stiff side error %:", np.round(100 * err_stiff, 2))
    print("  soft side error %:", np.round(100 * err_soft, 2))
    assert abs(err_stiff[0]) < 0.03 and abs(err_soft[0]) < 0.03  # the issue's tolerance
    assert np.all(np.abs(err_stiff) < 0.03) and np.all(np.abs(err_soft) < 0.03)
    # measured +0.47 % / −0.53 % on the axis: guard against regressions
    assert abs(err_stiff[0]) < 0.01 and abs(err_soft[0]) < 0.01
    verification.record(
        component="stress lines in a named layer (hex8 soil, static)",
        reference="Burmister two-layer solution (Hankel transform, bonded, rigid base)",
        quantity="σ_zz at the interface, r = 0–1.5 a, read in the stiff layer at depth 1 m",
        measured_error=float(np.max(np.abs(err_stiff))),
        tolerance=0.03,
    )
    verification.record(
        component="stress lines in a named layer (hex8 soil, static)",
        reference="Burmister two-layer solution (Hankel transform, bonded, rigid base)",
        quantity="σ_zz at the interface, r = 0–1.5 a, read in the soft layer at depth 0",
        measured_error=float(np.max(np.abs(err_soft))),
        tolerance=0.03,
    )
    # without the interpolation the stiff cell's face value is far off (first-order error)
    col = np.flatnonzero(
        (np.abs(mesh.nodes[mesh.cells[:, 0], 0]) < 1e-12)
        & (np.abs(mesh.nodes[mesh.cells[:, 0], 1]) < 1e-12)
        & (mesh.cell_material == 1)
    )
    lowest = col[np.argmin(mesh.nodes[mesh.cells[col, 0], 2])]
    face = -cell_stress(mesh, MATS, u, [lowest], point=(-1.0, -1.0, -1.0))[0, 2]
    assert face / exact[0] - 1.0 < -0.1


def test_bad_layer_and_depth(solved: tuple[SolidMesh, np.ndarray]) -> None:
    mesh, _ = solved
    with pytest.raises(CaseError, match=r"stress_lines\[0\]\.layer = 'TCL'.*materials"):
        build_stress_line(
            mesh, MATS, layer="TCL", depth=0.1, y=0.0, x=[0.0], field="stress_lines[0]"
        )
    with pytest.raises(CaseError, match=r"depth = 1.5 m is outside the layer 'stiff'.*0 to 1 m"):
        build_stress_line(mesh, MATS, layer="stiff", depth=1.5, y=0.0, x=[0.5])
    with pytest.raises(CaseError, match=r"not under \(x, y\) = \(9, 0\)"):
        build_stress_line(mesh, MATS, layer="stiff", depth=0.5, y=0.0, x=[9.0])
