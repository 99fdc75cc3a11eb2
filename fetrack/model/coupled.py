"""A track superstructure on a 3D substructure: soil mesh under the track, interface pairs.

:func:`build_track_on_soil` takes a :class:`~fetrack.mesh.track.TrackMesh` whose sleepers or
slab grids stand on an elastic bed (the ``supports`` spring group) and replaces that bed by a
layered solid (:func:`fetrack.mesh.soil.layered_mesh`) joined to the track by spring–dashpots
between superposed nodes (seed 004, eq. (6)): every supported track node gets the solid top
node right under it (the soil grid has mandatory x-lines at every supported node's x —
sleeper positions, slab grid lines — and y-lines at their y).

Interface stiffness rule (unless ``interface_stiffness`` is given). For a pair with tributary
bearing area ``A`` (sleeper: half-distances to the neighbouring sleeper nodes along y × the
sleeper width; slab: half-distances to the neighbouring grid nodes in x and y) over a top
element of height ``h`` of a layer with constrained (oedometric) modulus
``M = E(1−ν)/((1+ν)(1−2ν))`` and shear modulus ``G``:

    k_z = p · M · A / h,      k_x = k_y = p · G · A / h,      p = ``penalty`` (default 10).

``M A / h`` is the axial stiffness of the column of soil of the top element under the pair;
the interface is meant as a *contact*, not as a material (seed 004 gives it no property of its
own), so it is a penalty ``p`` times stiffer than that column: in series it adds ``1/p`` (10 %)
of the top element's own compliance, a much smaller share of the total deflection (the
compliance of the whole layered half-space), and the result depends little on ``p`` (the test
suite checks agreement with the monolithic solution, which uses the same springs). A larger
``p`` costs stability of the explicit soil: the spring on an explicit top node of mass
``m ≈ ρ A h / 2`` adds ``ω² = k/m ≈ 2 p V_p² / h²`` (:meth:`CoupledModel.soil_stable_time_step`
includes it). Dashpots: ``c = 2 ξ √(k m_s)`` with ``m_s`` the solid node's lumped mass and
``ξ = interface_damping_ratio`` (default 0.02), a small damping of the contact's own mode.

The sleeper's rotation about its own axis (twist, RY) cannot be resisted by solid nodes on the
sleeper's axis line; the ``supports`` group's rocking springs (component 4), if any, are kept
(grounded) for that DOF only, so the static problem stays regular. All the vertical and
horizontal support comes from the solid.

Vertical datum: the soil's highest top surface is at ``z_top`` (default the track's support
nodes' z, :data:`fetrack.mesh.track.SLEEPER_Z`); z only matters for pictures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from fetrack.elements.dofs import Dof, global_dof
from fetrack.elements.elastic import material_constants
from fetrack.elements.hex8 import UniqueElements
from fetrack.errors import CaseError
from fetrack.integrators.mixed_soil import Interface
from fetrack.integrators.operators import DiagonalOperator, PlusSprings, SumOperator
from fetrack.integrators.partition import ImplicitSoil
from fetrack.integrators.stability import Method, StableStep, stable_time_step
from fetrack.integrators.zhai import CsrOperator, LinearOperator
from fetrack.mesh.soil import MeshSizing, SoilMesh, SoilSegment, default_sizing, layered_mesh
from fetrack.mesh.track import SpringGroup, TrackMesh
from fetrack.model.assembly import TrackOperators, assemble_track
from fetrack.model.embedded_slab import embed_slabs, slab_splits, stage_embedded
from fetrack.model.substructure import (
    boundary_operators,
    element_matrices,
    gravity_load,
    rayleigh_damping_matrix,
    solid_lumped_mass,
    solid_stiffness_matrix,
    source_distances,
)

if TYPE_CHECKING:
    from fetrack.linsolve import Factorization

__all__ = [
    "CoupledModel",
    "JointOperators",
    "build_track_on_soil",
    "support_areas",
    "support_sizes",
    "track_without_bed",
]

#: Boundary conditions of :func:`build_track_on_soil` when none are given.
DEFAULT_BOUNDARIES = {
    "bottom": "fixed",
    "x_min": "absorbing",
    "x_max": "absorbing",
    "y_min": "absorbing",
    "y_max": "absorbing",
}

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class JointOperators:
    """One linear system of track + soil (the interface inside): the monolithic reference.

    DOFs: the ``n_t`` reduced track DOFs, then the free solid DOFs ``soil_free`` (``n_f``).
    ``mass``, ``damping``, ``stiffness`` ``(n_t + n_f)²`` CSR; ``gravity`` ``(n_t + n_f,)``.
    """

    mass: sp.csr_matrix
    damping: sp.csr_matrix
    stiffness: sp.csr_matrix
    gravity: FloatArray
    n_track: int
    soil_free: IntArray

    def split(self, u: FloatArray, n_soil: int) -> tuple[FloatArray, FloatArray]:
        """``(track (n_t,), soil (n_s,))`` from a joint vector (fixed solid DOFs zero)."""
        us = np.zeros(n_soil)
        us[self.soil_free] = u[self.n_track :]
        return u[: self.n_track], us

    def join(self, track: FloatArray, soil: FloatArray) -> FloatArray:
        """A joint vector from a track and a solid vector."""
        return np.concatenate([track, np.asarray(soil)[self.soil_free]])


@dataclass(frozen=True)
class CoupledModel:
    """Track, substructure and interface.

    Attributes
    ----------
    track_mesh
        The superstructure without its elastic bed (rocking springs only, see module doc).
    track
        Its reduced operators (no interface). ``track.gravity`` is the weight of what is laid
        on the as-built substructure (rails, pads, sleepers, slab track): the embedded slabs'
        weight acts in the geostatic stage (:attr:`embedded_gravity`).
    soil_mesh
        The layered solid mesh.
    soil_mass
        ``(n_s,)`` lumped mass per solid DOF, kg.
    soil_stiffness, soil_damping
        ``(n_s, n_s)`` CSR: elastic stiffness (+ the springs of viscoelastic faces); Rayleigh
        + boundary dashpots.
    soil_gravity
        ``(n_s,)`` self-weight, N.
    fixed_dynamic, fixed_static
        Solid DOFs held in a dynamic run (fixed/roller faces) and in a static solve (those
        and the absorbing faces; viscoelastic faces carry static loads on their springs).
    interface
        The pairs (:class:`~fetrack.integrators.mixed_soil.Interface`).
    track_nodes, soil_nodes
        ``(p,)`` node of each pair in the track mesh and in the solid mesh (the sleeper/slab
        supports first, then the nodes of embedded slabs, :mod:`fetrack.model.embedded_slab`;
        on a user mesh the tied face's node of the largest weight, ``interface.soil_tie``
        holding the whole tie).
    areas
        ``(p,)`` tributary bearing area of each pair, m².
    soil_elements
        The distinct element matrices of the solid mesh and each cell's index
        (:func:`fetrack.model.substructure.element_matrices`), from which ``soil_stiffness`` was
        assembled; they feed the matrix-free operator of :meth:`soil_stiffness_operator`
        (``None``: only the CSR matrix is available).
    soil_cell_rayleigh, soil_dashpots
        ``(n_cells, 2)`` Rayleigh ``(α, β)`` of every solid cell and the ``(n_s, n_s)``
        absorbing-boundary dashpots, the parts of ``soil_damping`` from which
        :meth:`soil_damping_operator` builds the matrix-free damping.
    soil_springs
        ``(n_s, n_s)`` the springs of viscoelastic faces (node-local blocks), the part of
        ``soil_stiffness`` that :meth:`soil_stiffness_operator` adds to the element kernel
        (``None``: no viscoelastic face).
    embedded_dofs, embedded_gravity
        ``(e,)`` the reduced track DOFs of the embedded slabs' grillages (increasing) and
        ``(n_t,)`` their weight, N (zero elsewhere): part of the substructure, it settles
        with the soil in the geostatic stage (:meth:`geostatic_state`), before the track
        is laid.

    The soil layers marked ``implicit`` (:attr:`fetrack.mesh.soil.Layer.implicit`) give
    :meth:`implicit_soil`, the solid DOFs that join the track's Newmark system.
    """

    track_mesh: TrackMesh
    track: TrackOperators
    soil_mesh: SoilMesh
    soil_mass: FloatArray
    soil_stiffness: sp.csr_matrix
    soil_damping: sp.csr_matrix
    soil_gravity: FloatArray
    fixed_dynamic: IntArray
    fixed_static: IntArray
    interface: Interface
    track_nodes: IntArray
    soil_nodes: IntArray
    areas: FloatArray
    soil_elements: UniqueElements | None = None
    soil_cell_rayleigh: FloatArray | None = None
    soil_dashpots: sp.csr_matrix | None = None
    soil_springs: sp.csr_matrix | None = None
    embedded_dofs: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    embedded_gravity: FloatArray | None = None

    def soil_stiffness_operator(
        self, prefer: Literal["auto", "kernel", "csr"] = "auto", explicit_only: bool = True
    ) -> LinearOperator:
        """The fastest ``K·u`` operator of the solid, ``(n_s, n_s)``, N/m.

        The matrix-free kernel of :func:`fetrack.kernels.make_stiffness_operator` over the
        solid cells and :attr:`soil_elements` (it picks a parallel CSR product itself when the
        mesh has too many distinct elements); ``prefer="csr"``, or a model built without
        :attr:`soil_elements`, gives ``CsrOperator(soil_stiffness)``. The operator has
        ``shape``, ``apply`` and ``apply_combined`` and can be handed to
        :class:`~fetrack.integrators.mixed_soil.TrackSoilIntegrator` as its soil stiffness;
        it equals ``soil_stiffness`` to round-off (a different summation order) — on the rows
        of the explicit DOFs only when some layers are implicit (their cells are left out).

        Parameters
        ----------
        prefer
            ``"auto"`` (kernel when available), ``"kernel"`` (the kernel even for many
            distinct elements) or ``"csr"`` (the assembled matrix, serial scipy product).
        """
        if prefer not in ("auto", "kernel", "csr"):
            raise ValueError(f"prefer must be 'auto', 'kernel' or 'csr', got {prefer!r}")
        if prefer == "csr" or self.soil_elements is None:
            return CsrOperator(self.soil_stiffness)
        from fetrack.kernels import make_stiffness_operator  # numba: imported when needed

        mesh = self.soil_mesh.mesh
        el = self.soil_elements
        # an implicit cell has no explicit node: the explicit rows of K·u need the others only
        keep = ~self.soil_mesh.implicit_cells()
        if not explicit_only:
            keep[:] = True
        op = make_stiffness_operator(
            mesh.cells[keep], mesh.n_nodes, el.stiffness, el.index[keep], prefer=prefer
        )
        return op if self.soil_springs is None else PlusSprings(op, self.soil_springs)

    @property
    def n_soil(self) -> int:
        """Number of solid DOFs ``n_s``."""
        return int(self.soil_mass.size)

    def joint_operators(self, static: bool = False) -> JointOperators:
        """Track + soil + interface as one system (``static``: hold the absorbing faces too).

        The interface is bilateral here and its gaps are ignored (a reference for closed
        contact)."""
        itf = self.interface
        n_t, n_s = self.track.n_dofs, self.n_soil
        fixed = self.fixed_static if static else self.fixed_dynamic
        free = np.setdiff1d(np.arange(n_s), fixed)
        pos = np.full(n_s, -1, dtype=np.int64)
        pos[free] = np.arange(free.size) + n_t
        n = n_t + free.size
        d, s = itf.track_dofs, pos[itf.soil_dofs]
        keep = s >= 0
        tie = None
        if itf.soil_tie is not None:
            # each row's b = e_track − Σ w e_solid on the joint DOFs (held solid DOFs dropped)
            sel = sp.csr_matrix((np.ones(free.size), (free, pos[free])), shape=(n_s, n))
            tie = sp.csr_matrix(
                (np.ones(d.size), (np.arange(d.size), d)), shape=(d.size, n)
            ) - sp.csr_matrix(itf.soil_tie @ sel)

        def coupling(vals: FloatArray) -> sp.csr_matrix:
            if tie is not None:
                return sp.csr_matrix(tie.T @ sp.diags(vals) @ tie)
            r = np.concatenate([d, s[keep], d[keep], s[keep]])
            c = np.concatenate([d, s[keep], s[keep], d[keep]])
            v = np.concatenate([vals, vals[keep], -vals[keep], -vals[keep]])
            return sp.csr_matrix((v, (r, c)), shape=(n, n))

        def block(track: sp.spmatrix, soil: sp.spmatrix) -> sp.csr_matrix:
            return sp.block_diag([track, sp.csr_matrix(soil)[free][:, free]], format="csr")

        K = block(self.track.stiffness, self.soil_stiffness) + coupling(itf.stiffness)
        C = block(self.track.damping, self.soil_damping) + coupling(itf.damping)
        M = block(self.track.mass, sp.diags(self.soil_mass))
        g = np.concatenate([self.track.gravity, self.soil_gravity[free]])
        return JointOperators(M.tocsr(), C.tocsr(), K.tocsr(), g, n_t, free)

    def static_solution(
        self,
        track_load: FloatArray,
        soil_load: FloatArray,
        joint: JointOperators | None = None,
        factorization: Factorization | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Static equilibrium of track + soil with the tension cut-off:
        :func:`fetrack.model.static_state.static_solution` (same parameters and returns)."""
        from fetrack.model.static_state import static_solution

        return static_solution(self, track_load, soil_load, joint, factorization)

    def geostatic_displacement(self) -> FloatArray:
        """``(n_s,)`` settlement of the substructure under its self-weight, m:
        :func:`fetrack.model.static_state.geostatic_displacement`."""
        from fetrack.model.static_state import geostatic_displacement

        return geostatic_displacement(self)

    def geostatic_state(self) -> tuple[FloatArray, FloatArray]:
        """``(n_t,)``, ``(n_s,)`` the geostatic stage of the embedded slabs and the soil, m:
        :func:`fetrack.model.static_state.geostatic_state`."""
        from fetrack.model.static_state import geostatic_state

        return geostatic_state(self)

    def implicit_dofs(self) -> IntArray:
        """Free solid DOFs of the nodes of the cells in ``implicit`` layers (increasing)."""
        cells = self.soil_mesh.implicit_cells()
        if not cells.any():
            return np.zeros(0, dtype=np.int64)
        nodes = np.unique(self.soil_mesh.mesh.cells[cells])
        dofs = (3 * nodes[:, None] + np.arange(3)[None, :]).ravel()
        return np.setdiff1d(dofs, self.fixed_dynamic).astype(np.int64)

    def implicit_soil(self) -> ImplicitSoil | None:
        """The implicit part of the solid (``None`` when no layer is implicit)."""
        dofs = self.implicit_dofs()
        if not dofs.size:
            return None
        return ImplicitSoil.from_solid(
            dofs, self.soil_mass, self.soil_stiffness, self.soil_damping, self.fixed_dynamic
        )

    def soil_damping_operator(
        self, stiffness: LinearOperator, explicit_only: bool = True
    ) -> LinearOperator:
        """The solid's damping as an operator that ``stiffness`` (from
        :meth:`soil_stiffness_operator`, with the same ``explicit_only``) evaluates in the
        same pass as ``K u``.

        With the matrix-free kernel: :class:`~fetrack.integrators.operators.RayleighDamping`
        — ``β K`` per cell through the kernel, ``α M`` and the lumped boundary dashpots as a
        diagonal, their off-diagonal rest as a CSR product — equal to ``soil_damping`` (on the
        explicit rows when some layers are implicit). Otherwise (an assembled-matrix
        stiffness: ``prefer="csr"``, or the parallel CSR product that ``"auto"`` picks for
        many distinct elements, whose ``apply_combined`` takes one scalar ``β`` only)
        ``CsrOperator(soil_damping)``.
        """
        if (
            not _is_element_kernel(stiffness)
            or self.soil_cell_rayleigh is None
            or self.soil_dashpots is None
            or self.soil_elements is None
        ):
            return CsrOperator(self.soil_damping)
        from fetrack.integrators.operators import RayleighDamping

        mesh = self.soil_mesh.mesh
        el = self.soil_elements
        keep = ~self.soil_mesh.implicit_cells() if explicit_only else np.ones(mesh.n_cells, bool)
        alpha, beta = self.soil_cell_rayleigh[:, 0], self.soil_cell_rayleigh[:, 1]
        node_alpha_mass = np.bincount(
            mesh.cells.ravel(),
            weights=(alpha[:, None] * el.lumped_mass[el.index]).ravel(),
            minlength=mesh.n_nodes,
        )
        dash = self.soil_dashpots
        d = dash.diagonal()
        off = sp.csr_matrix(dash - sp.diags(d))
        off.eliminate_zeros()
        return RayleighDamping(
            stiffness,
            np.ascontiguousarray(beta[keep]),
            diagonal=np.repeat(node_alpha_mass, 3) + d,
            extra=CsrOperator(off) if off.nnz else None,
        )

    def soil_stable_time_step(
        self, method: Method = "power", implicit: bool = True, max_iter: int = 20_000
    ) -> StableStep:
        """Stable step of the explicit soil, the interface springs and dashpots on its nodes
        included (the track side held still: the stiffest case for the soil).

        ``implicit``: honour the layers marked implicit (their nodes are held, as they are in
        the explicit integrator); ``False``: the bound if every layer were explicit.
        ``max_iter``: iteration limit of the power iteration (``converged`` says whether it
        was enough; a converged estimate does not depend on the limit)."""
        itf = self.interface
        n_s = self.n_soil
        held = self.fixed_dynamic
        rows = np.arange(itf.n_rows)
        if implicit:
            imp = self.implicit_dofs()
            if imp.size:
                held = np.union1d(held, imp)
                rows = np.flatnonzero(~np.isin(itf.soil_dofs, imp))
        on = np.zeros(itf.n_rows)
        on[rows] = 1.0
        kd = itf.soil_scatter(on * itf.stiffness, n_s)
        cd = itf.soil_scatter(on * itf.damping, n_s)
        stiffness: LinearOperator
        damping: LinearOperator
        if self.soil_elements is not None and method == "power":
            # the run's own matrix-free operators plus the diagonal interface terms: ~10x
            # faster products than the assembled matrices
            op = self.soil_stiffness_operator(explicit_only=implicit)
            stiffness = SumOperator(op, DiagonalOperator(kd))
            damping = SumOperator(
                self.soil_damping_operator(op, explicit_only=implicit), DiagonalOperator(cd)
            )
        else:
            stiffness = CsrOperator(self.soil_stiffness + sp.diags(kd))
            damping = CsrOperator(self.soil_damping + sp.diags(cd))
        return stable_time_step(
            self.soil_mass,
            stiffness,
            damping,
            method,
            constrained=held,
            max_iter=max_iter,
        )


