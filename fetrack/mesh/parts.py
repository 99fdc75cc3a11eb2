"""The parts a track mesh is made of: beam groups, spring–dashpot groups, point masses, rail
lines and the mesh itself, with the helpers every support component uses (grid lines,
tributary lengths, section constants, a node builder).

Axes: x along the track, y lateral (left of the direction of travel is +y), z up. The rail axis
is at z = 0; sleeper and slab nodes sit below it (z only matters for pictures).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from fetrack.elements.dofs import Dof

TOL = 1e-9
"""Coordinates closer than this are the same point, m."""
SLEEPER_Z = -0.25
"""Height of the sleeper and slab beam axes below the rail axis, m (pictures only)."""


@dataclass(frozen=True)
class BeamGroup:
    """Beams sharing a role (rail, sleepers, slab grid) and a Rayleigh damping.

    All per-element arrays have shape ``(n_elements,)``; ``connectivity`` is
    ``(n_elements, 2)``. ``second_moment_vertical`` is about the horizontal local axis
    (bending in the vertical plane), ``second_moment_lateral`` about the vertical one.
    """

    name: str
    connectivity: NDArray[np.int64]
    young: NDArray[np.float64]
    shear: NDArray[np.float64]
    area: NDArray[np.float64]
    second_moment_vertical: NDArray[np.float64]
    second_moment_lateral: NDArray[np.float64]
    torsion_constant: NDArray[np.float64]
    mass_per_length: NDArray[np.float64]
    rayleigh: tuple[float, float] = (0.0, 0.0)

    @property
    def n_elements(self) -> int:
        """Number of beam elements."""
        return int(self.connectivity.shape[0])


@dataclass(frozen=True)
class SpringGroup:
    """Spring–dashpots along global DOF components between ``node_a`` and ``node_b``.

    ``node_b = -1`` grounds the spring to a fixed base. ``stiffness`` and ``damping`` are
    ``(n, len(components))`` (N/m and N s/m for translations, N m/rad and N m s/rad for
    rotations); ``components`` defaults to the x, y, z translations; ``x`` is the position along
    the track.
    """

    name: str
    node_a: NDArray[np.int64]
    node_b: NDArray[np.int64]
    stiffness: NDArray[np.float64]
    damping: NDArray[np.float64]
    x: NDArray[np.float64]
    components: tuple[int, ...] = (0, 1, 2)
    tension_free: bool = False
    on_foundation: bool = False

    def column(self, component: Dof) -> int:
        """Column of ``stiffness``/``damping`` that holds ``component``."""
        return self.components.index(int(component))

    @property
    def n_springs(self) -> int:
        """Number of springs."""
        return int(self.node_a.size)


@dataclass(frozen=True)
class MassGroup:
    """Point masses at nodes (a ballast block, a bearing's mass): ``mass`` ``(n,)`` kg on each
    of ``nodes`` ``(n,)``, acting in the translations ``components`` (default x, y, z)."""

    name: str
    nodes: NDArray[np.int64]
    mass: NDArray[np.float64]
    components: tuple[int, ...] = (0, 1, 2)


@dataclass(frozen=True)
class NodalLoadGroup:
    """Constant forces at nodes that belong to the track's permanent state (the force
    ``−K d`` of a spring whose base settles by ``d``, seed 003 eq. 11): ``force`` ``(n,)`` N
    along ``component`` at each of ``nodes`` ``(n,)``. Assembly adds them to the self-weight
    load (:attr:`fetrack.model.assembly.TrackOperators.gravity`)."""

    name: str
    nodes: NDArray[np.int64]
    force: NDArray[np.float64]
    component: int = 2


@dataclass(frozen=True)
class BaseMotionGroup:
    """Spring–dashpots to the ground whose base settles in time by a prescribed ``d(t)``
    (a bridge support's settlement history, seed 003 eq. 11): at each of ``nodes`` ``(n,)``
    the spring's ``stiffness`` ``(n,)`` N/m and ``damping`` ``(n,)`` N s/m along
    ``component``; ``d(t)`` is piecewise linear through ``times`` ``(m,)`` s and ``settlement``
    ``(m,)`` m (down positive), held outside them. The static states hold ``−K d(0)`` (a
    :class:`NodalLoadGroup`); a dynamic run adds ``−K (d(t) − d(0)) − C ḋ(t)``."""

    name: str
    nodes: NDArray[np.int64]
    stiffness: NDArray[np.float64]
    damping: NDArray[np.float64]
    times: NDArray[np.float64]
    settlement: NDArray[np.float64]
    component: int = 2


@dataclass(frozen=True)
class RailLine:
    """One rail: its nodes in increasing x and its seats.

    ``seat_x`` ``(n_seats,)`` positions; ``seat_pad`` index of the seat's pad in the
    ``railpads`` spring group; ``seat_support`` the sleeper/slab node under the seat (``-1`` on
    a rigid base).
    """

    name: str
    y: float
    nodes: NDArray[np.int64]
    x: NDArray[np.float64]
    seat_x: NDArray[np.float64]
    seat_pad: NDArray[np.int64]
    seat_support: NDArray[np.int64]
    main: bool = True


@dataclass(frozen=True)
class EmbeddedSlab:
    """A concrete slab inside the substructure (an approach slab under the ballast).

    It is meshed with the soil (:func:`fetrack.model.coupled.build_track_on_soil`: a grillage
    on the soil grid lines at the bottom of the segment's top layer), so the track mesh only
    carries its description. Lengths m, ``young`` Pa, ``density`` kg/m³.
    """

    segment: str
    x0: float
    x1: float
    width: float
    thickness: float
    young: float
    density: float
    rayleigh: tuple[float, float] = (0.0, 0.0)
    torsion: bool = True


@dataclass(frozen=True)
class TrackMesh:
    """Nodes, beams, springs, point masses and named sets of the track superstructure.

    ``embedded`` lists slabs to be embedded in the substructure (not meshed here); ``loads``
    the permanent nodal forces of settled supports, ``base_motions`` the springs whose base
    settles in time."""

    nodes: NDArray[np.float64]
    beams: tuple[BeamGroup, ...]
    springs: tuple[SpringGroup, ...]
    rails: dict[str, RailLine]
    constrained: NDArray[np.int64]
    node_sets: dict[str, NDArray[np.int64]] = field(default_factory=dict)
    embedded: tuple[EmbeddedSlab, ...] = ()
    masses: tuple[MassGroup, ...] = ()
    loads: tuple[NodalLoadGroup, ...] = ()
    base_motions: tuple[BaseMotionGroup, ...] = ()

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.nodes.shape[0])

    def spring_group(self, name: str) -> SpringGroup:
        """The spring group called ``name``."""
        for group in self.springs:
            if group.name == name:
                return group
        raise KeyError(name)


@dataclass(frozen=True)
class SectionConstants:
    """Resolved constants of a rail section (SI)."""

    young: float
    shear: float
    area: float
    second_moment_vertical: float
    second_moment_lateral: float
    torsion_constant: float
    density: float


class NodeBuilder:
    """Accumulates the nodes of a track mesh: :meth:`add_nodes` returns the indices of the
    new nodes, ``n`` is the count so far."""

    def __init__(self) -> None:
        self.coords: list[NDArray[np.float64]] = []
        self.n = 0

    def add_nodes(self, xyz: NDArray[np.float64]) -> NDArray[np.int64]:
        """Append ``(n, 3)`` coordinates (m); their node indices ``(n,)``."""
        ids = np.arange(self.n, self.n + xyz.shape[0], dtype=np.int64)
        self.coords.append(np.asarray(xyz, dtype=np.float64))
        self.n += xyz.shape[0]
        return ids

    def nodes(self) -> NDArray[np.float64]:
        """``(n, 3)`` coordinates of every node added so far, m."""
        return np.concatenate(self.coords) if self.coords else np.zeros((0, 3))


def beam_group(
    name: str, conn: NDArray[np.int64], sec: SectionConstants, rayleigh: tuple[float, float]
) -> BeamGroup:
    """Beams of one section; ``conn`` is ``(n, 2)``."""
    conn = np.asarray(conn, dtype=np.int64)
    ones = np.ones(conn.shape[0])
    return BeamGroup(
        name=name,
        connectivity=conn,
        young=sec.young * ones,
        shear=sec.shear * ones,
        area=sec.area * ones,
        second_moment_vertical=sec.second_moment_vertical * ones,
        second_moment_lateral=sec.second_moment_lateral * ones,
        torsion_constant=sec.torsion_constant * ones,
        mass_per_length=sec.density * sec.area * ones,
        rayleigh=rayleigh,
    )


def grid_lines(
    start: float, stop: float, max_size: float, mandatory: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Increasing coordinates from ``start`` to ``stop`` through every mandatory point, with
    gaps split evenly so that no piece exceeds ``max_size``."""
    pts = np.concatenate([[start, stop], np.asarray(mandatory, dtype=np.float64)])
    pts = np.sort(pts[(pts >= start - TOL) & (pts <= stop + TOL)])
    keep = np.concatenate([[True], np.diff(pts) > 1e-6])
    pts = pts[keep]
    pieces = [pts[:1]]
    for a, b in pairwise(pts):
        n = max(1, int(np.ceil((b - a) / max_size - 1e-9)))
        pieces.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(pieces)


def tributary(lines: NDArray[np.float64]) -> NDArray[np.float64]:
    """Length of line ``i``'s share of the gaps on either side (half of each gap)."""
    gaps = np.diff(lines)
    out = np.zeros(lines.size)
    out[:-1] += 0.5 * gaps
    out[1:] += 0.5 * gaps
    return out
