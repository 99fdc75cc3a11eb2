"""Assembly of the track superstructure's mass, stiffness and damping matrices.

Every element group is assembled in one vectorised call (no Python loop over elements); the
result is reduced to the free DOFs (constrained DOFs and DOFs without stiffness removed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from fetrack.elements.beam3d import beam_mass, beam_stiffness
from fetrack.elements.dofs import (
    DOFS_PER_NODE,
    Dof,
    DofMap,
    assemble_blocks,
    element_dofs,
    free_dofs,
)
from fetrack.elements.spring import grounded_spring, two_node_spring
from fetrack.materials import GRAVITY
from fetrack.mesh.parts import BeamGroup, MassGroup, SpringGroup, TrackMesh
from fetrack.model.base_motion import BaseMotionLoad, base_motion_load
from fetrack.model.foundation import TensionFreeRows


@dataclass(frozen=True)
class TrackOperators:
    """Reduced operators of the track: ``M a + C v + K u = f``.

    ``mass``, ``damping``, ``stiffness`` are ``(n_free, n_free)`` CSR; ``gravity`` the
    ``(n_free,)`` self-weight load vector, N (z down), with the permanent forces of settled
    bridge supports and precambered girders (:attr:`fetrack.mesh.parts.TrackMesh.loads`, seed
    003 eq. 11), which belong to the same initial state. ``foundation_load`` ``(n_free,)`` is
    the load of a foundation settlement (``[settlement]``, :mod:`fetrack.model.foundation`;
    N, ``None``: none). ``tension_free`` lists the rows of the tension-free springs, which
    ``stiffness`` and ``damping`` hold as if bonded. ``base_motion`` is the time-dependent
    load of spring bases that settle during a dynamic run (a bridge support's settlement
    history, :mod:`fetrack.model.base_motion`; ``None``: none).
    """

    dofmap: DofMap
    mass: sp.csr_matrix
    damping: sp.csr_matrix
    stiffness: sp.csr_matrix
    gravity: NDArray[np.float64]
    foundation_load: NDArray[np.float64] | None = None
    tension_free: TensionFreeRows | None = None
    base_motion: BaseMotionLoad | None = None

    @property
    def n_dofs(self) -> int:
        """Number of free DOFs."""
        return self.dofmap.n_free


def beam_group_matrices(
    nodes: NDArray[np.float64], group: BeamGroup, lumped: bool
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Full ``(6 n_nodes)²`` stiffness and mass of one beam group."""
    size = nodes.shape[0] * DOFS_PER_NODE
    start = nodes[group.connectivity[:, 0]]
    end = nodes[group.connectivity[:, 1]]
    dofs = element_dofs(group.connectivity)
    k = beam_stiffness(
        start,
        end,
        group.young,
        group.shear,
        group.area,
        group.second_moment_vertical,
        group.second_moment_lateral,
        group.torsion_constant,
    )
    stiff = assemble_blocks(dofs, k, size)
    carries = group.mass_per_length > 0
    if not np.any(carries):
        return stiff, sp.csr_matrix((size, size))
    density = group.mass_per_length[carries] / group.area[carries]
    polar = group.second_moment_vertical[carries] + group.second_moment_lateral[carries]
    m = beam_mass(
        start[carries],
        end[carries],
        density,
        group.area[carries],
        polar_inertia=polar,
        lumped=lumped,
    )
    return stiff, assemble_blocks(dofs[carries], m, size)


def spring_group_matrices(n_nodes: int, group: SpringGroup) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Full stiffness and damping of one spring–dashpot group."""
    size = n_nodes * DOFS_PER_NODE
    out = []
    for coef in (group.stiffness, group.damping):
        grounded = group.node_b < 0
        mats = []
        if np.any(~grounded):
            blk = two_node_spring(
                group.node_a[~grounded], group.node_b[~grounded], group.components, coef[~grounded]
            )
            mats.append(assemble_blocks(blk.dofs, blk.blocks, size))
        if np.any(grounded):
            blk = grounded_spring(group.node_a[grounded], group.components, coef[grounded])
            mats.append(assemble_blocks(blk.dofs, blk.blocks, size))
        out.append(sum(mats[1:], mats[0]) if mats else sp.csr_matrix((size, size)))
    return out[0], out[1]


def mass_group_matrix(n_nodes: int, group: MassGroup) -> sp.csr_matrix:
    """Full ``(6 n_nodes)²`` diagonal mass matrix of one group of point masses."""
    size = n_nodes * DOFS_PER_NODE
    rows = (group.nodes[:, None] * DOFS_PER_NODE + np.asarray(group.components)[None, :]).ravel()
    values = np.repeat(np.asarray(group.mass, dtype=np.float64), len(group.components))
    return sp.csr_matrix((values, (rows, rows)), shape=(size, size))


def assemble_track(mesh: TrackMesh, lumped_mass: bool = False) -> TrackOperators:
    """Assemble and reduce the operators of a track mesh.

    Parameters
    ----------
    mesh
        The superstructure mesh.
    lumped_mass
        Lumped (HRZ) instead of consistent beam mass matrices.

    Returns
    -------
    TrackOperators
    """
    size = mesh.n_nodes * DOFS_PER_NODE
    K = sp.csr_matrix((size, size))
    M = sp.csr_matrix((size, size))
    C = sp.csr_matrix((size, size))
    for group in mesh.beams:
        kg, mg = beam_group_matrices(mesh.nodes, group, lumped_mass)
        K = K + kg
        M = M + mg
        alpha, beta = group.rayleigh
        if alpha or beta:
            C = C + alpha * mg + beta * kg
    for springs in mesh.springs:
        ks, cs = spring_group_matrices(mesh.n_nodes, springs)
        K = K + ks
        C = C + cs
    for masses in mesh.masses:
        M = M + mass_group_matrix(mesh.n_nodes, masses)
    dofmap = DofMap(mesh.n_nodes, free_dofs(K, mesh.constrained))
    unit_z = np.zeros(size)
    unit_z[Dof.UZ :: DOFS_PER_NODE] = 1.0
    gravity_full = -GRAVITY * (M @ unit_z)
    # a settled bridge support's force and a girder's precamber act with the self-weight
    # (the bridge needs analysis.gravity for them; mesh/bridge.py)
    for loads in mesh.loads:
        np.add.at(gravity_full, loads.nodes * DOFS_PER_NODE + loads.component, loads.force)
    return TrackOperators(
        dofmap=dofmap,
        mass=dofmap.reduce_matrix(M),
        damping=dofmap.reduce_matrix(C),
        stiffness=dofmap.reduce_matrix(K),
        gravity=dofmap.reduce_vector(gravity_full),
        base_motion=base_motion_load(mesh.base_motions, dofmap),
    )