def _is_element_kernel(stiffness: LinearOperator) -> bool:
    """Whether ``stiffness`` is the matrix-free element kernel (alone or with the springs of
    viscoelastic faces), the one operator whose ``apply_combined`` takes a per-cell ``β``."""
    base = getattr(stiffness, "base", stiffness)
    if isinstance(base, CsrOperator) or not hasattr(base, "apply_combined"):
        return False
    from fetrack.kernels.hex_operator import HexStiffnessOperator  # numba: imported when needed

    return isinstance(base, HexStiffnessOperator)


def support_sizes(mesh: TrackMesh, nodes: IntArray) -> FloatArray:
    """``(p, 2)`` tributary lengths ``(l_x, l_y)`` (m) of support nodes from the beams that
    join them: the sides of the bearing rectangle of :func:`support_areas`.

    Along each direction (x, y) the tributary length is half the sum of the distances to the
    node's neighbours along that direction in the non-rail beam groups; a node without
    neighbours along x (a sleeper) takes the sleeper width ``√(12 I_lateral / A)`` of its
    beams (a ``w × h`` rectangle has ``I_lateral = h w³ / 12``), and a node without
    neighbours along y (a beam layer of a ``layered`` segment, on the track axis) the width of
    its longitudinal beams the same way.
    """
    xyz = mesh.nodes
    tx = np.zeros(mesh.n_nodes)
    ty = np.zeros(mesh.n_nodes)
    width = np.zeros(mesh.n_nodes)
    breadth = np.zeros(mesh.n_nodes)
    for g in mesh.beams:
        if g.name.startswith("rail:"):
            continue
        a, b = g.connectivity[:, 0], g.connectivity[:, 1]
        dv = np.abs(xyz[b] - xyz[a])
        along_x = dv[:, 0] > dv[:, 1]
        for arr, mask, comp in ((tx, along_x, 0), (ty, ~along_x, 1)):
            np.add.at(arr, a[mask], 0.5 * dv[mask, comp])
            np.add.at(arr, b[mask], 0.5 * dv[mask, comp])
        w = np.sqrt(12.0 * g.second_moment_lateral / g.area)
        np.maximum.at(width, a[~along_x], w[~along_x])
        np.maximum.at(width, b[~along_x], w[~along_x])
        np.maximum.at(breadth, a[along_x], w[along_x])
        np.maximum.at(breadth, b[along_x], w[along_x])
    lx = np.where(tx[nodes] > 0, tx[nodes], width[nodes])
    ly = np.where(ty[nodes] > 0, ty[nodes], breadth[nodes])
    return np.column_stack([lx, ly])


