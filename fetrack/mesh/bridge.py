"""Simply supported girders on bearings and piers under a layered track (issue 14).

The support component of ``layered`` segments with a ``[segments.bridge]`` table
(:class:`fetrack.case.Bridge`; the geometry is :func:`fetrack.case.bridge.girder_spans`):

- per girder, the stack of :mod:`fetrack.mesh.stack` laid on it, its bottom layer joined to the
  girder by its ``below`` spring layer (the base–deck contact);
- the girder as Euler–Bernoulli beams on the stack's grid lines (``share`` of its section and
  mass), with a node at each bearing;
- at each girder end a spring–dashpot (``share × count`` bearings in parallel; vertical
  stiffness and damping, an undamped horizontal spring) to its support: the ground when the
  supports are rigid, else the support's top node, shared by the bearings of both girders that
  stand on it (the girders themselves stay separate), on the pier's spring–dashpot to the ground;
- with ``precamber`` (default), the girders cambered for their permanent load (the ``z(x)`` of
  seed 003 eq. 10): the deck layer's springs are laid on each girder deflected under its own
  weight and the track's (:func:`girder_sag`, the girder alone on its bearings), so the track
  is flat in the unsettled self-weight state instead of kinked at every support by the girders'
  end rotations; a self-equilibrated pair of permanent forces per deck spring;
- a support's settlement ``d`` as the permanent force ``−K d`` of the springs whose base it
  lowers (the bearings on a rigid support, the pier spring otherwise; seed 003 eq. 11) —
  :class:`~fetrack.mesh.parts.NodalLoadGroup`, added to the self-weight so that the static
  state and the dynamic run carry the same settled supports; a settlement ``history`` gives
  this force for ``d(0)`` and, for the dynamic run, the springs' :class:`BaseMotionGroup`
  (their stiffness, damping and ``d(t)``).

Under a grillage stack (``stack.grillage``, :mod:`fetrack.mesh.grillage`) the girder twists
(``share × girder.torsion_constant``; its rotational mass ρ (I + I), the lateral second moment
taken as the vertical one), the deck layer resists the twist over the bottom layer's width, and
the bearings of each end, on two lines ``bearings.lateral_spacing`` apart, hold it with
``k (s/2)²`` each (rigid supports only: the case refuses pier springs).

None of it is a *bed*: on a case with a 3D ``[substructure]`` the soil lies under the other
segments only (the approaches, :func:`fetrack.model.track_on_soil.soil_segments`) and the
girders stand on their bearings and piers as without it, the abutment (support 0 or n) being the
segment boundary; piers founded in the soil are not modelled.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fetrack.case import Bridge, Segment
from fetrack.case.bridge import girder_spans
from fetrack.elements.dofs import Dof
from fetrack.errors import CaseError
from fetrack.materials import GRAVITY, RAIL_SECTIONS
from fetrack.mesh.parts import (
    SLEEPER_Z,
    TOL,
    BaseMotionGroup,
    MassGroup,
    NodalLoadGroup,
    NodeBuilder,
    SectionConstants,
    SpringGroup,
    beam_group,
)
from fetrack.mesh.stack import Joint, build_stack, joint_springs
from fetrack.mesh.support import SeatLayout, SupportParts

__all__ = ["StackOnBridge", "bearing_positions", "support_positions"]


def bearing_positions(bridge: Bridge, spans: list[tuple[float, float]]) -> NDArray[np.float64]:
    """``(n_girders, 2)`` x of the start and end bearings of each girder, m."""
    inset = 0.5 * (bridge.girder.length - bridge.girder.bearing_span)
    return np.array([(a + inset, b - inset) for a, b in spans])


def support_positions(segment: Segment, spans: list[tuple[float, float]]) -> NDArray[np.float64]:
    """``(n_girders + 1,)`` x of the supports 0 … n (the abutments at x0 and x1), m."""
    inner = [0.5 * (spans[i][1] + spans[i + 1][0]) for i in range(len(spans) - 1)]
    return np.array([segment.x0, *inner, segment.x1])


def girder_sag(
    xs: NDArray[np.float64],
    bearings: tuple[float, float],
    bending_stiffness: float,
    spring: float,
    load: float,
) -> NDArray[np.float64]:
    """``(n,)`` the vertical displacement (m, z up) at the grid ``xs`` of one girder alone
    under a uniform ``load`` (N/m, down) on two bearings of stiffness ``spring`` (N/m) at
    ``bearings`` (m): Hermite beams on the grid, exact at the nodes for a uniform load."""
    n = xs.size
    k = np.zeros((2 * n, 2 * n))
    f = np.zeros(2 * n)
    for e, h in enumerate(np.diff(xs)):
        ke = (
            bending_stiffness
            / h**3
            * np.array(
                [
                    [12, 6 * h, -12, 6 * h],
                    [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                    [-12, -6 * h, 12, -6 * h],
                    [6 * h, 2 * h * h, -6 * h, 4 * h * h],
                ]
            )
        )
        dofs = np.arange(2 * e, 2 * e + 4)
        k[np.ix_(dofs, dofs)] += ke
        f[dofs] += -load * np.array([h / 2, h * h / 12, h / 2, -h * h / 12])
    for xb in bearings:
        j = int(np.argmin(np.abs(xs - xb)))
        k[2 * j, 2 * j] += spring
    return np.asarray(np.linalg.solve(k, f)[0::2], dtype=np.float64)


def _carried_mass(layout: SeatLayout) -> float:
    """Mass per metre (kg/m) of the main rails and the stack's layers over a girder (the
    layers taken as continuous: their joints are a few per cent of the length)."""
    case = layout.case
    sec = case.rail.section
    rail = RAIL_SECTIONS[sec].mass_per_length if isinstance(sec, str) else sec.density * sec.area
    assert layout.segment.stack is not None  # Segment._layered
    layers = sum(
        case.material(lay.material).density * lay.area for lay in layout.segment.stack.layers
    )
    return float(case.rail.count * rail + layers)


class StackOnBridge:
    """A layered track on simply supported girders, bearings and piers."""

    def build(self, layout: SeatLayout, nodes: NodeBuilder) -> SupportParts:
        """The stack, girders, bearings and supports of the segment (see the module docstring).

        Raises
        ------
        CaseError
            A settlement without ``analysis.gravity`` (the settled state is part of the
            self-weight state), or a stack without the base–deck spring layer.
        NotImplementedError
            The case's ``[substructure]`` is a user mesh (``substructure.mesh``).
        """
        seg, case = layout.segment, layout.case
        bridge = seg.bridge
        if bridge is None or seg.stack is None:  # Segment._layered
            raise CaseError(f"segment '{seg.name}' has no [segments.bridge] and stack")
        if case.substructure is not None and case.substructure.mesh is not None:
            raise NotImplementedError(
                f"segment '{seg.name}': a bridge with a user mesh (substructure.mesh = "
                f"'{case.substructure.mesh}') is not implemented (the mesh is the whole "
                "substructure, under the bridge too); use generated layers, which follow the "
                "segments that are not bridges"
            )
        if any(s.nonzero for s in bridge.settlements) and not case.analysis.gravity:
            raise CaseError(
                f"segments '{seg.name}'.bridge.settlements need analysis.gravity = true: the "
                "settled supports are part of the self-weight state (seed 003 eq. 11)"
            )
        bottom_layer = seg.stack.layers[-1]
        if bottom_layer.below is None:
            raise CaseError(
                f"segments '{seg.name}'.stack.layers[{len(seg.stack.layers) - 1}].below is "
                "required on a bridge: the spring layer between the bottom layer and the girder "
                "(stiffness N/m², damping N s/m²)"
            )
        spans = girder_spans(bridge, seg.x0, seg.x1)
        bearings = bearing_positions(bridge, spans)
        parts = SupportParts()
        bottoms = build_stack(layout, nodes, spans, list(bearings), parts)

        g = bridge.girder
        mat = case.material(g.material)
        share = bridge.share
        mass = g.mass_per_length if g.mass_per_length is not None else g.area * mat.density
        sec = SectionConstants(
            young=mat.young,
            shear=mat.young / (2.0 * (1.0 + mat.poisson)),
            area=share * g.area,
            second_moment_vertical=share * g.second_moment,
            second_moment_lateral=share * g.second_moment,  # assumed: a vertical model
            torsion_constant=share * (g.torsion_constant or 0.0),
            density=mass / g.area,
        )
        rayleigh = mat.damping.coefficients() if mat.damping else (0.0, 0.0)
        z_girder = SLEEPER_Z * (len(seg.stack.layers) + 1)
        conn: list[NDArray[np.int64]] = []
        deck: list[Joint] = []
        camber: list[NodalLoadGroup] = []
        ends = np.zeros((len(spans), 2), dtype=np.int64)
        for i, bottom in enumerate(bottoms):
            xs = bottom.grid
            girder = nodes.add_nodes(
                np.column_stack([xs, np.zeros(xs.size), np.full(xs.size, z_girder)])
            )
            conn.append(np.column_stack([girder[:-1], girder[1:]]))
            under = girder[np.searchsorted(xs, bottom.x - TOL)]
            deck.append((bottom.nodes, under, bottom.tributary, bottom.x))
            if bridge.precamber:
                sag = girder_sag(
                    xs,
                    (bearings[i, 0], bearings[i, 1]),
                    sec.young * sec.second_moment_vertical,
                    bridge.share * bridge.bearings.count * bridge.bearings.stiffness,
                    GRAVITY * (share * mass + _carried_mass(layout)),
                )
                # the deck spring's rest length carries the camber −sag: a self-equilibrated
                # pair on the base node and the girder node under it
                pull = bottom_layer.below.stiffness * bottom.tributary * -sag[under - girder[0]]
                camber.append(NodalLoadGroup(f"camber:{seg.name}:{i}", bottom.nodes, pull))
                camber.append(NodalLoadGroup(f"camber:{seg.name}:{i}", under, -pull))
            for j in range(2):
                ends[i, j] = girder[int(np.argmin(np.abs(xs - bearings[i, j])))]
        parts.beams.append(beam_group(f"girder:{seg.name}", np.concatenate(conn), sec, rayleigh))
        rocking = bottom_layer.width if seg.stack.grillage else None
        parts.springs.append(joint_springs(f"deck:{seg.name}", bottom_layer.below, deck, rocking))
        self._supports(layout, nodes, bridge, spans, bearings, ends, parts)
        parts.loads.extend(camber)
        return parts

    @staticmethod
    def _supports(
        layout: SeatLayout,
        nodes: NodeBuilder,
        bridge: Bridge,
        spans: list[tuple[float, float]],
        bearings: NDArray[np.float64],
        ends: NDArray[np.int64],
        parts: SupportParts,
    ) -> None:
        """The bearings, the supports, the settlement forces and the settling bases."""
        seg = layout.segment
        n = len(spans)
        settle = np.zeros(n + 1)
        for s in bridge.settlements:
            settle[s.pier] = s.initial
        b = bridge.bearings
        per_end = bridge.share * b.count
        kv, cv = per_end * b.stiffness, per_end * b.damping
        kh = per_end * (b.horizontal_stiffness or b.stiffness)
        # the end of girder i-1 and the start of girder i stand on support i
        girder_nodes = np.concatenate([ends[:, 0], ends[:, 1]])
        support_of = np.concatenate([np.arange(n), np.arange(1, n + 1)])
        bearing_x = np.concatenate([bearings[:, 0], bearings[:, 1]])
        pier = bridge.piers
        # per support: the nodes on springs to the ground whose base it lowers, their k and c
        grounded: list[tuple[NDArray[np.int64], float, float]] = []
        if pier.stiffness is None:
            base = np.full(girder_nodes.size, -1, dtype=np.int64)
            loads = NodalLoadGroup(f"settlement:{seg.name}", girder_nodes, -kv * settle[support_of])
            grounded = [(girder_nodes[support_of == i], kv, cv) for i in range(n + 1)]
        else:
            x_sup = support_positions(seg, spans)
            z = np.full(n + 1, SLEEPER_Z * (len(seg.stack.layers if seg.stack else ()) + 2))
            tops = nodes.add_nodes(np.column_stack([x_sup, np.zeros(n + 1), z]))
            base = tops[support_of]
            kp, cp = bridge.share * pier.stiffness, bridge.share * pier.damping
            one = np.ones(n + 1)
            parts.springs.append(
                SpringGroup(
                    f"piers:{seg.name}",
                    tops,
                    np.full(n + 1, -1, dtype=np.int64),
                    np.column_stack([kp * one, kp * one, kp * one]),
                    np.column_stack([0 * one, 0 * one, cp * one]),
                    x_sup,
                )
            )
            if pier.mass > 0:
                parts.masses.append(
                    MassGroup(f"piers:{seg.name}", tops, np.full(n + 1, bridge.share * pier.mass))
                )
            loads = NodalLoadGroup(f"settlement:{seg.name}", tops, -kp * settle)
            grounded = [(tops[i : i + 1], kp, cp) for i in range(n + 1)]
        m = girder_nodes.size
        k_cols = [np.full(m, kh), np.full(m, kh), np.full(m, kv)]
        c_cols = [np.zeros(m), np.zeros(m), np.full(m, cv)]
        components = [int(Dof.UX), int(Dof.UY), int(Dof.UZ)]
        if b.lateral_spacing is not None and seg.stack is not None and seg.stack.grillage:
            # the bearings on two lines at ±s/2 hold the girder's twist (case: rigid supports)
            arm2 = (0.5 * b.lateral_spacing) ** 2
            k_cols.append(np.full(m, kv * arm2))
            c_cols.append(np.full(m, cv * arm2))
            components.append(int(Dof.RX))
        parts.springs.append(
            SpringGroup(
                f"bearings:{seg.name}",
                girder_nodes,
                base,
                np.column_stack(k_cols),
                np.column_stack(c_cols),
                bearing_x,
                components=tuple(components),
            )
        )
        if np.any(settle != 0.0):
            parts.loads.append(loads)
        for s in bridge.settlements:
            if s.moves:
                assert s.history is not None  # PierSettlement.moves
                at, k, c = grounded[s.pier]
                parts.base_motions.append(
                    BaseMotionGroup(
                        f"settlement:{seg.name}:{s.pier}",
                        at,
                        np.full(at.size, k),
                        np.full(at.size, c),
                        np.array([r[0] for r in s.history]),
                        np.array([r[1] for r in s.history]),
                    )
                )
