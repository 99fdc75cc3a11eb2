"""Case parts: loads and probes."""

from __future__ import annotations

from enum import StrEnum
from itertools import pairwise
from typing import Annotated, Any, Literal, Self

import numpy as np
from pydantic import Field, model_validator

from fetrack.case.base import CaseModel, FiniteFloat, NonNegativeFloat, PositiveFloat

KMH = 1.0 / 3.6
"""One km/h in m/s."""


class RailName(StrEnum):
    """Which main rail: ``left`` is at +gauge/2 (left of the direction of travel, +x),
    ``right`` at −gauge/2; a single-rail model has only ``left`` (at y = 0). ``all`` applies
    a load to every main rail."""

    LEFT = "left"
    RIGHT = "right"
    ALL = "all"


def _speed_from_kmh(data: Any) -> Any:
    if isinstance(data, dict) and "speed_kmh" in data:
        data = dict(data)
        if "speed" in data:
            raise ValueError("give speed (m/s) or speed_kmh, not both")
        kmh = data.pop("speed_kmh")
        if not isinstance(kmh, int | float) or isinstance(kmh, bool):
            raise ValueError(f"speed_kmh = {kmh!r} must be a number")
        data["speed"] = float(kmh) * KMH
    return data


class PointLoad(CaseModel):
    """A vertical force at ``x`` (``force`` in N, z up: a wheel load is negative).

    ``on = "rail"`` (default): on the rail(s) named by ``rail``; ``on = "soil"``: on the top
    surface of the substructure at ``(x, y)``, spread to the nodes of the surface face that
    contains the point by its bilinear shape functions.

    Time dependence (dynamic analyses): ``history`` is a table of ``[time, factor]`` rows,
    linearly interpolated and held constant outside it; ``frequency`` (Hz) makes the force
    ``force · sin(2π f t + phase)``. Neither: constant.
    """

    type: Literal["point"] = "point"
    on: Literal["rail", "soil"] = "rail"
    x: FiniteFloat
    y: FiniteFloat = 0.0
    force: FiniteFloat
    rail: RailName = RailName.ALL
    history: tuple[tuple[FiniteFloat, FiniteFloat], ...] | None = None
    frequency: PositiveFloat | None = None
    phase: FiniteFloat = 0.0

    def factor(self, t: float) -> float:
        """Time law at ``t`` (s): the ``history`` factor, ``sin(2π f t + phase)``, or 1."""
        if self.history is not None:
            times = [row[0] for row in self.history]
            values = [row[1] for row in self.history]
            return float(np.interp(t, times, values))
        if self.frequency is not None:
            return float(np.sin(2 * np.pi * self.frequency * t + self.phase))
        return 1.0

    @model_validator(mode="after")
    def _one_time_law(self) -> Self:
        if self.history is not None and self.frequency is not None:
            raise ValueError("give history or frequency, not both")
        if self.history is not None:
            times = [row[0] for row in self.history]
            if len(times) < 1 or any(b <= a for a, b in pairwise(times)):
                raise ValueError("history times must be strictly increasing")
        return self


class MovingLoad(CaseModel):
    """A constant force moving along the rails: ``x(t) = x0 + speed (t − t0)`` for ``t ≥ t0``.

    ``speed`` in m/s (``speed_kmh`` accepted). The load acts while it is on the rails.
    """

    type: Literal["moving"] = "moving"
    x0: FiniteFloat
    speed: PositiveFloat
    force: FiniteFloat
    rail: RailName = RailName.ALL
    t0: NonNegativeFloat = 0.0

    @model_validator(mode="before")
    @classmethod
    def _kmh(cls, data: Any) -> Any:
        return _speed_from_kmh(data)


Load = Annotated[PointLoad | MovingLoad, Field(discriminator="type")]


