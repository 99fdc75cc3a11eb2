"""The support components of a track: what carries the rail seats of a segment.

A segment's ``type`` names its support (``ballasted``: sleepers; ``slab``: a slab grillage;
``rigid`` and ``unsupported`` have none). Each support type is a component — an object with a
``build`` method (:class:`SupportComponent`) registered in
:data:`fetrack.mesh.registry.SUPPORTS` — that is given
the segment's rail seats (:class:`SeatLayout`) and a node builder and returns its parts
(:class:`SupportParts`): its nodes (added to the builder), beams, spring–dashpots, point
masses, the node under each rail at each seat, and the *bed*: the springs to the ground that
stand for what lies beneath. Without a substructure the bed is the foundation; on the 3D
substructure the coupled model replaces the bed's translations by the interface to the solid
(:func:`fetrack.model.coupled.build_track_on_soil`).

The rest of the pipeline reads the component's parts only through the mesh: assembly adds
every group's matrices (:func:`fetrack.model.assembly.assemble_track`), probes find the node
under a seat through :class:`~fetrack.mesh.parts.RailLine`, outputs write the beams. A new
support type is therefore a module with a component and one registration in
:mod:`fetrack.mesh.registry`, plus its
case-file table (docs/design.md §3.3 has a worked example).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from fetrack.case import Case, Segment
from fetrack.errors import CaseError
from fetrack.mesh.parts import (
    BaseMotionGroup,
    BeamGroup,
    MassGroup,
    NodalLoadGroup,
    NodeBuilder,
    SpringGroup,
)


@dataclass(frozen=True)
class SeatLayout:
    """The rail seats a support component carries.

    ``seat_x`` ``(n_seats,)`` are all seats of the track (m), ``seat_ids`` ``(k,)`` the
    indices of this segment's seats into it, ``rail_y`` ``(n_rails,)`` the lateral positions
    of every rail (main and auxiliary, m).
    """

    case: Case
    segment: Segment
    seat_ids: NDArray[np.int64]
    seat_x: NDArray[np.float64]
    rail_y: NDArray[np.float64]


@dataclass
class SupportParts:
    """What a support component adds to the track mesh.

    ``seat_nodes`` maps ``(seat index, rail y)`` to the node under that rail at that seat
    (the pad's lower end). ``bed`` holds ``(nodes (n,), stiffness (n, 4), damping (n, 4))``
    of grounded springs along ux, uy, uz and the rotation about y (N/m, N m/rad; N s/m,
    N m s/rad): the support's foundation, replaced by the interface on a substructure.
    ``springs`` are the component's own spring–dashpot groups (between its nodes, or grounded
    ones the interface must not replace), ``masses`` its point masses, ``loads`` its permanent
    nodal forces and ``base_motions`` its springs whose base settles in time.
    """

    beams: list[BeamGroup] = field(default_factory=list)
    springs: list[SpringGroup] = field(default_factory=list)
    masses: list[MassGroup] = field(default_factory=list)
    bed: list[tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]] = field(
        default_factory=list
    )
    seat_nodes: dict[tuple[int, float], int] = field(default_factory=dict)
    loads: list[NodalLoadGroup] = field(default_factory=list)
    base_motions: list[BaseMotionGroup] = field(default_factory=list)


class SupportComponent(Protocol):
    """A support type: builds the parts under a segment's rail seats."""

    def build(self, layout: SeatLayout, nodes: NodeBuilder) -> SupportParts:
        """The parts under ``layout``'s seats; new nodes are added to ``nodes``.

        Raises
        ------
        CaseError
            The segment's values do not fit (e.g. a sleeper shorter than the gauge).
        """
        ...


def elastic_bed(
    segment: Segment,
    area: NDArray[np.float64],
    what: str,
    rocking: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bed springs ``(n, 4)`` and dashpots ``(n, 4)`` for ux, uy, uz and the rotation about y
    of nodes bearing on ``area`` ``(n,)`` m² of the segment's elastic bed
    (``segments[i].support``).

    ``rocking`` is the second moment of each node's bearing area about the sleeper axis
    (m⁴): a sleeper bearing on a bed of width w resists twisting about its own axis with
    ``modulus · w³/12`` per metre. Slab nodes (``rocking=None``) get none: the grid's members
    hold their rotations.

    Raises
    ------
    CaseError
        The segment has no ``support`` (and no substructure gave it one).
    """
    if segment.support is None:
        raise CaseError(
            f"segment '{segment.name}': {what} need an elastic bed when no substructure is "
            "modelled: give segments[i].support = {{ modulus = ... }} (N/m³)"
        )
    kv = segment.support.modulus
    kh = segment.support.horizontal_modulus or kv
    rock = np.zeros_like(area) if rocking is None else rocking
    zero = np.zeros_like(area)
    k = np.column_stack([kh * area, kh * area, kv * area, kv * rock])
    c = np.column_stack([zero, zero, segment.support.damping * area, zero])
    return k, c
