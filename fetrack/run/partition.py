"""The partitions of a model and the analyses of each: one registry, chosen from the model.

A model's partition decides which integration scheme its DOFs need:

=================== ======================================= ==================================
partition           model                                   dynamic system (scheme)
=================== ======================================= ==================================
``track``           a track (``model.operators``)           :mod:`fetrack.run.track` (Newmark)
``vehicle_track``   a track and a ``[vehicle]``             :mod:`fetrack.run.vehicle_track`
                                                            (Zhai vehicle, Newmark track)
``soil``            a soil-only case (``model.soil``)       :mod:`fetrack.run.soil` (Zhai)
``track_soil``      a track on the 3D substructure          :mod:`fetrack.run.track_soil`
                    (``model.coupled``), with or without a  (Zhai soil and vehicle, Newmark
                    ``[vehicle]``                           track and implicit layers)
``support_contact`` a track with tension-free supports      :mod:`fetrack.run.support_contact`
                    (sleepers that can lift off their       (Zhai vehicle, Newmark track with
                    ballast), with or without a vehicle     an active set of contacts)
``lateral_track``   a track with ``vehicle.lateral = true``  :mod:`fetrack.run.lateral_system`
                    (the 35-DOF car, curves and cant)       (Zhai car, Newmark track)
=================== ======================================= ==================================

:data:`PARTITIONS` holds, per partition, the builder of its dynamic system (a
:class:`~fetrack.run.system.DynamicSystem`, stepped by :func:`fetrack.run.dynamic.run_system`),
its static analysis and its modal analysis (``None``: not implemented). A component that only
adds DOFs and matrices to the track model (a bridge girder with bearings and piers, a discrete
ballast layer) needs no entry: the track partitions integrate whatever ``model.operators``
holds. A new integration scheme adds a partition module and one entry here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from fetrack.model.model import Model
from fetrack.run.coupled import run_coupled_static
from fetrack.run.lateral_system import build_lateral_track_system
from fetrack.run.result import Result
from fetrack.run.soil import build_soil_system, run_soil_static
from fetrack.run.static import run_modal, run_static
from fetrack.run.support_contact import (
    build_support_contact_system,
    has_tension_free_supports,
    run_contact_static,
)
from fetrack.run.system import DynamicSystem
from fetrack.run.track import build_track_system
from fetrack.run.track_soil import build_track_soil_system
from fetrack.run.vehicle_track import build_vehicle_track_system

__all__ = ["PARTITIONS", "Analyses", "Partition", "analyses", "partition_of"]


class Partition(StrEnum):
    """How a model's DOFs are integrated (see the module docstring)."""

    TRACK = "track"
    VEHICLE_TRACK = "vehicle_track"
    SOIL = "soil"
    TRACK_SOIL = "track_soil"
    SUPPORT_CONTACT = "support_contact"
    LATERAL_TRACK = "lateral_track"


@dataclass(frozen=True)
class Analyses:
    """The analyses of one partition.

    Attributes
    ----------
    description
        What the partition is, for messages (``modal analysis of <description>``).
    dynamic
        Builds the dynamic system of a model at its initial state.
    static
        The static analysis.
    modal
        The modal analysis, ``None`` where not implemented.
    """

    description: str
    dynamic: Callable[[Model], DynamicSystem[Any]]
    static: Callable[[Model], Result]
    modal: Callable[[Model], Result] | None = None


def _lateral_static(model: Model) -> Result:
    raise NotImplementedError(
        "analysis.type = 'static' with vehicle.lateral = true: the lateral car's static start "
        "is the first state of a dynamic run (analysis.type = 'dynamic')"
    )


PARTITIONS: dict[Partition, Analyses] = {
    Partition.TRACK: Analyses("a track", build_track_system, run_static, run_modal),
    Partition.VEHICLE_TRACK: Analyses(
        "a vehicle on a track", build_vehicle_track_system, run_static, run_modal
    ),
    Partition.SOIL: Analyses("a soil-only case", build_soil_system, run_soil_static),
    Partition.TRACK_SOIL: Analyses(
        "a track on the 3D substructure", build_track_soil_system, run_coupled_static
    ),
    Partition.SUPPORT_CONTACT: Analyses(
        "a track on tension-free supports",
        build_support_contact_system,
        run_contact_static,
        run_modal,  # linearised about closed contacts
    ),
    Partition.LATERAL_TRACK: Analyses(
        "the lateral car on a track", build_lateral_track_system, _lateral_static
    ),
}
"""The registry: each partition's dynamic system builder and static and modal analyses."""


def partition_of(model: Model) -> Partition:
    """The partition of ``model`` (see the module docstring)."""
    if model.soil is not None:
        return Partition.SOIL
    if model.coupled is not None:
        return Partition.TRACK_SOIL
    if has_tension_free_supports(model):
        return Partition.SUPPORT_CONTACT
    if model.case.vehicle is not None and model.case.vehicle.lateral:
        return Partition.LATERAL_TRACK
    if model.case.vehicle is not None:
        return Partition.VEHICLE_TRACK
    return Partition.TRACK


def analyses(model: Model) -> Analyses:
    """The registered analyses of ``model``'s partition."""
    return PARTITIONS[partition_of(model)]
