"""A track on tension-free supports (sleepers that lift off their ballast), with or without a
vehicle: the partition ``support_contact``.

The track model holds the tension-free springs as if bonded
(:class:`~fetrack.model.foundation.TensionFreeRows`); here they become the rows of a
tension-free interface between two track DOFs (or a track DOF and the ground) of the mixed
integrator :class:`~fetrack.integrators.mixed_soil.TrackSoilIntegrator` with no explicit solid:
its active-set iteration inside each step and its exact low-rank removal of the open rows
from the factorised Newmark matrix (:mod:`fetrack.integrators.open_rows`) serve the sleepers
as they serve the sleepers on the 3D soil. The vehicle (Zhai) and the Hertz contacts are
condensed on the same system. The run starts from the static equilibrium with the same
contact law (:mod:`fetrack.run.contact_static`): over a settled foundation
(``[settlement]``) sleepers hang, and the wheels run over the track as it lies; a hanging
sleeper closes under a wheel and opens after it.

``Result.info`` gets the contacts' count (``n_tension_free_pairs``), the sleepers hanging in
the state before the traffic (``hanging_sleepers``: their count, x and gap, the largest gap;
count and largest gap also as ``metrics``),
the most pairs open at once during the run (``max_open_pairs``) and the refactorisations that
lift-off caused (``interface_rebases``). A modal analysis linearises about closed contacts.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from typing import Any

import numpy as np

from fetrack.case import VEHICLE_QUANTITIES, InitialState, MixedStep
from fetrack.errors import CaseError
from fetrack.integrators.mixed_soil import (
    Interface,
    TrackSoilIntegrator,
    TrackSoilState,
    VehiclePart,
)
from fetrack.integrators.newmark import NewmarkParameters
from fetrack.model.foundation import TensionFreeRows
from fetrack.model.loads import LoadSet
from fetrack.model.model import Model
from fetrack.run.contact_static import ContactStatics, Solve, StaticContact
from fetrack.run.envelopes import EnvelopeTracker
from fetrack.run.mixed import MixedSystem, WheelRecords
from fetrack.run.probes import make_probes
from fetrack.run.result import Result
from fetrack.run.static import static_result
from fetrack.run.system import FloatArray, ProbeColumns
from fetrack.run.time_grid import time_grid
from fetrack.run.track_load import standing_load, track_force, track_operators
from fetrack.run.traffic import ProbeZero, track_probe_values
from fetrack.run.vehicle import vehicle_setup, vehicle_start

__all__ = [
    "SupportContactSystem",
    "build_support_contact_system",
    "hanging_report",
    "has_tension_free_supports",
    "run_contact_static",
    "standing_contact",
]


def has_tension_free_supports(model: Model) -> bool:
    """Whether ``model``'s track has tension-free springs (and no 3D substructure)."""
    ops = model.operators
    return model.coupled is None and ops is not None and ops.tension_free is not None


def _rows(model: Model) -> TensionFreeRows:
    rows = track_operators(model).tension_free
    assert rows is not None  # the partition's condition
    return rows


def _statics(model: Model) -> ContactStatics:
    ops = track_operators(model)
    return ContactStatics(ops.stiffness, _rows(model), model.case.analysis.solver.value)


def hanging_report(rows: TensionFreeRows, state: StaticContact) -> dict[str, Any]:
    """The sleepers (pairs) lifted off in ``state``: count, positions (m) and gaps (mm), the
    largest gap (mm) and where it is."""
    hanging = np.flatnonzero(state.open)
    gaps = state.gap[hanging]
    out: dict[str, Any] = {
        "count": int(hanging.size),
        "x_m": [round(float(x), 6) for x in rows.x[hanging]],
        "gap_mm": [round(1e3 * float(g), 6) for g in gaps],
        "largest_gap_mm": 1e3 * float(gaps.max()) if gaps.size else 0.0,
    }
    if gaps.size:
        out["largest_gap_x_m"] = float(rows.x[hanging[int(np.argmax(gaps))]])
    return out


def standing_contact(model: Model) -> StaticContact:
    """The state before the traffic: the track under its standing load (self-weight and
    settlement, :func:`~fetrack.run.track_load.standing_load`) with the contact law.

    Raises
    ------
    CaseError
        The case has neither ``analysis.gravity`` nor a ``[settlement]`` (nothing stands).
    """
    load = standing_load(model)
    if load is None:
        raise CaseError(
            f"case '{model.case.name}': no standing load (analysis.gravity = false and no "
            "[settlement]): the track stands unloaded"
        )
    return _statics(model).solve(load)


def _hanging_metrics(report: dict[str, Any]) -> dict[str, float]:
    """The hanging sleepers' count and largest gap (mm) as ``summary.json`` metrics (and so
    columns of a study's ``results.csv``)."""
    return {
        "hanging_sleepers": float(report["count"]),
        "largest_gap_mm": float(report["largest_gap_mm"]),
    }


