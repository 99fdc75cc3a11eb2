"""Windowed columns of ``K_eff⁻¹`` at the two rails' DOFs: the wheels' dynamic compliance.

The Newton closure of the lateral wheel–rail contact needs ``A = Nᵀ K_eff⁻¹ N`` at the wheels'
rail rows every step. :class:`~fetrack.integrators.columns.DofColumns` keeps each rail DOF's
column at every rail DOF: on a 600 m track that is 20,000 columns of 20,000 entries (3 GB)
and 20,000 back-substitutions. But ``K_eff = K + M/(βΔt²) + …`` carries the rails' inertia,
which localises its inverse: a column decays within a few decimetres of its DOF (at
``Δt = 5e-4`` s the rail's mass term ``ρA/(βΔt²) ≈ 1e9`` N/m² against its bending ``EI``
gives ``(EI / (ρA/(βΔt²)))^{1/4} ≈ 0.3`` m). So each column is kept only on the rail nodes
within ``half`` nodes of its own (the *window*), and ``half`` is measured, not assumed: the
smallest one beyond which every probed column (ten unit loads at the middle node) has fallen
below ``tol`` of its largest entry.

The columns then also come cheaply: unit loads at nodes ``2 half + 1`` apart do not see each
other inside their windows (each window lies ``> half`` nodes from every other load), so one
back-substitution gives the columns of one component at every ``(2 half + 1)``-th node: all
columns of the track cost ``10 (2 half + 1)`` back-substitutions, whatever its length. The
truncation error is below ``tol`` of a column's peak (``tests/test_lateral_consist_track.py``
checks the compliance against whole columns).

Both rails must have their nodes at the same ``x`` (the track mesh builds them so).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from fetrack.elements.dofs import Dof, global_dof
from fetrack.kernels.wheel_rail import window_compliance
from fetrack.model.model import Model

__all__ = ["COMPONENTS", "RailWindowColumns"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: The rail DOFs a wheel's rows use, per rail (left: slots 0–4, right: 5–9).
COMPONENTS = (Dof.UY, Dof.UZ, Dof.RX, Dof.RY, Dof.RZ)
RAILS = ("left", "right")


class RailWindowColumns:
    """``K_eff⁻¹`` columns of the rails' DOFs on their windows (module docstring).

    Parameters
    ----------
    model
        The track (rails ``left`` and ``right`` with common node positions).
    solve
        Back-substitution ``(n, k) -> (n, k)`` with ``K_eff``.
    n
        Size of the system.
    tol
        Relative size of the entries left out of a column.
    chunk
        Right-hand sides per back-substitution call.

    Raises
    ------
    ValueError
        The rails' nodes are not at the same positions.
    """

    def __init__(
        self,
        model: Model,
        solve: Callable[[FloatArray], FloatArray],
        n: int,
        tol: float = 1e-12,
        chunk: int = 32,
    ) -> None:
        left, right = (model.rail(r) for r in RAILS)
        if left.x.shape != right.x.shape or not np.allclose(left.x, right.x, atol=1e-9):
            raise ValueError("windowed rail columns need both rails' nodes at the same x")
        dofmap = model.track()[1].dofmap
        nn = left.x.size
        node_dofs = np.full((nn, 10), -1, dtype=np.int64)
        for r, line in enumerate((left, right)):
            for c, comp in enumerate(COMPONENTS):
                node_dofs[:, 5 * r + c] = dofmap.to_free(global_dof(line.nodes, comp))
        self.x = np.asarray(left.x, dtype=np.float64)
        self.n = int(n)
        slot = np.full(self.n, -1, dtype=np.int64)
        kk, cc = np.nonzero(node_dofs >= 0)
        slot[node_dofs[kk, cc]] = 10 * kk + cc
        self.slot = slot
        self.node_dofs = node_dofs
        self.half = self._measure_half(solve, tol)
        self.cols = self._all_columns(solve, chunk)
        self.solves = 10 + 10 * (2 * self.half + 1)

    def _measure_half(self, solve: Callable[[FloatArray], FloatArray], tol: float) -> int:
        nn = self.x.size
        mid = nn // 2
        probe = [d for d in self.node_dofs[mid] if d >= 0]
        e = np.zeros((self.n, len(probe)))
        e[probe, np.arange(len(probe))] = 1.0
        sol = np.asarray(solve(e)).reshape(self.n, len(probe))
        half = 0
        for j in range(len(probe)):
            col = sol[:, j]
            rail = np.where(self.node_dofs >= 0, col[np.maximum(self.node_dofs, 0)], 0.0)
            per_node = np.max(np.abs(rail), axis=1)
            big = np.flatnonzero(per_node > tol * float(per_node.max()))
            half = max(half, int(np.max(np.abs(big - mid))))
        return min(half + 1, nn - 1)

    def _all_columns(self, solve: Callable[[FloatArray], FloatArray], chunk: int) -> FloatArray:
        nn, half = self.x.size, self.half
        period = 2 * half + 1
        width = 2 * half + 1
        cols = np.zeros((nn, 10, width, 10))
        jobs = [(c, p) for c in range(10) for p in range(min(period, nn))]
        pad = np.full((nn + 2 * half, 10), -1, dtype=np.int64)
        pad[half : half + nn] = self.node_dofs
        for start in range(0, len(jobs), chunk):
            batch = jobs[start : start + chunk]
            rhs = np.zeros((self.n, len(batch)))
            for b, (c, p) in enumerate(batch):
                d = self.node_dofs[p::period, c]
                rhs[d[d >= 0], b] = 1.0
            sol = np.asarray(solve(rhs)).reshape(self.n, len(batch))
            for b, (c, p) in enumerate(batch):
                ks = np.arange(p, nn, period)
                ks = ks[self.node_dofs[ks, c] >= 0]
                win = pad[ks[:, None] + np.arange(width)]  # nodes k − half … k + half
                cols[ks, c] = np.where(win >= 0, sol[np.maximum(win, 0), b], 0.0)
        return cols

    def compliance(self, dofs: IntArray, coef: FloatArray) -> FloatArray:
        """``(w, w)`` ``Nᵀ K_eff⁻¹ N`` of the rows ``dofs, coef`` ``(w, q)`` (rail DOFs only,
        or weight 0)."""
        return np.asarray(
            window_compliance(
                self.slot,
                np.ascontiguousarray(dofs, dtype=np.int64),
                np.ascontiguousarray(coef, dtype=np.float64),
                self.cols,
                self.half,
            )
        )