class Quantity(StrEnum):
    """What a probe records (SI units)."""

    RAIL_UZ = "rail.uz"  # rail vertical displacement, m (up positive)
    RAIL_VZ = "rail.vz"  # rail vertical velocity, m/s
    RAIL_AZ = "rail.az"  # rail vertical acceleration, m/s²
    PAD_FORCE = "pad.force"  # vertical railpad force at the seat nearest x, N (compression > 0)
    SLEEPER_UZ = "sleeper.uz"  # vertical displacement of the sleeper/slab node under the rail, m
    SOIL_UZ = "soil.uz"  # vertical displacement in the substructure at (x, y, z), m
    SOIL_VZ = "soil.vz"  # vertical velocity in the substructure, m/s
    SOIL_SIGMA_ZZ = "soil.sigma_zz"  # vertical stress of the cell containing (x, y, z), Pa
    WHEEL_FORCE = "wheel.force"  # wheel–rail contact force of a wheel, N (compression > 0)
    WHEEL_UNLOADING = "wheel.unloading"  # ΔQ/Q = (Q_static − F)/Q_static of a wheel, -
    CARBODY_AZ = "carbody.az"  # vertical acceleration of the carbody centre, m/s²
    INTERFACE_FORCE = "interface.force"  # track–substructure force under the rail, N (compr. > 0)
    BALLAST_UZ = "ballast.uz"  # vertical displacement of the ballast block under the seat, m
    SUBGRADE_FORCE = "subgrade.force"  # subgrade spring force under the block, N (compr. > 0)
    SUBGRADE_STRESS = "subgrade.stress"  # that force over the block's bearing area, Pa
    SLEEPER_AZ = "sleeper.az"  # vertical acceleration of the sleeper/slab node under the rail, m/s²
    BALLAST_AZ = "ballast.az"  # vertical acceleration of the ballast block under the seat, m/s²
    WHEEL_LIFT = "wheel.lift"  # wheel–rail separation of a wheel, max(0, −δ), m
    DECK_UZ = "deck.uz"  # vertical displacement of the bridge girder at x, m (up positive)
    DECK_VZ = "deck.vz"  # vertical velocity of the bridge girder at x, m/s
    DECK_AZ = "deck.az"  # vertical acceleration of the bridge girder at x, m/s²


QUANTITY_UNITS: dict[Quantity, str] = {
    Quantity.RAIL_UZ: "m",
    Quantity.RAIL_VZ: "m/s",
    Quantity.RAIL_AZ: "m/s2",
    Quantity.PAD_FORCE: "N",
    Quantity.SLEEPER_UZ: "m",
    Quantity.SOIL_UZ: "m",
    Quantity.SOIL_VZ: "m/s",
    Quantity.SOIL_SIGMA_ZZ: "Pa",
    Quantity.WHEEL_FORCE: "N",
    Quantity.WHEEL_UNLOADING: "-",
    Quantity.CARBODY_AZ: "m/s2",
    Quantity.INTERFACE_FORCE: "N",
    Quantity.BALLAST_UZ: "m",
    Quantity.SUBGRADE_FORCE: "N",
    Quantity.SUBGRADE_STRESS: "Pa",
    Quantity.SLEEPER_AZ: "m/s2",
    Quantity.BALLAST_AZ: "m/s2",
    Quantity.WHEEL_LIFT: "m",
    Quantity.DECK_UZ: "m",
    Quantity.DECK_VZ: "m/s",
    Quantity.DECK_AZ: "m/s2",
}

VEHICLE_QUANTITIES = frozenset(
    {Quantity.WHEEL_FORCE, Quantity.WHEEL_UNLOADING, Quantity.WHEEL_LIFT, Quantity.CARBODY_AZ}
)

WHEEL_QUANTITIES = frozenset({Quantity.WHEEL_FORCE, Quantity.WHEEL_UNLOADING, Quantity.WHEEL_LIFT})
"""Vehicle quantities of one wheel (a probe names its ``wheel``)."""

SOIL_QUANTITIES = frozenset({Quantity.SOIL_UZ, Quantity.SOIL_VZ, Quantity.SOIL_SIGMA_ZZ})


class ProbeReference(StrEnum):
    """The zero of a probe (:mod:`fetrack.run.traffic`)."""

    ABSOLUTE = "absolute"  # the solved state, self-weight included
    TRAFFIC = "traffic"  # minus the self-weight state: what a sensor zeroed before the train reads


