"""The load of spring bases that settle in time (a bridge support's settlement history).

A spring–dashpot ``K``, ``C`` from a node (displacement ``z``, up positive) to a base that
settles by ``d(t)`` (down positive, so the base is at ``−d``) pushes the node with
``−K (z + d) − C (ż + ḋ)`` (seed 003 eq. 11 with the dashpot seeing the base's velocity). The
``−K z − C ż`` part is in the operators; the static states hold ``−K d(0)``
(:attr:`fetrack.model.assembly.TrackOperators.gravity`); :class:`BaseMotionLoad` is the rest,
``−K (d(t) − d(0)) − C ḋ(t)``, which a dynamic run adds at each step. At ``t ≤ 0`` it is
zero: the initial state is static, its base at rest (a history moving at ``t = 0`` starts
moving just after it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fetrack.case.bridge import piecewise_linear
from fetrack.elements.dofs import DOFS_PER_NODE, DofMap
from fetrack.mesh.parts import BaseMotionGroup

__all__ = ["BaseMotionLoad", "base_motion_load"]


@dataclass(frozen=True)
class _Law:
    dofs: NDArray[np.int64]  # (n,) reduced DOFs
    stiffness: NDArray[np.float64]  # (n,) N/m
    damping: NDArray[np.float64]  # (n,) N s/m
    times: tuple[float, ...]  # s
    settlement: tuple[float, ...]  # m, down positive


@dataclass(frozen=True)
class BaseMotionLoad:
    """``t -> (n_free,)`` the load of the settling spring bases beyond their ``t = 0`` state,
    N (see the module docstring)."""

    n_dofs: int
    laws: tuple[_Law, ...]

    def force(self, t: float) -> NDArray[np.float64]:
        """``(n_free,)`` ``−K (d(t) − d(0)) − C ḋ(t)`` at ``t`` (s), N; zero at ``t ≤ 0``."""
        f = np.zeros(self.n_dofs)
        if t <= 0.0:
            return f
        for law in self.laws:
            d, rate = piecewise_linear(law.times, law.settlement, t)
            d0, _ = piecewise_linear(law.times, law.settlement, 0.0)
            np.add.at(f, law.dofs, -law.stiffness * (d - d0) - law.damping * rate)
        return f


def base_motion_load(groups: tuple[BaseMotionGroup, ...], dofmap: DofMap) -> BaseMotionLoad | None:
    """The :class:`BaseMotionLoad` of a mesh's ``groups`` on the reduced DOFs of ``dofmap``
    (``None`` without groups). A spring on a removed DOF loads nothing."""
    laws = []
    for g in groups:
        dofs = dofmap.to_free(g.nodes * DOFS_PER_NODE + g.component)
        kept = dofs >= 0
        laws.append(
            _Law(
                dofs[kept],
                g.stiffness[kept],
                g.damping[kept],
                tuple(float(v) for v in g.times),
                tuple(float(v) for v in g.settlement),
            )
        )
    return BaseMotionLoad(dofmap.n_free, tuple(laws)) if laws else None
