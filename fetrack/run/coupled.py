"""Cases whose track stands on the 3D substructure: their static solve, probes and time step.

The substructure follows the segments' layer stacks (``segments[i].layers``) over the track's
length and ``substructure.width``; each sleeper/slab node is joined to the solid node under it
by the interface of ``substructure.interface``. Static analyses solve track + soil as one
system; dynamic ones (:mod:`fetrack.run.track_soil`) integrate the soil (and the vehicle)
explicitly and the track implicitly (:mod:`fetrack.integrators.mixed_soil`); layers marked
``integration = "implicit"`` join the track's system. The step is bounded by the explicit
soil's stability limit, interface springs and dashpots included.

Gravity (``analysis.gravity``) is staged as the track is built: the substructure first
settles under its own weight alone — the soil and the approach slabs cast into it
(:func:`fetrack.model.static_state.geostatic_state`; a slab's grid weighs its density minus
that of the soil it replaces, :mod:`fetrack.model.embedded_slab`) — a geostatic step that
loads neither the sleepers' interface nor the track (the track is laid and levelled on the
settled substructure); then the track's (rails, pads, sleepers, slab track) and the
vehicle's weights act on the coupled system. The model is linear, so the geostatic field is
a constant: the soil stress probe (``soil.sigma_zz``) adds it (total stress), while every
displacement — rail, sleeper, ``soil.uz``, the VTK frames — is measured from the as-built
state, as an LVDT or a geophone installed on the finished track would see it. Without
staging, the uneven self-weight settlement of neighbouring soil columns (slab vs ballasted
segment, held model ends) would bend the track and pre-stress the interface, even in
tension; and the approach slab's weight (22 kN/m in the reference case, four times the
track's) would settle the rail over it by half a millimetre before any train.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from fetrack.case import (
    QUANTITY_UNITS,
    SOIL_QUANTITIES,
    Material,
    PointLoad,
    ProbeReference,
    Quantity,
)
from fetrack.errors import CaseError
from fetrack.integrators.stability import StableStep, check_time_step
from fetrack.mesh.locate import HexLocator, hex_shape
from fetrack.mesh.solid import SolidMesh
from fetrack.model.coupled import CoupledModel
from fetrack.model.loads import LoadSet
from fetrack.model.model import Model
from fetrack.model.static_state import bilateral_gap
from fetrack.model.substructure import cell_stress
from fetrack.run.probes import make_probes
from fetrack.run.result import Result
from fetrack.run.static import static_result
from fetrack.run.step_bound import coupled_run_bound
from fetrack.run.stress_lines import StressLineTracker
from fetrack.run.time_grid import TimeGrid
from fetrack.run.track_load import track_force
from fetrack.run.traffic import ProbeZero, track_probe_values

FloatArray = NDArray[np.float64]

_STATE_QUANTITIES = (Quantity.INTERFACE_FORCE, *SOIL_QUANTITIES)


StateProbe = Callable[[FloatArray, FloatArray, FloatArray, FloatArray], float]
"""``(u_track (n_t,), u_soil (n_s,), v_soil (n_s,), interface_force (m,)) -> value``."""


StressProbe = Callable[[int, FloatArray], StateProbe]
"""``(cell, natural coordinates (3,)) -> reader`` of ``soil.sigma_zz`` (a nonlinear soil's)."""


def coupled_readers(
    model: Model, soil_offset: FloatArray | None = None, stress: StressProbe | None = None
) -> dict[str, StateProbe]:
    """Readers ``(u_track, u_soil, v_soil, interface_force) -> value`` of the case's soil and
    interface probes, by probe name.

    Under a track, a soil probe's ``z`` is measured from the substructure's top surface at
    ``(x, y)`` (0 by default, negative below). ``interface.force`` is the vertical force
    (compression positive) of the interface pair under the rail at the seat nearest ``x``.
    ``soil_offset`` ``(n_s,)`` (the geostatic settlement) is added to the solid displacement
    from which ``soil.sigma_zz`` is computed (total stress); ``soil.uz`` is, like every
    displacement result, measured from the as-built state. ``stress`` replaces the linear
    ``soil.sigma_zz`` reader (the stored stresses of Mohr–Coulomb cells).
    """
    cm = model.coupled
    assert cm is not None
    mesh = cm.soil_mesh.mesh
    offset = np.zeros(cm.n_soil) if soil_offset is None else np.asarray(soil_offset)
    out: dict[str, StateProbe] = {}
    locator = None
    itf = cm.interface
    for i, probe in enumerate(model.case.probes):
        if probe.quantity not in _STATE_QUANTITIES:
            continue
        what = f"probes[{i}] ('{probe.name}')"
        assert probe.x is not None  # the case refuses a soil or interface probe without x
        if probe.quantity is Quantity.INTERFACE_FORCE:
            line = model.rail(probe.rail)
            seat = int(np.argmin(np.abs(line.seat_x - probe.x)))
            node = int(line.seat_support[seat])
            pair = np.flatnonzero(cm.track_nodes == node)
            if node < 0 or pair.size == 0:
                raise CaseError(
                    f"{what}: no interface under rail '{probe.rail}' at "
                    f"x = {probe.x} m (rigid base there)"
                )
            row = int(np.flatnonzero((itf.pair == pair[0]) & itf.normal)[0])
            out[probe.name] = _interface_reader(row)
            continue
        if locator is None:
            locator = HexLocator(mesh)
        surface = locator.surface(probe.x, probe.y)
        if surface is None:
            raise CaseError(f"{what}: (x, y) = ({probe.x}, {probe.y}) is not over the substructure")
        point = (probe.x, probe.y, surface.z + (probe.z or 0.0))
        found = locator.find(point)
        if found is None:
            where = "above the top surface" if (probe.z or 0.0) > 0.0 else "below the substructure"
            raise CaseError(
                f"{what}: z = {probe.z} m is {where} (z is measured from the top surface at "
                f"(x, y) = ({probe.x}, {probe.y}), z_top = {surface.z:g} m, negative below)"
            )
        cell, xi = found
        if probe.quantity is Quantity.SOIL_SIGMA_ZZ and stress is not None:
            out[probe.name] = stress(cell, xi)
        elif probe.quantity is Quantity.SOIL_SIGMA_ZZ:
            mats = {name: model.case.material(name) for name in mesh.materials}
            out[probe.name] = _stress_reader(mesh, mats, offset, cell, xi)
        else:
            velocity = probe.quantity is Quantity.SOIL_VZ
            out[probe.name] = _nodal_reader(hex_shape(xi)[0], mesh.cells[cell], velocity)
    return out


def _interface_reader(row: int) -> StateProbe:
    def read(ut: FloatArray, us: FloatArray, vs: FloatArray, force: FloatArray) -> float:
        return float(force[row])

    return read


def _stress_reader(
    mesh: SolidMesh,
    materials: Mapping[str, Material],
    offset: FloatArray,
    cell: int,
    xi: FloatArray,
) -> StateProbe:
    def read(ut: FloatArray, us: FloatArray, vs: FloatArray, force: FloatArray) -> float:
        return float(cell_stress(mesh, materials, us + offset, cells=[cell], point=xi)[0, 2])

    return read


def _nodal_reader(weights: FloatArray, nodes: NDArray[np.int64], velocity: bool) -> StateProbe:
    def read(ut: FloatArray, us: FloatArray, vs: FloatArray, force: FloatArray) -> float:
        return float(weights @ (vs if velocity else us)[3 * nodes + 2])

    return read


def _soil_loads(model: Model) -> None:
    if any(isinstance(ld, PointLoad) and ld.on == "soil" for ld in model.case.loads):
        raise NotImplementedError("soil point loads under a track (load the rails instead)")


def track_soil_loads(
    model: Model, cm: CoupledModel
) -> tuple[Callable[[float], FloatArray], FloatArray]:
    """The loads of the coupled system: ``t -> (n_t,)`` on the track
    (:func:`fetrack.run.track_load.track_force`) and the constant ``(n_s,)`` on the soil, N.

    Construction staging: the substructure's self-weight (the soil's and the embedded
    slabs') settles it before the track is laid (geostatic step), so it is not a load of the
    coupled system: the soil's load is zero and the track's weight
    (``CoupledModel.track.gravity``) leaves out the embedded slabs.

    Raises
    ------
    NotImplementedError
        A point load on the soil under a track.
    """
    _soil_loads(model)
    return track_force(model, LoadSet(model)), np.zeros(cm.n_soil)


def geostatic_settlement(model: Model, cm: CoupledModel) -> FloatArray | None:
    """The soil's own settlement when gravity is on and a probe reads the soil stress."""
    wanted = {Quantity.SOIL_SIGMA_ZZ}
    if not model.case.analysis.gravity or not any(p.quantity in wanted for p in model.case.probes):
        return None
    return cm.geostatic_displacement()


def run_coupled_static(model: Model) -> Result:
    """Static equilibrium of track + substructure under the loads (and gravity)."""
    start = _time.perf_counter()
    cm = model.coupled
    assert cm is not None
    _soil_loads(model)
    soil_static = np.zeros(cm.n_soil)
    f_t = LoadSet(model).static_vector()
    if model.case.analysis.gravity:
        f_t = f_t + cm.track.gravity
    u_t, u_s, _ = cm.static_solution(f_t, soil_static)
    sw_values = None
    sw_s = None
    if model.case.analysis.gravity and any(
        p.reference is ProbeReference.TRAFFIC for p in model.case.probes
    ):
        sw_t, sw_s, _ = cm.static_solution(cm.track.gravity, soil_static)
        sw_values = self_weight_values(model, cm, sw_t, sw_s)
    extra = coupled_readers(model, geostatic_settlement(model, cm))
    track_probes = tuple(p for p in model.case.probes if p.name not in extra)
    probes = make_probes(model, track_probes)
    zero = np.zeros_like(u_t)
    itf = cm.interface
    force = itf.stiffness * (itf.soil_side(u_s) - u_t[itf.track_dofs] - bilateral_gap(cm))
    values = dict(zip(probes.names, probes.evaluate(u_t, zero, zero), strict=True))
    values.update({n: read(u_t, u_s, np.zeros_like(u_s), force) for n, read in extra.items()})
    names = tuple(p.name for p in model.case.probes)
    units = tuple(QUANTITY_UNITS[p.quantity] for p in model.case.probes)
    reference = ProbeZero.from_values(model.case, names, sw_values)
    info = {"n_solid_dofs": cm.n_soil, "n_interface_pairs": int(cm.interface.n_pairs)}
    row = np.array([values[n] for n in names])
    result = static_result(model, names, units, row, reference, start, info)
    if not model.case.stress_lines:
        return result
    if sw_s is None and model.case.analysis.gravity:
        sw_s = cm.static_solution(cm.track.gravity, soil_static)[1]
    lines = StressLineTracker(model, sw_s)
    lines.update(u_s)
    return dataclasses.replace(result, stress_lines=lines.envelopes())


def self_weight_values(
    model: Model, cm: CoupledModel, u_track: FloatArray, u_soil: FloatArray
) -> dict[str, float]:
    """Every track, soil and interface probe's value in a static state (the self-weight
    state, :mod:`fetrack.run.traffic`), by probe name."""
    readers = coupled_readers(model, geostatic_settlement(model, cm))
    itf = cm.interface
    force = itf.stiffness * (itf.soil_side(u_soil) - u_track[itf.track_dofs] - bilateral_gap(cm))
    rest = np.zeros_like(u_soil)
    values = track_probe_values(model, u_track, skip=readers)
    values.update({n: read(u_track, u_soil, rest, force) for n, read in readers.items()})
    return values


def coupled_time_step(
    model: Model, track_grid: TimeGrid, bound: StableStep | None = None
) -> tuple[TimeGrid, StableStep]:
    """The track's time grid tightened to the soil's explicit stability bound.

    ``bound``: the soil's :class:`~fetrack.integrators.stability.StableStep` if already known
    (default: the one ``analysis.stable_step`` selects, as a run computes it:
    :func:`fetrack.run.step_bound.coupled_run_bound`)."""
    cm = model.coupled
    assert cm is not None
    a = model.case.analysis
    if bound is None:
        bound = coupled_run_bound(cm, a.stable_step)
    if a.dt == "auto":
        dt = min(track_grid.dt, check_time_step("auto", bound, safety=a.dt_safety))
        reason = (
            track_grid.reason
            if dt == track_grid.dt
            else f"auto: soil stability bound {bound.dt_max:.4g} s x {a.dt_safety}"
        )
    else:
        try:
            dt = check_time_step(float(a.dt), bound)
        except Exception as err:  # StabilityError: report it as an input error
            raise CaseError(f"analysis.dt = {a.dt} s: {err}") from None
        reason = f"given (soil stability bound {bound.dt_max:.4g} s)"
    n_steps = max(1, math.ceil(track_grid.t_end / dt - 1e-9))
    return TimeGrid(dt=dt, n_steps=n_steps, t_end=n_steps * dt, reason=reason), bound
