"""Sparse direct factorisation: Intel MKL PARDISO (through pypardiso) or scipy's SuperLU.

This is the only fetrack module that imports :mod:`pypardiso`. A matrix is factorised once by
:func:`factorize`; every :meth:`Factorization.solve` afterwards is a back-substitution only.

Why not ``pypardiso.spsolve`` or ``PyPardisoSolver.solve``: both compare (or, above 5e7 stored
entries, SHA-1 hash) the whole matrix on every call to decide whether the stored factors still
apply, and ``PyPardisoSolver._call_pardiso`` converts the index arrays to 1-based ``int32``
copies on every call. In a time loop that is O(nnz) of work per step on top of the
back-substitution. Here pypardiso is used to find and load ``mkl_rt`` and for its ctypes
prototype of ``pardiso``; each :class:`Factorization` owns its PARDISO handle (``pt``), its
``iparm`` array and 1-based index arrays built once, and calls phase 12 (analysis + numerical
factorisation) once, phase 33 (forward/backward substitution) per right-hand side and phase -1
(release) on :meth:`Factorization.close`. Iterative refinement, which MKL's defaults run on every
solve, is limited to factorisations with perturbed pivots (see ``_PardisoFactorization``).

If pypardiso cannot be imported or MKL cannot be loaded, :attr:`SolverKind.AUTO` falls back to
scipy's SuperLU without a warning (a ``logging`` debug record says why).

Small factors under ``AUTO``: a PARDISO back-substitution has a fixed cost of a few ms per call
beyond reading its factor, which dominates when the factor is small. Measured on the quick
reference case's implicit matrix (13,702 DOFs, PARDISO Cholesky 1.11 M factor entries,
benchmarks/bench_track_solve.py): PARDISO 4.0 ms CPU per solve, SuperLU's symmetric mode 2.7 ms
with twice the entries; on the full one (76,246 DOFs, 15.8 M entries) PARDISO 45 ms, SuperLU
57 ms. So ``AUTO`` with ``symmetric=True`` hands a matrix whose PARDISO Cholesky factor has at
most :data:`SMALL_FACTOR_ENTRIES` entries to SuperLU, unless SuperLU's L + U would exceed
:data:`SMALL_FACTOR_FILL_RATIO` times PARDISO's factor (a poor ordering for that matrix). The
choice depends only on the matrix (fill counts), never on timings: two runs of one case use the
same back-end and give the same bits.
"""

from __future__ import annotations

import ctypes
import enum
import logging
import threading
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Self

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from fetrack.errors import SolverError

__all__ = [
    "Factorization",
    "SolverKind",
    "factorize",
    "is_symmetric",
    "pardiso_available",
    "resolve_solver_kind",
]

_log = logging.getLogger(__name__)

#: Default relative-residual bound of the check made right after factorising (see factorize).
DEFAULT_CHECK_TOL = 1e-6

#: Relative asymmetry ``max|A - Aᵀ| / max|A|`` above which ``symmetric=True`` is refused.
SYMMETRY_RTOL = 1e-10

#: ``AUTO`` + ``symmetric=True``: most PARDISO Cholesky factor entries for which SuperLU is used
#: (module docstring; between the measured 1.11 M, where SuperLU is 1.5x faster per solve, and
#: 15.8 M, where PARDISO is 1.3x faster).
SMALL_FACTOR_ENTRIES = 2_000_000

#: ... as long as SuperLU's ``L + U`` entries are at most this multiple of PARDISO's factor
#: (measured 2.0 on the quick reference matrix: both triangles of one symmetric factor).
SMALL_FACTOR_FILL_RATIO = 2.5


