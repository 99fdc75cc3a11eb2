"""Mohr–Coulomb stress update and hex8 internal forces ``f_int(u) = Σ_e Σ_g Bᵀσ w det J``.

The stress update per Gauss point (elastic predictor, return in principal stress space onto the
face, an edge, a vertex of the cut-off or the apex) is the algorithm of
:mod:`fetrack.elements.mohr_coulomb`, written here point by point for numba; its numpy
reference there is held equal to it by ``tests/test_mohr_coulomb.py``. One job per module:

* :mod:`~fetrack.kernels.mohr_coulomb.eigen` — :func:`eigh3`, the 3×3 symmetric eigen-solver
  (reference ``numpy.linalg.eigh``);
* :mod:`~fetrack.kernels.mohr_coulomb.principal` — :func:`principal_return`, the return in
  principal stress space (reference
  :func:`~fetrack.elements.mohr_coulomb.principal_return_numpy`);
* :mod:`~fetrack.kernels.mohr_coulomb.point` — :func:`stress_update`, one Gauss point's update
  (reference :func:`~fetrack.elements.mohr_coulomb.stress_update_numpy`);
* :mod:`~fetrack.kernels.mohr_coulomb.cell` — the compiled cell loop of the internal forces
  (reference :func:`~fetrack.elements.mohr_coulomb.hex8_internal_forces_numpy`);
* :mod:`~fetrack.kernels.mohr_coulomb.forces` — :class:`PlasticHexForces`, the cells' state in
  an explicit run;
* :mod:`~fetrack.kernels.mohr_coulomb.operator` — :class:`NonlinearSoilOperator`, linear and
  Mohr–Coulomb cells of one mesh as one explicit operator.
"""

from fetrack.kernels.mohr_coulomb.cell import hex8_gauss_geometry
from fetrack.kernels.mohr_coulomb.eigen import eigh3
from fetrack.kernels.mohr_coulomb.forces import PlasticHexForces
from fetrack.kernels.mohr_coulomb.operator import NonlinearSoilOperator
from fetrack.kernels.mohr_coulomb.point import stress_update, stress_update_points, stress_update_ws
from fetrack.kernels.mohr_coulomb.principal import RETURN_TOL, principal_return, scratch

__all__ = [
    "RETURN_TOL",
    "NonlinearSoilOperator",
    "PlasticHexForces",
    "eigh3",
    "hex8_gauss_geometry",
    "principal_return",
    "scratch",
    "stress_update",
    "stress_update_points",
    "stress_update_ws",
]