def support_areas(mesh: TrackMesh, nodes: IntArray) -> FloatArray:
    """Tributary bearing area (m²) of support nodes: the product of
    :func:`support_sizes`.

    Raises
    ------
    CaseError
        A node has no bearing area.
    """
    xyz = mesh.nodes
    area = support_sizes(mesh, nodes).prod(axis=1)
    if np.any(area <= 0):
        bad = nodes[np.argmax(area <= 0)]
        raise CaseError(f"support node {int(bad)} at {xyz[bad].tolist()}: no bearing area")
    return area


def track_without_bed(track_mesh: TrackMesh) -> TrackMesh:
    """``track_mesh`` without its ``supports`` bed: the interface replaces it, except the
    sleepers' rocking springs (component 4), kept grounded for the twist (module doc)."""
    sup = track_mesh.spring_group("supports")
    track_springs: list[SpringGroup] = [g for g in track_mesh.springs if g.name != "supports"]
    if 4 in sup.components:
        k_rock = sup.stiffness[:, sup.components.index(4)]
        c_rock = sup.damping[:, sup.components.index(4)]
        if np.any(k_rock > 0):
            rocks = k_rock > 0
            track_springs.append(
                replace(
                    sup,
                    name="rocking",
                    node_a=sup.node_a[rocks],
                    node_b=sup.node_b[rocks],
                    stiffness=k_rock[rocks, None],
                    damping=c_rock[rocks, None],
                    x=sup.x[rocks],
                    components=(4,),
                )
            )
    return replace(track_mesh, springs=tuple(track_springs))