def run_contact_static(model: Model) -> Result:
    """The static analysis: the case's loads (and the standing load) with the contact law."""
    start = _time.perf_counter()
    loads = LoadSet(model)
    f = loads.static_vector()
    statics = _statics(model)
    standing = standing_load(model)
    before = statics.solve(standing) if standing is not None else None
    loaded = statics.solve(f + standing if standing is not None else f)
    u = loaded.u
    self_weight = before.u if before is not None else None
    zero = np.zeros_like(u)
    probes = make_probes(model)
    env = EnvelopeTracker(model, self_weight)
    env.update(u, zero)
    sw_values = track_probe_values(model, self_weight) if self_weight is not None else None
    reference = ProbeZero.from_values(model.case, probes.names, sw_values)
    rows = statics.rows
    info: dict[str, Any] = {
        "displacement_max_abs_m": float(np.max(np.abs(u))) if u.size else 0.0,
        "n_tension_free_pairs": rows.n_pairs,
        "hanging_sleepers_loaded": hanging_report(rows, loaded),
        "contact_passes": loaded.passes,
    }
    if before is not None:
        info["hanging_sleepers"] = hanging_report(rows, before)
        info["metrics"] = _hanging_metrics(info["hanging_sleepers"])
    return static_result(
        model,
        probes.names,
        probes.units,
        probes.evaluate(u, zero, zero),
        reference,
        start,
        info,
        env.envelopes(),
    )


class SupportContactSystem(MixedSystem[TrackSoilState]):
    """:class:`~fetrack.run.mixed.MixedSystem` of the tension-free track, with the lift-off
    counts in the run's ``info``."""

    integrator: TrackSoilIntegrator

    def run_info(self, steps_done: int) -> dict[str, Any]:
        """The build's and the vehicle's entries, the rebases and the most pairs open."""
        integ = self.integrator
        return {
            **super().run_info(steps_done),
            "interface_rebases": int(integ.rebases),
            "max_open_pairs": int(integ.max_open_pairs),
        }


def _interface(rows: TensionFreeRows) -> Interface:
    return Interface(
        track_dofs=rows.track_dofs,
        soil_dofs=np.full(rows.track_dofs.size, -1, dtype=np.int64),
        stiffness=rows.stiffness,
        damping=rows.damping,
        pair=rows.pair,
        normal=rows.normal,
        gap=rows.gap,
        unilateral=True,
        track_partner=rows.partner,
    )


def _integrator(
    model: Model,
    force: Callable[[float], FloatArray],
    vehicle_part: VehiclePart | None,
    compiled: bool | None,
) -> TrackSoilIntegrator:
    """The mixed integrator of the tension-free track (``compiled``: its step kernel)."""
    a = model.case.analysis
    ops = track_operators(model)
    rows = _rows(model)
    k_rows, c_rows = rows.matrices(ops.n_dofs)
    return TrackSoilIntegrator(
        ops.mass,
        ops.damping - c_rows,
        ops.stiffness - k_rows,
        np.zeros(0),
        np.zeros((0, 0)),
        None,
        _interface(rows),
        time_grid(model).dt,
        track_force=force,
        vehicle=vehicle_part,
        parameters=NewmarkParameters(a.newmark.beta, a.newmark.gamma),
        solver=a.solver.value,
        compiled=compiled,
    )


def build_support_contact_system(model: Model) -> SupportContactSystem:
    """The tension-free track (with the case's vehicle, if any) at its initial state."""
    case = model.case
    a = case.analysis
    grid = time_grid(model)
    ops = track_operators(model)
    rows = _rows(model)
    statics = _statics(model)
    loads = LoadSet(model)
    force = track_force(model, loads)
    standing = standing_load(model)
    before = statics.solve(standing) if standing is not None else None
    setup = vehicle_setup(model) if case.vehicle is not None else None
    q0 = f0 = None
    if setup is not None:
        found: dict[str, FloatArray] = {}
        load0 = force(0.0)

        def with_vehicle(solve: Solve, is_open: np.ndarray) -> FloatArray:
            u, q, f = vehicle_start(model, setup, load0 + statics.gap_load(is_open), solve)
            found["q"], found["f"] = q, f
            return u

        start = statics.iterate(with_vehicle, None if before is None else before.open)
        u0, q0, f0 = start.u, found["q"], found["f"]
    elif a.initial_state == InitialState.STATIC:
        u0 = statics.solve(force(0.0)).u
    else:
        u0 = np.zeros(ops.n_dofs)
    vehicle_part = None
    if setup is not None:
        vehicle_part = VehiclePart(
            setup.vehicle, setup.contact, setup.rows, setup.wheel_x, setup.irregularity
        )
    compiled = {MixedStep.AUTO: None, MixedStep.COMPILED: True, MixedStep.NUMPY: False}
    try:
        integ = _integrator(model, force, vehicle_part, compiled[a.mixed_step])
    except ValueError as err:
        if a.mixed_step is not MixedStep.COMPILED:
            raise
        raise CaseError(
            f"case '{case.name}': analysis.mixed_step = 'compiled': {err}; allowed: 'auto', 'numpy'"
        ) from None
    initial = integ.init(u0, np.zeros(0), q0, f0)
    wheels = WheelRecords(setup, case.probes, grid.n_steps, integ)
    track_probes = make_probes(
        model, tuple(p for p in case.probes if p.quantity not in VEHICLE_QUANTITIES)
    )

    def read_track(s: TrackSoilState) -> FloatArray:
        tr = s.track
        return track_probes.evaluate(tr.displacement, tr.velocity, tr.acceleration)

    probes = ProbeColumns.combine(
        case, [(track_probes.names, read_track), (wheels.probe_names, wheels.values)]
    )
    self_weight = before.u if before is not None else None
    sw_values = track_probe_values(model, self_weight) if self_weight is not None else None
    info: dict[str, Any] = {"n_tension_free_pairs": rows.n_pairs}
    if before is not None:
        info["hanging_sleepers"] = hanging_report(rows, before)
        info["metrics"] = _hanging_metrics(info["hanging_sleepers"])
    return SupportContactSystem(
        grid,
        initial,
        probes,
        ProbeZero.from_values(case, probes.names, sw_values),
        self_weight,
        integ,
        wheels,
        close=integ.close,
        info=info,
    )
