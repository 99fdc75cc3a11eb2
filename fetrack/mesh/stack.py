"""A slab track as a stack of beam layers: the support component of ``layered`` segments.

The layers of ``[segments.stack]`` (:class:`fetrack.case.LayeredTrack`), from the top down,
are beams on the track axis (``y = 0``). Over each *base piece* (the segment off a bridge, each
girder on one) the bottom layer is laid as pieces of its ``length`` (or one continuous piece),
each layer above on each piece of the layer beneath (:func:`fetrack.case.stack.lay_pieces`).
All layers over a base piece share one set of grid lines (every seat, every piece end and every
point the base asks for, e.g. the bearings, at most ``element_length`` apart), so a node of a
layer has a node of the layer beneath at the same x. The continuous spring layer under a layer
(``below``: N/m², N s/m²) becomes a spring–dashpot at each of its nodes with the node's
tributary length within its piece. A rail seat bears on a node of the top layer at its own x
(a seat that falls in a joint on the nearest piece end). A seat within ``SEAT_SNAP ×
element_length`` of a piece end or a bearing is a node of the top layer only, between its
grid lines: the layers beneath and the girder, whose sliver elements would make the matrix
ill-conditioned, keep their grid (and the spring layers stay lumped on it); only a seat within
``SEAT_MERGE`` (2 mm) of a grid line bears on that line's node.

Off a bridge (:class:`StackOnBed`) the bottom layer rests on its ``below`` layer to the ground
or, without it, on the segment's elastic bed (``segments[i].support``, N/m³ over the layer's
width); either is the component's *bed*, which the interface replaces on a 3D substructure.

With ``grillage`` the layers twist and the rails bear on cross members of the top layer
(:mod:`fetrack.mesh.grillage`); not on a substructure for now.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fetrack.case import Case, LayerJoint, Plane, StackLayer
from fetrack.case.stack import lay_pieces
from fetrack.elements.dofs import Dof
from fetrack.errors import CaseError
from fetrack.mesh.grillage import rail_arms, rocking_stiffness, torsion_constant
from fetrack.mesh.parts import (
    SLEEPER_Z,
    TOL,
    NodeBuilder,
    SectionConstants,
    SpringGroup,
    beam_group,
    grid_lines,
    tributary,
)
from fetrack.mesh.support import SeatLayout, SupportParts, elastic_bed

SEAT_SNAP = 0.25
"""A seat closer than this fraction of ``element_length`` to a piece end or a bearing is a node
of the top layer only: the layers beneath and the girder get no grid line there (a sliver
element in the girder makes the stiffness matrix ill-conditioned: relative residuals ~1e-5 with
3 mm slivers)."""
SEAT_MERGE = 0.002
"""A seat closer than this (m) to a grid line bears on that line's node of the top layer (a
slab sliver shorter than this would cost the stiffness matrix its conditioning)."""

__all__ = [
    "SEAT_MERGE",
    "SEAT_SNAP",
    "StackBottom",
    "StackOnBed",
    "build_stack",
    "joint_springs",
    "layer_section",
]


@dataclass(frozen=True)
class StackBottom:
    """The bottom layer's nodes over one base piece.

    ``nodes`` ``(n,)`` node indices, ``x`` ``(n,)`` their positions (m), ``tributary`` ``(n,)``
    each node's length within its piece (m), ``grid`` ``(n_grid,)`` the grid lines of the base
    piece (m), on which the base's own beams (a girder) are meshed.
    """

    nodes: NDArray[np.int64]
    x: NDArray[np.float64]
    tributary: NDArray[np.float64]
    grid: NDArray[np.float64]


def layer_section(
    case: Case, layer: StackLayer, grillage: bool = False
) -> tuple[SectionConstants, tuple[float, float]]:
    """The beam section of a layer (torsion only in a ``grillage``: else the layers are on the
    track axis and nothing twists them) and its material's Rayleigh ``(alpha, beta)``."""
    mat = case.material(layer.material)
    sec = SectionConstants(
        young=mat.young,
        shear=mat.young / (2.0 * (1.0 + mat.poisson)),
        area=layer.area,
        second_moment_vertical=layer.inertia,
        second_moment_lateral=layer.thickness * layer.width**3 / 12.0,
        torsion_constant=torsion_constant(layer.width, layer.thickness) if grillage else 0.0,
        density=mat.density,
    )
    return sec, mat.damping.coefficients() if mat.damping else (0.0, 0.0)


Joint = tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]
"""``(upper nodes, lower nodes (-1: the ground), tributary lengths (m), x (m))``, each ``(n,)``."""