def build_track_on_soil(
    track_mesh: TrackMesh,
    segments: Sequence[SoilSegment],
    materials: Mapping[str, object],
    *,
    width: float,
    sizing: MeshSizing | None = None,
    f_max: float | None = None,
    boundaries: Mapping[str, str] | None = None,
    rayleigh: Mapping[str, tuple[float, float]] | None = None,
    components: tuple[int, ...] = (0, 1, 2),
    penalty: float = 10.0,
    interface_stiffness: tuple[float, float] | None = None,
    interface_damping_ratio: float = 0.02,
    interface_damping: tuple[float, float] | None = None,
    unilateral: bool | NDArray[np.bool_] = False,
    gap: FloatArray | float = 0.0,
    z_top: float | None = None,
    lumped_track_mass: bool = False,
    spring_distances: Mapping[str, float] | None = None,
    load_x: tuple[float, float] | None = None,
    boundary_coefficients: tuple[float, float] = (1.0, 1.0),
) -> CoupledModel:
    """Build the substructure under a track and the interface pairs.

    Parameters
    ----------
    track_mesh
        A track whose sleepers/slabs stand on the ``supports`` spring group.
    segments
        Soil segments (top-down layer stacks), covering every support node's x.
    materials
        Solid materials by name (``young``, ``poisson``, ``density``).
    width
        Width of the soil model across the track, m.
    sizing, f_max
        Element sizes, or the highest frequency for the ten-elements-per-wavelength rule.
    boundaries
        Face set (``x_min``, ``x_max``, ``y_min``, ``y_max``, ``bottom``) → ``"fixed"``,
        ``"roller"``, ``"absorbing"`` (dashpots; held in static solves) or ``"viscoelastic"``
        (dashpots and springs ``α G / R``, :func:`fetrack.elements.boundary.spring_blocks`;
        nothing held); default: bottom fixed, sides absorbing.
    rayleigh
        Material name → Rayleigh ``(α, β)`` of the solid.
    components
        Interface directions (0 = x, 1 = y, 2 = z; z is required).
    penalty
        ``p`` of the stiffness rule (module docstring).
    interface_stiffness
        ``(k_normal, k_tangential)`` per unit bearing area, N/m³, instead of the rule.
    interface_damping_ratio
        ``ξ`` of the dashpot rule.
    interface_damping
        ``(c_normal, c_tangential)`` per unit area, N·s/m³, instead of the rule.
    unilateral
        Tension cut-off on the interface: one flag, or one per support node (in the order of
        the ``supports`` spring group).
    gap
        Initial gap per pair (or one for all), m.
    z_top
        Elevation of the highest soil top, m (default: the support nodes' z).
    lumped_track_mass
        Lumped beam masses in the track.
    spring_distances
        Source distance ``R`` (m) per viscoelastic face; faces not given follow
        :func:`fetrack.model.substructure.source_distances` (sides: from the track centreline,
        bottom: the depth, ends: from the nearest of ``load_x``).
    load_x
        Smallest and largest x of the moving/point loads during the run, m (default: the
        track's support nodes).
    boundary_coefficients
        Lysmer–Kuhlemeyer factors ``(a, b)`` of the dashpots: ``a ρ V_p`` normal and
        ``b ρ V_s`` tangential per unit area.

    Returns
    -------
    CoupledModel
    """
    if 2 not in components:
        raise CaseError("interface components: the vertical direction (2) is required")
    sup = track_mesh.spring_group("supports")
    nodes = sup.node_a
    xyz = track_mesh.nodes[nodes]
    areas = support_areas(track_mesh, nodes)
    tmesh = track_without_bed(track_mesh)

    # ---- soil mesh
    mats = {name: materials[name] for name in {la.material for s in segments for la in s.layers}}
    if sizing is None:
        if f_max is None:
            raise CaseError("substructure: give sizing or f_max")
        sizing = default_sizing(list(mats.values()), f_max)
    depth = max(s.depth for s in segments)
    top = float(np.max(xyz[:, 2])) if z_top is None else float(z_top)
    smesh = layered_mesh(
        segments,
        width,
        sizing,
        x_lines=np.unique(np.round(xyz[:, 0], 9)),
        y_lines=np.unique(np.round(xyz[:, 1], 9)),
        bottom=top - depth,
        splits=slab_splits(tmesh.embedded, segments, top - depth),
    )
    n_laid = tmesh.n_nodes
    tmesh, slab_pairs = embed_slabs(tmesh, smesh, segments, mats)
    track = assemble_track(tmesh, lumped_mass=lumped_track_mass)
    track, embedded_dofs, embedded_gravity = stage_embedded(track, n_laid, tmesh.n_nodes)
    mesh = smesh.mesh
    elements = element_matrices(mesh, mats)
    K = solid_stiffness_matrix(mesh, mats, elements=elements)
    m_node = solid_lumped_mass(mesh, mats, elements=elements)
    mass = np.repeat(m_node, 3)
    C, cell_rayleigh = rayleigh_damping_matrix(mesh, mats, rayleigh or {})
    bnd = dict(boundaries) if boundaries is not None else dict(DEFAULT_BOUNDARIES)
    visco = [f for f, kind in bnd.items() if kind == "viscoelastic"]
    lx = (float(xyz[:, 0].min()), float(xyz[:, 0].max())) if load_x is None else load_x
    centre_y = 0.5 * float(xyz[:, 1].min() + xyz[:, 1].max())  # the track centreline
    distances = {
        **source_distances(smesh.x, smesh.y, smesh.z, visco, centre_y, top, lx),
        **(spring_distances or {}),
    }
    dashpots, springs, fixed_dynamic, fixed_static = boundary_operators(
        mesh, mats, bnd, distances, boundary_coefficients
    )
    C = C + dashpots
    K = K + springs

    # ---- pairs: the solid top node under each support node
    seg_of = np.clip(
        np.searchsorted([s.x1 for s in smesh.segments], xyz[:, 0] - 1e-9), 0, len(segments) - 1
    )
    # a support node at the end of a void (a bridge's abutment) stands on the soil after it
    void = np.array([not s.layers for s in smesh.segments])
    seg_of = np.where(void[seg_of], seg_of + 1, seg_of)
    soil_nodes = np.zeros(nodes.size, dtype=np.int64)
    h_top = np.zeros(nodes.size)
    cell_mod = np.zeros((nodes.size, 2))
    for si, seg in enumerate(smesh.segments):
        sel = np.flatnonzero(seg_of == si)
        if not sel.size:
            continue
        soil_nodes[sel] = smesh.nodes_at(xyz[sel, :2], node_set=f"top:{seg.name}")
        zt = smesh.segment_tops[seg.name]
        below = smesh.z[smesh.z < zt - 1e-9]
        h_top[sel] = zt - below.max()
        E, nu, _rho = material_constants(mats[seg.layers[0].material])
        cell_mod[sel, 0] = E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
        cell_mod[sel, 1] = E / (2 * (1 + nu))
    n_support = nodes.size
    gaps = np.broadcast_to(np.asarray(gap, dtype=np.float64), (n_support,))
    free = np.broadcast_to(np.asarray(unilateral, dtype=bool), (n_support,))
    if slab_pairs.track_nodes.size:
        # embedded slabs: bilateral pairs without gap, after the support pairs
        q = slab_pairs.track_nodes.size
        nodes = np.concatenate([nodes, slab_pairs.track_nodes])
        soil_nodes = np.concatenate([soil_nodes, slab_pairs.soil_nodes])
        areas = np.concatenate([areas, slab_pairs.areas])
        h_top = np.concatenate([h_top, slab_pairs.heights])
        cell_mod = np.vstack([cell_mod, slab_pairs.moduli])
        gaps = np.concatenate([gaps, np.zeros(q)])
        free = np.concatenate([free, np.zeros(q, dtype=bool)])
    comps = tuple(sorted(components))
    p, nc = nodes.size, len(comps)
    track_dofs = track.dofmap.to_free(
        np.column_stack([global_dof(nodes, Dof(c)) for c in comps])
    ).ravel()
    if np.any(track_dofs < 0):
        raise CaseError("interface: a support node's translation is not a free track DOF")
    soil_dofs = (3 * soil_nodes[:, None] + np.array(comps)[None, :]).ravel()
    is_normal = np.array([c == 2 for c in comps])
    if interface_stiffness is None:
        kn = penalty * cell_mod[:, 0] * areas / h_top
        kt = penalty * cell_mod[:, 1] * areas / h_top
    else:
        kn, kt = interface_stiffness[0] * areas, interface_stiffness[1] * areas
    k = np.where(is_normal[None, :], kn[:, None], kt[:, None]).ravel()
    if interface_damping is None:
        c = 2.0 * interface_damping_ratio * np.sqrt(k * mass[soil_dofs])
    else:
        cn, ct = interface_damping[0] * areas, interface_damping[1] * areas
        c = np.where(is_normal[None, :], cn[:, None], ct[:, None]).ravel()
    interface = Interface(
        track_dofs=track_dofs.astype(np.int64),
        soil_dofs=soil_dofs.astype(np.int64),
        stiffness=k,
        damping=c,
        pair=np.repeat(np.arange(p), nc),
        normal=np.tile(is_normal, p),
        gap=np.array(gaps, dtype=np.float64),
        unilateral=bool(free.all()) if free.all() or not free.any() else free.copy(),
    )
    return CoupledModel(
        track_mesh=tmesh,
        track=track,
        soil_mesh=smesh,
        soil_mass=mass,
        soil_stiffness=K.tocsr(),
        soil_damping=sp.csr_matrix(C),
        soil_gravity=gravity_load(mesh, mats, elements=elements),
        fixed_dynamic=fixed_dynamic,
        fixed_static=fixed_static,
        interface=interface,
        track_nodes=nodes,
        soil_nodes=soil_nodes,
        areas=areas,
        soil_elements=elements,
        soil_cell_rayleigh=cell_rayleigh,
        soil_dashpots=sp.csr_matrix(dashpots),
        soil_springs=springs if springs.nnz else None,
        embedded_dofs=embedded_dofs,
        embedded_gravity=embedded_gravity,
    )
