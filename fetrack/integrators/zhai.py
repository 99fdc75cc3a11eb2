"""Zhai's explicit two-step scheme (Zhai 1996, IJNME 39) with a lumped mass.

For ``M a + C v + K u = F(t)`` with a diagonal ``M`` the scheme advances ``(u_n, v_n, a_n,
a_{n−1})`` by

.. math::

    u_{n+1} &= u_n + v_n Δt + (1/2 + ψ) a_n Δt² − ψ a_{n−1} Δt²,

    v_{n+1} &= v_n + (1 + φ) a_n Δt − φ a_{n−1} Δt,

    a_{n+1} &= M^{-1} (F_{n+1} − C v_{n+1} − K u_{n+1}),

with ``ψ = φ = 0`` on the first step (no ``a_{−1}``). The damping force uses the *predicted*
velocity, so no linear system is solved even when ``C`` is not diagonal. With ``ψ = φ = 1/2`` the
displacement recurrence is the central difference one and the velocity one is the two-step
Adams–Bashforth rule: second order, stable for ``Δt ≤ Δt_cr`` given by
:mod:`fetrack.integrators.stability` (``ω Δt ≤ 2(√(1+4ξ²) − 2ξ)`` per mode).

The integrator follows an ``init`` / ``step`` protocol with an explicit, frozen
:class:`ZhaiState`; ``step`` is split into :meth:`Zhai.predict` (positions and velocities at
``t_{n+1}``, which need no force at ``t_{n+1}``) and :meth:`Zhai.correct` (accelerations from the
forces at ``t_{n+1}``), so that a coupled solver can evaluate interface forces in between.

Operators
---------
Stiffness and damping are any objects with ``shape`` and ``apply(x) -> A x``
(:class:`LinearOperator`). The operators live in :mod:`fetrack.integrators.operators` and are
re-exported here: :class:`CsrOperator` wraps a scipy sparse matrix, :class:`DiagonalOperator` a
diagonal (lumped dashpots, ``α M``), :class:`SumOperator` adds operators,
:class:`RayleighDamping` is ``diag + β K + extra`` and lets the integrator evaluate
``K u + β K v`` in one product when the stiffness offers ``apply_combined`` (the matrix-free
kernel of :mod:`fetrack.kernels` and :class:`CsrOperator` do).

Large systems (``n >= FUSED_MIN_DOFS``) use the fused one-pass vector updates of
:mod:`fetrack.kernels`, which agree with the numpy expressions here bit for bit.
"""

from __future__ import annotations

import math
import sys
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fetrack.errors import StabilityError
from fetrack.integrators.operators import (
    CsrOperator,
    DiagonalOperator,
    LinearOperator,
    RayleighDamping,
    SumOperator,
    _vec,
)

__all__ = [
    "FUSED_MIN_DOFS",
    "CsrOperator",
    "DiagonalOperator",
    "LinearOperator",
    "RayleighDamping",
    "SumOperator",
    "Zhai",
    "ZhaiParameters",
    "ZhaiState",
]

#: Systems with at least this many DOFs use the fused numba vector updates by default.
FUSED_MIN_DOFS = 20_000

#: Arrays kept for recycling by a fused integrator (3 per step are needed).
_POOL_SIZE = 12
_CPYTHON = sys.implementation.name == "cpython"