class Probe(CaseModel):
    """``[[probes]]``: a quantity recorded at a position (every step of a dynamic run).

    Track quantities use ``x`` and ``rail``; soil quantities use ``(x, y, z)`` with ``z``
    defaulting to the top surface; wheel quantities name a ``wheel`` of the vehicle;
    ``carbody.az`` reads the carbody of car ``car`` of a consist (from 1, front to back;
    default 1, the leading car) at the point ``offset`` m ahead of its centre (default 0, the
    centre; e.g. the bogie half distance: above the front bogie), ``z̈ − offset · θ̈_pitch``.
    ``reference``: ``absolute`` (default, self-weight included) or ``traffic`` (relative to
    the self-weight state, as the envelopes), see :mod:`fetrack.run.traffic`.
    """

    name: Annotated[str, Field(min_length=1, pattern=r"^[^,\n\r]+$")]
    quantity: Quantity
    x: FiniteFloat | None = None
    rail: Literal["left", "right"] = "left"
    y: FiniteFloat = 0.0
    z: FiniteFloat | None = None
    wheel: str | None = None
    car: Annotated[int, Field(ge=1)] | None = None
    offset: FiniteFloat | None = None
    reference: ProbeReference = ProbeReference.ABSOLUTE

    @model_validator(mode="after")
    def _position(self) -> Self:
        on_vehicle = self.quantity in VEHICLE_QUANTITIES
        if self.x is None and not on_vehicle:
            raise ValueError(f"quantity '{self.quantity.value}' needs x (m)")
        if self.car is not None and self.quantity is not Quantity.CARBODY_AZ:
            raise ValueError(
                f"car = {self.car} is only used by 'carbody.az', not by '{self.quantity.value}'"
            )
        if self.offset is not None and self.quantity is not Quantity.CARBODY_AZ:
            raise ValueError(
                f"offset = {self.offset} is only used by 'carbody.az' (m ahead of the carbody "
                f"centre), not by '{self.quantity.value}'"
            )
        if self.wheel is None and self.quantity in WHEEL_QUANTITIES:
            raise ValueError(
                f"quantity '{self.quantity.value}' needs wheel (a wheel name of "
                "the vehicle, e.g. 'wheelset1.left')"
            )
        if self.z is not None and self.quantity not in SOIL_QUANTITIES:
            raise ValueError(f"z is only used by soil probes, not by '{self.quantity.value}'")
        return self


ENVELOPE_QUANTITIES = (
    Quantity.RAIL_UZ,
    Quantity.RAIL_AZ,
    Quantity.PAD_FORCE,
    Quantity.SLEEPER_AZ,
    Quantity.BALLAST_AZ,
    Quantity.SUBGRADE_STRESS,
    Quantity.WHEEL_FORCE,
    Quantity.WHEEL_LIFT,
)
"""The quantities an ``[[envelopes]]`` entry can follow along x."""


class Envelope(CaseModel):
    """``[[envelopes]]``: the extreme of a quantity at every rail node or seat along x over a
    run.

    At the rail nodes: ``rail.uz`` (m), ``rail.az`` (m/s²). At the rail seats: ``pad.force``
    (N), ``sleeper.az`` (m/s², the sleeper or slab node under the seat), ``ballast.az`` (m/s²)
    and ``subgrade.stress`` (Pa) of the ballast blocks (``[segments.ballast]``; seats on
    other supports are NaN). Per wheel (needs a ``[vehicle]``): ``wheel.force`` (N) and
    ``wheel.lift`` (m), the values of the wheels running on ``rail``, binned onto the rail
    nodes they pass.
    """

    quantity: Literal[
        Quantity.RAIL_UZ,
        Quantity.RAIL_AZ,
        Quantity.PAD_FORCE,
        Quantity.SLEEPER_AZ,
        Quantity.BALLAST_AZ,
        Quantity.SUBGRADE_STRESS,
        Quantity.WHEEL_FORCE,
        Quantity.WHEEL_LIFT,
    ]
    rail: Literal["left", "right"] = "left"


class VtkField(StrEnum):
    """A nodal field of the VTK time series (3 components per node)."""

    U = "u"  # displacement, m
    V = "v"  # velocity, m/s
    A = "a"  # acceleration, m/s²


class VtkOutput(CaseModel):
    """``output.vtk``: a ParaView time series (``model.pvd`` + ``.vtu`` frames) of a dynamic run.

    ``every``: simulated time between frames, s (a frame at t = 0 and at the step nearest each
    multiple of ``every``); ``fields``: the nodal fields written.
    """

    every: PositiveFloat
    fields: tuple[VtkField, ...] = (VtkField.U, VtkField.V)

    @model_validator(mode="after")
    def _fields(self) -> Self:
        if not self.fields:
            raise ValueError("fields must name at least one of 'u', 'v', 'a'")
        if len(set(self.fields)) != len(self.fields):
            raise ValueError("fields must not repeat a field")
        return self


class Output(CaseModel):
    """``[output]``: where results go and what is written besides probes and the summary.

    ``vtk``: the VTK time series (off by default); ``picture``: ``deformed.png``, the deformed
    model at the step of peak downward rail displacement (dynamic runs); ``checkpoint_every``:
    wall-clock seconds between checkpoints of a dynamic run (``checkpoint.npz``, for
    ``fetrack run --resume``).
    """

    directory: str | None = None
    plots: bool = True
    vtk: VtkOutput | None = None
    picture: bool = True
    checkpoint_every: PositiveFloat = 300.0