class SolverKind(enum.Enum):
    """Sparse direct solver back-end.

    ``SolverKind("PARDISO")`` and ``SolverKind("pardiso")`` both work (names are
    case-insensitive).
    """

    PARDISO = "pardiso"
    """Intel MKL PARDISO through pypardiso (multithreaded)."""
    SUPERLU = "superlu"
    """scipy's SuperLU (``scipy.sparse.linalg.splu``), single-threaded."""
    AUTO = "auto"
    """PARDISO when MKL loads, otherwise SuperLU."""

    @classmethod
    def _missing_(cls, value: object) -> SolverKind | None:
        if isinstance(value, str):
            for member in cls:
                if member.value == value.strip().lower():
                    return member
        return None


# --------------------------------------------------------------------------------------------
# PARDISO library access
# --------------------------------------------------------------------------------------------

_PARDISO_ERRORS: dict[int, str] = {
    -1: "input inconsistent",
    -2: "not enough memory",
    -3: "reordering problem",
    -4: "zero pivot, numerical factorization or iterative refinement problem",
    -5: "unclassified (internal) error",
    -6: "reordering failed",
    -7: "diagonal matrix is singular",
    -8: "32-bit integer overflow problem",
    -9: "not enough memory for out-of-core solver",
    -10: "error opening out-of-core files",
    -11: "read/write error with out-of-core files",
    -12: "pardiso_64 called from 32-bit library",
    -13: "interrupted by the mkl_progress function",
    -15: "internal error at iparm[35]/phase 331-333",
}


@dataclass(frozen=True)
class _PardisoLibrary:
    """The loaded ``pardiso`` entry point and the integer type of its handle."""

    function: Any  # ctypes function pointer with pypardiso's argtypes
    pt_ctype: type[ctypes.c_int64] | type[ctypes.c_int32]
    pt_dtype: type[np.int64] | type[np.int32]
    init: Any  # ``pardisoinit(pt, mtype, iparm)``: MKL's defaults for a matrix type
    max_threads: int  # MKL's thread count (``MKL_Get_Max_Threads``)


_library_lock = threading.Lock()
_library: _PardisoLibrary | None = None
_library_error: str | None = None


def _load_pardiso() -> _PardisoLibrary | None:
    """Load MKL PARDISO once per process; ``None`` (and a reason) when unavailable."""
    global _library, _library_error
    with _library_lock:
        if _library is not None or _library_error is not None:
            return _library
        try:
            from pypardiso import PyPardisoSolver  # lazy: optional, may fail to load MKL

            # One throw-away instance: its constructor locates and dlopens mkl_rt (~0.1 s
            # through ctypes.util.find_library) and declares the argtypes of ``pardiso``.
            # The function pointer is stateless; handles (pt) are per factorisation.
            probe = PyPardisoSolver()
            function = probe._mkl_pardiso
            pt_ctype, pt_dtype = probe._pt_type
            init = probe.libmkl.pardisoinit
            init.restype = None
            max_threads = int(probe.libmkl.MKL_Get_Max_Threads())
        except Exception as exc:  # ImportError, OSError from ctypes, private API changed
            _library_error = f"{type(exc).__name__}: {exc}"
            _log.debug("PARDISO unavailable, SuperLU will be used: %s", _library_error)
            return None
        _library = _PardisoLibrary(
            function=function,
            pt_ctype=pt_ctype,
            pt_dtype=pt_dtype,
            init=init,
            max_threads=max(max_threads, 1),
        )
        return _library


def pardiso_available() -> bool:
    """Whether MKL PARDISO can be used in this process.

    Returns
    -------
    bool
        ``True`` when pypardiso imports and MKL's ``mkl_rt`` loads.
    """
    return _load_pardiso() is not None


