"""The track on the 3D substructure, with or without a vehicle: the mixed track–soil scheme.

The soil (and the vehicle) are integrated explicitly (Zhai), the track and the layers marked
``integration = "implicit"`` implicitly (Newmark), joined by the interface
(:class:`~fetrack.integrators.mixed_soil.TrackSoilIntegrator`); the step is bounded by the
explicit soil's stability limit (:func:`fetrack.run.coupled.coupled_time_step`). The run
starts from the static equilibrium of track, soil (and the vehicle standing at its start) as
built in stages (:mod:`fetrack.run.coupled`); envelopes and traffic probes are measured from
the self-weight state. ``Result.info`` gets the solid and interface sizes, the soil's stable
step, the set-up and per-step wall times (``timing``), the interface's refactorisations
(``interface_rebases``) and the most sleeper pairs open at once (``max_open_pairs``).

Mohr–Coulomb layers (:mod:`fetrack.run.plastic_track`) replace the explicit soil's operator,
start from the geostatic stress plus the track's static weight, add the plastic state to the
VTK frames and checkpoints, and report ``mohr_coulomb`` in ``info``.
"""

from __future__ import annotations

import time as _time
from typing import Any

import numpy as np

from fetrack.case import VEHICLE_QUANTITIES, InitialState
from fetrack.errors import CaseError
from fetrack.integrators.mixed_soil import TrackSoilIntegrator, TrackSoilState, VehiclePart
from fetrack.integrators.newmark import NewmarkParameters
from fetrack.linsolve import factorize
from fetrack.model.model import Model
from fetrack.model.static_state import gap_load
from fetrack.run.coupled import (
    coupled_readers,
    coupled_time_step,
    geostatic_settlement,
    self_weight_values,
    track_soil_loads,
)
from fetrack.run.mixed import MixedSystem, WheelRecords
from fetrack.run.output import track_soil_fields
from fetrack.run.plastic_track import PlasticTrackSoil, plastic_track_soil
from fetrack.run.probes import make_probes
from fetrack.run.system import FloatArray, ProbeColumns
from fetrack.run.time_grid import time_grid
from fetrack.run.traffic import ProbeZero
from fetrack.run.vehicle import contact_matrix, vehicle_setup, vehicle_start

__all__ = ["TrackSoilSystem", "build_track_soil_system"]


