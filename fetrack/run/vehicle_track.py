"""A vehicle on the track (no substructure): the mixed Zhai/Newmark scheme.

The vehicle (Zhai's explicit scheme) runs at constant speed on the track (Newmark); the
wheel–rail forces are solved at every step consistently with the ``n+1`` state of track and
vehicle (:class:`~fetrack.integrators.mixed.VehicleTrackIntegrator`). The run starts from the
static equilibrium of track and vehicle standing at its start
(:func:`fetrack.run.vehicle.vehicle_start`); envelopes and traffic probes are measured from the
track's self-weight state.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fetrack.case import VEHICLE_QUANTITIES, MixedStep
from fetrack.integrators.mixed import CoupledState, VehicleTrackIntegrator
from fetrack.linsolve import factorize
from fetrack.model.loads import LoadSet
from fetrack.model.model import Model
from fetrack.run.mixed import MixedSystem, WheelRecords
from fetrack.run.probes import make_probes
from fetrack.run.system import FloatArray, ProbeColumns
from fetrack.run.time_grid import time_grid
from fetrack.run.track import track_newmark
from fetrack.run.track_load import standing_load, track_force, track_operators
from fetrack.run.traffic import ProbeZero, track_probe_values
from fetrack.run.vehicle import vehicle_setup, vehicle_start

__all__ = ["build_vehicle_track_system"]

#: ``analysis.mixed_step`` as the integrator's ``compiled`` argument.
_COMPILED = {MixedStep.AUTO: None, MixedStep.COMPILED: True, MixedStep.NUMPY: False}


def _rail_row_dofs(model: Model, rails: list[str]) -> NDArray[np.int64]:
    """Every reduced DOF a wheel's contact row can use: the Hermite DOFs of each rail element
    (those with a non-zero weight at its midpoint: the removed ones have none)."""
    found = []
    for rail in sorted(set(rails)):
        x = model.rail(rail).x
        interp = model.rail_interpolation(rail, 0.5 * (x[:-1] + x[1:]))
        found.append(interp.dofs[interp.coefficients != 0.0])
    return np.unique(np.concatenate(found))


def build_vehicle_track_system(model: Model) -> MixedSystem[CoupledState]:
    """The vehicle-on-track system of ``model``, at its static start."""
    case = model.case
    a = case.analysis
    grid = time_grid(model)
    ops = track_operators(model)
    setup = vehicle_setup(model)
    force = track_force(model, LoadSet(model))
    with factorize(ops.stiffness, a.solver.value, symmetric=True) as kfac:
        u0, q0, f0 = vehicle_start(model, setup, force(0.0), kfac.solve)
        # the state before the loads (fetrack.run.traffic): the track under its own weight
        standing = standing_load(model)
        self_weight = kfac.solve(standing) if standing is not None else None
    newmark = track_newmark(model, grid.dt)
    integrator = VehicleTrackIntegrator(
        newmark,
        setup.vehicle,
        setup.contact,
        setup.rows,
        setup.wheel_x,
        setup.irregularity,
        force,
        row_dofs=_rail_row_dofs(model, setup.rails),
        compiled=_COMPILED[a.mixed_step],
    )
    initial = integrator.init(u0, q0, f0)
    wheels = WheelRecords(setup, case.probes, grid.n_steps, integrator)
    track_probes = make_probes(
        model, tuple(p for p in case.probes if p.quantity not in VEHICLE_QUANTITIES)
    )

    def read_track(s: CoupledState) -> FloatArray:
        tr = s.track
        return track_probes.evaluate(tr.displacement, tr.velocity, tr.acceleration)

    probes = ProbeColumns.combine(
        case, [(track_probes.names, read_track), (wheels.probe_names, wheels.values)]
    )
    sw_values = track_probe_values(model, self_weight) if self_weight is not None else None
    return MixedSystem(
        grid,
        initial,
        probes,
        ProbeZero.from_values(case, probes.names, sw_values),
        self_weight,
        integrator,
        wheels,
        close=newmark.close,
    )
