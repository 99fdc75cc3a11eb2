"""Mohr–Coulomb layers in a track-on-soil run: the soil's operators, loads, probes and frames.

The mixed scheme (:mod:`fetrack.integrators.mixed_soil`) takes the nonlinear soil operator of
:func:`fetrack.model.plastic_track.build_track_plastic_soil` as its explicit soil stiffness
(committed once per step, at the Zhai correction); the damping stays the linear one (Rayleigh
on the elastic stiffness, boundary dashpots) as an assembled product, and the viscoelastic
faces' springs are added to the operator. The constant soil load is the linear run's plus the
internal force of the initial stresses ``σ0`` at ``u = 0`` less the elastic cells' part, which
the operator does not hold (``f_int(σ0)`` is the substructure's own weight at its free DOFs):
with infinite strength the run's arithmetic is the linear run's, up to the order of sums.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fetrack.case import Material
from fetrack.integrators.operators import CsrOperator, LinearOperator, PlusSprings
from fetrack.model.coupled import CoupledModel
from fetrack.model.plastic_track import build_track_plastic_soil
from fetrack.model.plasticity import PlasticSoil, has_plastic
from fetrack.model.substructure import cell_stress
from fetrack.run.coupled import StateProbe
from fetrack.run.output import StateFields, track_soil_fields
from fetrack.run.system import FloatArray

__all__ = ["PlasticTrackSoil", "plastic_track_soil"]


@dataclass(frozen=True)
class PlasticTrackSoil:
    """What a track-on-soil run with Mohr–Coulomb cells uses instead of the linear soil.

    ``stiffness`` and ``damping`` are the explicit soil's operators, ``soil_force`` ``(n_s,)``
    N its constant load, ``plastic`` the cells' bookkeeping and ``start`` what the start
    reports (:func:`fetrack.model.plastic_track.build_track_plastic_soil`).
    """

    stiffness: LinearOperator
    damping: LinearOperator
    soil_force: FloatArray
    plastic: PlasticSoil
    start: dict[str, float | int]
    materials: Mapping[str, Material]
    cm: CoupledModel

    def stress_reader(self, cell: int, xi: FloatArray) -> StateProbe:
        """``soil.sigma_zz`` at natural coordinates ``xi`` of ``cell``: the stored stress of a
        Mohr–Coulomb cell, ``σ0 + D B u`` of an elastic one, Pa."""
        plastic, mesh, mats = self.plastic, self.cm.soil_mesh.mesh, self.materials
        is_plastic = bool(np.any(plastic.plastic_cells == cell))

        def read(ut: FloatArray, us: FloatArray, vs: FloatArray, force: FloatArray) -> float:
            stored = float(plastic.point_stress(cell, xi)[2])
            if is_plastic:
                return stored
            return stored + float(cell_stress(mesh, mats, us, cells=[cell], point=xi)[0, 2])

        return read

    def cell_fields(self, u: FloatArray) -> dict[str, np.ndarray]:
        """The VTK cell data of the plastic state at the solid displacement ``u`` ``(n_s,)``:
        ``equivalent_plastic_strain`` ``(m,)``, the ``yielded`` flag ``(m,)`` (uint8, 1 where
        it is > 0) and ``mc_utilisation`` ``(m,)`` of the actual stress at each cell's
        centroid (the Gauss points' mean: stored in a Mohr–Coulomb cell, ``σ0 + D B u`` in an
        elastic one), which replaces the linear run's."""
        from fetrack.elements.mohr_coulomb import mc_utilisation
        from fetrack.model.substructure import cell_strength

        plastic, mesh = self.plastic, self.cm.soil_mesh.mesh
        eq = plastic.cell_equivalent_plastic_strain()
        out: dict[str, np.ndarray] = {
            "equivalent_plastic_strain": eq,
            "yielded": (eq > 0.0).astype(np.uint8),
        }
        strength = cell_strength(mesh, self.materials)
        if strength is None:
            return out
        centre = np.zeros((mesh.n_cells, 6))
        if plastic.initial_stress is not None:
            centre += plastic.initial_stress.mean(axis=1)
        elastic = np.setdiff1d(np.arange(mesh.n_cells), plastic.plastic_cells)
        if elastic.size:
            centre[elastic] += cell_stress(mesh, self.materials, u, elastic)
        centre[plastic.plastic_cells] = plastic.operator.plastic.stress.mean(axis=1)
        util = np.full(mesh.n_cells, np.nan)
        has = np.flatnonzero(~np.isnan(strength[0]))
        util[has] = mc_utilisation(centre[has], strength[0][has], strength[1][has])
        out["mc_utilisation"] = util
        return out

    def snapshot(self, state: Any) -> StateFields:
        """:func:`~fetrack.run.output.track_soil_fields` with the plastic cell data, computed
        when a frame is written (the operator's committed state is then the state's: it
        commits at each step's correction, and frames are written at the step)."""
        u = state.soil.u
        return replace(track_soil_fields(state), cells=lambda: self.cell_fields(u))

    def info(self) -> dict[str, Any]:
        """``run_info``'s ``mohr_coulomb`` entry: plastic work (J), largest ``ε̄p``, yielded
        cells, and the start's geostatic correction and return-mapped Gauss points."""
        return {**self.plastic.summary(), **self.start}


def plastic_track_soil(
    cm: CoupledModel,
    materials: Mapping[str, Material],
    gravity: bool,
    u_static: FloatArray,
    linear_soil_force: FloatArray,
) -> PlasticTrackSoil | None:
    """The nonlinear soil of a track-on-soil run (``None`` when no material is Mohr–Coulomb).

    Parameters
    ----------
    cm
        The coupled model.
    materials
        The solid mesh's materials, by name.
    gravity
        ``analysis.gravity``: start from the geostatic stress.
    u_static
        ``(n_s,)`` the solid's static start, m.
    linear_soil_force
        ``(n_s,)`` the linear run's constant soil load (its held faces' reactions), N.
    """
    if not has_plastic(materials):
        return None
    plastic, start = build_track_plastic_soil(cm, materials, gravity, u_static)
    stiffness: LinearOperator = plastic.operator
    if cm.soil_springs is not None:
        stiffness = PlusSprings(plastic.operator, cm.soil_springs)
    force = np.asarray(linear_soil_force) + plastic.initial_force - plastic.elastic_force
    return PlasticTrackSoil(
        stiffness=stiffness,
        damping=CsrOperator(cm.soil_damping),
        soil_force=force,
        plastic=plastic,
        start=start,
        materials=materials,
        cm=cm,
    )
