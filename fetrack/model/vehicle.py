"""The case's vehicle as it runs on the case's track: one preset or a consist of cars.

:func:`build_vehicle` turns ``[vehicle]`` into the multibody model and its wheel–rail contacts:
each car (:meth:`fetrack.case.vehicle.Vehicle.cars`) is its preset with the parameters the case
gives, on two rails with a wheel per rail (and wheelset roll where the preset has it), on one
rail the half vehicle; a car's ``axle_load`` scales it; a consist couples the cars at their
lengths over buffers (:mod:`fetrack.vehicle.consist`). Where the wheels are along the track,
in either direction of travel, is :mod:`fetrack.case.placement`'s.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from fetrack.case import Case
from fetrack.vehicle.base import VehicleModel
from fetrack.vehicle.consist import Car, layout
from fetrack.vehicle.contact import HertzContact

__all__ = ["at_axle_load", "build_vehicle", "carbody_dof", "carbody_pitch_dof"]


def at_axle_load(vehicle: VehicleModel, axle_load: float) -> VehicleModel:
    """``vehicle`` scaled so that its heaviest static axle load is ``axle_load`` (N).

    Masses, suspension stiffness and damping take one factor (the natural frequencies stay);
    each wheel keeps its number of physical contacts. An axle's load is twice its heaviest
    wheel's over that wheel's contacts (``2 F / m``: both rails, or the half vehicle of one
    rail, ``m = 1``; the full planar vehicle, ``m = 2``, one wheel per axle).
    """
    multiplicity = np.asarray(vehicle.contact_multiplicity, dtype=np.float64)
    per_axle = 2.0 * vehicle.static_wheel_loads / multiplicity
    factor = axle_load / float(np.max(per_axle))
    return replace(
        vehicle.scaled(factor, f"{vehicle.name} ({axle_load / 1e3:g} kN axle)"),
        contact_multiplicity=multiplicity,
    )


def build_vehicle(case: Case) -> tuple[VehicleModel, HertzContact]:
    """The case's vehicle (a train with a consist) and its contacts, matched to the number of
    rails: two rails, each wheel on its own; one rail, the half vehicle.

    Returns
    -------
    vehicle, contact
        The model (wheels front to back; a consist's names prefixed ``car1.`` …) and its
        Hertz contacts (``vehicle.hertz_stiffness``, else Zhai's formula for ``tread``).
    """
    spec = case.vehicle
    assert spec is not None
    two_rails = case.rail.count == 2

    def on_track(car: Car, model: VehicleModel) -> VehicleModel:
        # a single-rail model is one rail of the track: the half vehicle runs on it
        placed = model if two_rails else model.scaled(0.5)
        return placed if car.axle_load is None else at_axle_load(placed, car.axle_load)

    vehicle = layout(
        spec.cars(),
        "both" if two_rails else "single",
        consist=spec.consist is not None,
        on_track=on_track,
    )
    contact = HertzContact.for_vehicle(vehicle, spec.tread.value, spec.hertz_stiffness)
    return vehicle, contact


def carbody_dof(vehicle: VehicleModel, car: int | None = None) -> int:
    """Index of the DOF a ``carbody.az`` probe reads: the carbody's bounce of car ``car``
    (from 1, front to back: ``car{car}.carbody.z``) in a consist; ``None``: the leading car.

    Raises
    ------
    KeyError
        The vehicle has no such carbody (the message lists its DOFs).
    """
    names = ("carbody.z", "car1.carbody.z") if car in (None, 1) else (f"car{car}.carbody.z",)
    for name in names:
        if name in vehicle.dof_names:
            return vehicle.dof_index(name)
    raise KeyError(f"{vehicle.name!r} has no {names[-1]}; DOFs are {vehicle.dof_names}")


def carbody_pitch_dof(vehicle: VehicleModel, car: int | None = None) -> int | None:
    """Index of the pitch DOF of the carbody :func:`carbody_dof` reads (``None``: the carbody
    does not pitch, e.g. a sprung mass)."""
    name = vehicle.dof_names[carbody_dof(vehicle, car)].removesuffix(".z") + ".pitch"
    return vehicle.dof_index(name) if name in vehicle.dof_names else None
