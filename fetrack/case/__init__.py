"""The case: what is modelled and what comes out, as frozen validated objects.

``Case.from_toml(path)`` reads a case file, ``case.to_toml(path)`` writes one back; the round
trip is exact (``Case.from_toml(p) == case`` after ``case.to_toml(p)``). Field reference:
``docs/case-format.md``.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from itertools import pairwise
from pathlib import Path
from typing import Annotated, Any, Self

import tomli_w
from pydantic import Field, ValidationError, model_validator

from fetrack.case.alignment import Curve, CurveDirection, alignment_of
from fetrack.case.ballast import BallastBlocks, BallastContact
from fetrack.case.base import CaseModel, format_validation_error
from fetrack.case.bridge import Bearing, Bridge, Girder, Pier, PierSettlement
from fetrack.case.consistency import check_references
from fetrack.case.loads import (
    KMH,
    QUANTITY_UNITS,
    SOIL_QUANTITIES,
    VEHICLE_QUANTITIES,
    WHEEL_QUANTITIES,
    Envelope,
    Load,
    MovingLoad,
    Output,
    PointLoad,
    Probe,
    ProbeReference,
    Quantity,
    RailName,
)
from fetrack.case.parts import (
    Analysis,
    AnalysisType,
    ApproachSlab,
    AuxiliaryRails,
    Damping,
    EndCondition,
    InitialState,
    Integration,
    Layer,
    MassKind,
    Material,
    MixedStep,
    Newmark,
    Plane,
    Rail,
    RailEnds,
    Railpads,
    RailSectionTable,
    Segment,
    SegmentRailpads,
    SegmentType,
    Slab,
    Sleeper,
    SolidModel,
    SolverName,
    StableStepMethod,
    Support,
)
from fetrack.case.paths import apply_override, resolve_path
from fetrack.case.settlement import Settlement, SettlementShape, ShearReference
from fetrack.case.stack import LayeredTrack, LayerJoint, StackLayer
from fetrack.case.stress_lines import StressBound, StressLine, WheelLoadPoint
from fetrack.case.substructure import (
    Boundaries,
    BoundaryType,
    ElementSize,
    InterfaceSpec,
    Substructure,
)
from fetrack.case.vehicle import Irregularity, IrregularityType, Tread, Vehicle
from fetrack.errors import CaseError
from fetrack.fileio import atomic_write_text, read_input_text
from fetrack.materials import MATERIALS, RAIL_SECTIONS

__all__ = [
    "KMH",
    "QUANTITY_UNITS",
    "SOIL_QUANTITIES",
    "VEHICLE_QUANTITIES",
    "WHEEL_QUANTITIES",
    "Analysis",
    "AnalysisType",
    "ApproachSlab",
    "AuxiliaryRails",
    "BallastBlocks",
    "BallastContact",
    "Bearing",
    "Boundaries",
    "BoundaryType",
    "Bridge",
    "Case",
    "Curve",
    "CurveDirection",
    "Damping",
    "ElementSize",
    "EndCondition",
    "Envelope",
    "Girder",
    "InitialState",
    "Integration",
    "InterfaceSpec",
    "Irregularity",
    "IrregularityType",
    "Layer",
    "LayerJoint",
    "LayeredTrack",
    "Load",
    "MassKind",
    "Material",
    "MixedStep",
    "MovingLoad",
    "Newmark",
    "Output",
    "Pier",
    "PierSettlement",
    "Plane",
    "PointLoad",
    "Probe",
    "ProbeReference",
    "Quantity",
    "Rail",
    "RailEnds",
    "RailName",
    "RailSectionTable",
    "Railpads",
    "Segment",
    "SegmentRailpads",
    "SegmentType",
    "Settlement",
    "SettlementShape",
    "ShearReference",
    "Slab",
    "Sleeper",
    "SolidModel",
    "SolverName",
    "StableStepMethod",
    "StackLayer",
    "StressBound",
    "StressLine",
    "Substructure",
    "Support",
    "Tread",
    "Vehicle",
    "WheelLoadPoint",
]

_GAP_TOL = 1e-9


class Case(CaseModel):
    """A complete case.

    Parameters mirror the case file: ``name``, ``description``, ``[analysis]``,
    ``[[materials]]``, ``[rail]``, ``[railpads]``, ``[[segments]]``, ``[auxiliary_rails]``,
    ``[[loads]]``, ``[[probes]]``, ``[[envelopes]]``, ``[output]``. Lengths in m, forces in
    N, stiffness in N/m, time in s. ``[quick]`` maps dotted case fields to the values of the
    case's quick (coarse) variant, :func:`fetrack.study.variants.quick_case`.
    """

    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    analysis: Analysis = Analysis()
    materials: tuple[Material, ...] = ()
    rail: Rail = Rail()
    railpads: Railpads | None = None
    segments: tuple[Segment, ...] = ()
    substructure: Substructure | None = None
    auxiliary_rails: AuxiliaryRails | None = None
    vehicle: Vehicle | None = None
    irregularities: tuple[Irregularity, ...] = ()
    settlement: Settlement | None = None
    loads: tuple[Load, ...] = ()
    probes: tuple[Probe, ...] = ()
    envelopes: tuple[Envelope, ...] = ()
    stress_lines: tuple[StressLine, ...] = ()
    wheel_loads: tuple[WheelLoadPoint, ...] = ()
    output: Output = Output()
    quick: dict[str, Any] | None = None
    alignment: tuple[Curve, ...] = ()

    # ------------------------------------------------------------------ validation
    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.analysis.plane is Plane.VERTICAL and self.substructure is not None:
            raise ValueError(
                "analysis.plane = 'vertical' is a track model in the x-z plane; a "
                "[substructure] is 3D (use plane = '3d')"
            )
        if self.settlement is not None and not self.segments:
            raise ValueError(
                "settlement: a foundation settlement acts under a track; this case has no "
                "[[segments]]"
            )
        if self.stress_lines and self.substructure is None:
            raise ValueError(
                "stress_lines: stresses are read in the layers of a [substructure]; this case "
                "has none"
            )
        for i, point in enumerate(self.wheel_loads):
            if self.vehicle is None:
                raise ValueError(f"wheel_loads[{i}] ('{point.name}'): needs a [vehicle]")
            if not any(
                e.quantity is Quantity.WHEEL_FORCE and e.rail == point.rail for e in self.envelopes
            ):
                raise ValueError(
                    f"wheel_loads[{i}].rail = '{point.rail}': needs an envelope "
                    f'{{ quantity = "wheel.force", rail = "{point.rail}" }} in [[envelopes]]'
                )
        self._check_segments()
        alignment_of(self.alignment)  # curves in order, not overlapping
        self._check_names()
        self._check_positions()
        check_references(self)
        return self

    def _check_segments(self) -> None:
        segs = self.segments
        sub = self.substructure
        if sub is None:
            for i, seg in enumerate(segs):
                if seg.layers is not None:
                    raise ValueError(
                        f"segments[{i}].layers needs a [substructure] (width, f_max or "
                        "element_size, boundaries)"
                    )
        if segs and sub is not None and sub.mesh is not None:
            # a track on a user mesh: the mesh is the whole substructure
            for i, seg in enumerate(segs):
                for name in ("layers", "approach_slab"):
                    if getattr(seg, name) is not None:
                        raise ValueError(
                            f"segments[{i}].{name} cannot be combined with substructure.mesh "
                            f"= '{sub.mesh}': the mesh file is the substructure under the "
                            "track (its physical groups the materials)"
                        )
            for i, seg in enumerate(self.resolved_segments()):
                if seg.type is SegmentType.BALLASTED and seg.support is None:
                    raise ValueError(
                        f"segments[{i}].support = {{ modulus = ... }} (N/m³) is required on a "
                        "user mesh (substructure.mesh): it gives the sleepers' rocking about "
                        "their own axis, which the interface to the mesh's top faces does "
                        "not resist (on generated layers it defaults to the top layer's "
                        "constrained modulus over its thickness)"
                    )
            bad = {k: v for k, v in (sub.mesh_boundaries or {}).items() if v == "viscoelastic"}
            if bad:
                raise ValueError(
                    f"substructure.mesh_boundaries.{next(iter(bad))} = 'viscoelastic': not "
                    "available on a user mesh (its springs need each face's source distance); "
                    "use 'absorbing', 'fixed', 'roller' or 'free'"
                )
        elif segs and sub is not None:
            _check_soil_extent(self.resolved_segments())
        if not segs:
            if sub is None:
                raise ValueError("a case needs [[segments]] (the track) or [substructure]")
            if sub.mesh is None and (sub.length is None or sub.layers is None):
                raise ValueError(
                    "a soil-only case (no [[segments]]) needs substructure.length and "
                    "substructure.layers (with width and element_size or f_max), or "
                    "substructure.mesh (a .msh or .vtu file)"
                )
            return
        for i, (a, b) in enumerate(pairwise(segs)):
            if abs(b.x0 - a.x1) > _GAP_TOL:
                raise ValueError(
                    f"segments[{i + 1}].x0 = {b.x0} must equal segments[{i}].x1 = {a.x1} "
                    "(segments are listed in order along x, without gaps or overlaps)"
                )
        _check_unique("segments", [s.name for s in segs])
        seen: set[SegmentType] = set()
        for i, seg in enumerate(segs):
            needs_pads = seg.type is not SegmentType.UNSUPPORTED
            if needs_pads and seg.railpads is None and self.railpads is None:
                raise ValueError(
                    f"segments[{i}] ('{seg.name}') has rail seats but no railpads: give "
                    "[railpads] or segments[i].railpads"
                )
            if seg.railpads is not None:
                try:
                    seg.railpads.completed(self.railpads)
                except ValueError as err:
                    raise ValueError(f"segments[{i}].{err}") from None
            part = {SegmentType.SLAB: seg.slab, SegmentType.BALLASTED: seg.sleeper or seg.ballast}
            if seg.type in part and part[seg.type] is None and seg.type not in seen:
                what = "slab" if seg.type is SegmentType.SLAB else "sleeper"
                raise ValueError(
                    f"segments[{i}].{what} is required for the first '{seg.type.value}' "
                    "segment (later ones inherit it)"
                )
            if seg.type in part and part[seg.type] is not None:
                seen.add(seg.type)

    def _check_names(self) -> None:
        known = {m.name for m in self.materials} | set(MATERIALS)
        layer_sets = (
            [("substructure.layers", self.substructure.layers or ())]
            if (self.substructure is not None)
            else []
        )
        layer_sets += [
            (f"segments[{i}].layers", seg.layers or ()) for i, seg in enumerate(self.segments)
        ]
        for where, layers in layer_sets:
            for j, layer in enumerate(layers):
                if layer.material not in known:
                    raise ValueError(
                        f"{where}[{j}].material = '{layer.material}' is not defined; known "
                        f"materials: {sorted(known)}"
                    )
        for i, seg in enumerate(self.segments):
            for part, obj in (
                ("sleeper", seg.sleeper),
                ("slab", seg.slab),
                ("approach_slab", seg.approach_slab),
            ):
                if obj is not None and obj.material not in known:
                    raise ValueError(
                        f"segments[{i}].{part}.material = '{obj.material}' is not defined; "
                        f"known materials: {sorted(known)}"
                    )
            named = (
                [(f"stack.layers[{j}]", lay.material) for j, lay in enumerate(seg.stack.layers)]
                if seg.stack
                else []
            )
            if seg.bridge is not None:
                named.append(("bridge.girder", seg.bridge.girder.material))
            for part, material in named:
                if material not in known:
                    raise ValueError(
                        f"segments[{i}].{part}.material = '{material}' is not defined; "
                        f"known materials: {sorted(known)}"
                    )
        sections = [("rail.section", self.rail.section)]
        if isinstance(self.auxiliary_rails, AuxiliaryRails):
            sections.append(("auxiliary_rails.section", self.auxiliary_rails.section))
        for field, sec in sections:
            if isinstance(sec, str) and sec not in RAIL_SECTIONS:
                raise ValueError(
                    f"{field} = '{sec}' is not a known rail section; use one of "
                    f"{sorted(RAIL_SECTIONS)} or a table of constants"
                )
        _check_unique("probes", [p.name for p in self.probes])
        _check_unique("stress_lines", [line.label for line in self.stress_lines])
        _check_unique("wheel_loads", [p.name for p in self.wheel_loads])

    def _check_positions(self) -> None:
        x_min, x_max = self.x_range
        sub = self.substructure
        # A soil-only case on a mesh file: positions are checked against the mesh when it is
        # read (fetrack.model.soil), so here the block is unbounded.
        half = None if sub is None else math.inf if sub.width is None else 0.5 * sub.width
        for i, load in enumerate(self.loads):
            x = load.x if isinstance(load, PointLoad) else load.x0
            key = "x" if isinstance(load, PointLoad) else "x0"
            if not x_min <= x <= x_max:
                raise ValueError(
                    f"loads[{i}].{key} = {x} is outside the model [{x_min}, {x_max}] m"
                )
            if isinstance(load, PointLoad) and load.on == "soil":
                if half is None:
                    raise ValueError(f"loads[{i}].on = 'soil' needs a [substructure]")
                if abs(load.y) > half + 1e-9:
                    raise ValueError(
                        f"loads[{i}].y = {load.y} is outside the block [{-half}, {half}] m"
                    )
            elif not self.segments:
                raise ValueError(f"loads[{i}] acts on a rail, but the case has no track")
            if load.rail is RailName.RIGHT and self.rail.count == 1:
                raise ValueError(f"loads[{i}].rail = 'right' but rail.count = 1")
        if self.vehicle is not None:
            if not self.segments:
                raise ValueError("a [vehicle] needs a track ([[segments]])")
            from fetrack.case.placement import check_placement

            check_placement(self)
        for i, probe in enumerate(self.probes):
            if probe.quantity in VEHICLE_QUANTITIES:
                if self.vehicle is None:
                    raise ValueError(
                        f"probes[{i}].quantity = '{probe.quantity.value}' needs a [vehicle]"
                    )
                continue
            assert probe.x is not None
            if not x_min <= probe.x <= x_max:
                raise ValueError(
                    f"probes[{i}].x = {probe.x} is outside the model [{x_min}, {x_max}] m"
                )
            if probe.quantity is Quantity.INTERFACE_FORCE and (
                self.substructure is None or not self.segments
            ):
                raise ValueError(
                    f"probes[{i}].quantity = 'interface.force' needs a track on a [substructure]"
                )
            soil = probe.quantity in SOIL_QUANTITIES
            if soil:
                if half is None:
                    raise ValueError(
                        f"probes[{i}].quantity = '{probe.quantity.value}' needs a [substructure]"
                    )
                if abs(probe.y) > half + 1e-9:
                    raise ValueError(
                        f"probes[{i}].y = {probe.y} is outside the block [{-half}, {half}] m"
                    )
            elif not self.segments:
                raise ValueError(f"probes[{i}] reads the track, but the case has no track")
            # a soil probe has a substructure by now (half is not None); `sub is not None`
            # tells the type checker
            if soil and sub is not None and sub.mesh is None and not self.segments:
                depth = sub.depth
                if probe.z is not None and not -depth - 1e-9 <= probe.z <= 1e-9:
                    raise ValueError(
                        f"probes[{i}].z = {probe.z} is outside the block [{-depth}, 0] m "
                        "(z = 0 at the top surface, negative below)"
                    )
            if probe.rail == "right" and self.rail.count == 1:
                raise ValueError(f"probes[{i}].rail = 'right' but rail.count = 1")
        aux = self.auxiliary_rails
        if isinstance(aux, AuxiliaryRails) and not (x_min <= aux.x0 and aux.x1 <= x_max):
            raise ValueError(
                f"auxiliary_rails x0..x1 = {aux.x0}..{aux.x1} must lie within the track "
                f"[{x_min}, {x_max}] m"
            )

    # ------------------------------------------------------------------ derived
    @property
    def x_range(self) -> tuple[float, float]:
        """Start and end of the model along x, m (the track, or a soil-only block).

        A soil-only case on a mesh file is unbounded here, ``(-inf, inf)``: its extent is known
        only once the mesh is read (:class:`fetrack.model.soil.SoilModel` checks positions).
        """
        if not self.segments:
            assert self.substructure is not None
            if self.substructure.mesh is not None:
                return -math.inf, math.inf
            assert self.substructure.length is not None
            return 0.0, self.substructure.length
        return self.segments[0].x0, self.segments[-1].x1

    def curve_side(self, x: float) -> int:
        """``+1``/``-1`` where ``x`` (m) lies on a left/right-hand curve of ``[[alignment]]``
        (its clothoids included), else 0."""
        return alignment_of(self.alignment).side(x)

    def resolved_segments(self) -> tuple[Segment, ...]:
        """Segments with inherited parts filled in.

        A segment without ``railpads`` takes the case's ``[railpads]``, and a segment's own
        ``railpads`` table takes the fields it leaves out from it
        (:meth:`~fetrack.case.parts.SegmentRailpads.completed`); a ballasted segment
        without ``sleeper``/``support``/``layers`` takes them from the nearest preceding
        segment of the same type, as does a slab segment for ``slab``/``support``/``layers``.
        """
        out: list[Segment] = []
        last: dict[SegmentType, Segment] = {}
        for seg in self.segments:
            update: dict[str, Any] = {}
            if seg.railpads is None and self.railpads is not None:
                update["railpads"] = self.railpads
            elif seg.railpads is not None:
                update["railpads"] = seg.railpads.completed(self.railpads)
            # a bridge stands on its piers, not on the substructure: it neither inherits
            # the soil layers nor passes them on past it
            prev = None if seg.bridge is not None else last.get(seg.type)
            if prev is not None:
                keys = ["slab", "layers"]
                # the foundation model is inherited whole: its own ballast blocks or its own
                # sleepers and bed stop the other from being inherited
                if seg.ballast is None and seg.support is None and seg.sleeper is None:
                    keys += ["sleeper", "support", "ballast"]
                elif seg.ballast is None:
                    keys += ["sleeper", "support"]
                for key in keys:
                    if getattr(seg, key) is None and getattr(prev, key) is not None:
                        update[key] = getattr(prev, key)
            seg = seg.model_copy(update=update) if update else seg
            out.append(seg)
            if seg.bridge is None:
                last[seg.type] = seg
        return tuple(out)

    def material(self, name: str) -> Material:
        """A material by name: the case's own definition first, then the presets."""
        for mat in self.materials:
            if mat.name == name:
                return mat
        if name in MATERIALS:
            p = MATERIALS[name]
            return Material(name=name, young=p.young, poisson=p.poisson, density=p.density)
        raise CaseError(f"material '{name}' is not defined")

    # ------------------------------------------------------------------ I/O
    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "") -> Case:
        """Validate a case from plain data (as read from TOML).

        Raises
        ------
        CaseError
            With one line per problem naming the field path, the value and what is allowed.
        """
        try:
            return cls.model_validate(data)
        except ValidationError as err:
            raise format_validation_error(err, source, root=cls) from None

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Case:
        """Read and validate a TOML case file."""
        path = Path(path)
        text = read_input_text(path, "case file")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise CaseError(f"{path}: not valid TOML: {err}") from None
        return cls.from_dict(data, source=str(path))

    @classmethod
    def from_toml_string(cls, text: str) -> Case:
        """Validate a case from TOML text."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise CaseError(f"not valid TOML: {err}") from None
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        """Plain data with canonical field names (``None`` fields left out)."""
        return self.model_dump(mode="json", exclude_none=True)

    def to_toml_string(self) -> str:
        """The case as TOML text."""
        return tomli_w.dumps(self.to_dict())

    def to_toml(self, path: str | os.PathLike[str]) -> None:
        """Write the case as a TOML file (atomically)."""
        atomic_write_text(Path(path), self.to_toml_string())

    def with_values(self, values: Mapping[str, Any]) -> Case:
        """A copy of the case with fields changed by dotted path, validated like a case file.

        ``case.with_values({"segments[transition-1].railpads.k": 40e6, "vehicle.speed_kmh":
        120})``. The paths are those of a study's ``[vary]`` (docs/sweeps.md): keys joined by
        dots, array entries by position (``segments[2]``) or by their ``name``
        (``segments[slab]``), aliases accepted (``railpads.k`` for ``railpads.stiffness``);
        ``False`` for a table removes it. Every path is resolved against this case before any
        value is set; the case itself is unchanged (it is frozen).

        Raises
        ------
        CaseError
            An unknown field or entry (the message lists the valid ones), or a value the
            field does not accept (naming the field, the value and what is allowed).
        """
        data = self.to_dict()
        changes = [
            (resolve_path(path, data, Case, label="with_values"), value)
            for path, value in values.items()
        ]
        for location, value in changes:
            apply_override(data, location, value)
        return Case.from_dict(data, source="with_values")


def _check_unique(array: str, names: list[str]) -> None:
    """Entries of ``array`` are told apart by name (probe columns, segment tables)."""
    first: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in first:
            raise ValueError(
                f"{array}[{i}].name = '{name}' repeats {array}[{first[name]}].name: names "
                f"in [[{array}]] must be unique"
            )
        first[name] = i


def _check_soil_extent(segments: tuple[Segment, ...]) -> None:
    """Under a track on generated layers the substructure follows the segments that are not
    bridges (a bridge stands on its bearings and piers, with no soil under it): each of those
    needs ``layers``, a bridge must not have them, and one at least must be off a bridge."""
    for i, seg in enumerate(segments):
        if seg.bridge is not None and seg.layers is not None:
            raise ValueError(
                f"segments[{i}].layers: segment '{seg.name}' is a bridge, whose girders stand "
                "on their bearings and piers with no soil under them; the [substructure] "
                "follows the segments that are not bridges (remove its layers)"
            )
        if seg.bridge is None and seg.layers is None:
            raise ValueError(
                f"segments[{i}].layers is required when the track stands on a "
                "[substructure] (later segments of the same type inherit it; only a bridge "
                "segment stands without it)"
            )
    if all(seg.bridge is not None for seg in segments):
        raise ValueError(
            "substructure: every segment is a bridge, so no track stands on it; the "
            "[substructure] follows the segments that are not bridges (remove it, or add an "
            "approach segment with layers)"
        )
