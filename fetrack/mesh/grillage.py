"""The stack of a ``layered`` segment as a grillage (``[segments.stack] grillage = true``).

The layers stay beams on the track axis, but each now twists: its St Venant torsion constant
(:func:`torsion_constant`, a solid rectangle ``width × thickness``) and its rotational mass
(the beam's polar inertia ``ρ (w³ t + w t³)/12``), and each spring layer under it resists the
twist over the upper layer's width ``w``: a Winkler layer of ``k`` N/m² spread evenly under
``w`` holds a rotation ``θ`` about x with ``k w²/12`` N m/rad per metre
(:func:`rocking_stiffness`, damping ``c w²/12`` alike). The rails bear on the top layer through
cross members, one per seat and rail, from the axis node to a node at the rail's ``y``
(:func:`rail_arms`): the slab is taken as rigid across its width (stiff arms, ``ARM_FACTOR``
times the top layer's vertical second moment; no transverse bending), so that a load on one
rail bends *and* twists the slab.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from fetrack.mesh.parts import TOL, BeamGroup, NodeBuilder, SectionConstants, beam_group

__all__ = ["ARM_FACTOR", "rail_arms", "rocking_stiffness", "torsion_constant"]

ARM_FACTOR = 1.0e4
"""The cross members' second moments and torsion constant as a multiple of the top layer's
vertical second moment (with its Young's modulus): rigid against the pads (seed 003's slab,
1.2 m × 0.19 m: EI = 2.4e11 N m², over 0.72 m a tip compliance 3e-5 of a 6e7 N/m pad's) yet
far from the solver's conditioning limit. A top layer of negligible stiffness makes soft arms."""


def torsion_constant(width: float, thickness: float) -> float:
    """St Venant torsion constant of a solid rectangle, m⁴ (lengths m): with ``a ≥ b`` its
    sides, ``J = a b³ (1/3 − 0.21 (b/a) (1 − (b/a)⁴/12))`` (Roark's Formulas for Stress and
    Strain, Table 10.7; within ~0.2 % of the exact series, 0.15 % for a square)."""
    a, b = max(width, thickness), min(width, thickness)
    r = b / a
    return a * b**3 * (1.0 / 3.0 - 0.21 * r * (1.0 - r**4 / 12.0))


def rocking_stiffness(per_length: float, width: float) -> float:
    """Rotational stiffness about x per metre (N m/rad per m) of a Winkler layer of
    ``per_length`` N/m² spread evenly over ``width`` m: ``k w²/12`` (the same for dashpots)."""
    return per_length * width**2 / 12.0


def rail_arms(
    name: str,
    nodes: NodeBuilder,
    axis_nodes: NDArray[np.int64],
    rail_y: NDArray[np.float64],
    top: SectionConstants,
) -> tuple[NDArray[np.int64], BeamGroup | None]:
    """Cross members from the top layer's nodes ``axis_nodes`` ``(k,)`` (one per seat) out to
    each rail at ``rail_y`` ``(r,)`` (m).

    Returns
    -------
    seat_nodes
        ``(k, r)`` the node each rail's pad bears on (the axis node for a rail at y = 0).
    arms
        The massless, rigid cross members (``None`` when every rail is on the axis).
    """
    coords = nodes.nodes()[axis_nodes]
    out = np.repeat(axis_nodes[:, None], rail_y.size, axis=1)
    conn = []
    for j, y in enumerate(rail_y):
        if abs(y) < TOL:
            continue
        ends = nodes.add_nodes(
            np.column_stack([coords[:, 0], np.full(axis_nodes.size, y), coords[:, 2]])
        )
        out[:, j] = ends
        conn.append(np.column_stack([axis_nodes, ends]))
    if not conn:
        return out, None
    stiff = ARM_FACTOR * top.second_moment_vertical
    arm = replace(
        top,
        second_moment_vertical=stiff,
        second_moment_lateral=stiff,
        torsion_constant=stiff,
        density=0.0,
    )
    return out, beam_group(name, np.concatenate(conn), arm, (0.0, 0.0))
