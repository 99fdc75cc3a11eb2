"""``vehicle.lateral = true``: the 35-DOF lateral car on the case's track, for ``fetrack run``.

The partition of :mod:`fetrack.run.partition` for a case whose ``[vehicle]`` is the lateral
car: :class:`~fetrack.run.lateral_track.LateralCarTrack` (Zhai car, Newmark track, the
wheel–rail closure of each step) as a :class:`~fetrack.run.system.DynamicSystem`. The car is
seed 002's CRH3-type preset (:func:`fetrack.vehicle.lateral_presets.crh3_lateral_car`) with
S1002 wheels on 60E1 rails at 1:40 and μ = 0.3; at each step the curvature and cant of
``[[alignment]]`` at the car's centre set its curve forces (quasi-static through clothoids).
The start is the static equilibrium of car and track at ``vehicle.x0``.

Recorded for ``summary.json`` (``info["lateral_car"]``, :func:`~fetrack.run.lateral_outputs.
criteria_summary`): the maxima of L/V, ΔV/V, the wheel–rail lateral and vertical forces
against seed 002's limits, the rails' lateral displacement and twist under the wheels and the
carbody's lateral acceleration. Track probes work as in every run; the vertical vehicle's
probe quantities (``wheel_force`` …) are refused (their wheels are the 10-DOF car's).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from fetrack.case import VEHICLE_QUANTITIES
from fetrack.case.alignment import alignment_of
from fetrack.case.placement import start_position
from fetrack.errors import CaseError
from fetrack.model.loads import LoadSet
from fetrack.model.model import Model
from fetrack.run.lateral_outputs import LateralHistory, criteria_summary
from fetrack.run.lateral_track import LateralCarTrack, LateralState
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
from fetrack.vehicle.lateral_car import WHEELSETS, LateralCar
from fetrack.vehicle.lateral_dynamics import RigidTrackCar, cant_angle, safety_indices
from fetrack.vehicle.lateral_presets import crh3_lateral_car
from fetrack.vehicle.profiles import rail_60e1, s1002_wheel
from fetrack.vehicle.wheel_rail import WheelRailTable

__all__ = ["LateralSystem", "build_lateral_track_system"]

FRICTION = 0.3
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
        integrator: LateralCarTrack,
        geometry: Any,
    ) -> None:
        super().__init__(grid, initial, probes, probe_zero, self_weight)
        self.integrator = integrator
        self._geometry = geometry
        names = tuple(f"wheelset{i + 1}.{side}" for i in range(4) for side in ("left", "right"))
        load = integrator.run.car.total_mass * integrator.run.gravity / 8.0
        self.wheels = WheelSet(names, ("left", "right") * 4, np.full(8, load))
        self._rows: dict[str, list[Any]] = {k: [] for k in LateralHistory.__dataclass_fields__}

    def step(self, state: LateralState, i: int, t: float) -> LateralState:
        """One step; the curve at the car's centre sets its curvature and cant first."""
        itg = self.integrator
        kappa, roll = self._geometry(itg.x0 + itg.run.speed * state.time)
        if kappa != itg.run.curvature or roll != itg.run.track_roll:
            itg.set_run(replace(itg.run, curvature=kappa, track_roll=roll))
        return itg.step(state)

    def observe(self, state: LateralState, i: int, t: float) -> Observation:
        """The probes, and per wheel its position, normal force and Hertz approach."""
        itg = self.integrator
        f = state.wheels
        idx = safety_indices(f)
        meas = itg.rail_measures(state)
        rows = self._rows
        rows["time"].append(state.time)
        rows["lateral"].append(f.lateral)
        rows["vertical"].append(f.vertical)
        rows["derailment"].append(idx.derailment)
        rows["unloading"].append(idx.unloading)
        rows["rail_lateral"].append(meas[..., 0])
        rows["rail_twist"].append(meas[..., 2])
        rows["carbody_lateral_acceleration"].append(float(state.car.a[0]))
        x = np.repeat(itg.wheel_x(state.time), 2)
        normal = f.normal.ravel()
        approach = (normal / itg.run.table.hertz) ** (2.0 / 3.0)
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
        axle = self.integrator.run.car.total_mass * self.integrator.run.gravity / 4.0
        return {"lateral_car": criteria_summary(history, axle)}

    def close(self) -> None:
        """Release the track's factorisation."""
        self.integrator.track.close()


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
    if vehicle.lateral_cars != 1:
        raise NotImplementedError(
            f"vehicle.lateral_cars = {vehicle.lateral_cars}: a consist of lateral cars runs on "
            "the rigid track only (fetrack.vehicle.lateral_consist.RigidTrackConsist); its "
            "coupling to the flexible track is not built yet (issue 18), use lateral_cars = 1"
        )
    grid = time_grid(model)
    p = crh3_lateral_car()[0]
    car = LateralCar.build(p)
    weight = car.total_mass * 9.81
    geo = WheelsetGeometry(s1002_wheel(), rail_60e1())
    table = WheelRailTable.from_geometry(geo, weight / 8.0)
    alignment = alignment_of(case.alignment) if case.alignment else None
    x_lead = start_position(case)
    x0 = x_lead - float(car.body_x[WHEELSETS[0]])
    geometry = _geometry(alignment, alignment.rail_centres if alignment else 1.5)
    kappa, roll = geometry(x0)
    run = RigidTrackCar(car, table, vehicle.speed, kappa, roll, friction=FRICTION)
    newmark = track_newmark(model, grid.dt)
    force = track_force(model, LoadSet(model))
    integrator = LateralCarTrack(model, run, newmark, force, x0)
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
