"""numba's jit options and thread pool, shared by the kernels of :mod:`fetrack.kernels`."""

from __future__ import annotations

from typing import TypedDict

import numba


class JitOptions(TypedDict):
    """The keyword arguments of :data:`JIT`, typed so that ``numba.njit(**JIT)`` type-checks."""

    cache: bool
    fastmath: bool
    boundscheck: bool
    nogil: bool


#: Options of every ``numba.njit`` of the package: cached on disk (next to the modules, in
#: ``__pycache__``), no fastmath (no reassociation, no FMA contraction), no bounds checks, and
#: the GIL released while compiled code runs (the track–soil step computes the soil's restoring
#: force on a second thread while the main thread solves the track: ``analysis.soil_overlap``).
JIT: JitOptions = {"cache": True, "fastmath": False, "boundscheck": False, "nogil": True}


def set_num_threads(n: int) -> None:
    """Set the number of threads numba's parallel kernels use from now on.

    Parameters
    ----------
    n
        ``1 <= n <=`` :func:`max_threads`.
    """
    numba.set_num_threads(int(n))


def get_num_threads() -> int:
    """Number of threads numba's parallel kernels currently use."""
    return int(numba.get_num_threads())


def threading_layer() -> str:
    """numba's threading layer in use (``"omp"``, ``"tbb"``, ``"workqueue"``), after a run."""
    try:
        return str(numba.threading_layer())
    except ValueError:  # no parallel kernel has run yet
        return "not initialised"


def max_threads() -> int:
    """Largest thread count numba was started with (``NUMBA_NUM_THREADS``)."""
    # numba's stubs do not declare its configuration variables (set at import from the
    # environment), so mypy cannot see this attribute
    return int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
