"""The systems of the mixed (explicit/implicit) partitions and what they record of a vehicle.

Both mixed partitions (a vehicle on the track, :mod:`fetrack.run.vehicle_track`, and the
track on the substructure with or without a vehicle, :mod:`fetrack.run.track_soil`) step a
mixed integrator (:mod:`fetrack.integrators.mixed`, :mod:`fetrack.integrators.mixed_soil`)
whose states hold a Newmark track part and the wheel–rail contact (:class:`MixedState`).
:class:`MixedSystem` is their :class:`~fetrack.run.system.DynamicSystem`;
:class:`WheelRecords` reads the vehicle probes of a state (``wheel.force``,
``wheel.unloading``, ``wheel.lift``, ``carbody.az``), follows the wheels' loss and regain of contact
(:class:`~fetrack.vehicle.contact.ContactMonitor`) and the Hertz Newton iterations of each
step, and writes them into the run's ``info``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from fetrack.case import VEHICLE_QUANTITIES, Probe, Quantity
from fetrack.errors import CaseError, SolverError
from fetrack.integrators.newmark import NewmarkState
from fetrack.integrators.zhai import ZhaiState
from fetrack.model.vehicle import carbody_dof, carbody_pitch_dof
from fetrack.run.checkpoint import Checkpointable
from fetrack.run.output import StateFields, track_fields
from fetrack.run.system import Observation, ProbeColumns, SystemBase, WheelSet
from fetrack.run.time_grid import TimeGrid
from fetrack.run.traffic import ProbeZero
from fetrack.run.vehicle import VehicleSetup
from fetrack.vehicle.base import VehicleModel
from fetrack.vehicle.contact import ContactMonitor

__all__ = ["MixedIntegrator", "MixedState", "MixedSystem", "WheelRecords", "vehicle_readers"]

FloatArray = NDArray[np.float64]


class MixedState(Protocol):
    """A state of a mixed integrator (:class:`~fetrack.integrators.mixed.CoupledState`,
    :class:`~fetrack.integrators.mixed_soil.TrackSoilState`).

    ``time`` s; ``track`` the Newmark state of the track ``(n_t,)``; ``vehicle`` the Zhai
    state of the vehicle (``None`` without one); ``contact_force`` and ``compression``
    ``(w,)`` (N, m; empty without a vehicle); ``iterations`` the Hertz Newton iterations of
    the step that produced the state.
    """

    @property
    def time(self) -> float: ...
    @property
    def track(self) -> NewmarkState: ...
    @property
    def vehicle(self) -> ZhaiState | None: ...
    @property
    def contact_force(self) -> FloatArray: ...
    @property
    def compression(self) -> FloatArray: ...
    @property
    def iterations(self) -> int: ...


VehicleReader = Callable[[MixedState], float]


def _carbody_reader(dof: int, pitch: int | None = None, offset: float = 0.0) -> VehicleReader:
    """The acceleration of the carbody point ``offset`` m ahead of its centre, ``z̈ − offset
    θ̈`` (``pitch``: the index of ``θ``)."""

    def read(state: MixedState) -> float:
        vehicle = state.vehicle
        assert vehicle is not None  # a vehicle probe implies a vehicle
        if pitch is None:
            return float(vehicle.a[dof])
        return float(vehicle.a[dof] - offset * vehicle.a[pitch])

    return read


def _force_reader(wheel: int) -> VehicleReader:
    def read(state: MixedState) -> float:
        return float(state.contact_force[wheel])

    return read


def _lift_reader(wheel: int) -> VehicleReader:
    def read(state: MixedState) -> float:
        # δ < 0: the wheel is above the rail (and its irregularity) by −δ
        return max(0.0, -float(state.compression[wheel]))

    return read


def _unloading_reader(wheel: int, static_load: FloatArray) -> VehicleReader:
    def read(state: MixedState) -> float:
        return float(1.0 - state.contact_force[wheel] / static_load[wheel])

    return read


def vehicle_readers(vehicle: VehicleModel, probes: Sequence[Probe]) -> list[VehicleReader]:
    """Readers of the vehicle probes ``probes`` from a mixed state.

    Raises
    ------
    CaseError
        A probe's ``wheel`` is not a wheel of ``vehicle``.
    """
    static_loads = np.asarray(vehicle.static_wheel_loads, dtype=np.float64)
    readers: list[VehicleReader] = []
    for p in probes:
        if p.quantity is Quantity.CARBODY_AZ:
            try:
                carbody = carbody_dof(vehicle, p.car)
            except KeyError as err:
                raise CaseError(f"probe '{p.name}': car = {p.car}: {err.args[0]}") from None
            if not p.offset:
                readers.append(_carbody_reader(carbody))
                continue
            pitch = carbody_pitch_dof(vehicle, p.car)
            if pitch is None:
                raise CaseError(
                    f"probe '{p.name}': offset = {p.offset} needs a carbody that pitches; "
                    f"{vehicle.name} has DOFs {vehicle.dof_names}"
                )
            readers.append(_carbody_reader(carbody, pitch, p.offset))
            continue
        try:
            j = vehicle.wheel_index(p.wheel)  # type: ignore[arg-type]
        except (KeyError, ValueError):
            raise CaseError(
                f"probe '{p.name}': wheel = '{p.wheel}' is not a wheel of {vehicle.name}; "
                f"wheels: {list(vehicle.wheel_names)}"
            ) from None
        if p.quantity is Quantity.WHEEL_FORCE:
            readers.append(_force_reader(j))
        elif p.quantity is Quantity.WHEEL_LIFT:
            readers.append(_lift_reader(j))
        else:
            readers.append(_unloading_reader(j, static_loads))
    return readers


class WheelRecords:
    """The vehicle's probes, contact events and iterations over a mixed run.

    Parameters
    ----------
    setup
        The vehicle and its kinematics, or ``None`` (a track on the substructure without a
        vehicle: the iterations are still recorded, all zero).
    probes
        The case's probes.
    n_steps
        The run's number of steps.
    integrator
        The mixed integrator; saved in a checkpoint when it is
        :class:`~fetrack.run.checkpoint.Checkpointable` (its caches decide later steps'
        arithmetic).
    """

    def __init__(
        self,
        setup: VehicleSetup | None,
        probes: Sequence[Probe],
        n_steps: int,
        integrator: object,
    ) -> None:
        self.setup = setup
        self.probes = tuple(p for p in probes if p.quantity in VEHICLE_QUANTITIES)
        self.readers = vehicle_readers(setup.vehicle, self.probes) if setup is not None else []
        self.iterations = np.zeros(n_steps + 1, dtype=np.int64)
        self.events: list[dict[str, object]] = []
        self.monitor = (
            ContactMonitor(setup.vehicle.n_wheels, setup.vehicle.wheel_names)
            if setup is not None
            else None
        )
        self.integrator = integrator if isinstance(integrator, Checkpointable) else None

    @property
    def wheels(self) -> WheelSet | None:
        """The wheels for the envelopes and the plausibility checks (``None``: no vehicle)."""
        if self.setup is None:
            return None
        v = self.setup.vehicle
        loads = np.asarray(v.static_wheel_loads, dtype=np.float64)
        return WheelSet(tuple(v.wheel_names), tuple(self.setup.rails), loads)

    @property
    def probe_names(self) -> tuple[str, ...]:
        """Names of the vehicle probes, in the order of :meth:`values`."""
        return tuple(p.name for p in self.probes)

    def values(self, state: MixedState) -> FloatArray:
        """``(k,)`` the vehicle probes' values in ``state``."""
        return np.array([read(state) for read in self.readers], dtype=np.float64)

    def observe(self, state: MixedState, i: int) -> tuple[FloatArray | None, FloatArray | None]:
        """Count the state of step ``i``; its wheel positions and contact forces (``None``
        without a vehicle)."""
        if i > 0:
            self.iterations[i] = state.iterations
        if self.setup is None or self.monitor is None:
            return None, None
        time = state.time if i > 0 else 0.0
        x = self.setup.wheel_x(time)
        for ev in self.monitor.update(time, state.compression, x):
            if i > 0:  # the initial state only starts the monitor
                self.events.append(
                    {"time_s": ev.time, "wheel": ev.wheel_name, "x_m": ev.x, "kind": ev.kind}
                )
        return x, state.contact_force

    def records(self) -> dict[str, Any]:
        """The running state a checkpoint saves."""
        return {
            "iterations": self.iterations,
            "monitor": self.monitor,
            "events": self.events,
            "integrator": self.integrator,
        }

    def info(self, initial: MixedState, steps_done: int) -> dict[str, Any]:
        """The vehicle's entries of ``summary.json`` (none without a vehicle)."""
        if self.setup is None:
            return {}
        v = self.setup.vehicle
        its = self.iterations[1 : steps_done + 1]
        return {
            "vehicle": v.name,
            "wheel_names": list(v.wheel_names),
            "static_wheel_loads_N": [float(q) for q in v.static_wheel_loads],
            "initial_contact_forces_N": [float(f) for f in initial.contact_force],
            "contact_newton_iterations": {
                "max": int(its.max()) if its.size else 0,
                "mean": float(its.mean()) if its.size else 0.0,
            },
            "contact_events": self.events,
        }


