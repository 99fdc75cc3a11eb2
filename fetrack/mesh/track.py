"""The beam and spring mesh of the track superstructure, from a case.

Main rails (and auxiliary rails) as beams along x, railpads as spring–dashpots at the rail
seats, and under the seats each segment's support, built by the support component of its
type (:mod:`fetrack.mesh.registry`: sleepers on a bed, a slab grillage on a bed, ...).
Spring–dashpots act along the global axes between two nodes (or a node and the ground); the
small vertical offsets between rail, pad and sleeper are not lever arms. The parts of a mesh
are :mod:`fetrack.mesh.parts`.

Axes: x along the track, y lateral (left of the direction of travel is +y), z up. The rail axis
is at z = 0; sleeper and slab nodes sit below it (z only matters for pictures).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from fetrack.case import Case, Plane, Rail, RailSectionTable, Segment, SegmentType
from fetrack.elements.dofs import Dof
from fetrack.errors import CaseError
from fetrack.materials import RAIL_SECTIONS
from fetrack.mesh.fasteners import failed_fastener_factors
from fetrack.mesh.parts import (
    SLEEPER_Z,
    TOL,
    BeamGroup,
    EmbeddedSlab,
    MassGroup,
    NodeBuilder,
    RailLine,
    SectionConstants,
    SpringGroup,
    TrackMesh,
    beam_group,
    grid_lines,
    tributary,
)
from fetrack.mesh.registry import build_supports
from fetrack.mesh.slab import slab_grid
from fetrack.mesh.support import SeatLayout, SupportParts


def seat_positions(segment: Segment, last: bool) -> NDArray[np.float64]:
    """Rail seats of a segment (none for an unsupported one).

    Seats lie in ``[x0, x1)`` (``[x0, x1]`` for the last segment) so that a seat on a segment
    boundary is counted once.
    """
    if segment.type is SegmentType.UNSUPPORTED:
        return np.zeros(0)
    s = segment.rail_seat_spacing
    xs = (
        segment.x0
        + segment.seat_offset
        + s
        * np.arange(int(np.floor((segment.x1 - segment.x0 - segment.seat_offset) / s + 1e-9)) + 1)
    )
    upper = segment.x1 + TOL if last else segment.x1 - TOL
    return np.asarray(xs[xs <= upper], dtype=np.float64)


def rail_section(section: str | RailSectionTable) -> SectionConstants:
    """Constants of a preset name or an explicit table."""
    if isinstance(section, str):
        if section not in RAIL_SECTIONS:
            raise CaseError(f"rail section '{section}' is unknown; use {sorted(RAIL_SECTIONS)}")
        p = RAIL_SECTIONS[section]
        return SectionConstants(
            p.young,
            p.shear,
            p.area,
            p.second_moment_vertical,
            p.second_moment_lateral,
            p.torsion_constant,
            p.density,
        )
    t = section
    return SectionConstants(
        t.young,
        t.young / (2 * (1 + t.poisson)),
        t.area,
        t.second_moment_vertical,
        t.second_moment_lateral,
        t.torsion_constant,
        t.density,
    )


def rail_positions(rail: Rail) -> dict[str, float]:
    """Lateral position of each main rail by name."""
    if rail.count == 1:
        return {"left": 0.0}
    return {"left": 0.5 * rail.gauge, "right": -0.5 * rail.gauge}


def build_track_mesh(case: Case) -> TrackMesh:
    """Build the superstructure mesh of ``case``.

    Parameters
    ----------
    case
        A validated case.

    Returns
    -------
    TrackMesh
    """
    segments = tuple(_with_bed(case, seg) for seg in case.resolved_segments())
    x_min, x_max = case.x_range
    rails_y = rail_positions(case.rail)
    aux = case.auxiliary_rails
    if aux is not None and aux.count == 0:
        aux = None
    aux_y = list(aux.lateral_positions) if aux is not None else []
    all_rail_y = np.array(sorted({*rails_y.values(), *aux_y}))

    seats = [seat_positions(seg, i == len(segments) - 1) for i, seg in enumerate(segments)]
    seat_segment = np.concatenate([np.full(s.size, i, dtype=np.int64) for i, s in enumerate(seats)])
    seat_x = np.concatenate(seats)
    boundaries = np.array([s.x0 for s in segments] + [x_max])
    mandatory_x = [seat_x, boundaries]
    if aux is not None:
        mandatory_x.append(np.array([aux.x0, aux.x1]))
    rail_x = grid_lines(x_min, x_max, case.rail.element_length, np.concatenate(mandatory_x))

    b = NodeBuilder()
    # ---- supports under the seats: the component of each segment's type (mesh/registry.py)
    support_node: dict[tuple[int, float], int] = {}  # (seat index, rail y) -> node
    support_parts: list[SupportParts] = []
    embedded: list[EmbeddedSlab] = []
    for iseg, seg in enumerate(segments):
        layout = SeatLayout(case, seg, np.flatnonzero(seat_segment == iseg), seat_x, all_rail_y)
        parts = build_supports(layout, b)
        support_node.update(parts.seat_nodes)
        support_parts.append(parts)
        if seg.approach_slab is not None:
            if case.substructure is None:
                raise CaseError(
                    f"segments[{iseg}].approach_slab: an approach slab is embedded in the "
                    "substructure; add a [substructure] with the segment's layers"
                )
            app = seg.approach_slab
            mat = case.material(app.material)
            embedded.append(
                EmbeddedSlab(
                    seg.name,
                    seg.x0,
                    seg.x1,
                    app.width,
                    app.thickness,
                    mat.young,
                    mat.density,
                    mat.damping.coefficients() if mat.damping else (0.0, 0.0),
                    app.torsion,
                )
            )

    # ---- rails and pads
    rails: dict[str, RailLine] = {}
    beams: list[BeamGroup] = []
    pad_a: list[int] = []
    pad_b: list[int] = []
    pad_k: list[NDArray[np.float64]] = []
    pad_c: list[NDArray[np.float64]] = []
    pad_x: list[float] = []
    constrained: list[int] = []
    main_sec = rail_section(case.rail.section)
    rail_rayleigh = case.rail.damping.coefficients() if case.rail.damping else (0.0, 0.0)
    lines: list[tuple[str, float, bool, float, float, SectionConstants]] = [
        (name, y, True, x_min, x_max, main_sec) for name, y in rails_y.items()
    ]
    if aux is not None:
        aux_sec = rail_section(aux.section)
        lines += [(f"aux{i + 1}", y, False, aux.x0, aux.x1, aux_sec) for i, y in enumerate(aux_y)]
    failed = failed_fastener_factors(case, segments, seat_x, seat_segment, rails_y)
    rotational = any(
        pads is not None and pads.rotational_stiffness is not None
        for pads in [case.railpads, *(seg.railpads for seg in segments)]
        + ([aux.railpads] if aux is not None else [])
    )
    for name, y, main, xa, xb, sec in lines:
        xs = rail_x[(rail_x >= xa - TOL) & (rail_x <= xb + TOL)]
        ids = b.add_nodes(np.column_stack([xs, np.full(xs.size, y), np.zeros(xs.size)]))
        beams.append(
            beam_group(f"rail:{name}", np.column_stack([ids[:-1], ids[1:]]), sec, rail_rayleigh)
        )
        on_rail = np.flatnonzero((seat_x >= xa - TOL) & (seat_x <= xb + TOL))
        r_seat_x, r_pad, r_support = [], [], []
        for s in on_rail:
            seg = segments[seat_segment[s]]
            pads = seg.railpads
            if not main and aux is not None and aux.railpads is not None:
                pads = aux.railpads
            assert pads is not None  # validated: every supported segment has pads
            node = ids[int(np.argmin(np.abs(xs - seat_x[s])))]
            sup = support_node.get((int(s), float(y)), -1)
            if seg.type is not SegmentType.RIGID and sup < 0:
                raise CaseError(
                    f"rail '{name}' at x = {seat_x[s]:.3f} m has no sleeper/slab node under it"
                )
            kz = pads.stiffness
            if pads.stiffness_end is not None:
                frac = (seat_x[s] - seg.x0) / (seg.x1 - seg.x0)
                kz = pads.stiffness + frac * (pads.stiffness_end - pads.stiffness)
            kx = pads.longitudinal_stiffness or kz
            ky = pads.lateral_stiffness or kz
            kr = pads.rotational_stiffness or 0.0
            scale = failed[name][s] if main else np.ones(4)
            r_seat_x.append(seat_x[s])
            r_pad.append(len(pad_a))
            r_support.append(sup)
            pad_a.append(int(node))
            pad_b.append(int(sup))
            k_row, c_row = np.array([kx, ky, kz, kr]), np.array([0.0, 0.0, pads.damping, 0.0])
            # the rx column only where some pad has it: the x, y, z pads of other cases keep
            # their matrices' pattern
            ncomp = 4 if rotational else 3
            pad_k.append((k_row * scale)[:ncomp])
            pad_c.append((c_row * scale)[:ncomp])
            pad_x.append(float(seat_x[s]))
        rails[name] = RailLine(
            name=name,
            y=y,
            nodes=ids,
            x=xs,
            seat_x=np.array(r_seat_x),
            seat_pad=np.array(r_pad, dtype=np.int64),
            seat_support=np.array(r_support, dtype=np.int64),
            main=main,
        )
        if main:
            ends = case.rail.end_conditions()
            for node, cond in ((ids[0], ends.start), (ids[-1], ends.end)):
                comps = {"free": (), "pinned": (0, 1, 2, 3), "clamped": (0, 1, 2, 3, 4, 5)}
                constrained += [int(node) * 6 + c for c in comps[cond.value]]

    beams.extend(g for parts in support_parts for g in parts.beams)
    springs: list[SpringGroup] = []
    if pad_a:
        springs.append(
            SpringGroup(
                name="railpads",
                node_a=np.array(pad_a, dtype=np.int64),
                node_b=np.array(pad_b, dtype=np.int64),
                stiffness=np.array(pad_k),
                damping=np.array(pad_c),
                x=np.array(pad_x),
                components=(0, 1, 2, 3) if rotational else (0, 1, 2),
            )
        )
    bed = [entry for parts in support_parts for entry in parts.bed]
    springs.extend(g for parts in support_parts for g in parts.springs)
    if bed:
        nodes_s = np.concatenate([s[0] for s in bed])
        springs.append(
            SpringGroup(
                name="supports",
                node_a=nodes_s,
                node_b=np.full(nodes_s.size, -1, dtype=np.int64),
                stiffness=np.concatenate([s[1] for s in bed]),
                damping=np.concatenate([s[2] for s in bed]),
                x=b.nodes()[nodes_s, 0],
                components=(0, 1, 2, 4),
            )
        )
    nodes = b.nodes()
    if case.analysis.plane is Plane.VERTICAL:
        # the vertical plane x–z: the lateral, axial and torsional DOFs are held, which a
        # straight track's vertical response does not touch (its beams and springs keep the
        # planes apart); half the unknowns of the step's solves go
        held = (int(Dof.UX), int(Dof.UY), int(Dof.RX), int(Dof.RZ))
        constrained += [int(n) * 6 + c for n in range(nodes.shape[0]) for c in held]
    return TrackMesh(
        nodes=nodes,
        beams=tuple(beams),
        springs=tuple(springs),
        rails=rails,
        constrained=np.unique(np.array(constrained, dtype=np.int64)),
        embedded=tuple(embedded),
        masses=tuple(m for parts in support_parts for m in parts.masses),
        loads=tuple(f for parts in support_parts for f in parts.loads),
        base_motions=tuple(g for parts in support_parts for g in parts.base_motions),
    )


def _with_bed(case: Case, seg: Segment) -> Segment:
    """On a substructure, a segment without ``support`` gets a bed from its top layer,
    ``modulus = M / t`` (constrained modulus over thickness, N/m³): the coupled model replaces
    every bed spring by the interface to the solid except the sleepers' rocking about their
    own axis, which the solid nodes on the sleeper axis cannot resist."""
    from fetrack.case import SegmentType, Support

    sub = case.substructure
    if seg.support is None and sub is not None and sub.mesh is not None:
        if seg.type is SegmentType.SLAB:
            # the value is inert: on a user mesh the interface replaces every spring of a
            # slab's bed (a slab grid's bed has translations only, no rocking spring), so
            # the bed only has to exist; sleepers keep their rocking springs and need a
            # real support.modulus (the case checks it)
            return seg.model_copy(update={"support": Support(modulus=1.0)})
        return seg
    if seg.support is not None or sub is None or not seg.layers:
        return seg

    top = seg.layers[0]
    mat = case.material(top.material)
    nu = mat.poisson
    constrained = mat.young * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    return seg.model_copy(update={"support": Support(modulus=constrained / top.thickness)})


__all__ = [
    "SLEEPER_Z",
    "BeamGroup",
    "Dof",
    "EmbeddedSlab",
    "MassGroup",
    "RailLine",
    "SectionConstants",
    "SpringGroup",
    "TrackMesh",
    "build_track_mesh",
    "grid_lines",
    "rail_positions",
    "rail_section",
    "seat_positions",
    "slab_grid",
    "tributary",
]
