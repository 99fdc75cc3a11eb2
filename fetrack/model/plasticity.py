"""Mohr–Coulomb layers in a run: the soil's nonlinear explicit operator and its initial state.

What runs (docs/case-format.md, *Mohr–Coulomb soils*): the **dynamic run of a soil-only case**.
Its explicit operator is a :class:`fetrack.kernels.mohr_coulomb.NonlinearSoilOperator` (the
linear matrix-free kernel over the elastic cells, the Gauss-point stress update and internal
forces over the Mohr–Coulomb cells; committed once per step). With ``analysis.gravity`` every
cell starts from the geostatic stress of the layered block, ``σzz = −∫γ dz`` and
``σxx = σyy = K0 σzz`` (``K0`` of the material, else Jaky's ``1 − sin φ``, else the laterally
confined elastic ``ν/(1 − ν)``), at ``u = 0``: on the generated block's box cells the internal
forces of that field equal the lumped self-weight at the free nodes (2×2×2 Gauss points
integrate the linear stress exactly), so the block is in equilibrium without a static solve.
The elastic cells carry their geostatic stress as a constant internal force.

Under a track the same operator is the explicit soil of the mixed scheme, its initial state
that of :mod:`fetrack.model.plastic_track`. Not yet: the static and modal analyses, a static
initial state under loads at t = 0 of a soil-only case, and the geostatic state of a soil-only
mesh read from a file (:func:`refuse_mohr_coulomb`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fetrack.case import Material
from fetrack.case.parts import Layer
from fetrack.elements.hex8 import UniqueElements
from fetrack.elements.mohr_coulomb import (
    MohrCoulomb,
    gauss_point_coordinates,
    geostatic_stress,
)
from fetrack.kernels import make_stiffness_operator
from fetrack.kernels.mohr_coulomb import NonlinearSoilOperator, PlasticHexForces
from fetrack.materials import GRAVITY
from fetrack.mesh.solid import SolidMesh
from fetrack.model.substructure import cell_constants


def refuse_mohr_coulomb(materials: Mapping[str, Material], where: str) -> None:
    """Raise :class:`NotImplementedError` when a solid of a run not yet wired to Mohr–Coulomb
    layers (a static or modal analysis) is a Mohr–Coulomb material."""
    plastic = sorted(name for name, mat in materials.items() if mat.plastic)
    if plastic:
        raise NotImplementedError(
            f"{where}: material(s) {plastic} have model = 'mohr_coulomb'; Mohr–Coulomb layers "
            "run in dynamic analyses only so far (of a soil-only case or under a track; not "
            "in a static or modal analysis); use model = 'elastic' here (cohesion and "
            "friction_angle may stay: the run then reports the Mohr–Coulomb utilisation)"
        )


def has_plastic(materials: Mapping[str, Material]) -> bool:
    """Whether any material is ``mohr_coulomb``."""
    return any(mat.plastic for mat in materials.values())


def _mohr_coulomb(mat: Material, young: float, poisson: float) -> MohrCoulomb:
    assert mat.cohesion is not None and mat.friction_angle is not None
    return MohrCoulomb(
        young=young,
        poisson=poisson,
        cohesion=mat.cohesion,
        friction_angle=mat.friction_angle,
        dilatancy_angle=mat.dilatancy_angle or 0.0,
        tension_cutoff=mat.tension_cutoff,
    )


def at_rest(mat: Material, poisson: float) -> float:
    """``K0`` of a layer: the material's, Jaky's ``1 − sin φ``, else ``ν/(1 − ν)``."""
    k0 = mat.at_rest_coefficient
    return float(k0) if k0 is not None else poisson / (1.0 - poisson)


def layered_geostatic_stress(
    mesh: SolidMesh, materials: Mapping[str, Material], layers: Sequence[Layer]
) -> NDArray[np.float64]:
    """``(m, 8, 6)`` geostatic Gauss-point stresses of the generated layered block, Pa.

    The block's top is z = 0 and its layers are ``layers`` from the top down.
    """
    const = cell_constants(mesh, materials)
    bottoms = -np.cumsum([la.thickness for la in layers])
    gamma, k0 = [], []
    for la in layers:
        mat = materials[la.material]
        tag = mesh.materials.index(la.material)
        cell = int(np.argmax(mesh.cell_material == tag))
        nu = float(const.poisson[cell])
        gamma.append(GRAVITY * float(const.density[cell]))
        k0.append(at_rest(mat, nu))
    z = gauss_point_coordinates(mesh.nodes[mesh.cells])[..., 2].reshape(-1)
    z = np.clip(z, bottoms[-1], 0.0)
    s = geostatic_stress(z, 0.0, bottoms, gamma, k0)
    return s.reshape(mesh.n_cells, 8, 6)


@dataclass(frozen=True)
class PlasticSoil:
    """The nonlinear explicit operator of a soil mesh and what its run reports.

    ``operator`` replaces ``K`` in Zhai's step (its ``apply`` commits, once per step);
    ``initial_force`` ``(3n,)`` N is the internal force at ``u = 0`` of the initial stresses of
    all cells (zero without them), the constant part of the elastic cells' being
    ``elastic_force``; ``plastic_cells`` ``(p,)`` the Mohr–Coulomb cells (mesh order).
    """

    operator: NonlinearSoilOperator
    plastic_cells: NDArray[np.int64]
    elastic_force: NDArray[np.float64]
    initial_force: NDArray[np.float64]
    n_cells: int
    initial_stress: NDArray[np.float64] | None = None

    def point_stress(self, cell: int, natural: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(6,)`` stress at natural coordinates ``natural`` ``(3,)`` of cell ``cell``, Pa:
        the stored Gauss-point stresses of a Mohr–Coulomb cell, the initial stress of an
        elastic one (its ``D B u`` part is the caller's), both interpolated trilinearly
        through the 2×2×2 Gauss points (exact for a stress linear in each coordinate)."""
        from fetrack.elements.hex8 import NODE_SIGNS

        w = np.prod(1.0 + math.sqrt(3.0) * NODE_SIGNS * np.asarray(natural)[None, :], axis=1) / 8
        where = np.flatnonzero(self.plastic_cells == cell)
        if where.size:
            return np.asarray(w @ self.operator.plastic.cell_stress(int(where[0])))
        if self.initial_stress is None:
            return np.zeros(6)
        return np.asarray(w @ self.initial_stress[cell])

    def cell_equivalent_plastic_strain(self) -> NDArray[np.float64]:
        """``(m,)`` largest accumulated equivalent plastic strain of each cell's Gauss points."""
        out = np.zeros(self.n_cells)
        out[self.plastic_cells] = self.operator.plastic.equivalent_plastic_strain.max(axis=1)
        return out

    def summary(self) -> dict[str, float | int]:
        """The run's plastic work (J, ``≥ 0``), largest ``ε̄p`` and number of yielded cells."""
        eq = self.operator.plastic.equivalent_plastic_strain
        return {
            "plastic_work_J": float(self.operator.plastic.plastic_work.sum()),
            "max_equivalent_plastic_strain": float(eq.max()) if eq.size else 0.0,
            "yielded_cells": int(np.sum(eq.max(axis=1) > 0.0)) if eq.size else 0,
        }


