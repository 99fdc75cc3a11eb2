"""The vehicle of a case as a run needs it: the multibody model, its Hertz contacts, the
wheels' kinematics and contact rows, the irregularities under the wheels, the static start.

Shared by the partitions with a vehicle (:mod:`fetrack.run.vehicle_track`: on the track;
:mod:`fetrack.run.track_soil`: on the track on the substructure). A run starts from the
static equilibrium of the whole system: the track under its loads (and self-weight, if
``analysis.gravity``) with the vehicle standing at its start
(:func:`fetrack.case.placement.start_position`), static Hertz indentation included
(:func:`vehicle_start`). The vehicle's own weight always acts (it is the load).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fetrack.case import Case, Irregularity, IrregularityType, RailName
from fetrack.case.consistency import read_profile_csv
from fetrack.case.placement import start_position
from fetrack.integrators.mixed import static_vehicle_on_track
from fetrack.model.model import Model
from fetrack.model.vehicle import build_vehicle
from fetrack.run.track_load import track_operators
from fetrack.vehicle.base import RailSide, VehicleModel
from fetrack.vehicle.contact import HertzContact
from fetrack.vehicle.irregularity import (
    CosineDip,
    CosineTransition,
    FRAVerticalPSD,
    GermanVerticalPSD,
    Profile,
    RandomProfile,
    wavelength_band,
)
from fetrack.vehicle.rigid_track import static_equilibrium

__all__ = [
    "VehicleSetup",
    "build_vehicle",
    "contact_matrix",
    "irregularity_function",
    "vehicle_setup",
    "vehicle_start",
]

FloatArray = NDArray[np.float64]


def _profile(irr: Irregularity, index: int, x_range: tuple[float, float]) -> Profile:
    if irr.type is IrregularityType.COSINE_SETTLEMENT:
        return CosineTransition(irr.amplitude, irr.length, irr.x0, irr.rising)  # type: ignore[arg-type]
    if irr.type is IrregularityType.DIP:
        return CosineDip(irr.depth, irr.length, irr.x0)  # type: ignore[arg-type]
    if irr.type is IrregularityType.CSV:
        return read_profile_csv(irr, index)
    spectrum = irr.spectrum or ""
    psd: GermanVerticalPSD | FRAVerticalPSD
    if spectrum.startswith("german"):
        psd = (
            GermanVerticalPSD.low_disturbance()
            if spectrum == "german_low"
            else GermanVerticalPSD.high_disturbance()
        )
    else:
        psd = FRAVerticalPSD(int(spectrum.split("_")[1]))
    lo, hi = wavelength_band(irr.wavelength_min, irr.wavelength_max)
    profile = RandomProfile.from_psd(psd, omega_min=lo, omega_max=hi, seed=irr.seed)
    return profile.tabulate(x_range[0] - 50.0, x_range[1] + 50.0, irr.wavelength_min / 20)


def irregularity_function(case: Case, rails: list[str]) -> Callable[[FloatArray], FloatArray]:
    """``x (w,) -> r (w,)``: the summed irregularities under each wheel (``rails[j]`` is the
    rail of wheel ``j``)."""
    parts: list[tuple[Profile, NDArray[np.bool_]]] = []
    for index, irr in enumerate(case.irregularities):
        mask = np.array([irr.rail is RailName.ALL or irr.rail.value == r for r in rails])
        parts.append((_profile(irr, index, case.x_range), mask))

    def r(x: FloatArray) -> FloatArray:
        out = np.zeros_like(x)
        for profile, mask in parts:
            out = out + np.where(mask, np.asarray(profile(x), dtype=np.float64), 0.0)
        return out

    return r


@dataclass(frozen=True)
class VehicleSetup:
    """Everything a vehicle run needs, built from a model."""

    vehicle: VehicleModel
    contact: HertzContact
    rails: list[str]
    wheel_x: Callable[[float], FloatArray]
    rows: Callable[[FloatArray], tuple[NDArray[np.int64], FloatArray, NDArray[np.bool_]]]
    irregularity: Callable[[FloatArray], FloatArray]


def vehicle_setup(model: Model) -> VehicleSetup:
    """Vehicle, contacts, wheel kinematics and contact rows of a model's case."""
    case = model.case
    spec = case.vehicle
    assert spec is not None
    vehicle, contact = build_vehicle(case)
    side_rail = {RailSide.LEFT: "left", RailSide.RIGHT: "right", RailSide.SINGLE: "left"}
    rails = [side_rail[s] for s in vehicle.wheel_sides]
    x_min, x_max = case.x_range
    offsets = np.asarray(vehicle.wheel_offsets, dtype=np.float64)
    x_start = start_position(case)
    by_rail = {r: np.array([j for j, rr in enumerate(rails) if rr == r]) for r in set(rails)}

    def wheel_x(t: float) -> FloatArray:
        return x_start + spec.direction.sign * (spec.speed * t - offsets)

    def rows(x: FloatArray) -> tuple[NDArray[np.int64], FloatArray, NDArray[np.bool_]]:
        # x (w,) or (k, w) (k steps at once: the compiled step asks for many in one call)
        dofs = np.zeros((*x.shape, 4), dtype=np.int64)
        coef = np.zeros((*x.shape, 4))
        on = (x >= x_min) & (x <= x_max)
        for rail, idx in by_rail.items():
            xr = np.clip(x[..., idx], x_min, x_max)
            interp = model.rail_interpolation(rail, xr.ravel())
            dofs[..., idx, :] = interp.dofs.reshape(*xr.shape, 4)
            coef[..., idx, :] = interp.coefficients.reshape(*xr.shape, 4)
        return dofs, coef, on

    return VehicleSetup(vehicle, contact, rails, wheel_x, rows, irregularity_function(case, rails))


def contact_matrix(
    n: int, dofs: NDArray[np.int64], coef: FloatArray, on: NDArray[np.bool_]
) -> FloatArray:
    """``(n, w)`` the contact points' interpolation columns on the ``n`` track DOFs (zero for
    a wheel off the track), from the rows ``dofs``, ``coef`` ``(w, 4)`` and ``on`` ``(w,)``."""
    out = np.zeros((n, dofs.shape[0]))
    for j in np.flatnonzero(on):
        np.add.at(out[:, j], dofs[j], coef[j])
    return out


def vehicle_start(
    model: Model,
    setup: VehicleSetup,
    track_load: FloatArray,
    solve: Callable[[FloatArray], FloatArray],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Static equilibrium with the vehicle standing at its start position.

    ``solve`` maps track right-hand sides ``(n_t, k)`` to the track displacements of the
    static system (a track stiffness, or the joint track–soil system seen from the track).

    Returns
    -------
    u, q, force
        Track displacements, vehicle displacements, contact forces.
    """
    x0 = setup.wheel_x(0.0)
    dofs, coef, on = setup.rows(x0)
    nt = contact_matrix(track_operators(model).n_dofs, dofs, coef, on)
    r0 = setup.irregularity(x0)
    ug = solve(track_load[:, None])[:, 0]
    rigid = static_equilibrium(
        setup.vehicle, setup.contact, x_ref=float(x0[0]), rail_z=nt.T @ ug + r0
    )
    return static_vehicle_on_track(
        solve, track_load, setup.vehicle, setup.contact, nt, r0, on, rigid.q
    )