M = TypeVar("M", bound=MixedState)


class MixedIntegrator(Protocol[M]):
    """A mixed integrator: ``step(state) -> state`` advances one ``dt``."""

    def step(self, state: M) -> M: ...


class MixedSystem(SystemBase[M]):
    """A mixed integrator as a :class:`~fetrack.run.system.DynamicSystem` over its states.

    Parameters
    ----------
    grid, initial, probes, probe_zero, self_weight
        As for :class:`~fetrack.run.system.SystemBase` (the probes: track, vehicle, soil and
        interface groups).
    integrator
        The mixed integrator, at ``grid.dt``.
    wheels
        The vehicle's records (also without a vehicle: the iterations).
    snapshot
        The nodal fields of a state (track, and soil on the substructure).
    close
        Releases the integrator's factorisations.
    info
        The system's entries of ``Result.info`` known when it is built.
    """

    checkpoint_kind = "recorded"
    tracks_rails = True

    def __init__(
        self,
        grid: TimeGrid,
        initial: M,
        probes: ProbeColumns[M],
        probe_zero: ProbeZero,
        self_weight: FloatArray | None,
        integrator: MixedIntegrator[M],
        wheels: WheelRecords,
        snapshot: Callable[[M], StateFields] = track_fields,
        close: Callable[[], None] | None = None,
        info: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(grid, initial, probes, probe_zero, self_weight)
        self.integrator = integrator
        self.wheel_records = wheels
        self.wheels = wheels.wheels
        self._snapshot = snapshot
        self._close = close
        self._info = dict(info or {})

    def step(self, state: M, i: int, t: float) -> M:
        """The state of step ``i`` (its clock is the integrator's: ``t`` is not used)."""
        new = self.integrator.step(state)
        if not np.all(np.isfinite(new.track.displacement)):
            raise SolverError("non-finite track displacement")
        return new

    def fields(self, state: M) -> StateFields:
        """The state's nodal vectors."""
        return self._snapshot(state)

    def observe(self, state: M, i: int, t: float) -> Observation:
        """Probes, fields and wheels of the state of step ``i``, recorded at its own time."""
        wheel_x, wheel_force = self.wheel_records.observe(state, i)
        time = state.time if i > 0 else 0.0
        compression = state.compression if wheel_x is not None else None
        return Observation(
            time,
            self.probes.evaluate(state),
            self._snapshot(state),
            wheel_x,
            wheel_force,
            compression,
        )

    def records(self) -> dict[str, Any]:
        """The vehicle's records and the integrator's caches."""
        return self.wheel_records.records()

    def run_info(self, steps_done: int) -> dict[str, Any]:
        """The build's entries, then the vehicle's."""
        return {**self._info, **self.wheel_records.info(self._initial, steps_done)}

    def close(self) -> None:
        """Release the integrator's factorisations."""
        if self._close is not None:
            self._close()