def build_plastic_soil(
    mesh: SolidMesh,
    materials: Mapping[str, Material],
    unique: UniqueElements,
    initial_stress: NDArray[np.float64] | None,
) -> PlasticSoil:
    """The :class:`PlasticSoil` of a mesh with ``initial_stress`` ``(m, 8, 6)`` Pa (or none)."""
    const = cell_constants(mesh, materials)
    plastic_tag = np.array([materials[name].plastic for name in mesh.materials], dtype=bool)
    is_plastic = plastic_tag[mesh.cell_material]
    pl = np.flatnonzero(is_plastic)
    el = np.flatnonzero(~is_plastic)
    n_nodes = mesh.n_nodes
    coords = mesh.nodes[mesh.cells]
    # constants per material (E and ν are the material's), then per cell
    table = np.zeros((len(mesh.materials), 6))
    for t, name in enumerate(mesh.materials):
        sel = np.flatnonzero(mesh.cell_material == t)
        if not sel.size:
            continue
        E, nu = float(const.young[sel[0]]), float(const.poisson[sel[0]])
        mat = materials[name]
        law = _mohr_coulomb(mat, E, nu) if mat.plastic else MohrCoulomb(E, nu, math.inf, 0.0)
        table[t] = law.constants()
    consts = table[mesh.cell_material]
    s0 = initial_stress if initial_stress is not None else np.zeros((mesh.n_cells, 8, 6))
    plastic = PlasticHexForces(mesh.cells[pl], n_nodes, coords[pl], consts[pl], s0[pl])
    plastic_elastic = make_stiffness_operator(
        mesh.cells[pl], n_nodes, unique.stiffness, unique.index[pl], prefer="kernel"
    )
    linear = None
    elastic_force = np.zeros(3 * n_nodes)
    if el.size:
        linear = make_stiffness_operator(
            mesh.cells[el], n_nodes, unique.stiffness, unique.index[el], prefer="kernel"
        )
        if initial_stress is not None and np.any(s0[el]):
            # the elastic cells' stress is s0 + D B u: its s0 part is a constant force, taken
            # with the same Gauss integration (their constants have infinite strength)
            fixed = PlasticHexForces(mesh.cells[el], n_nodes, coords[el], consts[el], s0[el])
            elastic_force = fixed.forces(np.zeros(3 * n_nodes))
    initial = elastic_force + plastic.forces(np.zeros(3 * n_nodes))
    return PlasticSoil(
        operator=NonlinearSoilOperator(linear, plastic, plastic_elastic),
        plastic_cells=pl.astype(np.int64),
        elastic_force=elastic_force,
        initial_force=initial,
        n_cells=mesh.n_cells,
        initial_stress=initial_stress,
    )
