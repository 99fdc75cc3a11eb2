"""The model of a track standing on the 3D substructure, from its case.

The substructure follows the segments' layer stacks (``segments[i].layers``) over the track's
length and ``substructure.width``, except under bridges (:func:`soil_segments`: the girders
stand on their bearings and piers; the end face at an abutment is fixed,
:func:`abutment_faces`); each sleeper/slab node is joined to the solid node under it
by the interface of ``substructure.interface`` (:func:`fetrack.model.coupled.build_track_on_soil`).
With ``substructure.mesh`` the substructure is that mesh and the supports are tied to its top
faces (:func:`fetrack.model.track_on_mesh.build_track_on_mesh`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from fetrack.case import AnalysisType, BoundaryType, Case, Integration, PointLoad, Segment
from fetrack.case.substructure import BOUNDARY_FACES, TieKind
from fetrack.errors import CaseError
from fetrack.mesh.soil import Layer, MeshSizing, SoilSegment
from fetrack.mesh.track import TrackMesh
from fetrack.model.coupled import CoupledModel, build_track_on_soil
from fetrack.model.plasticity import refuse_mohr_coulomb


def load_path(case: Case) -> tuple[float, float] | None:
    """Smallest and largest x of the case's loads during the run, m (``None``: no load with a
    position, e.g. self-weight only).

    The vehicle's wheels at t = 0 and at ``t_end`` (constant speed), point loads at their x,
    moving loads from ``x0`` to their position at ``t_end``; with ``t_end = "auto"`` a
    moving load or vehicle runs to the model's end. This places the wave source of the end
    faces of a viscoelastic boundary (:func:`fetrack.model.substructure.source_distances`).
    """
    from fetrack.case import MovingLoad

    x_min, x_max = case.x_range
    t_end = case.analysis.t_end
    t = float(t_end) if isinstance(t_end, int | float) else None
    if case.analysis.type is AnalysisType.STATIC:
        t = 0.0
    xs: list[float] = []
    if case.vehicle is not None:
        from fetrack.case.placement import vehicle_path

        path = vehicle_path(case)
        xs += list(path.positions(0.0))
        t_last = path.t_end if path.t_end is not None else t
        if t_last is not None:
            xs += list(path.positions(t_last))
    for ld in case.loads:
        if isinstance(ld, PointLoad):
            xs.append(ld.x)
        elif isinstance(ld, MovingLoad):
            xs.append(ld.x0)
            xs.append(ld.x0 + ld.speed * max(t - ld.t0, 0.0) if t is not None else x_max)
    if not xs:
        return None
    return float(np.clip(min(xs), x_min, x_max)), float(np.clip(max(xs), x_min, x_max))


def build_coupled(case: Case, mesh: TrackMesh) -> CoupledModel:
    """The substructure under ``mesh`` and the interface, from the case (with its
    ``[settlement]`` as the interface's gaps, :func:`settled_interface`)."""
    cm = _build_coupled(case, mesh)
    return settled_interface(case, mesh, cm) if case.settlement is not None else cm


def settled_interface(case: Case, mesh: TrackMesh, cm: CoupledModel) -> CoupledModel:
    """``cm`` with the substructure's top settled by ``[settlement]`` under the track.

    A settlement ``s(x)`` (m, up positive, so ``≤ 0``) of the top surface under a support
    node at ``x`` is the rest offset of its bonded interface pair: the pair is unstressed
    when the support sits ``s`` below the (elastically displaced) surface point, i.e. its
    gap ``g = −s`` (:func:`fetrack.model.static_state.gap_load`). The settled surface is
    thus the soil's as-built top moved by ``s`` with no stress in the soil, as a settlement
    from consolidation or plastic strain before the track is laid; the track then rests on
    it as far as its bending lets it follow.

    Raises
    ------
    CaseError
        A heave (``s > 0``) under a support.
    NotImplementedError
        A tension-free interface (``interface.unilateral`` or ``slab_unilateral``) under a
        settled support: the gap would be a separation there, whose static state is not
        solved with gaps yet.
    """
    from dataclasses import replace

    from fetrack.model.foundation import settlement_profile

    profile = settlement_profile(case)
    assert profile is not None
    sup = mesh.spring_group("supports")
    x = mesh.nodes[sup.node_a, 0]
    s = np.asarray(profile(x), dtype=np.float64)
    if np.any(s > 1e-12):
        i = int(np.argmax(s))
        raise CaseError(
            f"settlement: s = {s[i] * 1e3:.6g} mm at x = {x[i]:g} m is a heave; under a track on "
            "a [substructure] the profile must be <= 0 (a settlement of its top)"
        )
    itf = cm.interface
    settled = s < -1e-12
    free = itf.unilateral_pairs[: s.size]
    if np.any(settled & free):
        raise NotImplementedError(
            "[settlement] under tension-free interface pairs (substructure.interface."
            "unilateral / slab_unilateral = true): not implemented (the settled gap of a "
            "tension-free pair needs a static state with separations); use bonded pairs"
        )
    gap = np.asarray(itf.gap, dtype=np.float64).copy()
    gap[: s.size] += -s
    return replace(cm, interface=replace(itf, gap=gap))


def _build_coupled(case: Case, mesh: TrackMesh) -> CoupledModel:
    sub = case.substructure
    assert sub is not None
    if sub.mesh is not None:
        return _build_on_user_mesh(case, mesh)
    if sub.width is None:  # the case's validation requires it under a track
        raise CaseError("a track on a substructure needs substructure.width (m)")
    segments = [
        SoilSegment(
            seg.name,
            seg.x0,
            seg.x1,
            tuple(
                Layer(la.material, la.thickness, la.integration is Integration.IMPLICIT)
                for la in seg.layers or ()
            ),
        )
        for seg in soil_segments(case)
    ]
    names = {la.material for s in segments for la in s.layers}
    materials = {name: case.material(name) for name in names}
    _refuse_static_plasticity(case, materials)
    rayleigh = {name: m.damping.coefficients() for name, m in materials.items() if m.damping}
    sizing = None
    if sub.element_size is not None:
        es = sub.element_size
        sizing = MeshSizing(along=es.near, near=es.near, far=es.far, growth=es.grading)
        if sub.f_max is not None:
            from fetrack.mesh.soil import wavelength_element_size

            l_max = wavelength_element_size(list(materials.values()), sub.f_max)
            sizing = MeshSizing(
                along=min(es.near, l_max),
                near=min(es.near, l_max),
                far=min(es.far, l_max),
                growth=es.grading,
            )
    boundaries = {
        face: getattr(sub.boundaries, key).value
        for key, faces in BOUNDARY_FACES.items()
        for face in faces
        if getattr(sub.boundaries, key) is not BoundaryType.FREE
    }
    boundaries |= dict.fromkeys(abutment_faces(case), BoundaryType.FIXED.value)
    itf = sub.interface
    unilateral = _support_flags(case, mesh)
    return build_track_on_soil(
        mesh,
        segments,
        materials,
        width=sub.width,
        sizing=sizing,
        f_max=sub.f_max if sizing is None else None,
        boundaries=boundaries,
        rayleigh=rayleigh,
        penalty=itf.penalty,
        interface_stiffness=itf.stiffness,
        interface_damping_ratio=itf.damping_ratio,
        unilateral=unilateral,
        lumped_track_mass=case.analysis.mass.value == "lumped",
        load_x=load_path(case) if BoundaryType.VISCOELASTIC in boundaries.values() else None,
        boundary_coefficients=sub.boundary_coefficients,
    )


def soil_segments(case: Case) -> list[Segment]:
    """The resolved segments the substructure spans: from the first to the last segment that
    is not a bridge. A bridge's girders stand on their bearings and piers with no soil under
    them: a bridge at either end of the track lies beyond the substructure's end face, one
    between two stretches of soil is a void of the mesh (no cells, ``layers = ()``) between
    them (:func:`fetrack.mesh.soil.layered_mesh`)."""
    segments = case.resolved_segments()
    on_soil = [i for i, seg in enumerate(segments) if seg.bridge is None]
    return list(segments[on_soil[0] : on_soil[-1] + 1])


def abutment_faces(case: Case) -> list[str]:
    """The face sets of the substructure at a bridge abutment: ``"x_min"`` / ``"x_max"``
    where a bridge continues the track beyond the soil's end, ``"abutments"`` (the faces
    that end the soil at a void, :func:`fetrack.mesh.soil.layered_mesh`) where a bridge lies
    between two stretches of soil.

    Those faces are fixed whatever ``substructure.boundaries.ends`` says: the fill there is
    retained by the abutment, a concrete body some hundred times stiffer than the fill
    (30 GPa against 0.1–0.3 GPa), taken rigid; the soil does not continue beyond it, so an
    absorbing face (standing for soil continuing to infinity) would be the wrong model, and
    the bridge's first bearing stands on the same abutment (support 0 or n, rigid or a
    spring).
    """
    segments = case.resolved_segments()
    faces = []
    if segments[0].bridge is not None:
        faces.append("x_min")
    if segments[-1].bridge is not None:
        faces.append("x_max")
    if any(seg.bridge is not None for seg in soil_segments(case)):
        faces.append("abutments")
    return faces


def _refuse_static_plasticity(case: Case, materials: dict[str, Any]) -> None:
    """Mohr–Coulomb layers under a track run in the dynamic analysis only (its explicit
    soil step, :mod:`fetrack.model.plastic_track`); the static and modal ones refuse."""
    kind = AnalysisType(case.analysis.type)
    if kind is not AnalysisType.DYNAMIC:
        refuse_mohr_coulomb(materials, f"a track on the substructure in a {kind.value} analysis")


def _support_flags(case: Case, mesh: TrackMesh) -> NDArray[np.bool_]:
    """``(p,)`` the tension cut-off of each support node (``slab_unilateral`` on slab grids,
    ``unilateral`` elsewhere)."""
    sub = case.substructure
    assert sub is not None
    itf = sub.interface
    supports = mesh.spring_group("supports").node_a
    slab_nodes = np.unique(
        np.concatenate(
            [g.connectivity.ravel() for g in mesh.beams if g.name.startswith("slab:")]
            or [np.zeros(0, np.int64)]
        )
    )
    on_slab = np.isin(supports, slab_nodes)
    return np.where(on_slab, itf.slab_unilateral, itf.unilateral)


def _build_on_user_mesh(case: Case, mesh: TrackMesh) -> CoupledModel:
    """The track tied to the top surface of ``substructure.mesh``
    (:func:`fetrack.model.track_on_mesh.build_track_on_mesh`)."""
    from fetrack.model.soil import read_case_mesh
    from fetrack.model.track_on_mesh import build_track_on_mesh

    sub = case.substructure
    assert sub is not None and sub.mesh is not None
    solid = read_case_mesh(case)
    materials = {name: case.material(name) for name in solid.materials}
    _refuse_static_plasticity(case, materials)
    rayleigh = {name: m.damping.coefficients() for name, m in materials.items() if m.damping}
    conditions = {
        name: kind.value
        for name, kind in (sub.mesh_boundaries or {}).items()
        if kind is not BoundaryType.FREE
    }
    segments = case.resolved_segments()
    sup = mesh.spring_group("supports")
    x_end = np.array([seg.x1 for seg in segments])

    def describe(i: int) -> str:
        j = int(np.clip(np.searchsorted(x_end, sup.x[i] - 1e-9), 0, len(segments) - 1))
        return f"the support (sleeper/slab node) of segments[{j}] ('{segments[j].name}')"

    itf = sub.interface
    return build_track_on_mesh(
        mesh,
        solid,
        materials,
        boundaries=conditions,
        rayleigh=rayleigh,
        penalty=itf.penalty,
        interface_stiffness=itf.stiffness,
        interface_damping_ratio=itf.damping_ratio,
        unilateral=_support_flags(case, mesh),
        tie=(itf.tie or TieKind.AREA).value,
        lumped_track_mass=case.analysis.mass.value == "lumped",
        boundary_coefficients=sub.boundary_coefficients,
        describe=describe,
        field=f"substructure.mesh = '{sub.mesh}'",
    )
