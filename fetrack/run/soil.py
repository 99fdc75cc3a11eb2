"""The soil alone (a soil-only case): its static solve and its dynamic system.

Dynamic runs (:class:`SoilSystem`, stepped by :func:`fetrack.run.dynamic.run_system`) use
Zhai's explicit scheme with the lumped mass; the time step is checked against the computed
stability bound (Rayleigh damping and boundary dashpots included): ``dt = "auto"`` takes
``dt_safety ×`` the bound, a given step above it is refused with the bound in the message. The
run starts from the static equilibrium under gravity (if asked) and the loads at t = 0, with
absorbing faces held; their static reactions are kept as constant forces, so the dynamic run
starts in equilibrium.

With a ``mohr_coulomb`` material (:mod:`fetrack.model.plasticity`) the step's operator is the
nonlinear one (committed once per step) while the stability bound keeps the elastic operator;
with gravity the run starts from the geostatic stresses at ``u = 0`` instead of the static
solve, and ``run_info`` reports the plastic work, the largest equivalent plastic strain and the
number of yielded cells.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fetrack.case import InitialState, ProbeReference, Quantity
from fetrack.errors import CaseError, StabilityError
from fetrack.integrators.operators import LinearOperator
from fetrack.integrators.stability import StableStep, check_time_step, stable_time_step
from fetrack.integrators.zhai import CsrOperator, Zhai, ZhaiState
from fetrack.kernels import make_stiffness_operator
from fetrack.model.model import Model
from fetrack.model.plasticity import (
    PlasticSoil,
    build_plastic_soil,
    has_plastic,
    layered_geostatic_stress,
    refuse_mohr_coulomb,
)
from fetrack.model.soil import SoilModel, make_soil_probes, soil_load_vector
from fetrack.model.substructure import solve_static
from fetrack.run.output import StateFields
from fetrack.run.result import Result
from fetrack.run.static import static_result
from fetrack.run.step_bound import soil_run_bound
from fetrack.run.stress_lines import StressLineTracker
from fetrack.run.system import Observation, ProbeColumns, SystemBase, WheelSet
from fetrack.run.time_grid import TimeGrid
from fetrack.run.traffic import ProbeZero

__all__ = [
    "SoilSystem",
    "SoilTimeGrid",
    "build_soil_system",
    "run_soil_static",
    "soil_stable_step",
    "soil_time_grid",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SoilTimeGrid:
    """Time step of a soil run with its stability bound."""

    dt: float
    n_steps: int
    t_end: float
    bound: StableStep
    reason: str


def _static_force(soil: SoilModel, t: float | None) -> NDArray[np.float64]:
    f = soil_load_vector(soil, t)
    if soil.case.analysis.gravity:
        f = f + soil.gravity
    return f


def _stiffness_operator(soil: SoilModel) -> LinearOperator:
    u = soil.unique
    return make_stiffness_operator(soil.mesh.cells, soil.mesh.n_nodes, u.stiffness, u.index)


def soil_stable_step(
    soil: SoilModel, stiffness_op: LinearOperator | None = None, max_iter: int = 20_000
) -> StableStep:
    """The stability bound a dynamic soil run computes (power iteration, ``max_iter`` limit;
    a converged estimate does not depend on the limit)."""
    op = stiffness_op if stiffness_op is not None else _stiffness_operator(soil)
    return stable_time_step(
        soil.mass, op, CsrOperator(soil.damping), constrained=soil.fixed_dynamic, max_iter=max_iter
    )


def soil_time_grid(
    soil: SoilModel, stiffness_op: LinearOperator | None = None, bound: StableStep | None = None
) -> SoilTimeGrid:
    """Stable time step and number of steps of a dynamic soil run (``bound``: the stability
    bound if already known; default the one ``analysis.stable_step`` selects: the
    element-by-element bound, or :func:`soil_stable_step`)."""
    a = soil.case.analysis
    if a.t_end is None or a.t_end == "auto":
        raise CaseError(
            "analysis.t_end must be a time in s for a soil-only dynamic run "
            "('auto' follows moving loads, and a soil case has none)"
        )
    if bound is None:
        bound = soil_run_bound(soil, a.stable_step) or soil_stable_step(soil, stiffness_op)
    try:
        dt = check_time_step(a.dt, bound, safety=a.dt_safety)
    except StabilityError as err:
        raise CaseError(f"analysis.dt = {a.dt} s: {err}") from None
    n_steps = max(1, math.ceil(a.t_end / dt - 1e-9))
    reason = (
        f"auto: dt_safety {a.dt_safety} × stability bound {bound.dt_max:.4g} s"
        if a.dt == "auto"
        else f"given (stability bound {bound.dt_max:.4g} s)"
    )
    return SoilTimeGrid(dt=dt, n_steps=n_steps, t_end=n_steps * dt, bound=bound, reason=reason)


def _reference(model: Model, names: tuple[str, ...]) -> ProbeZero:
    """The probes' zero (:mod:`fetrack.run.traffic`): the self-weight state is solved when a
    traffic probe needs it (a static solve of the block under gravity alone)."""
    soil = model.soil
    assert soil is not None
    case = model.case
    values = None
    if case.analysis.gravity and any(p.reference is ProbeReference.TRAFFIC for p in case.probes):
        u = solve_static(soil.stiffness, soil.gravity, soil.fixed_static)
        probes = make_soil_probes(soil)
        values = dict(
            zip(probes.names, map(float, probes.evaluate(u, np.zeros_like(u))), strict=True)
        )
    return ProbeZero.from_values(case, names, values)


def run_soil_static(model: Model) -> Result:
    """Static solve of a soil-only case (absorbing faces held)."""
    start = _time.perf_counter()
    soil = model.soil
    assert soil is not None
    refuse_mohr_coulomb(soil.materials, "static analysis of the substructure")
    u = solve_static(soil.stiffness, _static_force(soil, None), soil.fixed_static)
    probes = make_soil_probes(soil)
    reference = _reference(model, probes.names)
    values = probes.evaluate(u, np.zeros_like(u))
    info = {"n_cells": soil.mesh.n_cells}
    result = static_result(model, probes.names, probes.units, values, reference, start, info)
    if not model.case.stress_lines:
        return result
    # no track, so no self-weight state before a load: the stresses of the loads (and of
    # the soil's own weight with analysis.gravity)
    lines = StressLineTracker(model)
    lines.update(u)
    return dataclasses.replace(result, stress_lines=lines.envelopes())


class SoilSystem(SystemBase[ZhaiState]):
    """The soil alone, integrated with Zhai's explicit scheme (a
    :class:`~fetrack.run.system.DynamicSystem` over
    :class:`~fetrack.integrators.zhai.ZhaiState`; no rails: no envelopes, frames or
    checkpoints).

    Parameters
    ----------
    model
        The soil-only model.
    grid, bound
        The time grid and the stability bound it was taken from.
    integrator
        Zhai's integrator of the soil at ``grid.dt``.
    initial
        The state at t = 0.
    reactions
        ``(n_s,)`` the static reactions of the absorbing faces, kept as constant forces, N.
    plastic
        The Mohr–Coulomb operator's bookkeeping (``None``: a linear soil).
    """

    checkpoint_kind: str | None = None
    tracks_rails = False
    wheels: WheelSet | None = None

    def __init__(
        self,
        model: Model,
        grid: TimeGrid,
        bound: StableStep,
        integrator: Zhai,
        initial: ZhaiState,
        reactions: FloatArray,
        plastic: PlasticSoil | None = None,
    ) -> None:
        soil = model.soil
        assert soil is not None
        probes = make_soil_probes(soil)
        # with Mohr–Coulomb cells σzz is the stored stress (initial + plastic), not D B u
        plastic_set = set() if plastic is None else set(plastic.plastic_cells.tolist())
        stress_probes = [i for i, kind in enumerate(probes.kinds) if kind is Quantity.SOIL_SIGMA_ZZ]

        def read(state: ZhaiState) -> FloatArray:
            out = probes.evaluate(state.u, state.v)
            if plastic is not None:
                for i in stress_probes:
                    cell, nat = probes.cells[i], probes.natural[i]
                    stored = plastic.point_stress(cell, nat)[2]
                    linear = 0.0 if cell in plastic_set else out[i]
                    out[i] = linear + stored
            return out

        columns = ProbeColumns.single(probes.names, probes.units, read)
        if plastic is None:
            zero = _reference(model, probes.names)
        else:
            # the self-weight state of a Mohr–Coulomb run is its start: u = 0, geostatic stress
            at_start = dict(zip(probes.names, map(float, read(initial)), strict=True))
            zero = ProbeZero.from_values(model.case, probes.names, at_start)
        super().__init__(grid, initial, columns, zero, None)
        self.soil = soil
        self.bound = bound
        self.integrator = integrator
        self.reactions = reactions
        self.plastic = plastic
        self._no_track = np.zeros(0)

    def step(self, state: ZhaiState, i: int, t: float) -> ZhaiState:
        """The state at ``t = i dt`` (s); Zhai's scheme raises on a blow-up."""
        return self.integrator.step(state, _static_force(self.soil, t) + self.reactions)

    def fields(self, state: ZhaiState) -> StateFields:
        """The soil's nodal vectors (no track)."""
        none = self._no_track
        return StateFields(state.time, none, none, none, state.u, state.v, state.a)

    def observe(self, state: ZhaiState, i: int, t: float) -> Observation:
        """Probes and fields of the state of step ``i``, at the grid time ``t``."""
        none = self._no_track
        fields = StateFields(t, none, none, none, state.u, state.v, state.a)
        return Observation(t, self.probes.evaluate(state), fields)

    def run_info(self, steps_done: int) -> dict[str, Any]:
        """The stability bound and the mesh size."""
        info: dict[str, Any] = {
            "stable_dt_s": self.bound.dt_max,
            "n_cells": self.soil.mesh.n_cells,
        }
        if self.plastic is not None:
            info["mohr_coulomb"] = self.plastic.summary()
        return info