class TrackSoilSystem(MixedSystem[TrackSoilState]):
    """:class:`~fetrack.run.mixed.MixedSystem` of the track–soil integrator, with its timing,
    refactorisation and lift-off counts in the run's ``info``."""

    integrator: TrackSoilIntegrator

    soil_self_weight: FloatArray | None = None

    def __init__(
        self,
        *args: Any,
        timing: dict[str, float],
        plastic: PlasticTrackSoil | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        self.timing = timing
        self.plastic = plastic

    def run_info(self, steps_done: int) -> dict[str, Any]:
        """The build's and the vehicle's entries, the timing, rebases and open pairs."""
        integ = self.integrator
        steps = max(int(integ.timing["steps"]), 1)
        timing = dict(self.timing)
        timing.update(
            {f"step_{k}_ms": 1e3 * v / steps for k, v in integ.timing.items() if k != "steps"}
        )
        info = {} if self.plastic is None else {"mohr_coulomb": self.plastic.info()}
        return {
            **super().run_info(steps_done),
            **info,
            "timing": timing,
            # how often lift-off made the interface's base refactorise (OpenRows)
            "interface_rebases": int(integ.rebases),
            # sleeper lift-off: the most tension-free pairs open at once (of n_interface_pairs)
            "max_open_pairs": int(integ.max_open_pairs),
        }


def build_track_soil_system(model: Model) -> TrackSoilSystem:
    """The track–soil system of ``model`` (with the case's vehicle, if any) at its static
    start.

    Raises
    ------
    NotImplementedError
        ``analysis.initial_state = "rest"``: this scheme starts from the static state only.
    """
    cm = model.coupled
    assert cm is not None
    case = model.case
    a = case.analysis
    if a.initial_state == InitialState.REST:
        # the joint static state is also the interface's and the geostatic stress's start
        raise NotImplementedError(
            "analysis.initial_state = 'rest' for a track on a [substructure]: not implemented "
            "(the track–soil scheme starts from the static state of track, soil and vehicle); "
            "use initial_state = 'static'"
        )
    clock = _time.perf_counter()
    timing: dict[str, float] = {}
    grid, bound = coupled_time_step(model, time_grid(model))
    timing["stable_step_s"] = _time.perf_counter() - clock
    clock = _time.perf_counter()
    track_force, soil_static = track_soil_loads(model, cm)
    f_t0 = track_force(0.0)
    joint = cm.joint_operators(static=True)
    setup = vehicle_setup(model) if case.vehicle is not None else None
    q0 = f0 = None
    with factorize(joint.stiffness, a.solver.value, symmetric=True) as fact:
        if setup is not None:
            gap_t, gap_s = gap_load(cm)  # a settlement under bonded pairs (static_solution)

            def solve(rhs: FloatArray) -> FloatArray:
                cols = [joint.join(rhs[:, 0] + gap_t, soil_static + gap_s)]
                cols += [joint.join(rhs[:, k], np.zeros(cm.n_soil)) for k in range(1, rhs.shape[1])]
                sol = fact.solve(np.column_stack(cols))
                return sol[: cm.track.n_dofs]

            _, q0, f0 = vehicle_start(model, setup, f_t0, solve)
            dofs, coef, on = setup.rows(setup.wheel_x(0.0))
            f_t0 = f_t0 - contact_matrix(cm.track.n_dofs, dofs, coef, on) @ f0
        u_t, u_s, held = cm.static_solution(f_t0, soil_static, joint, fact)
        # the self-weight state, before the vehicle and the loads: envelopes and traffic
        # probes are measured from it (as a sensor zeroed before the train, fetrack.run.traffic)
        self_weight = (
            cm.static_solution(cm.track.gravity, soil_static, joint, fact) if a.gravity else None
        )
    timing["static_state_s"] = _time.perf_counter() - clock
    clock = _time.perf_counter()
    vehicle_part = None
    if setup is not None:
        vehicle_part = VehiclePart(
            setup.vehicle, setup.contact, setup.rows, setup.wheel_x, setup.irregularity
        )
    materials = {name: case.material(name) for name in cm.soil_mesh.mesh.materials}
    plastic = plastic_track_soil(cm, materials, bool(a.gravity), u_s, soil_static + held)
    if plastic is not None and a.soil_overlap:
        raise CaseError(
            "analysis.soil_overlap = true: not with Mohr–Coulomb layers (their operator updates "
            "its stress state when applied, so it cannot run ahead of the track solve); "
            "allowed: false"
        )
    if plastic is None:
        soil_k = cm.soil_stiffness_operator()
        soil_c = cm.soil_damping_operator(soil_k)
        soil_f = soil_static + held
    else:
        soil_k, soil_c, soil_f = plastic.stiffness, plastic.damping, plastic.soil_force
    integ = TrackSoilIntegrator(
        cm.track.mass,
        cm.track.damping,
        cm.track.stiffness,
        cm.soil_mass,
        soil_k,
        soil_c,
        cm.interface,
        grid.dt,
        soil_constrained=cm.fixed_dynamic,
        track_force=track_force,
        soil_force=lambda t: soil_f,
        vehicle=vehicle_part,
        parameters=NewmarkParameters(a.newmark.beta, a.newmark.gamma),
        solver=a.solver.value,
        implicit_soil=cm.implicit_soil(),
        overlap=a.soil_overlap,
    )
    initial = integ.init(u_t, u_s, q0, f0)
    timing["integrator_setup_s"] = _time.perf_counter() - clock
    wheels = WheelRecords(setup, case.probes, grid.n_steps, integ)
    state_readers = (
        coupled_readers(model, geostatic_settlement(model, cm))
        if plastic is None
        else coupled_readers(model, stress=plastic.stress_reader)
    )
    track_probes = make_probes(
        model,
        tuple(
            p
            for p in case.probes
            if p.quantity not in VEHICLE_QUANTITIES and p.name not in state_readers
        ),
    )

    def read_track(s: TrackSoilState) -> FloatArray:
        tr = s.track
        return track_probes.evaluate(tr.displacement, tr.velocity, tr.acceleration)

    def read_state(s: TrackSoilState) -> FloatArray:
        ut, us, vs, force = s.track.displacement, s.soil.u, s.soil.v, s.interface_force
        return np.array([read(ut, us, vs, force) for read in state_readers.values()])

    probes = ProbeColumns.combine(
        case,
        [
            (track_probes.names, read_track),
            (wheels.probe_names, wheels.values),
            (tuple(state_readers), read_state),
        ],
    )
    sw_values = self_weight_values(model, cm, *self_weight[:2]) if self_weight is not None else None
    system = TrackSoilSystem(
        grid,
        initial,
        probes,
        ProbeZero.from_values(case, probes.names, sw_values),
        self_weight[0] if self_weight is not None else None,
        integ,
        wheels,
        snapshot=track_soil_fields if plastic is None else plastic.snapshot,
        close=integ.close,
        info={
            "n_solid_dofs": cm.n_soil,
            "n_implicit_solid_dofs": int(integ.n_implicit - integ.n_track),
            "n_interface_pairs": int(cm.interface.n_pairs),
            "soil_stable_dt_s": bound.dt_max,
        },
        timing=timing,
        plastic=plastic,
    )
    # the stress lines' zero (fetrack.run.stress_lines), as the track's envelopes'
    system.soil_self_weight = self_weight[1] if self_weight is not None else None
    return system
