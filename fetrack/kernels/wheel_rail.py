"""The lateral wheel–rail law on the rails' measures, compiled, with its per-wheelset Jacobian.

The same arithmetic as :func:`fetrack.vehicle.wheel_rail.wheel_rail_forces` followed by the
rail loads of :meth:`fetrack.run.lateral_track.LateralCarTrack.wheel_forces` (their numpy
reference; ``tests/test_wheel_rail_kernel.py`` checks them equal to 1e-12): per wheelset the
contact table looked up at its shift relative to the mean of its two rails' heads, Hertz normal
forces, Kalker's linear creep forces saturated by Shen–Hedrick–Elkins, and the loads
``(−F_y, −F_z, −Δy F_z + e F_y)`` on each rail's three measures (lateral, vertical, twist).

A wheelset's loads depend on its own rails' six measures and six rates only, so the Jacobian
of all the loads with respect to all the measures is block diagonal: :func:`contact_jacobian`
returns the ``(m, 6, 6)`` blocks by forward differences of each wheelset's law, one wheelset
at a time (the Newton closure of each step needs them; a dense finite-difference Jacobian of
the ``24 N`` unknowns of ``N`` cars would cost ``24 N`` evaluations of the whole law).

The table's shifts must be uniformly spaced (:meth:`~fetrack.vehicle.wheel_rail.WheelRailTable.
from_geometry` makes them so); a shift outside the table sets ``status`` to ``1 + w`` for the
first such wheelset ``w`` (the caller raises).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from fetrack.kernels._numba import JIT

__all__ = ["contact_jacobian", "contact_loads"]

FloatArray = NDArray[np.float64]


@numba.njit(**JIT)
def _interp(
    y0: float, h: float, table: FloatArray, col: int, y: float
) -> float:  # pragma: no cover - compiled
    n = table.shape[0]
    s = (y - y0) / h
    i = math.floor(s)
    if i < 0:
        i = 0
    if i > n - 2:
        i = n - 2
    f = s - i
    return table[i, col] + f * (table[i + 1, col] - table[i, col])


@numba.njit(**JIT)
def _wheelset(
    tab: FloatArray,
    y0: float,
    h: float,
    consts: FloatArray,
    q: FloatArray,
    v: FloatArray,
    kappa: float,
    meas: FloatArray,
    rate: FloatArray,
    out: FloatArray,
) -> bool:  # pragma: no cover - compiled
    """One wheelset: ``out`` ``(6, 6)``: rows 0–1 per wheel (left, right) its
    ``(normal, F_y, F_z, F_x)``, row 4 the generalised forces on ``(y, z, roll, pitch, yaw)``,
    row 5 the loads ``(l_y, l_z, l_θ)`` of the left rail then the right; ``False`` off the
    table.

    ``tab`` ``(n, 8)``: roll, height, eta (2), radius (2), angle (2); ``consts``: nominal
    radius, hertz, f11, f22, reference load, friction (< 0: none), speed, e, half centres.
    """
    r0, kh, f11, f22, nref, mu, vv, e, half = (
        consts[0],
        consts[1],
        consts[2],
        consts[3],
        consts[4],
        consts[5],
        consts[6],
        consts[7],
        consts[8],
    )
    y, z, roll, yaw = q[0], q[1], q[2], q[4]
    vy, vz, vroll, vspin, vyaw = v[0], v[1], v[2], v[3], v[4]
    n = tab.shape[0]
    y_hi = y0 + h * (n - 1)
    # Δy of each contact from its rail's centre line: the table at the absolute shift
    if y < y0 or y > y_hi:
        return False
    hl0 = meas[0, 0] - e * meas[0, 2]
    hl1 = meas[1, 0] - e * meas[1, 2]
    ys = y - 0.5 * (hl0 + hl1)
    if ys < y0 or ys > y_hi:
        return False
    roll0 = _interp(y0, h, tab, 0, ys)
    z0 = _interp(y0, h, tab, 1, ys)
    gy = 0.0
    gz = 0.0
    groll = 0.0
    gpitch = 0.0
    gyaw = 0.0
    for s in range(2):
        side = 1.0 if s == 0 else -1.0
        eta_abs = _interp(y0, h, tab, 2 + s, y)
        dy = y + eta_abs - side * half
        head_z = meas[s, 1] + dy * meas[s, 2]
        head_vy = rate[s, 0] - e * rate[s, 2]
        head_vz = rate[s, 1] + dy * rate[s, 2]
        eta = _interp(y0, h, tab, 2 + s, ys)
        r = _interp(y0, h, tab, 4 + s, ys)
        delta = _interp(y0, h, tab, 6 + s, ys)
        cd = math.cos(delta)
        sd = math.sin(delta)
        lift = (z - z0) + eta * (roll - roll0) - head_z
        approach = -lift * cd
        if approach < 0.0:
            approach = 0.0
        normal = kh * approach**1.5
        path = vv * (1.0 - kappa * (y + eta))
        xi_x = (path - eta * vyaw - (vv / r0 + vspin) * r) / vv
        lat = (vy - head_vy + r * vroll - vv * yaw) * cd
        vert = vz - head_vz + eta * vroll
        xi_y = (lat + vert * side * sd) / vv
        scale = (normal / nref) ** (2.0 / 3.0)
        fx = -f11 * scale * xi_x
        ft = -f22 * scale * xi_y
        if mu >= 0.0:
            limit = mu * normal
            res = math.hypot(fx, ft)
            if res > 0.0:
                ratio = res / limit if limit > 0.0 else 0.0
                k = 1.0 - ratio / 3.0 + ratio * ratio / 27.0 if ratio < 3.0 else 1.0 / ratio
                fx *= k
                ft *= k
        fy = ft * cd - normal * side * sd
        fz = ft * side * sd + normal * cd
        out[s, 0] = normal
        out[s, 1] = fy
        out[s, 2] = fz
        out[s, 3] = fx
        gy += fy
        gz += fz
        groll += r * fy + eta * fz
        gpitch += -r * fx
        gyaw += -eta * fx
        out[5, 3 * s] = -fy
        out[5, 3 * s + 1] = -fz
        out[5, 3 * s + 2] = -dy * fz + e * fy
    out[4, 0] = gy
    out[4, 1] = gz
    out[4, 2] = groll
    out[4, 3] = gpitch
    out[4, 4] = gyaw
    return True


@numba.njit(**JIT)
def contact_loads(
    tab: FloatArray,
    y0: float,
    h: float,
    consts: FloatArray,
    q: FloatArray,
    v: FloatArray,
    kappa: FloatArray,
    meas: FloatArray,
    rate: FloatArray,
    out: FloatArray,
) -> int:  # pragma: no cover - compiled
    """All wheelsets' forces and rail loads (module docstring).

    Parameters
    ----------
    tab, y0, h, consts
        The table (see :func:`_wheelset`), its first shift (m) and step (m), the constants.
    q, v
        ``(m, 5)`` wheelset coordinates and rates.
    kappa
        ``(m,)`` the track curvature at each wheelset, 1/m.
    meas, rate
        ``(m, 2, 3)`` the rails' measures and rates at the wheels.
    out
        ``(m, 6, 6)`` filled as :func:`_wheelset`'s.

    Returns
    -------
    int
        0, or ``1 + w`` for the first wheelset off the table.
    """
    for w in range(q.shape[0]):
        if not _wheelset(tab, y0, h, consts, q[w], v[w], kappa[w], meas[w], rate[w], out[w]):
            return 1 + w
    return 0


@numba.njit(**JIT)
def contact_jacobian(
    tab: FloatArray,
    y0: float,
    h: float,
    consts: FloatArray,
    q: FloatArray,
    v: FloatArray,
    kappa: FloatArray,
    meas: FloatArray,
    rate: FloatArray,
    rate_factor: float,
    out: FloatArray,
    jac: FloatArray,
) -> int:  # pragma: no cover - compiled
    """:func:`contact_loads` and ``jac`` ``(m, 6, 6)``: ``∂l/∂m + c ∂l/∂ṁ`` of each wheelset's
    six loads along measures that move their rates by ``c`` (``rate_factor``) per unit, forward
    differences of step ``1e-9`` m (rad) on the measures, ``c 1e-9`` on the rates."""
    scratch = np.empty((6, 6))
    mp = np.empty((2, 3))
    rp = np.empty((2, 3))
    step = 1e-9
    for w in range(q.shape[0]):
        if not _wheelset(tab, y0, h, consts, q[w], v[w], kappa[w], meas[w], rate[w], out[w]):
            return 1 + w
        for j in range(6):
            for a in range(2):
                for b in range(3):
                    mp[a, b] = meas[w, a, b]
                    rp[a, b] = rate[w, a, b]
            mp[j // 3, j % 3] += step
            rp[j // 3, j % 3] += rate_factor * step
            if not _wheelset(tab, y0, h, consts, q[w], v[w], kappa[w], mp, rp, scratch):
                return 1 + w
            for i in range(6):
                jac[w, i, j] = (scratch[5, i] - out[w, 5, i]) / step
    return 0


@numba.njit(**JIT)
def window_compliance(
    slot: NDArray[np.int64],
    dofs: NDArray[np.int64],
    coef: FloatArray,
    cols: FloatArray,
    half: int,
) -> FloatArray:  # pragma: no cover - compiled
    """``(w, w)`` ``Nᵀ K_eff⁻¹ N`` of the rows ``(dofs, coef)`` ``(w, q)`` from windowed columns.

    ``slot[d] = 10 k + c``: node ``k`` along the rails and component ``c`` (0–9) of reduced DOF
    ``d`` (−1: not a rail DOF, weight must be 0); ``cols[k, c, j, c2]`` the entry of the column
    of ``(k, c)`` at ``(k + j − half, c2)`` (0 beyond the window of ``half`` nodes).
    """
    w, nq = dofs.shape
    out = np.zeros((w, w))
    for a in range(w):
        for b in range(a, w):
            s = 0.0
            for ta in range(nq):
                ca = coef[a, ta]
                if ca == 0.0:
                    continue
                sa = slot[dofs[a, ta]]
                ka, pa = sa // 10, sa % 10
                for tb in range(nq):
                    cb = coef[b, tb]
                    if cb == 0.0:
                        continue
                    sb = slot[dofs[b, tb]]
                    j = sb // 10 - ka + half
                    if j < 0 or j > 2 * half:
                        continue
                    s += ca * cb * cols[ka, pa, j, sb % 10]
            out[a, b] = s
            out[b, a] = s
    return out