def _plastic_soil(model: Model) -> PlasticSoil:
    """The nonlinear operator of a soil with Mohr–Coulomb cells, from its initial stresses."""
    soil = model.soil
    assert soil is not None
    case = model.case
    where = "substructure (model = 'mohr_coulomb')"
    stress = None
    if case.analysis.gravity:
        sub = case.substructure
        if not soil.structured or sub is None or sub.layers is None:
            raise NotImplementedError(
                f"{where}: the geostatic initial stress is built for the generated layered "
                "block only, not for a mesh read from substructure.mesh; set "
                "analysis.gravity = false or use substructure.layers"
            )
        stress = layered_geostatic_stress(soil.mesh, soil.materials, sub.layers)
    return build_plastic_soil(soil.mesh, soil.materials, soil.unique, stress)


def build_soil_system(model: Model) -> SoilSystem:
    """The soil-only system of ``model`` at its initial state (see the module docstring)."""
    soil = model.soil
    assert soil is not None
    a = model.case.analysis
    op = _stiffness_operator(soil)
    soil_grid = soil_time_grid(soil, op)
    grid = TimeGrid(soil_grid.dt, soil_grid.n_steps, soil_grid.t_end, soil_grid.reason)
    n = soil.n_dofs
    f0 = _static_force(soil, 0.0)
    u0 = np.zeros(n)
    reactions = np.zeros(n)
    if has_plastic(soil.materials):
        return _build_plastic_system(model, grid, soil_grid.bound, f0)
    if a.initial_state == InitialState.STATIC and np.any(f0):
        u0 = solve_static(soil.stiffness, f0, soil.fixed_static)
        held = np.setdiff1d(soil.fixed_static, soil.fixed_dynamic)
        reactions[held] = (soil.stiffness @ u0)[held] - f0[held]
    integ = Zhai(soil.mass, op, CsrOperator(soil.damping), grid.dt, constrained=soil.fixed_dynamic)
    initial = integ.init(u0, np.zeros(n), f0 + reactions)
    return SoilSystem(model, grid, soil_grid.bound, integ, initial, reactions)


