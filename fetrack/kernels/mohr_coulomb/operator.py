"""Linear and Mohr–Coulomb cells of one mesh as one explicit operator (the soil's ``apply``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fetrack.kernels.mohr_coulomb.forces import PlasticHexForces


class NonlinearSoilOperator:
    """Restoring force of a mesh with linear and Mohr–Coulomb cells, in the operator protocol.

    ``apply(u) = K_lin u + f_int(u)`` (the linear matrix-free product over the elastic cells
    and the internal forces of the plastic cells, committed each call), and
    ``apply_combined(u, v, β) = apply(u) + β (K_lin + K_pl) v`` with ``K_pl`` the elastic
    stiffness of the plastic cells (stiffness-proportional Rayleigh damping on the elastic
    stiffness). The Gershgorin bound and the diagonal are those of ``K_lin + K_pl``: the
    elastic–perfectly-plastic tangent is never stiffer than the elastic one, so the explicit
    step bound of the elastic mesh holds.

    Parameters
    ----------
    linear
        Operator of the elastic cells (``apply``, ``apply_combined``, ``abs_row_sum``,
        ``diagonal``, as :class:`fetrack.kernels.HexStiffnessOperator`), or ``None``.
    plastic
        The :class:`PlasticHexForces` of the Mohr–Coulomb cells.
    plastic_elastic
        The elastic stiffness operator of the same Mohr–Coulomb cells.

    Notes
    -----
    With ``plastic.lazy`` the internal forces are taken as ``K_pl u + (f_int(u) − K_pl u)``:
    the product over all plastic cells in the same pass as their damping (``K_pl (u + β v)``)
    and the residual of :meth:`PlasticHexForces.residual`, which a certainly elastic cell adds
    from store. That needs ``plastic_elastic`` to be the stiffness the kernel integrates
    (2×2×2 Gauss points; the element matrices of :mod:`fetrack.elements.hex8` are, on
    parallelepiped cells): a product of a test vector decides at construction, and on a
    mismatch ``K_pl u`` is taken with :attr:`PlasticHexForces.elastic_operator` instead.
    """

    uses_numba_threads = True

    def __init__(self, linear: Any, plastic: PlasticHexForces, plastic_elastic: Any) -> None:
        if linear is not None and tuple(linear.shape) != plastic.shape:
            raise ValueError("linear and plastic operators must have the same shape")
        if tuple(plastic_elastic.shape) != plastic.shape:
            raise ValueError("plastic_elastic must have the plastic operator's shape")
        self.linear = linear
        self.plastic = plastic
        self.plastic_elastic = plastic_elastic
        self._own_elastic: Any = None
        if plastic.lazy:
            own = plastic.elastic_operator
            x = np.random.default_rng(0).uniform(-1.0, 1.0, plastic.shape[0])
            ref = np.asarray(own.apply(x), dtype=np.float64)
            got = np.asarray(plastic_elastic.apply(x), dtype=np.float64)
            scale = float(np.max(np.abs(ref))) if ref.size else 0.0
            if not np.allclose(got, ref, rtol=0.0, atol=1e-10 * scale):
                self._own_elastic = own

    def _plastic_forces(
        self, u: ArrayLike, v: ArrayLike | None, beta: float, r: NDArray[np.float64]
    ) -> None:
        # r += f_int(u) (+ β K_pl v), committing the plastic state
        if not self.plastic.lazy:
            if v is not None:
                self.plastic_elastic.apply_combined(None, v, beta, out=r, accumulate=True)
            self.plastic.apply(u, r, accumulate=True)
            return
        if self._own_elastic is None:
            if v is None:
                self.plastic_elastic.apply(u, out=r, accumulate=True)
            else:
                self.plastic_elastic.apply_combined(u, v, beta, out=r, accumulate=True)
        else:
            if v is not None:
                self.plastic_elastic.apply_combined(None, v, beta, out=r, accumulate=True)
            self._own_elastic.apply(u, out=r, accumulate=True)
        self.plastic.apply_residual(u, r, accumulate=True)

    @property
    def shape(self) -> tuple[int, int]:
        """``(3 n_nodes, 3 n_nodes)``."""
        return self.plastic.shape

    def _out(self, out: NDArray[np.float64] | None, accumulate: bool) -> NDArray[np.float64]:
        if out is None:
            if accumulate:
                raise ValueError("accumulate=True needs an out array")
            return np.zeros(self.shape[0])
        if not accumulate:
            out.fill(0.0)
        return out

    def apply(
        self, u: ArrayLike, out: NDArray[np.float64] | None = None, *, accumulate: bool = False
    ) -> NDArray[np.float64]:
        """``K_lin u + f_int(u)``, N (commits the plastic state)."""
        r = self._out(out, accumulate)
        if self.linear is not None:
            self.linear.apply(u, out=r, accumulate=True)
        self._plastic_forces(u, None, 0.0, r)
        return r

    def apply_combined(
        self,
        u: ArrayLike | None,
        v: ArrayLike,
        beta: float | ArrayLike,
        out: NDArray[np.float64] | None = None,
        *,
        accumulate: bool = False,
    ) -> NDArray[np.float64]:
        """``apply(u) + β (K_lin + K_pl) v``, N; ``u = None`` for the damping part alone.

        ``beta`` is one scalar (s): the two operators hold different cells, so a per-cell
        array has no single cell order here.
        """
        if not isinstance(beta, float | int):
            raise NotImplementedError("a per-cell Rayleigh beta on a nonlinear soil operator")
        r = self._out(out, accumulate)
        if self.linear is not None:
            self.linear.apply_combined(u, v, beta, out=r, accumulate=True)
        if u is None:
            self.plastic_elastic.apply_combined(None, v, beta, out=r, accumulate=True)
        else:
            self._plastic_forces(u, v, float(beta), r)
        return r

    def abs_row_sum(self, cell_weight: float | None = None) -> NDArray[np.float64]:
        """Absolute row sums of ``K_lin + K_pl`` (the stability bound's input), N/m."""
        if cell_weight is not None and not isinstance(cell_weight, float | int):
            raise NotImplementedError("per-cell weights of a nonlinear soil operator")
        r = np.asarray(self.plastic_elastic.abs_row_sum(cell_weight), dtype=np.float64)
        if self.linear is not None:
            r = r + self.linear.abs_row_sum(cell_weight)
        return r

    def checkpoint_state(self) -> dict[str, Any]:
        """The plastic cells' committed state (:meth:`PlasticHexForces.checkpoint_state`)."""
        return self.plastic.checkpoint_state()

    def restore_checkpoint_state(self, state: dict[str, Any]) -> None:
        """Take back what :meth:`checkpoint_state` saved."""
        self.plastic.restore_checkpoint_state(state)

    def diagonal(self) -> NDArray[np.float64]:
        """Diagonal of ``K_lin + K_pl``, N/m."""
        d = np.asarray(self.plastic_elastic.diagonal(), dtype=np.float64)
        if self.linear is not None:
            d = d + self.linear.diagonal()
        return d
