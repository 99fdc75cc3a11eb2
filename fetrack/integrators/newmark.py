"""Newmark-β time integration of ``M a + C v + K u = f(t)`` with one factorisation.

The displacement form is used. With the step Δt and the constants

    c0 = 1/(β Δt²),  c1 = γ/(β Δt),  c2 = 1/(β Δt),
    c3 = 1/(2β) − 1,  c4 = γ/β − 1,  c5 = Δt/2 (γ/β − 2),

the new displacement solves ``K_eff u_{n+1} = r_{n+1}`` with the constant effective matrix
``K_eff = K + K_x + c1 C + c0 M`` (``K_x``: optional extra constant stiffness, e.g. interface
springs moved to the left side) and

``r_{n+1} = f_{n+1} + M (c0 u_n + c2 v_n + c3 a_n) + C (c1 u_n + c4 v_n + c5 a_n)``;

then ``a_{n+1} = c0 (u_{n+1} − u_n) − c2 v_n − c3 a_n`` and
``v_{n+1} = v_n + Δt [(1 − γ) a_n + γ a_{n+1}]``.

``K_eff`` is factorised once (:mod:`fetrack.linsolve`); a step is two sparse products and one
back-substitution. :meth:`Newmark.step` is the composition of the public building blocks
:meth:`Newmark.effective_rhs`, :meth:`Newmark.solve_effective` and :meth:`Newmark.finish`, which
a coupled solver calls itself to add interface forces to ``r_{n+1}`` and iterate on
``u_{n+1}`` with the same factorisation.

Units: SI throughout — ``M`` in kg (kg·m² on rotations), ``C`` in N·s/m, ``K`` in N/m,
``u`` in m (rad), ``v`` in m/s, ``a`` in m/s², ``f`` in N (N·m), time in s.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Self

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from fetrack.errors import CaseError, SolverError
from fetrack.linsolve import Factorization, SolverKind, factorize, is_symmetric

__all__ = ["Newmark", "NewmarkParameters", "NewmarkState"]

FloatArray = NDArray[np.float64]

#: Relative out-of-balance at massless DOFs above which :meth:`Newmark.init` warns.
MASSLESS_RESIDUAL_RTOL = 1e-8


@dataclass(frozen=True)
class NewmarkParameters:
    """Newmark-β parameters.

    Any positive ``beta`` and ``gamma`` are accepted. For a linear undamped system the method
    is unconditionally stable when ``2β ≥ γ ≥ 1/2``, conditionally stable for ``γ ≥ 1/2`` and
    ``β < γ/2`` (``ω Δt ≤`` :attr:`critical_omega_dt`), and unstable (amplitudes grow) for
    ``γ < 1/2``, which warns. It is second-order accurate only for ``γ = 1/2``; ``γ > 1/2``
    adds numerical damping and drops the order to one.

    Parameters
    ----------
    beta
        β (dimensionless), > 0. Default 1/4 (average acceleration, trapezoidal rule).
    gamma
        γ (dimensionless), > 0. Default 1/2.

    Raises
    ------
    CaseError
        A parameter is not a finite positive number (``CaseError`` is a ``ValueError``).
    """

    beta: float = 0.25
    gamma: float = 0.5

    def __post_init__(self) -> None:
        for name in ("beta", "gamma"):
            value = getattr(self, name)
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if not ok or not math.isfinite(value) or value <= 0.0:
                raise CaseError(
                    f"integrator.newmark.{name} = {value!r}: must be a finite number > 0 "
                    "(β = 0 is the explicit central-difference method, not supported here)"
                )
            object.__setattr__(self, name, float(value))
        if self.gamma < 0.5:
            warnings.warn(
                f"Newmark gamma = {self.gamma} < 1/2 amplifies every mode (unstable at any "
                "step); use gamma >= 1/2",
                stacklevel=3,
            )

    @classmethod
    def average_acceleration(cls) -> Self:
        """β = 1/4, γ = 1/2: unconditionally stable, no numerical damping, second order."""
        return cls(0.25, 0.5)

    @classmethod
    def linear_acceleration(cls) -> Self:
        """β = 1/6, γ = 1/2: second order, stable for ``ω Δt ≤ 2√3``."""
        return cls(1.0 / 6.0, 0.5)

    @property
    def unconditionally_stable(self) -> bool:
        """Whether ``2β ≥ γ ≥ 1/2`` (linear undamped systems)."""
        return 2.0 * self.beta >= self.gamma >= 0.5

    @property
    def critical_omega_dt(self) -> float:
        """Largest stable ``ω Δt`` for a linear undamped mode (rad).

        ``inf`` when unconditionally stable, ``1/√(γ/2 − β)`` when ``γ ≥ 1/2 > 2β/γ``, and 0
        for ``γ < 1/2``.
        """
        if self.gamma < 0.5:
            return 0.0
        if self.unconditionally_stable:
            return math.inf
        return 1.0 / math.sqrt(0.5 * self.gamma - self.beta)


@dataclass(frozen=True, eq=False)
class NewmarkState:
    """State of a Newmark integration at one instant (immutable).

    The arrays are float64 copies made read-only, so a state can be kept (e.g. as the
    previous iterate of a coupling loop) without being changed behind one's back.

    Parameters
    ----------
    time
        t, s.
    displacement
        u(t), shape ``(n,)``, m (rad on rotations).
    velocity
        v(t), shape ``(n,)``, m/s.
    acceleration
        a(t), shape ``(n,)``, m/s².
    """

    time: float
    displacement: FloatArray
    velocity: FloatArray
    acceleration: FloatArray

    def __post_init__(self) -> None:
        t = float(self.time)
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {self.time!r}")
        object.__setattr__(self, "time", t)
        shape: tuple[int, ...] | None = None
        for name in ("displacement", "velocity", "acceleration"):
            arr = np.array(getattr(self, name), dtype=np.float64)  # always a private copy
            if arr.ndim != 1:
                raise ValueError(f"{name} must be 1-D (n,), got shape {arr.shape}")
            if shape is not None and arr.shape != shape:
                raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
            shape = arr.shape
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    @property
    def n(self) -> int:
        """Number of DOFs."""
        return int(self.displacement.shape[0])


def _as_square_csr(matrix: Any, name: str, n: int | None) -> sp.csr_array:
    csr = sp.csr_array(matrix, dtype=np.float64, copy=True)
    if csr.shape[0] != csr.shape[1] or (n is not None and csr.shape[0] != n):
        expected = "square" if n is None else f"({n}, {n})"
        raise ValueError(f"{name} must be {expected}, got shape {csr.shape}")
    csr.sum_duplicates()
    csr.eliminate_zeros()
    if not np.isfinite(csr.data).all():
        raise ValueError(f"{name} has non-finite entries")
    return csr


class Newmark:
    """Implicit Newmark-β integrator for ``M a + C v + (K + K_x) u = f(t)``.

    The effective matrix ``K + K_x + γ/(βΔt) C + 1/(βΔt²) M`` is built and factorised once at
    construction. Use :meth:`init` for the state at ``t0``, then :meth:`step` — or, in a coupled
    solver, :meth:`effective_rhs` + :meth:`solve_effective` (repeated as needed) +
    :meth:`finish`. Release the factors with :meth:`close` or a ``with`` block.

    Parameters
    ----------
    mass
        M, ``(n, n)`` sparse (lumped or consistent), kg. May have zero rows (massless DOFs,
        e.g. beam rotations of a lumped mass): see :meth:`init`.
    damping
        C, ``(n, n)`` sparse, N·s/m, or ``None`` for no damping.
    stiffness
        K, ``(n, n)`` sparse, N/m.
    dt
        Time step Δt, s, > 0.
    parameters
        β and γ; default average acceleration (β = 1/4, γ = 1/2).
    solver
        Linear-solver back-end, or its name (``"auto"``, ``"pardiso"``, ``"superlu"``).
    extra_stiffness
        K_x, ``(n, n)`` sparse, N/m: constant stiffness added to the left side, e.g. the
        track-side diagonal of track–soil interface springs whose other end is handled by the
        caller through the right-hand side. It is part of the integrated equation (also in
        :meth:`init`), not of :meth:`strain_energy` unless asked.
    symmetric
        Factorise ``K_eff`` as symmetric positive definite (PARDISO Cholesky). ``None``
        (default): when ``K_eff`` is symmetric, try that and fall back to LU if it is not
        positive definite; ``False``: always LU.

    Raises
    ------
    ValueError
        Shapes disagree, non-finite entries, or ``dt`` is not a positive finite number.
    SolverError
        ``K_eff`` is singular.
    """

    def __init__(
        self,
        mass: Any,
        damping: Any | None,
        stiffness: Any,
        dt: float,
        parameters: NewmarkParameters | None = None,
        solver: SolverKind | str = SolverKind.AUTO,
        *,
        extra_stiffness: Any | None = None,
        symmetric: bool | None = None,
    ) -> None:
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"dt = {dt!r} s: must be a finite number > 0")
        self._params = NewmarkParameters() if parameters is None else parameters
        self._dt = dt
        self._K = _as_square_csr(stiffness, "stiffness", None)
        n = int(self._K.shape[0])
        self._n = n
        self._M = _as_square_csr(mass, "mass", n)
        self._C = None if damping is None else _as_square_csr(damping, "damping", n)
        self._Kx = (
            None
            if extra_stiffness is None
            else _as_square_csr(extra_stiffness, "extra_stiffness", n)
        )

        beta, gamma = self._params.beta, self._params.gamma
        self._c0 = 1.0 / (beta * dt * dt)
        self._c1 = gamma / (beta * dt)
        self._c2 = 1.0 / (beta * dt)
        self._c3 = 0.5 / beta - 1.0
        self._c4 = gamma / beta - 1.0
        self._c5 = 0.5 * dt * (gamma / beta - 2.0)
        self._c6 = dt * (1.0 - gamma)
        self._c7 = dt * gamma

        k_eff = self._K + self._c0 * self._M
        if self._C is not None:
            k_eff = k_eff + self._c1 * self._C
        if self._Kx is not None:
            k_eff = k_eff + self._Kx
        self._K_eff = sp.csr_array(k_eff)
        self._factorization = self._factorize_effective(solver, symmetric)

    def _factorize_effective(
        self, solver: SolverKind | str, symmetric: bool | None
    ) -> Factorization:
        if symmetric is None:
            if is_symmetric(self._K_eff):
                try:
                    return factorize(self._K_eff, solver, symmetric=True)
                except SolverError:
                    # Symmetric but not positive definite (e.g. negative stiffness terms):
                    # pivoting LU either succeeds or reports the singularity itself.
                    pass
            symmetric = False
        return factorize(self._K_eff, solver, symmetric=symmetric)

    # ---------------------------------------------------------------------------- properties

    @property
    def n(self) -> int:
        """Number of DOFs."""
        return self._n

    @property
    def dt(self) -> float:
        """Time step Δt, s."""
        return self._dt

    @property
    def parameters(self) -> NewmarkParameters:
        """β and γ."""
        return self._params

    @property
    def mass(self) -> sp.csr_array:
        """M, ``(n, n)``, kg (the integrator's own copy: do not modify)."""
        return self._M

    @property
    def damping(self) -> sp.csr_array | None:
        """C, ``(n, n)``, N·s/m, or ``None``."""
        return self._C

    @property
    def stiffness(self) -> sp.csr_array:
        """K, ``(n, n)``, N/m."""
        return self._K

    @property
    def extra_stiffness(self) -> sp.csr_array | None:
        """K_x, ``(n, n)``, N/m, or ``None``."""
        return self._Kx

    @property
    def effective_matrix(self) -> sp.csr_array:
        """``K_eff = K + K_x + γ/(βΔt) C + 1/(βΔt²) M``, ``(n, n)``, N/m."""
        return self._K_eff

    @property
    def factorization(self) -> Factorization:
        """The factorisation of :attr:`effective_matrix`."""
        return self._factorization

    # ----------------------------------------------------------------------------- protocol

    def _vector(self, value: ArrayLike, name: str) -> FloatArray:
        arr = np.asarray(value, dtype=np.float64)
        if arr.shape != (self._n,):
            raise ValueError(f"{name} must have shape ({self._n},), got {arr.shape}")
        return arr

    def init(
        self,
        u0: ArrayLike,
        v0: ArrayLike,
        f0: ArrayLike,
        t0: float = 0.0,
        *,
        a0: ArrayLike | None = None,
    ) -> NewmarkState:
        """State at ``t0`` with the acceleration that satisfies the equation of motion.

        ``a0 = M⁻¹ (f0 − C v0 − (K + K_x) u0)`` unless ``a0`` is given. DOFs whose row of M is
        entirely zero (massless) are algebraic: the equation gives no acceleration for them,
        so their ``a0`` is set to 0 and the system is solved on the DOFs with mass (a diagonal
        M is divided, a consistent one factorised). This is exact when the motion starts from
        rest in equilibrium, as fetrack's runs do (static solution first). If those DOFs are
        out of balance at ``t0`` (relative residual > 1e-8) a warning says so: with the
        trapezoidal rule, a wrong starting acceleration there persists as an undamped
        period-2Δt oscillation of their accelerations (displacements are unaffected where
        C does not couple them).

        Parameters
        ----------
        u0
            Displacement at ``t0``, shape ``(n,)``, m.
        v0
            Velocity at ``t0``, shape ``(n,)``, m/s.
        f0
            External force at ``t0``, shape ``(n,)``, N.
        t0
            Initial time, s.
        a0
            Initial acceleration, shape ``(n,)``, m/s², to use instead of solving for it.

        Returns
        -------
        NewmarkState
            The state at ``t0``.

        Raises
        ------
        SolverError
            M restricted to the DOFs with mass is singular.
        """
        u = self._vector(u0, "u0")
        v = self._vector(v0, "v0")
        if a0 is not None:
            return NewmarkState(t0, u, v, self._vector(a0, "a0"))
        f = self._vector(f0, "f0")
        ku = self._K @ u
        if self._Kx is not None:
            ku = ku + self._Kx @ u
        cv = np.zeros(self._n) if self._C is None else self._C @ v
        return NewmarkState(t0, u, v, self._solve_mass(f - cv - ku, scale=(f, ku, cv)))

    def _solve_mass(self, r: FloatArray, scale: tuple[FloatArray, ...]) -> FloatArray:
        m = self._M
        massive = np.diff(m.indptr) > 0  # rows with at least one non-zero mass entry
        a = np.zeros(self._n)
        massless = ~massive
        if massless.any():
            ref = max(float(np.abs(s).max(initial=0.0)) for s in scale)
            worst = float(np.abs(r[massless]).max())
            if worst > MASSLESS_RESIDUAL_RTOL * max(ref, np.finfo(float).tiny):
                warnings.warn(
                    f"initial state is out of balance at massless DOFs (max |f - Cv - Ku| = "
                    f"{worst:.3e} N, {int(massless.sum())} massless DOFs): their initial "
                    "acceleration is set to 0; start from equilibrium or pass a0",
                    stacklevel=3,
                )
        idx = np.flatnonzero(massive)
        if idx.size == 0:
            return a
        mm = m[idx][:, idx]
        off_diagonal = mm.nnz - np.count_nonzero(mm.diagonal())
        if off_diagonal == 0:
            # Lumped mass: no factorisation needed.
            a[idx] = r[idx] / mm.diagonal()
            return a
        try:
            with factorize(mm, self._factorization.kind, symmetric=is_symmetric(mm)) as fact:
                a[idx] = fact.solve(r[idx])
        except SolverError as exc:
            raise SolverError(
                f"cannot compute the initial acceleration: the mass matrix restricted to the "
                f"{idx.size} DOFs with mass is singular or not positive definite ({exc})"
            ) from exc
        return a

    def effective_rhs(self, state: NewmarkState, f_next: ArrayLike) -> FloatArray:
        """Right-hand side ``r_{n+1}`` of ``K_eff u_{n+1} = r_{n+1}``.

        Parameters
        ----------
        state
            State at ``t_n``.
        f_next
            External force at ``t_{n+1}``, shape ``(n,)``, N (add interface forces here, or to
            the returned array).

        Returns
        -------
        numpy.ndarray
            ``f_{n+1} + M (c0 u + c2 v + c3 a) + C (c1 u + c4 v + c5 a)``, shape ``(n,)``, N.
            A new array that the caller may modify.
        """
        f = self._vector(f_next, "f_next")
        u, v, a = state.displacement, state.velocity, state.acceleration
        rhs: FloatArray = f + self._M @ (self._c0 * u + self._c2 * v + self._c3 * a)
        if self._C is not None:
            rhs += self._C @ (self._c1 * u + self._c4 * v + self._c5 * a)
        return rhs

    def solve_effective(self, rhs: ArrayLike) -> FloatArray:
        """Solve ``K_eff x = rhs`` by back-substitution with the stored factors.

        Parameters
        ----------
        rhs
            Shape ``(n,)`` or ``(n, k)``, N.

        Returns
        -------
        numpy.ndarray
            ``x``, same shape, m.
        """
        return self._factorization.solve(rhs)

    def velocity_offset(self, state: NewmarkState) -> FloatArray:
        """The part of ``v_{n+1}`` that does not depend on ``u_{n+1}``, m/s, shape ``(n,)``.

        From :meth:`finish`, ``v_{n+1} = v_n + Δt (1 − γ) a_n + γ Δt a_{n+1}`` with
        ``a_{n+1} = c0 (u_{n+1} − u_n) − c2 v_n − c3 a_n``, so
        ``v_{n+1} = offset + γ Δt c0 u_{n+1}``: contact laws with a damping term need the rate
        of the contact measures as an affine function of the still unknown displacement.
        """
        u, v, a = state.displacement, state.velocity, state.acceleration
        return v + self._c6 * a + self._c7 * (-self._c0 * u - self._c2 * v - self._c3 * a)

    def finish(
        self, state: NewmarkState, u_next: ArrayLike, t_next: float | None = None
    ) -> NewmarkState:
        """State at ``t_{n+1}`` from its displacement, by the Newmark kinematic relations.

        Parameters
        ----------
        state
            State at ``t_n``.
        u_next
            Converged displacement at ``t_{n+1}``, shape ``(n,)``, m.
        t_next
            ``t_{n+1}``, s; default ``state.time + dt``.

        Returns
        -------
        NewmarkState
            With ``a_{n+1} = c0 (u_{n+1} − u_n) − c2 v_n − c3 a_n`` and
            ``v_{n+1} = v_n + Δt [(1 − γ) a_n + γ a_{n+1}]``.
        """
        u1 = self._vector(u_next, "u_next")
        u, v, a = state.displacement, state.velocity, state.acceleration
        a1 = self._c0 * (u1 - u) - self._c2 * v - self._c3 * a
        v1 = v + self._c6 * a + self._c7 * a1
        t1 = state.time + self._dt if t_next is None else t_next
        return NewmarkState(t1, u1, v1, a1)

    def step(self, state: NewmarkState, f_next: ArrayLike) -> NewmarkState:
        """Advance one step of Δt under the external force ``f_next`` at ``t_{n+1}``.

        Parameters
        ----------
        state
            State at ``t_n``.
        f_next
            External force at ``t_{n+1} = t_n + Δt``, shape ``(n,)``, N.

        Returns
        -------
        NewmarkState
            State at ``t_{n+1}``.
        """
        return self.finish(state, self.solve_effective(self.effective_rhs(state, f_next)))

    # ------------------------------------------------------------------------------- energy

    def kinetic_energy(self, state: NewmarkState) -> float:
        """``½ vᵀ M v``, J."""
        v = state.velocity
        return 0.5 * float(v @ (self._M @ v))

    def strain_energy(self, state: NewmarkState, *, include_extra: bool = False) -> float:
        """``½ uᵀ K u`` (``½ uᵀ (K + K_x) u`` with ``include_extra``), J.

        Without damping and external force, ``kinetic_energy + strain_energy(include_extra=
        True)`` is conserved by average acceleration (to round-off).
        """
        u = state.displacement
        ku = self._K @ u
        if include_extra and self._Kx is not None:
            ku = ku + self._Kx @ u
        return 0.5 * float(u @ ku)

    # ------------------------------------------------------------------------------ cleanup

    def close(self) -> None:
        """Release the factorisation of ``K_eff`` (the integrator cannot step afterwards)."""
        self._factorization.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
