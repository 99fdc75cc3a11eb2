"""The assembled model of a case: mesh, operators and the maps used by loads and probes."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fetrack.case import Case, MassKind
from fetrack.case.consistency import check_files
from fetrack.elements.beam3d import hermite_vertical
from fetrack.elements.dofs import Dof, global_dof
from fetrack.errors import CaseError
from fetrack.mesh.track import RailLine, TrackMesh, build_track_mesh
from fetrack.model.assembly import TrackOperators, assemble_track
from fetrack.model.foundation import foundation_load, settlement_profile, tension_free_rows
from fetrack.model.soil import SoilModel, build_soil_model

if TYPE_CHECKING:
    from fetrack.model.coupled import CoupledModel


@dataclass(frozen=True)
class RailInterpolation:
    """Vertical rail displacement at points along a rail from the reduced DOF vector.

    ``uz = sum(coefficients * u[dofs], axis=1)``; ``dofs`` ``(n, 4)`` reduced indices of
    ``(uz_1, ry_1, uz_2, ry_2)`` of the element containing each point (removed DOFs point at
    index 0 with a zero coefficient); ``coefficients`` ``(n, 4)`` Hermite values. The transpose
    spreads a vertical point force into work-equivalent nodal forces and moments.
    """

    dofs: NDArray[np.int64]
    coefficients: NDArray[np.float64]

    def evaluate(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(n,)`` values of the interpolated field for a reduced vector ``u``."""
        return np.sum(self.coefficients * u[self.dofs], axis=1)

    def scatter(self, forces: ArrayLike, out: NDArray[np.float64]) -> None:
        """Add the nodal loads of vertical point forces ``(n,)`` (N) to ``out`` in place."""
        np.add.at(
            out,
            self.dofs.ravel(),
            (self.coefficients * np.asarray(forces, dtype=np.float64)[:, None]).ravel(),
        )


@dataclass(frozen=True)
class Model:
    """A case built into meshes and operators.

    ``mesh``/``operators`` are the track superstructure (``None`` in a soil-only case);
    ``soil`` the substructure of a soil-only case; ``coupled`` the substructure and interface
    of a track standing on the 3D substructure.
    """

    case: Case
    mesh: TrackMesh | None
    operators: TrackOperators | None
    soil: SoilModel | None = None
    coupled: CoupledModel | None = None

    @property
    def n_dofs(self) -> int:
        """Number of DOFs: free track DOFs plus solid DOFs."""
        track = self.operators.n_dofs if self.operators is not None else 0
        soil = self.soil.n_dofs if self.soil is not None else 0
        return track + soil + (self.coupled.n_soil if self.coupled is not None else 0)

    def track(self) -> tuple[TrackMesh, TrackOperators]:
        """The track's mesh and operators.

        Raises
        ------
        CaseError
            The case has no track (a soil-only case: no ``[[segments]]``).
        """
        if self.mesh is None or self.operators is None:
            raise CaseError(
                f"case '{self.case.name}' has no track (no [[segments]]): rails, pads and "
                "sleepers exist only in a case with segments"
            )
        return self.mesh, self.operators

    def rail(self, name: str) -> RailLine:
        """A rail by name (``left``, ``right``, ``aux1``...)."""
        mesh, _ = self.track()
        try:
            return mesh.rails[name]
        except KeyError:
            raise CaseError(f"rail '{name}' does not exist; rails: {sorted(mesh.rails)}") from None

    def main_rails(self) -> list[str]:
        """Names of the main rails."""
        mesh, _ = self.track()
        return [name for name, line in mesh.rails.items() if line.main]

    def rail_interpolation(self, name: str, x: ArrayLike) -> RailInterpolation:
        """Hermite interpolation of the vertical displacement of rail ``name`` at ``x`` (m)."""
        line = self.rail(name)
        xq = np.atleast_1d(np.asarray(x, dtype=np.float64))
        if np.any(xq < line.x[0] - 1e-9) or np.any(xq > line.x[-1] + 1e-9):
            raise CaseError(f"x outside rail '{name}' [{line.x[0]}, {line.x[-1]}] m")
        elem = np.clip(np.searchsorted(line.x, xq, side="right") - 1, 0, line.x.size - 2)
        length = line.x[elem + 1] - line.x[elem]
        xi = np.clip((xq - line.x[elem]) / length, 0.0, 1.0)
        coef = hermite_vertical(xi, length)
        n1, n2 = line.nodes[elem], line.nodes[elem + 1]
        full = np.column_stack(
            [
                global_dof(n1, Dof.UZ),
                global_dof(n1, Dof.RY),
                global_dof(n2, Dof.UZ),
                global_dof(n2, Dof.RY),
            ]
        )
        red = self.track()[1].dofmap.to_free(full)
        coef = np.where(red >= 0, coef, 0.0)
        return RailInterpolation(np.where(red >= 0, red, 0), coef)

    def node_dof(self, nodes: ArrayLike, component: Dof) -> NDArray[np.int64]:
        """Reduced DOF index of ``component`` at ``nodes`` (``-1`` where removed/fixed)."""
        return self.track()[1].dofmap.to_free(global_dof(np.asarray(nodes), component))


def build_model(case: Case) -> Model:
    """Build the meshes and assemble the operators of ``case``.

    The files the case names are read first (:func:`fetrack.case.consistency.check_files`),
    so that a bad profile is refused before the build.
    """
    check_files(case)
    if not case.segments:
        return Model(case=case, mesh=None, operators=None, soil=build_soil_model(case))
    mesh = build_track_mesh(case)
    if case.substructure is not None:
        from fetrack.model.track_on_soil import build_coupled

        coupled = build_coupled(case, mesh)
        return Model(case=case, mesh=coupled.track_mesh, operators=coupled.track, coupled=coupled)
    ops = assemble_track(mesh, lumped_mass=case.analysis.mass == MassKind.LUMPED)
    profile = settlement_profile(case)
    load = None
    if profile is not None:
        assert case.settlement is not None
        load = foundation_load(mesh, ops.dofmap, profile, case.settlement.ballast_shear)
    ops = replace(
        ops, foundation_load=load, tension_free=tension_free_rows(mesh, ops.dofmap, profile)
    )
    return Model(case=case, mesh=mesh, operators=ops)