def resolve_solver_kind(kind: SolverKind | str = SolverKind.AUTO) -> SolverKind:
    """Concrete back-end that :func:`factorize` would use for ``kind``.

    Parameters
    ----------
    kind
        A :class:`SolverKind` or its name (``"pardiso"``, ``"superlu"``, ``"auto"``).

    Returns
    -------
    SolverKind
        ``PARDISO`` or ``SUPERLU`` (never ``AUTO``).

    Raises
    ------
    ValueError
        ``kind`` is not a solver name.
    SolverError
        ``PARDISO`` was asked for but MKL cannot be loaded.
    """
    kind = SolverKind(kind)
    if kind is SolverKind.AUTO:
        return SolverKind.PARDISO if pardiso_available() else SolverKind.SUPERLU
    if kind is SolverKind.PARDISO and not pardiso_available():
        raise SolverError(
            f"solver 'pardiso' was requested but MKL PARDISO cannot be loaded "
            f"({_library_error}); install pypardiso/mkl or use solver='superlu'"
        )
    return kind


# --------------------------------------------------------------------------------------------
# Factorisations
# --------------------------------------------------------------------------------------------


class Factorization(ABC):
    """A factorised square sparse matrix ``A`` that solves ``A x = b`` by back-substitution.

    Made by :func:`factorize`. Release its memory with :meth:`close` (or use it as a context
    manager); garbage collection also releases it. One object may be shared by threads (calls
    are serialised); different objects are independent.

    Attributes
    ----------
    kind : SolverKind
        Back-end actually used (``PARDISO`` or ``SUPERLU``).
    n : int
        Order of ``A``.
    nnz : int
        Stored non-zeros of ``A`` (both triangles, after removing explicit zeros).
    symmetric : bool
        Whether the symmetric positive definite path was used.
    factor_nnz : int or None
        Non-zeros in the factors (``L`` and ``U``; ``L`` alone for PARDISO's Cholesky).
    memory_bytes : int or None
        Memory held by the factorisation, bytes (PARDISO: reported by MKL; SuperLU: estimate
        ``12 · factor_nnz``, 8-byte values plus 4-byte indices).
    peak_memory_bytes : int or None
        Peak memory during the factorisation, bytes (PARDISO only).
    factor_seconds : float
        Wall time of analysis + numerical factorisation, s.
    check_residual : float or None
        Relative residual ``‖A x − b‖₂ / ‖b‖₂`` of the post-factorisation check, or ``None``
        when the check was skipped.
    """

    kind: SolverKind
    n: int
    nnz: int
    symmetric: bool
    factor_nnz: int | None
    memory_bytes: int | None
    peak_memory_bytes: int | None
    factor_seconds: float
    check_residual: float | None

    def __init__(self) -> None:
        self._lock = threading.Lock()
        # Closed until a subclass has factors to release: a failed constructor then leaves
        # nothing for close()/__del__ to do.
        self._closed = True
        self.check_residual = None

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has released the factors."""
        return self._closed

    def solve(self, rhs: ArrayLike) -> NDArray[np.float64]:
        """Solve ``A x = b`` with the stored factors (back-substitution only).

        Parameters
        ----------
        rhs
            Right-hand side(s) ``b``, shape ``(n,)`` or ``(n, k)``, in the units of ``A x``.

        Returns
        -------
        numpy.ndarray
            Solution ``x``, float64, same shape as ``rhs``. A new array; ``rhs`` is not changed.

        Raises
        ------
        ValueError
            ``rhs`` has the wrong shape.
        SolverError
            The factorisation was closed, or the back-end failed.
        """
        b = np.asarray(rhs, dtype=np.float64)
        if b.ndim not in (1, 2) or b.shape[0] != self.n:
            raise ValueError(
                f"right-hand side must have shape ({self.n},) or ({self.n}, k), got {b.shape}"
            )
        if b.ndim == 2 and b.shape[1] == 0:
            return np.empty((self.n, 0))
        with self._lock:
            if self._closed:
                raise SolverError("this factorization was closed; factorize the matrix again")
            return self._solve(b)

    def close(self) -> None:
        """Release the factors (idempotent); :meth:`solve` raises afterwards."""
        with self._lock:
            if not self._closed:
                self._closed = True
                self._release()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def __del__(self) -> None:
        # Interpreter shutdown may already have torn down ctypes/numpy: never raise here.
        try:
            if not getattr(self, "_closed", True):
                self.close()
        except Exception:  # pragma: no cover
            pass

    def __repr__(self) -> str:
        mem = "?" if self.memory_bytes is None else f"{self.memory_bytes / 2**20:.1f} MiB"
        state = ", closed" if self._closed else ""
        return (
            f"<{type(self).__name__} kind={self.kind.value} n={self.n} nnz={self.nnz} "
            f"symmetric={self.symmetric} factor_nnz={self.factor_nnz} memory={mem}{state}>"
        )

    @abstractmethod
    def _solve(self, b: NDArray[np.float64]) -> NDArray[np.float64]: ...

    @abstractmethod
    def _release(self) -> None: ...


class _PardisoFactorization(Factorization):
    """PARDISO factors behind a private handle; phase 33 per solve."""

    # iparm indices (0-based, C convention of the MKL reference).
    _IPARM_REFINEMENT_STEPS = 6
    _IPARM_REFINEMENT_MAX = 7
    _IPARM_TRANSPOSE = 11
    _IPARM_PERTURBED_PIVOTS = 13
    _IPARM_PEAK_SYMBOLIC_KB = 14
    _IPARM_PERMANENT_KB = 15
    _IPARM_NUMERIC_KB = 16
    _IPARM_FACTOR_NNZ = 17
    _IPARM_CNR_THREADS = 33
    _IPARM_ZERO_BASED = 34

    def __init__(self, csr: sp.csr_array, symmetric: bool, library: _PardisoLibrary) -> None:
        super().__init__()
        self.kind = SolverKind.PARDISO
        self.n = csr.shape[0]
        self.nnz = csr.nnz
        self.symmetric = symmetric
        self._fn = library.function
        # mtype 2: real symmetric positive definite (Cholesky on the upper triangle);
        # mtype 11: real nonsymmetric (pypardiso's default).
        self._mtype = 2 if symmetric else 11
        stored = sp.triu(csr, format="csr") if symmetric else csr
        stored.sort_indices()
        if stored.nnz >= 2**31 - 1:
            raise SolverError(
                f"matrix has {stored.nnz} stored entries, above the 32-bit PARDISO interface limit"
            )
        # PARDISO reads a/ia/ja again in phase 33 (iterative refinement): keep them alive and
        # unchanged for the lifetime of the factors. Built once, 1-based int32.
        self._a = np.ascontiguousarray(stored.data, dtype=np.float64)
        self._ia = np.ascontiguousarray(stored.indptr + 1, dtype=np.int32)
        self._ja = np.ascontiguousarray(stored.indices + 1, dtype=np.int32)
        self._pt = np.zeros(64, dtype=library.pt_dtype)  # this factorisation's own handle
        self._iparm = np.zeros(64, dtype=np.int32)
        # MKL's defaults for this matrix type (pardisoinit sets iparm[0] = 1: "supplied"), so
        # that the settings below are kept rather than overwritten by phase 12's defaults
        library.init(
            self._pt.ctypes.data_as(ctypes.POINTER(library.pt_ctype)),
            ctypes.byref(ctypes.c_int32(self._mtype)),
            self._iparm.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)),
        )
        self._iparm[self._IPARM_TRANSPOSE] = 0  # solve A x = b for CSR input
        self._iparm[self._IPARM_ZERO_BASED] = 0  # 1-based ia/ja as built above
        self._iparm[self._IPARM_FACTOR_NNZ] = -1  # report the factor's nonzeros
        # Conditional numerical reproducibility on MKL's thread count: without it the
        # parallel solve phase rounds differently from call to call when the cores are busy
        # (measured: 12-37 of 60 repeated solves of one factorisation differed in the last
        # bits on a loaded 2-core machine; 0 of 60 with it), which would break the bit
        # equality of a resumed run and of two identical runs.
        self._iparm[self._IPARM_CNR_THREADS] = library.max_threads
        self._perm = np.zeros(0, dtype=np.int32)

        int_p = ctypes.POINTER(ctypes.c_int32)
        dbl_p = ctypes.POINTER(ctypes.c_double)
        # ctypes argument objects built once; only phase, nrhs, b and x change per call.
        self._args_head = (
            self._pt.ctypes.data_as(ctypes.POINTER(library.pt_ctype)),
            ctypes.byref(ctypes.c_int32(1)),  # maxfct
            ctypes.byref(ctypes.c_int32(1)),  # mnum
            ctypes.byref(ctypes.c_int32(self._mtype)),
        )
        self._args_matrix: tuple[Any, ...] = (
            ctypes.byref(ctypes.c_int32(self.n)),
            self._a.ctypes.data_as(dbl_p),
            self._ia.ctypes.data_as(int_p),
            self._ja.ctypes.data_as(int_p),
            self._perm.ctypes.data_as(int_p),
        )
        self._iparm_p = self._iparm.ctypes.data_as(int_p)
        self._msglvl = ctypes.byref(ctypes.c_int32(0))
        self._dbl_p = dbl_p

        t0 = time.perf_counter()
        dummy = np.zeros((self.n, 1), order="F")
        error = self._call(12, dummy, np.zeros_like(dummy))
        self.factor_seconds = time.perf_counter() - t0
        if error != 0:
            self._call(-1, dummy, np.zeros_like(dummy))
            reason = _PARDISO_ERRORS.get(error, "unknown error")
            if symmetric and error == -4:
                raise SolverError(
                    "PARDISO Cholesky factorization failed (error -4, zero or negative pivot): "
                    "the matrix is not positive definite (singular, or symmetric indefinite — "
                    "then factorize with symmetric=False)"
                )
            raise SolverError(f"PARDISO factorization failed with error {error}: {reason}")

        ip = self._iparm
        # Phase 12 filled iparm with MKL's defaults, among them iparm[7] = 2: two steps of
        # iterative refinement on *every* solve (measured: iparm[6] = 2 even without perturbed
        # pivots), i.e. three back-substitutions and two products with A per call — 2.5-6x the
        # cost of one back-substitution, for no gain on a stable factorisation. iparm[7] = 0
        # keeps MKL's documented safety net: two refinement steps only when pivots were
        # perturbed.
        ip[self._IPARM_REFINEMENT_MAX] = 0
        self.factor_nnz = int(ip[self._IPARM_FACTOR_NNZ])
        permanent_kb = int(ip[self._IPARM_PERMANENT_KB]) + int(ip[self._IPARM_NUMERIC_KB])
        self.memory_bytes = 1024 * permanent_kb
        self.peak_memory_bytes = 1024 * max(int(ip[self._IPARM_PEAK_SYMBOLIC_KB]), permanent_kb)
        self._closed = False

    @property
    def perturbed_pivots(self) -> int:
        """Pivots PARDISO perturbed during the factorisation (``iparm[13]``)."""
        return int(self._iparm[self._IPARM_PERTURBED_PIVOTS])

    @property
    def refinement_steps(self) -> int:
        """Iterative refinement steps of the last solve (``iparm[6]``)."""
        return int(self._iparm[self._IPARM_REFINEMENT_STEPS])

    def _call(self, phase: int, b: NDArray[np.float64], x: NDArray[np.float64]) -> int:
        error = ctypes.c_int32(0)
        nrhs = 1 if b.ndim == 1 else b.shape[1]
        self._fn(
            *self._args_head,
            ctypes.byref(ctypes.c_int32(phase)),
            *self._args_matrix,
            ctypes.byref(ctypes.c_int32(nrhs)),
            self._iparm_p,
            self._msglvl,
            b.ctypes.data_as(self._dbl_p),
            x.ctypes.data_as(self._dbl_p),
            ctypes.byref(error),
        )
        return error.value

    def _solve(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        # PARDISO wants column-major right-hand sides; a 1-D array already is.
        b = np.asfortranarray(b)
        x = np.empty_like(b, order="F")
        error = self._call(33, b, x)
        if error != 0:
            reason = _PARDISO_ERRORS.get(error, "unknown error")
            raise SolverError(f"PARDISO solve (phase 33) failed with error {error}: {reason}")
        return x

    def _release(self) -> None:
        dummy = np.zeros((0, 1), order="F")
        self._call(-1, dummy, dummy)  # phase -1: free all of this handle's internal memory
        # Our copy of the matrix was only needed by the factors: drop it too.
        self._args_matrix = ()
        empty_i = np.zeros(0, dtype=np.int32)
        self._a, self._ia, self._ja = np.zeros(0), empty_i, empty_i


class _SuperLUFactorization(Factorization):
    """scipy SuperLU factors."""

    def __init__(self, csr: sp.csr_array, symmetric: bool) -> None:
        super().__init__()
        self.kind = SolverKind.SUPERLU
        self.n = csr.shape[0]
        self.nnz = csr.nnz
        self.symmetric = symmetric
        # For SPD matrices a symmetric ordering with diagonal pivots keeps the fill of a
        # Cholesky-like factorisation; otherwise SuperLU's defaults (COLAMD, partial pivoting).
        options: dict[str, Any] = (
            {
                "permc_spec": "MMD_AT_PLUS_A",
                "diag_pivot_thresh": 0.0,
                "options": {"SymmetricMode": True},
            }
            if symmetric
            else {}
        )
        t0 = time.perf_counter()
        try:
            self._lu: spla.SuperLU | None = spla.splu(csr.tocsc(), **options)
        except RuntimeError as exc:  # "Factor is exactly singular"
            raise SolverError(
                f"SuperLU factorization failed: {exc} (the matrix is singular)"
            ) from exc
        self.factor_seconds = time.perf_counter() - t0
        if symmetric:
            # With diagonal pivoting and a symmetric ordering, A = Pᵀ L D Lᵀ P and U's diagonal
            # is D: positive definite iff no row swap was needed and every pivot is positive.
            # Checked so that symmetric=True means the same thing for both back-ends.
            lu = self._lu
            if not np.array_equal(lu.perm_r, lu.perm_c) or np.any(lu.U.diagonal() <= 0.0):
                self._lu = None
                raise SolverError(
                    "SuperLU factorization with symmetric=True found a zero or negative pivot: "
                    "the matrix is not positive definite (singular, or symmetric indefinite — "
                    "then factorize with symmetric=False)"
                )
        self.factor_nnz = int(self._lu.L.nnz + self._lu.U.nnz)
        self.memory_bytes = 12 * self.factor_nnz
        self.peak_memory_bytes = None
        self._closed = False

    def _solve(self, b: NDArray[np.float64]) -> NDArray[np.float64]:
        assert self._lu is not None
        x: NDArray[np.float64] = self._lu.solve(b)
        return x

    def _release(self) -> None:
        self._lu = None


# --------------------------------------------------------------------------------------------
# factorize
# --------------------------------------------------------------------------------------------


def _canonical_csr(matrix: Any) -> sp.csr_array:
    """Own float64 CSR copy with sorted, summed indices and no explicit zeros."""
    if sp.issparse(matrix):
        if np.issubdtype(matrix.dtype, np.complexfloating):
            raise TypeError("complex matrices are not supported")
        csr = sp.csr_array(matrix, dtype=np.float64, copy=True)
    else:
        dense = np.asarray(matrix)
        if np.iscomplexobj(dense):
            raise TypeError("complex matrices are not supported")
        if dense.ndim != 2:
            raise ValueError(f"matrix must be 2-D, got shape {dense.shape}")
        csr = sp.csr_array(dense.astype(np.float64))
    if csr.shape[0] != csr.shape[1]:
        raise ValueError(f"matrix must be square, got shape {csr.shape}")
    csr.sum_duplicates()
    csr.eliminate_zeros()
    csr.sort_indices()
    if not np.isfinite(csr.data).all():
        raise ValueError("matrix has non-finite (NaN or inf) entries")
    return csr


def _check_structure(csr: sp.csr_array) -> None:
    """Refuse a structurally singular matrix (empty row/column) before any back-end sees it.

    PARDISO may crash on empty rows, so this is a guard, not only a nicety.
    """
    n = csr.shape[0]
    empty_rows = np.flatnonzero(np.diff(csr.indptr) == 0)
    empty_cols = np.flatnonzero(np.bincount(csr.indices, minlength=n) == 0)
    for what, idx in (("row", empty_rows), ("column", empty_cols)):
        if idx.size:
            shown = ", ".join(str(i) for i in idx[:10]) + (", …" if idx.size > 10 else "")
            raise SolverError(
                f"matrix is singular: {idx.size} {what}(s) of zeros (index {shown}); "
                "a DOF without stiffness or mass is probably unconstrained"
            )


def _asymmetry(csr: sp.csr_array) -> tuple[float, float]:
    """``(max|A − Aᵀ|, max|A|)`` of a CSR matrix."""
    scale = float(np.abs(csr.data).max()) if csr.nnz else 0.0
    asym = abs(csr - csr.T)
    worst = float(asym.max()) if asym.nnz else 0.0
    return worst, scale


def is_symmetric(matrix: Any, rtol: float = SYMMETRY_RTOL) -> bool:
    """Whether a square matrix is symmetric to a relative tolerance.

    Parameters
    ----------
    matrix
        ``(n, n)`` scipy sparse matrix or array, or dense array.
    rtol
        Bound on ``max|A − Aᵀ| / max|A|``.

    Returns
    -------
    bool
        ``True`` when the bound holds (an all-zero matrix is symmetric).
    """
    csr = sp.csr_array(matrix, dtype=np.float64)
    if csr.shape[0] != csr.shape[1]:
        return False
    worst, scale = _asymmetry(csr)
    return worst <= rtol * scale


def _check_symmetric_positive(csr: sp.csr_array) -> None:
    """Refuse ``symmetric=True`` for a visibly nonsymmetric or non-positive matrix."""
    worst, scale = _asymmetry(csr)
    if worst > SYMMETRY_RTOL * scale:
        raise ValueError(
            f"symmetric=True but the matrix is not symmetric: max|A - Aᵀ| = {worst:.3e} "
            f"(max|A| = {scale:.3e}); factorize with symmetric=False"
        )
    diag = csr.diagonal()
    bad = np.flatnonzero(diag <= 0.0)
    if bad.size:
        raise SolverError(
            f"symmetric=True but the matrix is not positive definite: diagonal entry "
            f"{bad[0]} is {diag[bad[0]]:.3e} ≤ 0 ({bad.size} such entries)"
        )


def _residual_check(fact: Factorization, csr: sp.csr_array, tol: float) -> None:
    """Solve one pseudo-random system and refuse factors that cannot reach ``tol``.

    Why: pivoting LU back-ends do not reliably report singularity — PARDISO (mtype 11)
    replaces tiny pivots by 1e-13·‖A‖ and carries on, SuperLU only stops at an exactly zero
    pivot. For a singular matrix the random right-hand side has a component outside the range
    of ``A`` and the residual stays O(‖b‖/√n); a non-singular matrix factorised by a
    backward-stable method gives about ε·cond(A)/√n. The check costs one back-substitution
    and one product with ``A``.
    """
    rng = np.random.default_rng(20240617)  # fixed seed: reproducible verdicts
    b = rng.standard_normal(fact.n)
    x = fact._solve(b)
    if not np.isfinite(x).all():
        residual = np.inf
    else:
        residual = float(np.linalg.norm(csr @ x - b) / np.linalg.norm(b))
    fact.check_residual = residual
    if not residual <= tol:
        extra = ""
        if isinstance(fact, _PardisoFactorization) and fact.perturbed_pivots:
            extra = f", {fact.perturbed_pivots} perturbed pivot(s)"
        fact.close()
        raise SolverError(
            f"matrix is singular or numerically singular: a test solve left a relative "
            f"residual of {residual:.3e} > {tol:.1e} ({fact.kind.value}{extra}); check the "
            "boundary conditions (rigid-body modes) and DOFs without stiffness"
        )


def _small_factor_to_superlu(fact: Factorization, csr: sp.csr_array) -> Factorization:
    """SuperLU's factors instead of a small PARDISO Cholesky's (module docstring), or ``fact``."""
    if fact.factor_nnz is None or fact.factor_nnz > SMALL_FACTOR_ENTRIES:
        return fact
    try:
        small = _SuperLUFactorization(csr, symmetric=True)
    except SolverError:  # SuperLU's pivots say "not positive definite": keep PARDISO's verdict
        return fact
    assert small.factor_nnz is not None
    if small.factor_nnz > SMALL_FACTOR_FILL_RATIO * fact.factor_nnz:
        small.close()
        return fact
    fact.close()
    return small


def factorize(
    matrix: Any,
    kind: SolverKind | str = SolverKind.AUTO,
    symmetric: bool = False,
    *,
    check_tol: float | None = DEFAULT_CHECK_TOL,
) -> Factorization:
    """Factorise a square sparse matrix once, for many solves.

    Parameters
    ----------
    matrix
        ``(n, n)`` scipy sparse matrix or array (any format) or dense array, real. It is
        copied: changing it afterwards does not affect the factorisation.
    kind
        Back-end, or its name. ``AUTO`` uses PARDISO when MKL loads, SuperLU otherwise; with
        ``symmetric=True`` also SuperLU when PARDISO's factor is small (at most
        :data:`SMALL_FACTOR_ENTRIES` entries, module docstring).
    symmetric
        ``True`` declares the matrix symmetric **positive definite** (e.g. a Newmark effective
        matrix). PARDISO then runs a Cholesky factorisation of the upper triangle (mtype 2:
        about half the memory and twice the speed of LU); SuperLU uses a symmetric ordering.
        The matrix is checked to be symmetric (relative asymmetry ≤ 1e-10, only the upper
        triangle is used) and to have a positive diagonal. ``False`` (default): general LU
        with pivoting (PARDISO mtype 11).
    check_tol
        After factorising, one system with a pseudo-random right-hand side is solved and a
        relative residual ``‖A x − b‖₂/‖b‖₂`` above ``check_tol`` raises :class:`SolverError`.
        This catches singular matrices that pivoting does not report, and refuses matrices so
        ill-conditioned (condition number above roughly ``check_tol/ε·√n``) that solutions
        would carry few correct digits. ``None`` skips the check.

    Returns
    -------
    Factorization
        Factors ready for :meth:`Factorization.solve`.

    Raises
    ------
    SolverError
        The matrix is singular (empty row or column, zero pivot, failed residual check), not
        positive definite with ``symmetric=True``, or PARDISO was requested but is unavailable.
    ValueError
        The matrix is not square, has non-finite entries, ``symmetric=True`` for a
        nonsymmetric matrix, or ``kind`` is not a solver name.
    TypeError
        The matrix is complex.
    """
    resolved = resolve_solver_kind(kind)
    csr = _canonical_csr(matrix)
    if csr.shape[0] == 0:
        raise ValueError("matrix is empty (0 × 0)")
    _check_structure(csr)
    if symmetric:
        _check_symmetric_positive(csr)
    fact: Factorization
    if resolved is SolverKind.PARDISO:
        library = _load_pardiso()
        assert library is not None  # resolve_solver_kind checked it
        fact = _PardisoFactorization(csr, symmetric, library)
        if SolverKind(kind) is SolverKind.AUTO and symmetric:
            fact = _small_factor_to_superlu(fact, csr)
    else:
        fact = _SuperLUFactorization(csr, symmetric)
    if check_tol is not None:
        _residual_check(fact, csr, check_tol)
    return fact
