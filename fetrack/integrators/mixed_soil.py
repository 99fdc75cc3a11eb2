"""Mixed integration of track (Newmark) + substructure (Zhai) + optional vehicle (Zhai).

docs/design.md §2, "coupling within a step". Per step ``t_n → t_{n+1}``:

1. the explicit subsystems predict: the soil's ``u_s, v_s`` and the vehicle's ``q, q̇`` at
   ``t_{n+1}`` (Zhai's predictor needs no force at ``t_{n+1}``);
2. the track is solved at ``t_{n+1}``. Each interface row ``j`` (one direction of one pair of
   superposed nodes: a sleeper/slab node and the solid top node under it) is a spring–dashpot
   ``k_j, c_j``; the force on the track is

       P_j = −k_j (u_t − u_s + g_j) − c_j (v_t − v_s)        (g_j: initial gap, normal rows)

   The track's side is implicit: ``k_j`` and ``c_j`` are in the track's Newmark matrices
   (``K + K_x``, ``C + C_x``), so the constant effective matrix
   ``K_eff = K + K_x + γ/(βΔt)(C + C_x) + M/(βΔt²)`` holds the interface and is factorised
   once; the soil's predicted ``k_j (u_s − g_j) + c_j v_s`` goes to the right-hand side. The
   Hertz contacts are condensed exactly on that system as in :mod:`fetrack.integrators.mixed`
   (:func:`~fetrack.integrators.mixed.solve_contact`);
3. the interface forces at ``t_{n+1}`` (``−P`` on the soil) give the soil's accelerations
   (Zhai correction), the contact forces the vehicle's.

**Unilateral interface** (tension cut-off): a pair whose normal force ``P`` (compression
positive) would be negative is *open*: all its rows carry zero force, its dashpot included, so
a dashpot never glues separating nodes. An open pair's spring–dashpot, which ``K_eff`` still
holds, is removed *exactly* by moving it to the right-hand side: with ``E_O`` the rows of the
open set and ``D = k + γ/(βΔt) c``, the system ``(K_eff − E_O D E_Oᵀ) u = r`` is solved against
a factorised base (``K_eff`` itself, or ``K_eff`` without the rows open when the base was last
moved) plus a Woodbury update over the few rows that differ from the base, whose columns are
cached (:mod:`fetrack.integrators.open_rows`): the update never holds more than
``open_capacity`` rows, however many sleepers lift off. The open set is found by an
active-set iteration inside the step (open a pair in tension, close an open pair whose trial
force is compressive, repeat until the set no longer changes: the step then satisfies the
clipped law exactly); its count is reported as ``interface_iterations``.

**Implicit solid layers** (:class:`~fetrack.integrators.partition.ImplicitSoil`): solid DOFs
may join the Newmark system. Its unknowns are then the track's ``n_t`` DOFs followed by the
``n_i`` implicit solid DOFs; the solid coupling blocks ``K_IE``, ``C_IE`` load it with the
explicit prediction and the explicit soil sees the implicit solution through its own ``K u``
(the implicit DOFs are held in the explicit integrator and overwritten with the implicit
solution every step). An interface row whose solid DOF is implicit is a spring–dashpot between
two implicit DOFs (its vector ``b = e_track − e_solid`` in the Woodbury update).

Units: SI. Track vectors are on the reduced track DOFs (``n_t``), soil vectors on the solid
DOFs ``3·node + c`` (``n_s``), vehicle vectors on the vehicle DOFs.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property
from time import perf_counter
from typing import Any, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from fetrack.errors import SolverError
from fetrack.integrators.compiled_step import (
    MAX_BANDWIDTH,
    CompiledTrackStep,
    bandwidth_permutation,
    compiled_step_unavailable,
)
from fetrack.integrators.mixed import ContactRows, rows_dot, solve_contact
from fetrack.integrators.newmark import Newmark, NewmarkParameters, NewmarkState
from fetrack.integrators.open_rows import OpenRows, rows_matrix
from fetrack.integrators.partition import ImplicitSoil
from fetrack.integrators.zhai import CsrOperator, LinearOperator, Zhai, ZhaiState
from fetrack.linsolve import SolverKind
from fetrack.vehicle.base import VehicleModel
from fetrack.vehicle.contact import HertzContact

__all__ = ["Interface", "TrackSoilIntegrator", "TrackSoilState", "VehiclePart"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def _operator(a: sp.spmatrix | NDArray[np.float64] | LinearOperator) -> LinearOperator:
    """A sparse (or dense) matrix as a :class:`CsrOperator`; an operator as it is."""
    if sp.issparse(a) or isinstance(a, np.ndarray):
        return CsrOperator(sp.csr_matrix(a))
    if not (hasattr(a, "shape") and callable(getattr(a, "apply", None))):
        raise TypeError(
            f"soil operator: expected a sparse matrix or an object with shape and apply(), "
            f"got {type(a).__name__}"
        )
    return a


@dataclass(frozen=True)
class Interface:
    """Track–substructure spring–dashpots, one *row* per direction of each node pair.

    Parameters
    ----------
    track_dofs
        ``(m,)`` reduced track DOF of each row.
    soil_dofs
        ``(m,)`` solid DOF (``3·node + c``) of each row; ``-1``: the row's other side is the
        fixed ground (a tension-free spring to a rigid or settled base, its settlement in
        ``gap``) or the track DOF ``track_partner``.
    stiffness, damping
        ``(m,)`` ``k_j`` (N/m) and ``c_j`` (N·s/m).
    pair
        ``(m,)`` index of the pair each row belongs to, ``0 … p−1``.
    normal
        ``(m,)`` whether the row is the pair's normal (vertical) direction; each pair has one.
    gap
        ``(p,)`` initial gap of each pair, m (≥ 0): in the undeformed geometry the track node
        sits ``gap`` above contact, so the pair engages once ``u_t − u_s ≤ −gap`` (use it with
        ``unilateral``; a bilateral pair with a gap is a spring pre-stressed by ``k·gap``).
    unilateral
        Tension cut-off: pairs in tension carry no force (any direction). One flag for all
        pairs, or ``(p,)`` flags (e.g. bilateral pairs of an embedded slab beside
        tension-free sleeper pairs).
    track_partner
        ``(m,)`` a second *track* DOF of each row, or ``-1`` (``None``: none). A row with one
        is a spring–dashpot between two track DOFs (a sleeper on a ballast block of the
        track model, :mod:`fetrack.mesh.ballast_blocks`); its ``soil_dofs`` entry must be
        ``-1``.
    soil_tie
        ``(m, n_s)`` sparse, or ``None``: the solid motion each row's lower end follows,
        ``u_low = soil_tie · u_s`` (a track node tied to the point of a solid face under it
        with the face's shape functions, :mod:`fetrack.model.surface_tie`; the row's force
        acts on the solid as ``soil_tieᵀ`` times it, the consistent load, so the coupling
        stays symmetric). ``None``: ``u_low = u_s[soil_dofs]``. With a tie, ``soil_dofs`` holds
        the DOF of the row's largest weight (used only to find implicit partners, which a
        tie does not support).
    """

    track_dofs: IntArray
    soil_dofs: IntArray
    stiffness: FloatArray
    damping: FloatArray
    pair: IntArray
    normal: NDArray[np.bool_]
    gap: FloatArray
    unilateral: bool | NDArray[np.bool_] = False
    track_partner: IntArray | None = None
    soil_tie: sp.csr_matrix | None = None

    def __post_init__(self) -> None:
        m = np.asarray(self.track_dofs).size
        for name in ("soil_dofs", "stiffness", "damping", "pair", "normal"):
            if np.asarray(getattr(self, name)).shape != (m,):
                raise ValueError(f"Interface.{name}: shape must be ({m},)")
        p = self.n_pairs
        if np.asarray(self.gap).shape != (p,):
            raise ValueError(f"Interface.gap: shape must be ({p},)")
        if (
            np.bincount(np.asarray(self.pair)[np.asarray(self.normal)], minlength=p).min(initial=1)
            != 1
            or np.sum(self.normal) != p
        ):
            raise ValueError("Interface.normal: each pair needs exactly one normal row")
        if np.any(np.asarray(self.stiffness) < 0) or np.any(np.asarray(self.damping) < 0):
            raise ValueError("Interface: stiffness and damping must be >= 0")
        if np.any(np.asarray(self.gap) < 0):
            raise ValueError("Interface.gap: must be >= 0 (m)")
        if np.ndim(self.unilateral) and np.shape(self.unilateral) != (p,):
            raise ValueError(f"Interface.unilateral: one flag or shape ({p},)")
        if self.track_partner is not None:
            if np.asarray(self.track_partner).shape != (m,):
                raise ValueError(f"Interface.track_partner: shape must be ({m},)")
            if np.any((np.asarray(self.track_partner) >= 0) & (np.asarray(self.soil_dofs) >= 0)):
                raise ValueError("Interface: a row with a track_partner has soil_dofs = -1")
        if self.soil_tie is not None and self.soil_tie.shape[0] != m:
            raise ValueError(f"Interface.soil_tie: must have {m} rows")

    def soil_side(self, u_s: FloatArray) -> FloatArray:
        """``(m,)`` the solid displacement (or velocity) at each row's lower end (0 where the
        lower end is the ground or a track DOF), from a solid vector ``(n_s,)``."""
        u = np.asarray(u_s, dtype=np.float64)
        if self.soil_tie is not None:
            return np.asarray(self.soil_tie @ u, dtype=np.float64)
        s = np.asarray(self.soil_dofs)
        return np.where(s >= 0, u[np.maximum(s, 0)], 0.0)

    def soil_scatter(self, values: FloatArray, n_soil: int) -> FloatArray:
        """``(n_s,)`` the row values ``(m,)`` (forces on the lower ends, or stiffnesses for a
        diagonal bound) summed on the solid DOFs; rows without a solid DOF add nothing.

        With a tie each value is spread with the row's weights (``soil_tieᵀ · values``).
        For stiffnesses this is the row sums of ``tieᵀ diag(k) tie`` (weights ≥ 0 summing to
        1), a diagonal that bounds that matrix from above (Jensen), so stability bounds that
        use it stay conservative."""
        v = np.asarray(values, dtype=np.float64)
        if self.soil_tie is not None:
            return np.asarray(self.soil_tie.T @ v, dtype=np.float64)
        s = np.asarray(self.soil_dofs)
        on = s >= 0
        return np.bincount(s[on], weights=v[on], minlength=n_soil).astype(np.float64)

    @property
    def unilateral_pairs(self) -> NDArray[np.bool_]:
        """``(p,)`` whether each pair is tension-free."""
        return np.broadcast_to(np.asarray(self.unilateral, dtype=bool), (self.n_pairs,))

    @property
    def n_rows(self) -> int:
        """Number of rows ``m``."""
        return int(np.asarray(self.track_dofs).size)

    @property
    def n_pairs(self) -> int:
        """Number of pairs ``p``."""
        return int(np.max(self.pair, initial=-1)) + 1

    @property
    def row_gap(self) -> FloatArray:
        """``(m,)`` gap of each row (the pair's gap on its normal row, 0 otherwise), m."""
        return np.where(self.normal, np.asarray(self.gap)[self.pair], 0.0)

    def track_matrices(self, n_track: int) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """``K_x`` and ``C_x`` ``(n_t, n_t)``: the interface on the track's side."""
        d = self.track_dofs
        kx = sp.csr_matrix((self.stiffness, (d, d)), shape=(n_track, n_track))
        cx = sp.csr_matrix((self.damping, (d, d)), shape=(n_track, n_track))
        return kx, cx


@dataclass(frozen=True)
class VehiclePart:
    """The vehicle of a coupled run and its wheel–rail contacts (see
    :class:`fetrack.integrators.mixed.VehicleTrackIntegrator` for the meaning of each)."""

    vehicle: VehicleModel
    contact: HertzContact
    contact_rows: ContactRows
    wheel_x: Callable[[float], FloatArray]
    irregularity: Callable[[FloatArray], FloatArray]


@dataclass(frozen=True, eq=False)
class TrackSoilState:
    """State at ``time``.

    ``implicit`` is the Newmark state of the implicit system (track DOFs, then the implicit
    solid DOFs, if any); :attr:`track` its track part. The soil state ``soil`` covers every
    solid DOF (implicit ones included, copied from the implicit solution).
    ``interface_force`` ``(m,)`` force on the *track* of each interface row, N (normal rows:
    compression positive; zero on open pairs); ``open`` ``(p,)`` open pairs; ``contact_force``,
    ``compression`` ``(w,)`` (empty without a vehicle); ``iterations`` the Hertz Newton
    iterations and ``interface_iterations`` the active-set passes of the step that produced
    the state. ``slip`` ``(m,)`` is where each tangential row's spring is unstretched (the
    relative tangential displacement at which its pair last closed, m; zero on normal rows and
    on pairs that never opened), or ``None`` for all zero.
    """

    time: float
    implicit: NewmarkState
    soil: ZhaiState
    vehicle: ZhaiState | None
    interface_force: FloatArray
    open: NDArray[np.bool_]
    contact_force: FloatArray
    compression: FloatArray
    iterations: int = 0
    interface_iterations: int = 0
    n_track: int = -1
    slip: FloatArray | None = None

    @cached_property
    def track(self) -> NewmarkState:
        """The track part of :attr:`implicit` (``n_t`` DOFs)."""
        st = self.implicit
        if self.n_track < 0 or self.n_track == st.n:
            return st
        n = self.n_track
        return NewmarkState(st.time, st.displacement[:n], st.velocity[:n], st.acceleration[:n])


class TrackSoilIntegrator:
    """Track (Newmark) on a substructure (Zhai), optionally with a vehicle (Zhai).

    Parameters
    ----------
    track_mass, track_damping, track_stiffness
        ``(n_t, n_t)`` track operators (damping may be ``None``), without the interface.
    soil_mass
        ``(n_s,)`` lumped solid masses per DOF, kg.
    soil_stiffness, soil_damping
        ``(n_s, n_s)`` solid operators (damping: Rayleigh + boundary dashpots, or ``None``):
        sparse matrices (wrapped in :class:`~fetrack.integrators.zhai.CsrOperator`) or any
        operator with ``shape`` and ``apply`` (optionally ``apply_combined``), e.g. the
        matrix-free kernel of :meth:`fetrack.model.coupled.CoupledModel.soil_stiffness_operator`
        (about 9× faster than CSR on large meshes; the results agree to round-off).
    interface
        The spring–dashpots between them.
    dt
        Time step, s (below the soil's stable step with the interface included:
        :meth:`fetrack.model.coupled.CoupledModel.soil_stable_time_step`).
    soil_constrained
        Solid DOFs held fixed.
    track_force, soil_force
        ``t -> (n_t,)`` / ``t -> (n_s,)`` external loads (gravity, point loads), N.
    vehicle
        Optional vehicle and contacts.
    parameters, solver
        Newmark parameters and the factorisation backend of the track.
    max_interface_iterations
        Limit of the active-set passes per step.
    implicit_soil
        Solid DOFs integrated with the track (module docstring), or ``None``.
    open_capacity
        Most open rows held as a low-rank update of the factorised effective matrix; beyond
        that the base is refactorised with the current open set
        (:class:`~fetrack.integrators.open_rows.OpenRows`).
    compiled
        Step with :class:`~fetrack.integrators.compiled_step.CompiledTrackStep` (the same
        step, its track arithmetic compiled, the track solved with a banded Cholesky factor):
        ``True`` (``ValueError`` when the model is not one it serves), ``False`` (numpy), or
        ``None``: compiled when the model is one it serves and its bandwidth is at most
        :data:`~fetrack.integrators.compiled_step.MAX_BANDWIDTH`.
    overlap
        Compute the explicit soil's restoring force ``K u + C v`` at the predicted state on a
        second thread while the main thread solves the implicit system (its back-substitution
        releases the GIL, as do fetrack's numba kernels). The implicit solid DOFs' share is
        then corrected by ``K_EIᵀ Δu_I + C_EIᵀ Δv_I`` (their solved minus predicted motion):
        the same step as without it, to round-off. A linear soil only (a Mohr–Coulomb
        operator updates its state when applied: ``ValueError``); not with the compiled step.
    """

    def __init__(
        self,
        track_mass: sp.spmatrix,
        track_damping: sp.spmatrix | None,
        track_stiffness: sp.spmatrix,
        soil_mass: ArrayLike,
        soil_stiffness: sp.spmatrix | LinearOperator,
        soil_damping: sp.spmatrix | LinearOperator | None,
        interface: Interface,
        dt: float,
        *,
        soil_constrained: ArrayLike | None = None,
        track_force: Callable[[float], FloatArray] | None = None,
        soil_force: Callable[[float], FloatArray] | None = None,
        vehicle: VehiclePart | None = None,
        parameters: NewmarkParameters | None = None,
        solver: SolverKind | str = SolverKind.AUTO,
        max_interface_iterations: int = 50,
        implicit_soil: ImplicitSoil | None = None,
        open_capacity: int = 256,
        compiled: bool | None = False,
        overlap: bool = False,
    ) -> None:
        n_t = int(track_stiffness.shape[0])
        m_s = np.asarray(soil_mass, dtype=np.float64)
        self.interface = interface
        self.implicit_soil = implicit_soil
        imp = implicit_soil
        n_i = 0 if imp is None else imp.n_dofs
        n = n_t + n_i
        # the implicit partner of each interface row: its solid DOF in the implicit system
        partner = np.full(interface.n_rows, -1, dtype=np.int64)
        held = np.zeros(0, dtype=np.int64)
        if imp is not None and n_i:
            if interface.soil_tie is not None:
                raise NotImplementedError(
                    "implicit solid layers under a track tied to the faces of a user mesh "
                    "(interface.soil_tie): not implemented; integrate the mesh explicitly"
                )
            where = np.full(m_s.size, -1, dtype=np.int64)
            where[imp.dofs] = n_t + np.arange(n_i)
            on_soil = interface.soil_dofs >= 0
            partner[on_soil] = where[interface.soil_dofs[on_soil]]
            held = imp.dofs
        if interface.track_partner is not None:
            own = np.asarray(interface.track_partner, dtype=np.int64)
            partner = np.where(own >= 0, own, partner)
        self._partner = partner
        self._imp_rows = np.flatnonzero(partner >= 0)
        # rows whose other side is an explicit solid DOF (not the ground)
        self._exp_rows = np.flatnonzero((partner < 0) & (interface.soil_dofs >= 0))
        kx, cx = self._interface_matrices(n)
        if imp is not None and n_i:
            mass = sp.block_diag([sp.csr_matrix(track_mass), sp.diags(imp.mass)], format="csr")
            tdamp = (
                sp.csr_matrix((n_t, n_t)) if track_damping is None else sp.csr_matrix(track_damping)
            )
            damping = sp.block_diag([tdamp, imp.damping], format="csr") + cx
            stiffness = sp.block_diag([sp.csr_matrix(track_stiffness), imp.stiffness], format="csr")
        else:
            mass, stiffness = track_mass, track_stiffness
            damping = cx if track_damping is None else sp.csr_matrix(track_damping) + cx
        self.track = Newmark(mass, damping, stiffness, dt, parameters, solver, extra_stiffness=kx)
        constrained = np.zeros(0, dtype=np.int64)
        if soil_constrained is not None:
            constrained = np.asarray(soil_constrained, dtype=np.int64).ravel()
        self.soil = Zhai(
            m_s,
            _operator(soil_stiffness),
            None if soil_damping is None else _operator(soil_damping),
            dt,
            constrained=np.union1d(constrained, held) if held.size else soil_constrained,
        )
        self.n_track, self.n_soil, self.n_implicit = n_t, m_s.size, n
        zt, zs = np.zeros(n_t), np.zeros(m_s.size)
        self.track_force = track_force if track_force is not None else (lambda t: zt)
        self.soil_force = soil_force if soil_force is not None else (lambda t: zs)
        self.vehicle = vehicle
        if vehicle is not None:
            v = vehicle.vehicle
            self.vehicle_zhai: Zhai | None = Zhai(
                v.mass_diagonal,
                CsrOperator(sp.csr_matrix(v.stiffness)),
                CsrOperator(sp.csr_matrix(v.damping)),
                dt,
            )
            self._B = np.asarray(v.wheel_incidence, dtype=np.float64)
        else:
            self.vehicle_zhai = None
            self._B = np.zeros((0, 0))
        self.max_interface_iterations = int(max_interface_iterations)
        p = self.track.parameters
        self._c1 = p.gamma / (p.beta * dt)
        self._c4 = p.gamma / p.beta - 1.0
        self._c5 = 0.5 * dt * (p.gamma / p.beta - 2.0)
        # the open rows' low-rank update against a factorised base (and the wheels' columns)
        self._rows = OpenRows(
            self.track.effective_matrix,
            self.track.solve_effective,
            interface.track_dofs,
            partner,
            interface.stiffness + self._c1 * interface.damping,
            solver=self.track.factorization.kind,
            capacity=open_capacity,
        )
        # wall time per part, s (vehicle, track solve with iterations, substructure)
        self.timing = {"vehicle": 0.0, "track": 0.0, "substructure": 0.0, "steps": 0.0}
        self.max_open_pairs = 0  # most pairs open at the end of a step so far
        self._row_gap = -interface.row_gap  # P = −k (u_t − u_s − _row_gap) − c (v_t − v_s)
        self._tangential = ~np.asarray(interface.normal, dtype=bool)
        self.compiled_step = _compiled_step(self, compiled, open_capacity)
        self._overlap: ThreadPoolExecutor | None = None
        self._pending: Future[Any] | None = None  # a restoring force not consumed (a failed step)
        if overlap:
            self._start_overlap()

    def _start_overlap(self) -> None:
        if self.compiled_step is not None:
            raise ValueError("overlap: not with the compiled step (analysis.mixed_step)")
        if self._stateful_soil() is not None:
            raise ValueError(
                "overlap: the soil operator keeps a state (Mohr–Coulomb) and cannot be "
                "applied ahead of the track solve; use a linear soil or overlap = false"
            )
        imp = self.implicit_soil
        if imp is not None and imp.n_dofs:
            self._kie_t = sp.csr_matrix(imp.coupling_stiffness.T)
            self._cie_t = sp.csr_matrix(imp.coupling_damping.T)
        self._overlap = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fetrack-soil")

    def _drop_pending(self) -> None:
        """Wait for and discard a restoring force a failed step left behind."""
        job, self._pending = self._pending, None
        if job is not None:
            # a failure of the job itself: the failed step has reported its own error
            with contextlib.suppress(Exception):
                self.soil.discard_terms(job.result())

    @property
    def dt(self) -> float:
        """Time step, s."""
        return self.track.dt

    @property
    def partner(self) -> IntArray:
        """``(m,)`` each interface row's second implicit DOF, or ``-1``."""
        return self._partner

    @property
    def vehicle_incidence(self) -> FloatArray:
        """``(w, n_v)`` ``B``: the wheels' heights ``B q`` (empty without a vehicle)."""
        return self._B

    def close(self) -> None:
        """Release the track factorisations (and the overlap thread)."""
        self._drop_pending()
        if self._overlap is not None:
            self._overlap.shutdown()
            self._overlap = None
        self._rows.close()
        self.track.close()

    def _stateful_soil(self) -> Any:
        """The soil operator when it keeps a state of its own (a nonlinear soil, whose
        ``checkpoint_state`` a checkpoint saves), else ``None``."""
        op: Any = self.soil.stiffness
        op = getattr(op, "base", op)  # a PlusSprings wrapper
        return op if callable(getattr(op, "checkpoint_state", None)) else None

    def checkpoint_state(self) -> dict[str, Any]:
        """What a resumed run needs beyond the step state: the open rows' base and caches
        (:class:`~fetrack.integrators.open_rows.OpenRows`) or the compiled step's state, the
        lift-off counter and the soil operator's own state (the Mohr–Coulomb cells' stresses),
        if any."""
        if self.compiled_step is not None:
            return {
                "max_open_pairs": self.max_open_pairs,
                "compiled": self.compiled_step.checkpoint_state(),
            }
        out: dict[str, Any] = {
            "max_open_pairs": self.max_open_pairs,
            "rows": self._rows.checkpoint_state(),
        }
        soil = self._stateful_soil()
        if soil is not None:
            out["soil_operator"] = soil.checkpoint_state()
        return out

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Take back what :meth:`checkpoint_state` saved."""
        self.max_open_pairs = int(state["max_open_pairs"])
        if ("compiled" in state) != (self.compiled_step is not None):
            raise ValueError(
                "checkpoint: written by the other step kernel (analysis.mixed_step); resume "
                "with the one that wrote it"
            )
        if self.compiled_step is not None:
            self.compiled_step.restore_checkpoint_state(state["compiled"])
            return
        self._rows.restore_checkpoint_state(state["rows"])
        soil = self._stateful_soil()
        if (soil is None) != ("soil_operator" not in state):
            raise ValueError("checkpoint and run disagree on a stateful (nonlinear) soil")
        if soil is not None:
            soil.restore_checkpoint_state(state["soil_operator"])

    @property
    def rebases(self) -> int:
        """How often the open rows' base was refactorised (or reset to ``K_eff``)."""
        if self.compiled_step is not None:
            return self.compiled_step.rebases
        return self._rows.rebases

    # ------------------------------------------------------------------ helpers
    def _interface_matrices(self, n: int) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """``K_x``, ``C_x`` ``(n, n)``: each row's ``k b bᵀ``, ``c b bᵀ`` in the implicit
        system (``b = e_track`` or ``e_track − e_partner``)."""
        itf = self.interface
        return (
            rows_matrix(itf.track_dofs, self._partner, itf.stiffness, n),
            rows_matrix(itf.track_dofs, self._partner, itf.damping, n),
        )

    def _b_dot(self, x: FloatArray) -> FloatArray:
        """``bᵀ x`` of every row for implicit-system vectors ``x`` ``(n,)`` or ``(n, k)``."""
        return self._rows.b_dot(x)

    def _scatter_b(self, f: FloatArray, values: FloatArray) -> None:
        """``f += B values`` (each row's value on its track DOF, minus on its partner)."""
        self._rows.scatter(f, values)

    def _nt(self, x: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        assert self.vehicle is not None
        dofs, coef, active = self.vehicle.contact_rows(x)
        nt = np.zeros((self.n_implicit, dofs.shape[0]))
        for j in np.flatnonzero(active):
            np.add.at(nt[:, j], dofs[j], coef[j])
        return nt, active

    def _other_side(self, u_s: FloatArray, v_s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(m,)`` explicit solid displacement and velocity of each row (0 on implicit
        partners, whose motion is in ``bᵀ u``)."""
        itf = self.interface
        s = itf.soil_dofs
        if itf.soil_tie is not None:  # no implicit partner with a tie (checked at __init__)
            return itf.soil_side(u_s), itf.soil_side(v_s)
        r = self._exp_rows
        us, vs = np.zeros(s.size), np.zeros(s.size)
        us[r] = u_s[s[r]]
        vs[r] = v_s[s[r]]
        return us, vs

    def forces(
        self, u_t: FloatArray, v_t: FloatArray, u_s: FloatArray, v_s: FloatArray
    ) -> FloatArray:
        """``(m,)`` bilateral spring–dashpot force on the track of every row, N.

        ``u_t``, ``v_t`` are implicit-system vectors (``(n_t + n_i,)``; the track alone when
        no solid DOF is implicit); ``u_s``, ``v_s`` solid vectors."""
        itf = self.interface
        us, vs = self._other_side(u_s, v_s)
        return -itf.stiffness * (self._b_dot(u_t) - us - self._row_gap) - itf.damping * (
            self._b_dot(v_t) - vs
        )

    def soil_load(self, t: float, track_side_force: FloatArray) -> FloatArray:
        """External soil load at ``t`` plus the interface reactions ``−P`` on explicit solid
        DOFs, N."""
        f = np.array(self.soil_force(t), dtype=np.float64)
        itf = self.interface
        if itf.soil_tie is not None:
            return f - itf.soil_scatter(track_side_force, f.size)
        r = self._exp_rows
        np.add.at(f, itf.soil_dofs[r], -track_side_force[r])
        return f

    def _implicit_load(
        self, t: float, f_track: FloatArray, u_s: FloatArray, v_s: FloatArray
    ) -> FloatArray:
        """External load of the implicit system: the track's, then the implicit solid DOFs'
        (their share of the solid load minus the explicit coupling ``K_IE u + C_IE v``)."""
        imp = self.implicit_soil
        if imp is None or not imp.n_dofs:
            return f_track
        f_s = np.asarray(self.soil_force(t), dtype=np.float64)[imp.dofs]
        f_s = f_s - imp.coupling_stiffness @ u_s - imp.coupling_damping @ v_s
        return np.concatenate([f_track, f_s])

    def _open_from(self, force: FloatArray) -> NDArray[np.bool_]:
        itf = self.interface
        free = itf.unilateral_pairs
        if not free.any():
            return np.zeros(itf.n_pairs, dtype=bool)
        normal_force = np.zeros(itf.n_pairs)
        normal_force[itf.pair[itf.normal]] = force[itf.normal]
        return (normal_force < 0.0) & free

    # ------------------------------------------------------------------ protocol
    def init(
        self,
        track_u: FloatArray,
        soil_u: FloatArray,
        vehicle_q: FloatArray | None = None,
        contact_force: FloatArray | None = None,
        t0: float = 0.0,
    ) -> TrackSoilState:
        """State at ``t0`` from displacements in equilibrium (velocities zero).

        ``track_u`` ``(n_t,)`` and ``soil_u`` ``(n_s,)``: the implicit solid DOFs take their
        values from ``soil_u``."""
        itf = self.interface
        u_s = np.array(soil_u, dtype=np.float64)
        zs = np.zeros(self.n_soil)
        u_i = np.array(track_u, dtype=np.float64)
        imp = self.implicit_soil
        if imp is not None and imp.n_dofs:
            u_i = np.concatenate([u_i, u_s[imp.dofs]])
        zi = np.zeros(self.n_implicit)
        p_all = self.forces(u_i, zi, u_s, zs)
        is_open = self._open_from(p_all)
        p_eff = np.where(is_open[itf.pair], 0.0, p_all)
        f_i = self._implicit_load(t0, np.array(self.track_force(t0), dtype=np.float64), u_s, zs)
        # K_x u sits on the left in Newmark.init: add it back, plus the actual force
        kx, _ = self._interface_matrices(self.n_implicit)
        f_i = f_i + kx @ u_i
        self._scatter_b(f_i, p_eff)
        vstate = None
        force = np.zeros(0)
        delta = np.zeros(0)
        if self.vehicle is not None:
            assert self.vehicle_zhai is not None and vehicle_q is not None
            force = np.asarray(contact_force, dtype=np.float64)
            x = self.vehicle.wheel_x(t0)
            nt, _active = self._nt(x)
            f_i -= nt @ force
            v = self.vehicle.vehicle
            vstate = self.vehicle_zhai.init(
                vehicle_q, np.zeros(v.n_dofs), v.gravity_force + self._B.T @ force, t0
            )
            delta = nt.T @ u_i + self.vehicle.irregularity(x) - self._B @ np.asarray(vehicle_q)
        tstate = self.track.init(u_i, zi, f_i, t0)
        sstate = self.soil.init(u_s, zs, self.soil_load(t0, p_eff), t0)
        return TrackSoilState(
            t0, tstate, sstate, vstate, p_eff, is_open, force, delta, 0, 0, self.n_track
        )

    def step(self, state: TrackSoilState) -> TrackSoilState:
        """Advance one step (see the module docstring)."""
        if self.compiled_step is not None:
            return self.compiled_step.step(state)
        itf = self.interface
        k, c = itf.stiffness, itf.damping
        t1 = state.time + self.dt
        clock = perf_counter()
        us1, vs1 = self.soil.predict(state.soil)
        if self._overlap is not None:
            self._drop_pending()
            self._pending = self._overlap.submit(self.soil.restoring_terms, us1, vs1)
        t_soil = perf_counter() - clock
        t_vehicle = 0.0
        clock = perf_counter()
        ext_u, ext_v = self._other_side(us1, vs1)
        rest = self._row_gap if state.slip is None else self._row_gap + state.slip
        soil_side = k * (ext_u + rest) + c * ext_v
        f_t = self._implicit_load(t1, np.array(self.track_force(t1), dtype=np.float64), us1, vs1)
        # the explicit side's share of each row (and the gap pre-stress of implicit rows);
        # f_t is a fresh array (track_force copied, or the concatenation)
        self._scatter_b(f_t, soil_side)
        rhs = self.track.effective_rhs(state.implicit, f_t)
        w = 0
        vehicle = self.vehicle
        if vehicle is not None:
            assert self.vehicle_zhai is not None and state.vehicle is not None
            q1, qd1 = self.vehicle_zhai.predict(state.vehicle)
            x = vehicle.wheel_x(t1)
            dofs, coef, active = vehicle.contact_rows(x)
            w = dofs.shape[0]
            irr = vehicle.irregularity(x)
        tr = state.implicit
        hist = self._b_dot(
            self._c1 * tr.displacement + self._c4 * tr.velocity + self._c5 * tr.acceleration
        )
        # an open row's full force, −(D bᵀu − g), moved to the right-hand side
        g_row = soil_side + c * hist
        rows_sys = self._rows
        is_open = state.open.copy()
        force = state.contact_force
        delta = np.zeros(0)
        its_total = 0
        sweep = 0
        stale = True
        for _ in range(self.max_interface_iterations):
            sweep += 1
            open_rows = is_open[itf.pair]
            if rows_sys.fit(open_rows) or stale:
                # the solution against the base K_b (its open rows' forces on the right):
                # one back-substitution, the wheels' columns from the cache
                rhs_b = rhs.copy()
                if rows_sys.base.any():
                    rows_sys.scatter(rhs_b, -np.where(rows_sys.base, g_row, 0.0))
                y0 = rows_sys.solve(rhs_b)
                by0 = self._b_dot(y0)
                if w:
                    gw = rows_sys.dof_columns.combine(dofs, coef, active)
                    bgw = self._b_dot(gw)
                    ny0 = rows_dot(dofs, coef, active, y0)
                    ngw = rows_dot(dofs, coef, active, gw)
                stale = False
            upd = rows_sys.update(open_rows)
            # u = u0 − g F with u0 = y0 − H_Δ z0 and g = G_w − H_Δ Z1 (module open_rows)
            if upd.size:
                cap = rows_sys.projections[upd.rows][:, upd.slots]
                d_rows = upd.sign * (k[upd.rows] + self._c1 * c[upd.rows])
                g_hat = -upd.sign * g_row[upd.rows]
                s_mat = np.diag(1.0 / d_rows) + cap
                a_vec = by0[upd.rows] - cap @ g_hat
                if w:
                    # float64 operands, a float64 solution; numpy's stubs say floating[Any]
                    sol = cast(
                        FloatArray, np.linalg.solve(s_mat, np.column_stack([a_vec, bgw[upd.rows]]))
                    )
                    z0, z1 = g_hat + sol[:, 0], sol[:, 1:]
                else:
                    z0 = g_hat + np.linalg.solve(s_mat, a_vec)
                bu0 = by0 - rows_sys.project(upd, z0)
            else:
                z0 = np.zeros(0)
                bu0 = by0
            if w:
                if upd.size:
                    nh = rows_dot(dofs, coef, active, rows_sys.columns)[:, upd.slots]
                    compliance = ngw - nh @ z1
                    delta0 = ny0 - nh @ z0
                    bg = bgw - rows_sys.project(upd, z1)
                else:
                    compliance, delta0, bg = ngw, ny0, bgw
                delta0 = delta0 + irr - self._B @ q1
                assert vehicle is not None  # w > 0: there are wheels
                # off the modelled track a wheel's rows are zero: it rides on a rigid rail
                force, delta, its = solve_contact(
                    delta0, compliance, vehicle.contact, np.ones_like(active), state.contact_force
                )
                its_total += its
                bu = bu0 - bg @ force
            else:
                bu = bu0
            v_rows = self._c1 * bu - hist
            p_all = -k * (bu - ext_u - rest) - c * (v_rows - ext_v)
            new_open = self._open_from(p_all)
            if np.array_equal(new_open, is_open):
                break
            is_open = new_open
        else:
            raise SolverError(
                f"track–substructure interface: the open/closed set did not settle in "
                f"{self.max_interface_iterations} passes at t = {t1:.6g} s"
            )
        u1 = y0
        if w:
            u1 = u1 - gw @ force
        if upd.size:
            u1 = u1 - rows_sys.combine(upd, z0 - z1 @ force if w else z0)
        p_eff = np.where(is_open[itf.pair], 0.0, p_all)
        self.max_open_pairs = max(self.max_open_pairs, int(np.count_nonzero(is_open)))
        # An open pair's tangential springs follow the separated nodes, so that a pair that
        # closes again sticks where it lands: without this, the springs would recall the
        # tangential offset of the last contact and strike the sleeper sideways on landing.
        slip = state.slip
        moving = self._tangential & is_open[itf.pair]
        if moving.any():
            slip = np.zeros(itf.n_rows) if slip is None else slip.copy()
            slip[moving] = bu[moving] - ext_u[moving]
        tstate = self.track.finish(state.implicit, u1, t1)
        t_track = perf_counter() - clock
        clock = perf_counter()
        imp = self.implicit_soil
        restoring = None
        if self._pending is not None:
            restoring, self._pending = self._pending.result(), None
        if imp is not None and imp.n_dofs:
            u_i = tstate.displacement[self.n_track :]
            v_i = tstate.velocity[self.n_track :]
            if restoring is not None:
                # K u + C v was taken at the predicted implicit DOFs: add their correction
                r = restoring[0]
                r += self._kie_t @ (u_i - us1[imp.dofs])
                r += self._cie_t @ (v_i - vs1[imp.dofs])
            # the held implicit DOFs of the explicit soil follow the implicit solution
            us1[imp.dofs] = u_i
            vs1[imp.dofs] = v_i
        sstate = self.soil.correct(
            state.soil, us1, vs1, self.soil_load(t1, p_eff), restoring=restoring
        )
        t_soil += perf_counter() - clock
        clock = perf_counter()
        vstate = None
        if self.vehicle is not None:
            assert self.vehicle_zhai is not None and state.vehicle is not None
            vf = self.vehicle.vehicle.gravity_force + self._B.T @ force
            vstate = self.vehicle_zhai.correct(state.vehicle, q1, qd1, vf)
        t_vehicle += perf_counter() - clock
        tm = self.timing
        tm["vehicle"] += t_vehicle
        tm["track"] += t_track
        tm["substructure"] += t_soil
        tm["steps"] += 1
        return TrackSoilState(
            t1,
            tstate,
            sstate,
            vstate,
            p_eff,
            is_open,
            force,
            delta,
            its_total,
            sweep,
            self.n_track,
            slip,
        )


def _compiled_step(
    integ: TrackSoilIntegrator, compiled: bool | None, capacity: int
) -> CompiledTrackStep | None:
    """The compiled step of ``integ`` as ``compiled`` asks (see the class parameters)."""
    if compiled is False:
        return None
    why = compiled_step_unavailable(integ)
    if why is not None:
        if compiled:
            raise ValueError(f"the compiled step does not serve this model: {why}")
        return None
    if compiled is None:
        _, bw = bandwidth_permutation(integ.track.effective_matrix)
        if bw > MAX_BANDWIDTH:
            return None
    return CompiledTrackStep(integ, capacity, TrackSoilState)