def joint_springs(
    name: str, joint: LayerJoint, pieces: list[Joint], rocking_width: float | None = None
) -> SpringGroup:
    """Spring–dashpots of a continuous layer ``joint`` between the upper and lower nodes of
    each of ``pieces``, each with its tributary length ``l``: vertical ``k l``, ``c l``; along
    x and y an undamped ``k_h l``; with ``rocking_width`` (m, a grillage) also about x,
    ``k w²/12 l`` and ``c w²/12 l`` (:func:`fetrack.mesh.grillage.rocking_stiffness`)."""
    upper, lower, length, x = (np.concatenate([p[i] for p in pieces]) for i in range(4))
    kh = (joint.horizontal_stiffness or joint.stiffness) * length
    zero = np.zeros(length.size)
    k = [kh, kh, joint.stiffness * length]
    c = [zero, zero, joint.damping * length]
    components = [int(Dof.UX), int(Dof.UY), int(Dof.UZ)]
    if rocking_width is not None:
        k.append(rocking_stiffness(joint.stiffness, rocking_width) * length)
        c.append(rocking_stiffness(joint.damping, rocking_width) * length)
        components.append(int(Dof.RX))
    return SpringGroup(
        name=name,
        node_a=upper.astype(np.int64),
        node_b=lower.astype(np.int64),
        stiffness=np.column_stack(k),
        damping=np.column_stack(c),
        x=x,
        components=tuple(components),
    )


def build_stack(
    layout: SeatLayout,
    nodes: NodeBuilder,
    bases: list[tuple[float, float]],
    extra: list[NDArray[np.float64]],
    parts: SupportParts,
) -> list[StackBottom]:
    """Add the stack's layers over each base piece to ``parts`` and attach the seats.

    Parameters
    ----------
    layout
        The segment's seats.
    nodes
        The node builder.
    bases
        ``[(start, end), ...]`` the base pieces, m (a girder each on a bridge).
    extra
        Per base piece, further x (m) that must be grid lines (the bearings).
    parts
        Receives the layers' beams, the springs between them, and the seat nodes.

    Returns
    -------
    list of StackBottom
        The bottom layer over each base piece.
    """
    seg = layout.segment
    stack = seg.stack
    if stack is None:  # Segment._layered asks layered segments for a stack
        raise CaseError(f"segment '{seg.name}' has no [segments.stack]")
    if stack.grillage and layout.case.analysis.plane is Plane.VERTICAL:
        raise CaseError(
            f"segments '{seg.name}'.stack.grillage = true needs analysis.plane = '3d': the "
            "vertical plane holds the rotation about x that the grillage's layers twist by"
        )
    layers = stack.layers
    n_layers = len(layers)
    sections = [layer_section(layout.case, layer, stack.grillage) for layer in layers]
    seats = layout.seat_x[layout.seat_ids]
    conn: list[list[NDArray[np.int64]]] = [[] for _ in layers]
    joints: list[list[Joint]] = [[] for _ in layers]
    top_nodes: list[NDArray[np.int64]] = []
    top_x: list[NDArray[np.float64]] = []
    bottoms: list[StackBottom] = []
    for (a, b), more in zip(bases, extra, strict=True):
        pieces: list[list[tuple[float, float]]] = [[] for _ in layers]
        pieces[-1] = lay_pieces(a, b, layers[-1].length, layers[-1].joint)
        for i in range(n_layers - 2, -1, -1):
            lay = layers[i]
            pieces[i] = [q for p in pieces[i + 1] for q in lay_pieces(*p, lay.length, lay.joint)]
        fixed = np.concatenate([[e for row in pieces for p in row for e in p], more])
        inside = seats[(seats >= a - TOL) & (seats <= b + TOL)]
        # a seat close to a piece end or a bearing is no grid line: a sliver element there
        # would make the stiff layers' (and the girder's) matrix ill-conditioned
        near = np.min(np.abs(inside[:, None] - fixed[None, :]), axis=1, initial=np.inf)
        apart = inside[near >= SEAT_SNAP * stack.element_length]
        xs = grid_lines(a, b, stack.element_length, np.concatenate([apart, fixed]))
        # the seats near a piece end or a bearing are nodes of the top layer alone (at their
        # own x), the slivers there confined to that layer; a seat within SEAT_MERGE of a
        # grid line bears on it
        close = inside[near < SEAT_SNAP * stack.element_length]
        gap = np.min(np.abs(close[:, None] - xs[None, :]), axis=1, initial=np.inf)
        slab_only = close[gap >= SEAT_MERGE]
        ids = np.full((n_layers, xs.size), -1, dtype=np.int64)
        bottom: list[tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]] = []
        for i in range(n_layers - 1, -1, -1):
            for p0, p1 in pieces[i]:
                idx = np.flatnonzero((xs >= p0 - TOL) & (xs <= p1 + TOL))
                x = xs[idx]
                z = np.full(x.size, SLEEPER_Z * (1 + i))
                new = nodes.add_nodes(np.column_stack([x, np.zeros(x.size), z]))
                ids[i, idx] = new
                trib = tributary(x)
                line = new
                if i == 0:
                    own = np.sort(slab_only[(slab_only > p0 + TOL) & (slab_only < p1 - TOL)])
                    line = _with_seat_nodes(nodes, new, x, own, float(z[0]))
                    top_nodes.append(line[np.isin(line, new, invert=True)])
                    top_x.append(own)
                conn[i].append(np.column_stack([line[:-1], line[1:]]))
                if i == n_layers - 1:
                    bottom.append((new, x, trib))
                    continue
                below = layers[i].below
                if below is None:
                    raise CaseError(
                        f"segments '{seg.name}'.stack.layers[{i}].below is required: the "
                        f"layer '{layers[i].name}' rests on the layer beneath it through a "
                        "spring layer (stiffness N/m², damping N s/m²)"
                    )
                joints[i].append((new, ids[i + 1, idx], trib, x))
                if i == 0:
                    top_nodes.append(new)
                    top_x.append(x)
        if n_layers == 1:
            top_nodes.extend(t[0] for t in bottom)
            top_x.extend(t[1] for t in bottom)
        bottoms.append(
            StackBottom(
                np.concatenate([t[0] for t in bottom]),
                np.concatenate([t[1] for t in bottom]),
                np.concatenate([t[2] for t in bottom]),
                xs,
            )
        )
    for i, layer in enumerate(layers):
        if conn[i]:
            sec, rayleigh = sections[i]
            parts.beams.append(
                beam_group(f"stack:{seg.name}:{layer.name}", np.concatenate(conn[i]), sec, rayleigh)
            )
        below = layer.below
        if joints[i] and below is not None:
            rocking = layer.width if stack.grillage else None
            name = f"stack:{seg.name}:{layer.name}"
            parts.springs.append(joint_springs(name, below, joints[i], rocking))
    all_top = np.concatenate(top_nodes)
    all_x = np.concatenate(top_x)
    seat_ids = np.asarray(layout.seat_ids, dtype=np.int64)
    under = all_top[np.argmin(np.abs(all_x[None, :] - layout.seat_x[seat_ids][:, None]), axis=1)]
    rail_y = np.asarray(layout.rail_y, dtype=np.float64)
    on = np.repeat(under[:, None], rail_y.size, axis=1)
    if stack.grillage:
        on, arms = rail_arms(f"stack:{seg.name}:arms", nodes, under, rail_y, sections[0][0])
        if arms is not None:
            parts.beams.append(arms)
    for i, s in enumerate(seat_ids):
        for j, y in enumerate(rail_y):
            parts.seat_nodes[(int(s), float(y))] = int(on[i, j])
    return bottoms


