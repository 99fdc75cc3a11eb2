"""The wheels' envelopes along x (``wheel.force``, ``wheel.lift``), folded in compiled.

One step of :meth:`fetrack.run.envelopes.EnvelopeTracker._update_wheels` for every wheel of
an envelope: the value at the node nearest each wheel (both nodes when it is midway, to
1e-9 m) and, over the nodes the wheel swept since the previous step, the value interpolated
linearly in x between the two steps (constant where the wheel was off the envelope at one of
them). Its reference is that method's Python loop (``reference = True``), which
``tests/test_kernels.py`` compares it with, bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from fetrack.kernels._numba import JIT

__all__ = ["fold_wheels"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@numba.njit(**JIT)
def fold_wheels(
    x: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    wheels: IntArray,
    xs: FloatArray,
    fs: FloatArray,
    xp_all: FloatArray,
    fp_all: FloatArray,
    has_last: bool,
) -> None:  # pragma: no cover - compiled
    """Fold one step into ``lo``, ``hi`` ``(len(wheels), nx)`` (in place).

    Parameters
    ----------
    x
        ``(nx,)`` the envelope's nodes along x, increasing, m.
    wheels
        The wheel of each row of ``lo``/``hi``.
    xs, fs
        ``(w,)`` every wheel's position (m) and value now.
    xp_all, fp_all, has_last
        The same at the previous step, if there was one.
    """
    nx = x.size
    first, last = x[0], x[nx - 1]
    for row in range(wheels.size):
        j = wheels[row]
        xc, fc = xs[j], fs[j]
        on_c = first <= xc <= last
        if on_c:
            k = np.searchsorted(x, xc)
            excess = (x[k] - xc) - (xc - x[k - 1]) if k > 0 else -np.inf
            if abs(excess) <= 1e-9:
                n0, n1 = k - 1, k
            elif excess > 0:
                n0, n1 = k - 1, k - 1
            else:
                n0, n1 = k, k
            for nn in (n0, n1):
                lo[row, nn] = min(lo[row, nn], fc)
                hi[row, nn] = max(hi[row, nn], fc)
        if not has_last:
            continue
        xp, fp = xp_all[j], fp_all[j]
        on_p = first <= xp <= last
        if xp == xc or not (on_p or on_c):
            continue
        start = np.searchsorted(x, min(xp, xc), side="right")
        stop = np.searchsorted(x, max(xp, xc))
        for i in range(start, stop):
            val = fp + (fc - fp) * (x[i] - xp) / (xc - xp) if on_p and on_c else fc if on_c else fp
            lo[row, i] = min(lo[row, i], val)
            hi[row, i] = max(hi[row, i], val)
