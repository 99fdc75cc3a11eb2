"""``vehicle.lateral = true``: lateral cars on the case's track, for ``fetrack run``.

The partition of :mod:`fetrack.run.partition` for a case whose ``[vehicle]`` is the lateral
car: ``vehicle.lateral_cars`` of them in a row joined by tight-lock couplers and
inter-vehicle dampers (:func:`fetrack.vehicle.lateral_consist.tight_lock_coupler`, assumed
values), :class:`~fetrack.run.lateral_consist_track.LateralConsistTrack` (Zhai cars, Newmark
track, the compiled wheel–rail closure of each step) as a
:class:`~fetrack.run.system.DynamicSystem`. The car is seed 002's CRH3-type preset
(:func:`fetrack.vehicle.lateral_presets.crh3_lateral_car`) with S1002 wheels on 60E1 rails at
1:40 and μ = 0.3; at each step the curvature and cant of ``[[alignment]]`` at each car's
centre set its curve forces (quasi-static through clothoids). The start is the static
equilibrium of the cars and the track at ``vehicle.x0`` (the leading wheelset; default: the
last wheelset 2 m inside the track's start); the whole consist must stay on the rails until
``analysis.t_end``.

Recorded for ``summary.json`` (``info["lateral_car"]``, :func:`~fetrack.run.lateral_outputs.
criteria_summary`): the maxima of L/V, ΔV/V, the wheel–rail lateral and vertical forces
against seed 002's limits, the rails' lateral displacement and twist under the wheels and the
carbody's lateral acceleration, over the consist and (``cars``, with more than one) per
car, leaving out the wheels within :data:`END_MARGIN` of the rails' ends. Track probes work
as in every run; the vertical vehicle's probe quantities (``wheel_force`` …) are refused
(their wheels are the 10-DOF car's).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from fetrack.case import VEHICLE_QUANTITIES
from fetrack.case.alignment import alignment_of
from fetrack.case.placement import RAIL_END_CLEARANCE, start_position
from fetrack.errors import CaseError
from fetrack.model.loads import LoadSet
from fetrack.model.model import Model
from fetrack.run.lateral_consist_track import LateralConsistTrack
from fetrack.run.lateral_outputs import LateralHistory, criteria_summary
from fetrack.run.lateral_track import LateralState
from fetrack.run.output import StateFields, track_fields
from fetrack.run.probes import make_probes
from fetrack.run.static import solve_track_static
from fetrack.run.system import FloatArray, Observation, ProbeColumns, SystemBase, WheelSet
from fetrack.run.time_grid import TimeGrid, time_grid
from fetrack.run.track import track_newmark
from fetrack.run.track_load import standing_load, track_force
from fetrack.run.traffic import ProbeZero, track_probe_values
from fetrack.vehicle.contact_geometry import WheelsetGeometry
from fetrack.vehicle.curve import Alignment
from fetrack.vehicle.lateral_car import N_DOF, WHEELSETS, LateralCar
from fetrack.vehicle.lateral_consist import LateralConsist, tight_lock_coupler
from fetrack.vehicle.lateral_dynamics import RigidTrackCar, cant_angle, safety_indices
from fetrack.vehicle.lateral_presets import crh3_lateral_car
from fetrack.vehicle.profiles import rail_60e1, s1002_wheel
from fetrack.vehicle.wheel_rail import WheelRailTable

__all__ = ["LateralSystem", "build_lateral_track_system"]

FRICTION = 0.3

END_MARGIN = 6.0
"""Wheels closer than this (m) to an end of the rails are left out of the criteria: the free
rail end is softer, in torsion most (``√(GJ/k_θ) ≈ 1`` m on the example's pads: ``e^{-6}`` of
the end's effect remains at 6 m)."""
"""Wheel–rail friction coefficient of the SHE saturation (assumed: dry rail, typical)."""


def _geometry(alignment: Alignment | None, rail_centres: float) -> Any:
    def at(x: float) -> tuple[float, float]:
        if alignment is None:
            return 0.0, 0.0
        kappa = float(alignment.curvature(np.array([x]))[0])
        cant = float(alignment.cant(np.array([x]))[0])
        if kappa == 0.0:
            return 0.0, 0.0
        return kappa, cant_angle(cant, kappa, rail_centres)

    return at


class LateralSystem(SystemBase[LateralState]):
    """The lateral car on the track, stepped by the dynamic driver (module docstring)."""

    checkpoint_kind = None
    tracks_rails = True

    def __init__(
        self,
        grid: TimeGrid,
        initial: LateralState,
        probes: ProbeColumns[LateralState],
        probe_zero: ProbeZero,
        self_weight: FloatArray | None,
        integrator: LateralConsistTrack,
        geometry: Any,
    ) -> None:
        super().__init__(grid, initial, probes, probe_zero, self_weight)
        self.integrator = integrator
        self._geometry = geometry
        n_cars = integrator.consist.n_cars
        names = tuple(
            (f"car{j + 1}." if n_cars > 1 else "") + f"wheelset{i + 1}.{side}"
            for j in range(n_cars)
            for i in range(4)
            for side in ("left", "right")
        )
        load = integrator.weight / (8.0 * n_cars)
        self.wheels = WheelSet(names, ("left", "right") * 4 * n_cars, np.full(8 * n_cars, load))
        self._rows: dict[str, list[Any]] = {k: [] for k in LateralHistory.__dataclass_fields__}
        rail_x = integrator.model.rail("left").x
        self._ends = (float(rail_x[0]), float(rail_x[-1]))

    def step(self, state: LateralState, i: int, t: float) -> LateralState:
        """One step; the curve at each car's centre sets its curvature and cant first."""
        itg = self.integrator
        runs = list(itg.runs)
        changed = False
        for j, x in enumerate(itg.car_x(state.time)):
            kappa, roll = self._geometry(float(x))
            if kappa != runs[j].curvature or roll != runs[j].track_roll:
                runs[j] = replace(runs[j], curvature=kappa, track_roll=roll)
                changed = True
        if changed:
            itg.set_runs(runs)
        return itg.step(state)

    def observe(self, state: LateralState, i: int, t: float) -> Observation:
        """The probes, and per wheel its position, normal force and Hertz approach."""
        itg = self.integrator
        f = state.wheels
        idx = safety_indices(f)
        meas = itg.rail_measures(state)
        rows = self._rows
        rows["time"].append(state.time)
        xw = itg.wheel_x(state.time)
        inside = (xw >= self._ends[0] + END_MARGIN) & (xw <= self._ends[1] - END_MARGIN)
        keep = inside[:, None]
        rows["lateral"].append(np.where(keep, f.lateral, 0.0))
        rows["vertical"].append(np.where(keep, f.vertical, 0.0))
        rows["derailment"].append(np.where(keep, idx.derailment, 0.0))
        rows["unloading"].append(np.where(inside, idx.unloading, 0.0))
        rows["rail_lateral"].append(np.where(keep, meas[..., 0], 0.0))
        rows["rail_twist"].append(np.where(keep, meas[..., 2], 0.0))
        rows["carbody_lateral_acceleration"].append(state.car.a[0::N_DOF].copy())
        x = np.repeat(xw, 2)
        normal = f.normal.ravel()
        approach = (normal / itg.runs[0].table.hertz) ** (2.0 / 3.0)
        return Observation(t, self.probes.evaluate(state), track_fields(state), x, normal, approach)

    def fields(self, state: LateralState) -> StateFields:
        """The track's fields."""
        return track_fields(state)

    def run_info(self, steps_done: int) -> dict[str, Any]:
        """``lateral_car``: the criteria summary of the recorded states."""
        if not self._rows["time"]:
            return {}
        history = LateralHistory(
            **{k: np.asarray(v, dtype=np.float64) for k, v in self._rows.items()}
        )
        n_cars = self.integrator.consist.n_cars
        axle = self.integrator.weight / (4.0 * n_cars)
        info: dict[str, Any] = criteria_summary(history, axle)
        info["end_margin_m"] = END_MARGIN
        if n_cars > 1:
            info["cars"] = [criteria_summary(_car_history(history, j), axle) for j in range(n_cars)]
        return {"lateral_car": info}

    def close(self) -> None:
        """Release the track's factorisation."""
        self.integrator.track.close()


def _car_history(h: LateralHistory, j: int) -> LateralHistory:
    """Car ``j``'s part of a consist's history."""
    w = slice(4 * j, 4 * j + 4)
    return LateralHistory(
        h.time,
        h.lateral[:, w],
        h.vertical[:, w],
        h.derailment[:, w],
        h.unloading[:, w],
        h.rail_lateral[:, w],
        h.rail_twist[:, w],
        h.carbody_lateral_acceleration[:, j],
    )


def _check_on_track(model: Model, x_lead: float, wheel_span: float, grid: TimeGrid) -> None:
    """The whole consist on the rails from the start to ``t_end``, or a CaseError."""
    x = model.rail("left").x
    rear = x_lead - wheel_span
    speed = model.case.vehicle.speed if model.case.vehicle else 0.0
    front_end = x_lead + speed * grid.t_end
    if rear < x[0] or front_end > x[-1]:
        raise CaseError(
            f"vehicle.x0 = {x_lead:g} m: the lateral car(s) span "
            f"{rear:.6g} … {x_lead:.6g} m at the start and the leading wheelset reaches "
            f"{front_end:.6g} m at analysis.t_end; the rails run {x[0]:g} … {x[-1]:g} m"
        )


def build_lateral_track_system(model: Model) -> LateralSystem:
    """The lateral car on the track of ``model``, at its static start."""
    case = model.case
    vehicle = case.vehicle
    assert vehicle is not None and vehicle.lateral
    if case.rail.count != 2:
        raise CaseError(
            f"rail.count = {case.rail.count} with vehicle.lateral = true: the lateral car needs "
            "the two rails (rail.count = 2)"
        )
    for i, probe in enumerate(case.probes):
        if probe.quantity in VEHICLE_QUANTITIES:
            raise CaseError(
                f"probes[{i}].quantity = '{probe.quantity}' with vehicle.lateral = true: the "
                "lateral car reports its wheel forces, L/V and ΔV/V in summary.json "
                "(lateral_car); use track quantities for probes"
            )
    grid = time_grid(model)
    p = crh3_lateral_car()[0]
    car = LateralCar.build(p)
    n_cars = vehicle.lateral_cars
    weight = car.total_mass * 9.81
    geo = WheelsetGeometry(s1002_wheel(), rail_60e1())
    table = WheelRailTable.cached(geo, weight / 8.0)
    alignment = alignment_of(case.alignment) if case.alignment else None
    consist = LateralConsist.build([car] * n_cars, tight_lock_coupler())
    span = float(car.body_x[WHEELSETS[0]] - car.body_x[WHEELSETS[-1]] - consist.car_x[-1])
    if vehicle.x0 is None:  # the last wheelset just inside the track's start
        x_lead = float(model.rail("left").x[0]) + RAIL_END_CLEARANCE + span
    else:
        x_lead = start_position(case)
    x0 = x_lead - float(car.body_x[WHEELSETS[0]])
    _check_on_track(model, x_lead, span, grid)
    geometry = _geometry(alignment, alignment.rail_centres if alignment else 1.5)
    runs = []
    for xc in x0 + consist.car_x:
        kappa, roll = geometry(float(xc))
        runs.append(RigidTrackCar(car, table, vehicle.speed, kappa, roll, friction=FRICTION))
    newmark = track_newmark(model, grid.dt)
    force = track_force(model, LoadSet(model))
    integrator = LateralConsistTrack(model, consist, runs, newmark, force, x0)
    initial = integrator.static_start(lambda rhs: solve_track_static(model, rhs))
    track_probes = make_probes(model, tuple(case.probes))

    def read_track(s: LateralState) -> FloatArray:
        tr = s.track
        return track_probes.evaluate(tr.displacement, tr.velocity, tr.acceleration)

    probes = ProbeColumns.combine(case, [(track_probes.names, read_track)])
    standing = standing_load(model)
    self_weight = solve_track_static(model, standing) if standing is not None else None
    sw_values = track_probe_values(model, self_weight) if self_weight is not None else None
    if not math.isfinite(float(initial.rail_force.sum())):
        raise CaseError("the lateral car's static start is not finite")
    return LateralSystem(
        grid,
        initial,
        probes,
        ProbeZero.from_values(case, probes.names, sw_values),
        self_weight,
        integrator,
        geometry,
    )