def _with_seat_nodes(
    nodes: NodeBuilder,
    line: NDArray[np.int64],
    x: NDArray[np.float64],
    seats: NDArray[np.float64],
    z: float,
) -> NDArray[np.int64]:
    """The nodes ``line`` ``(n,)`` at ``x`` of a top-layer piece with new nodes at ``seats``
    ``(k,)`` (m) inserted in order: ``(n + k,)`` node indices along the piece. The seat nodes
    carry no spring to the layer beneath (its springs stay lumped on the grid lines)."""
    if seats.size == 0:
        return line
    added = nodes.add_nodes(np.column_stack([seats, np.zeros(seats.size), np.full(seats.size, z)]))
    order = np.argsort(np.concatenate([x, seats]), kind="stable")
    return np.concatenate([line, added])[order]


class StackOnBed:
    """The stack of a ``layered`` segment off a bridge, its bottom layer on the bed."""

    def build(self, layout: SeatLayout, nodes: NodeBuilder) -> SupportParts:
        """The layers under ``layout``'s seats and their bed (see the module docstring)."""
        seg = layout.segment
        if seg.stack is not None and seg.stack.grillage and layout.case.substructure is not None:
            raise NotImplementedError(
                f"segment '{seg.name}': a grillage stack (stack.grillage = true) on the "
                "[substructure] is not implemented (its interface carries the layers' axis "
                "nodes only, not their twist); use grillage = false there"
            )
        parts = SupportParts()
        (bottom,) = build_stack(layout, nodes, [(seg.x0, seg.x1)], [np.zeros(0)], parts)
        assert seg.stack is not None  # build_stack checked it
        layer = seg.stack.layers[-1]
        zero = np.zeros(bottom.nodes.size)
        if layer.below is not None:
            kh = (layer.below.horizontal_stiffness or layer.below.stiffness) * bottom.tributary
            k = np.column_stack([kh, kh, layer.below.stiffness * bottom.tributary, zero])
            c = np.column_stack([zero, zero, layer.below.damping * bottom.tributary, zero])
        else:
            k, c = elastic_bed(seg, layer.width * bottom.tributary, "stack layers")
        parts.bed.append((bottom.nodes, k, c))
        if seg.stack.grillage:
            # the bed's twist about x (the bed's columns are ux, uy, uz, ry): its own grounded
            # springs, k w²/12 per metre of the vertical bed k
            w2 = layer.width**2 / 12.0
            parts.springs.append(
                SpringGroup(
                    f"stack:{seg.name}:{layer.name}:rocking",
                    bottom.nodes,
                    np.full(bottom.nodes.size, -1, dtype=np.int64),
                    (k[:, 2] * w2)[:, None],
                    (c[:, 2] * w2)[:, None],
                    bottom.x,
                    components=(int(Dof.RX),),
                )
            )
        return parts
