"""A stiff thin solid layer moved from the explicit soil into the implicit (Newmark) system.

The model: a 6 m single rail on pads on half-sleepers over a 0.15 m, 10 GPa lean-concrete
layer (seed 004, Table 1) on 1.5 m of subgrade. The lean concrete's thin stiff elements and
the interface springs on its nodes fix the explicit step; with the layer implicit the step is
bounded by the subgrade only. Checked against two independent solution paths of the same
semi-discrete system: the all-implicit Newmark solution of the joint track + soil matrices
(small Δt), and the mixed solver with every layer explicit.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from helpers import half_sleeper_track_case

from fetrack.case import Case
from fetrack.integrators.mixed_soil import TrackSoilIntegrator
from fetrack.integrators.newmark import Newmark
from fetrack.mesh.soil import Layer, MeshSizing, SoilSegment
from fetrack.mesh.track import build_track_mesh
from fetrack.model.coupled import CoupledModel, build_track_on_soil
from fetrack.model.model import Model

SOIL = {
    "lean_concrete": {"young": 1e10, "poisson": 0.1, "density": 2200.0},
    "subgrade": {"young": 8e7, "poisson": 0.3, "density": 1900.0},
}
LOAD, PULSE = -8e4, 0.01  # a half-sine rail force of 80 kN lasting 10 ms


def _case() -> Case:
    return half_sleeper_track_case("lean-concrete")


@functools.cache
def _model(
    implicit: bool, unilateral: bool = False, alpha: float = 0.0
) -> tuple[CoupledModel, Model]:
    case = _case()
    layers = (Layer("lean_concrete", 0.15, implicit=implicit), Layer("subgrade", 1.5))
    cm = build_track_on_soil(
        build_track_mesh(case),
        [SoilSegment("b", 0.0, 6.0, layers)],
        SOIL,
        width=3.0,
        sizing=MeshSizing(along=0.6, near=0.3, far=0.6, top=0.25),
        boundaries={
            "bottom": "fixed",
            "x_min": "absorbing",
            "x_max": "absorbing",
            "y_min": "absorbing",
            "y_max": "absorbing",
        },
        rayleigh={"lean_concrete": (alpha, 2e-6), "subgrade": (alpha, 2e-5)},
        unilateral=unilateral,
    )
    return cm, Model(case=case, mesh=cm.track_mesh, operators=cm.track)


def _force(t: float) -> float:
    return LOAD * np.sin(np.pi * t / PULSE) if t < PULSE else 0.0


def _rail_load(cm: CoupledModel, model: Model, x: float, value: float) -> np.ndarray:
    f = np.zeros(cm.track.n_dofs)
    model.rail_interpolation("left", x).scatter([value], f)
    return f


def mixed_run(  # type: ignore[no-untyped-def]
    implicit: bool, dt: float, t_end: float, unilateral: bool = False, overlap: bool = False
):
    """Rail displacement under the load, a soil probe and the interface forces over time."""
    cm, model = _model(implicit, unilateral)
    shape = _rail_load(cm, model, 3.0, 1.0)
    integ = TrackSoilIntegrator(
        cm.track.mass,
        cm.track.damping,
        cm.track.stiffness,
        cm.soil_mass,
        cm.soil_stiffness_operator(),
        cm.soil_damping,
        cm.interface,
        dt,
        soil_constrained=cm.fixed_dynamic,
        track_force=lambda t: _force(t) * shape,
        implicit_soil=cm.implicit_soil(),
        overlap=overlap,
    )
    n_t = cm.track.n_dofs
    state = integ.init(np.zeros(n_t), np.zeros(cm.n_soil))
    probe = model.rail_interpolation("left", 3.0)
    deep = _deep_dof(cm)
    n = round(t_end / dt)
    rail, soil, normal = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    for i in range(1, n + 1):
        state = integ.step(state)
        rail[i] = probe.evaluate(state.track.displacement)[0]
        soil[i] = state.soil.u[deep]
        normal[i] = np.min(state.interface_force[cm.interface.normal])
    integ.close()
    return rail, soil, normal


def _deep_dof(cm: CoupledModel) -> int:
    """uz of the solid node nearest (3, 0, top − 0.6 m) (in the subgrade, explicit)."""
    xyz = cm.soil_mesh.mesh.nodes
    top = xyz[:, 2].max()
    node = int(np.argmin(np.linalg.norm(xyz - [3.0, 0.0, top - 0.6], axis=1)))
    return 3 * node + 2


def monolithic_run(dt: float, t_end: float):  # type: ignore[no-untyped-def]
    """The same load on ONE Newmark system of the joint track + soil matrices."""
    cm, model = _model(False)
    joint = cm.joint_operators()
    shape = joint.join(_rail_load(cm, model, 3.0, 1.0), np.zeros(cm.n_soil))
    nw = Newmark(joint.mass, joint.damping, joint.stiffness, dt)
    zero = np.zeros(joint.stiffness.shape[0])
    state = nw.init(zero, zero, zero)
    probe = model.rail_interpolation("left", 3.0)
    deep = int(np.searchsorted(joint.soil_free, _deep_dof(cm))) + joint.n_track
    n = round(t_end / dt)
    rail, soil = np.zeros(n + 1), np.zeros(n + 1)
    for i in range(1, n + 1):
        state = nw.step(state, _force(i * dt) * shape)
        rail[i] = probe.evaluate(state.displacement[: joint.n_track])[0]
        soil[i] = state.displacement[deep]
    nw.close()
    return rail, soil


def test_implicit_layer_lifts_the_explicit_bound():
    """The implicit lean concrete raises the stable step several times; `implicit=False`
    reproduces the bound of the all-explicit model."""
    cm_i, _ = _model(True)
    cm_e, _ = _model(False)
    with_layer = cm_i.soil_stable_time_step().dt_max
    all_explicit = cm_e.soil_stable_time_step().dt_max
    assert cm_i.soil_stable_time_step(implicit=False).dt_max == pytest.approx(all_explicit, 1e-6)
    print(
        f"stable dt: all explicit {all_explicit:.3e} s, lean concrete implicit {with_layer:.3e} s"
    )
    assert with_layer > 4.0 * all_explicit
    # the implicit set is the lean concrete's nodes (top and bottom), and only those
    dofs = cm_i.implicit_dofs()
    z = cm_i.soil_mesh.mesh.nodes[dofs // 3, 2]
    top = cm_i.soil_mesh.mesh.nodes[:, 2].max()
    assert np.all(z >= top - 0.15 - 1e-9)
    assert np.unique(np.round(z, 9)).size == 2


def test_implicit_layer_agrees_with_the_monolithic_solution():
    """At a step 0.9 x the implicit-layer bound (above the all-explicit bound, where the
    explicit lean concrete would blow up) the rail and the deep soil histories agree with
    the all-implicit Newmark solution of the joint system at a small step."""
    cm_i, _ = _model(True)
    cm_e, _ = _model(False)
    dt = 0.9 * cm_i.soil_stable_time_step().dt_max
    assert dt > cm_e.soil_stable_time_step().dt_max
    t_end = 0.03
    n = round(t_end / dt)
    dt = t_end / n
    rail, soil, _ = mixed_run(True, dt, t_end)
    sub = 8
    ref_rail, ref_soil = monolithic_run(dt / sub, t_end)
    ref_rail, ref_soil = ref_rail[::sub], ref_soil[::sub]
    peak_rail, peak_soil = np.min(ref_rail), np.min(ref_soil)
    err_rail = np.max(np.abs(rail - ref_rail)) / abs(peak_rail)
    err_soil = np.max(np.abs(soil - ref_soil)) / abs(peak_soil)
    print(
        f"dt {dt:.3e} s: peak rail {np.min(rail):.5e} (ref {peak_rail:.5e}), history error "
        f"{err_rail:.2e}; deep soil {np.min(soil):.5e} (ref {peak_soil:.5e}), {err_soil:.2e}"
    )
    assert np.min(rail) == pytest.approx(peak_rail, rel=0.01)
    assert np.min(soil) == pytest.approx(peak_soil, rel=0.01)
    assert err_rail < 0.02 and err_soil < 0.02


def test_soil_overlap_gives_the_same_step():
    """``overlap = True`` (the soil's K u + C v on a second thread during the track solve, the
    lean concrete's share corrected afterwards) against the sequential step, which the test
    above checks against the monolithic solution: the same histories to 1e-10 of their peaks,
    and the same agreement with the monolithic solution (2 %)."""
    cm_i, _ = _model(True)
    dt = 0.9 * cm_i.soil_stable_time_step().dt_max
    t_end = 0.03
    n = round(t_end / dt)
    dt = t_end / n
    seq = mixed_run(True, dt, t_end)
    par = mixed_run(True, dt, t_end, overlap=True)
    for a, b in zip(seq, par, strict=True):
        np.testing.assert_allclose(b, a, rtol=0.0, atol=1e-10 * np.max(np.abs(a)))
    sub = 8
    ref_rail, ref_soil = monolithic_run(dt / sub, t_end)
    err_rail = np.max(np.abs(par[0] - ref_rail[::sub])) / abs(np.min(ref_rail))
    err_soil = np.max(np.abs(par[1] - ref_soil[::sub])) / abs(np.min(ref_soil))
    assert err_rail < 0.02 and err_soil < 0.02


def lift_run(implicit: bool, dt: float, t_end: float, pull: float):  # type: ignore[no-untyped-def]
    """The track's self-weight (the soil's is staged: it settled before the track was laid),
    then an upward pull ramped on the free rail end over 10 ms (heavily mass-damped,
    α = 80 1/s, so the lift-off is smooth): the rail end's uz and the smallest normal
    interface force per step."""
    cm, model = _model(implicit, True, alpha=80.0)
    shape = _rail_load(cm, model, 0.0, pull)
    ut0, us0, held = cm.static_solution(cm.track.gravity, np.zeros(cm.n_soil))

    def track_force(t: float) -> np.ndarray:
        return cm.track.gravity + 0.5 * (1 - np.cos(np.pi * min(t / 0.01, 1.0))) * shape

    integ = TrackSoilIntegrator(
        cm.track.mass,
        cm.track.damping,
        cm.track.stiffness,
        cm.soil_mass,
        cm.soil_stiffness_operator(),
        cm.soil_damping,
        cm.interface,
        dt,
        soil_constrained=cm.fixed_dynamic,
        track_force=track_force,
        soil_force=lambda t: held,
        implicit_soil=cm.implicit_soil(),
    )
    state = integ.init(ut0, us0)
    probe = model.rail_interpolation("left", 0.0)
    n = round(t_end / dt)
    rail, normal, n_open = np.zeros(n), np.zeros(n), np.zeros(n, dtype=int)
    for i in range(n):
        state = integ.step(state)
        rail[i] = probe.evaluate(state.track.displacement)[0]
        normal[i] = np.min(state.interface_force[cm.interface.normal])
        n_open[i] = int(state.open.sum())
    integ.close()
    return rail, normal, n_open


def test_implicit_and_explicit_partitions_agree_with_lift_off():
    """A pull that lifts the end sleeper off a tension-free interface whose solid side is
    implicit (the Woodbury update with b = e_track − e_solid) gives the same rail-end history
    as the all-explicit partition (b = e_track) at the same step, and never a tensile force."""
    dt = 0.5 * _model(False, True, 80.0)[0].soil_stable_time_step().dt_max
    t_end = 0.03
    rail_i, normal_i, open_i = lift_run(True, dt, t_end, 3e3)
    rail_e, normal_e, open_e = lift_run(False, dt, t_end, 3e3)
    assert np.min(normal_i) >= 0.0 and np.min(normal_e) >= 0.0
    assert open_i[0] == 0 and open_i[-1] > 0, "the pull must open pairs"
    rise = rail_e - rail_e[0]
    diff = np.max(np.abs(rail_i - rail_e)) / np.max(np.abs(rise))
    print(
        f"rail-end rise {rail_i[-1] - rail_i[0]:.4e} vs {rise[-1]:.4e} m, open pairs "
        f"{open_i[0]}->{open_i[-1]} vs {open_e[0]}->{open_e[-1]}, history diff {diff:.2e}"
    )
    assert diff < 0.01


@pytest.mark.parametrize("implicit", [False, True])
def test_matrix_free_soil_damping_equals_the_assembled_matrix(implicit: bool):
    """The kernel's K u + (β K + α M + dashpots) v equals the CSR matrices on the explicit
    rows (all rows without implicit layers), and the fast stability estimate on these
    operators equals the one on the assembled matrices."""
    cm, _ = _model(implicit)
    op = cm.soil_stiffness_operator()
    damping = cm.soil_damping_operator(op)
    rng = np.random.default_rng(1)
    v = rng.standard_normal(cm.n_soil)
    rows = np.setdiff1d(np.arange(cm.n_soil), cm.implicit_dofs())
    ref = cm.soil_damping @ v
    got = damping.apply(v)
    assert np.max(np.abs(got[rows] - ref[rows])) <= 1e-12 * np.max(np.abs(ref))
    fast = cm.soil_stable_time_step()
    import scipy.sparse as sp

    from fetrack.integrators.stability import stable_time_step
    from fetrack.integrators.zhai import CsrOperator

    itf = cm.interface
    keep = ~np.isin(itf.soil_dofs, cm.implicit_dofs())
    s = itf.soil_dofs[keep]
    kd = sp.csr_matrix((itf.stiffness[keep], (s, s)), shape=(cm.n_soil,) * 2)
    cd = sp.csr_matrix((itf.damping[keep], (s, s)), shape=(cm.n_soil,) * 2)
    slow = stable_time_step(
        cm.soil_mass,
        CsrOperator(cm.soil_stiffness + kd),
        CsrOperator(cm.soil_damping + cd),
        constrained=np.union1d(cm.fixed_dynamic, cm.implicit_dofs()),
    )
    assert fast.dt_max == pytest.approx(slow.dt_max, rel=1e-6)
