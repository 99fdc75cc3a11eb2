"""Checks across the parts of a case, made before anything is built.

:func:`check_references` holds the checks on the case's own data that the schema of one part
cannot make (a probe's wheel against the vehicle's wheels, an envelope's rail against the
rail count, a soil probe's depth against the layer stack); :class:`fetrack.case.Case` calls it
when it is validated, so ``fetrack check``, ``fetrack run`` and every member of a study see
them. :func:`check_files` reads the files a case names (irregularity profiles; the mesh file
is read by the model build) and is called by :func:`fetrack.model.build_model` before any
work, and by ``fetrack check``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from fetrack.case.loads import SOIL_QUANTITIES, WHEEL_QUANTITIES, Quantity
from fetrack.case.substructure import BoundaryType
from fetrack.case.vehicle import Irregularity, IrregularityType
from fetrack.errors import CaseError
from fetrack.fileio import read_input_text

if TYPE_CHECKING:
    from fetrack.case import Case
    from fetrack.vehicle.irregularity import MeasuredProfile

__all__ = ["check_files", "check_references", "read_profile_csv", "vehicle_wheel_names"]

_TOL = 1e-9  # m


def vehicle_wheel_names(case: Case) -> tuple[str, ...]:
    """Names of the wheels of the case's vehicle as it runs on the case's track.

    A two-rail track has ``wheelset1.left``, ``wheelset1.right``...; a single-rail model
    carries the half vehicle, whose wheels are ``wheelset1``, ``wheelset2``...; the cars of a
    consist prefix them with ``car1.``, ``car2.``...
    """
    from fetrack.vehicle.consist import layout
    from fetrack.vehicle.presets import Rails

    spec = case.vehicle
    assert spec is not None
    rails: Rails = "both" if case.rail.count == 2 else "single"
    return layout(spec.cars(), rails, consist=spec.consist is not None).wheel_names


def check_references(case: Case) -> None:
    """Check what one part of the case says about another.

    Raises
    ------
    ValueError
        Naming the field path, its value and what the rest of the case allows (pydantic turns
        it into the case's error).
    """
    _check_envelopes(case)
    _check_wheels(case)
    _check_cars(case)
    _check_soil_depths(case)
    _check_soil_only_boundaries(case)


def _check_envelopes(case: Case) -> None:
    for i, env in enumerate(case.envelopes):
        if env.rail == "right" and case.rail.count == 1:
            raise ValueError(
                f"envelopes[{i}].rail = 'right' but rail.count = 1: a single-rail model has "
                "only the rail 'left'"
            )
        wheel = env.quantity in (Quantity.WHEEL_FORCE, Quantity.WHEEL_LIFT)
        if wheel and case.vehicle is None:
            what = "contact force" if env.quantity is Quantity.WHEEL_FORCE else "separation"
            raise ValueError(
                f"envelopes[{i}].quantity = '{env.quantity.value}' needs a [vehicle] (the "
                f"wheel–rail {what} of its wheels); without one, use 'rail.uz' or 'pad.force'"
            )


def _check_cars(case: Case) -> None:
    if case.vehicle is None:
        return  # a carbody probe without a vehicle is refused with the probe's position checks
    n_cars = len(case.vehicle.cars())
    for i, probe in enumerate(case.probes):
        if probe.car is not None and probe.car > n_cars:
            raise ValueError(
                f"probes[{i}].car = {probe.car}: the vehicle '{case.vehicle.label}' has "
                f"{n_cars} car{'s' if n_cars > 1 else ''}, car = 1 … {n_cars} (front to back)"
            )


def _check_wheels(case: Case) -> None:
    wheeled = [
        (i, p)
        for i, p in enumerate(case.probes)
        if p.wheel is not None and p.quantity in WHEEL_QUANTITIES
    ]
    if not wheeled or case.vehicle is None:
        return  # a wheel probe without a vehicle is refused with the probe's position checks
    names = vehicle_wheel_names(case)
    for i, probe in wheeled:
        if probe.wheel not in names:
            wheel = str(probe.wheel)
            hint = ""
            if case.rail.count == 1 and wheel.endswith((".left", ".right")):
                hint = (
                    " (a single-rail model carries the half vehicle: its wheels have no "
                    "'.left'/'.right')"
                )
            elif case.vehicle.consist is not None and not wheel.startswith("car"):
                hint = " (the wheels of a consist are named by car: 'car1.wheelset1' …)"
            raise ValueError(
                f"probes[{i}].wheel = '{probe.wheel}' is not a wheel of the vehicle "
                f"'{case.vehicle.label}' on this track; wheels: {list(names)}{hint}"
            )


def _check_soil_depths(case: Case) -> None:
    """Soil probes under a track: ``z`` is measured from the top surface at ``(x, y)``."""
    if case.substructure is None or not case.segments:
        return
    segments = case.resolved_segments()
    for i, probe in enumerate(case.probes):
        if probe.quantity not in SOIL_QUANTITIES or probe.z is None or probe.x is None:
            continue
        if probe.z > _TOL:
            raise ValueError(
                f"probes[{i}].z = {probe.z} is above the substructure's top surface: under a "
                "track z is measured from the top surface at (x, y), 0 there and negative "
                "below"
            )
        over = [seg for seg in segments if seg.x0 - _TOL <= probe.x <= seg.x1 + _TOL]
        if over and all(seg.layers is None for seg in over):
            raise ValueError(
                f"probes[{i}].x = {probe.x} lies over segment '{over[0].name}', which has no "
                "substructure under it (a bridge: the [substructure] follows the segments "
                "that are not bridges)"
            )
        depths = [sum(layer.thickness for layer in seg.layers or ()) for seg in over]
        depth = max(depths, default=math.inf)
        if probe.z < -depth - _TOL:
            raise ValueError(
                f"probes[{i}].z = {probe.z} is below the substructure: its layers are {depth:g} "
                f"m thick at x = {probe.x} m, so z must be within [{-depth:g}, 0] m (measured "
                "from the top surface)"
            )


def _check_soil_only_boundaries(case: Case) -> None:
    sub = case.substructure
    if sub is None or case.segments:
        return
    given = {
        f"boundaries.{face}": getattr(sub.boundaries, face) for face in ("sides", "ends", "bottom")
    }
    given |= {f"mesh_boundaries.{name}": kind for name, kind in (sub.mesh_boundaries or {}).items()}
    for field, kind in given.items():
        if kind is BoundaryType.VISCOELASTIC:
            # the springs' distance R is measured from the track's load path; there is none
            raise ValueError(
                f"substructure.{field} = 'viscoelastic' is available under a track only; use "
                "'absorbing' in a soil-only case"
            )


def read_profile_csv(irregularity: Irregularity, index: int) -> MeasuredProfile:
    """The measured profile of a ``csv`` irregularity, every problem an input error.

    Raises
    ------
    CaseError
        ``irregularities[index].file = '...'``: the file is missing, not UTF-8 text, or not
        two columns ``x, z`` with length units, numbers and ``x`` strictly increasing.
    """
    assert irregularity.file is not None
    return read_profile_file(irregularity.file, f"irregularities[{index}].file")


def read_profile_file(file: str, name: str) -> MeasuredProfile:
    """The profile table ``file`` (columns ``x, z`` with units), every problem an input
    error naming the field ``name``.

    Raises
    ------
    CaseError
        ``<name> = '<file>'``: the file is missing, not UTF-8 text, or not two columns
        ``x, z`` with length units, numbers and ``x`` strictly increasing.
    """
    from fetrack.vehicle.irregularity import MeasuredProfile

    field = f"{name} = '{file}'"
    read_input_text(file, "the profile", field=field)
    try:
        return MeasuredProfile.from_csv(file)
    except ValueError as err:
        text = str(err).removeprefix(f"{file}: ")
        text = text.replace("MeasuredProfile.x and .z", "the columns x and z").replace(
            "MeasuredProfile.x", "column x"
        )
        raise CaseError(
            f"{field}: {text} (expected a header 'x [m], z [mm]' and rows of two numbers, x "
            "strictly increasing)"
        ) from None


def check_files(case: Case) -> None:
    """Read every file the case names, as the run will (irregularity profiles).

    Raises
    ------
    CaseError
        Naming the field, the file and what is wrong with it.
    """
    for i, irregularity in enumerate(case.irregularities):
        if irregularity.type is IrregularityType.CSV:
            read_profile_csv(irregularity, i)
    settlement = case.settlement
    if settlement is not None and settlement.file is not None:
        read_profile_file(settlement.file, "settlement.file")