def _iadd(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    a += b
    return a


# --- the scheme -----------------------------------------------------------------------------


@dataclass(frozen=True)
class ZhaiParameters:
    """Free parameters of Zhai's scheme.

    Parameters
    ----------
    psi
        ``ψ`` of the displacement update (1/2: second order, central-difference displacements).
    phi
        ``φ`` of the velocity update (1/2: second order, two-step Adams–Bashforth velocity).
    """

    psi: float = 0.5
    phi: float = 0.5

    def __post_init__(self) -> None:
        for name in ("psi", "phi"):
            val = getattr(self, name)
            if not (math.isfinite(val) and val >= 0.0):
                raise ValueError(f"ZhaiParameters.{name} must be finite and >= 0, got {val!r}")


@dataclass(frozen=True, eq=False)
class ZhaiState:
    """State of Zhai's scheme at ``t_n``. Arrays are never modified in place by the integrator.

    Attributes
    ----------
    time
        ``t_n``, s.
    u
        ``(n,)`` displacements ``u_n``, m.
    v
        ``(n,)`` velocities ``v_n``, m/s.
    a
        ``(n,)`` accelerations ``a_n``, m/s².
    a_prev
        ``(n,)`` accelerations ``a_{n−1}``, m/s² (equal to ``a`` at ``step = 0``, unused there).
    step
        ``n``, the number of steps taken since ``init``.
    """

    time: float
    u: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    a_prev: NDArray[np.float64]
    step: int


class Zhai:
    """Zhai's explicit scheme for ``M a + C v + K u = F`` with a lumped (diagonal) ``M``.

    Parameters
    ----------
    mass_diagonal
        ``(n,)`` lumped masses, kg (kg·m² for rotations); positive on free DOFs.
    stiffness
        Operator with ``shape`` ``(n, n)`` and ``apply(u) -> K u`` (N/m).
    damping
        Damping operator (``apply(v) -> C v``, N·s/m), a :class:`RayleighDamping`, or ``None``.
    dt
        Time step, s. The scheme is only conditionally stable: check it with
        :func:`fetrack.integrators.stability.stable_time_step` and ``check_time_step``.
    parameters
        ``ψ, φ`` (default 1/2, 1/2).
    constrained
        DOF indices whose acceleration is held at zero (their ``u``, ``v`` keep the values given
        to :meth:`init`; their mass is ignored).
    fused
        Use the fused numba vector updates of :mod:`fetrack.kernels`; ``None`` (default) uses
        them when ``n >= FUSED_MIN_DOFS`` and the stiffness runs on numba's threads too
        (``stiffness.uses_numba_threads``, true for the operators of :mod:`fetrack.kernels`).
        Mixing a serial scipy product with numba's parallel updates is avoided by default: on
        a loaded machine numba's spinning worker threads slow the scipy product down.
    growth_window, growth_factor
        Blow-up detection: a :class:`~fetrack.errors.StabilityError` is raised when ``max|a|``
        has grown by more than ``growth_factor ** (1/4)`` in each of the four quarters of the
        last ``growth_window`` steps (a sustained geometric growth of at least
        ``growth_factor ** (1 / growth_window)`` per step, ≈ 1.096 with the defaults, which a
        physical response to loads does not show). ``growth_factor=None`` disables it.
        Non-finite accelerations are always detected, at the step they appear.
    max_displacement
        Optional bound on ``max |u|``, m, beyond which the run is declared unstable.

    Notes
    -----
    Per step: one ``K u`` product (``K u + β K v`` in the same pass with a
    :class:`RayleighDamping` on the same stiffness), plus the other damping terms, plus (fused)
    one vector pass that computes the accelerations *and* the next step's predictor, which
    :meth:`predict` then returns without recomputing. With the operators of
    :mod:`fetrack.kernels` that is three parallel regions per step on a layered mesh (two
    colours and the vector pass). Arrays of states nobody references any more are recycled
    (see :meth:`_new_array`).
    """

    def __init__(
        self,
        mass_diagonal: ArrayLike,
        stiffness: LinearOperator,
        damping: LinearOperator | RayleighDamping | None,
        dt: float,
        parameters: ZhaiParameters | None = None,
        *,
        constrained: ArrayLike | None = None,
        fused: bool | None = None,
        growth_window: int = 100,
        growth_factor: float | None = 1e4,
        max_displacement: float | None = None,
    ) -> None:
        m = np.array(mass_diagonal, dtype=np.float64)
        if m.ndim != 1:
            raise ValueError(f"mass_diagonal must be 1-D, got shape {m.shape}")
        n = m.size
        if tuple(stiffness.shape) != (n, n):
            raise ValueError(f"stiffness shape {stiffness.shape} does not match {n} masses")
        if damping is not None and tuple(damping.shape) != (n, n):
            raise ValueError(f"damping shape {damping.shape} does not match {n} masses")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        free = np.ones(n, dtype=bool)
        if constrained is not None:
            idx = np.asarray(constrained, dtype=np.int64).ravel()
            if idx.size and (idx.min() < 0 or idx.max() >= n):
                raise ValueError("constrained DOF indices out of range")
            free[idx] = False
        bad = free & ~(np.isfinite(m) & (m > 0.0))
        if np.any(bad):
            raise ValueError(
                f"mass_diagonal must be finite and > 0 on free DOFs; "
                f"{int(bad.sum())} are not (first: DOF {int(np.argmax(bad))})"
            )
        if growth_window < 4:
            raise ValueError(f"growth_window must be >= 4, got {growth_window}")
        if growth_factor is not None and not growth_factor > 1.0:
            raise ValueError(f"growth_factor must be > 1 or None, got {growth_factor!r}")
        inv = np.zeros(n)
        inv[free] = 1.0 / m[free]
        self._n = n
        self._inv_mass = inv
        self._free = free
        self.stiffness = stiffness
        self.damping = damping
        self.dt = float(dt)
        self.parameters = parameters if parameters is not None else ZhaiParameters()
        if fused is None:
            fused = n >= FUSED_MIN_DOFS and bool(getattr(stiffness, "uses_numba_threads", False))
        self._fused = bool(fused)
        if self._fused:
            from fetrack import kernels  # numba lives there only; imported when needed

            self._kernels: Any = kernels
        # fused restoring force K u + β K v when damping is Rayleigh on the same stiffness
        self._rayleigh: RayleighDamping | None = (
            damping
            if isinstance(damping, RayleighDamping) and damping.stiffness is stiffness
            else None
        )
        self._growth_window = int(growth_window)
        self._growth_factor = growth_factor
        self._max_displacement = max_displacement
        self._pool: list[NDArray[np.float64]] = []
        # zeroed accumulation buffer for K u + C v with the operators of fetrack.kernels
        self._work = np.zeros(n) if getattr(stiffness, "uses_numba_threads", False) else None
        self._side_work: NDArray[np.float64] | None = None  # restoring_terms' buffer
        # predictor of the next step, computed by the fused correction: (state, u, v)
        self._next: (
            tuple[weakref.ref[ZhaiState], NDArray[np.float64], NDArray[np.float64]] | None
        ) = None
        self._history = np.zeros(self._growth_window + 1)
        self._history_step = np.full(self._growth_window + 1, -1, dtype=np.int64)

    @property
    def n_dofs(self) -> int:
        """Number of DOFs ``n``."""
        return self._n

    @property
    def inverse_mass(self) -> NDArray[np.float64]:
        """``(n,)`` inverse lumped masses, 1/kg, zero on constrained DOFs."""
        return self._inv_mass

    @property
    def fused(self) -> bool:
        """Whether the fused numba vector updates are used."""
        return self._fused

    # -- memory
    def _new_array(self) -> NDArray[np.float64]:
        """An ``(n,)`` array for a new state: a recycled one when nobody else references it.

        The states handed out are frozen and their arrays never written again *while anything
        references them*; an array of the pool whose only references are the pool itself (a
        CPython reference count check) belongs to no live state and is reused. This saves the
        page faults of fresh multi-megabyte allocations (~1 ms per step at 450k DOFs).
        """
        pool = self._pool
        for i in range(len(pool) if _CPYTHON else 0):
            # references: the pool's list, and getrefcount's argument (a heap reference from a
            # live state or any view makes it 3 or more; an undercount can only skip a reuse)
            if sys.getrefcount(pool[i]) == 2:
                arr = pool.pop(i)
                pool.append(arr)
                return arr
        arr = np.empty(self._n)
        pool.append(arr)
        if len(pool) > _POOL_SIZE:
            pool.pop(0)  # forget the oldest: freed normally once its state is dropped
        return arr

    # -- forces
    def restoring_terms(
        self, u: NDArray[np.float64], v: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """``(K u + C v − D v, D)`` as :meth:`correct` needs them (``D``: the diagonal part of a
        :class:`~fetrack.integrators.operators.RayleighDamping`, or ``None``), for
        ``correct(..., restoring=...)``.

        Computed into a buffer of its own (never the one :meth:`correct` uses), so that it can
        run on another thread while this integrator is idle; hand the result to the next
        :meth:`correct` exactly once (which zeroes the buffer), or to :meth:`discard_terms`.
        """
        if self._work is None:
            return self._restoring(u, v)
        if self._side_work is None:
            self._side_work = np.zeros(self._n)
        return self._restoring(u, v, self._side_work)

    def discard_terms(self, terms: tuple[NDArray[np.float64], NDArray[np.float64] | None]) -> None:
        """Give back the buffer of :meth:`restoring_terms` unused."""
        if terms[0] is self._side_work:
            terms[0].fill(0.0)

    def restoring_force(
        self, u: NDArray[np.float64], v: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``K u + C v``, N, shape ``(n,)`` (a new array)."""
        r, diag = self._restoring(u, v)
        out = r + diag * v if diag is not None else r.copy()
        self._release(r)
        return out

    def _release(self, r: NDArray[np.float64]) -> None:
        """Zero the accumulation buffer after use (when ``r`` is that buffer)."""
        if r is self._work or r is self._side_work:
            r.fill(0.0)

    def _restoring(
        self,
        u: NDArray[np.float64],
        v: NDArray[np.float64],
        buffer: NDArray[np.float64] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """``(K u + C v − D v, D)`` with ``D`` the diagonal part of a RayleighDamping.

        With an operator of :mod:`fetrack.kernels` the result is accumulated into the integrator's
        zeroed work buffer (no zero-fill pass); whoever consumes it calls :meth:`_release` (the
        fused correction zeroes it while reading it). ``buffer``: another zeroed buffer to use.
        """
        work = self._work if buffer is None else buffer
        try:
            if self._rayleigh is not None:
                d = self._rayleigh
                K: Any = self.stiffness
                if work is None:
                    r = np.asarray(K.apply_combined(u, v, d.beta), dtype=np.float64)
                else:
                    r = K.apply_combined(u, v, d.beta, out=work, accumulate=True)
                if d.extra is not None:
                    r += d.extra.apply(v)
                return r, d.diagonal
            if work is None:
                r = np.asarray(self.stiffness.apply(u), dtype=np.float64)
            else:
                # a work buffer exists only for the operators of fetrack.kernels, whose apply
                # takes out and accumulate (LinearOperator's does not)
                r = self.stiffness.apply(u, out=work, accumulate=True)  # type: ignore[call-arg]
            if self.damping is not None:
                r = r + self.damping.apply(v) if work is None else _iadd(r, self.damping.apply(v))
            return r, None
        except BaseException:
            if work is not None:
                work.fill(0.0)
            raise

    def _accelerations(
        self,
        force: NDArray[np.float64] | None,
        u: NDArray[np.float64],
        v: NDArray[np.float64],
        a_old: NDArray[np.float64] | None = None,
        restoring: tuple[NDArray[np.float64], NDArray[np.float64] | None] | None = None,
    ) -> tuple[NDArray[np.float64], float, bool, tuple[NDArray[np.float64], ...] | None]:
        """``a = M⁻¹(F − K u − C v)``, ``max|a|``, finiteness, and (fused, when ``a_old`` is
        given) the predictor ``(u, v)`` of the next step computed in the same pass.
        ``restoring``: ``(K u + C v − D v, D)`` computed beforehand (:meth:`restoring_terms`)."""
        r, diag = self._restoring(u, v) if restoring is None else restoring
        if self._fused:
            a = self._new_array()
            nxt = None
            pred = None
            if a_old is not None:
                h, p = self.dt, self.parameters
                nxt = (self._new_array(), self._new_array())
                pred = (
                    u,
                    a_old,
                    h,
                    (0.5 + p.psi) * h * h,
                    p.psi * h * h,
                    (1.0 + p.phi) * h,
                    p.phi * h,
                    nxt[0],
                    nxt[1],
                )
            amax, finite = self._kernels.zhai_correct(
                force,
                r,
                diag,
                np.ascontiguousarray(v),
                self._inv_mass,
                a,
                zero_restoring=r is self._work or r is self._side_work,
                next_step=pred,
            )
            return a, float(amax), bool(finite), nxt
        f = -r if force is None else force - r
        if diag is not None:
            f = f - diag * v
        a = self._inv_mass * f
        self._release(r)
        amax = float(np.max(np.abs(a), initial=0.0))
        return a, amax, math.isfinite(amax), None

    def _force(self, force: ArrayLike | None, name: str) -> NDArray[np.float64] | None:
        if force is None:
            return None
        return np.ascontiguousarray(_vec(force, self._n, name))

    # -- protocol
    def init(
        self,
        u0: ArrayLike | None = None,
        v0: ArrayLike | None = None,
        force0: ArrayLike | None = None,
        t0: float = 0.0,
    ) -> ZhaiState:
        """State at ``t0`` with ``a_0 = M⁻¹ (F_0 − C v_0 − K u_0)``.

        Parameters
        ----------
        u0, v0
            ``(n,)`` initial displacements (m) and velocities (m/s); default zero.
        force0
            ``(n,)`` external force at ``t0``, N; default zero.
        t0
            Initial time, s.

        Returns
        -------
        ZhaiState
            ``step = 0`` and ``a_prev = a``.
        """
        n = self._n
        u = np.zeros(n) if u0 is None else np.array(_vec(u0, n, "u0"))
        v = np.zeros(n) if v0 is None else np.array(_vec(v0, n, "v0"))
        self._next = None
        a, _, finite, _ = self._accelerations(self._force(force0, "force0"), u, v)
        if not finite:
            raise StabilityError(
                "Zhai.init: the initial accelerations are not finite "
                "(check u0, v0, force0 and the operators)"
            )
        self._history_step[:] = -1
        return ZhaiState(time=float(t0), u=u, v=v, a=a, a_prev=a, step=0)

    def predict(self, state: ZhaiState) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Displacements and velocities at ``t_{n+1}`` (they need no force at ``t_{n+1}``).

        Parameters
        ----------
        state
            State at ``t_n``.

        Returns
        -------
        u_next, v_next
            ``(n,)`` new arrays, m and m/s. When ``state`` was returned by the last fused
            :meth:`correct`, they were computed there (same values, bit for bit).
        """
        cached = self._next
        if cached is not None and cached[0]() is state:
            self._next = None  # computed by the fused correction that produced ``state``
            return cached[1], cached[2]
        h = self.dt
        psi, phi = (0.0, 0.0) if state.step == 0 else (self.parameters.psi, self.parameters.phi)
        cu_a, cu_p = (0.5 + psi) * h * h, psi * h * h
        cv_a, cv_p = (1.0 + phi) * h, phi * h
        if self._fused:
            u1 = self._new_array()
            v1 = self._new_array()
            self._kernels.zhai_predict(
                state.u, state.v, state.a, state.a_prev, h, cu_a, cu_p, cv_a, cv_p, u1, v1
            )
            return u1, v1
        u1 = state.u + h * state.v + cu_a * state.a - cu_p * state.a_prev
        v1 = state.v + cv_a * state.a - cv_p * state.a_prev
        return u1, v1

    def correct(
        self,
        state: ZhaiState,
        u_next: NDArray[np.float64],
        v_next: NDArray[np.float64],
        force_next: ArrayLike | None = None,
        *,
        restoring: tuple[NDArray[np.float64], NDArray[np.float64] | None] | None = None,
    ) -> ZhaiState:
        """Accelerations at ``t_{n+1}`` and the new state.

        Parameters
        ----------
        state
            State at ``t_n`` (the one given to :meth:`predict`).
        u_next, v_next
            ``(n,)`` output of :meth:`predict` (not modified; kept in the new state).
        force_next
            ``(n,)`` total external force at ``t_{n+1}`` (loads, interface forces), N; ``None``
            for zero.
        restoring
            ``(K u_next + C v_next − D v_next, D)`` from :meth:`restoring_terms`, if the caller
            computed it already (``None``: computed here).

        Returns
        -------
        ZhaiState
            State at ``t_{n+1} = t_n + Δt``.

        Raises
        ------
        StabilityError
            When the accelerations are not finite, grow geometrically (see the class
            parameters), or ``|u|`` exceeds ``max_displacement``; the message gives the step,
            the time and ``Δt``.
        """
        step = state.step + 1
        time = state.time + self.dt
        self._next = None
        u_next = np.ascontiguousarray(_vec(u_next, self._n, "u_next"))
        v_next = np.ascontiguousarray(_vec(v_next, self._n, "v_next"))
        a, amax, finite, nxt = self._accelerations(
            self._force(force_next, "force_next"), u_next, v_next, state.a, restoring
        )
        self._check(step, time, amax, finite, u_next)
        new = ZhaiState(time=time, u=u_next, v=v_next, a=a, a_prev=state.a, step=step)
        if nxt is not None:
            self._next = (weakref.ref(new), nxt[0], nxt[1])
        return new

    def step(self, state: ZhaiState, force_next: ArrayLike | None = None) -> ZhaiState:
        """One step: :meth:`predict` then :meth:`correct` with ``force_next`` at ``t_{n+1}``."""
        u1, v1 = self.predict(state)
        return self.correct(state, u1, v1, force_next)

    # -- blow-up detection
    def _fail(self, step: int, time: float, what: str) -> StabilityError:
        return StabilityError(
            f"Zhai explicit scheme blew up at step {step} (t = {time:.6g} s, dt = {self.dt:.4g} s):"
            f" {what}. The time step is probably above the stability bound; compute it with "
            "fetrack.integrators.stability.stable_time_step (all damping and interface springs "
            "included) and use dt below it"
        )

    def _check(
        self, step: int, time: float, amax: float, finite: bool, u: NDArray[np.float64]
    ) -> None:
        if not finite:
            raise self._fail(step, time, "non-finite accelerations (NaN or inf)")
        if self._max_displacement is not None:
            umax = float(np.max(np.abs(u), initial=0.0))
            if not umax <= self._max_displacement:
                raise self._fail(
                    step,
                    time,
                    f"max |u| = {umax:.3g} m exceeds "
                    f"max_displacement = {self._max_displacement:.3g} m",
                )
        if self._growth_factor is None:
            return
        w = self._growth_window
        slot = step % (w + 1)
        self._history[slot] = amax
        self._history_step[slot] = step
        if step < w:
            return
        quarter = [step - (w * k) // 4 for k in range(5)]  # step, ..., step - w
        vals = []
        for s in quarter:
            sl = s % (w + 1)
            if self._history_step[sl] != s:
                return  # history incomplete (e.g. a restarted run)
            vals.append(self._history[sl])
        g = self._growth_factor**0.25
        if vals[-1] > 0.0 and all(vals[k] > g * vals[k + 1] for k in range(4)):
            rate = (vals[0] / vals[-1]) ** (1.0 / w)
            raise self._fail(
                step,
                time,
                f"max |a| grew by {vals[0] / vals[-1]:.3g} over the "
                f"last {w} steps (x{rate:.4f} per step)",
            )
