"""Mohr–Coulomb layers under a track: the initial stress of the substructure and its operator.

The track-on-soil run (:mod:`fetrack.run.track_soil`) stages gravity (:mod:`fetrack.run.coupled`):
the substructure carries its own weight before the track is laid, and displacements are
measured from that as-built state. With Mohr–Coulomb cells the as-built state is a stress
field ``σ0`` at ``u = 0`` (:func:`track_geostatic_stress`):

1. a K0 estimate per Gauss point from the overburden of the cell column above it
   (:func:`column_k0_stress`: ``σzz = −(q_top + γ (z_top − z))``, ``σxx = σyy = K0 σzz``,
   no shear; ``q_top`` summed cell by cell up the column of cells sharing their horizontal
   faces, so a layered block of any segment stacks, and a user mesh built in columns, gets the
   closed-form layered field);
2. an equilibrium correction: ``σ0 = σ_K0 + D B δu`` with ``K δu = f_g − f_int(σ_K0)`` solved
   once with the static supports (the absorbing faces held). ``f_int(σ0)`` then equals the
   lumped self-weight ``f_g`` at every free DOF to the solver's round-off, whatever the
   geometry (inclined wedge faces, segment steps), and the correction is zero where the K0
   field already balances the weight (a horizontally layered block: 2×2×2 Gauss points
   integrate its piecewise linear stress exactly).

The track's static weight (and the vehicle at its start) then acts on the linear coupled
system; the Mohr–Coulomb cells start from ``σ0 + D B u_s`` of that static solution, return-
mapped where it exceeds the strength (:func:`build_track_plastic_soil`; the count of such Gauss
points is reported: they start out of equilibrium by the stress the return removed, which the
dynamic run redistributes). With ``c → ∞`` every step equals the linear run's.

Not yet (``NotImplementedError``): Mohr–Coulomb cells together with ``implicit`` layers (the
implicit system's coupling blocks are linear) and with approach slabs embedded in the solid
(their geostatic stage loads the solid through the slab's own interface).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from fetrack.case import Material
from fetrack.elements.mohr_coulomb import MohrCoulomb, gauss_point_coordinates
from fetrack.kernels.mohr_coulomb import PlasticHexForces
from fetrack.materials import GRAVITY
from fetrack.mesh.solid import SolidMesh
from fetrack.model.coupled import CoupledModel
from fetrack.model.plasticity import PlasticSoil, at_rest, build_plastic_soil
from fetrack.model.substructure import cell_constants, solve_static

FloatArray = NDArray[np.float64]

#: The six faces of a VTK hexahedron (node positions).
_FACES = np.array(
    [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
)


def _column_above(mesh: SolidMesh) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
    """``(m,)`` the cell whose lowest face is each cell's highest face (``-1``: none), and the
    mean elevation of each cell's highest and lowest face, m."""
    faces = mesh.cells[:, _FACES]  # (m, 6, 4)
    fz = mesh.nodes[faces][..., 2].mean(axis=2)  # (m, 6)
    m = mesh.n_cells
    rows = np.arange(m)
    top, bottom = np.argmax(fz, axis=1), np.argmin(fz, axis=1)
    top_key = np.sort(faces[rows, top], axis=1)
    bottom_key = np.sort(faces[rows, bottom], axis=1)
    keys, inverse = np.unique(np.vstack([top_key, bottom_key]), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    owner = np.full(keys.shape[0], -1, dtype=np.int64)
    owner[inverse[m:]] = rows  # the cell below each face id (a lowest face has one owner)
    above = owner[inverse[:m]]
    return above, fz[rows, top], fz[rows, bottom]


def column_k0_stress(mesh: SolidMesh, materials: Mapping[str, Material]) -> FloatArray:
    """``(m, 8, 6)`` K0 estimate of the geostatic Gauss-point stresses, Pa (module docstring).

    ``K0`` of a cell: the material's ``k0``, else Jaky's ``1 − sin φ`` (Mohr–Coulomb data),
    else the laterally confined elastic ``ν/(1 − ν)``; tension positive, Voigt order
    ``xx, yy, zz, yz, xz, xy``.
    """
    const = cell_constants(mesh, materials)
    gamma = GRAVITY * const.density
    k0_table = np.array(
        [
            at_rest(materials[name], float(const.poisson[np.argmax(mesh.cell_material == t)]))
            if np.any(mesh.cell_material == t)
            else 0.0
            for t, name in enumerate(mesh.materials)
        ]
    )
    k0 = k0_table[mesh.cell_material]
    above, z_top, z_bottom = _column_above(mesh)
    q_top = np.zeros(mesh.n_cells)
    # top-down: a cell's overburden is the one above it plus that cell's weight per area
    for c in np.argsort(-(z_top + z_bottom)):
        a = above[c]
        if a >= 0:
            q_top[c] = q_top[a] + gamma[a] * (z_top[a] - z_bottom[a])
    z = gauss_point_coordinates(mesh.nodes[mesh.cells])[..., 2]  # (m, 8)
    szz = -(q_top[:, None] + gamma[:, None] * np.maximum(z_top[:, None] - z, 0.0))
    s = np.zeros((mesh.n_cells, 8, 6))
    s[..., 2] = szz
    s[..., 0] = s[..., 1] = k0[:, None] * szz
    return s


def _elastic_forces(
    mesh: SolidMesh, materials: Mapping[str, Material], stress: FloatArray
) -> PlasticHexForces:
    """Internal forces of ``stress`` at ``u = 0`` with infinite strength (an elastic tool)."""
    const = cell_constants(mesh, materials)
    consts = np.array(
        [
            MohrCoulomb(float(E), float(nu), np.inf, 0.0).constants()
            for E, nu in zip(const.young, const.poisson, strict=True)
        ]
    )
    return PlasticHexForces(mesh.cells, mesh.n_nodes, mesh.nodes[mesh.cells], consts, stress)


def track_geostatic_stress(
    cm: CoupledModel, materials: Mapping[str, Material]
) -> tuple[FloatArray, float]:
    """``σ0`` ``(m, 8, 6)`` Pa of the substructure under a track (module docstring), and the
    relative size of the equilibrium correction ``max |K δu| / max |f_g|`` (0 for a K0 field
    already in equilibrium)."""
    mesh = cm.soil_mesh.mesh
    s_k0 = column_k0_stress(mesh, materials)
    tool = _elastic_forces(mesh, materials, s_k0)
    residual = cm.soil_gravity - tool.forces(np.zeros(3 * mesh.n_nodes))
    residual[cm.fixed_static] = 0.0
    scale = float(np.max(np.abs(cm.soil_gravity))) or 1.0
    correction = float(np.max(np.abs(residual))) / scale
    du = solve_static(cm.soil_stiffness, residual, cm.fixed_static)
    tool.apply(du)  # infinite strength: σ_K0 + D B δu at every Gauss point
    return tool.stress, correction


def refuse_unsupported(cm: CoupledModel, materials: Mapping[str, Material]) -> None:
    """``NotImplementedError`` for what Mohr–Coulomb cells under a track do not support yet."""
    plastic = sorted(n for n in cm.soil_mesh.mesh.materials if materials[n].plastic)
    if cm.soil_mesh.implicit_cells().any():
        raise NotImplementedError(
            f"Mohr–Coulomb layers {plastic} with layers marked integration = 'implicit': "
            "not implemented (the implicit system couples the solid linearly); integrate "
            "every layer explicitly"
        )
    if cm.embedded_dofs.size:
        raise NotImplementedError(
            f"Mohr–Coulomb layers {plastic} with approach slabs embedded in the solid: "
            "not implemented (their geostatic stage)"
        )
    if cm.soil_elements is None:
        raise NotImplementedError("Mohr–Coulomb layers need the solid's element matrices")


def build_track_plastic_soil(
    cm: CoupledModel,
    materials: Mapping[str, Material],
    gravity: bool,
    u_static: FloatArray,
) -> tuple[PlasticSoil, dict[str, float | int]]:
    """The nonlinear operator of the substructure under a track, committed at ``u_static``.

    Parameters
    ----------
    cm
        The coupled model.
    materials
        The materials of the solid mesh, by name.
    gravity
        Start from the geostatic stress (:func:`track_geostatic_stress`); else from zero.
    u_static
        ``(n_s,)`` the solid's displacement in the static start (the track's weight on the
        linear system), m.

    Returns
    -------
    plastic, start
        The operator's bookkeeping and what the start reports: the relative equilibrium
        correction and the Gauss points return-mapped at the static start.
    """
    refuse_unsupported(cm, materials)
    mesh = cm.soil_mesh.mesh
    assert cm.soil_elements is not None
    stress, correction = track_geostatic_stress(cm, materials) if gravity else (None, 0.0)
    plastic = build_plastic_soil(mesh, materials, cm.soil_elements, stress)
    forces = plastic.operator.plastic
    forces.apply(np.asarray(u_static, dtype=np.float64))
    start: dict[str, float | int] = {
        "geostatic_correction": correction,
        "static_start_yielded_points": int(np.count_nonzero(forces.equivalent_plastic_strain)),
        "static_start_plastic_work_J": float(forces.plastic_work.sum()),
    }
    return plastic, start