def _build_plastic_system(
    model: Model, grid: TimeGrid, bound: StableStep, f0: FloatArray
) -> SoilSystem:
    """The soil-only system with Mohr–Coulomb cells: it starts at ``u = 0`` with the initial
    (geostatic or zero) stresses; their internal force at the held absorbing faces is kept as
    a constant reaction, and the elastic cells' part of it as a constant force."""
    soil = model.soil
    assert soil is not None
    a = model.case.analysis
    loads0 = soil_load_vector(soil, 0.0)
    if a.initial_state == InitialState.STATIC and np.any(loads0):
        raise NotImplementedError(
            "analysis.initial_state = 'static' with loads at t = 0 on Mohr–Coulomb layers "
            "needs a nonlinear static solve, which is not implemented yet; let the loads "
            "start from zero at t = 0 or set initial_state = 'rest'"
        )
    plastic = _plastic_soil(model)
    n = soil.n_dofs
    held = np.setdiff1d(soil.fixed_static, soil.fixed_dynamic)
    reactions = np.zeros(n)
    # the initial stresses carry the weight; the loads at t = 0 are not statically applied
    weight = soil.gravity if a.gravity else np.zeros(n)
    reactions[held] = plastic.initial_force[held] - weight[held]
    # the elastic cells' initial stress is a constant internal force: moved to the load side
    constant = reactions - plastic.elastic_force
    integ = Zhai(
        soil.mass,
        plastic.operator,
        CsrOperator(soil.damping),
        grid.dt,
        constrained=soil.fixed_dynamic,
    )
    initial = integ.init(np.zeros(n), np.zeros(n), f0 + constant)
    return SoilSystem(model, grid, bound, integ, initial, constant, plastic)
