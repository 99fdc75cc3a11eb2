"""Case parts: the vehicle (one, or a train of cars) and the rail irregularities."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any, Literal, Self

from pydantic import Field, model_validator

from fetrack.case.base import CaseModel, FiniteFloat, NonNegativeFloat, PositiveFloat
from fetrack.case.loads import RailName, _speed_from_kmh
from fetrack.vehicle.consist import Car

#: The longest consist of lateral cars (two 8-car units coupled).
MAX_LATERAL_CARS = 16


class Tread(StrEnum):
    """Wheel tread for Zhai's Hertz constant (``G = 4.57 R^-0.149`` conical,
    ``3.86 R^-0.115`` worn, × 1e-8 m/N^(2/3))."""

    CONICAL = "conical"
    WORN = "worn"


class Direction(StrEnum):
    """Direction of travel along the track."""

    POSITIVE = "+x"  # towards increasing x, from the x_min end
    NEGATIVE = "-x"  # towards decreasing x, from the x_max end

    @property
    def sign(self) -> float:
        """+1 or −1: a wheelset ``d`` metres behind the leading one at ``x_lead`` is at
        ``x_lead − sign d``, and the train advances by ``sign v dt``."""
        return 1.0 if self is Direction.POSITIVE else -1.0


class ConsistCar(CaseModel):
    """One entry of ``vehicle.consist``: ``count`` equal cars of a preset.

    ``gap`` (m, ``>= 0``): the clear distance between a car's front buffers and the rear
    buffers of the car ahead (0: buffers touching; the first car of the train has none ahead).
    ``length_over_buffers`` (m) replaces the preset's
    (:data:`fetrack.vehicle.presets.LENGTHS_OVER_BUFFERS`). ``axle_load`` (N) scales the car as
    ``vehicle.axle_load`` scales a single vehicle. ``parameters`` replaces values of the preset
    (its builder's arguments, SI units, e.g. ``carbody_mass``; see
    :func:`fetrack.vehicle.consist.parameter_names`).
    """

    preset: str
    count: Annotated[int, Field(ge=1)] = 1
    gap: FiniteFloat = 0.0
    length_over_buffers: PositiveFloat | None = None
    axle_load: PositiveFloat | None = None
    parameters: dict[str, FiniteFloat] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _buildable(self) -> Self:
        from fetrack.vehicle.consist import car_length, car_model, parameter_names, wheel_span

        _known(self.preset)
        car = self.car()
        if self.parameters:
            allowed = parameter_names(self.preset)
            unknown = sorted(set(self.parameters) - set(allowed))
            if unknown:
                raise ValueError(
                    f"parameters has no '{unknown[0]}': the parameters of the {self.preset} "
                    f"preset are {list(allowed)}"
                )
            try:
                car_model(car, "both")
            except ValueError as err:
                raise ValueError(f"parameters.{err}") from None
        if self.gap < 0.0:
            raise ValueError(
                f"gap = {self.gap:g} m: the car would overlap the car ahead; gap is the clear "
                "distance between their buffers, >= 0 (0: buffers touching)"
            )
        span = wheel_span(car_model(car, "single"))
        if car_length(car) <= span:
            raise ValueError(
                f"length_over_buffers = {car_length(car):g} m must exceed the {span:g} m from "
                f"the first to the last wheelset of the {self.preset}"
            )
        return self

    def car(self) -> Car:
        """The :class:`fetrack.vehicle.consist.Car` of one of these cars."""
        return Car(
            preset=self.preset,
            gap=self.gap,
            length_over_buffers=self.length_over_buffers,
            axle_load=self.axle_load,
            parameters=tuple(sorted(self.parameters.items())),
        )


class Vehicle(CaseModel):
    """``[vehicle]``: a rigid multibody vehicle, or a train of them, at constant speed.

    ``preset`` names a vehicle of :mod:`fetrack.vehicle.presets` (``OBW10``, ``SS8``, ``209HS``,
    ``KTX``, ``CRH3``); ``consist`` instead lists the cars of a train front to back
    (:class:`ConsistCar`, :mod:`fetrack.vehicle.consist`). ``direction``: ``"+x"`` (default)
    or ``"-x"``, the train runs towards decreasing x. ``x0`` is the position of the leading
    wheelset at t = 0 (the others follow behind it); ``None``: the last wheelset starts 2 m
    inside the end of the track the train enters from
    (:func:`fetrack.case.placement.start_position`). Every wheelset must start and end on the
    track (:func:`fetrack.case.placement.check_placement`). On a two-rail track every wheel runs on
    its rail (wheelset roll included); on a single-rail model the half vehicle (half the
    masses, springs and loads) runs on the one rail. ``hertz_stiffness`` (N/m^1.5) overrides
    Zhai's formula.
    ``axle_load`` (N) scales the preset so that its heaviest static axle load is this value:
    masses, suspension stiffness and damping by the same factor (the vehicle's natural
    frequencies stay), one wheel–rail contact per wheel as before (for the axle-load studies
    of seed 004, 180–250 kN); in a consist each car has its own.
    ``lateral = true`` runs the 35-DOF lateral car instead (issue 18,
    :mod:`fetrack.run.lateral_system`): preset ``CRH3`` only, on a two-rail track, travelling
    towards +x; the curves of ``[[alignment]]`` act on it (curvature and cant).
    ``lateral_cars`` (with ``lateral = true``): the number of such cars in a row joined by
    tight-lock couplers and inter-vehicle dampers (:mod:`fetrack.vehicle.lateral_consist`;
    seed 002 runs 8), all coupled to the flexible track
    (:mod:`fetrack.run.lateral_consist_track`).
    """

    preset: str | None = None
    consist: tuple[ConsistCar, ...] | None = None
    speed: PositiveFloat
    direction: Direction = Direction.POSITIVE
    x0: FiniteFloat | None = None
    hertz_stiffness: PositiveFloat | None = None
    tread: Tread = Tread.CONICAL
    axle_load: PositiveFloat | None = None
    lateral: bool = False
    lateral_cars: int = 1

    @model_validator(mode="before")
    @classmethod
    def _kmh(cls, data: Any) -> Any:
        return _speed_from_kmh(data)

    @model_validator(mode="after")
    def _one_vehicle(self) -> Self:
        if self.preset is not None:
            _known(self.preset)
        example = "[{preset = 'SS8'}, {preset = '209HS', count = 3}]"
        if self.preset is None and self.consist is None:
            raise ValueError(
                "preset or consist is required: preset names one vehicle, consist lists the "
                f"cars of a train (e.g. consist = {example})"
            )
        if self.preset is not None and self.consist is not None:
            raise ValueError(
                f"preset = '{self.preset}' and consist exclude each other: give one vehicle "
                f"or a train (add the {self.preset} to the consist)"
            )
        if not 1 <= self.lateral_cars <= MAX_LATERAL_CARS:
            raise ValueError(
                f"vehicle.lateral_cars = {self.lateral_cars!r}: the number of lateral cars "
                f"must be in [1, {MAX_LATERAL_CARS}]"
            )
        if self.lateral_cars != 1 and not self.lateral:
            raise ValueError(
                f"vehicle.lateral_cars = {self.lateral_cars} needs vehicle.lateral = true (a "
                "train of vertical-model cars is given by vehicle.consist)"
            )
        if self.lateral:
            bad = (
                ("preset", self.preset, self.preset is None or self.preset.upper() != "CRH3"),
                ("consist", self.consist, self.consist is not None),
                ("axle_load", self.axle_load, self.axle_load is not None),
                ("direction", self.direction, self.direction is not Direction.POSITIVE),
                ("hertz_stiffness", self.hertz_stiffness, self.hertz_stiffness is not None),
            )
            for name, value, wrong in bad:
                if wrong:
                    raise ValueError(
                        f"vehicle.{name} = {value!r} with lateral = true: the lateral car is "
                        "the preset 'CRH3' alone, towards '+x', its Hertz constant from the "
                        "wheel and rail profiles"
                    )
        if self.consist is not None and not self.consist:
            raise ValueError("consist = []: a train needs at least one car")
        if self.consist is not None and self.axle_load is not None:
            raise ValueError(
                f"axle_load = {self.axle_load:g} N applies to a single preset: in a consist "
                "give each car its own (vehicle.consist[i].axle_load)"
            )
        return self

    def cars(self) -> tuple[Car, ...]:
        """The cars front to back (a consist's entries repeated ``count`` times; one car for a
        ``preset``)."""
        if self.consist is None:
            assert self.preset is not None
            return (Car(preset=self.preset, axle_load=self.axle_load),)
        return tuple(entry.car() for entry in self.consist for _ in range(entry.count))

    @property
    def label(self) -> str:
        """``"SS8"`` or ``"SS8 + 3 × 209HS"``: the vehicle in messages."""
        if self.consist is None:
            return str(self.preset)
        return " + ".join(
            e.preset if e.count == 1 else f"{e.count} × {e.preset}" for e in self.consist
        )


def _known(preset: str) -> None:
    from fetrack.vehicle.presets import PRESETS, preset_key

    try:
        preset_key(preset)
    except ValueError:
        raise ValueError(
            f"preset = '{preset}' is not a known vehicle; presets: {sorted(PRESETS)}"
        ) from None


class IrregularityType(StrEnum):
    """Shape of a rail vertical profile."""

    COSINE_SETTLEMENT = "cosine_settlement"  # r = A/2 (cos(π(x − x0)/L) − 1), −A beyond
    DIP = "dip"  # r = −(D/2)(1 − cos(2π(x − x0)/L)) on [x0, x0 + L]
    RANDOM = "random"  # a random profile from a PSD
    CSV = "csv"  # measured (x, z) columns


class Irregularity(CaseModel):
    """``[[irregularities]]``: a rail vertical profile ``r(x)`` (m, positive = bump); several
    add up.

    - ``cosine_settlement``: ``amplitude`` (A, m), ``length`` (L, m), ``x0``; ``rising = true``
      mirrors it (settled before x0).
    - ``dip``: ``depth`` (m, negative for a bump), ``length``, ``x0``.
    - ``random``: ``spectrum`` (``german_low``, ``german_high``, ``fra_1`` … ``fra_6``),
      ``wavelength_min``/``wavelength_max`` (m), ``seed``.
    - ``csv``: ``file`` with columns ``x`` and ``z`` and their units in the header (path
      relative to the working folder, or absolute); read and checked before the model is
      built, :func:`fetrack.case.consistency.check_files`.
    """

    type: IrregularityType
    rail: RailName = RailName.ALL
    x0: FiniteFloat = 0.0
    amplitude: NonNegativeFloat | None = None
    depth: FiniteFloat | None = None
    length: PositiveFloat | None = None
    rising: bool = False
    spectrum: (
        Literal["german_low", "german_high", "fra_1", "fra_2", "fra_3", "fra_4", "fra_5", "fra_6"]
        | None
    ) = None
    wavelength_min: PositiveFloat = 1.0
    wavelength_max: PositiveFloat = 50.0
    seed: Annotated[int, Field(ge=0)] = 0
    file: str | None = None

    @model_validator(mode="after")
    def _fields(self) -> Self:
        need = {
            IrregularityType.COSINE_SETTLEMENT: ("amplitude", "length"),
            IrregularityType.DIP: ("depth", "length"),
            IrregularityType.RANDOM: ("spectrum",),
            IrregularityType.CSV: ("file",),
        }[self.type]
        missing = [name for name in need if getattr(self, name) is None]
        if missing:
            raise ValueError(f"type = '{self.type.value}' needs {', '.join(missing)}")
        if self.wavelength_max <= self.wavelength_min:
            raise ValueError(
                f"wavelength_max = {self.wavelength_max} must exceed wavelength_min = "
                f"{self.wavelength_min}"
            )
        return self
